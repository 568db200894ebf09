"""The paper's accuracy and precision (section "Training"), in newtons.

    A = mean(l - p)
    P = sqrt( sum((l - p - A)^2) / (N - 1) )

both multiplied by the normalisation force (35 N by default) and shown as ``A ± P``.
A positive A means the model predicts less than the label (it is conservative).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "AccuracyPrecision",
    "accuracy_precision",
    "accuracy_precision_by_group",
    "rmse",
    "INTERVAL_K_SIGMA",
    "SAFETY_MARGIN_N",
    "SAFETY_MARGIN_NM",
    "safety_margin",
    "interval_half_width",
    "Coverage",
    "coverage_by_group",
]


@dataclass(frozen=True)
class AccuracyPrecision:
    """Accuracy and precision of one group of predictions, in N."""

    accuracy_n: float
    precision_n: float
    """NaN when ``n == 1``: a sample standard deviation needs two values."""
    n: int
    rmse_n: float = float("nan")
    """sqrt(mean((l - p)^2)) in N: accuracy and precision in one number."""

    def __str__(self) -> str:
        return f"{self.accuracy_n:.3g} ± {self.precision_n:.3g}"


def _pair(labels: ArrayLike, predictions: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    lab = np.asarray(labels, dtype=np.float64).ravel()
    pred = np.asarray(predictions, dtype=np.float64).ravel()
    if lab.size != pred.size:
        raise ValueError(f"labels ({lab.size}) and predictions ({pred.size}) must have equal length")
    if lab.size == 0:
        raise ValueError("accuracy and precision need at least one label")
    if not (np.isfinite(lab).all() and np.isfinite(pred).all()):
        raise ValueError("labels and predictions must be finite")
    return lab, pred


def accuracy_precision(labels: ArrayLike, predictions: ArrayLike, scale: float = 35.0) -> tuple[float, float]:
    """``(A, P)`` in N for normalised ``labels`` and ``predictions``.

    ``P`` is NaN for a single pair. Raises ValueError on unequal lengths, no data or
    non-finite values.
    """
    lab, pred = _pair(labels, predictions)
    d = lab - pred
    a = float(d.mean()) * scale
    prec = float(d.std(ddof=1)) * scale if d.size > 1 else float("nan")
    return a, prec


def rmse(labels: ArrayLike, predictions: ArrayLike, scale: float = 35.0) -> float:
    """sqrt(mean((l - p)^2)) in N for normalised ``labels`` and ``predictions`` (same checks
    as :func:`accuracy_precision`)."""
    lab, pred = _pair(labels, predictions)
    return float(np.sqrt(np.mean((lab - pred) ** 2))) * scale


def accuracy_precision_by_group(
    labels: ArrayLike, predictions: ArrayLike, groups: Sequence[Hashable], scale: float = 35.0
) -> dict[Hashable, AccuracyPrecision]:
    """:func:`accuracy_precision` per group (for example per part), in order of first appearance."""
    lab, pred = _pair(labels, predictions)
    g = list(groups)
    if len(g) != lab.size:
        raise ValueError(f"groups ({len(g)}) and labels ({lab.size}) must have equal length")
    members: dict[Hashable, list[int]] = {}
    for i, key in enumerate(g):
        members.setdefault(key, []).append(i)
    out: dict[Hashable, AccuracyPrecision] = {}
    for key, idx in members.items():
        a, prec = accuracy_precision(lab[idx], pred[idx], scale)
        out[key] = AccuracyPrecision(a, prec, len(idx), rmse(lab[idx], pred[idx], scale))
    return out


INTERVAL_K_SIGMA = 2.0
"""The interval's half width in standard deviations: nominally 95 % for a normal error."""

SAFETY_MARGIN_N = 2.0
"""The default margin kept below the interval's lower end: the safe force is lower - margin."""

SAFETY_MARGIN_NM = 0.01
"""The twist's default margin, N m: to its 0.2 N m label unit about what 2 N is to the pull's 35 N."""


def safety_margin(unit: str) -> float:
    """The default margin in a run's unit: :data:`SAFETY_MARGIN_N`, or for a twist (N m)
    :data:`SAFETY_MARGIN_NM`; none for a lever (mm), which has no safe value."""
    if unit == "mm":
        return 0.0
    return SAFETY_MARGIN_NM if unit == "N m" else SAFETY_MARGIN_N


def interval_half_width(
    spread_n: ArrayLike, cv_precision_n: float, k_sigma: float = INTERVAL_K_SIGMA
) -> np.ndarray:
    """Half width of the prediction interval, N: ``k sqrt(spread² + P_cv²)``, the fold models'
    disagreement and the run's cross-validated precision (how far one good prediction still
    lies from its label) added in quadrature."""
    return k_sigma * np.sqrt(np.asarray(spread_n, dtype=np.float64) ** 2 + cv_precision_n**2)


@dataclass(frozen=True)
class Coverage:
    """How the labels of one group fall against their intervals."""

    n: int
    inside: float
    """Share of labels within [lower, upper]."""
    below: float
    """Share of labels below the lower bound: grips that hold less than the interval promised."""
    below_safe: float
    """Share below the safe force (lower bound minus the margin): where PROCEED would be wrong."""


def coverage_by_group(
    labels_n: ArrayLike, lower_n: ArrayLike, upper_n: ArrayLike, margin_n: float, groups: Sequence[Hashable]
) -> dict[Hashable, Coverage]:
    """:class:`Coverage` per group (in order of first appearance), then over all as ``"all"``."""
    lab = np.asarray(labels_n, dtype=np.float64).ravel()
    lo, hi = np.asarray(lower_n, dtype=np.float64).ravel(), np.asarray(upper_n, dtype=np.float64).ravel()
    g = list(groups)
    if not (lab.size == lo.size == hi.size == len(g)) or lab.size == 0:
        raise ValueError(
            f"coverage: labels ({lab.size}), bounds ({lo.size}, {hi.size}) and groups ({len(g)}) "
            "must be of one, non-zero length"
        )
    keys = list(dict.fromkeys(g))
    where = np.asarray([keys.index(k) for k in g])

    def cov(m: np.ndarray) -> Coverage:
        return Coverage(
            int(m.sum()),
            float(np.mean((lab[m] >= lo[m]) & (lab[m] <= hi[m]))),
            float(np.mean(lab[m] < lo[m])),
            float(np.mean(lab[m] < lo[m] - margin_n)),
        )

    out: dict[Hashable, Coverage] = {k: cov(where == i) for i, k in enumerate(keys)}
    out["all"] = cov(np.ones(lab.size, bool))
    return out
