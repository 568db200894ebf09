"""``acquire``: run (or resume) a pull campaign."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from gripforce.cli._app import app, console, err_console, progress_bar
from gripforce.cli.fields import field_options
from gripforce.cli.options import campaign_path
from gripforce.config import parse_config
from gripforce.errors import GripforceError
from gripforce.experiment.plan_slice import PlanSlice


@app.command()
@field_options(PlanSlice, into="part")
def acquire(
    campaign: Annotated[
        str, typer.Argument(help="Campaign YAML file, or a shipped campaign: quick, demo, paper.")
    ],
    out: Annotated[Path, typer.Option(help="Dataset folder (created, or resumed).")],
    part: dict[str, Any],
    rerun: Annotated[
        str | None,
        typer.Option(
            help="Also log each trial to Rerun as it is recorded: a new FILE.rrd, 'viewer' (a viewer "
            "running here) or a viewer's rerun+http:// address."
        ),
    ] = None,
) -> None:
    """Run a pull campaign (the paper's steps 1-5 per grip configuration); rerun to resume."""
    from contextlib import nullcontext

    from gripforce.experiment.campaign import Campaign
    from gripforce.experiment.runner import run_campaign

    cfg = Campaign.load(campaign_path(campaign))
    plan = parse_config(PlanSlice, part, source="gripforce acquire")
    watch = None
    if rerun is not None:
        from gripforce.data.rerun_log import TrialRecorder, watch_campaign

        recorder = TrialRecorder(rerun, application_id=f"gripforce-{cfg.name}")
        watch = watch_campaign(recorder)
    with progress_bar() as bar, recorder if rerun is not None else nullcontext():
        task = bar.add_task("acquiring", total=None, part="")

        def progress(trial, status, k, total):
            grip = trial.grip
            bar.update(
                task, completed=k, total=total, part=f"{grip.part} {grip.face} F_G={grip.grip_force_n:g} N"
            )

        report = run_campaign(cfg, out, plan, progress=progress, watch=watch)
    rec = report.recorded
    i, n = plan.shard_of
    first = f" (the first of {report.shard_total})" if report.planned < report.shard_total else ""
    console.print(
        f"{cfg.name}: {report.planned} trials planned in shard {i}/{n}{first}, "
        f"{report.already_done} already recorded; "
        f"recorded {sum(rec.values())} now: {rec['ok']} ok, {rec['no-slip-before-cap']} censored, "
        f"{rec['failed']} failed -> {out}"
    )
    if rerun is not None:
        console.print(f"logged {recorder.logged} trials to Rerun -> {rerun}")
    for line in report.notes:
        console.print(f"  {line}", highlight=False, markup=False)
    for line in report.faults[:10]:
        err_console.print(f"  fault: {line}", highlight=False, markup=False)
    if report.stopped_early:
        raise GripforceError(f"campaign stopped early: {report.stopped_early}")
