"""A grip's limit surface integrated over its contact cells: the two jaws' permitted wrench in
the contact plane.

A grip fails in its contact plane three ways: the pads slide along the pull (z), across it (y),
or turn about the jaws' closing axis (x). Frame: the gripper's, which is the left pad's image
frame (y to the image's right, z up, the pull of :mod:`gripforce.sim.slip`; x = y cross z, the
closing axis through both pad centres; the right pad's image is mirrored into it, as in
:func:`gripforce.sim.grip.surface_coords`). A rigid-body slide of the pads over the held part is
a twist xi = (v_y, v_z, omega); a pad cell at r = (y, z) then moves with

    u(r) = (v_y - omega z, v_z + omega y)                                              (6)

Each cell resists its own slide along its own motion, with the three terms of eq. (3) taken
cell by cell (the soft contact's limit surface built from its pressure distribution: Goyal,
Ruina and Papadopoulos, Wear 143, 1991; Howe and Cutkosky, IJRR 15, 1996; Xydas and Kao, IJRR
18, 1999):

    c_i(phi) = mu (1 - a_lay cos 2(phi + theta - phi_lay)) q_i dA                    Coulomb, (4)
             + tau dA                               (cells in contact)               adhesion
             + alpha k/2 max(0, p_i(h e_phi)^2 - p_i^2) dA / h                        deformation, (5)  (7)

phi the direction of the cell's slide in the gripper frame (so phi + theta in the part's
surface), p_i(h e_phi) the cell's penetration once the pad has slid h along phi. The slide's
dissipation and the wrench that drives it (the arm's load on the gripper, the part held) are

    D(xi) = sum_i c_i(phi_i) |u_i|                                                   (8)
    w(xi) = sum_i c_i(phi_i) (e_i, y_i e_i,z - z_i e_i,y),  e_i = u_i / |u_i|         (9)

with w(xi) . xi = D(xi). A wrench w is carried without slip when w . xi <= D(xi) for every twist
(the principle of maximal dissipation; the limit surface is that convex set's boundary).

**Capacities.** On the rig a pull is force mode along one direction with the other axes held by
the arm (the selection vector), so the slide is the unit twist along that direction and its
capacity is D of it: f_z = D(0, 1, 0), which is eq. (3) summed over both jaws, today's slip
force; f_y = D(1, 0, 0); m_x = D(0, 0, 1), the torque about the closing axis; a pull at an angle
beta from +y towards +z, D(cos beta, sin beta, 0). A *free* load (a process pushes, the part
is free to slide as it likes) is carried up to the limit surface's intercept along it,
min over xi of D(xi) / (w_hat . xi), which is at most the constrained capacity along w_hat.

**Deformation's direction.** The slid penetration of (7) needs the part's surface under each
cell after the slide: it is computed exactly for the eight directions phi = 0, 45, ..., 315
degrees and interpolated linearly in phi between them, so the four axis directions are exact
and a slide at any other angle costs no depth query.

Units: forces N, torques N mm (N m at the public edge, :class:`Capacities`), lengths mm.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from pydantic import BaseModel, Field

from gripforce.wrench import ApproxLimitSurface

__all__ = [
    "DIRECTIONS_DEG",
    "JawCells",
    "LimitSurface",
    "Capacities",
    "deformation_work",
    "fibonacci_sphere",
    "unit_twist",
]

DIRECTIONS_DEG: tuple[float, ...] = tuple(45.0 * k for k in range(8))
"""The slide directions (gripper frame, degrees from +y towards +z) whose deformation is exact."""

_CHUNK = 64  # twists per vectorised batch: 64 x cells x 2 floats stays in tens of MB


@dataclass(frozen=True)
class JawCells:
    """One jaw's cells that resist some slide, in the gripper frame.

    Shapes: every array is (n,), ``deformation_n`` (n, 8), one column per :data:`DIRECTIONS_DEG`.
    """

    y_mm: np.ndarray
    z_mm: np.ndarray
    friction_n: np.ndarray
    """mu q_i dA: Coulomb friction at the material's mean mu (the lay's anisotropy apart)."""
    adhesion_n: np.ndarray
    """tau dA on the cells in contact, 0 elsewhere."""
    deformation_n: np.ndarray
    """alpha k/2 max(0, p(h e_phi)^2 - p^2) dA / h for each of the eight directions."""
    lay_anisotropy: float
    lay_phase_rad: float
    """theta - phi_lay: the lay's angle is phi + this in eq. (4)."""

    @cached_property
    def deforming(self) -> np.ndarray:
        """Indices of the cells with a deformation term in some direction."""
        return np.flatnonzero(self.deformation_n.any(axis=1))

    def resistance(self, ey: np.ndarray, ez: np.ndarray) -> np.ndarray:
        """c_i of eq. (7), N, for unit slide directions (ey, ez) per cell (shape (T, n))."""
        c = self.friction_n + self.adhesion_n + np.zeros_like(ey)
        if self.lay_anisotropy:
            # cos 2(phi + p) from the direction itself: cos 2 phi = ey^2 - ez^2, sin 2 phi = 2 ey ez
            cp, sp = np.cos(2 * self.lay_phase_rad), np.sin(2 * self.lay_phase_rad)
            c -= self.friction_n * self.lay_anisotropy * ((ey**2 - ez**2) * cp - 2 * ey * ez * sp)
        rows = self.deforming
        if rows.size:
            phi = np.arctan2(ez[..., rows], ey[..., rows])
            c[..., rows] += _interp_directions(self.deformation_n[rows], phi)
        return c


def deformation_work(
    slid_mm: np.ndarray, penetration_mm: np.ndarray, cell_area_mm2: float, slide_mm: float
) -> np.ndarray:
    """Eq. (7)'s deformation term per unit of alpha k: max(0, p(h e)^2 - p^2) dA / 2h, the
    elastic work a slide of h puts into each cell (mm³), from its penetration before and after."""
    return 0.5 * np.maximum(0.0, slid_mm**2 - penetration_mm**2) * cell_area_mm2 / slide_mm


def _interp_directions(table: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Linear interpolation in angle of an (n, 8) table over :data:`DIRECTIONS_DEG`, at ``phi``
    (rad, shape (..., n))."""
    pos = np.mod(phi, 2 * np.pi) / (np.pi / 4)  # 0..8
    k0 = np.floor(pos).astype(np.intp) % 8
    frac = pos - np.floor(pos)
    rows = np.arange(table.shape[0])
    return table[rows, k0] * (1.0 - frac) + table[rows, (k0 + 1) % 8] * frac


def unit_twist(direction: str | float) -> np.ndarray:
    """The twist (v_y, v_z, omega) of a named pull: ``z``, ``y``, ``twist`` (about +x), or an
    angle in degrees from +y towards +z in the contact plane."""
    if direction == "z":
        return np.array([0.0, 1.0, 0.0])
    if direction == "y":
        return np.array([1.0, 0.0, 0.0])
    if direction == "twist":
        return np.array([0.0, 0.0, 1.0])
    if isinstance(direction, str):
        raise ValueError(f"direction {direction!r}: must be z, y, twist or an angle in degrees")
    b = np.deg2rad(float(direction))
    return np.array([np.cos(b), np.sin(b), 0.0])


class Capacities(BaseModel):
    """A grip's capacity along each pull the rig makes: the constrained slide's dissipation."""

    f_y_n: float = Field(description="Pull across the pull axis, along +y (N).")
    f_z_n: float = Field(description="Pull along +z, today's slip force (N).")
    m_x_nm: float = Field(description="Twist about the closing axis, +x (N m).")


@dataclass(frozen=True)
class LimitSurface:
    """Both jaws' cells, and what follows from them: dissipation, wrenches, capacities."""

    jaws: tuple[JawCells, ...]

    @property
    def length_mm(self) -> float:
        """The cells' radius of gyration about the closing axis, weighted by resistance: the
        length that makes a torque comparable to a force (m_x / length_mm is in N)."""
        w = np.concatenate([j.friction_n + j.adhesion_n for j in self.jaws])
        r2 = np.concatenate([j.y_mm**2 + j.z_mm**2 for j in self.jaws])
        return float(np.sqrt((w * r2).sum() / max(w.sum(), 1e-300)))

    def dissipation_and_wrench(self, twists: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """D (T,) and w (T, 3) of eqs. (8)-(9) for twists (T, 3); torques in N mm."""
        twists = np.atleast_2d(np.asarray(twists, dtype=np.float64))
        d_out = np.zeros(len(twists))
        w_out = np.zeros((len(twists), 3))
        for start in range(0, len(twists), _CHUNK):
            xi = twists[start : start + _CHUNK, :, None]  # (T, 3, 1)
            for jaw in self.jaws:
                uy = xi[:, 0] - xi[:, 2] * jaw.z_mm  # (T, n)
                uz = xi[:, 1] + xi[:, 2] * jaw.y_mm
                speed = np.hypot(uy, uz)
                moving = speed > 0
                ey = np.divide(uy, speed, out=np.zeros_like(uy), where=moving)
                ez = np.divide(uz, speed, out=np.zeros_like(uz), where=moving)
                c = np.where(moving, jaw.resistance(ey, ez), 0.0)
                block = slice(start, start + len(xi))
                d_out[block] += (c * speed).sum(axis=1)
                w_out[block, 0] += (c * ey).sum(axis=1)
                w_out[block, 1] += (c * ez).sum(axis=1)
                w_out[block, 2] += (c * (jaw.y_mm * ez - jaw.z_mm * ey)).sum(axis=1)
        return d_out, w_out

    def constrained(self, direction: str | float) -> float:
        """The capacity of a pull along ``direction`` with the other axes held (N, or N mm for
        ``twist``): D of its unit twist."""
        return float(self.dissipation_and_wrench(unit_twist(direction))[0][0])

    def capacities(self) -> Capacities:
        """The three pulls' capacities: y and z in N, the twist in N m."""
        d, _ = self.dissipation_and_wrench(np.stack([unit_twist("y"), unit_twist("z"), unit_twist("twist")]))
        return Capacities(f_y_n=float(d[0]), f_z_n=float(d[1]), m_x_nm=float(d[2]) / 1000.0)

    def intercept(self, wrench_dir: np.ndarray, samples: int = 600) -> float:
        """The free limit surface's intercept along a wrench direction (f_y N, f_z N, m_x N mm):
        the largest s with s * w_hat / |w_hat| carried, min over twists of D(xi) / (w_hat . xi).

        The minimum is searched on the 0.25 mm squares of :meth:`coarse`, over ``samples``
        twists spread evenly on the sphere (in units that make a torque comparable to a force,
        :attr:`length_mm`) and then by Nelder-Mead in the sphere's two angles (D is homogeneous
        in xi, so only the twist's direction counts); the ratio is then taken on every cell at
        the twist found, an upper bound on the minimum that is flat there to first order."""
        from scipy.optimize import minimize

        w_hat = np.asarray(wrench_dir, dtype=np.float64)
        w_hat = w_hat / np.linalg.norm(w_hat)
        scale = np.array([1.0, 1.0, 1.0 / self.length_mm])
        coarse = self.coarse
        start = fibonacci_sphere(samples)
        first = coarse.intercept_ratios(start * scale, w_hat)
        best = start[int(np.argmin(first))]
        angles = np.array([np.arccos(np.clip(best[2], -1, 1)), np.arctan2(best[1], best[0])])

        def point(x: np.ndarray) -> np.ndarray:
            return np.array([np.sin(x[0]) * np.cos(x[1]), np.sin(x[0]) * np.sin(x[1]), np.cos(x[0])]) * scale

        def objective(x: np.ndarray) -> float:
            return float(coarse.intercept_ratios(point(x)[None], w_hat)[0])

        res = minimize(objective, angles, method="Nelder-Mead", options={"xatol": 1e-4, "fatol": 1e-10})
        found = res.x if res.fun <= objective(angles) else angles
        return float(self.intercept_ratios(point(found)[None], w_hat)[0])

    def intercept_ratios(self, twists: np.ndarray, w_hat: np.ndarray) -> np.ndarray:
        """D(xi) / (w_hat . xi) for twists (T, 3), inf where the twist does no work on w_hat."""
        d, _ = self.dissipation_and_wrench(twists)
        power = twists @ w_hat
        return np.where(power > 1e-12, d / np.where(power > 1e-12, power, 1.0), np.inf)

    @cached_property
    def coarse(self) -> LimitSurface:
        """The same surface on 0.25 mm squares: each jaw's resistances summed per square and
        placed at its resistance-weighted centre (for searching: translations keep their exact
        D, a twist's lever arms move by up to a square's size)."""
        return LimitSurface(tuple(_coarsen(j, 0.25) for j in self.jaws))

    def friction_centre(self) -> tuple[float, float]:
        """(y_c, z_c), mm: where the resultant of a slide along z crosses y, and of a slide along
        y crosses z (the centre of a symmetric contact; off the axis where the contact is)."""
        _, w = self.dissipation_and_wrench(np.stack([unit_twist("y"), unit_twist("z")]))
        return float(w[1, 2] / w[1, 1]), float(-w[0, 2] / w[0, 0])

    def lever_mm(self, beta_deg: float) -> float:
        """The lever about the closing axis of a constrained pull's resultant at slip, mm: the
        arm's torque m_x over the force along the pull, for the slide along ``beta_deg`` (from +y
        towards +z). 90 (the z pull) gives the friction centre's y_c, 0 (the y pull) its -z_c."""
        twist = unit_twist(beta_deg)
        _, w = self.dissipation_and_wrench(twist[None])
        return float(w[0, 2] / (w[0, :2] @ twist[:2]))

    def torque_about(self, y_mm: float, z_mm: float) -> float:
        """D of a unit turn about the point (y_mm, z_mm) of the contact plane, N mm."""
        return float(self.dissipation_and_wrench(np.array([z_mm, -y_mm, 1.0]))[0][0])

    def approximation(self, exponent: float = 2.0) -> ApproxLimitSurface:
        """The five-number surface of :class:`gripforce.wrench.ApproxLimitSurface` read off this one:
        the constrained pulls' capacities, the friction centre and the torque about it."""
        y_c, z_c = self.friction_centre()
        return ApproxLimitSurface(
            f_y_n=self.constrained("y"),
            f_z_n=self.constrained("z"),
            m_c_nm=self.torque_about(y_c, z_c) / 1000.0,
            y_c_mm=y_c,
            z_c_mm=z_c,
            exponent=exponent,
        )


def _coarsen(jaw: JawCells, cell_mm: float) -> JawCells:
    weight = jaw.friction_n + jaw.adhesion_n + jaw.deformation_n.mean(axis=1) + 1e-300
    keys = np.stack([np.floor(jaw.y_mm / cell_mm), np.floor(jaw.z_mm / cell_mm)], axis=1)
    _, group = np.unique(keys, axis=0, return_inverse=True)
    group = group.ravel()
    n = int(group.max()) + 1

    def total(values: np.ndarray) -> np.ndarray:
        out = np.zeros((n, *values.shape[1:]))
        np.add.at(out, group, values)
        return out

    w = total(weight)
    return JawCells(
        y_mm=total(weight * jaw.y_mm) / w,
        z_mm=total(weight * jaw.z_mm) / w,
        friction_n=total(jaw.friction_n),
        adhesion_n=total(jaw.adhesion_n),
        deformation_n=total(jaw.deformation_n),
        lay_anisotropy=jaw.lay_anisotropy,
        lay_phase_rad=jaw.lay_phase_rad,
    )


def fibonacci_sphere(n: int) -> np.ndarray:
    """``n`` points spread evenly on the unit sphere, (n, 3)."""
    k = np.arange(n) + 0.5
    polar = np.arccos(1.0 - 2.0 * k / n)
    azimuth = np.pi * (1.0 + 5.0**0.5) * k
    return np.stack([np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)], axis=1)
