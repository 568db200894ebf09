"""Tangential capacity of a gripped part: how much pull the two jaws hold before it slips.

Per jaw j, with normal force N = F_G, contact area A_j and penetration field p_j (contact.py):

    T_j    = mu_eff N + tau A_j + alpha W_j                                        (3)
    mu_eff = mu (1 - a_lay cos 2(phi_pull - phi_lay))                              (4)
    W_j    = sum_cells max(0, k/2 (p_j(s = h)^2 - p_j^2)) dA / h                   (5)
    F_slip = T_left + T_right

- (3), first two terms: the two-term friction law of an elastomer contact, Coulomb friction
  plus adhesion that grows with real contact area (Derjaguin, Z. Physik 1934; Bowden and
  Tabor, *The Friction and Lubrication of Solids*, 1950; for rubber, Schallamach, Wear 1963).
- (3), third term: deformation (hysteresis) friction. Where the gel has to be pressed in
  further as it slides, it stores elastic energy that it does not fully return: a fraction
  alpha of the work put in is lost, and that loss per unit of sliding is a friction force
  (Greenwood and Tabor, Proc. Phys. Soc. 71, 1958; Greenwood, Minshall and Tabor, Proc. R. Soc.
  A 259, 1961). (5) is the work put into the Winkler gel per unit of a virtual slide h of the
  pad along the pull: p(s = h) is the penetration once the pad has moved h along +z over the
  part's depth map. It is zero for a flat punch and for any surface that does not change along
  the pull (a smooth cylinder pulled along its axis); a step across the pull (a tooth, a hole's
  wall, a web's edge) loads each gel cell that crosses it; a smooth cylinder pulled across its
  axis gives the rolling loss k p0^2 L / 2 per jaw (p0 the deepest penetration, L the contact
  length). The pad's own border is no edge: the slide moves the part under the pad, never gel
  cells from outside it.
- (4): machining lay (turning marks) makes friction anisotropic, lowest when the pull runs
  along the lay. phi_pull = 90 + theta degrees in the surface's (a, c) frame.

mu, tau, a_lay, phi_lay belong to the part's material (per trial, see :func:`trial_material`)
and are not visible in any image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gripforce.sim.config import SimConfig, SlipConfig
from gripforce.sim.contact import Contact
from gripforce.sim.shapes import Material, PartSpec

__all__ = [
    "JawCapacity",
    "jaw_capacity",
    "deformation_work",
    "trial_material",
    "expected_material",
    "slip_force",
]


@dataclass(frozen=True)
class JawCapacity:
    """The terms of eq. (3) for one jaw, N."""

    friction_n: float
    adhesion_n: float
    deformation_n: float

    @property
    def total_n(self) -> float:
        return self.friction_n + self.adhesion_n + self.deformation_n


def deformation_work(contact: Contact, slid_clearance: np.ndarray, slide_mm: float) -> float:
    """W of eq. (5), N: the elastic work put into the gel per mm of slide. ``slid_clearance``
    is depth - gel under each pad cell once the pad has slid ``slide_mm`` along the pull (inf
    where no material lies under the cell)."""
    slid = np.maximum(0.0, contact.approach_mm - slid_clearance)  # no material: -inf -> 0
    loading = np.maximum(0.0, slid**2 - contact.penetration_mm**2)
    return float(0.5 * contact.stiffness * loading.sum() * contact.cell_area_mm2 / slide_mm)


def jaw_capacity(
    contact: Contact,
    slid_clearance: np.ndarray,
    slide_mm: float,
    grip_force_n: float,
    material: Material,
    theta_deg: float,
    cfg: SlipConfig,
) -> JawCapacity:
    """Eq. (3)-(5) for one jaw. The pull runs along the pad's +z (image up); in the part's
    surface it points at 90 + theta degrees."""
    phi_pull = np.deg2rad(90.0 + theta_deg)
    mu = material.mu * (
        1.0 - material.lay_anisotropy * np.cos(2.0 * (phi_pull - np.deg2rad(material.lay_deg)))
    )
    return JawCapacity(
        friction_n=float(mu * grip_force_n),
        adhesion_n=float(material.adhesion_n_per_mm2 * contact.area_mm2),
        deformation_n=float(cfg.hysteresis_alpha * deformation_work(contact, slid_clearance, slide_mm)),
    )


def expected_material(part: PartSpec, cfg: SimConfig) -> Material:
    """The material a grip of ``part`` has on average: the shared prior's midpoint, or the
    part's own in the per-part track."""
    if cfg.materials == "per-part":
        return part.material
    return cfg.prior.midpoint()


def trial_material(part: PartSpec, cfg: SimConfig, rng: np.random.Generator) -> Material:
    """One trial's material: drawn from the shared prior, or the part's own with its
    log-normal trial spread (``trial_sigma``) on mu and tau."""
    if cfg.materials == "per-part":
        m = part.material
        spread = float(np.exp(m.trial_sigma * rng.standard_normal()))
        return m.model_copy(update={"mu": m.mu * spread, "adhesion_n_per_mm2": m.adhesion_n_per_mm2 * spread})
    return cfg.prior.draw(rng)


def slip_force(left: JawCapacity, right: JawCapacity) -> float:
    """F_slip: the pull force at which the part slips, N."""
    return left.total_n + right.total_n
