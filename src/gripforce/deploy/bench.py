"""``gripforce bench predict``: latency of one decision from two raw frames (resize, normalise,
every member, the decision), PyTorch against ONNX Runtime, per ensemble size."""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from gripforce.data.preprocess import PreprocessSpec
from gripforce.deploy.decision import decide
from gripforce.deploy.export import export_onnx
from gripforce.deploy.predictor import Predictor
from gripforce.labels import LabelParams
from gripforce.models import create_model
from gripforce.training.checkpoint import checkpoint_info, save_checkpoint

__all__ = ["bench_predict", "synthetic_run"]


def synthetic_run(root: Path, model: str, input_size: tuple[int, int], members: int, frame_size: tuple[int, int],
                  model_args: dict[str, Any] | None = None) -> Path:
    """A run folder of untrained members (latency does not depend on the weights)."""
    root.mkdir(parents=True, exist_ok=True)
    spec = PreprocessSpec(input_size=input_size)
    args = {"input_size": list(input_size), "theta": False, **(model_args or {})}
    for k in range(members):
        torch.manual_seed(k)
        net = create_model(model, **args)
        (root / f"fold-{k}").mkdir(exist_ok=True)
        info = checkpoint_info(model, args, spec, False, LabelParams(), "0" * 64, {"model": model}, k, {})
        save_checkpoint(root / f"fold-{k}" / "model.pt", net, info)
    (root / "run.json").write_text(json.dumps({"image_size": list(frame_size), "config": {"input_size": list(input_size)}}))
    return root


def _scratch_copy(run: Path, folder: Path) -> Path:
    """A throw-away copy of a run's metadata and fold models, so the benchmark's ONNX export
    never touches the run itself."""
    folder.mkdir(parents=True)
    for name in ("run.json", "cv.json"):
        if (run / name).is_file():
            shutil.copy2(run / name, folder / name)
    for model in run.glob("fold-*/model.pt"):
        (folder / model.parent.name).mkdir()
        shutil.copy2(model, folder / model.parent.name / "model.pt")
    return folder


def _time(pred: Predictor, frames: tuple[np.ndarray, np.ndarray], n: int) -> dict[str, float]:
    for _ in range(3):
        pred.predict(*frames, 0.0, 40.0, "face")
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        decide(pred.predict(*frames, 0.0, 40.0, "face"), 10.0)
        times.append(time.perf_counter() - t0)
    ms = np.array(times) * 1e3
    return {"p50_ms": float(np.percentile(ms, 50)), "p99_ms": float(np.percentile(ms, 99)), "mean_ms": float(ms.mean())}


def bench_predict(model: str = "resnet18", input_size: tuple[int, int] = (128, 96), members: list[int] | None = None,
                  frame_size: tuple[int, int] = (640, 480), repeats: int = 50, run: Path | None = None,
                  model_args: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    rng = np.random.default_rng(0)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for m in members or [1, 3, 10]:
            folder = (_scratch_copy(run, Path(tmp) / f"m{m}") if run is not None
                      else synthetic_run(Path(tmp) / f"m{m}", model, input_size, m, frame_size, model_args))
            torch_pred = Predictor.load(folder, "torch", members=m)
            frames = tuple(rng.integers(0, 256, (torch_pred.frame_size[1], torch_pred.frame_size[0], 3), dtype=np.uint8)
                           for _ in range(2))
            onnx_file = Path(tmp) / f"m{m}.onnx"
            export_onnx(folder, m, out=onnx_file)
            onnx_file.rename(folder / "model.onnx")  # a scratch folder: the user's run is never written
            onnx_pred = Predictor.load(folder, "onnx")
            t = _time(torch_pred, frames, repeats)
            o = _time(onnx_pred, frames, repeats)
            rows.append({"model": torch_pred.info["arch"], "input_size": f"{torch_pred.spec.input_size[0]}x{torch_pred.spec.input_size[1]}",
                         "frame_size": f"{torch_pred.frame_size[0]}x{torch_pred.frame_size[1]}", "members": m,
                         "torch": t, "onnx": o, "threads": torch.get_num_threads()})
    return rows
