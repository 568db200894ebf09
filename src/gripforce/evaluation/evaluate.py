"""Evaluating a run: every fold model on its held-out fold, and the fold ensemble on each unseen
part; errors against the labels and, on simulated data, against the true slip force.

:func:`evaluate_run` predicts (arrays, :class:`Evaluation`); :func:`summarize` scores them into
the typed records of :mod:`gripforce.runs.results`, which every report format reads.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gripforce import __version__
from gripforce.baselines import BASELINES, describe, design_matrix, fit_predict
from gripforce.data.cache import PairCache, build_cache
from gripforce.data.preprocess import PreprocessSpec
from gripforce.data.store import Dataset
from gripforce.errors import GripforceError
from gripforce.labels import LabelParams
from gripforce.legacy import RUN_CONFIG_ADDED
from gripforce.metrics import (
    INTERVAL_K_SIGMA,
    SAFETY_MARGIN_N,
    accuracy_precision,
    accuracy_precision_by_group,
    coverage_by_group,
    interval_half_width,
    rmse,
    safety_margin,
)
from gripforce.runs import CVSummary, Run, RunRecord
from gripforce.runs.results import (
    BaselineResult,
    CoverageResult,
    Errors,
    EvaluationReport,
    FoldResult,
    PartCoverage,
    PartResult,
    SplitKind,
    SplitResult,
)
from gripforce.training.trainer import predict_rows, resolve_device
from gripforce.wrench import quantity_unit

__all__ = ["Evaluation", "Split", "coverage", "evaluate_run", "summarize"]


@dataclass
class Split:
    """Labels, predictions and (simulated rig) truths of one split, normalised."""

    kind: SplitKind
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
    """The fold whose model alone predicts this split (UNSEEN_SINGLE); None for the others."""


@dataclass
class Evaluation:
    """A run's predictions on a dataset, before they are scored."""

    run: Path
    data: Path
    scale: float
    info: dict[str, Any]
    splits: list[Split] = field(default_factory=list)
    f_min_n: float = 0.0
    """The force of label 0, N: a normalised value v is v * scale + f_min_n newtons."""
    folds: list[FoldResult] = field(default_factory=list)
    histories: dict[int, list[dict[str, Any]]] = field(default_factory=dict)
    """Each evaluated fold's per-epoch records (its history.json), read once."""

    @property
    def unit(self) -> str:
        """The unit of its forces: N, N m for a run on the twist, mm for a lever run."""
        cfg = {**RUN_CONFIG_ADDED, **self.info["config"]}
        return quantity_unit(cfg["pull"], cfg["target"])

    @property
    def model_name(self) -> str:
        """The model as reports name it: its registered name, ' (theta)' where it takes theta."""
        cfg = self.info["config"]
        return cfg["model"] + (" (theta)" if cfg.get("theta") else "")


class _Steps:
    """Progress over a fixed number of steps: ``progress(done, total, what)``."""

    def __init__(self, total: int, progress: Callable[[int, int, str], None] | None) -> None:
        self.done, self.total, self.progress = 0, total, progress

    def __call__(self, what: str) -> None:
        self.done = min(self.done + 1, self.total)
        if self.progress is not None:
            self.progress(self.done, self.total, what)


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
    models, infos = folder.load_models()
    step = _Steps(
        1 + 2 * len(models), progress
    )  # the cache, each model on its fold, each on the unseen parts
    spec = PreprocessSpec.model_validate(infos[0]["preprocess"])
    label_params = LabelParams.model_validate(infos[0]["labels"])
    with Dataset.open(data) as ds:
        meta = ds.meta
        if meta.sensors.model_dump() != folder.record.jaw_sensors:
            from gripforce.sensors import describe_jaws

            raise GripforceError(
                f"{data}: recorded with {describe_jaws(meta.sensors.model_dump())}, but {run} was trained on "
                f"{describe_jaws(folder.record.jaw_sensors)}: a model scores only frames of its own sensor"
            )
        cache = build_cache(
            ds,
            tuple(spec.input_size),
            check_labels=check_labels,
            pull=folder.record.pull,
            target=folder.record.target,
        )
    step("predicting the held-out folds")
    record, cv = folder.record, folder.cv()  # each read once
    ev = Evaluation(
        run,
        data,
        label_params.scale_n,
        f_min_n=label_params.f_min_n,
        info=_provenance(
            record, cv, data, cache, spec, meta.rig, (meta.image_width, meta.image_height), infos
        )
        | {"sensors": meta.sensors.model_dump()},
        histories={int(i["fold"]): folder.fold(int(i["fold"])).read_history() for i in infos},
    )
    dev = resolve_device(device)
    for m in models:
        m.to(dev)
    scoring = _Scoring(record, cv, cache, ev)
    if scoring.same_data:
        ev.splits.append(scoring.held_out(models, infos, spec, dev, step))
    if scoring.unseen_rows.size:
        ev.splits += scoring.unseen(models, infos, spec, dev, step)
    if not ev.splits:
        raise GripforceError(
            f"{data}: neither the run's training data nor any trial of split 'validation' to evaluate"
        )
    return ev


def _provenance(
    record: RunRecord,
    cv: CVSummary | None,
    data: Path,
    cache: PairCache,
    spec: PreprocessSpec,
    rig: str,
    image_size: tuple[int, int],
    infos: list[dict[str, Any]],
) -> dict[str, Any]:
    info = {
        "gripforce": __version__,
        "dataset": str(Path(data).resolve()),
        "data_fingerprint": cache.fingerprint,
        "run_data_fingerprint": record.data_fingerprint,
        "config": record.config,
        "preprocess": spec.model_dump(mode="json"),
        "rig": rig,
        "image_size": list(image_size),
        "folds": [i["fold"] for i in infos],
    }
    if cv is not None and cv.precision_n is not None:  # what the predictor sizes its interval with
        info["cv_precision_n"] = cv.precision_n
        info["cv_fold_by"] = record.fold_by
    return info


class _Scoring:
    """What a run's splits are predicted from: the cache's rows of each fold (on the run's own
    dataset), the unseen parts' rows, and the baselines fitted on the same training trials."""

    def __init__(self, record: RunRecord, cv: CVSummary | None, cache: PairCache, ev: Evaluation) -> None:
        self.cache, self.ev = cache, ev
        self.same_data = cache.fingerprint == record.data_fingerprint
        row_of = {int(t): r for r, t in enumerate(cache.ids)}
        # trial ids are the run's dataset's: they name rows of this cache only when it is that dataset
        self.fold_rows = (
            [
                np.array([row_of[t] for t in trials if t in row_of], dtype=np.int64)
                for trials in record.fold_trials
            ]
            if self.same_data
            else []
        )
        self.train_rows = np.concatenate(self.fold_rows) if self.fold_rows else np.zeros(0, np.int64)
        self.unseen_rows = cache.rows("validation")
        # the baselines' coefficients, fitted at training time on all the run's training trials
        self.stored = {n: np.asarray(c, float) for n, c in (cv.baseline_coefficients if cv else {}).items()}
        ev.info["train_label_mean"] = self._train_label_mean(record.config.get("train_split", "train"))

    def _train_label_mean(self, train_split: str) -> float:
        if self.train_rows.size:
            return float(self.cache.labels[self.train_rows].mean())
        if "constant" in self.stored:
            return float(self.stored["constant"][0])
        rows = self.cache.rows(train_split)  # a run from before the baselines were stored, on another dataset
        return float(self.cache.labels[rows].mean() if rows.size else self.cache.labels.mean())

    def baselines(self, fit_rows: np.ndarray, rows: np.ndarray) -> dict[str, np.ndarray]:
        """Each baseline's predictions of ``rows``, fitted on ``fit_rows`` (else the stored fit)."""
        c = self.cache
        if fit_rows.size:
            return {
                b: fit_predict(b, c.features(fit_rows), c.labels[fit_rows], c.features(rows))
                for b in BASELINES
            }
        return {b: design_matrix(b, c.features(rows)) @ coef for b, coef in self.stored.items()}

    def _split(self, kind: SplitKind, rows: np.ndarray, predictions: np.ndarray, **extra: Any) -> Split:
        c = self.cache
        return Split(
            kind,
            c.labels[rows],
            predictions,
            c.true_labels[rows],
            [c.parts[r] for r in rows],
            c.ids[rows].tolist(),
            grip_force_n=c.grip_force_n[rows].astype(float),
            surfaces=["lateral" if v else "face" for v in c.lateral[rows]],
            **extra,
        )

    def held_out(
        self, models: list, infos: list[dict[str, Any]], spec: PreprocessSpec, dev: Any, step: _Steps
    ) -> Split:
        """Each fold's trials predicted by the fold model that did not train on them."""
        preds, rows_all = [], []
        base: dict[str, list[np.ndarray]] = {b: [] for b in BASELINES}
        for model, info in zip(models, infos):
            k = info["fold"]
            rows = self.fold_rows[k]
            fold_train = np.concatenate([r for j, r in enumerate(self.fold_rows) if j != k])
            for b, v in self.baselines(fold_train, rows).items():
                base[b].append(v)
            p = predict_rows(model, self.cache, rows, spec, dev)
            step(f"fold {k}: held-out fold predicted")
            a, prec = accuracy_precision(self.cache.labels[rows], p, self.ev.scale)
            history = self.ev.histories[k]
            self.ev.folds.append(
                FoldResult(
                    fold=k,
                    trials=int(rows.size),
                    accuracy_n=a,
                    precision_n=prec,
                    **last_epochs_spread(history),
                )
            )
            preds.append(p)
            rows_all.append(rows)
        rows = np.concatenate(rows_all)
        scored = {b: np.concatenate(v) for b, v in base.items() if len(v) == len(preds)}
        return self._split(SplitKind.HELD_OUT, rows, np.concatenate(preds), baselines=scored)

    def unseen(
        self, models: list, infos: list[dict[str, Any]], spec: PreprocessSpec, dev: Any, step: _Steps
    ) -> list[Split]:
        """The unseen parts, predicted by the ensemble's mean and by the first fold's model alone."""
        rows = self.unseen_rows
        predicted = []
        for m, info in zip(models, infos):
            predicted.append(predict_rows(m, self.cache, rows, spec, dev))
            step(f"fold {info['fold']}: unseen parts predicted")
        member = np.stack(predicted)  # (folds, n)
        base = self.baselines(self.train_rows, rows)
        self.ev.info["ensemble_member_std_n"] = float(member.std(0).mean() * self.ev.scale)
        spread = member.std(0) if len(models) > 1 else np.zeros(rows.size)
        return [
            self._split(SplitKind.UNSEEN, rows, member.mean(0), baselines=base, spread=spread),
            self._split(SplitKind.UNSEEN_SINGLE, rows, member[0], baselines=base, fold=int(infos[0]["fold"])),
        ]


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


def _errors(labels: np.ndarray, predictions: np.ndarray, scale: float) -> dict[str, float]:
    a, p = accuracy_precision(labels, predictions, scale)
    return {"accuracy_n": a, "precision_n": p, "rmse_n": rmse(labels, predictions, scale)}


def summarize(ev: Evaluation, figures: list[str] | None = None) -> EvaluationReport:
    """The typed records of the report: per split and per part, A ± P and RMSE in N against the
    labels and (simulated data) against the truth, beside the label noise floor and every
    baseline (:mod:`gripforce.baselines`) scored on the same trials; ``loses_to`` names the
    baselines whose RMSE the model does not beat."""
    splits = {s.kind: _score_split(s, ev) for s in ev.splits}
    return EvaluationReport(
        model=ev.model_name, info=ev.info, unit=ev.unit, folds=ev.folds, splits=splits, figures=figures or []
    )


def _score_split(s: Split, ev: Evaluation) -> SplitResult:
    scale = ev.scale
    model = _errors(s.labels, s.predictions, scale)
    # labels are clipped to 1 (F_max at or above f_max_norm_n): the grip held at least that much
    capped = Counter(part for part, label in zip(s.parts, s.labels) if label >= 1.0 - 1e-6)
    base = dict(s.baselines) or {"constant": np.full_like(s.labels, ev.info["train_label_mean"])}
    baselines = {
        name: BaselineResult(
            what=describe(name),
            **_errors(s.labels, pred, scale),
            per_part={
                k: Errors(accuracy_n=v.accuracy_n, precision_n=v.precision_n, rmse_n=v.rmse_n)
                for k, v in accuracy_precision_by_group(s.labels, pred, s.parts, scale).items()
            },
        )
        for name, pred in base.items()
    }
    per_part = {
        k: PartResult(
            accuracy_n=v.accuracy_n,
            precision_n=v.precision_n,
            rmse_n=v.rmse_n,
            trials=v.n,
            labels_at_cap=capped.get(k, 0),
        )
        for k, v in accuracy_precision_by_group(s.labels, s.predictions, s.parts, scale).items()
    }
    truth, floor = None, None
    known = np.isfinite(s.truths)
    if known.all() and known.size > 1:
        ta, tp = accuracy_precision(s.truths, s.predictions, scale)
        truth = Errors(accuracy_n=ta, precision_n=tp)
        floor = Errors(**_errors(s.truths, s.labels, scale))
    covered = None
    if s.spread is not None and "cv_precision_n" in ev.info:
        covered = coverage(s, scale, ev.info["cv_precision_n"], safety_margin(ev.unit))
    return SplitResult(
        kind=s.kind,
        trials=int(s.labels.size),
        **model,
        per_part=per_part,
        baselines=baselines,
        loses_to=[
            name for name, b in baselines.items() if b.rmse_n is not None and b.rmse_n <= model["rmse_n"]
        ],
        labels_at_cap=sum(capped.values()),
        fold=s.fold,
        against_truth=truth,
        label_noise_floor=floor,
        coverage=covered,
    )


def coverage(
    s: Split,
    scale: float,
    cv_precision_n: float,
    margin_n: float = SAFETY_MARGIN_N,
    k_sigma: float = INTERVAL_K_SIGMA,
) -> CoverageResult:
    """Per part and over all: the share of labels inside the interval the predictor would give
    (mean ± k sqrt(spread² + P_cv²)), below its lower bound, and below the safe force (lower
    bound minus the decision rule's margin)."""
    mean = s.predictions * scale
    half = interval_half_width(s.spread * scale, cv_precision_n, k_sigma)
    groups = coverage_by_group(s.labels * scale, mean - half, mean + half, margin_n, s.parts)
    return CoverageResult(
        k_sigma=k_sigma,
        margin_n=margin_n,
        cv_precision_n=cv_precision_n,
        per_part={
            k: PartCoverage(trials=c.n, inside=c.inside, below=c.below, below_safe=c.below_safe)
            for k, c in groups.items()
        },
    )
