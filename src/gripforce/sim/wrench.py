"""The cells of a simulated grip's limit surface: eq. (7)'s terms from each jaw's solved contact.

The surface itself, its dissipation, capacities and intercepts, is :mod:`gripforce.limit_surface`;
this module builds its cells from the simulator's contact (:func:`jaw_cells`),
where the part's surface under every cell after a slide is known exactly.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from gripforce.limit_surface import DIRECTIONS_DEG, JawCells, deformation_work
from gripforce.sim.contact import Contact

__all__ = ["jaw_cells"]


def jaw_cells(
    contact: Contact,
    y_mm: np.ndarray,
    z_mm: np.ndarray,
    slid_clearance: Callable[[float], np.ndarray] | None,
    mu: float,
    adhesion_n_per_mm2: float,
    lay_anisotropy: float = 0.0,
    lay_phase_deg: float = 0.0,
    hysteresis_alpha: float = 0.0,
    slide_mm: float = 0.06,
) -> JawCells:
    """The cells of one jaw's solved contact, placed at gripper-frame ``y_mm``, ``z_mm`` (the
    pad grid's shape).

    ``slid_clearance(phi_deg)`` gives depth - gel under each cell once the pad has slid
    ``slide_mm`` along direction ``phi_deg`` (inf where no material); ``None`` leaves deformation
    out (a flat punch or a synthetic patch).
    """
    dA = contact.cell_area_mm2
    deform = np.zeros((*contact.penetration_mm.shape, len(DIRECTIONS_DEG)))
    if slid_clearance is not None and hysteresis_alpha > 0:
        for k, phi in enumerate(DIRECTIONS_DEG):
            clearance = slid_clearance(phi)
            if not np.isfinite(clearance).any():  # no material under any cell: no deformation
                continue
            slid = np.maximum(0.0, contact.approach_mm - clearance)
            work = deformation_work(slid, contact.penetration_mm, dA, slide_mm)
            deform[..., k] = hysteresis_alpha * contact.stiffness * work
    touching = contact.penetration_mm > 0
    active = touching | (deform > 0).any(axis=-1)
    return JawCells(
        y_mm=np.asarray(y_mm, dtype=np.float64)[active],
        z_mm=np.asarray(z_mm, dtype=np.float64)[active],
        friction_n=(mu * contact.pressure * dA)[active],
        adhesion_n=np.where(touching, adhesion_n_per_mm2 * dA, 0.0)[active],
        deformation_n=deform[active],
        lay_anisotropy=lay_anisotropy,
        lay_phase_rad=float(np.deg2rad(lay_phase_deg)),
    )
