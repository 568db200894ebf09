"""``gripforce bench train``: training samples per second with the real loader (cache on disk,
DataLoader, normalisation per batch) against in-memory tensors of the same shape."""

from __future__ import annotations

import functools
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import DataLoader

from gripforce.data.cache import build_cache
from gripforce.data.preprocess import PreprocessSpec, normalize_batch
from gripforce.data.store import Dataset
from gripforce.models import create_model
from gripforce.training.sam import make_optimizer, training_step
from gripforce.training.trainer import PairRows

__all__ = ["bench_train", "bench_dataset"]


def bench_dataset(root: Path, size: tuple[int, int], trials: int = 64) -> Path:
    """A small simulated dataset at ``size`` for the benchmark (made once per folder)."""
    from gripforce.experiment.campaign import Campaign, SimulatedRigConfig
    from gripforce.experiment.runner import run_campaign

    if not Dataset.exists(root):
        camp = Campaign(
            name="bench", rig=SimulatedRigConfig(image_size=size), sample={"train": trials, "validation": 1}
        )
        run_campaign(camp, root)
    return root


def _steps(model, opt, batches, device, bf16: bool) -> tuple[int, float]:
    """Train on every batch; returns (samples trained on, seconds taken)."""
    t0 = time.perf_counter()
    n = 0
    for x_fn, y in batches:
        x = x_fn()
        y = y.to(device)
        training_step(model, opt, functools.partial(_loss, model, device, bf16, x, y))
        n += y.shape[0]
    return n, time.perf_counter() - t0


def _loss(
    model: torch.nn.Module, device: torch.device, bf16: bool, x: torch.Tensor, y: torch.Tensor
) -> torch.Tensor:
    with torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
        p = model(x)
    return torch.nn.functional.mse_loss(p.float(), y)


def bench_train(
    models: list[str],
    size: tuple[int, int],
    batch: int = 16,
    steps: int = 6,
    sam: bool = True,
    bf16: bool = False,
    data: Path | None = None,
    device: str = "cpu",
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Per model: training samples per second through the real loader and from in-memory tensors;
    each row is also given to ``progress`` as it is measured."""
    dev = torch.device(device)
    with tempfile.TemporaryDirectory() as tmp:
        root = data or bench_dataset(Path(tmp) / "ds", size, trials=batch * steps)
        with Dataset.open(root) as ds:
            cache = build_cache(ds, size)
        rows = np.arange(min(len(cache.ids), batch * steps))
        spec = PreprocessSpec(input_size=size)
        rows_out = []
        for name in models:
            torch.manual_seed(0)
            model = create_model(name, input_size=size).to(dev).train()
            opt = make_optimizer(model, 0.1, 0.9, 0.0, sam, 0.05)
            loader = DataLoader(PairRows(cache, rows), batch_size=batch, shuffle=True)
            warm = next(iter(loader))
            warm_x = functools.partial(normalize_batch, warm[0].to(dev), spec)
            _steps(model, opt, [(warm_x, warm[-1])], dev, bf16)  # warm-up
            real_n, real_s = _steps(
                model,
                opt,
                ((lambda p=p: normalize_batch(p.to(dev), spec), y) for p, *_, y in loader),
                dev,
                bf16,
            )
            x = torch.randn(batch, 2, 3, size[1], size[0], device=dev)
            y = torch.rand(batch)
            mem_n, mem_s = _steps(model, opt, [(lambda x=x: x, y)] * max(1, len(loader)), dev, bf16)
            real, mem = real_n / real_s, mem_n / mem_s
            rows_out.append(
                {
                    "model": name,
                    "size": f"{size[0]}x{size[1]}",
                    "batch": batch,
                    "sam": sam,
                    "bf16": bf16,
                    "device": str(dev),
                    "loader_samples": real_n,
                    "loader_s": real_s,
                    "loader_samples_per_s": real,
                    "in_memory_samples": mem_n,
                    "in_memory_s": mem_s,
                    "in_memory_samples_per_s": mem,
                    "loader_share": real / mem,
                }
            )
            if progress is not None:
                progress(rows_out[-1])
        return rows_out
