"""The pull (the paper's steps 3-5) on any rig, with its safety limits checked in one place.

Each control cycle: command F_des(t) = F0 + i dF for t in [i dt, (i+1) dt), capped; read F_z and
z; check the limits; log; stop once the displacement exceeds dz, or once the profile has held
the cap for ``hold_at_cap_s`` without a slip (the trial is then censored). Force mode is left
on every exit path. A pull whose force signal is dead, stuck, saturated or flat (see
:func:`check_force_signal`) is a fault, never a label.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from pydantic import Field, model_validator

from gripforce.config import ConfigModel, within
from gripforce.data.records import PullLog
from gripforce.data.streams import FrameStream
from gripforce.errors import ConfigError
from gripforce.labels import force_signal_problem
from gripforce.rig.base import Arm, DeviceError, ForceModeLimits, SafetyState
from gripforce.wrench import Z_PULL, PullDirection

if TYPE_CHECKING:
    from gripforce.experiment.stream import StreamRecorder

__all__ = [
    "StepProfile",
    "PullLimits",
    "SafetyGuard",
    "LimitExceeded",
    "ForceSignalFault",
    "PullResult",
    "TwistProfile",
    "TwistLimits",
    "run_pull",
    "check_force_signal",
]


class StepProfile(ConfigModel):
    """F_des(t) = F0 + i dF for t in [i dt, (i+1) dt) (paper, section "Experimental Procedure")."""

    f0_n: within(0, 100) = Field(2.0, description="F0: the first step, N.")
    df_n: within(0.01, 20) = Field(
        1.0, description="dF: the increment, N. Below epsilon, so the force can settle into the band."
    )
    dt_s: within(0.01, 10) = Field(0.2, description="dt: the time between increments, s.")

    def at(self, t: float) -> float:
        return _staircase(self.f0_n, self.df_n, self.dt_s, t)


def _staircase(first: float, step: float, dt_s: float, t: float) -> float:
    """first + i step for t in [i dt, (i+1) dt): the paper's staircase, of a force or a torque."""
    return first + math.floor(t / dt_s + 1e-9) * step


class PullLimits(ConfigModel):
    """The safety and stop limits of a pull. Enforced by :class:`SafetyGuard` alone."""

    force_cap_n: within(1, 200) = Field(50.0, description="F_des never exceeds this, N.")
    abort_force_n: within(1, 300) = Field(70.0, description="A measured |F_z| above this aborts the pull, N.")
    dz_mm: within(0.05, 20) = Field(2.0, description="The slip threshold: stop once z exceeds it, mm.")
    abort_z_mm: within(0.1, 50) = Field(
        5.0, description="A displacement beyond this aborts (the stop failed), mm."
    )
    hold_at_cap_s: within(0.1, 60) = Field(
        1.0, description="How long to hold the cap without slip before stopping, s."
    )
    max_duration_s: within(1, 3600) = Field(120.0, description="No pull lasts longer, s.")
    speed_limit_mm_s: within(0.1, 250) = Field(50.0, description="Force mode's speed limit along z, mm/s.")

    @model_validator(mode="after")
    def _ordered(self) -> PullLimits:
        _exceeds(self, "abort_force_n", "force_cap_n")
        _exceeds(self, "abort_z_mm", "dz_mm")
        return self


def _exceeds(limits: ConfigModel, abort: str, limit: str) -> None:
    """An abort limit must lie beyond the limit it backs up (the cap, the stop travel)."""
    a, b = getattr(limits, abort), getattr(limits, limit)
    if a <= b:
        raise ValueError(f"{abort} ({a:g}) must exceed {limit} ({b:g})")


class TwistProfile(ConfigModel):
    """The twist's staircase, M_des(t) = M0 + i dM for t in [i dt, (i+1) dt), about the closing
    axis. Sized for the twists' capacities, 0.04-0.22 N m on the demo's simulated parts at F_G
    20-60 N (docs/simulator.md, "The twist")."""

    m0_nm: within(0, 10) = Field(0.005, description="M0: the first step, N m.")
    dm_nm: within(0.0005, 1) = Field(
        0.005, description="dM: the increment, N m. Below the twist's epsilon, so the torque can settle."
    )
    dt_s: within(0.01, 10) = Field(0.2, description="dt: the time between increments, s.")

    def at(self, t: float) -> float:
        return _staircase(self.m0_nm, self.dm_nm, self.dt_s, t)


class TwistLimits(ConfigModel):
    """The safety and stop limits of a twist. Enforced by :class:`SafetyGuard` alone."""

    torque_cap_nm: within(0.01, 10) = Field(0.5, description="M_des never exceeds this, N m.")
    abort_torque_nm: within(0.01, 20) = Field(
        1.0, description="A measured |M_x| above this aborts the twist, N m."
    )
    dtheta_deg: within(0.1, 45) = Field(
        15.0,
        description="The slip threshold: stop once the turn exceeds it, deg (the gel's stick angle is 5-7 "
        "degrees on the simulated parts).",
    )
    abort_theta_deg: within(0.2, 90) = Field(
        30.0, description="A turn beyond this aborts (the stop failed), deg."
    )
    hold_at_cap_s: within(0.1, 60) = Field(
        1.0, description="How long to hold the cap without slip before stopping, s."
    )
    max_duration_s: within(1, 3600) = Field(120.0, description="No twist lasts longer, s.")
    speed_limit_deg_s: within(0.1, 180) = Field(30.0, description="Force mode's speed limit about x, deg/s.")

    @model_validator(mode="after")
    def _ordered(self) -> TwistLimits:
        _exceeds(self, "abort_torque_nm", "torque_cap_nm")
        _exceeds(self, "abort_theta_deg", "dtheta_deg")
        return self


@dataclass(frozen=True)
class _Bounds:
    """A pull's or a twist's limits in its own units (N and mm, N m and deg)."""

    cap: float
    abort_load: float
    stop_travel: float
    abort_travel: float
    hold_at_cap_s: float
    max_duration_s: float
    unit: str
    travel_unit: str
    load: str
    travel: str

    @classmethod
    def of(cls, limits: PullLimits | TwistLimits) -> _Bounds:
        if isinstance(limits, TwistLimits):
            return cls(
                limits.torque_cap_nm,
                limits.abort_torque_nm,
                limits.dtheta_deg,
                limits.abort_theta_deg,
                limits.hold_at_cap_s,
                limits.max_duration_s,
                "N m",
                "deg",
                "torque",
                "turn",
            )
        return cls(
            limits.force_cap_n,
            limits.abort_force_n,
            limits.dz_mm,
            limits.abort_z_mm,
            limits.hold_at_cap_s,
            limits.max_duration_s,
            "N",
            "mm",
            "force",
            "displacement",
        )


class LimitExceeded(DeviceError):
    """A safety limit broke during a pull."""


class ForceSignalFault(DeviceError):
    """The F/T signal of a pull cannot be a measurement: dead, stuck, saturated or flat."""


def check_force_signal(
    f_des: np.ndarray, f_z: np.ndarray, epsilon_n: float = 3.0, step: float = 1.0, unit: str = "N"
) -> None:
    """Raise :class:`ForceSignalFault` unless F_z looks like a live sensor's reading
    (:func:`gripforce.labels.force_signal_problem` says what that means)."""
    problem = force_signal_problem(f_des, f_z, epsilon_n, step=step, unit=unit)
    if problem is not None:
        raise ForceSignalFault(problem)


def _signal_band(profile: StepProfile | TwistProfile) -> tuple[float, float, str]:
    """The live-signal check's epsilon, step and unit: the paper's 3 N and 1 N for a pull; three
    and one of the staircase's increments for a twist."""
    if isinstance(profile, TwistProfile):
        return 3.0 * profile.dm_nm, profile.dm_nm, "N m"
    return 3.0, 1.0, "N"


class SafetyGuard:
    """The one place force, torque, displacement and rotation limits are enforced."""

    def __init__(self, limits: PullLimits | TwistLimits) -> None:
        self.limits = limits
        self._b = _Bounds.of(limits)

    def command(self, f_des: float) -> float:
        """The load that may be commanded for a desired one: never above the cap, never negative."""
        b = self._b
        if not math.isfinite(f_des):
            raise LimitExceeded(f"commanded {b.load} {f_des} is not finite")
        return min(max(f_des, 0.0), b.cap)

    def check(self, f_z: float, z_mm: float, safety: SafetyState) -> None:
        """Raise unless the arm is in its normal safety state and within the abort limits (the
        load and the travel along the pull, in its units)."""
        b = self._b
        if safety is not SafetyState.NORMAL:
            raise LimitExceeded(f"arm safety state {safety.value}")
        if not math.isfinite(f_z) or abs(f_z) > b.abort_load:
            d = 4 if b.unit == "N m" else 1  # a tenth of a newton, a ten-thousandth of a N m
            raise LimitExceeded(
                f"measured {b.load} {f_z:.{d}f} {b.unit} beyond the abort limit {b.abort_load:g} {b.unit}"
            )
        if not math.isfinite(z_mm) or abs(z_mm) > b.abort_travel:
            raise LimitExceeded(
                f"{b.travel} {z_mm:.2f} {b.travel_unit} beyond the abort limit "
                f"{b.abort_travel:g} {b.travel_unit}"
            )


@dataclass(frozen=True)
class PullResult:
    log: PullLog
    stopped_by: Literal["displacement", "force_cap", "duration"]
    stream: FrameStream | None = None
    """Both jaws' frames over the pull, where a recorder was given."""


def run_pull(
    arm: Arm,
    profile: StepProfile | TwistProfile,
    limits: PullLimits | TwistLimits,
    direction: PullDirection = Z_PULL,
    recorder: StreamRecorder | None = None,
) -> PullResult:
    """Pull with the step profile until the travel passes its threshold (or the cap is held);
    returns the log. Along ``direction``, the log's F_z and z are the force and the travel along
    the pull; for the twist (with a :class:`TwistProfile` and :class:`TwistLimits`) the torque
    about the closing axis (N m) and the turn about it (deg). ``recorder`` records the tactile
    frame stream on the log's clock (:mod:`gripforce.experiment.stream`); it is stopped on
    every exit, after force mode.

    Raises:
        LimitExceeded, DeviceError: a limit broke or a device failed (the stream's included);
            force mode is stopped first.
        ForceSignalFault: the force signal was dead, stuck, saturated or flat.
        ConfigError: a twist without the twist's profile and limits, or a pull with them.
    """
    if direction.twist != isinstance(limits, TwistLimits) or direction.twist != isinstance(
        profile, TwistProfile
    ):
        raise ConfigError(
            f"pull along {direction.name}: needs "
            + (
                "the twist's TwistProfile and TwistLimits"
                if direction.twist
                else "a StepProfile and PullLimits"
            )
        )
    guard = SafetyGuard(limits)
    bounds = _Bounds.of(limits)
    if isinstance(limits, TwistLimits):
        fm = ForceModeLimits(twist=True, speed_deg_s=limits.speed_limit_deg_s)
    else:
        fm = ForceModeLimits(speed_mm_s=limits.speed_limit_mm_s, tilt_deg=direction.tilt_deg)
    axis = direction.axis
    travel = arm.tcp_turn_deg if direction.twist else arm.tcp_z_mm
    t_log: list[float] = []
    f_des_log: list[float] = []
    f_z_log: list[float] = []
    z_log: list[float] = []
    m_x_log: list[float | None] = []  # the torque about the closing axis, for a translation's lever
    stopped_by: Literal["displacement", "force_cap", "duration"] = "duration"
    capped_since: float | None = None
    arm.zero_ft_sensor()
    t0 = arm.wait_cycle()
    t = 0.0
    stream: FrameStream | None = None
    stream_fault: DeviceError | None = None
    if recorder is not None:
        recorder.start()
    try:
        while t <= bounds.max_duration_s:
            f_des = guard.command(profile.at(t))
            wrench = [0.0] * 6
            wrench[axis] = f_des
            arm.force_mode(wrench, fm)
            now = arm.wait_cycle() - t0
            f_z = float(arm.tcp_wrench()[axis])
            m_x = None if direction.twist else arm.closing_torque_nm()
            z = float(travel())
            guard.check(f_z, z, arm.safety())
            t_log.append(t)
            f_des_log.append(f_des)
            f_z_log.append(f_z)
            z_log.append(z)
            m_x_log.append(m_x)
            if recorder is not None:
                recorder.poll(t)
            if z > bounds.stop_travel:
                stopped_by = "displacement"
                break
            if f_des >= bounds.cap:
                capped_since = t if capped_since is None else capped_since
                if t - capped_since >= bounds.hold_at_cap_s:
                    stopped_by = "force_cap"
                    break
            t = now
    finally:
        try:
            arm.stop_force_mode()
        finally:  # the stream's readers end even where force mode's stop raised
            if recorder is not None:
                try:
                    stream = recorder.stop()
                except Exception as exc:  # raised below, unless the pull is failing already
                    stream_fault = (
                        exc if isinstance(exc, DeviceError) else DeviceError(f"frame stream: {exc}")
                    )
    if stream_fault is not None:
        raise stream_fault
    check_force_signal(np.asarray(f_des_log), np.asarray(f_z_log), *_signal_band(profile))
    torque = None if None in m_x_log else m_x_log  # a twist's is its load; or the arm cannot tell its sign
    log = PullLog(t_log, f_des_log, f_z_log, z_log, rate_hz=1.0 / arm.period_s, m_x=torque)
    return PullResult(log, stopped_by, stream)
