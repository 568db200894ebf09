"""``bench sim|train|predict``: benchmarks that print their figures."""

from __future__ import annotations

import json
from contextlib import nullcontext
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from gripforce.cli._app import bench_app, console, progress_bar
from gripforce.cli.options import LeverRunY, LeverRunZ, TwistRun, capacity_runs, parse_size
from gripforce.errors import GripforceError


@bench_app.command("sim")
def bench_sim(
    size: Annotated[
        list[str] | None, typer.Option(help="Image sizes WxH (repeatable); default 640x480 and 160x120.")
    ] = None,
    trials: Annotated[int, typer.Option(min=1, help="Trials per setting.")] = 4,
    batch: Annotated[int, typer.Option(min=1, help="Trials per batched taxim call.")] = 8,
    no_shadow_only: Annotated[
        bool, typer.Option("--no-shadow-only", help="Skip the (slow) shadow settings.")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Simulated trials per second (two images plus the pull), per image size, with and without shadows."""
    from gripforce.experiment.simbench import bench_sim as run

    sizes = [parse_size(s, "--size", (16, 12)) for s in (size or ["640x480", "160x120"])]
    shadows = (False,) if no_shadow_only else (False, True)
    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task("benchmarking the simulated rig (settings)", total=len(sizes) * len(shadows))
        rows = run(sizes, trials=trials, batch=batch, shadows=shadows, progress=lambda _: bar.advance(task))
    if as_json:
        print(json.dumps(rows, indent=2))
        return
    table = Table(
        "size",
        "shadow",
        "grip ms",
        "render pair ms",
        "pull ms",
        "trials/s",
        f"render pair ms (batch {batch})",
        "trials/s batched",
        title="simulated rig, one CPU process",
    )
    for r in rows:
        table.add_row(
            r["size"],
            str(r["shadow"]),
            f"{r['grip_ms']:.1f}",
            f"{r['render_pair_ms']:.1f}",
            f"{r['pull_ms']:.1f}",
            f"{r['trials_per_s']:.2f}",
            f"{r['batched_render_pair_ms']:.1f}",
            f"{r['batched_trials_per_s']:.2f}",
        )
    console.print(table)


@bench_app.command("train")
def bench_train(
    input_size: Annotated[str, typer.Option(help="Model input WxH.")] = "128x96",
    model: Annotated[
        list[str] | None, typer.Option(help="Models (repeatable); default every registered one.")
    ] = None,
    batch: Annotated[int, typer.Option(min=1)] = 16,
    steps: Annotated[int, typer.Option(min=1, help="Batches timed per setting.")] = 4,
    no_sam: Annotated[bool, typer.Option("--no-sam", help="Plain SGD instead of SAM.")] = False,
    bf16: Annotated[bool, typer.Option("--bf16", help="bfloat16 autocast.")] = False,
    data: Annotated[
        Path | None,
        typer.Option(help="A dataset to read (default: a small simulated one, made in a temp dir)."),
    ] = None,
    device: Annotated[str, typer.Option(help="cpu or cuda.")] = "cpu",
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Training samples/s: the real loader against in-memory tensors, side by side, per model."""
    from gripforce.models import list_models
    from gripforce.training.bench import bench_train as run

    models = model or list_models()
    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task("benchmarking training (models)", total=len(models))
        rows = run(
            models,
            parse_size(input_size, "--input-size"),
            batch,
            steps,
            not no_sam,
            bf16,
            data,
            device,
            progress=lambda _: bar.advance(task),
        )
    if as_json:
        print(json.dumps(rows, indent=2))
        return
    table = Table(
        "model",
        "size",
        "batch",
        "SAM",
        "bf16",
        "device",
        "loader samples/s",
        "in-memory samples/s",
        "loader / in-memory",
        title="training throughput",
    )
    for r in rows:
        table.add_row(
            r["model"],
            r["size"],
            str(r["batch"]),
            str(r["sam"]),
            str(r["bf16"]),
            r["device"],
            f"{r['loader_samples_per_s']:.1f}",
            f"{r['in_memory_samples_per_s']:.1f}",
            f"{r['loader_share']:.2f}",
        )
    console.print(table)


@bench_app.command("predict")
def bench_predict(
    run: Annotated[
        Path | None, typer.Option(help="A trained run (default: untrained members of --model).")
    ] = None,
    model: Annotated[str, typer.Option(help="Model for the untrained default.")] = "resnet18",
    input_size: Annotated[str, typer.Option(help="Model input WxH for the untrained default.")] = "128x96",
    frame_size: Annotated[str, typer.Option(help="Raw frame WxH for the untrained default.")] = "640x480",
    members: Annotated[
        list[int] | None, typer.Option(help="Ensemble sizes (repeatable); default 1, 3, 10.")
    ] = None,
    repeats: Annotated[int, typer.Option(min=5)] = 50,
    device: Annotated[
        str, typer.Option(help="Where PyTorch runs: cpu or cuda (ONNX Runtime: the CPU).")
    ] = "cpu",
    int8: Annotated[
        bool,
        typer.Option(
            "--int8",
            help="Untrained members: also their ONNX graph quantised to INT8 (calibrated on random frames).",
        ),
    ] = False,
    run_y: Annotated[
        Path | None,
        typer.Option(
            help="With --run (the z run) and --run-twist: time the decision on a process wrench instead "
            "(predict --wrench), each run alone beside it."
        ),
    ] = None,
    run_twist: TwistRun = None,
    run_lever_z: LeverRunZ = None,
    run_lever_y: LeverRunY = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Latency (p50, p99) of one decision from two raw frames: PyTorch against ONNX Runtime; with
    --run, also each of the run's fast variants beside it; with the wrench decision's runs, that
    decision beside each of its runs alone (docs/service.md)."""
    from gripforce.deploy.bench import bench_predict as run_bench

    if run is not None:
        run, run_y, run_twist = capacity_runs(run, run_y, run_twist, decides_wrench=True)
    levers = {"lever_z": run_lever_z, "lever_y": run_lever_y}
    if run_y is not None or run_twist is not None or any(v is not None for v in levers.values()):
        if run is None or run_y is None or run_twist is None:
            raise GripforceError(
                "--run-y, --run-twist: the wrench decision is timed with its three capacity runs (--run for "
                "z, --run-y, --run-twist; the lever runs beside them)"
            )
        if members or int8:
            raise GripforceError(
                "--members, --int8: with the wrench decision's runs, each run is timed as predict --wrench "
                "loads it (every member, its fastest variant that holds); leave them out"
            )
        runs = {"y": run_y, "z": run, "twist": run_twist}
        _bench_wrench({**runs, **{k: v for k, v in levers.items() if v is not None}}, repeats, as_json)
        return

    with progress_bar(detail=False, transient=True) as bar:  # on stderr: --json's stdout stays clean
        task = bar.add_task("benchmarking decisions", total=None)
        rows = run_bench(
            model,
            parse_size(input_size, "--input-size"),
            members,
            parse_size(frame_size, "--frame-size"),
            repeats,
            run,
            device=device,
            progress=lambda k, n, what: bar.update(task, completed=k, total=n, description=what),
            int8=int8,
        )
    if as_json:  # with a run: its ensemble sizes and its variants, one document
        print(
            json.dumps(
                rows if run is None else {"sizes": rows, "variants": _bench_variants(run, repeats)}, indent=2
            )
        )
        return
    table = Table(
        "model",
        "input",
        "frames",
        "members",
        f"torch ({device}) p50 ms",
        "torch p99 ms",
        "onnx p50 ms",
        "onnx p99 ms",
        "torch start s",
        "onnx start s",
        *(["int8 p50 ms", "int8 p99 ms"] if int8 else []),
        "of which resize p50 ms",
        title=f"one decision from two raw frames, {rows[0]['threads']} threads (budget: 16.7 ms, one R1.5 "
        f"frame); start: a fresh process's imports, load and first decision",
    )
    for r in rows:
        table.add_row(
            r["model"],
            r["input_size"],
            r["frame_size"],
            str(r["members"]),
            f"{r['torch']['p50_ms']:.1f}",
            f"{r['torch']['p99_ms']:.1f}",
            f"{r['onnx']['p50_ms']:.1f}",
            f"{r['onnx']['p99_ms']:.1f}",
            f"{r['torch']['start_s']:.2f}",
            f"{r['onnx']['start_s']:.2f}",
            *([f"{r['int8']['p50_ms']:.1f}", f"{r['int8']['p99_ms']:.1f}"] if int8 else []),
            f"{r['resize']['p50_ms']:.2f}",
        )
    console.print(table)
    if run is not None:
        _print_variants(_bench_variants(run, repeats))


def _bench_wrench(runs: dict[str, Path], repeats: int, as_json: bool) -> None:
    """``bench predict`` with the wrench decision's runs: each run alone, then the decision."""
    from gripforce.deploy.bench import bench_wrench

    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task("the wrench decision", total=None)
        rows = bench_wrench(
            runs,
            repeats,
            progress=lambda k, n, what: bar.update(task, completed=k, total=n, description=what),
        )
    if as_json:
        print(json.dumps({"wrench": rows}, indent=2))
        return
    table = Table(
        "",
        "backend",
        "members",
        "input",
        "frames",
        "p50 ms",
        "p99 ms",
        title="a decision on a process wrench from two raw frames, each run as predict --wrench loads it, "
        "timed in one process on the same frames (budget: 16.7 ms)",
    )
    for r in rows:
        table.add_row(
            r["what"],
            r["backend"],
            str(r["members"]),
            r["input_size"],
            r["frame_size"],
            f"{r['p50_ms']:.2f}",
            f"{r['p99_ms']:.2f}",
        )
    console.print(table)


def _bench_variants(run: Path, repeats: int) -> list[dict]:
    from gripforce.deploy.bench import bench_variants

    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task("the run's variants", total=None)
        return bench_variants(
            run, repeats, progress=lambda k, n, what: bar.update(task, completed=k, total=n, description=what)
        )


def _print_variants(rows: list[dict]) -> None:
    """The run's ensemble beside each fast variant it has, and the preprocessing's share."""
    table = Table(
        "",
        "backend",
        "model",
        "members",
        "input",
        "frames",
        "p50 ms",
        "p99 ms",
        "start s",
        title="the run's ensemble and its fast variants, timed in one process on the same frames (budget: "
        "16.7 ms); preprocessing on its own",
    )
    for r in rows:
        table.add_row(
            r["what"],
            r["backend"],
            r["model"],
            str(r["members"] or ""),
            r["input_size"],
            r["frame_size"],
            f"{r['p50_ms']:.2f}",
            f"{r['p99_ms']:.2f}",
            "" if r["start_s"] is None else f"{r['start_s']:.2f}",
        )
    console.print(table)


@bench_app.command("learn")
def bench_learn(
    data: Annotated[
        Path, typer.Option(help="Dataset with training parts and unseen parts (split 'validation').")
    ],
    out: Annotated[Path, typer.Option(help="Folder for the runs, learning.json and learning.png.")],
    model: Annotated[
        str, typer.Option(help="snn or resnet18: the demo's config for it, unless --config.")
    ] = "snn",
    config: Annotated[Path | None, typer.Option(help="A training config YAML instead of the demo's.")] = None,
    sizes: Annotated[
        list[int] | None,
        typer.Option(
            "--train-trials",
            min=2,
            help="Training-set sizes, in trials (repeatable); default 300, 600, 1200, 2400.",
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """A learning curve: unseen-part RMSE at several training-set sizes, beside baselines and floor."""
    from gripforce.config import load_config
    from gripforce.demo import shipped
    from gripforce.errors import ConfigError
    from gripforce.evaluation.learning import learning_curve
    from gripforce.training.config import TrainConfig

    demos = ("snn", "resnet18")  # the models with a shipped demo config
    if config is None and model not in demos:
        raise ConfigError(
            f"--model {model!r}: no demo config for it (have: {', '.join(demos)}); give --config"
        )
    cfg = load_config(TrainConfig, config or shipped("gripforce.configs", f"demo-{model}.yaml"))
    todo = sorted(set(sizes or [300, 600, 1200, 2400]))
    with progress_bar(detail=False, transient=True) as bar:
        # every epoch of every fold of every training-set size (a resumed run's done epochs are not counted)
        task = bar.add_task("learning curve (epochs)", total=len(todo) * cfg.folds * cfg.epochs)

        def on_epoch(r) -> None:
            bar.advance(task)
            if not as_json:
                bar.console.print(
                    f"      fold {r.fold + 1}/{cfg.folds} epoch {r.epoch + 1}/{r.epochs}: "
                    f"held-out A ± P = {r.accuracy_n:+.2f} ± {r.precision_n:.2f} N",
                    highlight=False,
                )

        try:
            rows = learning_curve(
                data,
                cfg,
                todo,
                out,
                say=(lambda _: None) if as_json else bar.console.print,
                on_epoch=on_epoch,
            )
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
    if as_json:
        print(json.dumps(rows, indent=2))
        return
    names = rows[0]["baseline_names"]
    table = Table(
        "training trials",
        f"{cfg.model} RMSE [N]",
        *(f"{w} [N]" for w in names.values()),
        "label noise floor [N]",
        f"{cfg.model} / line in F_G",
        title=f"learning curve on {rows[0]['unseen_trials']} unseen-part trials",
    )
    for r in rows:
        floor = r["noise_floor_rmse_n"]
        table.add_row(
            str(r["trials"]),
            f"{r['rmse_n']:.2f}",
            *(f"{r['baselines'][b]:.2f}" for b in names),
            f"{floor:.2f}" if floor is not None else "n/a",
            f"{r['rmse_n'] / r['baselines']['fg_line']:.2f}",
        )
    console.print(table)
    console.print(f"plot: {out / 'learning.png'}")


@bench_app.command("units")
def bench_units(
    run: Annotated[Path, typer.Option(help="Training run folder (of a simulated dataset).")],
    out: Annotated[Path, typer.Option(help="Folder for the other units' recordings (resumed).")],
    campaign: Annotated[
        str, typer.Option(help="The campaign that recorded the run's dataset: a name (demo) or a YAML file.")
    ] = "demo",
    unit_seeds: Annotated[
        list[int] | None,
        typer.Option("--unit-seed", help="Seeds of the other units (repeatable); default 1001, 1002, 1003."),
    ] = None,
    sensor: Annotated[
        str, typer.Option(help="With --campaign demo: the sensor 'gripforce demo --sensor' recorded with.")
    ] = "gelsight_r15",
    sensor_units: Annotated[
        int,
        typer.Option(
            min=1, max=64, help="With --campaign demo: the units 'gripforce demo --sensor-units' drew."
        ),
    ] = 1,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """A run's unseen-part RMSE on sensor units it never saw, beside its own unit's and the baselines."""
    from gripforce.cli.options import campaign_path
    from gripforce.demo import campaign_overrides
    from gripforce.errors import ConfigError
    from gripforce.evaluation.units import units_bench
    from gripforce.experiment.campaign import Campaign

    camp = Campaign.load(campaign_path(campaign))
    overrides = campaign_overrides(sensor, sensor_units)
    if overrides is not None:
        if campaign != "demo":
            raise ConfigError("--sensor, --sensor-units: they name the demo's variants; give --campaign demo")
        source = camp.source
        camp = Campaign.model_validate({**camp.model_dump(), **overrides})
        camp.source = source
    seeds = unit_seeds or [1001, 1002, 1003]
    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task("recording on other units", total=None)
        rows = units_bench(
            run,
            camp,
            seeds,
            out,
            say=(lambda _: None) if as_json else bar.console.print,
            progress=lambda k, n: bar.update(task, completed=k, total=n),
        )
    if as_json:
        print(json.dumps(rows, indent=2))
        return
    names = rows[0]["baseline_names"]
    own = rows[0]["rmse_n"]
    table = Table(
        "sensor unit",
        "RMSE [N]",
        "/ own unit",
        *(f"{w} [N]" for w in names.values()),
        "label noise floor [N]",
        title=f"{run} on {rows[0]['trials']} unseen-part trials, per sensor unit",
    )
    for r in rows:
        floor = r["noise_floor_rmse_n"]
        table.add_row(
            r["unit"],
            f"{r['rmse_n']:.2f}",
            f"{r['rmse_n'] / own:.2f}",
            *(f"{r['baselines'][b]:.2f}" for b in names),
            f"{floor:.2f}" if floor is not None else "n/a",
        )
    console.print(table)
    worst = max(r["rmse_n"] for r in rows[1:]) / own
    console.print(f"worst unit it never saw: {worst:.2f}x its own unit's RMSE (goal: at most 1.15x)")


@bench_app.command("calibrate")
def bench_calibrate(
    run: Annotated[Path, typer.Option(help="Training run folder.")],
    data: Annotated[
        Path, typer.Option(help="Dataset whose unseen parts (split 'validation') are calibrated.")
    ],
    pulls: Annotated[
        list[int] | None,
        typer.Option("--pulls", min=0, help="Calibration pulls K (repeatable); default 0, 3, 10, 30."),
    ] = None,
    draws: Annotated[int, typer.Option(min=1, help="Random sets of K pulls averaged per K.")] = 200,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Per unseen part: |A| and P on its other pulls after K calibration pulls (gripforce calibrate)."""
    from gripforce.evaluation.calibrate_part import calibration_curve

    with console.status("predicting the unseen parts' pulls") if not as_json else nullcontext():
        rows = calibration_curve(run, data, tuple(sorted(set(pulls or [0, 3, 10, 30]))), draws)
    if as_json:
        print(json.dumps(rows, indent=2))
        return
    table = Table(
        "part",
        "K pulls",
        "scored pulls",
        "|A| N",
        "P N",
        "scale",
        title=f"calibration, mean of {draws} draws of K pulls",
    )
    for r in rows:
        table.add_row(
            r["part"],
            str(r["pulls"]),
            str(r["scored_pulls"]),
            f"{r['abs_accuracy_n']:.2f}",
            f"{r['precision_n']:.2f}",
            f"{r['scale']:.3f}",
        )
    console.print(table)


@bench_app.command("export")
def bench_export(
    data: Annotated[
        Path, typer.Option(help="The dataset to export (a small one: it is exported three times).")
    ],
    limit: Annotated[
        int | None, typer.Option(min=1, help="Export only its first N trials (a copy is made).")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """The LeRobot export's time a frame: gripforce's fast path (each image file embedded once, a
    constant image's statistics from one decode), then lerobot's own per-frame code, then the fast
    path again, in one run (the import of lerobot not counted); and whether the exports are equal."""
    import tempfile
    import time

    from gripforce.data.lerobot_format import _lerobot, export_differences, export_lerobot
    from gripforce.data.merge import first_trials

    _lerobot()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        source = data
        if limit is not None:
            source = first_trials(data, Path(tmp) / "source", limit)
        for k, fast in enumerate((True, False, True)):
            name = "gripforce's" if fast else "lerobot's own"
            start = time.perf_counter()
            with console.status(f"exporting ({name} per-episode code)"):
                report = export_lerobot(source, Path(tmp) / f"out{k}", fast=fast)
            seconds = time.perf_counter() - start
            rows.append(
                {
                    "per_episode_code": name,
                    "episodes": report.episodes,
                    "frames": report.frames,
                    "seconds": seconds,
                    "ms_per_frame": seconds / max(report.frames, 1) * 1000.0,
                }
            )
        differences = export_differences(Path(tmp) / "out0", Path(tmp) / "out1")
    if as_json:
        print(json.dumps({"runs": rows, "differences": differences}, indent=2))
        return
    table = Table(
        "per-episode code", "episodes", "frames", "s", "ms a frame", title=f"LeRobot export of {data}"
    )
    for r in rows:
        table.add_row(
            r["per_episode_code"],
            str(r["episodes"]),
            str(r["frames"]),
            f"{r['seconds']:.1f}",
            f"{r['ms_per_frame']:.2f}",
        )
    console.print(table)
    if differences:
        console.print("the exports differ: " + "; ".join(differences), highlight=False)
    else:
        console.print(
            "the exports are equal: every data and episode table, stats.json, info.json and the tasks",
            highlight=False,
        )
