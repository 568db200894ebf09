"""Tangential capacity of a gripped part: how much pull the two jaws hold before it slips.

Per jaw j, with normal force N = F_G, contact area A_j and pressure field q_j (contact.py):

    T_j = mu_eff N + tau A_j + l_e TV_z(q_j)                                       (3)
    mu_eff = mu (1 - a_lay cos 2(phi_pull - phi_lay))                              (4)
    F_slip = (T_left + T_right) (1 - kappa f_cut) exp(sigma xi),  xi ~ N(0, 1)     (5)

- (3), first term: Coulomb friction; second: adhesion that grows with real contact area
  (Bowden and Tabor, 1950; for rubber, Schallamach, 1963); third: edges across the pull that
  the gel wraps resist like a shallow ploughing term. ``TV_z(q)`` is the total variation of
  the pressure along the pull direction, sum |dq/dz| dA in N/mm: a step of pressure q across an
  edge of length L adds q L, an edge along the pull adds nothing, and a smooth patch adds a
  little. ``l_e`` converts it to newtons.
- (4): machining lay (turning marks) makes friction anisotropic: lower along the lay.
- (5): a patch cut off by a part's edge or the pad's edge slips earlier, since partial slip
  starts where the pressure does not fall smoothly to zero (Cattaneo, 1938; Mindlin, 1949).
  ``f_cut`` is the fraction of the patch rim lying on such an edge. ``sigma`` is the
  trial-to-trial spread of the part's material.

mu, tau, a_lay, phi_lay and sigma belong to the part's material and are not visible in any
image: a model meets them only through the labels of parts it has seen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gripforce.sim.config import SlipConfig
from gripforce.sim.contact import Contact
from gripforce.sim.parts import Material

__all__ = ["JawCapacity", "jaw_capacity", "slip_force"]


@dataclass(frozen=True)
class JawCapacity:
    """The terms of eq. (3) for one jaw, N, and the patch's cut fraction f_cut."""

    friction_n: float
    adhesion_n: float
    edge_n: float
    cut_fraction: float

    @property
    def total_n(self) -> float:
        return self.friction_n + self.adhesion_n + self.edge_n


def _cut_fraction(contact: Contact) -> float:
    """Share of the contact's rim cells that border missing material or the pad's edge."""
    touch = contact.in_contact
    padded = np.pad(touch, 1, constant_values=False)
    mat = np.pad(contact.material, 1, constant_values=False)  # outside the pad counts as an edge
    rim = np.zeros_like(touch)
    cut = np.zeros_like(touch)
    h, w = touch.shape
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        nb_touch = padded[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]
        nb_mat = mat[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]
        rim |= touch & ~nb_touch
        cut |= touch & ~nb_mat
    n_rim = np.count_nonzero(rim)
    return float(np.count_nonzero(cut) / n_rim) if n_rim else 0.0


def jaw_capacity(contact: Contact, grip_force_n: float, material: Material, theta_deg: float, cfg: SlipConfig) -> JawCapacity:
    """Eq. (3)-(4) for one jaw. The pull runs along the pad's +z (image up); in the part's
    surface it points at 90 + theta degrees."""
    phi_pull = np.deg2rad(90.0 + theta_deg)
    mu = material.mu * (1.0 - material.lay_anisotropy * np.cos(2.0 * (phi_pull - np.deg2rad(material.lay_deg))))
    q = contact.pressure
    cell = np.sqrt(contact.cell_area_mm2)
    tv = float(np.abs(np.diff(q, axis=0, prepend=0.0, append=0.0)).sum() * cell)  # N/mm, along image rows = z
    return JawCapacity(
        friction_n=float(mu * grip_force_n),
        adhesion_n=float(material.adhesion_n_per_mm2 * contact.area_mm2),
        edge_n=float(cfg.edge_length_mm * tv),
        cut_fraction=_cut_fraction(contact),
    )


def slip_force(left: JawCapacity, right: JawCapacity, material: Material, cfg: SlipConfig, rng: np.random.Generator) -> float:
    """Eq. (5): the pull force at which the part slips, N."""
    cut = 0.5 * (left.cut_fraction + right.cut_fraction)
    spread = float(np.exp(material.trial_sigma * rng.standard_normal()))
    return (left.total_n + right.total_n) * (1.0 - cfg.cut_penalty * cut) * spread
