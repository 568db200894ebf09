"""A training run: K folds over the training parts, each fold's model kept, and the
cross-validated error (the folder's layout and records: :mod:`gripforce.runs`).

The validation parts (split ``validation``) are never read here.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from gripforce import __version__
from gripforce.baselines import BASELINES, describe, fit_coefficients, fit_predict
from gripforce.data.cache import PairCache, build_cache, build_heads_cache, target_rule
from gripforce.data.preprocess import PreprocessSpec
from gripforce.data.store import Dataset
from gripforce.errors import ConfigError, DatasetError
from gripforce.labels import LabelParams
from gripforce.metrics import accuracy_precision, rmse
from gripforce.runs import CVSummary, Run, RunRecord
from gripforce.runs.checkpoint import load_checkpoint
from gripforce.scale_fit import residual_sd_line
from gripforce.training.config import TrainConfig
from gripforce.training.folds import kfold, part_kfold
from gripforce.training.heads import LABEL_UNITS, write_heads
from gripforce.training.trainer import (
    EpochReport,
    distributed,
    initial_model,
    predict_rows,
    resolve_device,
    train_fold,
)

__all__ = ["train_run", "RunPlan", "plan_run"]


class RunPlan:
    """The fixed part of a run: which cache rows train and hold out each fold."""

    def __init__(
        self, cache: PairCache, rows: np.ndarray, folds: list[np.ndarray], spec: PreprocessSpec
    ) -> None:
        self.cache, self.rows, self.folds, self.spec = cache, rows, folds, spec

    def split(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Fold ``k``'s training rows and its held-out rows."""
        held = self.rows[self.folds[k]]
        train = self.rows[np.concatenate([f for j, f in enumerate(self.folds) if j != k])]
        return train, held

    def selection_split(self, k: int, cfg: TrainConfig) -> tuple[np.ndarray, np.ndarray | None]:
        """The rows fold ``k`` fits on and the rows that choose its epoch: an inner validation
        split carved (seeded) from the fold's training rows, or None for selection 'last'.
        The held-out fold is in neither."""
        train, _ = self.split(k)
        if cfg.selection == "last":
            return train, None
        rng = np.random.default_rng([cfg.seed, k, 17])
        if (
            cfg.fold_by == "part"
        ):  # whole parts, as the folds: the epoch kept is the one that generalises to new parts
            parts = np.asarray([self.cache.parts[r] for r in train])
            names = np.unique(parts)
            if names.size < 3:
                raise ConfigError(
                    f"fold {k}: fold_by part with 'inner' selection needs at least 3 training parts in the "
                    f"fold (has {names.size}: {', '.join(names)}); use more parts, fold_by trial or "
                    "selection last"
                )
            held: list[str] = []
            for name in rng.permutation(names):
                if np.isin(parts, held).sum() >= cfg.select_share * train.size or len(held) == names.size - 2:
                    break
                held.append(str(name))
            select = np.isin(parts, held)
            return np.sort(train[~select]), np.sort(train[select])
        n_select = max(1, int(round(cfg.select_share * train.size)))
        if train.size - n_select < 1:
            raise ConfigError(
                f"fold {k}: {train.size} training trials leave none to fit on after holding back "
                f"{n_select} for epoch selection (select_share {cfg.select_share:g})"
            )
        pick = rng.permutation(train.size)
        return np.sort(train[pick[n_select:]]), np.sort(train[pick[:n_select]])


def plan_run(
    ds: Dataset,
    cfg: TrainConfig,
    progress: Callable[[int, int], None] | None = None,
    check_labels: bool = True,
) -> RunPlan:
    if len(cfg.pulls) > 1:  # an output per pull: every pull's rows, each labelled for its own
        try:
            cache = build_heads_cache(ds, tuple(cfg.input_size), cfg.pulls, progress, check_labels)
        except DatasetError as exc:
            raise ConfigError(str(exc)) from None
    else:
        cache = build_cache(
            ds, tuple(cfg.input_size), progress, check_labels=check_labels, pull=cfg.pull, target=cfg.target
        )
    rows = cache.rows(cfg.train_split)
    if rows.size == 0:
        raise ConfigError(
            f"{ds.root}: no labelled trials along {cfg.pull} in split '{cfg.train_split}' (splits: "
            f"{', '.join(ds.splits()) or 'none'}; pulls: "
            f"{', '.join(f'{n} along {d}' for d, n in ds.summary()['by_pull'].items()) or 'none'})"
        )
    if cfg.max_trials is not None and rows.size > cfg.max_trials:
        rows = np.sort(np.random.default_rng(cfg.seed).choice(rows, cfg.max_trials, replace=False))
    if rows.size < cfg.folds:
        raise ConfigError(f"{ds.root}: {rows.size} training trials cannot make {cfg.folds} folds")
    if cfg.fold_by == "part":
        try:
            folds = part_kfold([cache.parts[r] for r in rows], cfg.folds, cfg.seed)
        except ValueError as exc:
            raise ConfigError(f"{ds.root}: fold_by part: {exc}") from None
    else:
        folds = kfold(rows.size, cfg.folds, cfg.seed)
    if cfg.frame_norm == "per_frame":  # each frame standardised by its own statistics: none to learn
        mean, std = (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)
    else:
        mean, std = cache.channel_stats(rows, seed=cfg.seed)
    spec = PreprocessSpec(input_size=tuple(cfg.input_size), mean=mean, std=std, frame_norm=cfg.frame_norm)
    return RunPlan(cache, rows, folds, spec)


def train_run(
    data: Path,
    cfg: TrainConfig,
    out: Path,
    only_folds: list[int] | None = None,
    on_epoch: Callable[[EpochReport], None] | None = None,
    on_batch: Callable[[int, int], None] | None = None,
    on_cache: Callable[[int, int], None] | None = None,
    check_labels: bool = True,
    mixed_sensors: bool = False,
) -> CVSummary | dict[str, CVSummary] | None:
    """Train (or resume) every fold of ``cfg`` on ``data`` into ``out``; returns the
    cross-validated error (None on ranks other than 0 under torchrun), for a run of several pulls
    each output's by pull, each written as a run of its own (:mod:`gripforce.training.heads`).
    With ``check_labels``
    (the default), a dataset whose labels disagree with their pull logs is refused; a dataset
    whose jaws carry two sensor models is refused unless ``mixed_sensors``."""
    if cfg.freeze_encoder and cfg.init_run is None:
        raise ConfigError("freeze_encoder: needs init_run (a trained encoder to keep)")
    if cfg.init_run is not None:
        initial_model(cfg, 0)  # a clear error now, not after the cache is built
    with Dataset.open(data) as ds:
        jaws = ds.meta.sensors
        if jaws.left != jaws.right and not mixed_sensors:
            raise ConfigError(
                f"{data}: its jaws carry two sensor models (left {jaws.left}, right {jaws.right}); a model "
                "learns each jaw's images apart and serves only this pairing. Train on it anyway with "
                "--mixed-sensors"
            )
        plan = plan_run(ds, cfg, on_cache, check_labels=check_labels)
        if cfg.init_run is not None:  # the encoder learnt on the init run's input normalisation: keep it
            plan.spec = PreprocessSpec.model_validate(Run.open(cfg.init_run).record.preprocess)
            if plan.spec.frame_norm != cfg.frame_norm:
                raise ConfigError(
                    f"init_run {cfg.init_run}: frame_norm {plan.spec.frame_norm!r} there, "
                    f"{cfg.frame_norm!r} here; an encoder keeps the normalisation it learnt on"
                )
        # the twist's in N m, a lever's in mm; several pulls' each in its own label unit
        labels = LABEL_UNITS if len(cfg.pulls) > 1 else target_rule(ds, cfg.pull, cfg.target)
        record = RunRecord(
            gripforce=__version__,
            dataset=str(Path(data).resolve()),
            data_fingerprint=plan.cache.fingerprint,
            config=cfg.model_dump(mode="json"),
            preprocess=plan.spec.model_dump(mode="json"),
            labels=labels.model_dump(mode="json"),
            image_size=(ds.meta.image_width, ds.meta.image_height),
            sensors=ds.meta.sensors.model_dump(),
            grip_force_map=ds.meta.rig_description.get("grip_force_map"),
            fold_trials=[plan.cache.ids[plan.rows[f]].tolist() for f in plan.folds],
        )
    run = Run(out)
    rank, _, _ = distributed()
    if rank == 0:
        run.write_record(record)
    folds = only_folds if only_folds is not None else list(range(cfg.folds))
    bad = [k for k in folds if not 0 <= k < cfg.folds]
    if bad:
        raise ConfigError(f"folds {bad}: the folds are numbered 0..{cfg.folds - 1}")
    for k in folds:
        _, held_rows = plan.split(k)
        fit_rows, select_rows = plan.selection_split(k, cfg)
        train_fold(
            plan.cache,
            fit_rows,
            held_rows,
            cfg,
            plan.spec,
            labels,
            k,
            run.fold(k),
            on_epoch,
            on_batch,
            select_rows=select_rows,
        )
    if rank != 0:
        return None
    if len(cfg.pulls) > 1:
        return write_heads(run, record, plan, cfg)
    return cross_validation(run, plan, cfg)


def cross_validation(run: Run, plan: RunPlan, cfg: TrainConfig) -> CVSummary:
    """Predict every held-out trial with its fold's best model; the run's CV error in N."""
    device = resolve_device(cfg.device)
    ids, labels, preds, parts, folds_done = [], [], [], [], []
    base: dict[str, list[np.ndarray]] = {b: [] for b in BASELINES}
    scale = None
    for k in range(cfg.folds):
        path = run.fold(k).checkpoint
        if not path.is_file():
            continue
        model, info = load_checkpoint(path)
        model.to(device)
        label_params = LabelParams.model_validate(info["labels"])
        scale = label_params.scale_n
        fit, held = plan.split(k)
        preds.append(predict_rows(model, plan.cache, held, plan.spec, device))
        for b in BASELINES:  # fitted on the fold's training trials, like its model
            base[b].append(
                fit_predict(b, plan.cache.features(fit), plan.cache.labels[fit], plan.cache.features(held))
            )
        labels.append(plan.cache.labels[held])
        ids.append(plan.cache.ids[held])
        parts.append(np.asarray(plan.cache.parts)[held])
        folds_done.append(k)
    result = CVSummary(
        folds_done=folds_done,
        folds=cfg.folds,
        # on every training trial of the run: what `evaluate` scores other datasets with
        baseline_coefficients={
            b: fit_coefficients(b, plan.cache.features(plan.rows), plan.cache.labels[plan.rows]).tolist()
            for b in BASELINES
        },
    )
    if preds:
        pred, lab = np.concatenate(preds), np.concatenate(labels)

        def scored(p: np.ndarray) -> dict[str, float]:
            a, prec = accuracy_precision(lab, p, scale=scale)
            return {"accuracy_n": a, "precision_n": prec, "rmse_n": rmse(lab, p, scale)}

        baselines = {b: {**scored(np.concatenate(v)), "what": describe(b)} for b, v in base.items()}
        f_min = label_params.f_min_n
        line = residual_sd_line(np.concatenate(parts), lab * scale + f_min, pred * scale + f_min)
        result = result.model_copy(
            update={"trials": int(lab.size), **scored(pred), "baselines": baselines, "residual_sd": line}
        )
    run.write_cv(result)
    return result
