"""A grip's permitted wrench in its contact plane, approximated by five numbers and an exponent.

The limit surface integrated over contact cells is in :mod:`gripforce.limit_surface`; this is the
closed shape that a model's prediction and the decision use. A wrench w = (f_y, f_z, m_x) (N,
N, N m; the arm's load on the gripper, frame of :mod:`gripforce.limit_surface`) is carried when

    g(w) = |f_y / F_y|^n + |f_z / F_z|^n + |(m_x - y_c f_z + z_c f_y) / M_c|^n  <=  1

F_y, F_z the capacities of the constrained pulls along y and z, (y_c, z_c) the contact's friction
centre and M_c the torque it carries turning about it: the torque is taken about the centre,
where a contact off the closing axis turns under a pull through the axis. n = 2 is the ellipsoid
of Howe and Cutkosky (IJRR 15, 1996) moved to the friction centre; docs/simulator.md gives each
shape's error against the integrated surface. A load's *margin* is 1 - g(w)^(1/n), the share of
its intercept it leaves unused (negative outside the surface).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, Field

from gripforce.errors import ConfigError

__all__ = [
    "CENTRE_RADIUS_MM",
    "FITTED_EXPONENT",
    "SHAPE_MARGIN",
    "TORQUE_EXPONENT",
    "TORQUE_RADIUS_MM",
    "ApproxLimitSurface",
    "PullDirection",
    "PullName",
    "PullNames",
    "pull_heads",
    "TWIST",
    "Target",
    "Z_PULL",
    "quantity_unit",
    "unit_digits",
]

FITTED_EXPONENT = 1.65
"""n of the shape made from what the pulls measure (:meth:`ApproxLimitSurface.from_pulls`), fitted
with :data:`TORQUE_EXPONENT` on the simulated training parts' grips (``gripforce sim
wrench-census``: the pair of n in 1.5..2.5 and m in 1.5..3 whose largest error over them is
smallest; docs/simulator.md, "The permitted wrench")."""

TORQUE_EXPONENT = 1.9
"""m of M_c's derivation from M_x in :meth:`ApproxLimitSurface.from_pulls`, fitted with
:data:`FITTED_EXPONENT` (same command). The shape's own dual n/(n-1), 2.5 at n = 1.65, made M_c
too large where the centre lies off the axis, so the shape overestimated those grips most
(docs/simulator.md)."""

SHAPE_MARGIN = 0.135
"""The from-the-pulls shape's largest overestimate of the integrated limit surface on the
*training* parts (``gripforce sim wrench-census --per-surface 3``: the gear, +13.5 %; not the
validation parts, on which the wrench decision is scored): the share the decision shrinks it by."""

CENTRE_RADIUS_MM = 6.6
"""Where the wrench decision takes the friction centre to lie, unknown: within this distance of
the closing axis, mm. The 99th percentile of |(y_c, z_c)| over 200 sampled training grips of
the demo's campaign, 6.51 mm, rounded up (``gripforce evaluate-wrench --split train --grips
200``, the line "true centres"). Where two lever runs predict the centre, the box of their
intervals takes this disc's place (:mod:`gripforce.deploy.wrench_decision`)."""

TORQUE_RADIUS_MM = 2.3
"""The least torque a contact carries turning about its own friction centre, as a length times
the mean of its two pull capacities, mm: M_c >= this * (F_y + F_z) / 2. The 1st percentile of
that length over the same training grips, 2.35 mm, rounded down (same command and line: the
integrated surface's own torque about its centre): a gel contact has area, so it resists a turn
about its centre (a uniform disc of radius a: 2/3 a)."""


class ApproxLimitSurface(BaseModel):
    """The five numbers and the exponent of the approximated limit surface."""

    f_y_n: float = Field(gt=0, description="F_y: capacity of a pull along +y with the rest held (N).")
    f_z_n: float = Field(gt=0, description="F_z: capacity of a pull along +z with the rest held (N).")
    m_c_nm: float = Field(
        gt=0, description="M_c: torque the contact carries turning about its friction centre (N m)."
    )
    y_c_mm: float = Field(0.0, description="y_c: the friction centre's y in the contact plane (mm).")
    z_c_mm: float = Field(0.0, description="z_c: the friction centre's z in the contact plane (mm).")
    exponent: float = Field(2.0, ge=1.0, le=4.0, description="n: 2 an ellipsoid, below 2 a tighter corner.")

    @classmethod
    def from_pulls(
        cls,
        f_y_n: float,
        f_z_n: float,
        m_x_nm: float,
        lever_z_mm: float,
        lever_y_mm: float,
        exponent: float = FITTED_EXPONENT,
        min_m_c_nm: float = 0.0,
        torque_exponent: float | None = TORQUE_EXPONENT,
    ) -> ApproxLimitSurface:
        """The shape from what the pull experiment measures: the constrained capacities along y,
        along z and about the closing axis (the twist), and the levers of the z and y pulls
        (:func:`gripforce.labels.pull_lever`): y_c = lever_z, z_c = -lever_y.

        M_c comes from M_x. A twist about the axis, the translations held, is a turn about the
        centre plus the centre's slide by (-z_c, y_c) per radian. The shape's dissipation of that
        twist, its support function, must then be M_x:

            (|F_y z_c|^m + |F_z y_c|^m + M_c^m)^(1/m) = M_x,   1/m + 1/n = 1

        (the dual of the n-norm; for n = 2, M_c^2 = M_x^2 - (F_y z_c)^2 - (F_z y_c)^2). That m
        recovers a shape of this family from its own pulls exactly (``torque_exponent=None``); an
        integrated surface is no such shape, and the m fitted on the simulated training parts
        with n (:data:`TORQUE_EXPONENT`, the default) follows it more closely.

        ``min_m_c_nm``: M_c is at least this (a floor the wrench decision takes from how much
        torque a contact of the simulated parts carries about its own centre, at the least).

        Raises:
            ValueError: the twist is weaker than the centre's slides alone would make it (the
                numbers are not of one contact), naming them; not with a floor above zero.
        """
        y_c, z_c = lever_z_mm, -lever_y_mm
        m = exponent / (exponent - 1.0) if torque_exponent is None else torque_exponent
        slides = abs(f_y_n * z_c / 1000.0) ** m + abs(f_z_n * y_c / 1000.0) ** m
        rest = m_x_nm**m - slides
        if min_m_c_nm > 0:
            m_c = max(rest, 0.0) ** (1.0 / m)
            return cls(
                f_y_n=f_y_n,
                f_z_n=f_z_n,
                m_c_nm=max(m_c, min_m_c_nm),
                y_c_mm=y_c,
                z_c_mm=z_c,
                exponent=exponent,
            )
        if not rest > 0:
            raise ValueError(
                f"M_x = {m_x_nm:.4f} N m is no more than the centre's slides alone make a twist about "
                f"the axis ({slides ** (1.0 / m):.4f} N m from F_y {f_y_n:.2f} N, F_z {f_z_n:.2f} N and "
                f"the centre ({y_c:+.2f}, {z_c:+.2f}) mm): not the pulls of one contact"
            )
        return cls(
            f_y_n=f_y_n, f_z_n=f_z_n, m_c_nm=rest ** (1.0 / m), y_c_mm=y_c, z_c_mm=z_c, exponent=exponent
        )

    def load(self, wrench: np.ndarray) -> np.ndarray:
        """g(w)^(1/n) for wrenches (..., 3) in (N, N, N m): at most 1 where carried."""
        w = np.asarray(wrench, dtype=np.float64)
        f_y, f_z, m_x = w[..., 0], w[..., 1], w[..., 2]
        m_c = m_x - (self.y_c_mm * f_z - self.z_c_mm * f_y) / 1000.0
        n = self.exponent
        g = np.abs(f_y / self.f_y_n) ** n + np.abs(f_z / self.f_z_n) ** n + np.abs(m_c / self.m_c_nm) ** n
        return g ** (1.0 / n)

    def intercept(self, direction: np.ndarray) -> np.ndarray:
        """How far the surface reaches along wrench directions (..., 3): the s with
        load(s w_hat) = 1, in the units of w_hat's own length."""
        d = np.asarray(direction, dtype=np.float64)
        return np.linalg.norm(d, axis=-1) / self.load(d)

    def margin(self, wrench: np.ndarray) -> np.ndarray:
        """1 - load(w): the share of the intercept along w that w leaves unused."""
        return 1.0 - self.load(wrench)


@dataclass(frozen=True)
class PullDirection:
    """Which way a pull loads the grip, in the gripper's frame (y to the left pad's image right,
    z the paper's pull, x the closing axis; docs/simulator.md, "The permitted wrench").

    A translation in the contact plane at ``beta_deg`` from +y towards +z: 90 is the paper's pull
    (``z``), 0 a pull across it (``y``). Force mode pulls along its frame's z with the other axes
    held, so the frame is turned about x by :attr:`tilt_deg` = beta - 90. Or, with ``twist``, a
    torque about the closing axis (+x) in the paper's frame, the translations held: its load is in
    N m and its travel in degrees (:attr:`unit`, :attr:`travel_unit`).
    """

    beta_deg: float = 90.0
    twist: bool = False

    @classmethod
    def parse(cls, value: str | float) -> PullDirection:
        """``z``, ``y``, ``twist``, or an angle in degrees from +y towards +z."""
        if value == "z":
            return cls(90.0)
        if value == "y":
            return cls(0.0)
        if value == "twist":
            return cls(90.0, twist=True)
        try:
            beta = float(value)
        except (TypeError, ValueError):
            raise ConfigError(
                f"pull direction {value!r}: must be z, y, twist or an angle in degrees"
            ) from None
        if not (math.isfinite(beta) and -180.0 <= beta <= 180.0):
            raise ConfigError(f"pull direction {value!r}: an angle must lie in -180..180 degrees")
        return cls(beta)

    @property
    def tilt_deg(self) -> float:
        """How far force mode's frame is turned about the closing axis (``ForceModeLimits``); 0
        for the twist, which turns about the paper's frame's x."""
        return 0.0 if self.twist else self.beta_deg - 90.0

    @property
    def key_part(self) -> str:
        """What the direction adds to a trial's key and a cache's name: nothing for z (the key of
        every trial recorded before pulls had a direction), ``twist`` for the twist, else
        ``pull<beta>``, ``pull+0.000`` for y (to 0.001 degrees)."""
        if self.twist:
            return "twist"
        return "" if self.beta_deg == 90.0 else f"pull{self.beta_deg:+.3f}"

    @property
    def name(self) -> str:
        """``z``, ``y``, ``twist`` or the angle as written."""
        if self.twist:
            return "twist"
        return {90.0: "z", 0.0: "y"}.get(self.beta_deg, f"{self.beta_deg:g}")

    @property
    def unit(self) -> str:
        """The unit of the load along it, of its capacity and its label's force: ``N``, or
        ``N m`` for the twist."""
        return "N m" if self.twist else "N"

    @property
    def travel_unit(self) -> str:
        """The unit of the travel along it that ends a pull: ``mm``, or ``deg`` for the twist."""
        return "deg" if self.twist else "mm"

    @property
    def digits(self) -> int:
        """Decimals its loads are shown with (:func:`unit_digits`)."""
        return unit_digits(self.unit)

    @property
    def phrase(self) -> str:
        """How a trial's description says it: ``a twist``, or ``pulled along <name>``."""
        return "a twist" if self.twist else f"pulled along {self.name}"

    @property
    def peak(self) -> str:
        """What its label's load is called: ``F_max``, or ``M_max`` for the twist."""
        return "M_max" if self.twist else "F_max"

    @property
    def axis(self) -> int:
        """The index of its load in force mode's wrench (fx, fy, fz, mx, my, mz) in its frame."""
        return 3 if self.twist else 2


Z_PULL = PullDirection()
"""The paper's pull, along +z."""

TWIST = PullDirection(twist=True)
"""The twist about the closing axis."""


Target = Literal["capacity", "lever"]
"""What a run learns of the trials along its pull: ``capacity``, the load at slip (N, or N m for
the twist; the paper's), or ``lever``, where that load's resultant acts across the pull (mm, a
translation only; :func:`gripforce.labels.pull_lever`): the friction centre's y_c for a z pull,
-z_c for a y pull."""


def quantity_unit(pull: str, target: str = "capacity") -> str:
    """The unit of what a run along ``pull`` learns: its direction's (:attr:`PullDirection.unit`),
    or ``mm`` for a lever."""
    return "mm" if target == "lever" else PullDirection.parse(pull).unit


def unit_digits(unit: str) -> int:
    """Decimals a load is shown with: newtons to two, a twist's newton metres to four (its
    capacities are tenths of a N m), label units (a run of several pulls' epochs) to three."""
    return {"N m": 4, "label units": 3}.get(unit, 2)


def _pull_name(value: Any) -> str:
    try:
        return PullDirection.parse(value).name
    except ConfigError as exc:
        raise ValueError(str(exc)) from None


PullName = Annotated[str, BeforeValidator(_pull_name)]
"""A config field holding a pull direction, kept in its canonical name (``z``, ``y``, ``30``)."""


def _pull_names(value: Any) -> str:
    parts = list(value) if isinstance(value, list | tuple) else str(value).split(",")
    names = [_pull_name(p.strip() if isinstance(p, str) else p) for p in parts]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"pull {value!r}: {', '.join(twice)} named twice")
    return ",".join(names)


PullNames = Annotated[str, BeforeValidator(_pull_names)]
"""A config field holding one pull direction or several (a list, or names joined by commas: ``z,y,twist``),
kept as their canonical names joined by commas."""


def pull_heads(pull: str) -> tuple[str, ...]:
    """The directions of a :data:`PullNames` value, in order: one for a run of one capacity."""
    return tuple(pull.split(","))
