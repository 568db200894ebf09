"""Force labels from a pull log (paper: sections "Coupling Tactile Measurements and Pull Forces"
and "Normalization of the Maximum Pull Force").

The rule::

    T_slip = argmax_t { |F_z(t) - F_des(t)| < epsilon }      (the last time the force tracks)
    F_max  = F_z(T_slip)
    l      = (F_max - F_min) / (F_max_norm - F_min)

with epsilon = 3 N, F_min = 0 N and F_max_norm = 35 N by default. Forces are in newtons, positive
when they pull the gripper off the part; time in seconds.

Where the paper's rule is silent or fooled, this module decides (see docs/dataset.md):

- a pull that ended because the displacement passed dz slipped: the paper's stability region
  is left, so it is never censored, however its last sample lies. Its slip time is the last
  in-band sample before the *departure*, the start of the last out-of-band stretch of at least
  ``depart_s``; in-band samples after it (noise brushing the band while the part slides, or
  one sample at the very end) do not undo the departure. A dz-stopped pull with no departure
  that long falls back to the bare rule;
- a pull that stopped for another reason (the force cap held, the log ended) while the force
  still tracked the command at the last valid sample is censored, status
  ``no-slip-before-cap``: its F_max is a lower bound, not a label;
- a force signal that is dead, stuck, saturated or flat (:func:`force_signal_problem`) fails
  the trial with the reason: it is no measurement;
- arrays of unequal length, empty arrays, more than one dimension, non-finite or non-increasing
  time: :class:`~gripforce.errors.LabelError` naming the array and the index;
- a sample whose ``F_z`` or ``F_des`` is NaN is missing: it is never "within epsilon" and never
  counts as a loss of tracking;
- no sample within epsilon: :class:`UntrackedPullError` from :func:`slip_point`; the trial is
  ``failed`` in :func:`label_pull`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from pydantic import Field, model_validator

from gripforce.config import ConfigModel, positive, within
from gripforce.errors import LabelError

__all__ = [
    "LabelParams",
    "TWIST_LABELS",
    "LEVER_LABELS",
    "TrialStatus",
    "PullLabel",
    "UntrackedPullError",
    "slip_index",
    "slip_point",
    "label_pull",
    "pull_lever",
    "LEVER_MIN_SAMPLES",
    "force_signal_problem",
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
    depart_s: within(0, 1) = Field(
        0.02,
        description="A dz-stopped pull departs the band at the start of its last out-of-band stretch this "
        "long, s "
        "(10 samples at 500 Hz: longer than the sensor noise's 4 ms correlation, shorter than a slip's "
        "run-away).",
    )

    @property
    def scale_n(self) -> float:
        """F_max_norm - F_min: the force of one label unit, N (the paper's 35 N)."""
        return self.f_max_norm_n - self.f_min_n

    @model_validator(mode="after")
    def _ordered(self) -> LabelParams:
        if not self.f_max_norm_n > self.f_min_n:
            raise ValueError(
                f"f_max_norm_n ({self.f_max_norm_n:g}) must be greater than f_min_n ({self.f_min_n:g})"
            )
        return self


TWIST_LABELS = LabelParams(epsilon_n=0.015, f_min_n=0.0, f_max_norm_n=0.2)
"""The twist's rule by default, the paper's rule in N m: epsilon 0.015 N m (three of the twist's
0.005 N m increments, as the paper's 3 N are three of its 1 N), the label's unit 0.2 N m (above all
but a few of the simulated parts' twist capacities, 0.04-0.22 N m at F_G 20-60 N, as 35 N is above
their pulls')."""


LEVER_LABELS = LabelParams(epsilon_n=3.0, f_min_n=-10.0, f_max_norm_n=10.0)
"""A lever run's rule (``TrainConfig.target: lever``), in mm: label 0 is -10 mm, label 1 +10 mm
(:func:`pull_lever`'s reading, clipped there). The simulated parts' levers spread by 1.6 mm about
zero and reach 7 mm at the most; the gripper's pads are 20 mm wide. ``epsilon_n`` labels nothing:
a lever is read from the stick, not from where the force leaves its band."""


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
        raise LabelError(
            f"pull log: t[{i}] = {time[i]:g} after t[{i - 1}] = {time[i - 1]:g}: time must increase"
        )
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


def force_signal_problem(
    f_des: ArrayLike,
    f_z: ArrayLike,
    epsilon_n: float = 3.0,
    min_run: int = 10,
    step: float = 1.0,
    unit: str = "N",
) -> str | None:
    """Why F_z cannot be a live sensor's reading, or None if it can.

    A real F/T reading carries noise (the UR5e's is about +-4 N peak), so it never repeats one
    value exactly over ``min_run`` samples while the command moves by a ``step`` or more: that is
    a stuck or dead channel, or one saturated at its rail. And while the command rises by
    2 epsilon (with the part held, or slipping, F_z must follow or the arm passes dz first), F_z
    spanning less than epsilon is a flat signal, such as an unplugged amplifier. A twist's
    torque is checked alike in its own ``unit`` (N m).
    """
    des, fz = np.asarray(f_des, dtype=np.float64), np.asarray(f_z, dtype=np.float64)
    twist = unit == "N m"
    kind, cmd, read = ("torque", "M_des", "M_x") if twist else ("force", "F_des", "F_z")
    dv, dc = (4, 3) if twist else (2, 1)  # digits of a reading, of a command
    if fz.size == 0:
        return f"the pull logged no {kind} samples"
    change = np.flatnonzero(np.diff(fz) != 0)
    bounds = np.concatenate(([0], change + 1, [fz.size]))  # runs of exactly equal samples
    long = np.flatnonzero(np.diff(bounds) >= min_run)  # a live signal has none: the loop is short
    for start, end in zip(bounds[long], bounds[long + 1]):
        if np.ptp(des[start:end]) >= step:
            value = float(fz[start])
            if value == 0.0:
                what = f"dead (it reads 0 {unit})"
            elif abs(value) >= np.nanmax(np.abs(fz)):
                what = f"saturated at {value:.{dv}f} {unit}"
            else:
                what = f"stuck at {value:.{dv}f} {unit}"
            return (
                f"{kind} signal {what}: {end - start} samples unchanged while {cmd} went "
                f"{des[start]:.{dc}f} -> {des[end - 1]:.{dc}f} {unit}; check the F/T sensor"
            )
    rose, span = float(np.nanmax(des) - np.nanmin(des)), float(np.nanmax(fz) - np.nanmin(fz))
    if rose >= 2 * epsilon_n and span < epsilon_n:
        return (
            f"{kind} signal flat: {read} spans {span:.{dv}f} {unit} while {cmd} rose by "
            f"{rose:.{dc}f} {unit}; "
            "check the F/T sensor"
        )
    return None


def _departure(time: np.ndarray, inside: np.ndarray, valid: np.ndarray, depart_s: float) -> int | None:
    """Index of the first sample of the last out-of-band stretch lasting at least ``depart_s``
    (missing samples neither break nor extend a stretch), or None."""
    idx = np.flatnonzero(valid)
    out = ~inside[idx]
    # runs of out-of-band among the valid samples: starts and ends (inclusive) in idx positions
    edges = np.diff(np.concatenate(([0], out.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    period = float(np.median(np.diff(time))) if time.size > 1 else 0.0
    for s, e in zip(starts[::-1], ends[::-1]):
        if time[idx[e]] - time[idx[s]] + period >= depart_s - 1e-12:
            return int(idx[s])
    return None


def label_pull(
    t: ArrayLike,
    f_des: ArrayLike,
    f_z: ArrayLike,
    params: LabelParams | None = None,
    *,
    passed_dz: bool = False,
    unit: str = "N",
) -> PullLabel:
    """Label one pull log: OK with a label, CENSORED with a lower bound, or FAILED with a reason.

    ``passed_dz`` says the pull ended because the displacement passed the slip threshold dz
    (the pull's ``stopped_by == "displacement"``; for a stored log, its last z above dz). A
    twist's log is labelled by the same rule in N m (``unit``; ``params`` then the twist's rule,
    :data:`TWIST_LABELS`).

    Raises:
        LabelError: the arrays are malformed (unequal length, time not increasing, ...).
    """
    params = params or LabelParams()
    time, des, fz = _as_series(t, f_des, f_z)
    twist = unit == "N m"
    step = params.epsilon_n / 3.0 if twist else 1.0  # the staircase's increment, at most
    problem = force_signal_problem(des, fz, params.epsilon_n, step=step, unit=unit)
    if problem is not None:
        return PullLabel(TrialStatus.FAILED, None, None, None, reason=problem)
    valid = np.isfinite(fz) & np.isfinite(des)
    with np.errstate(invalid="ignore"):
        inside = valid & (np.abs(fz - des) < params.epsilon_n)
    cut = _departure(time, inside, valid, params.depart_s) if passed_dz else None
    hits = np.flatnonzero(inside[:cut] if cut is not None else inside)
    if hits.size == 0:
        where = "before the pull departed the band" if cut is not None and inside.any() else ""
        return PullLabel(
            TrialStatus.FAILED,
            None,
            None,
            None,
            reason=f"{'M_x' if twist else 'F_z'} never came within {params.epsilon_n:g} {unit} of "
            f"{'M_des' if twist else 'F_des'} {where}".strip(),
        )
    i = int(hits[-1])
    t_slip, f_max = float(time[i]), float(fz[i])
    if not passed_dz and not valid[i + 1 :].any():
        return PullLabel(
            TrialStatus.CENSORED,
            t_slip,
            f_max,
            None,
            reason=(
                f"torque still tracked the command at the end of the twist (M_x = {f_max:.4f} N m)"
                if twist
                else f"force still tracked the command at the end of the pull (F_z = {f_max:.2f} N)"
            ),
        )
    label = float(np.clip(normalize(f_max, params.f_min_n, params.f_max_norm_n), 0.0, 1.0))
    return PullLabel(TrialStatus.OK, t_slip, f_max, label)


LEVER_MIN_SAMPLES = 25
"""The fewest samples of the stick a pull's lever is read from (0.05 s at the paper's 500 Hz)."""


def pull_lever(t: ArrayLike, f_z: ArrayLike, m_x: ArrayLike, t_slip_s: float) -> float | None:
    """The lever about the closing axis of a pull's force as it slips, mm: where the resultant of
    the contact's resistance crosses the contact plane's axis across the pull (y_c for a z pull,
    -z_c for a y pull; docs/campaign.md, "The lever of a pull").

    The wrist reads m_x = F lever while the arm holds the turn, so the lever is the
    least-squares slope of the torque ``m_x`` (N m) on the force ``f_z`` (N), times 1000, over the
    stick: every sample up to ``t_slip_s``, the force rising from zero to the slip's. The line has
    an intercept: the F/T sensor is zeroed on one noisy sample before the pull, and an offset of
    the force or the torque would bias a line through the origin (a torque offset of one sigma of
    the UR5e's, 0.067 N m, by some 5 mm at a pull's typical 12 N). The force's own noise
    attenuates the slope by var(noise) / var(force), some 4 % on the simulated pulls. None where
    fewer than :data:`LEVER_MIN_SAMPLES` samples qualify, or the force did not vary over them.

    Raises:
        LabelError: the arrays are malformed (unequal length, not one-dimensional).
    """
    time, force, torque = (np.asarray(a, dtype=np.float64) for a in (t, f_z, m_x))
    if not (time.ndim == force.ndim == torque.ndim == 1 and time.size == force.size == torque.size):
        raise LabelError(
            f"pull lever: t, f_z and m_x must be one-dimensional and of one length, got shapes "
            f"{time.shape}, {force.shape}, {torque.shape}"
        )
    use = (time <= t_slip_s) & np.isfinite(force) & np.isfinite(torque)
    if int(use.sum()) < LEVER_MIN_SAMPLES:
        return None
    f, m = force[use] - force[use].mean(), torque[use] - torque[use].mean()
    if not f @ f > 0:
        return None
    return float(1000.0 * (f @ m) / (f @ f))


def normalize(f: ArrayLike, f_min: float = 0.0, f_max: float = 35.0) -> np.ndarray | float:
    """``(f - f_min) / (f_max - f_min)``: newtons to the normalised label scale (not clipped)."""
    if not f_max > f_min:
        raise LabelError(f"normalize: f_max ({f_max:g}) must be greater than f_min ({f_min:g})")
    out = (np.asarray(f, dtype=np.float64) - f_min) / (f_max - f_min)
    return float(out) if out.ndim == 0 else out


def denormalize(label: ArrayLike, f_min: float = 0.0, f_max: float = 35.0) -> np.ndarray | float:
    """The inverse of :func:`normalize`: ``f_min + l * (f_max - f_min)`` in N."""
    if not f_max > f_min:
        raise LabelError(f"denormalize: f_max ({f_max:g}) must be greater than f_min ({f_min:g})")
    out = f_min + np.asarray(label, dtype=np.float64) * (f_max - f_min)
    return float(out) if out.ndim == 0 else out
