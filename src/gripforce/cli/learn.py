"""Learning: ``train``, ``tune``, ``evaluate``, ``report compare``."""

from __future__ import annotations

import json
from contextlib import nullcontext
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.table import Table

from gripforce.cli._app import app, console, err_console, progress_bar, report_app
from gripforce.cli.fields import field_options
from gripforce.cli.options import LeverRunY, LeverRunZ, capacity_runs
from gripforce.errors import GripforceError
from gripforce.training.config import TrainConfig
from gripforce.training.space import SearchRun, SearchSpace
from gripforce.wrench import CENTRE_RADIUS_MM, quantity_unit, unit_digits

if TYPE_CHECKING:
    from rich.progress import Progress

    from gripforce.evaluation.render import Table as RenderTable
    from gripforce.training.trainer import EpochReport

SKIP_LABEL_CHECK_HELP = (
    "Use the labels in the index as they are, without checking each against its pull log and the "
    "label rule (a check remembered per trial, like the checksums)."
)


@app.command()
@field_options(
    TrainConfig,
    panel="Training settings (each overrides --config's value)",
    aliases={"init_run": ("--init",)},
    convert={"init_run": lambda v: str(Path(v).resolve())},
)
def train(
    data: Annotated[Path, typer.Option(help="Dataset folder.")],
    out: Annotated[Path, typer.Option(help="Run folder (created, or resumed).")],
    settings: dict[str, Any],
    config: Annotated[
        Path | None, typer.Option(help="Training config YAML (the fields below); flags override it.")
    ] = None,
    fold: Annotated[
        list[int] | None,
        typer.Option(help="Train only these folds (repeatable; to spread folds over machines)."),
    ] = None,
    tensorboard: Annotated[
        bool,
        typer.Option(
            "--tensorboard",
            help="Also log each fold's curves for "
            "tensorboard --logdir OUT (pip install 'gripforce\\[tensorboard]').",
        ),
    ] = False,
    skip_label_check: Annotated[bool, typer.Option("--skip-label-check", help=SKIP_LABEL_CHECK_HELP)] = False,
    mixed_sensors: Annotated[
        bool,
        typer.Option(
            "--mixed-sensors",
            help="Train on a dataset whose jaws carry two sensor models (refused otherwise).",
        ),
    ] = False,
) -> None:
    """Train the SNN or the ResNet-18 with K-fold cross-validation on the training parts.

    Several GPUs: torchrun --nproc_per_node N -m gripforce.cli train ...
    """
    from gripforce.config import load_config, parse_config
    from gripforce.training.run import train_run

    if config is not None:
        cfg = load_config(TrainConfig, config, overrides=settings, overrides_source="gripforce train")
    else:
        cfg = parse_config(TrainConfig, settings, source="gripforce train")
    cfg.check_model(config.name if config else "gripforce train")
    from gripforce.training.curves import TensorBoardLog

    board = TensorBoardLog(out) if tensorboard else None
    _note_other_pulls(data, cfg.pulls)
    with progress_bar(detail=False, transient=True) as bar, board or nullcontext():
        shown = _TrainingProgress(bar, cfg, len(set(fold)) if fold else cfg.folds, board)
        result = train_run(
            data,
            cfg,
            out,
            only_folds=fold,
            on_epoch=shown.epoch,
            on_batch=shown.batch,
            on_cache=shown.cache,
            check_labels=not skip_label_check,
            mixed_sensors=mixed_sensors,
        )
    if result is None:
        return
    from gripforce.runs import Run

    results = result if isinstance(result, dict) else {cfg.pull: result}
    for pull, cv in results.items():
        if not cv.trials:
            continue
        several = len(results) > 1
        u = quantity_unit(pull, cfg.target)
        d = unit_digits(u)
        base = ", ".join(f"{b['what']} {b['rmse_n']:.{d}f} {u}" for b in cv.baselines.values())
        console.print(
            f"{cfg.model}{f' (its {pull} output)' if several else ''}: cross-validated over {cv.trials} "
            f"training trials ({len(cv.folds_done)} folds): "
            f"A ± P = {cv.accuracy_n:+.{d}f} ± {cv.precision_n:.{d}f} {u}, "
            f"RMSE {cv.rmse_n:.{d}f} {u} "
            f"(baselines on the same trials: {base}) -> {Run(out).head(pull).root if several else out}",
            highlight=False,
        )


def _note_other_pulls(data: Path, pulls: tuple[str, ...]) -> None:
    """Say so where a dataset holds pulls along other directions than the run's ``pulls``, which
    a run leaves out (:func:`gripforce.data.cache.build_cache`)."""
    from gripforce.data.store import Dataset

    if not Dataset.exists(data):
        return  # what trains or evaluates on it says what is wrong
    with Dataset.open(data) as ds:
        total, along = len(ds), sum(len(ds.trials(pull=p)) for p in pulls)
    if along < total:
        named = ", ".join(pulls)
        err_console.print(
            f"note: {data}: {total - along} of its {total} trials pull along other directions than {named}; "
            f"the run learns and is scored on its {along} pulls along {named} alone (--pull chooses)",
            highlight=False,
        )


class _TrainingProgress:
    """What ``train`` shows: the cache being built, an overall bar over every epoch of every fold
    (a batch advances it by its share of one), the epoch's batches, and a line per epoch."""

    def __init__(self, bar: Progress, cfg: TrainConfig, folds: int, board: Any) -> None:
        self.bar, self.cfg, self.board = bar, cfg, board
        self.unit = cfg.unit
        self.total = folds * cfg.epochs
        self.epochs_done = 0
        self.cache_task = bar.add_task(f"caching {cfg.input_size[0]}x{cfg.input_size[1]}", total=None)
        self.overall = bar.add_task("all folds (epochs)", total=self.total, visible=False)
        self.batches = bar.add_task("epoch (batches)", total=None, visible=False)

    def cache(self, k: int, n: int) -> None:
        self.bar.update(self.cache_task, completed=k, total=n)

    def batch(self, b: int, n: int) -> None:
        self.bar.update(self.cache_task, visible=False)  # the cache is built (or was found) once batches run
        self.bar.update(self.batches, completed=b, total=n, visible=True)
        self.bar.update(self.overall, completed=min(self.epochs_done + b / n, self.total), visible=True)

    def epoch(self, r: EpochReport) -> None:
        self.epochs_done += 1
        mark = " *" if r.best else ""  # the epoch kept so far, chosen without the held-out fold
        select = f"selection MSE {r.select_mse:.4f}, " if r.select_mse is not None else ""
        d = unit_digits(self.unit)
        self.bar.console.print(
            f"fold {r.fold + 1}/{self.cfg.folds} epoch {r.epoch + 1}/{r.epochs}: "
            f"train loss {r.train_loss:.4f}, {select}held-out MSE {r.held_mse:.4f}, "
            f"A ± P = {r.accuracy_n:+.{d}f} ± {r.precision_n:.{d}f} {self.unit}{mark}",
            highlight=False,
        )
        if self.board is not None:
            self.board(r)


@app.command()
@field_options(SearchSpace, into="space_settings", panel="Search space (each overrides --space's value)")
@field_options(SearchRun, into="run_settings", panel="This worker", aliases={"heartbeat_s": ("--heartbeat",)})
def tune(
    data: Annotated[Path, typer.Option(help="Dataset folder.")],
    space_settings: dict[str, Any],
    run_settings: dict[str, Any],
    space: Annotated[
        Path | None,
        typer.Option(help="Search space YAML (default: the built-in space of --model, docs/tuning.md)."),
    ] = None,
    out: Annotated[
        Path | None, typer.Option(help="Best training config YAML (default best-MODEL.yaml).")
    ] = None,
) -> None:
    """Hyperband search over a declared space; writes the best config for gripforce train --config."""
    from gripforce.config import dump_config, load_config, parse_config
    from gripforce.data.store import Dataset
    from gripforce.training.space import config_from_params, default_space
    from gripforce.training.tune import run_search, summarize_study

    if space is not None:
        sp = load_config(SearchSpace, space, overrides=space_settings, overrides_source="gripforce tune")
    else:
        base = default_space(space_settings.get("model", "snn")).model_dump()
        sp = parse_config(SearchSpace, {**base, **space_settings}, source="gripforce tune")
    worker = parse_config(SearchRun, run_settings, source="gripforce tune")
    with Dataset.open(data) as ds:
        name = worker.study or f"{sp.model}-{ds.fingerprint()[:8]}"
    done = run_search(
        data,
        sp,
        worker,
        name,
        on_epoch=lambda n, e, v: err_console.print(f"trial {n} epoch {e}/{sp.max_epochs}: CV RMSE {v:.2f} N"),
    )
    summary = summarize_study(done, sp)
    best = summary["best"][0]
    target = out or Path(f"best-{sp.model}.yaml")
    dump_config(config_from_params(best["params"], sp), target)
    (target.with_suffix(".summary.json")).write_text(json.dumps(summary, indent=1))
    table = Table(
        "trial",
        "CV RMSE (N)",
        "parameters",
        title=f"study {name}: {summary['trials']} trials, "
        f"{summary['complete']} complete, {summary['pruned']} pruned, {summary['failed']} failed, "
        f"{len(summary['workers'])} workers",
    )
    for b in summary["best"]:
        table.add_row(
            str(b["number"]),
            f"{b['cv_rmse_n']:.2f}",
            ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in b["params"].items()),
        )
    console.print(table)
    if "importance" in summary:
        console.print("importance: " + ", ".join(f"{k} {v:.2f}" for k, v in summary["importance"].items()))
    console.print(
        f"best config -> {target} (gripforce train --data {data} --config {target} --out RUN); "
        f"summary -> {target.with_suffix('.summary.json')}"
    )


@app.command()
def evaluate(
    run: Annotated[Path, typer.Option(help="Training run folder.")],
    data: Annotated[
        Path, typer.Option(help="Dataset: the run's own (held-out folds and unseen parts) or another.")
    ],
    out: Annotated[Path | None, typer.Option(help="Report folder (default RUN/report).")] = None,
    device: Annotated[str, typer.Option(help="auto, cpu or cuda.")] = "auto",
    skip_label_check: Annotated[bool, typer.Option("--skip-label-check", help=SKIP_LABEL_CHECK_HELP)] = False,
) -> None:
    """Evaluate each fold model on its held-out fold and the ensemble on each unseen part; report."""
    from gripforce.evaluation.evaluate import evaluate_run
    from gripforce.evaluation.render import terminal_lines
    from gripforce.evaluation.report import write_report
    from gripforce.runs import Run

    _note_other_pulls(data, (Run.open(run).record.pull,))
    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task("evaluating", total=None)
        ev = evaluate_run(
            run,
            data,
            device,
            progress=lambda k, n, what: bar.update(task, completed=k, total=n, description=what),
            check_labels=not skip_label_check,
        )
        bar.update(task, description="writing the report")
        written = write_report(ev, out or Run.open(run).report_dir)
    for line in terminal_lines(written.report):
        console.print(line, highlight=False, markup=False)
    for kind, path in written.paths.items():
        console.print(f"  {kind}: {path}")


@app.command("evaluate-wrench")
def evaluate_wrench_cmd(
    run: Annotated[
        Path,
        typer.Option(
            help="The run trained on the z pulls (its capacity F_z), or one model of the z, y and twist "
            "capacities (train --pull z,y,twist) alone."
        ),
    ],
    data: Annotated[
        Path, typer.Option(help="A simulated dataset of z pulls: its unseen parts' grips are scored.")
    ],
    run_y: Annotated[Path | None, typer.Option(help="The run trained with --pull y.")] = None,
    run_twist: Annotated[Path | None, typer.Option(help="The run trained with --pull twist.")] = None,
    run_lever_z: LeverRunZ = None,
    run_lever_y: LeverRunY = None,
    grips: Annotated[int, typer.Option(min=1, max=10000, help="Grips sampled from the unseen parts.")] = 100,
    directions: Annotated[int, typer.Option(min=4, max=400, help="Wrench directions per grip.")] = 20,
    centre_radius: Annotated[
        float,
        typer.Option(
            min=0, max=20, help="The friction centre's distance from the axis, at most, mm (the rule)."
        ),
    ] = CENTRE_RADIUS_MM,
    seed: Annotated[int, typer.Option(help="Seed of the grips' sample.")] = 0,
    split: Annotated[
        str, typer.Option(help="The split whose grips are scored (validation: the unseen parts).")
    ] = "validation",
    plot: Annotated[
        Path | None, typer.Option(help="Draw each source's safe / true intercepts (PNG).")
    ] = None,
    contact_map: Annotated[
        bool,
        typer.Option(
            "--contact-map",
            help="Also the surface from each grip's indentation maps (the simulator's, at the frame "
            "size), weighted to the runs' lower ends and to the true capacities (some five times the time).",
        ),
    ] = False,
    from_frames: Annotated[
        bool,
        typer.Option(
            "--from-frames",
            help="Also that surface from the maps a rig would have: each grip's frames turned into depth "
            'by photometric stereo (docs/service.md, "From the frames").',
        ),
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Score the process-wrench decision of three runs against the simulated grips' integrated
    limit surfaces, beside the same rule on the training mean, a line in F_G and the true
    capacities (docs/service.md, "The process wrench")."""
    from rich.table import Table

    from gripforce.deploy.wrench_decision import WrenchRule
    from gripforce.deploy.wrench_eval import SOURCE_NAMES, evaluate_wrench, plot_ratios

    run, run_y, run_twist = capacity_runs(run, run_y, run_twist, decides_wrench=True)
    if run_y is None or run_twist is None:
        missing = [n for n, v in (("--run-y", run_y), ("--run-twist", run_twist)) if v is None]
        raise GripforceError(
            f"{', '.join(missing)}: the decision takes the z, y and twist capacity runs (--run for z), or "
            "one model of all three as --run alone"
        )
    rule = WrenchRule(centre_radius_mm=centre_radius)
    given = {"y": run_y, "z": run, "twist": run_twist, "lever_z": run_lever_z, "lever_y": run_lever_y}
    runs = {k: v for k, v in given.items() if v is not None}  # a lever run alone: WrenchPredictor says so
    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task("grips", total=grips)
        out = evaluate_wrench(
            runs,
            data,
            rule,
            grips,
            directions,
            seed,
            split,
            progress=lambda k, n: bar.update(task, completed=k, total=n),
            contact_map=contact_map,
            from_frames=from_frames,
        )
    if plot is not None:
        err_console.print(f"wrote {plot_ratios(out, plot)}")
    if as_json:
        print(json.dumps({k: v for k, v in out.items() if k != "ratios"}, indent=2))
        return
    console.print(
        f"{out['grips']} grips of {', '.join(out['parts'])} ({out['split']}), {out['directions']} wrench "
        f"directions each; shape shrunk by {rule.shape_margin:.1%}, friction centre within "
        f"{rule.centre_radius_mm:g} mm of the axis (the true one lies beyond on {out['centres_outside']} "
        "grips)"
        + (", or within the levers' intervals (the runs and their levers)" if "lever_z" in runs else "")
        + ", "
        f"M_c at least {rule.torque_radius_mm:g} mm x the mean pull\n"
        f"true centres on these grips: |(y_c, z_c)| 95th percentile {out['centre_p95_mm']:.2f} mm, 99th "
        f"{out['centre_p99_mm']:.2f} mm; M_c / mean pull 1st percentile {out['torque_radius_p1_mm']:.2f} mm, "
        f"median {out['torque_radius_p50_mm']:.2f} mm"
        + (
            ""
            if out["map_margin"] is None
            else f"\non the contact maps ({out['frame'][0]}x{out['frame'][1]}, the simulator's): the surface "
            f"from them shrunk by {out['map_margin']:.1%}, no centre assumed"
        )
        + (
            ""
            if out["frame_map_margin"] is None
            else f"\non the frames' maps ({out['frame'][0]}x{out['frame'][1]}, photometric stereo): the "
            f"surface from them shrunk by {out['frame_map_margin']:.1%}, no centre assumed"
        ),
        highlight=False,
    )
    table = Table(title="the wrench decision against the integrated limit surface")
    for col in (
        "capacities from",
        "PROCEED beyond the surface",
        "worst overreach",
        "median share permitted",
        "grips permitting nothing",
    ):
        table.add_column(col)
    for s in out["scores"]:
        table.add_row(
            SOURCE_NAMES[s["source"]],
            f"{s['unsafe_share']:.1%}",
            f"{s['worst_over']:+.1%}",
            f"{s['median_usable']:.1%}",
            f"{s['nothing_share']:.1%}",
        )
    console.print(table)
    table = Table(title="each capacity (and lever) against the simulated truth, on the same grips")
    for col in (
        "capacity",
        "true mean",
        "RMSE: the runs",
        "the training mean",
        "a line in F_G (ratio)",
        "label noise floor",
    ):
        table.add_column(col)
    for name, c in out["components"].items():
        d = unit_digits(c["unit"])
        u = c["unit"]
        table.add_row(
            name,
            f"{c['truth_mean']:.{d}f} {u}",
            f"{c['rmse_models']:.{d}f} {u}",
            f"{c['rmse_constant']:.{d}f} {u}",
            f"{c['rmse_fg_line']:.{d}f} {u} ({c['rmse_models'] / c['rmse_fg_line']:.2f})",
            "none labelled" if c["noise_floor"] is None else f"± {c['noise_floor']:.{d}f} {u}",
        )
    console.print(table)


@report_app.command("compare")
def report_compare(
    runs: Annotated[list[Path], typer.Argument(help="Run folders, each evaluated (RUN/report/report.json).")],
    out: Annotated[
        Path | None, typer.Option(help="Also write it to this file: .md (Markdown) or .html (a page).")
    ] = None,
) -> None:
    """Set evaluated runs side by side: A ± P per unseen part, RMSE, baselines, noise floor, configs."""
    from gripforce.evaluation.report import compare_runs
    from gripforce.runs import Run

    if out is not None and out.suffix not in (".md", ".html"):
        raise GripforceError(f"--out {out}: must end in .md or .html")
    names = [run.name for run in runs]
    labels = [
        n if names.count(n) == 1 else str(run) for n, run in zip(names, runs)
    ]  # two runs of one name: their paths
    cmp = compare_runs([(label, Run.open(run).report()) for label, run in zip(labels, runs)])
    console.print(_rich_table(cmp.table, f"runs compared (A ± P and RMSE in {cmp.unit})"))
    for v in cmp.verdicts:
        console.print(f"- {v.text}", highlight=False, markup=False)
    if cmp.configs is not None:
        console.print(_rich_table(cmp.configs, "where the runs' configs differ"))
    if out is not None:
        out.write_text(cmp.markdown() if out.suffix == ".md" else cmp.html())
        console.print(f"wrote {out}")


def _rich_table(table: RenderTable, title: str) -> Table:
    """A rendered table (gripforce.evaluation.render.Table) on the terminal."""
    out = Table(*table.header, title=title)
    for r in table.rows:
        out.add_row(*r)
    return out
