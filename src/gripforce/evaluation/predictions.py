"""Per-trial predictions of an evaluation (``predictions.csv`` beside the report), for analyses
the report does not make: one row per trial and split, in newtons."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from gripforce.evaluation.evaluate import Evaluation
from gripforce.metrics import INTERVAL_K_SIGMA, interval_half_width

__all__ = ["COLUMNS", "write_predictions"]

COLUMNS = (
    "split",
    "trial_id",
    "part",
    "surface",
    "grip_force_n",
    "label_n",
    "prediction_n",
    "error_n",
    "lower_n",
    "upper_n",
    "inside_interval",
    "truth_n",
)
"""The file's columns. error_n is label - prediction (A and P of a split are its mean and
standard deviation); lower_n, upper_n and inside_interval are the interval the predictor gives
(mean ± k sqrt(spread² + P_cv²)), empty where one model predicts each trial (held-out folds);
truth_n is the simulator's true slip force, empty on real data."""


def write_predictions(ev: Evaluation, path: Path, k_sigma: float = INTERVAL_K_SIGMA) -> Path:
    """Write every split's trials to ``path`` (CSV with a header of :data:`COLUMNS`)."""
    cv_precision = ev.info.get("cv_precision_n")

    def newtons(v: np.ndarray) -> np.ndarray:
        return v * ev.scale + ev.f_min_n

    with path.open("w", newline="", encoding="utf-8") as f:
        out = csv.writer(f)
        out.writerow(COLUMNS)
        for s in ev.splits:
            label, pred, truth = newtons(s.labels), newtons(s.predictions), newtons(s.truths)
            half = (
                interval_half_width(s.spread * ev.scale, cv_precision, k_sigma)
                if s.spread is not None and cv_precision is not None
                else None
            )
            forces = s.grip_force_n if s.grip_force_n is not None else np.full(label.size, np.nan)
            surfaces = s.surfaces or [""] * label.size
            for i in range(label.size):
                row = [
                    s.kind.value,
                    s.ids[i],
                    s.parts[i],
                    surfaces[i],
                    _num(forces[i]),
                    _num(label[i]),
                    _num(pred[i]),
                    _num(label[i] - pred[i]),
                ]
                if half is not None:
                    lo, hi = pred[i] - half[i], pred[i] + half[i]
                    row += [_num(lo), _num(hi), int(lo <= label[i] <= hi)]
                else:
                    row += ["", "", ""]
                out.writerow(row + [_num(truth[i])])
    return path


def _num(v: float) -> str:
    return "" if not math.isfinite(float(v)) else f"{float(v):.4f}"
