"""``calibrate``: fit a part's force scale on a run from a few labelled pulls (the fit:
:mod:`gripforce.scale_fit`; predicting the pulls and the calibration curve:
:mod:`gripforce.evaluation.calibrate_part`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gripforce.cli._app import app, console


@app.command()
def calibrate(
    run: Annotated[Path, typer.Option(help="Training run folder: the calibration is stored in it.")],
    data: Annotated[Path | None, typer.Option(help="Dataset with the part's labelled pulls.")] = None,
    part: Annotated[str | None, typer.Option(help="The part to calibrate, as the dataset names it.")] = None,
    pulls: Annotated[
        int | None, typer.Option(min=1, help="Use the first K pulls of the part (by trial id; default all).")
    ] = None,
    list_: Annotated[bool, typer.Option("--list", help="List the run's calibrations and stop.")] = False,
    remove: Annotated[str | None, typer.Option(help="Remove this part's calibration and stop.")] = None,
    device: Annotated[str, typer.Option(help="auto, cpu or cuda.")] = "auto",
) -> None:
    """Fit a part's force scale, with its uncertainty, from K labelled pulls; predict --part applies it."""
    from gripforce.runs import Run

    folder = Run.open(run)
    if list_:
        have = folder.calibrations()
        for c in have.values():
            console.print(
                f"{c.part}: scale {c.scale:.3f} ± {c.scale_sd:.3f} from {c.pulls} pulls of {c.dataset} "
                f"({c.created})",
                highlight=False,
            )
        if not have:
            console.print(f"{run}: no part is calibrated")
        return
    if remove is not None:
        gone = folder.remove_calibration(remove)
        console.print(
            f"removed the calibration of {gone.part} (scale {gone.scale:.3f} from {gone.pulls} pulls)",
            highlight=False,
        )
        return
    if data is None or part is None:
        raise typer.BadParameter("give --data and --part (or --list, or --remove PART)")
    from gripforce.evaluation.calibrate_part import calibrate_part

    with console.status(f"predicting the pulls of {part}"):
        cal = calibrate_part(run, data, part, pulls, device)
    console.print(
        f"{part}: scale {cal.scale:.3f} ± {cal.scale_sd:.3f} from {cal.pulls} pulls, stored in {run} "
        f"(gripforce predict --run {run} --part {part} ...)",
        highlight=False,
    )
