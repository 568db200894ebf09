"""``rig check|snapshot``: the real rig, without moving it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gripforce.cli._app import console, rig_app
from gripforce.cli.options import campaign_path
from gripforce.errors import GripforceError


@rig_app.command("check")
def rig_check(
    campaign: Annotated[str, typer.Argument(help="Campaign YAML file (or a shipped campaign).")],
) -> None:
    """Connect to every device of a campaign and report what is found; moves nothing."""
    from gripforce.experiment.campaign import Campaign
    from gripforce.experiment.preflight import check_rig

    reports = check_rig(Campaign.load(campaign_path(campaign)))
    for r in reports:
        console.print(f"{'ok' if r.ok else 'FAULT':6s} {r.device}: {r.detail}", highlight=False, markup=False)
    if any(not r.ok for r in reports):
        raise GripforceError(f"{sum(not r.ok for r in reports)} device(s) failed the check")


@rig_app.command("snapshot")
def rig_snapshot(
    campaign: Annotated[str, typer.Argument(help="Real-rig campaign YAML file.")],
    out: Annotated[Path, typer.Option(help="Folder for left.png and right.png.")],
    raw: Annotated[
        bool, typer.Option(help="As the camera delivers it: to read the calibration's crop and corners.")
    ] = False,
) -> None:
    """Save one frame from each GelSight of a campaign, calibrated or raw; moves nothing."""
    from gripforce.experiment.campaign import Campaign
    from gripforce.experiment.preflight import snapshot

    for path in snapshot(Campaign.load(campaign_path(campaign)), out, raw=raw):
        console.print(f"wrote {path}", highlight=False, markup=False)
