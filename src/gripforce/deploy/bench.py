"""``gripforce bench predict``: latency of one decision from two raw frames (resize, normalise,
every member, the decision), PyTorch against ONNX Runtime, per ensemble size."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from gripforce.data.preprocess import PreprocessSpec, resize_pair
from gripforce.deploy.export import export_onnx
from gripforce.deploy.predictor import Predictor
from gripforce.deploy.quantize import quantize_graph
from gripforce.deploy.variants import FAST_VARIANTS, random_frames, time_decisions, variant_file
from gripforce.errors import GripforceError
from gripforce.labels import LabelParams
from gripforce.models import create_model
from gripforce.runs import Run, RunRecord
from gripforce.runs.checkpoint import checkpoint_info, save_checkpoint

__all__ = ["bench_predict", "bench_variants", "bench_wrench", "synthetic_run"]


def synthetic_run(
    root: Path,
    model: str,
    input_size: tuple[int, int],
    members: int,
    frame_size: tuple[int, int],
    model_args: dict[str, Any] | None = None,
) -> Path:
    """A run folder of untrained members (latency does not depend on the weights)."""
    run = Run(root)
    spec = PreprocessSpec(input_size=input_size)
    args = {"input_size": list(input_size), "theta": False, **(model_args or {})}
    run.write_record(
        RunRecord(
            config={"model": model, "input_size": list(input_size)},
            image_size=frame_size,
            preprocess=spec.model_dump(mode="json"),
        )
    )
    for k in range(members):
        torch.manual_seed(k)
        net = create_model(model, **args)
        files = run.fold(k)
        files.folder.mkdir(exist_ok=True)
        info = checkpoint_info(model, args, spec, False, LabelParams(), "0" * 64, {"model": model}, k, {})
        save_checkpoint(files.checkpoint, net, info)
    return root


def _scratch_copy(run: Path, folder: Path) -> Path:
    """A throw-away copy of a run's metadata and fold models, so the benchmark's ONNX export
    never touches the run itself."""
    source, copy = Run.open(run), Run(folder)
    copy.write_record(source.record)
    cv = source.cv()
    if cv is not None:
        copy.write_cv(cv)
    for k in source.trained_folds():
        copy.fold(k).folder.mkdir()
        shutil.copy2(source.fold(k).checkpoint, copy.fold(k).checkpoint)
    return folder


def _percentiles(ms: np.ndarray) -> dict[str, float]:
    return {
        "calls": int(ms.size),
        "min_ms": float(ms.min()),
        "p50_ms": float(np.percentile(ms, 50)),
        "p99_ms": float(np.percentile(ms, 99)),
        "mean_ms": float(ms.mean()),
    }


_time = time_decisions


def bench_predict(
    model: str = "resnet18",
    input_size: tuple[int, int] = (128, 96),
    members: list[int] | None = None,
    frame_size: tuple[int, int] = (640, 480),
    repeats: int = 50,
    run: Path | None = None,
    model_args: dict[str, Any] | None = None,
    device: str = "cpu",
    progress: Callable[[int, int, str], None] | None = None,
    int8: bool = False,
) -> list[dict[str, Any]]:
    """Per ensemble size: one decision's latency on PyTorch (on ``device``) and on ONNX Runtime
    (CPU), and a fresh process's start-up on each; ``progress(done, total, what)`` hears of
    each ensemble size as it starts and ends. With ``int8`` (untrained members only), also the
    ONNX graph quantised as ``export --variant int8`` quantises it, calibrated on random frames
    (its speed does not depend on what it was calibrated on; its accuracy is another matter)."""
    if int8 and run is not None:
        raise GripforceError(
            "int8 with a run: its int8 variant is calibrated on its training frames; make it with "
            "'gripforce export --run RUN --variant int8' and bench the run"
        )
    rng = np.random.default_rng(0)
    rows = []
    sizes = members or [1, 3, 10]
    if run is not None:  # a run has as many members as it has fold models: larger sizes are clamped to that
        have = len(Run.open(run).trained_folds())
        sizes = sorted({min(m, have) for m in sizes})
    with tempfile.TemporaryDirectory() as tmp:
        for i, m in enumerate(sizes):
            if progress is not None:
                progress(i, len(sizes), f"{m} member{'s' if m > 1 else ''}: export, time, start-up")
            folder = (
                _scratch_copy(run, Path(tmp) / f"m{m}")
                if run is not None
                else synthetic_run(Path(tmp) / f"m{m}", model, input_size, m, frame_size, model_args)
            )
            torch_pred = Predictor.load(folder, "torch", members=m, device=device)
            frames = tuple(
                rng.integers(0, 256, (torch_pred.frame_size[1], torch_pred.frame_size[0], 3), dtype=np.uint8)
                for _ in range(2)
            )
            onnx_file = Path(tmp) / f"m{m}.onnx"
            export_onnx(folder, m, out=onnx_file)
            onnx_file.rename(Run(folder).onnx_path)  # a scratch folder: the user's run is never written
            onnx_pred = Predictor.load(folder, "onnx")
            t = _time(torch_pred, frames, repeats)
            o = _time(onnx_pred, frames, repeats)
            q = None
            if int8:
                w, h = onnx_pred.spec.input_size
                calibration = (
                    {"pairs": rng.integers(0, 256, (4, 2, h, w, 3), dtype=np.uint8)} for _ in range(8)
                )
                quantize_graph(Run(folder).onnx_path, Run(folder).int8_path, calibration)
                q = _time(Predictor.load(folder, variant="int8", force=True), frames, repeats)
            rows.append(
                {
                    "model": torch_pred.info["arch"],
                    "input_size": f"{torch_pred.spec.input_size[0]}x{torch_pred.spec.input_size[1]}",
                    "frame_size": f"{torch_pred.frame_size[0]}x{torch_pred.frame_size[1]}",
                    "members": m,
                    "device": device,
                    "torch": {**t, "start_s": start_up_s(folder, "torch")},
                    "onnx": {**o, "start_s": start_up_s(folder, "onnx")},
                    **({"int8": q} if q is not None else {}),
                    "resize": _resize_time(frames, tuple(onnx_pred.spec.input_size), repeats),
                    "threads": torch.get_num_threads(),
                }
            )
    return rows


def start_up_s(run: Path, backend: str, variant: str = "ensemble") -> float:
    """Seconds a fresh Python process takes to import the predictor, load ``run`` on
    ``backend`` (its ``variant``) and make its first decision: what a rig PC waits for after a
    restart."""
    code = (
        "import sys, numpy as np; from gripforce.deploy.predictor import Predictor; "
        "p = Predictor.load(sys.argv[1], sys.argv[2], variant=sys.argv[3], force=True); w, h = p.frame_size; "
        "f = np.zeros((h, w, 3), np.uint8); p.predict(f, f, 0.0 if p.theta else None, 40.0, 'face')"
    )
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-c", code, str(run), backend, variant], check=True, timeout=300, capture_output=True
    )
    return time.perf_counter() - t0


def _resize_time(
    frames: tuple[np.ndarray, np.ndarray], size: tuple[int, int], repeats: int
) -> dict[str, float]:
    """The preprocessing alone: the area resize of the two raw frames to the model's input (the
    normalisation runs inside the graph)."""
    for _ in range(3):
        resize_pair(*frames, size)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        resize_pair(*frames, size)
        times.append(time.perf_counter() - t0)
    return _percentiles(np.array(times) * 1e3)


def bench_variants(
    run: Path, repeats: int = 50, progress: Callable[[int, int, str], None] | None = None
) -> list[dict[str, Any]]:
    """The run's ensemble (PyTorch, and ONNX Runtime where exported) and each fast variant it has,
    timed in this one process on the same frames (one decision from two raw frames, and a fresh
    process's start-up), and the preprocessing on its own: each input size's resize of the two
    raw frames (the normalisation runs inside each graph). The run is only read."""
    folder = Run.open(run)
    entries = [("ensemble", "torch")]
    if folder.onnx_path.is_file():
        entries.append(("ensemble", "onnx"))
    entries += [(v, "onnx") for v in FAST_VARIANTS if variant_file(folder, v).is_file()]
    w, h = folder.record.frame_size
    frames = random_frames((w, h))
    rows: list[dict[str, Any]] = []
    sizes: dict[tuple[int, int], None] = {}
    for i, (variant, backend) in enumerate(entries):
        if progress is not None:
            progress(i, len(entries), f"{variant} on {backend}")
        pred = Predictor.load(folder.root, backend, variant=variant, force=True)  # type: ignore[arg-type]
        sizes[tuple(pred.spec.input_size)] = None  # type: ignore[index]
        rows.append(
            {
                "what": variant,
                "backend": pred.backend,
                "model": pred.info["arch"],
                "members": pred.members,
                "input_size": f"{pred.spec.input_size[0]}x{pred.spec.input_size[1]}",
                "frame_size": f"{w}x{h}",
                **time_decisions(pred, frames, repeats),
                "start_s": start_up_s(folder.root, backend, variant),
            }
        )
    for size in sizes:
        rows.append(
            {
                "what": "preprocessing: resize of the two raw frames",
                "backend": "opencv",
                "model": "",
                "members": 0,
                "input_size": f"{size[0]}x{size[1]}",
                "frame_size": f"{w}x{h}",
                **_resize_time(frames, size, repeats),
                "start_s": None,
            }
        )
    if progress is not None:
        progress(len(entries), len(entries), "done")
    return rows


BENCH_WRENCH = (2.0, 5.0, 0.01)
"""The process wrench (F_y N, F_z N, M_x N m) ``bench_wrench`` decides on: its cost does not
depend on it."""


def bench_wrench(
    runs: Mapping[str, Path],
    repeats: int = 50,
    progress: Callable[[int, int, str], None] | None = None,
) -> list[dict[str, Any]]:
    """A decision on a process wrench timed from two raw frames, the three capacity runs (and the
    lever runs, where given) each loaded as ``predict --wrench`` loads it (each its fastest
    variant that holds), all in this one process on the same frames: each run's own prediction
    alone, then the whole decision (every run's prediction and ``decide_wrench``). The runs are
    only read."""
    from gripforce.deploy.wrench_decision import WrenchPredictor, WrenchRule, decide_wrench

    wp = WrenchPredictor.load(runs)
    w, h = wp.frame_size
    frames = random_frames((w, h))
    rows: list[dict[str, Any]] = []
    steps = len(wp.predictors) + 1
    for i, (name, pred) in enumerate(wp.predictors.items()):
        if progress is not None:
            progress(i, steps, f"the {name} run")
        rows.append(
            {
                "what": f"{name} run alone",
                "run": str(pred.run),
                "backend": pred.backend,
                "members": pred.members,
                "input_size": f"{pred.spec.input_size[0]}x{pred.spec.input_size[1]}",
                "frame_size": f"{w}x{h}",
                **time_decisions(pred, frames, repeats),
            }
        )
    if progress is not None:
        progress(steps - 1, steps, "the wrench decision")
    preds = wp.predictors.values()
    grip = (
        0.0 if any(p.theta for p in preds) else None,
        40.0 if any(p.grip_force for p in preds) else None,
        "face" if any(p.surface for p in preds) else None,
    )
    rule = WrenchRule()
    for _ in range(3):
        decide_wrench(wp.predict(*frames, *grip), BENCH_WRENCH, rule)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        decide_wrench(wp.predict(*frames, *grip), BENCH_WRENCH, rule)
        times.append(time.perf_counter() - t0)
    rows.append(
        {
            "what": f"the wrench decision ({len(wp.predictors)} runs)",
            "run": "",
            "backend": "",
            "members": sum(p.members for p in preds),
            "input_size": "",
            "frame_size": f"{w}x{h}",
            **_percentiles(np.array(times) * 1e3),
        }
    )
    if progress is not None:
        progress(steps, steps, "done")
    return rows
