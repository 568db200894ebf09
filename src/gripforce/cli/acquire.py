"""``acquire``: run (or resume) a pull campaign."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gripforce.cli._app import app, console, err_console, progress_bar
from gripforce.cli.options import campaign_path, parse_shard
from gripforce.errors import GripforceError


@app.command()
def acquire(
    campaign: Annotated[str, typer.Argument(help="Campaign YAML file, or a shipped campaign: quick, paper.")],
    out: Annotated[Path, typer.Option(help="Dataset folder (created, or resumed).")],
    limit: Annotated[
        int | None,
        typer.Option(
            min=1,
            help="Run only the first N trials of the plan (of this shard); "
            "rerunning the same command completes exactly those.",
        ),
    ] = None,
    shard: Annotated[
        str | None, typer.Option(help="Run shard i of n (i/n): every n-th trial of the plan.")
    ] = None,
) -> None:
    """Run a pull campaign (the paper's steps 1-5 per grip configuration); rerun to resume."""
    from gripforce.experiment.campaign import Campaign
    from gripforce.experiment.runner import run_campaign

    cfg = Campaign.load(campaign_path(campaign))
    shard_i_n = parse_shard(shard)
    with progress_bar() as bar:
        task = bar.add_task("acquiring", total=None, part="")

        def progress(trial, status, k, total):
            bar.update(
                task,
                completed=k,
                total=total,
                part=f"{trial.grip.part} {trial.grip.face} F_G={trial.grip.grip_force_n:g} N",
            )

        report = run_campaign(cfg, out, limit=limit, shard=shard_i_n, progress=progress)
    rec = report.recorded
    console.print(
        f"{cfg.name}: {report.planned} trials planned in shard {shard_i_n[0]}/{shard_i_n[1]}"
        f"{f' (the first of {report.shard_total})' if report.planned < report.shard_total else ''}, "
        f"{report.already_done} already recorded; "
        f"recorded {sum(rec.values())} now: {rec['ok']} ok, {rec['no-slip-before-cap']} censored, "
        f"{rec['failed']} failed -> {out}"
    )
    for line in report.notes:
        console.print(f"  {line}", highlight=False, markup=False)
    for line in report.faults[:10]:
        err_console.print(f"  fault: {line}", highlight=False, markup=False)
    if report.stopped_early:
        raise GripforceError(f"campaign stopped early: {report.stopped_early}")
