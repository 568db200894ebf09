"""``demo``: the main job on the simulated rig."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gripforce.cli._app import app, console, progress_bar
from gripforce.data.preprocess import FRAME_NORM_HELP, FrameNorm


@app.command()
def demo(
    out: Annotated[
        Path, typer.Option(help="Folder for the data, the runs and the reports (resumed if it exists).")
    ] = Path("demo-out"),
    sensor: Annotated[
        str,
        typer.Option(help="The simulated tactile sensor on both jaws: gelsight_r15 or gelsight_mini."),
    ] = "gelsight_r15",
    sensor_units: Annotated[
        int,
        typer.Option(
            min=1,
            max=64,
            help="Record on this many simulated sensor units, drawn from the typical spread "
            "(docs/sensors.md).",
        ),
    ] = 1,
    frame_norm: Annotated[
        FrameNorm | None,
        typer.Option(
            help=f"Both models' frame_norm, instead of their configs'. {FRAME_NORM_HELP}",
            metavar="dataset|per_frame",
        ),
    ] = None,
) -> None:
    """The main job: simulate, train both models, evaluate on unseen parts, report, export (minutes)."""
    import time

    from gripforce.demo import campaign_overrides, run_demo, summary_lines
    from gripforce.runs import Run

    def progress():
        return progress_bar(indent="      ", transient=True)

    t0 = time.monotonic()
    overrides = campaign_overrides(sensor, sensor_units)
    result = run_demo(
        out,
        lambda line: console.print(line, highlight=False),
        progress,
        campaign_overrides=overrides,
        train_overrides=None if frame_norm is None else {"frame_norm": frame_norm},
    )
    console.print()
    for line in summary_lines(result):
        console.print(line, highlight=False)
    console.print()
    console.print(f"dataset        {result.data}   (gripforce data info {result.data})")
    for name, run in result.runs.items():
        console.print(f"{name:14s} {run}   report: {Run(run).report_dir / 'report.html'}")
    console.print(f"comparison     {result.compare}")
    console.print(f"served model   {result.served} ({result.onnx.name})")
    console.print(f"               gripforce serve --run {result.served}")
    console.print(f"done in {time.monotonic() - t0:.0f} s")
