"""The decision on a process wrench: three runs' capacities, one closed shape, PROCEED or REGRIP.

A process loads a grip with a wrench w = (f_y, f_z, m_x) in the gripper's frame (N, N, N m;
docs/simulator.md, "The permitted wrench"). Three runs, trained on the pulls along y, along z
and on the twist (``train --pull``), predict the grip's constrained capacities F_y, F_z and M_x
from one image pair. The decision builds the closed shape of :mod:`gripforce.wrench` from each
capacity's *lower* interval end and answers PROCEED only where w lies inside that shape, shrunk
by the shape's own largest overestimate:

    PROCEED  iff  (1 + shape_margin) * max over centres c on the disc  load_c(w)  <=  1

The friction centre (y_c, z_c) decides as well: a contact off the closing axis turns under a
load through it. Given two lever runs (``train --target lever``, along z and along y), the
centre lies within the box of their intervals, y_c = lever_z and z_c = -lever_y, and the worst
of :data:`BOX` x :data:`BOX` centres over it decides. Without them it is taken as unknown within
``centre_radius_mm`` of the closing axis, and the worst centre decides (:data:`RIM` centres on
the disc's rim, :data:`RIM` // 3 on half its radius, and the axis). At each centre the torque
the contact carries about it, M_c, follows from M_x (``ApproxLimitSurface.from_pulls``), at
least ``torque_radius_mm`` times the mean of F_y and F_z: a contact has area.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field

from gripforce.config import ConfigModel, within
from gripforce.deploy.predictor import InputError, Prediction, Predictor
from gripforce.errors import GripforceError
from gripforce.wrench import (
    CENTRE_RADIUS_MM,
    FITTED_EXPONENT,
    SHAPE_MARGIN,
    TORQUE_EXPONENT,
    TORQUE_RADIUS_MM,
    ApproxLimitSurface,
)

__all__ = [
    "BOX",
    "LEVERS",
    "RIM",
    "COMPONENTS",
    "CapacityPrediction",
    "WrenchDecision",
    "WrenchPredictor",
    "WrenchRule",
    "decide_wrench",
    "parse_wrench",
    "safe_surfaces",
    "wrench_answer",
]

COMPONENTS: tuple[str, ...] = ("y", "z", "twist")
"""The capacities a wrench decision needs, by the pull direction of the run that predicts each."""

LEVERS: tuple[str, ...] = ("lever_z", "lever_y")
"""The optional lever runs of a wrench decision, by their key: the z pull's (y_c) and the y
pull's (-z_c), each trained with ``--target lever``."""

RIM = 24
"""Centres on the disc's rim the worst case is taken over."""

BOX = 5
"""Centres along each side of the levers' box the worst case is taken over (a BOX x BOX grid)."""


class WrenchRule(ConfigModel):
    """How conservative the wrench decision is (docs/service.md, "The process wrench")."""

    shape_margin: within(0, 1) = Field(
        SHAPE_MARGIN,
        description="The closed shape is shrunk by 1/(1 + this): its largest overestimate of the integrated "
        "limit surface, as a share.",
    )
    centre_radius_mm: within(0, 20) = Field(
        CENTRE_RADIUS_MM,
        description="The friction centre is taken to lie within this distance of the closing axis, mm; the "
        "worst centre decides.",
    )
    torque_radius_mm: within(0, 20) = Field(
        TORQUE_RADIUS_MM,
        description="The torque about the friction centre is at least this times the mean of F_y and F_z "
        "(mm; 0: as the pulls give it, and a centre they leave no torque about regrips).",
    )
    exponent: within(1, 4) = Field(FITTED_EXPONENT, description="The shape's exponent n.")
    torque_exponent: within(1, 4) = Field(
        TORQUE_EXPONENT, description="m of the torque about the centre's derivation from M_x (from_pulls)."
    )
    max_spread_n: within(0, 100) = Field(
        5.0, description="Regrip whenever the y or z run's fold models disagree by more (std), N."
    )
    max_spread_nm: within(0, 100) = Field(
        0.03, description="Regrip whenever the twist run's fold models disagree by more (std), N m."
    )
    max_spread_mm: within(0, 20) = Field(
        2.0, description="Regrip whenever a lever run's fold models disagree by more (std), mm."
    )

    def centres(self, box: tuple[tuple[float, float], tuple[float, float]] | None = None) -> np.ndarray:
        """The centres (y_c, z_c) the worst case is taken over, mm. With ``box`` (the levers'
        ranges of y_c and of z_c), a :data:`BOX` x :data:`BOX` grid over it; else the disc of
        ``centre_radius_mm``: (:data:`RIM` + :data:`RIM` // 3 + 1, 2), the axis alone for a
        radius of 0."""
        if box is not None:
            ys, zs = (np.linspace(lo, hi, BOX) for lo, hi in box)
            return np.stack(np.meshgrid(ys, zs, indexing="ij"), axis=-1).reshape(-1, 2)
        r = self.centre_radius_mm
        if r == 0:
            return np.zeros((1, 2))
        rim = np.linspace(0.0, 2.0 * np.pi, RIM, endpoint=False)
        half = rim[::3]
        return np.concatenate(
            [
                np.stack([r * np.cos(rim), r * np.sin(rim)], axis=1),
                np.stack([0.5 * r * np.cos(half), 0.5 * r * np.sin(half)], axis=1),
                np.zeros((1, 2)),
            ]
        )


@dataclass(frozen=True)
class CapacityPrediction:
    """One grip's three capacities, each its run's prediction, and its levers where lever runs
    predict them (their ``force_n`` and interval are in mm)."""

    y: Prediction
    z: Prediction
    twist: Prediction
    lever_z: Prediction | None = None
    """The z pull's lever: the friction centre's y_c, mm."""
    lever_y: Prediction | None = None
    """The y pull's lever: minus the friction centre's z_c, mm."""

    def lower(self) -> tuple[float, float, float]:
        """The interval's lower ends (F_y N, F_z N, M_x N m)."""
        return (self.y.lower_n, self.z.lower_n, self.twist.lower_n)

    def centre_box(self) -> tuple[tuple[float, float], tuple[float, float]] | None:
        """Where the levers' intervals put the friction centre: ((y_c low, high), (z_c low,
        high)), mm; None without lever runs."""
        if self.lever_z is None or self.lever_y is None:
            return None
        return (self.lever_z.lower_n, self.lever_z.upper_n), (-self.lever_y.upper_n, -self.lever_y.lower_n)

    def to_dict(self) -> dict[str, Any]:
        names = COMPONENTS + tuple(k for k in LEVERS if getattr(self, k) is not None)
        return {name: getattr(self, name).to_dict() for name in names}


def parse_wrench(values: Any, name: str = "wrench") -> tuple[float, float, float]:
    """Three finite numbers (f_y N, f_z N, m_x N m), each within the service's bounds.

    Raises:
        InputError: not three numbers, or one is not finite or out of range, naming it.
    """
    try:
        items = list(values)
    except TypeError:
        raise InputError(f"{name}: must be three numbers (f_y N, f_z N, m_x N m)") from None
    if len(items) != 3:
        raise InputError(f"{name}: {len(items)} numbers given; must be three (f_y N, f_z N, m_x N m)")
    out = []
    for label, v, bound in zip(("f_y_n", "f_z_n", "m_x_nm"), items, (1000.0, 1000.0, 100.0), strict=True):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(f"{name}.{label} = {v!r}: must be a finite number")
        if abs(v) > bound:
            raise InputError(f"{name}.{label} = {v!r}: must lie within +-{bound:g}")
        out.append(float(v))
    return out[0], out[1], out[2]


def safe_surfaces(
    capacities: tuple[float, float, float],
    rule: WrenchRule,
    box: tuple[tuple[float, float], tuple[float, float]] | None = None,
) -> tuple[np.ndarray, list[ApproxLimitSurface | None]]:
    """The closed shape through ``capacities`` (F_y N, F_z N, M_x N m) at each centre the worst
    case is taken over (:meth:`WrenchRule.centres`: the levers' ``box``, else the rule's disc),
    M_c at least the rule's floor; None at a centre where, with no floor, M_x is no more than the
    centre's slides make a twist about the axis. Returns (centres, shapes)."""
    f_y, f_z, m_x = capacities
    floor = rule.torque_radius_mm * 0.5 * (f_y + f_z) / 1000.0
    centres = rule.centres(box)
    shapes: list[ApproxLimitSurface | None] = []
    for y_c, z_c in centres:
        try:
            shapes.append(
                ApproxLimitSurface.from_pulls(
                    f_y,
                    f_z,
                    m_x,
                    float(y_c),
                    float(-z_c),
                    exponent=rule.exponent,
                    min_m_c_nm=floor,
                    torque_exponent=rule.torque_exponent,
                )
            )
        except ValueError:
            shapes.append(None)
    return centres, shapes


@dataclass(frozen=True)
class WrenchDecision:
    """The decision on one process wrench."""

    action: Literal["PROCEED", "REGRIP"]
    wrench: tuple[float, float, float]
    """The process wrench (f_y N, f_z N, m_x N m)."""
    load: float
    """(1 + shape_margin) times the worst centre's load g(w)^(1/n) on the shape through the lower
    ends: at most 1 to proceed. inf where no shape could be built: the members disagree, a
    capacity's lower end is not above zero, or (with no torque floor) a centre has no torque."""
    margin: float
    """1 - load: the share of the safe intercept along the wrench it leaves unused (negative
    beyond it)."""
    safe_scale: float
    """How many times this wrench the decision would still PROCEED with (1 / load)."""
    safe_capacities: tuple[float, float, float]
    """The capacities the shape is built through: each interval's lower end (N, N, N m)."""
    worst_centre_mm: tuple[float, float] | None
    """The centre (y_c, z_c) that decided, mm."""
    reason: str

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        for key in ("load", "safe_scale"):
            if not math.isfinite(out[key]):
                out[key] = None  # JSON has no inf
        if not math.isfinite(out["margin"]):
            out["margin"] = None
        return out


def decide_wrench(
    caps: CapacityPrediction, wrench: tuple[float, float, float], rule: WrenchRule | None = None
) -> WrenchDecision:
    """PROCEED if the members agree on every capacity, every lower end is above zero and the
    wrench lies inside the shrunk shape through the lower ends at every centre of the disc.

    Raises:
        InputError: ``wrench`` is not three finite numbers within bounds.
    """
    rule = rule or WrenchRule()
    w = parse_wrench(wrench)
    low = caps.lower()

    def regrip(
        reason: str, load: float = math.inf, centre: tuple[float, float] | None = None
    ) -> WrenchDecision:
        return WrenchDecision(
            "REGRIP", w, load, 1.0 - load, 1.0 / load if load > 0 else math.inf, low, centre, reason
        )

    box = caps.centre_box()
    for name, pred, limit, unit in (
        ("y", caps.y, rule.max_spread_n, "N"),
        ("z", caps.z, rule.max_spread_n, "N"),
        ("twist", caps.twist, rule.max_spread_nm, "N m"),
        ("z lever", caps.lever_z, rule.max_spread_mm, "mm"),
        ("y lever", caps.lever_y, rule.max_spread_mm, "mm"),
    ):
        if pred is not None and pred.spread_n > limit:
            return regrip(
                f"the {name} run's fold models disagree: spread {pred.spread_n:.4g} {unit} > {limit:g} {unit}"
            )
    for label, value, unit in zip(("F_y", "F_z", "M_x"), low, ("N", "N", "N m"), strict=True):
        if not value > 0:
            return regrip(f"{label}'s interval reaches {value:.4g} {unit}: no capacity is assured")
    centres, shapes = safe_surfaces(low, rule, box)
    within = (
        f"within {rule.centre_radius_mm:g} mm of the axis"
        if box is None
        else f"within the levers' intervals (y_c {box[0][0]:+.1f}..{box[0][1]:+.1f}, z_c "
        f"{box[1][0]:+.1f}..{box[1][1]:+.1f} mm)"
    )
    worst, at = 0.0, None
    for (y_c, z_c), shape in zip(centres, shapes, strict=True):
        load = math.inf if shape is None else float(shape.load(np.asarray(w)))
        if load > worst or at is None:
            worst, at = load, (float(y_c), float(z_c))
        if shape is None:
            break
    if not math.isfinite(worst):
        assert at is not None
        return regrip(
            f"at the friction centre ({at[0]:+.1f}, {at[1]:+.1f}) mm, {within}, "
            f"M_x's lower end {low[2]:.4f} N m is no more than the slides of F_y {low[0]:.2f} N and F_z "
            f"{low[1]:.2f} N about it: no torque about it is assured",
            centre=at,
        )
    load = (1.0 + rule.shape_margin) * worst
    inside = load <= 1.0
    margin = 1.0 - load
    scale = 1.0 / load if load > 0 else math.inf
    reason = (
        f"load {load:.3f} {'<=' if inside else '>'} 1 on the shape through the lower ends F_y {low[0]:.2f} "
        f"N, F_z {low[1]:.2f} N, M_x {low[2]:.4f} N m (n = {rule.exponent:g}, m = {rule.torque_exponent:g}, "
        f"shrunk by "
        f"{rule.shape_margin:.1%}, "
        f"worst centre ({at[0]:+.1f}, {at[1]:+.1f}) mm {within}, "
        f"M_c at least {rule.torque_radius_mm:g} mm x the mean pull)"
    )
    return WrenchDecision("PROCEED" if inside else "REGRIP", w, load, margin, scale, low, at, reason)


def wrench_answer(
    caps: CapacityPrediction, rule: WrenchRule, wrench: tuple[float, float, float]
) -> dict[str, Any]:
    """What ``gripforce predict --wrench --json`` and the service return: the decision first,
    then each capacity's prediction."""
    decision = decide_wrench(caps, wrench, rule)
    return {
        "decision": decision.to_dict(),
        "rule": rule.model_dump(),
        "units": {"f_y": "N", "f_z": "N", "m_x": "N m"},
        "capacities": caps.to_dict(),
    }


class WrenchPredictor:
    """The three capacity runs of one sensor and frame size, and optionally the two lever runs,
    loaded together; :meth:`predict` gives one grip's :class:`CapacityPrediction` from one image
    pair."""

    def __init__(self, predictors: Mapping[str, Predictor]) -> None:
        self.predictors = dict(predictors)
        for name in COMPONENTS:
            if name not in self.predictors:
                raise GripforceError(f"wrench decision: no run for the {name} capacity")
        unknown = set(self.predictors) - set(COMPONENTS) - set(LEVERS)
        if unknown:
            raise GripforceError(f"wrench decision: {sorted(unknown)}: runs are keyed {COMPONENTS + LEVERS}")
        levers = [k for k in LEVERS if k in self.predictors]
        if levers and len(levers) != len(LEVERS):
            raise GripforceError(
                f"wrench decision: a lever run along {levers[0].removeprefix('lever_')} alone; the friction "
                "centre takes both (the z pull's lever and the y pull's)"
            )
        for name, p in self.predictors.items():
            pull, target = (name.removeprefix("lever_"), "lever") if name in LEVERS else (name, "capacity")
            if (p.pull, p.target) != (pull, target):
                wanted = pull if p.target == target else f"the {target} along {pull}"
                flags = f"--pull {pull}" + (" --target lever" if target == "lever" else "")
                raise GripforceError(
                    f"{p.run}: learned the {p.target} along {p.pull}, not {wanted}; give the run trained "
                    f"with {flags}"
                )
        z = self.predictors["z"]
        for p in self.predictors.values():
            if p.frame_size != z.frame_size or p.sensors != z.sensors:
                raise GripforceError(
                    f"{p.run}: its frames ({p.frame_size[0]}x{p.frame_size[1]} px, {p.sensors}) are not "
                    f"those of {z.run} ({z.frame_size[0]}x{z.frame_size[1]} px, {z.sensors}): the three runs "
                    "must take the same image pair"
                )
        self.frame_size = z.frame_size

    @classmethod
    def load(
        cls,
        runs: Mapping[str, str | Path],
        backend: Literal["torch", "onnx", "auto"] = "auto",
        variant: str = "auto",
        force: bool = False,
    ) -> WrenchPredictor:
        """Each of ``runs`` (``{"y": ..., "z": ..., "twist": ...}``, and optionally ``"lever_z"``
        and ``"lever_y"``) as a :class:`Predictor`, none of them spinning (several in one process)."""
        return cls(
            {
                name: Predictor.load(path, backend, variant=variant, force=force, spin=False)
                for name, path in runs.items()
            }
        )

    def predict(
        self,
        left: np.ndarray,
        right: np.ndarray,
        theta_deg: float | None = None,
        grip_force_n: float | None = None,
        surface: str | None = None,
        part: str | None = None,
        sensor: str | None = None,
    ) -> CapacityPrediction:
        """The three capacities of one grip. Each run is given the grip parameters it takes;
        one that no run takes is refused as :meth:`Predictor.predict` refuses it."""
        given = {"theta_deg": theta_deg, "grip_force_n": grip_force_n, "surface": surface}
        takes = {
            "theta_deg": lambda p: p.theta,
            "grip_force_n": lambda p: p.grip_force,
            "surface": lambda p: p.surface,
        }
        for key, value in given.items():
            if value is not None and not any(takes[key](p) for p in self.predictors.values()):
                raise InputError(f"{key} = {value!r}: none of the three runs takes it; leave it out")
        out = {}
        for name in self.predictors:
            p = self.predictors[name]
            mine = {k: (v if takes[k](p) else None) for k, v in given.items()}
            out[name] = p.predict(left, right, part=part, sensor=sensor, **mine)
        return CapacityPrediction(**out)
