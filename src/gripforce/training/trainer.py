"""Training one fold: SAM over SGD, MSE on normalised labels, held-out metrics in N per epoch,
the best epoch kept, resumable after a crash. Several GPUs through ``torchrun`` (DDP)."""

from __future__ import annotations

import functools
import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
import torch.nn as nn
from torch.utils.data import DataLoader, Dataset, DistributedSampler

from gripforce.baselines import fit_coefficients
from gripforce.data.cache import PairCache
from gripforce.data.preprocess import PreprocessSpec, normalize_batch
from gripforce.errors import ConfigError
from gripforce.labels import LabelParams
from gripforce.legacy import migrate_prior
from gripforce.metrics import accuracy_precision
from gripforce.models import create_model
from gripforce.runs import FoldFiles, Run
from gripforce.runs.checkpoint import atomic_torch_save, checkpoint_info, load_checkpoint, save_checkpoint
from gripforce.training.config import TrainConfig
from gripforce.training.sam import make_optimizer, training_step

__all__ = [
    "PairRows",
    "EpochReport",
    "FoldTrainer",
    "lr_factor",
    "resolve_device",
    "distributed",
    "train_fold",
    "predict_rows",
    "own_output",
    "prior_coefficients",
]


class PairRows(Dataset):
    """Rows of a :class:`PairCache` as (uint8 pair (2, h, w, 3), theta, grip force, lateral, head,
    label) samples; ``head`` is the output the label is for (0 for a model of one pull)."""

    def __init__(self, cache: PairCache, rows: np.ndarray) -> None:
        self.cache, self.rows = cache, rows

    def __len__(self) -> int:
        return int(self.rows.size)

    def __getitem__(
        self, i: int
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        r = self.rows[i]
        heads = self.cache.heads
        return (
            torch.from_numpy(np.array(self.cache.pairs[r])),
            torch.tensor(self.cache.theta[r]),
            torch.tensor(self.cache.grip_force_n[r]),
            torch.tensor(float(self.cache.lateral[r])),
            torch.tensor(0 if heads is None else int(heads[r])),
            torch.tensor(self.cache.labels[r]),
        )


def own_output(p: torch.Tensor, head: torch.Tensor) -> torch.Tensor:
    """Each row's own output: ``p`` itself (B,) for a model of one pull, else column ``head`` of
    (B, K)."""
    return p if p.dim() == 1 else p.gather(1, head.to(p.device).long()[:, None]).squeeze(1)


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
    """This epoch is the one kept so far (chosen on the inner validation split, or the last)."""
    select_mse: float | None = None
    """MSE on the inner validation split that chooses the epoch; None for selection 'last'."""
    row: dict[str, Any] = field(default_factory=dict)
    """The epoch's whole history record (RMSE in N, the learning rate, ...), for loggers."""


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
def predict_rows(
    model: nn.Module,
    cache: PairCache,
    rows: np.ndarray,
    spec: PreprocessSpec,
    device: torch.device,
    batch_size: int = 64,
    bf16: bool = False,
) -> np.ndarray:
    """Normalised predictions for cache rows, in order; for a model of several pulls, each row's
    prediction for its own pull (``cache.heads``)."""
    model.eval()
    out = []
    for start in range(0, rows.size, batch_size):
        r = rows[start : start + batch_size]
        x = normalize_batch(torch.from_numpy(np.array(cache.pairs[r])).to(device), spec)
        theta = torch.from_numpy(cache.theta[r]).to(device)
        force = torch.from_numpy(cache.grip_force_n[r]).to(device)
        lateral = torch.from_numpy(cache.lateral[r].astype(np.float32)).to(device)
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
            p = model(x, theta, force, lateral).float()
        if p.dim() == 2:
            if cache.heads is None:
                raise ConfigError(
                    f"a model of {p.shape[1]} pulls' capacities predicts a cache of one pull: use one of its "
                    "outputs (the run's heads/<pull>)"
                )
            p = own_output(p, torch.from_numpy(cache.heads[r]))
        out.append(p.cpu().numpy())
    return np.concatenate(out) if out else np.zeros(0, np.float32)


class FoldTrainer:
    """One fold's model, optimiser and schedule, stepped an epoch at a time (used by
    :func:`train_fold` and by the hyperband search)."""

    def __init__(
        self,
        cache: PairCache,
        train_rows: np.ndarray,
        held_rows: np.ndarray,
        cfg: TrainConfig,
        spec: PreprocessSpec,
        labels: LabelParams,
        fold: int,
        device: torch.device,
    ) -> None:
        self.cache, self.held_rows, self.cfg, self.spec, self.labels, self.fold = (
            cache,
            held_rows,
            cfg,
            spec,
            labels,
            fold,
        )
        self.device = device
        self.rank, self.world, local_rank = distributed()
        torch.manual_seed(cfg.seed * 1000 + fold)
        self.model = create_model(cfg.model, **cfg.arch_args()).to(device)
        if (
            cfg.init_run is not None
        ):  # fine-tuning: the init run's fold model, checked to be this architecture
            self.model.load_state_dict(initial_model(cfg, fold).state_dict())
            if cfg.freeze_encoder:
                for name, p in self.model.named_parameters():
                    p.requires_grad_(name.startswith("interpreter."))
        if cfg.prior != "none":  # the baseline the model corrects, fitted on the trials it trains on
            self.model.interpreter.prior.copy_(
                prior_coefficients(cfg.prior, cache, train_rows, len(cfg.pulls))
            )
        self.optimizer = make_optimizer(
            self.model, cfg.lr, cfg.momentum, cfg.weight_decay, cfg.sam, cfg.rho, cfg.optimizer
        )
        self.net: nn.Module = self.model
        if self.world > 1:
            self.net = nn.parallel.DistributedDataParallel(
                self.model, device_ids=[local_rank] if device.type == "cuda" else None
            )
        self.data = PairRows(cache, train_rows)
        self.sampler = (
            DistributedSampler(
                self.data, num_replicas=self.world, rank=self.rank, shuffle=True, seed=cfg.seed
            )
            if self.world > 1
            else None
        )
        n = len(self.sampler) if self.sampler is not None else len(self.data)
        self.drop_last = len(self.data) > cfg.batch_size
        self.steps_per_epoch = max(
            1, n // cfg.batch_size if self.drop_last else math.ceil(n / cfg.batch_size)
        )
        base = self.optimizer.base_optimizer if hasattr(self.optimizer, "base_optimizer") else self.optimizer
        self.schedule = torch.optim.lr_scheduler.LambdaLR(
            base, lambda step: lr_factor(step / self.steps_per_epoch, cfg)
        )
        self.ema = (
            torch.optim.swa_utils.AveragedModel(
                self.model,
                multi_avg_fn=torch.optim.swa_utils.get_ema_multi_avg_fn(cfg.ema_decay),
                use_buffers=True,
            )
            if cfg.ema_decay is not None
            else None
        )

    @property
    def scored_model(self) -> nn.Module:
        """The model that is scored, kept and exported: the weight average when there is one."""
        return self.ema.module if self.ema is not None else self.model

    def state_dict(self) -> dict[str, Any]:
        return {
            "model": self.model.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "schedule": self.schedule.state_dict(),
            "torch_rng": torch.get_rng_state(),
            "ema": self.ema.state_dict() if self.ema is not None else None,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.model.load_state_dict(state["model"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.schedule.load_state_dict(state["schedule"])
        if self.ema is not None:
            self.ema.load_state_dict(state["ema"])
        torch.set_rng_state(state["torch_rng"])

    def train_epoch(self, epoch: int, on_batch: Callable[[int, int], None] | None = None) -> float:
        """One pass over the fold's training rows; returns the mean training loss."""
        cfg, device = self.cfg, self.device
        gen = torch.Generator().manual_seed(cfg.seed * 100_003 + self.fold * 1009 + epoch)
        if self.sampler is not None:
            self.sampler.set_epoch(epoch)
        loader = DataLoader(
            self.data,
            batch_size=cfg.batch_size,
            shuffle=self.sampler is None,
            sampler=self.sampler,
            generator=gen,
            num_workers=cfg.workers,
            drop_last=self.drop_last,
        )
        self.net.train()
        losses = []
        for b, (pair, theta, force, lateral, head, y) in enumerate(loader):
            x = normalize_batch(pair.to(device), self.spec)
            theta, force, lateral, y = theta.to(device), force.to(device), lateral.to(device), y.to(device)

            loss_fn = functools.partial(self._loss, device, x, theta, force, lateral, head.to(device), y)
            losses.append(training_step(self.net, self.optimizer, loss_fn, cfg.grad_clip_norm))
            self.schedule.step()
            if self.ema is not None:
                self.ema.update_parameters(self.model)
            if on_batch is not None:
                on_batch(b + 1, len(loader))
        return float(np.mean(losses))

    def _loss(
        self,
        device: torch.device,
        x: torch.Tensor,
        theta: torch.Tensor,
        force: torch.Tensor,
        lateral: torch.Tensor,
        head: torch.Tensor,
        y: torch.Tensor,
    ) -> torch.Tensor:
        """The batch's MSE on the normalised labels, each row's on its own pull's output (SAM calls
        it twice a step)."""
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=self.cfg.bf16):
            p = self.net(x, theta, force, lateral)
        return nn.functional.mse_loss(own_output(p.float(), head), y)

    def evaluate(self, rows: np.ndarray | None = None) -> dict[str, float]:
        """MSE (normalised), A and P and RMSE in N on ``rows`` (default: the held-out rows)."""
        rows = self.held_rows if rows is None else rows
        pred = predict_rows(self.scored_model, self.cache, rows, self.spec, self.device, bf16=self.cfg.bf16)
        lab = self.cache.labels[rows]
        scale = self.labels.scale_n
        mse = float(np.mean((pred - lab) ** 2))
        a, p = accuracy_precision(lab, pred, scale=scale)
        return {"held_mse": mse, "accuracy_n": a, "precision_n": p, "rmse_n": math.sqrt(mse) * scale}


def prior_coefficients(prior: str, cache: PairCache, rows: np.ndarray, outputs: int = 1) -> torch.Tensor:
    """The baseline ``prior`` a model corrects, fitted on ``rows``: (k,) for one output, (K, k)
    with a row per output fitted on that output's rows alone (``cache.heads``)."""
    if outputs == 1:
        coef = fit_coefficients(prior, cache.features(rows), cache.labels[rows])
        return torch.as_tensor(coef, dtype=torch.float32)
    if cache.heads is None:
        raise ConfigError(f"a model of {outputs} outputs trains on a cache of several pulls' rows")
    own = [rows[cache.heads[rows] == k] for k in range(outputs)]
    return torch.stack(
        [
            torch.as_tensor(fit_coefficients(prior, cache.features(r), cache.labels[r]), dtype=torch.float32)
            for r in own
        ]
    )


def lr_factor(epoch: float, cfg: TrainConfig) -> float:
    """The learning rate over ``cfg.lr`` at (fractional) ``epoch``: a linear warm-up from 1 %
    over ``warmup_epochs``, times the schedule (constant, or cosine to zero over ``epochs``)."""
    warm = 1.0 if cfg.warmup_epochs <= 0 else min(1.0, 0.01 + 0.99 * epoch / cfg.warmup_epochs)
    main = (
        0.5 * (1.0 + math.cos(math.pi * min(epoch, cfg.epochs) / cfg.epochs))
        if cfg.lr_schedule == "cosine"
        else 1.0
    )
    return warm * main


def initial_model(cfg: TrainConfig, fold: int) -> nn.Module:
    """The model fold ``fold`` of a fine-tuning run starts from: the init run's fold
    ``fold`` (modulo its folds), refused with a clear error when it is another architecture."""
    source = Run.open(cfg.init_run)
    folds = source.trained_folds()
    if not folds:
        raise ConfigError(f"init_run {cfg.init_run}: no trained fold models to start from")
    model, info = load_checkpoint(source.fold(folds[fold % len(folds)]).checkpoint)
    if info["arch"] != cfg.model:
        raise ConfigError(f"init_run {cfg.init_run}: a {info['arch']} run; this config trains {cfg.model}")
    have, want = migrate_prior(info["arch_args"]), cfg.arch_args()
    differ = sorted(k for k in set(want) | set(have) if want.get(k) != have.get(k))
    if differ:
        shown = "; ".join(f"{k} {have.get(k)!r} there, {want.get(k)!r} here" for k in differ)
        raise ConfigError(f"init_run {cfg.init_run}: another architecture ({shown})")
    return model


def train_fold(
    cache: PairCache,
    train_rows: np.ndarray,
    held_rows: np.ndarray,
    cfg: TrainConfig,
    spec: PreprocessSpec,
    labels: LabelParams,
    fold: int,
    files: FoldFiles,
    on_epoch: Callable[[EpochReport], None] | None = None,
    on_batch: Callable[[int, int], None] | None = None,
    select_rows: np.ndarray | None = None,
) -> dict[str, Any]:
    """Train one fold on ``train_rows`` into ``files`` (the kept epoch's checkpoint, the last
    epoch's state for resume, the history); returns the fold's summary. A finished fold is not trained
    again.

    The kept epoch is the one with the lowest MSE on ``select_rows`` (an inner validation split
    of the fold's training trials), or the last epoch when ``select_rows`` is None. The held-out
    rows are scored every epoch for the history, and never decide anything."""
    files.folder.mkdir(parents=True, exist_ok=True)
    summary_path = files.summary
    if summary_path.is_file():
        return json.loads(summary_path.read_text())
    _, world, local_rank = distributed()
    device = resolve_device(cfg.device)
    if device.type == "cuda" and world > 1:
        device = torch.device("cuda", local_rank)
    trainer = FoldTrainer(cache, train_rows, held_rows, cfg, spec, labels, fold, device)
    history: list[dict[str, Any]] = []
    best = math.inf
    start_epoch = 0
    last = files.last
    if last.is_file():  # resume after a crash
        state = torch.load(last, map_location=device, weights_only=False)
        trainer.load_state_dict(state)
        history, best, start_epoch = state["history"], state["best"], state["epoch"] + 1
    info_base = dict(
        arch=cfg.model,
        arch_args=cfg.arch_args(),
        preprocess=spec,
        **cfg.inputs,
        labels=labels,
        data_fingerprint=cache.fingerprint,
        train_config=cfg.model_dump(mode="json"),
        fold=fold,
    )
    for epoch in range(start_epoch, cfg.epochs):
        loss = trainer.train_epoch(epoch, on_batch)
        if trainer.rank == 0:
            scores = trainer.evaluate()
            select_mse = (
                trainer.evaluate(select_rows)["held_mse"] if select_rows is not None else -float(epoch)
            )
            improved = select_mse < best
            inner = select_mse if select_rows is not None else None
            record = {
                "epoch": epoch,
                "train_loss": loss,
                **scores,
                "select_mse": inner,
                "select_rmse_n": math.sqrt(inner) * labels.scale_n if inner is not None else None,
                "lr": float(trainer.schedule.get_last_lr()[0]),
            }
            history.append(record)
            if improved:
                best = select_mse
                save_checkpoint(
                    files.checkpoint, trainer.scored_model, checkpoint_info(**info_base, metrics=record)
                )
            atomic_torch_save(
                {**trainer.state_dict(), "history": history, "best": best, "epoch": epoch}, last
            )
            files.write_history(history)
            if on_epoch is not None:
                on_epoch(
                    EpochReport(
                        fold,
                        epoch,
                        cfg.epochs,
                        loss,
                        scores["held_mse"],
                        scores["accuracy_n"],
                        scores["precision_n"],
                        improved,
                        record["select_mse"],
                        record,
                    )
                )
        if world > 1:
            torch.distributed.barrier()
    kept = (
        (min(history, key=lambda r: r["select_mse"]) if select_rows is not None else history[-1])
        if history
        else {}
    )
    summary = {
        "fold": fold,
        "train_trials": int(train_rows.size),
        "held_trials": int(held_rows.size),
        "selection": "inner" if select_rows is not None else "last",
        "select_trials": cache.ids[select_rows].tolist() if select_rows is not None else [],
        "best": kept,
    }
    if trainer.rank == 0:
        summary_path.write_text(json.dumps(summary, indent=1))
        last.unlink(missing_ok=True)
    return summary
