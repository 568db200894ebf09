"""Training one fold: SAM over SGD, MSE on normalised labels, held-out metrics in N per epoch,
the best epoch kept, resumable after a crash. Several GPUs through ``torchrun`` (DDP)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn as nn
from torch.utils.data import DataLoader, Dataset, DistributedSampler

from gripforce.data.cache import PairCache
from gripforce.data.preprocess import PreprocessSpec, normalize_batch
from gripforce.evaluation.metrics import accuracy_precision
from gripforce.labels import LabelParams
from gripforce.models import create_model
from gripforce.training.checkpoint import atomic_torch_save, checkpoint_info, save_checkpoint
from gripforce.training.config import TrainConfig
from gripforce.training.sam import make_optimizer, training_step

__all__ = ["PairRows", "EpochReport", "resolve_device", "distributed", "train_fold", "predict_rows"]


class PairRows(Dataset):
    """Rows of a :class:`PairCache` as (uint8 pair (2, h, w, 3), theta, label) samples."""

    def __init__(self, cache: PairCache, rows: np.ndarray) -> None:
        self.cache, self.rows = cache, rows

    def __len__(self) -> int:
        return int(self.rows.size)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        r = self.rows[i]
        return (torch.from_numpy(np.array(self.cache.pairs[r])), torch.tensor(self.cache.theta[r]),
                torch.tensor(self.cache.labels[r]))


@dataclass
class EpochReport:
    fold: int
    epoch: int
    epochs: int
    train_loss: float
    held_mse: float
    accuracy_n: float
    precision_n: float
    best: bool


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        from gripforce.errors import ConfigError

        raise ConfigError("device = cuda: no CUDA device is available here")
    return torch.device(name)


def distributed() -> tuple[int, int, int]:
    """(rank, world size, local rank); starts the process group under torchrun."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not torch.distributed.is_initialized():
        backend = "nccl" if torch.cuda.is_available() else "gloo"
        torch.distributed.init_process_group(backend)
    rank = int(os.environ.get("RANK", "0"))
    return rank, world, int(os.environ.get("LOCAL_RANK", "0"))


@torch.no_grad()
def predict_rows(model: nn.Module, cache: PairCache, rows: np.ndarray, spec: PreprocessSpec, device: torch.device,
                 batch_size: int = 64, bf16: bool = False) -> np.ndarray:
    """Normalised predictions for cache rows, in order."""
    model.eval()
    out = []
    for start in range(0, rows.size, batch_size):
        r = rows[start : start + batch_size]
        x = normalize_batch(torch.from_numpy(np.array(cache.pairs[r])).to(device), spec)
        theta = torch.from_numpy(cache.theta[r]).to(device)
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
            out.append(model(x, theta).float().cpu().numpy())
    return np.concatenate(out) if out else np.zeros(0, np.float32)


def _arch_args(cfg: TrainConfig) -> dict[str, Any]:
    return {"input_size": list(cfg.input_size), "theta": cfg.theta, **cfg.model_args}


def train_fold(
    cache: PairCache, train_rows: np.ndarray, held_rows: np.ndarray, cfg: TrainConfig, spec: PreprocessSpec,
    labels: LabelParams, fold: int, out: Path, on_epoch: Callable[[EpochReport], None] | None = None,
    on_batch: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Train one fold into ``out`` (``model.pt`` the best epoch, ``last.pt`` for resume,
    ``history.json``); returns the fold's summary. A finished fold is not trained again."""
    out.mkdir(parents=True, exist_ok=True)
    summary_path = out / "fold.json"
    if summary_path.is_file():
        return json.loads(summary_path.read_text())
    rank, world, local_rank = distributed()
    device = resolve_device(cfg.device)
    if device.type == "cuda" and world > 1:
        device = torch.device("cuda", local_rank)
    torch.manual_seed(cfg.seed * 1000 + fold)
    model = create_model(cfg.model, **_arch_args(cfg)).to(device)
    optimizer = make_optimizer(model, cfg.lr, cfg.momentum, cfg.weight_decay, cfg.sam, cfg.rho)
    base = optimizer.base_optimizer if hasattr(optimizer, "base_optimizer") else optimizer
    schedule = (torch.optim.lr_scheduler.CosineAnnealingLR(base, T_max=cfg.epochs) if cfg.lr_schedule == "cosine"
                else torch.optim.lr_scheduler.LambdaLR(base, lambda _: 1.0))
    history: list[dict[str, Any]] = []
    best = math.inf
    start_epoch = 0
    last = out / "last.pt"
    if last.is_file():  # resume after a crash
        state = torch.load(last, map_location=device, weights_only=False)
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        schedule.load_state_dict(state["schedule"])
        history, best, start_epoch = state["history"], state["best"], state["epoch"] + 1
        torch.set_rng_state(state["torch_rng"])
    net: nn.Module = model
    if world > 1:
        net = nn.parallel.DistributedDataParallel(model, device_ids=[local_rank] if device.type == "cuda" else None)
    data = PairRows(cache, train_rows)
    sampler = DistributedSampler(data, num_replicas=world, rank=rank, shuffle=True, seed=cfg.seed) if world > 1 else None
    info_base = dict(arch=cfg.model, arch_args=_arch_args(cfg), preprocess=spec, theta=cfg.theta, labels=labels,
                     data_fingerprint=cache.fingerprint, train_config=cfg.model_dump(mode="json"), fold=fold)
    for epoch in range(start_epoch, cfg.epochs):
        gen = torch.Generator().manual_seed(cfg.seed * 100_003 + fold * 1009 + epoch)
        if sampler is not None:
            sampler.set_epoch(epoch)
        loader = DataLoader(data, batch_size=cfg.batch_size, shuffle=sampler is None, sampler=sampler, generator=gen,
                            num_workers=cfg.workers, drop_last=len(data) > cfg.batch_size)
        net.train()
        losses = []
        for b, (pair, theta, y) in enumerate(loader):
            x = normalize_batch(pair.to(device), spec)
            theta, y = theta.to(device), y.to(device)

            def loss_fn() -> torch.Tensor:
                with torch.autocast(device.type, dtype=torch.bfloat16, enabled=cfg.bf16):
                    p = net(x, theta)
                return nn.functional.mse_loss(p.float(), y)

            losses.append(training_step(net, optimizer, loss_fn))
            if on_batch is not None:
                on_batch(b + 1, len(loader))
        schedule.step()
        if rank == 0:
            pred = predict_rows(model, cache, held_rows, spec, device, bf16=cfg.bf16)
            l = cache.labels[held_rows]
            mse = float(np.mean((pred - l) ** 2))
            a, p = accuracy_precision(l, pred, scale=labels.f_max_norm_n - labels.f_min_n)
            improved = mse < best
            record = {"epoch": epoch, "train_loss": float(np.mean(losses)), "held_mse": mse, "accuracy_n": a,
                      "precision_n": p, "lr": float(schedule.get_last_lr()[0])}
            history.append(record)
            if improved:
                best = mse
                save_checkpoint(out / "model.pt", model, checkpoint_info(**info_base, metrics=record))
            atomic_torch_save({"model": model.state_dict(), "optimizer": optimizer.state_dict(),
                               "schedule": schedule.state_dict(), "history": history, "best": best, "epoch": epoch,
                               "torch_rng": torch.get_rng_state()}, last)
            (out / "history.json").write_text(json.dumps(history, indent=1))
            if on_epoch is not None:
                on_epoch(EpochReport(fold, epoch, cfg.epochs, record["train_loss"], mse, a, p, improved))
        if world > 1:
            torch.distributed.barrier()
    best_record = min(history, key=lambda r: r["held_mse"]) if history else {}
    summary = {"fold": fold, "train_trials": int(train_rows.size), "held_trials": int(held_rows.size), "best": best_record}
    if rank == 0:
        summary_path.write_text(json.dumps(summary, indent=1))
        last.unlink(missing_ok=True)
    return summary
