"""What the ``gripforce`` commands share: the Typer apps, the consoles, exit codes, helpers."""

from __future__ import annotations

import sys
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from gripforce import __version__

EXIT_ERROR = 1
EXIT_NOT_BUILT = 3


def _hide_flag_types() -> None:
    # Typer 0.2x's help shows a type after every option, flags too ("--json <bool>", "--help
    # <bool>"), where a flag takes no value. Typer has no setting for it; this drops the type of
    # flags alone, and leaves Typer as it is where its option class has another shape.
    option = getattr(getattr(typer, "core", None), "TyperOption", None)
    shown = getattr(option, "display_type_rich", None)
    if option is None or shown is None or getattr(shown, "_flags_hidden", False):
        return

    def display_type_rich(self, ctx):
        return None if getattr(self, "is_flag", False) else shown(self, ctx)

    display_type_rich._flags_hidden = True  # type: ignore[attr-defined]
    option.display_type_rich = display_type_rich


_hide_flag_types()

console = Console(soft_wrap=True, width=None if sys.stdout.isatty() else 160)
err_console = Console(stderr=True, soft_wrap=True)

app = typer.Typer(
    name="gripforce",
    help="Predict the process force a grip can take before the part slips, from GelSight images.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
data_app = typer.Typer(help="Inspect, check and merge datasets.", no_args_is_help=True)
bench_app = typer.Typer(help="Benchmarks that print their figures.", no_args_is_help=True)
sim_app = typer.Typer(help="The simulated rig.", no_args_is_help=True)
rig_app = typer.Typer(help="The real rig.", no_args_is_help=True)
report_app = typer.Typer(help="Reports over trained runs.", no_args_is_help=True)
plot_app = typer.Typer(help="Plots of recorded data.", no_args_is_help=True)
for sub, name in (
    (data_app, "data"),
    (bench_app, "bench"),
    (sim_app, "sim"),
    (rig_app, "rig"),
    (report_app, "report"),
    (plot_app, "plot"),
):
    app.add_typer(sub, name=name)


def _version(value: bool) -> None:
    if value:
        console.print(f"gripforce {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version.")
    ] = False,
) -> None:
    """gripforce: acquire, label, train, evaluate and deploy grip-force models."""


def progress_bar(indent: str = "", detail: bool = True, transient: bool = False) -> Progress:
    """The bar of long commands on stderr: description, bar, counts, the task's ``part`` field
    (with ``detail``), and the time elapsed and left, each labelled."""
    columns = [TextColumn(indent + "[bold]{task.description}"), BarColumn(), MofNCompleteColumn()]
    if detail:
        columns.append(TextColumn("{task.fields[part]}"))
    columns += [TextColumn("elapsed"), TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn()]
    return Progress(*columns, console=err_console, transient=transient)
