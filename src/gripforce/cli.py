"""The ``gripforce`` command: one subcommand per workflow step.

Errors a user can cause are printed as one ``error:`` message (no traceback) with exit code 1.
A step this release does not implement yet says so and exits with code 3.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from gripforce import __version__
from gripforce.errors import GripforceError, NotBuiltError

EXIT_ERROR = 1
EXIT_NOT_BUILT = 3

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


@contextmanager
def _null() -> Iterator[None]:
    yield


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


def _campaign_path(name: str) -> Path:
    from importlib import resources

    path = Path(name)
    if path.is_file():
        return path
    shipped = resources.files("gripforce.campaigns") / f"{name}.yaml"
    if shipped.is_file():
        return Path(str(shipped))
    raise GripforceError(f"campaign {name!r}: no such file, and no shipped campaign of that name (shipped: quick, paper)")


@app.command()
def acquire(
    campaign: Annotated[str, typer.Argument(help="Campaign YAML file, or a shipped campaign: quick, paper.")],
    out: Annotated[Path, typer.Option(help="Dataset folder (created, or resumed).")],
    limit: Annotated[int | None, typer.Option(min=1, help="Record at most this many new trials.")] = None,
    shard: Annotated[str | None, typer.Option(help="Run shard i of n (i/n): every n-th trial of the plan.")] = None,
) -> None:
    """Run a pull campaign (the paper's steps 1-5 per grip configuration); rerun to resume."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from gripforce.experiment.campaign import Campaign, parse_shard
    from gripforce.experiment.runner import run_campaign

    cfg = Campaign.load(_campaign_path(campaign))
    shard_i_n = parse_shard(shard)
    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[part]}"),
               TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn())
    with Progress(*columns, console=err_console) as bar:
        task = bar.add_task("acquiring", total=None, part="")

        def progress(trial, status, k, total):
            bar.update(task, completed=k, total=total, part=f"{trial.grip.part} {trial.grip.face} F_G={trial.grip.grip_force_n:g} N")

        report = run_campaign(cfg, out, limit=limit, shard=shard_i_n, progress=progress)
    rec = report.recorded
    console.print(
        f"{cfg.name}: {report.planned} trials planned in shard {shard_i_n[0]}/{shard_i_n[1]}, {report.already_done} already recorded; "
        f"recorded {sum(rec.values())} now: {rec['ok']} ok, {rec['no-slip-before-cap']} censored, {rec['failed']} failed -> {out}"
    )
    for line in report.faults[:10]:
        err_console.print(f"  fault: {line}", highlight=False, markup=False)
    if report.stopped_early:
        raise GripforceError(f"campaign stopped early: {report.stopped_early}")


@data_app.command("merge")
def data_merge(
    out: Annotated[Path, typer.Argument(help="New dataset folder.")],
    shards: Annotated[list[Path], typer.Argument(help="Shard dataset folders of one campaign.")],
) -> None:
    """Join dataset shards of one campaign into one dataset; refuses overlapping or inconsistent shards."""
    from rich.progress import Progress

    from gripforce.data.merge import merge_datasets

    with Progress(console=err_console, transient=True) as bar:
        task = bar.add_task("merging", total=None)
        n = merge_datasets(out, shards, progress=lambda k: bar.advance(task, k))
    console.print(f"merged {len(shards)} shards: {n} trials -> {out}")


@plot_app.command("trial")
def plot_trial(
    dataset: Annotated[Path, typer.Argument(help="Dataset folder.")],
    trial_id: Annotated[int, typer.Argument(help="Trial id.")],
    out: Annotated[Path | None, typer.Option(help="PNG file (default: trial-ID.png here).")] = None,
) -> None:
    """Plot one trial's pull: F_des, F_z, the epsilon band, T_slip and F_max."""
    from gripforce.data.store import Dataset
    from gripforce.experiment.plots import plot_trial as draw

    with Dataset.open(dataset) as ds:
        path = draw(ds, trial_id, out or Path(f"trial-{trial_id}.png"))
    console.print(f"wrote {path}")


@app.command()
def train(
    data: Annotated[Path, typer.Option(help="Dataset folder.")],
    out: Annotated[Path, typer.Option(help="Run folder (created, or resumed).")],
    model: Annotated[str | None, typer.Option(help="snn or resnet18 (default: the config's, else snn).")] = None,
    theta: Annotated[bool | None, typer.Option("--theta/--no-theta", help="Give the model theta as an input.")] = None,
    folds: Annotated[int | None, typer.Option(help="K of K-fold cross-validation (default 10).")] = None,
    config: Annotated[Path | None, typer.Option(help="Training config YAML (TrainConfig fields).")] = None,
    epochs: Annotated[int | None, typer.Option(help="Epochs per fold.")] = None,
    input_size: Annotated[str | None, typer.Option(help="Model input WxH.")] = None,
    fold: Annotated[list[int] | None, typer.Option(help="Train only these folds (repeatable; to spread folds over machines).")] = None,
    bf16: Annotated[bool | None, typer.Option("--bf16/--no-bf16", help="bfloat16 autocast.")] = None,
    device: Annotated[str | None, typer.Option(help="auto, cpu or cuda.")] = None,
    max_trials: Annotated[int | None, typer.Option(help="Use at most this many training trials.")] = None,
) -> None:
    """Train the SNN or the ResNet-18 with K-fold cross-validation on the training parts.

    Several GPUs: torchrun --nproc_per_node N -m gripforce.cli train ...
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from gripforce.config import load_config, parse_config
    from gripforce.sim.snapshot import parse_size
    from gripforce.training.config import TrainConfig
    from gripforce.training.run import train_run

    base = load_config(TrainConfig, config).model_dump() if config else {}
    flags = {"model": model, "theta": theta, "folds": folds, "epochs": epochs, "bf16": bf16, "device": device,
             "max_trials": max_trials, "input_size": parse_size(input_size) if input_size else None}
    cfg = parse_config(TrainConfig, {**base, **{k: v for k, v in flags.items() if v is not None}}, source="gripforce train")
    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, console=err_console, transient=True) as bar:
        cache_task = bar.add_task(f"caching {cfg.input_size[0]}x{cfg.input_size[1]}", total=None)
        batch_task = bar.add_task("training", total=None, visible=False)

        def on_epoch(r):
            mark = " *" if r.best else ""
            bar.console.print(f"fold {r.fold + 1}/{cfg.folds} epoch {r.epoch + 1}/{r.epochs}: train loss {r.train_loss:.4f}, "
                              f"held-out MSE {r.held_mse:.4f}, A ± P = {r.accuracy_n:+.2f} ± {r.precision_n:.2f} N{mark}")

        result = train_run(
            data, cfg, out, only_folds=fold, on_epoch=on_epoch,
            on_batch=lambda b, n: bar.update(batch_task, completed=b, total=n, visible=True),
            on_cache=lambda k, n: bar.update(cache_task, completed=k, total=n),
        )
    if result.get("trials"):
        c = result["constant_predictor"]
        console.print(f"{cfg.model}: cross-validated over {result['trials']} training trials ({len(result['folds_done'])} folds): "
                      f"A ± P = {result['accuracy_n']:+.2f} ± {result['precision_n']:.2f} N "
                      f"(constant predictor: ± {c['precision_n']:.2f} N) -> {out}")


@app.command()
def tune(
    data: Annotated[Path, typer.Option(help="Dataset folder.")],
    trials: Annotated[int, typer.Option(min=1, help="Trials this worker runs.")],
    model: Annotated[str, typer.Option(help="snn or resnet18 (ignored when --space names one).")] = "snn",
    storage: Annotated[str, typer.Option(help="Optuna storage URL: SQLite (default) or PostgreSQL, shared by every worker.")] = "sqlite:///gripforce-tune.sqlite",
    study: Annotated[str | None, typer.Option(help="Study name (default: model and dataset fingerprint).")] = None,
    space: Annotated[Path | None, typer.Option(help="Search space YAML (default: the built-in space, docs/tuning.md).")] = None,
    out: Annotated[Path | None, typer.Option(help="Best training config YAML (default best-MODEL.yaml).")] = None,
    seed: Annotated[int | None, typer.Option(help="Sampler seed.")] = None,
    device: Annotated[str, typer.Option(help="auto, cpu or cuda.")] = "auto",
) -> None:
    """Hyperband search over a declared space; writes the best config for gripforce train --config."""
    from gripforce.config import dump_config, load_config
    from gripforce.data.store import Dataset
    from gripforce.training.tune import SearchSpace, config_from_params, default_space, run_search, summarize_study

    sp = load_config(SearchSpace, space) if space else default_space(model)
    with Dataset.open(data) as ds:
        name = study or f"{sp.model}-{ds.fingerprint()[:8]}"
    done = run_search(data, sp, trials, storage, name, device, seed,
                      on_epoch=lambda n, e, v: err_console.print(f"trial {n} epoch {e}/{sp.max_epochs}: CV RMSE {v:.2f} N"))
    summary = summarize_study(done, sp)
    best = summary["best"][0]
    target = out or Path(f"best-{sp.model}.yaml")
    dump_config(config_from_params(best["params"], sp), target)
    (target.with_suffix(".summary.json")).write_text(json.dumps(summary, indent=1))
    table = Table("trial", "CV RMSE (N)", "parameters", title=f"study {name}: {summary['trials']} trials, "
                  f"{summary['complete']} complete, {summary['pruned']} pruned, {summary['failed']} failed, "
                  f"{len(summary['workers'])} workers")
    for b in summary["best"]:
        table.add_row(str(b["number"]), f"{b['cv_rmse_n']:.2f}", ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
                                                                       for k, v in b["params"].items()))
    console.print(table)
    if "importance" in summary:
        console.print("importance: " + ", ".join(f"{k} {v:.2f}" for k, v in summary["importance"].items()))
    console.print(f"best config -> {target} (gripforce train --data {data} --config {target} --out RUN); "
                  f"summary -> {target.with_suffix('.summary.json')}")


@app.command()
def evaluate(
    run: Annotated[Path, typer.Option(help="Training run folder.")],
    data: Annotated[Path, typer.Option(help="Dataset: the run's own (held-out folds and unseen parts) or another.")],
    out: Annotated[Path | None, typer.Option(help="Report folder (default RUN/report).")] = None,
    device: Annotated[str, typer.Option(help="auto, cpu or cuda.")] = "auto",
) -> None:
    """Evaluate each fold model on its held-out fold and the ensemble on each unseen part; write the report."""
    from gripforce.evaluation.evaluate import evaluate_run
    from gripforce.evaluation.report import write_report

    with console.status("evaluating"):
        ev = evaluate_run(run, data, device)
        paths = write_report(ev, out or run / "report")
    report = json.loads(paths["json"].read_text())
    for name, s in report["splits"].items():
        c = s["constant_predictor"]
        line = (f"{name}: {s['trials']} trials, A ± P = {s['accuracy_n']:+.2f} ± {s['precision_n']:.2f} N "
                f"(constant predictor {c['accuracy_n']:+.2f} ± {c['precision_n']:.2f} N)")
        if "label_noise_floor" in s:
            line += f", noise floor ± {s['label_noise_floor']['precision_n']:.2f} N"
        console.print(line)
    for kind, path in paths.items():
        console.print(f"  {kind}: {path}")


@report_app.command("compare")
def report_compare(
    runs: Annotated[list[Path], typer.Argument(help="Run folders, each evaluated (RUN/report/report.json).")],
    out: Annotated[Path | None, typer.Option(help="Also write the table to this Markdown file.")] = None,
) -> None:
    """Set evaluated runs side by side (SNN against ResNet-18, with and without theta)."""
    from gripforce.evaluation.report import compare_runs

    reports = []
    for run in runs:
        path = run / "report" / "report.json"
        if not path.is_file():
            raise GripforceError(f"{run}: no evaluation ({path} is missing); run gripforce evaluate --run {run} --data DIR first")
        reports.append((run.name, json.loads(path.read_text())))
    table = compare_runs(reports)
    console.print(table, markup=False, highlight=False)
    if out is not None:
        out.write_text(table)
        console.print(f"wrote {out}")


def _read_png(path: Path) -> "numpy.ndarray":  # noqa: F821 (numpy is imported lazily)
    from gripforce.data.images import read_png

    return read_png(path, str(path.parent))


@app.command()
def predict(
    run: Annotated[Path, typer.Option(help="Training run folder.")],
    left: Annotated[Path, typer.Argument(help="Left jaw's frame (PNG).")],
    right: Annotated[Path, typer.Argument(help="Right jaw's frame (PNG).")],
    theta: Annotated[float | None, typer.Option(help="Grip rotation theta, degrees (for models that take it).")] = None,
    required_force: Annotated[float | None, typer.Option(help="Force the next step needs, N: gives PROCEED or REGRIP.")] = None,
    margin: Annotated[float, typer.Option(help="Safety margin below the interval's lower end, N.")] = 2.0,
    backend: Annotated[str, typer.Option(help="torch, onnx or auto.")] = "auto",
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Predict the permitted force of one grip from its two frames, and decide."""
    from gripforce.deploy.decision import DecisionRule, decide
    from gripforce.deploy.predictor import Predictor

    if backend not in ("torch", "onnx", "auto"):
        raise GripforceError(f"--backend {backend!r}: must be torch, onnx or auto")
    pred = Predictor.load(run, backend)  # type: ignore[arg-type]
    p = pred.predict(_read_png(left), _read_png(right), theta)
    out = {"prediction": p.to_dict()}
    if required_force is not None:
        out["decision"] = decide(p, required_force, DecisionRule(margin_n=margin)).to_dict()
    if as_json:
        print(json.dumps(out, indent=2))
        return
    console.print(f"permitted force {p.force_n:.1f} N, interval {p.lower_n:.1f} .. {p.upper_n:.1f} N "
                  f"({pred.members} members, spread {p.spread_n:.2f} N, {p.backend})")
    if "decision" in out:
        d = out["decision"]
        console.print(f"{d['action']}: {d['reason']}")


@app.command()
def export(
    run: Annotated[Path, typer.Option(help="Training run folder.")],
    format: Annotated[str, typer.Option("--format", help="onnx")] = "onnx",
    members: Annotated[int | None, typer.Option(help="Export only the first N fold models.")] = None,
) -> None:
    """Export a run's fold ensemble as one ONNX graph (checked against PyTorch within 1e-5)."""
    from gripforce.deploy.export import export_onnx

    if format != "onnx":
        raise GripforceError(f"--format {format!r}: only onnx is supported")
    path, diff = export_onnx(run, members)
    console.print(f"wrote {path} (largest difference to PyTorch {diff:.1e})")


@app.command()
def serve(
    run: Annotated[Path, typer.Option(help="Training run folder.")],
    host: Annotated[str, typer.Option(help="Address to listen on (loopback by default).")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="Port.")] = 8000,
    token: Annotated[str | None, typer.Option(envvar="GRIPFORCE_TOKEN", help="Require this bearer token (or $GRIPFORCE_TOKEN).")] = None,
    backend: Annotated[str, typer.Option(help="torch, onnx or auto.")] = "auto",
    members: Annotated[int | None, typer.Option(help="Serve only the first N fold models (torch backend).")] = None,
    margin: Annotated[float, typer.Option(help="Decision safety margin, N.")] = 2.0,
    max_body_mb: Annotated[float, typer.Option(help="Largest request body, MB.")] = 8.0,
) -> None:
    """Serve grip decisions over HTTP (FastAPI); OpenAPI at /docs."""
    import uvicorn

    from gripforce.deploy.decision import DecisionRule
    from gripforce.deploy.predictor import Predictor
    from gripforce.deploy.service import create_app

    if host not in ("127.0.0.1", "localhost", "::1") and token is None:
        err_console.print(f"warning: serving on {host} without a token: anyone who reaches it can query the model")
    pred = Predictor.load(run, backend, members=members)  # type: ignore[arg-type]
    app = create_app(pred, token, int(max_body_mb * 1024 * 1024), DecisionRule(margin_n=margin))
    uvicorn.run(app, host=host, port=port, log_level="info")


@bench_app.command("sim")
def bench_sim(
    size: Annotated[list[str] | None, typer.Option(help="Image sizes WxH (repeatable); default 640x480 and 160x120.")] = None,
    trials: Annotated[int, typer.Option(min=1, help="Trials per setting.")] = 4,
    batch: Annotated[int, typer.Option(min=1, help="Trials per batched taxim call.")] = 8,
    no_shadow_only: Annotated[bool, typer.Option("--no-shadow-only", help="Skip the (slow) shadow settings.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Simulated trials per second (two images plus the pull), per image size, with and without shadows."""
    from gripforce.sim.bench import bench_sim as run
    from gripforce.sim.snapshot import parse_size

    sizes = [parse_size(s) for s in (size or ["640x480", "160x120"])]
    shadows = (False,) if no_shadow_only else (False, True)
    with console.status("benchmarking the simulated rig") if not as_json else _null():
        rows = run(sizes, trials=trials, batch=batch, shadows=shadows)
    if as_json:
        print(json.dumps(rows, indent=2))
        return
    table = Table("size", "shadow", "grip ms", "render pair ms", "pull ms", "trials/s",
                  f"render pair ms (batch {batch})", "trials/s batched", title="simulated rig, one CPU process")
    for r in rows:
        table.add_row(r["size"], str(r["shadow"]), f"{r['grip_ms']:.1f}", f"{r['render_pair_ms']:.1f}", f"{r['pull_ms']:.1f}",
                      f"{r['trials_per_s']:.2f}", f"{r['batched_render_pair_ms']:.1f}", f"{r['batched_trials_per_s']:.2f}")
    console.print(table)


@bench_app.command("train")
def bench_train(
    size: Annotated[str, typer.Option(help="Model input WxH.")] = "128x96",
    model: Annotated[list[str] | None, typer.Option(help="Models (repeatable); default both.")] = None,
    batch: Annotated[int, typer.Option(min=1)] = 16,
    steps: Annotated[int, typer.Option(min=1, help="Batches timed per setting.")] = 4,
    no_sam: Annotated[bool, typer.Option("--no-sam", help="Plain SGD instead of SAM.")] = False,
    bf16: Annotated[bool, typer.Option("--bf16", help="bfloat16 autocast.")] = False,
    data: Annotated[Path | None, typer.Option(help="A dataset to read (default: a small simulated one, made in a temp dir).")] = None,
    device: Annotated[str, typer.Option(help="cpu or cuda.")] = "cpu",
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Training samples/s: the real loader against in-memory tensors, side by side, per model."""
    from gripforce.sim.snapshot import parse_size
    from gripforce.training.bench import bench_train as run

    with console.status("benchmarking training") if not as_json else _null():
        rows = run(model or ["snn", "resnet18"], parse_size(size), batch, steps, not no_sam, bf16, data, device)
    if as_json:
        print(json.dumps(rows, indent=2))
        return
    table = Table("model", "size", "batch", "SAM", "bf16", "device", "loader samples/s", "in-memory samples/s", "loader / in-memory",
                  title="training throughput")
    for r in rows:
        table.add_row(r["model"], r["size"], str(r["batch"]), str(r["sam"]), str(r["bf16"]), r["device"],
                      f"{r['loader_samples_per_s']:.1f}", f"{r['in_memory_samples_per_s']:.1f}", f"{r['loader_share']:.2f}")
    console.print(table)


@bench_app.command("predict")
def bench_predict(
    run: Annotated[Path | None, typer.Option(help="A trained run (default: untrained members of --model).")] = None,
    model: Annotated[str, typer.Option(help="Model for the untrained default.")] = "resnet18",
    input_size: Annotated[str, typer.Option(help="Model input WxH for the untrained default.")] = "128x96",
    frame_size: Annotated[str, typer.Option(help="Raw frame WxH for the untrained default.")] = "640x480",
    members: Annotated[list[int] | None, typer.Option(help="Ensemble sizes (repeatable); default 1, 3, 10.")] = None,
    repeats: Annotated[int, typer.Option(min=5)] = 50,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Latency (p50, p99) of one decision from two raw frames: PyTorch against ONNX Runtime."""
    from gripforce.deploy.bench import bench_predict as run_bench
    from gripforce.sim.snapshot import parse_size

    with console.status("benchmarking decisions") if not as_json else _null():
        rows = run_bench(model, parse_size(input_size), members, parse_size(frame_size), repeats, run)
    if as_json:
        print(json.dumps(rows, indent=2))
        return
    table = Table("model", "input", "frames", "members", "torch p50 ms", "torch p99 ms", "onnx p50 ms", "onnx p99 ms",
                  title=f"one decision from two raw frames, {rows[0]['threads']} threads (budget: 16.7 ms, one R1.5 frame)")
    for r in rows:
        table.add_row(r["model"], r["input_size"], r["frame_size"], str(r["members"]), f"{r['torch']['p50_ms']:.1f}",
                      f"{r['torch']['p99_ms']:.1f}", f"{r['onnx']['p50_ms']:.1f}", f"{r['onnx']['p99_ms']:.1f}")
    console.print(table)


@sim_app.command("render")
def sim_render(
    out: Annotated[Path, typer.Option(help="Folder for left.png, right.png and grip.json.")],
    face: Annotated[str, typer.Option(help="Surface: face or lateral.")],
    force: Annotated[float, typer.Option(help="Grip force F_G per jaw, N.")],
    part: Annotated[str | None, typer.Option(help="Built-in part name, or a part YAML file.")] = None,
    mesh: Annotated[Path | None, typer.Option(help="A mesh file (STL, OBJ) instead of --part.")] = None,
    y: Annotated[float, typer.Option(help="Grip position y, mm.")] = 0.0,
    z: Annotated[float, typer.Option(help="Grip position z, mm.")] = 0.0,
    theta: Annotated[float, typer.Option(help="Grip rotation theta, degrees.")] = 0.0,
    size: Annotated[str, typer.Option(help="Image size WxH.")] = "640x480",
    seed: Annotated[int, typer.Option(help="Rig seed.")] = 0,
    shadow: Annotated[bool, typer.Option(help="Render taxim's shadows.")] = False,
) -> None:
    """Render one grip's image pair on the simulated rig, with its contact and slip force."""
    from gripforce.sim.config import OpticsConfig, SimConfig
    from gripforce.sim.snapshot import parse_size, render_grip, resolve_part, write_snapshot

    spec = resolve_part(part, mesh)
    cfg = SimConfig(optics=OpticsConfig(shadow=shadow))
    left, right, summary = render_grip(spec, face, y, z, theta, force, parse_size(size), seed, cfg)
    paths = write_snapshot(out, left, right, summary)
    console.print(
        f"{spec.name} {face} y={y:g} z={z:g} theta={theta:g} F_G={force:g} N: "
        f"indentation {summary['left']['indentation_mm']:.2f} / {summary['right']['indentation_mm']:.2f} mm, "
        f"contact {summary['left']['contact_area_mm2']:.1f} / {summary['right']['contact_area_mm2']:.1f} mm² (left / right), "
        f"true slip force {summary['slip_force_n']:.2f} N"
    )
    for path in paths:
        console.print(f"  wrote {path}")


@sim_app.command("census")
def sim_census(
    per_surface: Annotated[int, typer.Option(min=1, help="Random grid poses per part surface (each at 9 grip forces).")] = 30,
    seed: Annotated[int, typer.Option(help="Rig seed.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """The distribution of labels per part over the paper's grid (no images rendered)."""
    from rich.progress import Progress

    from gripforce.sim.census import FORCES, census
    from gripforce.sim.parts import builtin_parts

    parts = builtin_parts()
    total = sum(len(p.faces) for p in parts.values()) * per_surface * len(FORCES)
    with Progress(console=err_console, transient=True) as bar:
        task = bar.add_task("pulling", total=total)
        result = census(parts, per_surface, seed, progress=lambda n: bar.advance(task, n))
    if as_json:
        print(json.dumps(result, indent=2))
        return
    table = Table("part", "role", "trials", "ok", "censored", "failed", "F_max p5..p95 (N)", "median", "in 0..35 N",
                  "label - truth (N)", title="labels per part, simulated rig")
    for name, r in result.items():
        q = r["f_max_percentiles_n"]
        e = r["label_error_vs_truth_n"]
        table.add_row(name, r["role"], str(r["trials"]), str(r["by_status"]["ok"]), str(r["by_status"]["no-slip-before-cap"]),
                      str(r["by_status"]["failed"]), f"{q['5']:.1f} .. {q['95']:.1f}", f"{q['50']:.1f}",
                      f"{100 * r['within_label_range']:.0f} %", f"{e['mean']:+.2f} ± {e['std']:.2f}")
    console.print(table)


@sim_app.command("gallery")
def sim_gallery(
    out: Annotated[Path, typer.Option(help="PNG file to write.")] = Path("docs/images/gallery.png"),
    force: Annotated[float, typer.Option(help="Grip force F_G, N.")] = 40.0,
    size: Annotated[str, typer.Option(help="Image size WxH.")] = "640x480",
) -> None:
    """Image pairs of every built-in part's surfaces, side by side, in one PNG."""
    from gripforce.sim.snapshot import gallery, parse_size

    path = gallery(out, force, parse_size(size))
    console.print(f"wrote {path}")


@rig_app.command("check")
def rig_check(campaign: Annotated[str, typer.Argument(help="Campaign YAML file (or a shipped campaign).")]) -> None:
    """Connect to every device of a campaign and report what is found; moves nothing."""
    from gripforce.experiment.campaign import Campaign
    from gripforce.experiment.rigcheck import check_rig

    reports = check_rig(Campaign.load(_campaign_path(campaign)))
    for r in reports:
        console.print(f"{'ok' if r.ok else 'FAULT':6s} {r.device}: {r.detail}", highlight=False, markup=False)
    if any(not r.ok for r in reports):
        raise GripforceError(f"{sum(not r.ok for r in reports)} device(s) failed the check")


@rig_app.command("snapshot")
def rig_snapshot(
    campaign: Annotated[str, typer.Argument(help="Real-rig campaign YAML file.")],
    out: Annotated[Path, typer.Option(help="Folder for left.png and right.png.")],
    raw: Annotated[bool, typer.Option(help="As the camera delivers it: to read the calibration's crop and corners.")] = False,
) -> None:
    """Save one frame from each GelSight of a campaign, calibrated or raw; moves nothing."""
    from gripforce.experiment.campaign import Campaign
    from gripforce.experiment.rigcheck import snapshot

    for path in snapshot(Campaign.load(_campaign_path(campaign)), out, raw=raw):
        console.print(f"wrote {path}", highlight=False, markup=False)


@app.command()
def demo(
    out: Annotated[Path, typer.Option(help="Folder for the data, the runs and the reports (resumed if it exists).")] = Path("demo-out"),
) -> None:
    """The main job: simulate, train both models, evaluate on unseen parts, report, export; minutes on a laptop."""
    import time

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from gripforce.demo import run_demo, summary_lines

    def progress():
        return Progress(TextColumn("      [bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                        TextColumn("{task.fields[part]}"), TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn(),
                        console=err_console, transient=True)

    t0 = time.monotonic()
    result = run_demo(out, lambda line: console.print(line, highlight=False), progress)
    console.print()
    for line in summary_lines(result):
        console.print(line, highlight=False)
    console.print()
    console.print(f"dataset        {result.data}   (gripforce data info {result.data})")
    for name, run in result.runs.items():
        console.print(f"{name:14s} {run}   report: {run / 'report' / 'report.html'}")
    console.print(f"comparison     {result.compare}")
    console.print(f"served model   {result.served} ({result.onnx.name})")
    console.print(f"               gripforce serve --run {result.served}")
    console.print(f"done in {time.monotonic() - t0:.0f} s")


def main(argv: list[str] | None = None) -> int:
    """Console entry point; returns the exit code (2 for usage errors, as click has it)."""
    try:
        app(args=argv, prog_name="gripforce", standalone_mode=True)
    except SystemExit as exc:  # standalone mode ends every run with one, usage errors included
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except NotBuiltError as exc:
        err_console.print(f"not built: {exc}", highlight=False, markup=False, soft_wrap=True)
        return EXIT_NOT_BUILT
    except GripforceError as exc:
        err_console.print(f"error: {exc}", highlight=False, markup=False, soft_wrap=True)
        return EXIT_ERROR
    return 0


if __name__ == "__main__":
    sys.exit(main())
