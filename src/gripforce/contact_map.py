"""A grip's limit surface computed from the contact its tactile images show, scaled to its pulls.

The five-number shapes of :mod:`gripforce.wrench` are centrally symmetric, and no such shape
comes within 5 % of the integrated limit surface on every simulated part (docs/simulator.md,
"The closed shape"). The limit surface itself is computable from the contact's pressure
distribution (Goyal, Ruina and Papadopoulos 1991; Xydas and Kao 1999), and a tactile sensor
images that contact: each jaw's gel indentation p(y, z), the depth a GelSight frame
reconstructs, is on a Winkler gel proportional to the pressure. So this shape takes each jaw's
indentation map and integrates eq. (7) of :mod:`gripforce.limit_surface` over its cells, with
the three terms' material weights unknown:

    c_i(phi) = w_f p_i dA  +  w_a [p_i > 0] dA  +  w_d max(0, p_i(h e_phi)^2 - p_i^2) dA / (2 h)

w_f = mu k (friction: the pressure k p times mu), w_a = tau (adhesion), w_d = alpha k (the
deformation's hysteresis; the slid indentation p_i(h e_phi) is the map's own value a slide h
along phi away, plus the undeformed gel's change there: a dome stays under its cell). The
dissipation of every slide is linear in (w_f, w_a, w_d), so the three weights follow from the
three constrained capacities the runs predict (F_y, F_z, M_x: three equations in three
unknowns), solved as a bounded least-squares problem (weights >= 0) with the two ratios
w_a / w_f and w_d / w_f held softly at the training parts' (:data:`PRIOR_RATIOS`), so that a
coarse map cannot buy an exact fit with unphysical weights. Lay anisotropy is left out: no image
shows it.

A map comes in at the resolution of the frames it was reconstructed from; the pad's field of
view places it in the gripper frame (the right jaw's image is mirrored into it, as in
:mod:`gripforce.sim.grip`). Units: N, mm; torques N m at the public edge, as in
:mod:`gripforce.wrench`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.ndimage import map_coordinates
from scipy.optimize import lsq_linear

from gripforce.limit_surface import DIRECTIONS_DEG, JawCells, LimitSurface, deformation_work, unit_twist

__all__ = ["MAP_MARGIN", "PRIOR_RATIOS", "PRIOR_WEIGHT", "SLIDE_MM", "JawMap", "ContactMapSurface"]

SLIDE_MM = 0.06
"""h, the virtual slide that measures the deformation's work (the simulator's
``slip.slide_mm``: about one cell of its physics grid)."""

PRIOR_RATIOS: tuple[float, float] = (0.2, 1.2)
"""The adhesion and deformation weights over the friction weight, w_a / w_f (mm) and w_d / w_f,
that the fit holds softly: the simulated training parts' (tau 0.032-0.037 N/mm², mu 0.17 and the
gel's alpha 0.2 on a gel of k = 1 N/mm³)."""

PRIOR_WEIGHT = 0.1
"""How hard the fit holds :data:`PRIOR_RATIOS`, against a relative misfit of the capacities: a
ratio off by its own size costs what a capacity missed by this share does."""


MAP_MARGIN = 0.026
"""The map surface's largest overestimate of the integrated one on the *training* parts at the
demo's 128 x 96 frame (``gripforce sim wrench-census --per-surface 3 --contact-map``: the gear,
+2.6 %; not the validation parts, on which a decision is scored): the share a decision on it
shrinks it by."""


@dataclass(frozen=True)
class JawMap:
    """One jaw's contact as its tactile image shows it."""

    penetration_mm: np.ndarray
    """The gel's indentation by the part per cell, (h, w), mm: 0 out of contact."""
    fov_mm: tuple[float, float]
    """The map's extent (width along y, height along z), mm: the sensor's field of view."""
    mirrored: bool = False
    """The right jaw: its image is mirrored into the gripper frame (y = -column's y)."""
    gel_mm: np.ndarray | None = None
    """The undeformed gel's height, (h, w), mm (0 at the top, negative towards the camera; a
    GelSight R1.5's dome); None for a flat gel."""

    def __post_init__(self) -> None:
        p = np.asarray(self.penetration_mm)
        if p.ndim != 2 or min(p.shape) < 2:
            raise ValueError(f"penetration_mm: a (h, w) map is needed, got shape {p.shape}")
        if not np.isfinite(p).all() or (p < 0).any():
            raise ValueError("penetration_mm: must be finite and >= 0 (0 out of contact)")
        if self.gel_mm is not None and np.shape(self.gel_mm) != p.shape:
            raise ValueError(f"gel_mm: shape {np.shape(self.gel_mm)}, the map's is {p.shape}")

    @property
    def size(self) -> tuple[int, int]:
        """(w, h) in cells."""
        h, w = np.shape(self.penetration_mm)
        return w, h

    @property
    def cell_area_mm2(self) -> float:
        w, h = self.size
        return self.fov_mm[0] * self.fov_mm[1] / (w * h)

    def coords(self) -> tuple[np.ndarray, np.ndarray]:
        """(y, z) of every cell's centre in the gripper frame, mm, each (h, w); z up the image."""
        w, h = self.size
        y = (np.arange(w) - (w - 1) / 2) * self.fov_mm[0] / w
        z = -(np.arange(h) - (h - 1) / 2) * self.fov_mm[1] / h
        yy, zz = np.meshgrid(-y if self.mirrored else y, z)
        return yy, zz

    def resized(self, size: tuple[int, int]) -> JawMap:
        """The map at ``size`` (w, h), each cell the mean over its area, as a camera's pixel is."""
        if size == self.size:
            return self

        def area(a: np.ndarray) -> np.ndarray:
            return cv2.resize(np.asarray(a, dtype=np.float64), size, interpolation=cv2.INTER_AREA)

        gel = None if self.gel_mm is None else area(self.gel_mm)
        return JawMap(np.maximum(area(self.penetration_mm), 0.0), self.fov_mm, self.mirrored, gel)

    def bases(self, slide_mm: float = SLIDE_MM) -> JawCells:
        """The jaw's cells with each term at unit weight: ``friction_n`` p dA (mm³),
        ``adhesion_n`` dA in contact (mm²), ``deformation_n`` max(0, p(h e)^2 - p^2) dA / 2h
        per direction of :data:`DIRECTIONS_DEG` (mm³)."""
        p = np.asarray(self.penetration_mm, dtype=np.float64)
        gel = np.zeros_like(p) if self.gel_mm is None else np.asarray(self.gel_mm, dtype=np.float64)
        w, h = self.size
        dA = self.cell_area_mm2
        rows, cols = np.mgrid[:h, :w].astype(np.float64)
        # a slide of h along phi reads the map h away: columns run along +y (or -y, mirrored),
        # rows along -z
        col_per_mm = w / self.fov_mm[0] * (-1.0 if self.mirrored else 1.0)
        row_per_mm = -h / self.fov_mm[1]
        deform = np.zeros((h, w, len(DIRECTIONS_DEG)))
        for k, phi in enumerate(np.deg2rad(DIRECTIONS_DEG)):
            # cos 90 degrees is 6e-17, not 0: a map's edge cell would read outside the map
            ey, ez = np.round(np.cos(phi), 12), np.round(np.sin(phi), 12)
            at = [rows + slide_mm * ez * row_per_mm, cols + slide_mm * ey * col_per_mm]
            slid = map_coordinates(p, at, order=1, mode="constant", cval=0.0)
            # the gel under the cell stays where it is: slid = p(r + h e) + gel(r) - gel(r + h e)
            slid = np.where(slid > 0, slid + gel - map_coordinates(gel, at, order=1, mode="nearest"), 0.0)
            deform[..., k] = deformation_work(slid, p, dA, slide_mm)
        touching = p > 0
        active = touching | (deform > 0).any(axis=-1)
        yy, zz = self.coords()
        return JawCells(
            y_mm=yy[active],
            z_mm=zz[active],
            friction_n=(p * dA)[active],
            adhesion_n=np.where(touching, dA, 0.0)[active],
            deformation_n=deform[active],
            lay_anisotropy=0.0,
            lay_phase_rad=0.0,
        )


def _weighted(bases: Sequence[JawCells], weights: np.ndarray) -> LimitSurface:
    wf, wa, wd = (float(v) for v in weights)
    return LimitSurface(
        tuple(
            JawCells(b.y_mm, b.z_mm, wf * b.friction_n, wa * b.adhesion_n, wd * b.deformation_n, 0.0, 0.0)
            for b in bases
        )
    )


@dataclass(frozen=True)
class ContactMapSurface:
    """Both jaws' maps integrated into a limit surface, weighted to the grip's three pulls."""

    surface: LimitSurface
    weights: tuple[float, float, float]
    """(w_f, w_a, w_d): friction per mm³ of indentation-area (N/mm³), adhesion (N/mm²),
    deformation (N/mm³)."""
    capacities: tuple[float, float, float]
    """The pulls it was weighted to: F_y (N), F_z (N), M_x (N m)."""
    misfit: float
    """The largest share by which its own constrained capacities miss :attr:`capacities`."""

    @classmethod
    def fit(
        cls,
        jaws: Sequence[JawMap],
        f_y_n: float,
        f_z_n: float,
        m_x_nm: float,
        slide_mm: float = SLIDE_MM,
        prior_ratios: tuple[float, float] = PRIOR_RATIOS,
        prior_weight: float = PRIOR_WEIGHT,
    ) -> ContactMapSurface:
        """The surface of ``jaws``' maps whose pulls along y, along z and about x come nearest
        ``f_y_n``, ``f_z_n``, ``m_x_nm`` (relative misfit), the ratios of its weights held softly
        at ``prior_ratios`` (``prior_weight`` 0: the three pulls alone decide).

        Raises:
            ValueError: a capacity is not positive, or the maps show no contact.
        """
        caps = np.array([f_y_n, f_z_n, m_x_nm * 1000.0])
        if not (np.isfinite(caps).all() and (caps > 0).all()):
            raise ValueError(f"capacities (F_y, F_z, M_x) = ({f_y_n}, {f_z_n}, {m_x_nm}): must be > 0")
        bases = [j.bases(slide_mm) for j in jaws]
        if not any(b.friction_n.sum() > 0 for b in bases):
            raise ValueError("the contact maps show no contact (every indentation is 0)")
        pulls = np.stack([unit_twist("y"), unit_twist("z"), unit_twist("twist")])
        # column j: the three pulls' dissipation with term j alone at unit weight
        A = np.stack(
            [_weighted(bases, np.eye(3)[j]).dissipation_and_wrench(pulls)[0] for j in range(3)], axis=1
        )
        M = A / caps[:, None]
        prior = np.array([1.0, *prior_ratios])
        scale = float((M @ prior).sum() / ((M @ prior) ** 2).sum())  # the prior's ratios, fitted in scale
        rows = np.array([[-prior[1], 1.0, 0.0], [-prior[2], 0.0, 1.0]]) / (scale * prior[1:, None])
        solved = lsq_linear(
            np.vstack([M, prior_weight * rows]), np.concatenate([np.ones(3), np.zeros(2)]), bounds=(0, np.inf)
        ).x
        surface = _weighted(bases, solved)
        misfit = float(np.abs(M @ solved - 1.0).max())
        return cls(surface, tuple(float(v) for v in solved), (f_y_n, f_z_n, m_x_nm), misfit)

    def intercept(self, wrench: np.ndarray) -> float:
        """How far along ``wrench`` (f_y N, f_z N, m_x N m) the grip carries a load: the largest
        s with s w / |w| inside the surface, |w| in the same mixed units."""
        w = np.asarray(wrench, dtype=np.float64) * np.array([1.0, 1.0, 1000.0])
        s = self.surface.intercept(w)  # along the N mm direction
        return s * float(np.linalg.norm(np.asarray(wrench, dtype=np.float64))) / float(np.linalg.norm(w))

    def load(self, wrench: np.ndarray) -> float:
        """|w| over the intercept along w: at most 1 where the grip carries ``wrench``."""
        norm = float(np.linalg.norm(np.asarray(wrench, dtype=np.float64)))
        return 0.0 if norm == 0.0 else norm / self.intercept(wrench)
