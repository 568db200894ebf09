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

__all__ = ["AccuracyPrecision", "accuracy_precision", "accuracy_precision_by_group"]


@dataclass(frozen=True)
class AccuracyPrecision:
    """Accuracy and precision of one group of predictions, in N."""

    accuracy_n: float
    precision_n: float
    """NaN when ``n == 1``: a sample standard deviation needs two values."""
    n: int

    def __str__(self) -> str:
        return f"{self.accuracy_n:.3g} ± {self.precision_n:.3g}"


def _pair(labels: ArrayLike, predictions: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    l = np.asarray(labels, dtype=np.float64).ravel()
    p = np.asarray(predictions, dtype=np.float64).ravel()
    if l.size != p.size:
        raise ValueError(f"labels ({l.size}) and predictions ({p.size}) must have equal length")
    if l.size == 0:
        raise ValueError("accuracy and precision need at least one label")
    if not (np.isfinite(l).all() and np.isfinite(p).all()):
        raise ValueError("labels and predictions must be finite")
    return l, p


def accuracy_precision(labels: ArrayLike, predictions: ArrayLike, scale: float = 35.0) -> tuple[float, float]:
    """``(A, P)`` in N for normalised ``labels`` and ``predictions``.

    ``P`` is NaN for a single pair. Raises ValueError on unequal lengths, no data or
    non-finite values.
    """
    l, p = _pair(labels, predictions)
    d = l - p
    a = float(d.mean()) * scale
    prec = float(d.std(ddof=1)) * scale if d.size > 1 else float("nan")
    return a, prec


def accuracy_precision_by_group(
    labels: ArrayLike, predictions: ArrayLike, groups: Sequence[Hashable], scale: float = 35.0
) -> dict[Hashable, AccuracyPrecision]:
    """:func:`accuracy_precision` per group (for example per part), in order of first appearance."""
    l, p = _pair(labels, predictions)
    g = list(groups)
    if len(g) != l.size:
        raise ValueError(f"groups ({len(g)}) and labels ({l.size}) must have equal length")
    members: dict[Hashable, list[int]] = {}
    for i, key in enumerate(g):
        members.setdefault(key, []).append(i)
    out: dict[Hashable, AccuracyPrecision] = {}
    for key, idx in members.items():
        a, prec = accuracy_precision(l[idx], p[idx], scale)
        out[key] = AccuracyPrecision(a, prec, len(idx))
    return out
