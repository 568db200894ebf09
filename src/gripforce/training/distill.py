"""``gripforce distill``: a small student trained on a run's fold ensemble, so that one pass
gives the force and the interval the ensemble gives in K (docs/service.md, "Fast variants").

The teacher is the run's ensemble: on each of the run's training trials its members'
predictions give a mean and a spread (their std). The student (:class:`~gripforce.models.
student.StudentNet`) learns both from the same frames and grip parameters: MSE on the mean,
plus ``spread_weight`` times MSE on the spread (normalised label units). It never sees a
label, and never an unseen part: the check that decides whether it may serve
(:func:`gripforce.deploy.variants.check_variant`) is the only place it meets them.

On a training trial K-1 of the K members trained on it and one did not, so the spread the
student learns there is that mixture's; on an unseen part none did. On a simulated dataset the
student may also learn from fresh simulated grips of the training parts (``sim_grips``,
:mod:`gripforce.training.fresh_grips`), which no member has seen and the teacher labels. A
share of the training trials (``holdout``) is kept from the student to say how far it lies
from its teacher on trials it did not learn from.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field

from gripforce.config import ConfigModel, Seed, positive, within
from gripforce.errors import GripforceError
from gripforce.runs import Run
from gripforce.training.fresh_grips import GripBatch, fresh_grips
from gripforce.wrench import quantity_unit, unit_digits

__all__ = ["DistillConfig", "distill_run"]


class DistillConfig(ConfigModel):
    """How a student is distilled from a run's ensemble."""

    input_size: tuple[positive(int), positive(int)] | None = Field(
        None, description="The student's input (width, height), px; None: the teacher's."
    )
    dense: tuple[positive(int), ...] = Field(
        (256, 128, 64, 32), description="The student's dense head (the SNN's interpreter) widths."
    )
    epochs: within(1, 10_000, int) = Field(
        30, description="Passes over the run's training trials (and fresh grips, where there are any)."
    )
    batch_size: within(1, 4096, int) = 32
    lr: within(1e-6, 1.0) = Field(1e-3, description="AdamW's learning rate, falling along a cosine.")
    spread_weight: within(0.0, 1e4) = Field(
        1.0,
        description="Weight of the spread's MSE beside the mean's. 1: at 10 the demo's student lay twice as "
        "far from its teacher's mean on held-out training trials (docs/service.md, 'How the student's "
        "settings were chosen').",
    )
    holdout: within(0.0, 0.5) = Field(
        0.1,
        description="Share of the run's training trials kept from the student to measure, epoch by epoch, "
        "how far it lies from its teacher on trials it did not learn from (never an unseen part: those "
        "decide whether it may serve).",
    )
    sim_grips: within(0, 1_000_000, int) = Field(
        0,
        description="Fresh simulated grips of the training parts (simulated datasets only) the teacher "
        "labels for the student beside the training trials. 0: at equal steps they did not bring the demo's "
        "student nearer its teacher, on held-out trials or on held-out fresh grips (docs/service.md).",
    )
    seed: Seed = 0


def _teacher(folder: Run, grips: Any) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """The ensemble's mean and spread (normalised) on a batch of grips, and its first member's info."""
    from gripforce.data.preprocess import PreprocessSpec
    from gripforce.training.trainer import predict_rows, resolve_device

    models, infos = folder.load_models()
    spec = PreprocessSpec.model_validate(infos[0]["preprocess"])
    dev = resolve_device("cpu")
    rows = np.arange(grips.pairs.shape[0])
    member = np.stack([predict_rows(m, grips, rows, spec, dev) for m in models])  # type: ignore[arg-type]
    spread = member.std(0) if len(models) > 1 else np.zeros(rows.size, np.float32)
    return member.mean(0).astype(np.float32), spread.astype(np.float32), infos[0]


def distill_run(
    run: Path,
    cfg: DistillConfig | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> Path:
    """Train the student on the run's training trials and write ``RUN/distilled/`` (its
    checkpoint ``student.pt`` and ``distill.json``); returns the checkpoint's path. Its ONNX
    graph is the deploy layer's (:func:`gripforce.deploy.export.export_student`)."""
    import torch
    import torch.nn as nn

    from gripforce.baselines import fit_coefficients
    from gripforce.data.cache import build_cache
    from gripforce.data.preprocess import PreprocessSpec, normalize_batch
    from gripforce.data.store import Dataset
    from gripforce.labels import LabelParams
    from gripforce.models.student import STUDENT_ARCH, StudentNet
    from gripforce.runs.checkpoint import atomic_torch_save, checkpoint_info

    cfg = cfg or DistillConfig()
    folder = Run.open(run)
    record = folder.record
    data = Path(record.dataset)
    if not data.is_dir():
        raise GripforceError(
            f"{folder.root}: its training dataset {record.dataset or '(none recorded)'} is not here: a "
            "student learns from the frames its teacher was trained on"
        )
    t_size = tuple(PreprocessSpec.model_validate(record.preprocess).input_size)
    s_size = tuple(cfg.input_size or t_size)
    with Dataset.open(data) as ds:
        along = {"pull": record.pull, "target": record.target}
        t_cache = build_cache(ds, t_size, **along)  # type: ignore[arg-type]
        s_cache = t_cache if s_size == t_size else build_cache(ds, s_size, **along)  # type: ignore[arg-type]
    if t_cache.fingerprint != record.data_fingerprint:
        raise GripforceError(
            f"{data}: changed since {folder.root} was trained on it (its fingerprint differs): a student "
            "learns from the frames its teacher was trained on"
        )
    row_of = {int(t): r for r, t in enumerate(t_cache.ids)}
    rows = np.array(
        sorted(row_of[int(t)] for f in record.fold_trials for t in f if int(t) in row_of), np.int64
    )
    if rows.size == 0:
        raise GripforceError(f"{folder.root}: records no training trials to distil on")
    gen = np.random.default_rng(cfg.seed)
    held = np.sort(gen.choice(rows, int(round(cfg.holdout * rows.size)), replace=False))
    fit_rows = np.setdiff1d(rows, held)
    simulated = t_cache.true_labels.size > 0 and bool(np.isfinite(t_cache.true_labels).all())
    n_sim = cfg.sim_grips
    if n_sim and not simulated:
        raise GripforceError(
            f"{data}: recorded on a real rig: sim_grips must be 0 (fresh grips are simulated)"
        )
    steps = cfg.epochs + 2
    tell = progress or (lambda done, total, what: None)
    sizes = list(dict.fromkeys([t_size, s_size]))
    fresh = {}
    if n_sim:
        tell(0, steps, f"rendering {n_sim} fresh simulated grips")
        fresh = fresh_grips(data, n_sim, sizes, cfg.seed)  # type: ignore[arg-type]
    tell(1, steps, f"the teacher on {fit_rows.size + held.size} training trials and {n_sim} fresh grips")

    def batch(cache: Any, r: np.ndarray) -> GripBatch:
        return GripBatch(np.asarray(cache.pairs[r]), cache.theta[r], cache.grip_force_n[r], cache.lateral[r])

    def joined(size: tuple[int, int], r: np.ndarray, with_fresh: bool) -> GripBatch:
        cache = t_cache if size == t_size else s_cache
        b = batch(cache, r)
        if not with_fresh or not fresh:
            return b
        f = fresh[size]
        return GripBatch(
            *(
                np.concatenate([x, y])
                for x, y in (
                    (b.pairs, f.pairs),
                    (b.theta, f.theta),
                    (b.grip_force_n, f.grip_force_n),
                    (b.lateral, f.lateral),
                )
            )
        )

    train_t, train_s = joined(t_size, fit_rows, True), joined(s_size, fit_rows, True)
    held_t, held_s = joined(t_size, held, False), joined(s_size, held, False)
    t_mean, t_spread, t_info = _teacher(folder, train_t)
    h_mean, h_spread, _ = _teacher(folder, held_t) if held.size else (None, None, None)
    n = t_mean.size
    prior = str(record.config.get("prior", "none"))
    args = {
        "input_size": list(s_size),
        "theta": bool(t_info["theta"]),
        "grip_force": bool(t_info.get("grip_force", False)),
        "prior": prior,
        "dense": list(cfg.dense),
    }
    torch.manual_seed(cfg.seed)
    student = StudentNet(**{**args, "input_size": s_size, "dense": tuple(cfg.dense)})
    if prior != "none":  # the teacher's line, fitted on its training trials (its members: on their folds')
        coef = fit_coefficients(prior, s_cache.features(rows), s_cache.labels[rows])
        student.interpreter.prior.copy_(torch.as_tensor(coef, dtype=torch.float32))
    t_spec = PreprocessSpec.model_validate(t_info["preprocess"])
    spec = PreprocessSpec(input_size=s_size, mean=t_spec.mean, std=t_spec.std, frame_norm=t_spec.frame_norm)  # type: ignore[arg-type]
    optimizer = torch.optim.AdamW(student.parameters(), lr=cfg.lr)
    per_epoch = math.ceil(n / cfg.batch_size)
    schedule = torch.optim.lr_scheduler.LambdaLR(
        optimizer, lambda step: 0.5 * (1 + math.cos(math.pi * min(step / per_epoch, cfg.epochs) / cfg.epochs))
    )
    targets = torch.from_numpy(np.stack([t_mean, t_spread], 1))
    labels = LabelParams.model_validate(t_info["labels"])

    def run(b: GripBatch, k: np.ndarray) -> torch.Tensor:
        return student(
            normalize_batch(torch.from_numpy(np.ascontiguousarray(b.pairs[k])), spec),
            torch.from_numpy(b.theta[k].astype(np.float32)),
            torch.from_numpy(b.grip_force_n[k].astype(np.float32)),
            torch.from_numpy(b.lateral[k].astype(np.float32)),
        )

    def against_teacher(b: GripBatch, mean: np.ndarray, spread: np.ndarray) -> dict[str, float]:
        student.eval()
        with torch.inference_mode():
            got = torch.cat(
                [run(b, k) for k in np.array_split(np.arange(mean.size), max(1, mean.size // 64))]
            )
        got = got.numpy()
        return {
            "mean_rmse_n": float(np.sqrt(np.mean((got[:, 0] - mean) ** 2)) * labels.scale_n),
            "spread_rmse_n": float(np.sqrt(np.mean((got[:, 1] - spread) ** 2)) * labels.scale_n),
            "teacher_spread_n": float(spread.mean() * labels.scale_n),
        }

    unit = quantity_unit(record.pull, record.target)
    digits = unit_digits(unit)
    history = []
    for epoch in range(cfg.epochs):
        student.train()
        order = gen.permutation(n)
        losses = []
        for start in range(0, n, cfg.batch_size):
            k = order[start : start + cfg.batch_size]
            out, y = run(train_s, k), targets[k]
            loss = nn.functional.mse_loss(out[:, 0], y[:, 0]) + cfg.spread_weight * nn.functional.mse_loss(
                out[:, 1], y[:, 1]
            )
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            schedule.step()
            losses.append(loss.item())
        row: dict[str, Any] = {"epoch": epoch + 1, "loss": float(np.mean(losses))}
        if held.size:
            row["held_out"] = against_teacher(held_s, h_mean, h_spread)
        history.append(row)
        said = (
            f", held-out trials {row['held_out']['mean_rmse_n']:.{digits}f} {unit} off the teacher"
            if held.size
            else ""
        )
        tell(epoch + 2, steps, f"epoch {epoch + 1}/{cfg.epochs}: loss {row['loss']:.2e}{said}")
    student.eval()
    fit = {"trained_on": against_teacher(train_s, t_mean, t_spread)}
    if held.size:
        fit["held_out"] = history[-1]["held_out"]
    out_dir = folder.distilled_dir
    out_dir.mkdir(exist_ok=True)
    info = checkpoint_info(
        STUDENT_ARCH,
        args,
        spec,
        bool(t_info["theta"]),
        labels,
        record.data_fingerprint,
        cfg.model_dump(mode="json"),
        None,
        {"against_teacher": fit},
        grip_force=bool(t_info.get("grip_force", False)),
        surface=bool(t_info.get("surface", False)),
    )
    info["teacher"] = {
        "run": str(folder.root),
        "members": len(folder.trained_folds()),
        "arch": t_info["arch"],
    }
    checkpoint = out_dir / "student.pt"
    atomic_torch_save({"info": info, "state_dict": student.state_dict()}, checkpoint)
    (out_dir / "distill.json").write_text(
        json.dumps(
            {
                "config": cfg.model_dump(mode="json"),
                "trials": int(fit_rows.size),
                "held_out_trials": int(held.size),
                "fresh_grips": int(n_sim),
                "fit": fit,
                "history": history,
            },
            indent=1,
        )
    )
    tell(steps, steps, "done")
    return checkpoint
