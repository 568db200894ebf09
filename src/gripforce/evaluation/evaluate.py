"""Evaluating a run: every fold model on its held-out fold, and the fold ensemble on each
unseen part; errors against the labels and, on simulated data, against the true slip force."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gripforce import __version__
from gripforce.baselines import BASELINES, describe, design_matrix, fit_predict
from gripforce.data.cache import build_cache
from gripforce.data.preprocess import PreprocessSpec
from gripforce.data.store import Dataset
from gripforce.errors import GripforceError
from gripforce.labels import LabelParams
from gripforce.metrics import (
    INTERVAL_K_SIGMA,
    SAFETY_MARGIN_N,
    accuracy_precision,
    accuracy_precision_by_group,
    coverage_by_group,
    interval_half_width,
    rmse,
)
from gripforce.runs import Run
from gripforce.training.trainer import predict_rows, resolve_device

__all__ = ["Evaluation", "coverage", "evaluate_run", "summarize", "verdict"]


@dataclass
class Split:
    """Labels, predictions and (simulated rig) truths of one split, normalised."""

    name: str
    labels: np.ndarray
    predictions: np.ndarray
    truths: np.ndarray
    parts: list[str]
    ids: list[int]
    baselines: dict[str, np.ndarray] = field(default_factory=dict)
    """Each baseline's predictions of the same trials, fitted on the same training trials."""
    spread: np.ndarray | None = None
    """The fold models' disagreement (std) per trial, normalised: with the run's CV precision it
    sizes the interval the predictor gives; None where one model predicts."""
    grip_force_n: np.ndarray | None = None
    """Each trial's commanded grip force F_G, N."""
    surfaces: list[str] = field(default_factory=list)
    """Each trial's gripped surface."""
    fold: int | None = None
    """The fold whose model alone predicts this split ("single model"); None for the others."""


@dataclass
class Evaluation:
    run: Path
    data: Path
    scale: float
    info: dict[str, Any]
    splits: list[Split] = field(default_factory=list)
    f_min_n: float = 0.0
    """The force of label 0, N: a normalised value v is v * scale + f_min_n newtons."""
    folds: list[dict[str, Any]] = field(default_factory=list)
    histories: dict[int, list[dict[str, Any]]] = field(default_factory=dict)
    """Each evaluated fold's per-epoch records (its history.json), read once."""


def evaluate_run(
    run: Path,
    data: Path,
    device: str = "auto",
    progress: Callable[[int, int, str], None] | None = None,
    check_labels: bool = True,
) -> Evaluation:
    """Predict the held-out folds (when ``data`` is the run's dataset) and every unseen part;
    ``progress(done, total, what)`` hears of each step (the cache, each fold model's predictions).
    With ``check_labels`` (the default), a dataset whose labels disagree with their pull logs is
    refused: a model is never scored against a label its log does not give."""
    folder = Run.open(run)
    record = folder.record
    models, infos = folder.load_models()
    steps = [
        0,
        1 + 2 * len(models),
    ]  # the cache, each model on its held-out fold, each model on the unseen parts

    def step(what: str) -> None:
        steps[0] = min(steps[0] + 1, steps[1])
        if progress is not None:
            progress(steps[0], steps[1], what)

    dev = resolve_device(device)
    spec = PreprocessSpec.model_validate(infos[0]["preprocess"])
    labels_cfg = infos[0]["labels"]
    label_params = LabelParams.model_validate(labels_cfg)
    scale = label_params.scale_n
    with Dataset.open(data) as ds:
        cache = build_cache(ds, tuple(spec.input_size), check_labels=check_labels)
        fingerprint = cache.fingerprint
        meta = ds.meta
    step("predicting the held-out folds")
    ev = Evaluation(
        run,
        data,
        scale,
        f_min_n=label_params.f_min_n,
        info={
            "gripforce": __version__,
            "dataset": str(Path(data).resolve()),
            "data_fingerprint": fingerprint,
            "run_data_fingerprint": record.data_fingerprint,
            "config": record.config,
            "preprocess": spec.model_dump(mode="json"),
            "rig": meta.rig,
            "image_size": [meta.image_width, meta.image_height],
            "folds": [i["fold"] for i in infos],
        },
    )
    for m in models:
        m.to(dev)
    ev.histories = {int(i["fold"]): folder.fold(int(i["fold"])).read_history() for i in infos}

    def grip(rows: np.ndarray) -> dict[str, Any]:
        return {
            "grip_force_n": cache.grip_force_n[rows].astype(float),
            "surfaces": ["lateral" if v else "face" for v in cache.lateral[rows]],
        }

    row_of = {int(t): r for r, t in enumerate(cache.ids)}
    same_data = fingerprint == record.data_fingerprint
    # trial ids are the run's dataset's: they name rows of this cache only when it is that dataset
    fold_rows = (
        [
            np.array([row_of[t] for t in trials if t in row_of], dtype=np.int64)
            for trials in record.fold_trials
        ]
        if same_data
        else []
    )
    train_rows = np.concatenate(fold_rows) if fold_rows else np.zeros(0, np.int64)  # what the run trained on
    cv = folder.cv()
    # the baselines' coefficients, fitted at training time on all the run's training trials
    stored = {
        name: np.asarray(coef, float) for name, coef in (cv.baseline_coefficients if cv else {}).items()
    }
    if cv is not None and cv.precision_n is not None:  # what the predictor sizes its interval with
        ev.info["cv_precision_n"] = cv.precision_n
        ev.info["cv_fold_by"] = record.fold_by

    def baselines(fit_rows: np.ndarray, rows: np.ndarray) -> dict[str, np.ndarray]:
        if fit_rows.size:
            return {
                b: fit_predict(b, cache.features(fit_rows), cache.labels[fit_rows], cache.features(rows))
                for b in BASELINES
            }
        return {b: design_matrix(b, cache.features(rows)) @ coef for b, coef in stored.items()}

    if train_rows.size:
        ev.info["train_label_mean"] = float(cache.labels[train_rows].mean())
    elif "constant" in stored:
        ev.info["train_label_mean"] = float(stored["constant"][0])
    else:  # a run from before the baselines were stored, on another dataset: its training split's mean
        rows = cache.rows(record.config.get("train_split", "train"))
        ev.info["train_label_mean"] = float(cache.labels[rows].mean() if rows.size else cache.labels.mean())

    if same_data:
        preds, labs, truths, parts, ids, held_rows = [], [], [], [], [], []
        base: dict[str, list[np.ndarray]] = {b: [] for b in BASELINES}
        for model, info in zip(models, infos):
            k = info["fold"]
            rows = fold_rows[k]
            fold_train = np.concatenate([r for j, r in enumerate(fold_rows) if j != k])
            for b, v in baselines(fold_train, rows).items():
                base[b].append(v)
            p = predict_rows(model, cache, rows, spec, dev)
            step(f"fold {k}: held-out fold predicted")
            a, prec = accuracy_precision(cache.labels[rows], p, scale)
            ev.folds.append(
                {
                    "fold": k,
                    "trials": int(rows.size),
                    "accuracy_n": a,
                    "precision_n": prec,
                    **last_epochs_spread(ev.histories[k]),
                }
            )
            preds.append(p)
            labs.append(cache.labels[rows])
            truths.append(cache.true_labels[rows])
            parts += [cache.parts[r] for r in rows]
            ids += cache.ids[rows].tolist()
            held_rows.append(rows)
        ev.splits.append(
            Split(
                "held-out folds",
                np.concatenate(labs),
                np.concatenate(preds),
                np.concatenate(truths),
                parts,
                ids,
                {b: np.concatenate(v) for b, v in base.items() if len(v) == len(preds)},
                **grip(np.concatenate(held_rows)),
            )
        )
    val_rows = cache.rows("validation")
    if val_rows.size:
        predicted = []
        for m, info in zip(models, infos):
            predicted.append(predict_rows(m, cache, val_rows, spec, dev))
            step(f"fold {info['fold']}: unseen parts predicted")
        member = np.stack(predicted)  # (folds, n)
        unseen_base = baselines(train_rows, val_rows)
        ev.splits.append(
            Split(
                "unseen parts (ensemble)",
                cache.labels[val_rows],
                member.mean(0),
                cache.true_labels[val_rows],
                [cache.parts[r] for r in val_rows],
                cache.ids[val_rows].tolist(),
                unseen_base,
                spread=member.std(0) if len(models) > 1 else np.zeros(val_rows.size),
                **grip(val_rows),
            )
        )
        ev.info["ensemble_member_std_n"] = float(member.std(0).mean() * scale)
        ev.splits.append(
            Split(
                "unseen parts (single model)",
                cache.labels[val_rows],
                member[0],
                cache.true_labels[val_rows],
                [cache.parts[r] for r in val_rows],
                cache.ids[val_rows].tolist(),
                unseen_base,
                **grip(val_rows),
                fold=int(infos[0]["fold"]),
            )
        )
    if not ev.splits:
        raise GripforceError(
            f"{data}: neither the run's training data nor any trial of split 'validation' to evaluate"
        )
    return ev


def last_epochs_spread(rows: list[dict[str, Any]], epochs: int = 3) -> dict[str, float]:
    """How much the held-out accuracy A and RMSE moved over a fold's last ``epochs`` epochs of
    its history (max - min, N): whether training had settled. Empty without a history that long."""
    if len(rows) < epochs:
        return {}
    last = rows[-epochs:]
    acc, err = [r["accuracy_n"] for r in last], [r.get("rmse_n", float("nan")) for r in last]
    return {
        "last_epochs": epochs,
        "last_accuracy_range_n": max(acc) - min(acc),
        "last_rmse_range_n": max(err) - min(err),
    }


def verdict(entry: dict[str, Any], who: str = "the model") -> str:
    """One sentence: the model's RMSE beside each baseline's, and whether it beats them."""
    parts = [f"{b['what']} {b['rmse_n']:.2f} N" for b in entry["baselines"].values()]
    head = f"RMSE {entry['rmse_n']:.2f} N against {', '.join(parts)}"
    if not entry["loses_to"]:
        return f"{head}: {who} beats every baseline"
    lost = " and ".join(entry["baselines"][n]["what"] for n in entry["loses_to"])
    return (
        f"{head}: {who} does NOT beat {lost}, which the robot knows without the sensor"
        if any(n != "constant" for n in entry["loses_to"])
        else f"{head}: {who} does NOT beat {lost}"
    )


def summarize(ev: Evaluation) -> dict[str, Any]:
    """The numbers of the report: per split and per part, A ± P and RMSE in N against the
    labels and (simulated data) against the truth, beside the label noise floor and every
    baseline (:mod:`gripforce.baselines`) scored on the same trials; ``loses_to`` names the
    baselines whose RMSE the model does not beat."""
    out: dict[str, Any] = {"info": ev.info, "folds": ev.folds, "splits": {}}
    for s in ev.splits:
        a, p = accuracy_precision(s.labels, s.predictions, ev.scale)
        model_rmse = rmse(s.labels, s.predictions, ev.scale)
        # labels are clipped to 1 (F_max at or above f_max_norm_n): the grip held at least that much
        capped = Counter(part for part, label in zip(s.parts, s.labels) if label >= 1.0 - 1e-6)
        base = dict(s.baselines) or {"constant": np.full_like(s.labels, ev.info["train_label_mean"])}
        scored = {}
        for name, pred in base.items():
            ba, bp = accuracy_precision(s.labels, pred, ev.scale)
            scored[name] = {
                "accuracy_n": ba,
                "precision_n": bp,
                "rmse_n": rmse(s.labels, pred, ev.scale),
                "what": describe(name),
                "per_part": {
                    k: {"accuracy_n": v.accuracy_n, "precision_n": v.precision_n, "rmse_n": v.rmse_n}
                    for k, v in accuracy_precision_by_group(s.labels, pred, s.parts, ev.scale).items()
                },
            }
        entry: dict[str, Any] = {
            "trials": int(s.labels.size),
            "accuracy_n": a,
            "precision_n": p,
            "rmse_n": model_rmse,
            "baselines": scored,
            "loses_to": [name for name, b in scored.items() if b["rmse_n"] <= model_rmse],
            "per_part": {
                k: {
                    "accuracy_n": v.accuracy_n,
                    "precision_n": v.precision_n,
                    "rmse_n": v.rmse_n,
                    "trials": v.n,
                    "labels_at_cap": capped.get(k, 0),
                }
                for k, v in accuracy_precision_by_group(s.labels, s.predictions, s.parts, ev.scale).items()
            },
            "labels_at_cap": sum(capped.values()),
        }
        if s.fold is not None:
            entry["fold"] = s.fold
        known = np.isfinite(s.truths)
        if known.all() and known.size > 1:
            ta, tp = accuracy_precision(s.truths, s.predictions, ev.scale)
            floor_a, floor_p = accuracy_precision(s.truths, s.labels, ev.scale)
            entry["against_truth"] = {"accuracy_n": ta, "precision_n": tp}
            entry["label_noise_floor"] = {
                "accuracy_n": floor_a,
                "precision_n": floor_p,
                "rmse_n": rmse(s.truths, s.labels, ev.scale),
            }
        if s.spread is not None and "cv_precision_n" in ev.info:
            entry["coverage"] = coverage(s, ev.scale, ev.info["cv_precision_n"])
        out["splits"][s.name] = entry
    return out


def coverage(
    s: Split,
    scale: float,
    cv_precision_n: float,
    margin_n: float = SAFETY_MARGIN_N,
    k_sigma: float = INTERVAL_K_SIGMA,
) -> dict[str, Any]:
    """Per part and over all: the share of labels inside the interval the predictor would give
    (mean ± k sqrt(spread² + P_cv²)), below its lower bound, and below the safe force (lower
    bound minus the decision rule's margin)."""
    mean = s.predictions * scale
    half = interval_half_width(s.spread * scale, cv_precision_n, k_sigma)
    groups = coverage_by_group(s.labels * scale, mean - half, mean + half, margin_n, s.parts)
    return {
        "k_sigma": k_sigma,
        "margin_n": margin_n,
        "cv_precision_n": cv_precision_n,
        "per_part": {
            k: {"trials": c.n, "inside": c.inside, "below": c.below, "below_safe": c.below_safe}
            for k, c in groups.items()
        },
    }
