"""Force labels from a pull log (paper: sections "Coupling Tactile Measurements and Pull Forces"
and "Normalization of the Maximum Pull Force").

The rule::

    T_slip = argmax_t { |F_z(t) - F_des(t)| < epsilon }      (the last time the force tracks)
    F_max  = F_z(T_slip)
    l      = (F_max - F_min) / (F_max_norm - F_min)

with epsilon = 3 N, F_min = 0 N and F_max_norm = 35 N by default. Forces are in newtons, positive
when they pull the gripper off the part; time in seconds.

Defined behaviour at the edges (see docs/dataset.md):

- arrays of unequal length, empty arrays, more than one dimension, non-finite or non-increasing
  time: :class:`~gripforce.errors.LabelError` naming the array and the index;
- a sample whose ``F_z`` or ``F_des`` is NaN is missing: it is never "within epsilon" and never
  counts as a loss of tracking;
- no sample within epsilon: :class:`UntrackedPullError` from :func:`slip_point`; the trial is
  ``failed`` in :func:`label_pull`;
- the force still tracks the command at the last valid sample (the pull stopped at the force
  cap, or the log ended, before any slip): the trial is censored, status
  ``no-slip-before-cap``. Its F_max is a lower bound, not a label.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from pydantic import Field, model_validator

from gripforce.config import ConfigModel, positive
from gripforce.errors import LabelError

__all__ = [
    "LabelParams",
    "TrialStatus",
    "PullLabel",
    "UntrackedPullError",
    "slip_index",
    "slip_point",
    "label_pull",
    "normalize",
    "denormalize",
]


class TrialStatus(enum.StrEnum):
    """Outcome of one trial."""

    OK = "ok"
    """Slip found: the trial carries a label."""
    CENSORED = "no-slip-before-cap"
    """The force still tracked the command when the pull stopped: F_max is a lower bound."""
    FAILED = "failed"
    """No usable pull (a device fault, or the force never tracked); the reason is recorded."""


class LabelParams(ConfigModel):
    """Parameters of the labelling rule; defaults are the paper's."""

    epsilon_n: positive() = Field(3.0, description="Tracking band |F_z - F_des| < epsilon, in N.")
    f_min_n: float = Field(0.0, description="Force that maps to label 0, in N.")
    f_max_norm_n: float = Field(35.0, description="Force that maps to label 1, in N.")

    @property
    def scale_n(self) -> float:
        """F_max_norm - F_min: the force of one label unit, N (the paper's 35 N)."""
        return self.f_max_norm_n - self.f_min_n

    @model_validator(mode="after")
    def _ordered(self) -> "LabelParams":
        if not self.f_max_norm_n > self.f_min_n:
            raise ValueError(f"f_max_norm_n ({self.f_max_norm_n:g}) must be greater than f_min_n ({self.f_min_n:g})")
        return self


class UntrackedPullError(LabelError):
    """No sample of the pull has ``|F_z - F_des| < epsilon``: the slip point is undefined."""


@dataclass(frozen=True)
class PullLabel:
    """The label of one pull, as :func:`label_pull` computes it."""

    status: TrialStatus
    t_slip_s: float | None
    """Slip time; for a censored pull, the last tracked time."""
    f_max_n: float | None
    """F_z at the slip time; for a censored pull, a lower bound of the slip force."""
    label: float | None
    """Normalised label in [0, 1]; ``None`` unless status is OK."""
    reason: str = ""


def _as_series(t: ArrayLike, f_des: ArrayLike, f_z: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    arrays = {}
    for name, value in (("t", t), ("f_des", f_des), ("f_z", f_z)):
        arr = np.asarray(value, dtype=np.float64)
        if arr.ndim != 1:
            raise LabelError(f"pull log: {name} must be one-dimensional, got shape {arr.shape}")
        arrays[name] = arr
    lengths = {name: arr.size for name, arr in arrays.items()}
    if len(set(lengths.values())) != 1:
        raise LabelError(
            "pull log: t, f_des and f_z must have equal length, got "
            + ", ".join(f"{k}={v}" for k, v in lengths.items())
        )
    if lengths["t"] == 0:
        raise LabelError("pull log: the arrays are empty")
    time = arrays["t"]
    bad = np.flatnonzero(~np.isfinite(time))
    if bad.size:
        raise LabelError(f"pull log: t[{bad[0]}] = {time[bad[0]]}: time must be finite")
    step = np.diff(time)
    bad = np.flatnonzero(step <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise LabelError(f"pull log: t[{i}] = {time[i]:g} after t[{i - 1}] = {time[i - 1]:g}: time must increase")
    return time, arrays["f_des"], arrays["f_z"]


def slip_index(t: ArrayLike, f_des: ArrayLike, f_z: ArrayLike, epsilon: float = 3.0) -> int:
    """Index of the last sample with ``|F_z - F_des| < epsilon``.

    Raises:
        LabelError: malformed arrays (see the module docstring).
        UntrackedPullError: no sample lies within epsilon.
    """
    if not epsilon > 0:
        raise LabelError(f"epsilon = {epsilon}: must be > 0")
    _, des, fz = _as_series(t, f_des, f_z)
    with np.errstate(invalid="ignore"):
        within = np.abs(fz - des) < epsilon  # NaN compares False: a missing sample never tracks
    hits = np.flatnonzero(within)
    if hits.size == 0:
        raise UntrackedPullError(f"pull log: F_z never came within {epsilon:g} N of F_des")
    return int(hits[-1])


def slip_point(t: ArrayLike, f_des: ArrayLike, f_z: ArrayLike, epsilon: float = 3.0) -> tuple[float, float]:
    """``(T_slip, F_max)`` by the paper's rule: the last time the force tracks the command
    within ``epsilon`` (N), and the measured force then.

    This is the bare rule; it does not say whether the pull was censored. Use
    :func:`label_pull` to label a trial.
    """
    i = slip_index(t, f_des, f_z, epsilon)
    return float(np.asarray(t, dtype=np.float64)[i]), float(np.asarray(f_z, dtype=np.float64)[i])


def label_pull(t: ArrayLike, f_des: ArrayLike, f_z: ArrayLike, params: LabelParams | None = None) -> PullLabel:
    """Label one pull log: OK with a label, CENSORED with a lower bound, or FAILED with a reason.

    Raises:
        LabelError: the arrays are malformed (unequal length, time not increasing, ...).
    """
    params = params or LabelParams()
    time, des, fz = _as_series(t, f_des, f_z)
    try:
        i = slip_index(time, des, fz, params.epsilon_n)
    except UntrackedPullError as exc:
        return PullLabel(TrialStatus.FAILED, None, None, None, reason=str(exc).removeprefix("pull log: "))
    t_slip, f_max = float(time[i]), float(fz[i])
    valid_after = np.isfinite(fz[i + 1 :]) & np.isfinite(des[i + 1 :])
    if not valid_after.any():
        return PullLabel(
            TrialStatus.CENSORED,
            t_slip,
            f_max,
            None,
            reason=f"force still tracked the command at the end of the pull (F_z = {f_max:.2f} N)",
        )
    label = float(np.clip(normalize(f_max, params.f_min_n, params.f_max_norm_n), 0.0, 1.0))
    return PullLabel(TrialStatus.OK, t_slip, f_max, label)


def normalize(f: ArrayLike, f_min: float = 0.0, f_max: float = 35.0) -> np.ndarray | float:
    """``(f - f_min) / (f_max - f_min)``: newtons to the normalised label scale (not clipped)."""
    if not f_max > f_min:
        raise LabelError(f"normalize: f_max ({f_max:g}) must be greater than f_min ({f_min:g})")
    out = (np.asarray(f, dtype=np.float64) - f_min) / (f_max - f_min)
    return float(out) if out.ndim == 0 else out


def denormalize(l: ArrayLike, f_min: float = 0.0, f_max: float = 35.0) -> np.ndarray | float:
    """The inverse of :func:`normalize`: ``f_min + l * (f_max - f_min)`` in N."""
    if not f_max > f_min:
        raise LabelError(f"denormalize: f_max ({f_max:g}) must be greater than f_min ({f_min:g})")
    out = f_min + np.asarray(l, dtype=np.float64) * (f_max - f_min)
    return float(out) if out.ndim == 0 else out
