"""``rig check|snapshot|calibrate-grip``: the real rig, without moving the arm."""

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


@rig_app.command("calibrate-grip")
def rig_calibrate_grip(
    campaign: Annotated[str, typer.Argument(help="Real-rig campaign YAML file with a Robotiq.")],
    out: Annotated[
        Path, typer.Option(help="The force map (YAML), for the campaign's rig.gripper.force_map.")
    ],
    registers: Annotated[
        str | None, typer.Option(help="Force settings to measure, comma-separated (default 0,32,...,255).")
    ] = None,
    readings: Annotated[
        str | None,
        typer.Option(help="The gauge's readings, N, comma-separated, one per setting; default: asked for."),
    ] = None,
    source: Annotated[
        str, typer.Option(help="The gauge and set-up, recorded with the map.")
    ] = "a force gauge between the fingertips",
) -> None:
    """Measure a Robotiq's grip force against its force register with a gauge between the fingers:
    it closes at each setting and asks for the gauge's reading. Only the gripper moves."""
    import yaml

    from gripforce.experiment.campaign import Campaign
    from gripforce.experiment.preflight import CALIBRATION_REGISTERS, calibrate_grip

    def numbers(text: str, what: str, kind: type) -> list:  # type: ignore[type-arg]
        try:
            return [kind(v) for v in text.split(",")]
        except ValueError:
            raise GripforceError(f"--{what} {text!r}: comma-separated numbers") from None

    steps = tuple(numbers(registers, "registers", int)) if registers else CALIBRATION_REGISTERS
    given = numbers(readings, "readings", float) if readings else None
    if given is not None and len(given) != len(steps):
        raise GripforceError(f"--readings: {len(given)} values for {len(steps)} force settings")
    if out.exists():
        raise GripforceError(f"{out}: exists; a force map is not overwritten (give another --out)")

    def read_gauge(register: int, state) -> float:  # type: ignore[no-untyped-def]
        if given is not None:
            value = given[steps.index(register)]
        else:
            value = typer.prompt(
                f"force setting {register}: closed at {state.width_mm:.1f} mm; the gauge reads (N)",
                type=float,
            )
        console.print(f"  setting {register:3d}: {value:g} N", highlight=False, markup=False)
        return value

    table = calibrate_grip(Campaign.load(campaign_path(campaign)), read_gauge, steps, source)
    out.write_text(yaml.safe_dump({"force_map": table.model_dump(mode="json")}, sort_keys=False))
    console.print(f"wrote {out}: paste its force_map under rig.gripper", highlight=False, markup=False)
