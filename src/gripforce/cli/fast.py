"""Fast variants of a trained run: ``distill``, ``variants`` (docs/service.md, "Fast variants")."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from gripforce.cli._app import app, console, progress_bar
from gripforce.cli.options import parse_size
from gripforce.errors import GripforceError

__all__ = ["print_checks", "check_and_report"]


def print_checks(checks: list) -> None:  # type: ignore[type-arg]
    """The variants beside their ensemble: unseen-part RMSE and coverage, baselines, latency."""
    from gripforce.baselines import describe
    from gripforce.wrench import unit_digits

    if not checks:
        return
    c0 = checks[0]
    d = unit_digits(c0.unit)
    table = Table(
        "",
        f"unseen RMSE {c0.unit}",
        "worst part inside interval",
        "p50 ms",
        "p99 ms",
        "holds",
        title=f"unseen parts of {c0.data} ({c0.trials} trials); one "
        f"{'prediction' if c0.unit == 'mm' else 'decision'} from two raw frames on this machine",
    )
    worst = min(c0.ensemble_coverage.items(), key=lambda kv: kv[1])
    table.add_row(
        f"ensemble ({c0.ensemble_backend})",
        f"{c0.ensemble_rmse_n:.{d}f}",
        f"{worst[0]} {100 * worst[1]:.0f} %",
        f"{c0.ensemble_p50_ms:.1f}",
        f"{c0.ensemble_p99_ms:.1f}",
        "",
    )
    for c in checks:
        part, share = min(c.coverage.items(), key=lambda kv: kv[1])
        table.add_row(
            c.variant,
            f"{c.rmse_n:.{d}f}",
            f"{part} {100 * share:.0f} %",
            f"{c.p50_ms:.1f}",
            f"{c.p99_ms:.1f}",
            "yes" if c.holds else "no",
        )
    for name, value in c0.baselines_rmse_n.items():
        table.add_row(f"baseline: {describe(name)}", f"{value:.{d}f}", "", "", "", "")
    if c0.floor_n is not None:
        table.add_row("label noise floor", f"{c0.floor_n:.{d}f}", "", "", "", "")
    console.print(table)
    for c in checks:
        if not c.holds:
            console.print(f"{c.variant} does not hold: {'; '.join(c.why)}", highlight=False)


def check_and_report(run: Path, name: str, data: Path | None, force: bool) -> None:
    """Check a fresh variant, print it beside the ensemble, and refuse it unless forced."""
    from gripforce.deploy.variants import VariantRefused, check_variant

    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task(f"checking {name}", total=None)
        check = check_variant(run, name, data, progress=lambda what: bar.update(task, description=what))
    print_checks([check])
    if not check.holds and not force:
        raise VariantRefused(
            f"{run}: variant {name!r} kept in {check.file} but refused for serving: {'; '.join(check.why)} "
            "(--ignore-check serves it anyway)"
        )


@app.command()
def distill(
    run: Annotated[Path, typer.Option(help="The trained run whose ensemble teaches the student.")],
    epochs: Annotated[int | None, typer.Option(min=1, help="Passes over the run's training trials.")] = None,
    input_size: Annotated[
        str | None, typer.Option(help="The student's input WxH (default: the teacher's).")
    ] = None,
    sim_grips: Annotated[
        int | None,
        typer.Option(min=0, help="Fresh simulated grips of the training parts beside them (simulated data)."),
    ] = None,
    config: Annotated[Path | None, typer.Option(help="A DistillConfig YAML (docs/service.md).")] = None,
    data: Annotated[
        Path | None,
        typer.Option(help="Check it on this dataset's unseen parts (default: the run's dataset)."),
    ] = None,
    force: Annotated[
        bool, typer.Option("--ignore-check", help="Keep it servable even where it loses accuracy.")
    ] = False,
) -> None:
    """Distil the run's fold ensemble into one student that gives the force and the interval in
    one pass, then check it against the ensemble on unseen parts (RUN/distilled/)."""
    from gripforce.config import load_config
    from gripforce.deploy.export import export_student
    from gripforce.training.distill import DistillConfig, distill_run

    cfg = load_config(DistillConfig, config) if config is not None else DistillConfig()
    update: dict = {}
    if epochs is not None:
        update["epochs"] = epochs
    if input_size is not None:
        update["input_size"] = parse_size(input_size, "--input-size")
    if sim_grips is not None:
        update["sim_grips"] = sim_grips
    cfg = DistillConfig.model_validate({**cfg.model_dump(), **update})
    with progress_bar(detail=False) as bar:
        task = bar.add_task("distilling", total=cfg.epochs + 2)
        distill_run(
            run, cfg, progress=lambda k, n, what: bar.update(task, completed=k, total=n, description=what)
        )
    path = export_student(run)
    console.print(f"wrote {path}")
    check_and_report(run, "distilled", data, force)


@app.command()
def variants(
    run: Annotated[Path, typer.Option(help="Training run folder.")],
    check: Annotated[
        str | None, typer.Option(help="Check this variant again (int8 or distilled), e.g. on this machine.")
    ] = None,
    data: Annotated[Path | None, typer.Option(help="Check on this dataset's unseen parts.")] = None,
) -> None:
    """A run's fast variants beside its ensemble, as last checked (and which one auto serves)."""
    from gripforce.deploy.variants import VariantCheck, chosen_variant
    from gripforce.runs import Run

    folder = Run.open(run)
    if check is not None:
        check_and_report(folder.root, check, data, force=True)
        return
    checks = [VariantCheck.model_validate(v) for v in folder.read_variants().values()]
    if not checks:
        raise GripforceError(
            f"{folder.root}: no fast variant checked yet ('gripforce export --run RUN --variant int8', "
            "'gripforce distill --run RUN')"
        )
    print_checks(checks)
    console.print(f"auto serves: {chosen_variant(folder)}")
