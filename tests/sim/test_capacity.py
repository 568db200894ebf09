"""The capacity model (sim/slip.py) on analytic cases: each term against its closed form."""

import numpy as np
import pytest
from scipy.optimize import brentq

from gripforce.sim.config import SimConfig, SlipConfig
from gripforce.sim.contact import PadGrid, solve_contact
from gripforce.sim.grip import GripPose, simulate_grip
from gripforce.sim.shapes import Material, builtin_parts
from gripforce.sim.slip import deformation_work, jaw_capacity

GRID = PadGrid(160, 120)
WY, WZ = GRID.coords()
FLAT_GEL = np.zeros((120, 160))
CELL_H = 14.16 / 120  # mm: one physics row, so a slide of one row loads exactly one row of cells
K = 1.0


def _contact(depth, force=30.0):
    return solve_contact(depth, FLAT_GEL, force, K, GRID.cell_area_mm2, 0.5, 5.0, "test")


def _slid(depth_fn, h=CELL_H):
    """depth - gel once the pad has moved h along +z: the cell at wz sees the surface at wz + h."""
    return depth_fn(WY, WZ + h) - FLAT_GEL


def _capacity(depth_fn, material, force=30.0, theta=0.0, cfg=None, h=CELL_H):
    cfg = cfg or SlipConfig()
    c = _contact(depth_fn(WY, WZ), force)
    return c, jaw_capacity(c, _slid(depth_fn, h), h, force, material, theta, cfg)


def test_a_flat_surface_wider_than_the_pad_slips_at_exactly_mu_n_plus_tau_a():
    mat = Material(mu=0.2, adhesion_n_per_mm2=0.02)
    c, cap = _capacity(lambda y, z: np.zeros_like(y), mat)
    assert cap.deformation_n == 0.0  # the pad's own border is no edge
    assert cap.total_n == pytest.approx(0.2 * 30.0 + 0.02 * c.area_mm2, rel=1e-12)
    assert c.area_mm2 == pytest.approx(18.88 * 14.16, rel=1e-6)


def test_a_flat_punch_adds_the_work_of_its_leading_edge():
    """A 6 x 4 mm punch: uniform penetration p = F / (k A); every slide h loads one row of gel
    cells at its leading edge from 0 to p, so W = k p^2 / 2 times the punch's width."""

    def inside(y, z):
        return np.where((np.abs(y) < 3.0) & (np.abs(z) < 2.0), 0.0, np.inf)

    c, cap = _capacity(inside, Material(mu=0.2, adhesion_n_per_mm2=0.02))
    p = 30.0 / (K * c.area_mm2)
    width = np.count_nonzero(c.in_contact.any(axis=0)) * 18.88 / 160
    assert deformation_work(c, _slid(inside), CELL_H) == pytest.approx(K * p**2 / 2 * width, rel=1e-9)
    assert cap.deformation_n == pytest.approx(SlipConfig().hysteresis_alpha * K * p**2 / 2 * width, rel=1e-9)
    assert cap.friction_n + cap.adhesion_n == pytest.approx(0.2 * 30.0 + 0.02 * c.area_mm2, rel=1e-12)


def test_a_smooth_cylinder_along_the_pull_has_no_deformation_term_and_across_it_the_rolling_loss():
    R = 12.5

    def along(y, z):
        return R - np.sqrt(np.clip(R**2 - y**2, 0, None))  # axis along the pull (wz)

    def across(y, z):
        return R - np.sqrt(np.clip(R**2 - z**2, 0, None))

    c_along = _contact(along(WY, WZ))
    assert deformation_work(c_along, _slid(along, 0.01), 0.01) == 0.0
    c = _contact(across(WY, WZ))
    p0 = c.indentation_mm
    # rolling loss: every cell loads from 0 to its penetration as the apex passes,
    # k p0^2 / 2 per mm of contact
    assert deformation_work(c, _slid(across, 0.01), 0.01) == pytest.approx(K * p0**2 / 2 * 18.88, rel=0.03)


def test_a_spheres_winkler_contact_matches_the_exact_cap():
    """Winkler on a sphere of radius R: F = k [pi (d - R) a^2 + 2 pi / 3 (R^3 - (R - d)^3)],
    a^2 = 2 R d - d^2 (the exact spherical cap, not the paraboloid F = k pi R d^2)."""
    R, F = 2.0, 5.0
    sphere = R - np.sqrt(np.clip(R**2 - WY**2 - WZ**2, 0, None))
    sphere = np.where(WY**2 + WZ**2 < R**2, sphere, np.inf)

    def exact(d):
        return K * (np.pi * (d - R) * (2 * R * d - d * d) + 2 * np.pi / 3 * (R**3 - (R - d) ** 3)) - F

    d = brentq(exact, 1e-6, R)
    grid = PadGrid(640, 480)  # fine enough for a 2 mm ball
    wy, wz = grid.coords()
    sphere = np.where(wy**2 + wz**2 < R**2, R - np.sqrt(np.clip(R**2 - wy**2 - wz**2, 0, None)), np.inf)
    c = solve_contact(sphere, np.zeros((480, 640)), F, K, grid.cell_area_mm2, 0.1, 5.0, "sphere")
    assert c.approach_mm == pytest.approx(d, rel=0.01)
    assert c.area_mm2 == pytest.approx(np.pi * (2 * R * d - d * d), rel=0.02)
    paraboloid = np.sqrt(F / (K * np.pi * R))  # off by far more than the grid error at a/R near 1
    assert abs(paraboloid - d) / d > 0.05


def test_friction_is_lowest_when_pulling_along_the_lay():
    mat = Material(mu=0.2, lay_anisotropy=0.2, lay_deg=90.0)  # lay along c: the pull's direction at theta = 0

    def flat(y, z):
        return np.zeros_like(y)

    _, along = _capacity(flat, mat, 40.0, theta=0.0)
    _, across = _capacity(flat, mat, 40.0, theta=90.0)
    assert along.friction_n == pytest.approx(0.2 * 0.8 * 40.0)
    assert across.friction_n == pytest.approx(0.2 * 1.2 * 40.0)


def test_teeth_across_the_pull_resist_more_than_teeth_along_it():
    parts, cfg = builtin_parts(), SimConfig()

    def grip(theta):
        return simulate_grip(
            parts["gear"], "lateral", GripPose(0, 0, theta), 40.0, cfg, np.random.default_rng(0)
        )

    assert grip(0).capacities["left"].deformation_n > 2 * grip(90).capacities["left"].deformation_n


def test_the_shared_track_draws_one_prior_for_every_part_and_per_part_keeps_the_catalog():
    parts, shared, per_part = builtin_parts(), SimConfig(), SimConfig(materials="per-part")
    pose = GripPose(0, 30, 0)
    mats = [
        simulate_grip(parts["gear"], "face", pose, 40.0, shared, np.random.default_rng(s)).material
        for s in range(50)
    ]
    lo, hi = shared.prior.mu
    assert all(lo <= m.mu <= hi for m in mats) and np.ptp([m.mu for m in mats]) > 0.5 * (hi - lo)
    g = simulate_grip(parts["gear"], "face", pose, 40.0, per_part, np.random.default_rng(0))
    assert g.material.mu == pytest.approx(parts["gear"].material.mu, rel=0.2)
    # what no image shows: the drawn material against the expected one
    assert g.expected_slip_force_n != g.slip_force_n
    assert g.shear_stiffness_n_per_mm == pytest.approx(
        per_part.gel.shear_modulus_mpa
        * (g.contacts["left"].area_mm2 + g.contacts["right"].area_mm2)
        / per_part.gel.thickness_mm
    )
