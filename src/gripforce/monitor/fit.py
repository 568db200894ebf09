"""Fitting the monitor's thresholds on training trials (never on the trials it is scored on).

The stick ratio and the imprint change are measured over a sliding window, so they do not depend
on the thresholds; one pass of the monitor over the training trials records them per frame
(:func:`trial_features`), and the thresholds are then searched on those records: the SLIP rule
replayed for every setting of a grid (:func:`replay`), keeping the setting of the best balanced
accuracy among those within the false-alarm budget (fewest false alarms, then the longest hold,
on a tie). The replay counts each run of ``hold`` frames over a threshold as one alarm, where the
monitor re-arms after an alarm and waits for the gels to settle: an approximation the bench's
own pass (the real monitor) does not make.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gripforce.monitor.slip import MonitorParams, SlipMonitor
from gripforce.monitor.slipset import SlipTrial
from gripforce.monitor.videos import video_pair

__all__ = ["trial_features", "replay", "FitResult", "fit_thresholds"]

STICK_GRID = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
"""0.0 turns the stick-ratio criterion off."""
IMPRINT_GRID = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, float("inf"))
"""Grey levels (a still Mini gel: 0.35); inf turns the imprint criterion off."""
HOLD_GRID_S = (0.04, 0.08, 0.12, 0.2, 0.32)


def trial_features(trial: SlipTrial, params: MonitorParams, fps: float) -> np.ndarray:
    """Per frame: armed (0/1), then each jaw's stick ratio and imprint change; (frames, 5)."""
    monitor = SlipMonitor(fps, params)
    rows = []
    for a, b in video_pair(*trial.videos):
        frame = monitor.update(a, b)
        if frame.jaws is None:
            rows.append((0.0, 1.0, 0.0, 1.0, 0.0))
        else:
            left, right = frame.jaws
            rows.append((1.0, left.stick_ratio, left.imprint_change, right.stick_ratio, right.imprint_change))
    return np.asarray(rows, float)


def replay(features: np.ndarray, stick_min: float, imprint_max: float, hold: int) -> int:
    """How many alarms the SLIP rule raises on one trial's records."""
    armed = features[:, 0] > 0
    over = armed & (
        (np.minimum(features[:, 1], features[:, 3]) < stick_min)
        | (np.maximum(features[:, 2], features[:, 4]) > imprint_max)
    )
    alarms, run = 0, 0
    for o in over:
        run = run + 1 if o else 0
        if run == hold:
            alarms += 1
    return alarms


@dataclass(frozen=True)
class FitResult:
    params: MonitorParams
    balanced_accuracy: float
    recall: float
    false_alarms_per_min: float
    settings_tried: int


def fit_thresholds(
    records: Sequence[np.ndarray],
    slipped: Sequence[bool],
    base: MonitorParams,
    fps: float,
    max_false_alarms_per_min: float = 0.1,
) -> FitResult:
    """The grid's best setting on these (training) trials' records."""
    slips = np.asarray(slipped, bool)
    if slips.all() or not slips.any():
        raise ValueError("fitting needs trials that slipped and trials that did not")
    minutes = sum(len(r) for r, s in zip(records, slips) if not s) / fps / 60
    best: tuple[tuple[float, ...], FitResult] | None = None
    grid = list(itertools.product(STICK_GRID, IMPRINT_GRID, HOLD_GRID_S))
    for stick_min, imprint_max, hold_s in grid:
        hold = max(1, round(hold_s * fps))
        alarms = np.array([replay(r, stick_min, imprint_max, hold) for r in records])
        recall = float((alarms[slips] > 0).mean())
        specificity = float((alarms[~slips] == 0).mean())
        fa_rate = float(alarms[~slips].sum() / minutes)
        ba = (recall + specificity) / 2
        key = (float(fa_rate <= max_false_alarms_per_min), ba, -fa_rate, hold_s)
        if best is None or key > best[0]:
            params = base.model_copy(
                update={"stick_ratio_min": stick_min, "imprint_change_max": imprint_max, "hold_s": hold_s}
            )
            best = (key, FitResult(params, ba, recall, fa_rate, len(grid)))
    assert best is not None
    return best[1]
