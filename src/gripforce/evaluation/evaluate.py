"""Evaluating a run: every fold model on its held-out fold, and the fold ensemble on each
unseen part; errors against the labels and, on simulated data, against the true slip force."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from gripforce import __version__
from gripforce.data.cache import build_cache
from gripforce.data.preprocess import PreprocessSpec
from gripforce.data.store import Dataset
from gripforce.errors import GripforceError
from gripforce.labels import LabelParams
from gripforce.metrics import accuracy_precision, accuracy_precision_by_group
from gripforce.training.checkpoint import load_checkpoint
from gripforce.training.trainer import predict_rows, resolve_device

__all__ = ["Evaluation", "evaluate_run", "load_run_models"]


@dataclass
class Split:
    """Labels, predictions and (simulated rig) truths of one split, normalised."""

    name: str
    labels: np.ndarray
    predictions: np.ndarray
    truths: np.ndarray
    parts: list[str]
    ids: list[int]


@dataclass
class Evaluation:
    run: Path
    data: Path
    scale: float
    info: dict[str, Any]
    splits: list[Split] = field(default_factory=list)
    folds: list[dict[str, Any]] = field(default_factory=list)


def load_run_models(run: Path) -> tuple[list[torch.nn.Module], list[dict[str, Any]]]:
    """Every fold's best model of a run, in fold order."""
    models, infos = [], []
    for path in sorted(run.glob("fold-*/model.pt"), key=lambda p: int(p.parent.name.split("-")[1])):
        m, i = load_checkpoint(path)
        models.append(m)
        infos.append(i)
    if not models:
        raise GripforceError(f"{run}: no trained fold models (fold-*/model.pt); train first")
    return models, infos


def evaluate_run(run: Path, data: Path, device: str = "auto") -> Evaluation:
    """Predict the held-out folds (when ``data`` is the run's dataset) and every unseen part."""
    run_meta = json.loads((run / "run.json").read_text()) if (run / "run.json").is_file() else None
    if run_meta is None:
        raise GripforceError(f"{run}: not a training run (no run.json)")
    models, infos = load_run_models(run)
    dev = resolve_device(device)
    spec = PreprocessSpec.model_validate(infos[0]["preprocess"])
    labels_cfg = infos[0]["labels"]
    scale = LabelParams.model_validate(labels_cfg).scale_n
    with Dataset.open(data) as ds:
        cache = build_cache(ds, tuple(spec.input_size))
        fingerprint = cache.fingerprint
        meta = ds.meta
    ev = Evaluation(run, data, scale, {
        "gripforce": __version__, "dataset": str(Path(data).resolve()), "data_fingerprint": fingerprint,
        "run_data_fingerprint": run_meta["data_fingerprint"], "config": run_meta["config"], "preprocess": spec.model_dump(mode="json"),
        "rig": meta.rig, "image_size": [meta.image_width, meta.image_height], "folds": [i["fold"] for i in infos],
    })
    for m in models:
        m.to(dev)
    row_of = {int(t): r for r, t in enumerate(cache.ids)}
    train_rows = cache.rows(run_meta["config"].get("train_split", "train"))
    ev.info["train_label_mean"] = float(cache.labels[train_rows].mean()) if train_rows.size else float(cache.labels.mean())
    if fingerprint == run_meta["data_fingerprint"]:
        preds, labs, truths, parts, ids = [], [], [], [], []
        for model, info in zip(models, infos):
            k = info["fold"]
            rows = np.array([row_of[t] for t in run_meta["fold_trials"][k] if t in row_of], dtype=np.int64)
            p = predict_rows(model, cache, rows, spec, dev)
            a, prec = accuracy_precision(cache.labels[rows], p, scale)
            ev.folds.append({"fold": k, "trials": int(rows.size), "accuracy_n": a, "precision_n": prec})
            preds.append(p)
            labs.append(cache.labels[rows])
            truths.append(cache.true_labels[rows])
            parts += [cache.parts[r] for r in rows]
            ids += cache.ids[rows].tolist()
        ev.splits.append(Split("held-out folds", np.concatenate(labs), np.concatenate(preds), np.concatenate(truths), parts, ids))
    val_rows = cache.rows("validation")
    if val_rows.size:
        member = np.stack([predict_rows(m, cache, val_rows, spec, dev) for m in models])  # (folds, n)
        ev.splits.append(Split("unseen parts (ensemble)", cache.labels[val_rows], member.mean(0), cache.true_labels[val_rows],
                               [cache.parts[r] for r in val_rows], cache.ids[val_rows].tolist()))
        ev.info["ensemble_member_std_n"] = float(member.std(0).mean() * scale)
        ev.splits.append(Split("unseen parts (single model)", cache.labels[val_rows], member[0], cache.true_labels[val_rows],
                               [cache.parts[r] for r in val_rows], cache.ids[val_rows].tolist()))
    if not ev.splits:
        raise GripforceError(f"{data}: neither the run's training data nor any trial of split 'validation' to evaluate")
    return ev


def summarize(ev: Evaluation) -> dict[str, Any]:
    """The numbers of the report: per split and per part, A ± P in N against the labels and
    (simulated data) against the truth, the noise floor, the constant predictor."""
    out: dict[str, Any] = {"info": ev.info, "folds": ev.folds, "splits": {}}
    for s in ev.splits:
        a, p = accuracy_precision(s.labels, s.predictions, ev.scale)
        const = np.full_like(s.labels, ev.info["train_label_mean"])  # the best constant the training data knows
        ca, cp = accuracy_precision(s.labels, const, ev.scale)
        entry: dict[str, Any] = {
            "trials": int(s.labels.size), "accuracy_n": a, "precision_n": p,
            "rmse_n": float(np.sqrt(np.mean((s.labels - s.predictions) ** 2)) * ev.scale),
            "constant_predictor": {"accuracy_n": ca, "precision_n": cp,
                                   "rmse_n": float(np.sqrt(np.mean((s.labels - const) ** 2)) * ev.scale)},
            "per_part": {k: {"accuracy_n": v.accuracy_n, "precision_n": v.precision_n, "trials": v.n}
                         for k, v in accuracy_precision_by_group(s.labels, s.predictions, s.parts, ev.scale).items()},
        }
        known = np.isfinite(s.truths)
        if known.all() and known.size > 1:
            ta, tp = accuracy_precision(s.truths, s.predictions, ev.scale)
            na, np_ = accuracy_precision(s.truths, s.labels, ev.scale)
            entry["against_truth"] = {"accuracy_n": ta, "precision_n": tp}
            entry["label_noise_floor"] = {"accuracy_n": na, "precision_n": np_}
        out["splits"][s.name] = entry
    return out
