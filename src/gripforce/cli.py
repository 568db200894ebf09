"""The ``gripforce`` command: one subcommand per workflow step.

Errors a user can cause are printed as one ``error:`` message (no traceback) with exit code 1.
A step this release does not implement yet says so and exits with code 3.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, NoReturn

import typer
from rich.console import Console
from rich.table import Table

from gripforce import __version__
from gripforce.errors import GripforceError, NotBuiltError

EXIT_ERROR = 1
EXIT_NOT_BUILT = 3

console = Console(soft_wrap=True)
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


def not_built(step: str, issue: int) -> NoReturn:
    """Refuse a workflow step that is not implemented yet, naming where it is tracked."""
    raise NotBuiltError(f"'gripforce {step}' is not built yet in gripforce {__version__} (tracked as issue {issue})")


def _version(value: bool) -> None:
    if value:
        console.print(f"gripforce {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version.")] = False,
) -> None:
    """gripforce: acquire, label, train, evaluate and deploy grip-force models."""


# -- built steps -------------------------------------------------------------------------------


@app.command()
def label(
    dataset: Annotated[Path, typer.Argument(help="Dataset folder.")],
    epsilon: Annotated[float | None, typer.Option(help="Tracking band epsilon in N (default: the dataset's).")] = None,
    f_max_norm: Annotated[float | None, typer.Option(help="Force that maps to label 1, in N (default: the dataset's).")] = None,
    dry_run: Annotated[bool, typer.Option(help="Report what would change; write nothing.")] = False,
) -> None:
    """Recompute every label from the stored force logs; images and logs are not touched."""
    from gripforce.config import parse_config
    from gripforce.data.relabel import relabel
    from gripforce.data.store import Dataset
    from gripforce.labels import LabelParams

    with Dataset.open(dataset, writable=not dry_run) as ds:
        update = {k: v for k, v in (("epsilon_n", epsilon), ("f_max_norm_n", f_max_norm)) if v is not None}
        params = parse_config(LabelParams, {**ds.meta.labels.model_dump(), **update}, source="--epsilon/--f-max-norm")
        report = relabel(ds, params, dry_run=dry_run)
    verb = "would change" if dry_run else "changed"
    console.print(
        f"relabelled {report.examined} trials with epsilon = {params.epsilon_n:g} N, "
        f"F_max_norm = {params.f_max_norm_n:g} N: {report.changed} labels {verb}"
        + (f"; {report.skipped_fault} trials without a usable log skipped" if report.skipped_fault else "")
    )
    for transition, n in sorted(report.transitions.items()):
        console.print(f"  {transition}: {n}")


@data_app.command("info")
def data_info(
    dataset: Annotated[Path, typer.Argument(help="Dataset folder.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")] = False,
) -> None:
    """Counts per part, status and split, and the label range in N."""
    from gripforce.data.store import Dataset

    with Dataset.open(dataset) as ds:
        info = ds.summary()
    if as_json:
        print(json.dumps(info, indent=2))
        return
    console.print(f"[bold]{info['path']}[/]: {info['trials']} trials, {info['rig']} rig, {info['sensor']}, "
                  f"images {info['image_size'][0]}x{info['image_size'][1]}, schema v{info['schema_version']}")
    statuses = list(info["by_status"])
    table = Table("part", *statuses, "total", title="trials per part and status")
    for part, counts in info["by_part"].items():
        table.add_row(part, *(str(counts[s]) for s in statuses), str(sum(counts.values())))
    table.add_row("[bold]all[/]", *(str(info["by_status"][s]) for s in statuses), str(info["trials"]))
    console.print(table)
    if info["by_split"]:
        splits = Table("split", "trials", title="splits")
        for name, n in info["by_split"].items():
            splits.add_row(name, str(n))
        console.print(splits)
    else:
        console.print("no splits defined")
    rng = info["label_range_n"]
    if rng:
        console.print(f"F_max of ok trials: {rng['min']:.2f} .. {rng['max']:.2f} N (mean {rng['mean']:.2f} N, n = {rng['n']})")
    else:
        console.print("no labelled trials")
    console.print(f"fingerprint {info['fingerprint'][:16]}")


@data_app.command("verify")
def data_verify(dataset: Annotated[Path, typer.Argument(help="Dataset folder.")]) -> None:
    """Check every stored file against the checksum recorded in the index."""
    from gripforce.data.store import Dataset

    with Dataset.open(dataset) as ds:
        problems = ds.verify()
        n = len(ds)
    for line in problems:
        err_console.print(line)
    if problems:
        raise GripforceError(f"{dataset}: {len(problems)} problems in {n} trials")
    console.print(f"{dataset}: all files of {n} trials match their checksums")


# -- steps not built yet: each says so and exits non-zero ---------------------------------------


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def acquire() -> None:
    """Run a pull campaign on the simulated or the real rig."""
    not_built("acquire", 4)


@data_app.command("merge", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def data_merge() -> None:
    """Join dataset shards into one dataset."""
    not_built("data merge", 4)


@plot_app.command("trial", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def plot_trial() -> None:
    """Plot one trial's pull: F_des, F_z, the epsilon band, T_slip and F_max."""
    not_built("plot trial", 4)


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def train() -> None:
    """Train the SNN or the ResNet-18 baseline with cross-validation."""
    not_built("train", 5)


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def tune() -> None:
    """Hyperband search over a declared space."""
    not_built("tune", 6)


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def evaluate() -> None:
    """Evaluate a run on held-out folds and unseen parts."""
    not_built("evaluate", 7)


@report_app.command("compare", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def report_compare() -> None:
    """Set runs side by side."""
    not_built("report compare", 7)


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def predict() -> None:
    """Predict the permitted force of one grip from two images."""
    not_built("predict", 8)


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def export() -> None:
    """Export a run's models (ONNX)."""
    not_built("export", 8)


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def serve() -> None:
    """Serve grip decisions over HTTP."""
    not_built("serve", 8)


@bench_app.command("sim", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def bench_sim() -> None:
    """Simulated trials per second."""
    not_built("bench sim", 3)


@bench_app.command("train", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def bench_train() -> None:
    """Training samples per second, real loader against in-memory tensors."""
    not_built("bench train", 5)


@bench_app.command("predict", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def bench_predict() -> None:
    """Decision latency, PyTorch against ONNX Runtime."""
    not_built("bench predict", 8)


@sim_app.command("render", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def sim_render() -> None:
    """Render one grip's image pair on the simulated rig."""
    not_built("sim render", 3)


@rig_app.command("check", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def rig_check() -> None:
    """Connect to every device of a campaign and report what is found; moves nothing."""
    not_built("rig check", 9)


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def demo() -> None:
    """The main job: simulate, train, evaluate and report, in minutes on a laptop."""
    not_built("demo", 10)


def main(argv: list[str] | None = None) -> int:
    """Console entry point; returns the exit code."""
    try:
        app(args=argv, prog_name="gripforce", standalone_mode=False)
    except NotBuiltError as exc:
        err_console.print(f"not built: {exc}", highlight=False, markup=False, soft_wrap=True)
        return EXIT_NOT_BUILT
    except GripforceError as exc:
        err_console.print(f"error: {exc}", highlight=False, markup=False, soft_wrap=True)
        return EXIT_ERROR
    except typer.Exit as exc:
        return int(exc.exit_code or 0)
    except typer.Abort:
        err_console.print("aborted")
        return 130
    except Exception as exc:  # click's usage errors
        import click

        if isinstance(exc, click.ClickException):
            exc.show()
            return exc.exit_code
        raise
    return 0


if __name__ == "__main__":
    sys.exit(main())
