"""The limit surface from the contact maps (gripforce.contact_map) against the surface integrated
from the part's exact geometry: on synthetic contacts, and on a simulated grip."""

import numpy as np
import pytest

from gripforce.contact_map import ContactMapSurface, JawMap
from gripforce.limit_surface import LimitSurface, fibonacci_sphere
from gripforce.sim.config import SimConfig
from gripforce.sim.contact import Contact, PadGrid
from gripforce.sim.grip import GripPose, simulate_grip
from gripforce.sim.shapes import builtin_parts
from gripforce.sim.wrench import jaw_cells

FOV = (8.0, 6.0)
GRID = PadGrid(160, 120, fov_mm=FOV)  # 0.05 mm cells
WY, WZ = GRID.coords()
MU, TAU, ALPHA, K, H = 0.3, 0.02, 0.2, 1.0, 0.06


def _ramp_depth(y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """A part surface that is no disc: a ball's cap off the centre, and a tooth rising along +y."""
    ball = ((y - 0.8) ** 2 + z**2) / (2 * 6.0)
    tooth = np.where(y > 1.0, -0.6 * (y - 1.0), 0.0)  # nearer the gel the farther along +y
    return ball + tooth


def _truth_and_map(approach: float = 0.25) -> tuple[LimitSurface, JawMap]:
    """The surface integrated from the exact geometry (eq. 7, flat gel), and the map of it."""
    depth = _ramp_depth(WY, WZ)
    pen = np.maximum(0.0, approach - depth)
    contact = Contact(approach, pen, np.ones_like(pen, bool), K, GRID.cell_area_mm2)

    def slid(phi_deg: float) -> np.ndarray:
        phi = np.deg2rad(phi_deg)
        return _ramp_depth(WY + H * np.cos(phi), WZ + H * np.sin(phi))

    truth = LimitSurface((jaw_cells(contact, WY, WZ, slid, MU, TAU, hysteresis_alpha=ALPHA, slide_mm=H),))
    return truth, JawMap(pen, FOV)


def _directions(ls: LimitSurface, n: int = 8) -> np.ndarray:
    half = fibonacci_sphere(n // 2)
    return np.concatenate([half, -half]) * np.array([1.0, 1.0, ls.length_mm])


def test_the_map_of_a_contact_gives_its_surface_and_its_material_back():
    truth, jaw = _truth_and_map()
    caps = truth.capacities()
    fit = ContactMapSurface.fit([jaw], caps.f_y_n, caps.f_z_n, caps.m_x_nm, prior_weight=0.0)
    assert fit.misfit < 1e-3
    assert fit.weights == pytest.approx((MU * K, TAU, ALPHA * K), rel=0.05)
    for d in _directions(truth):
        assert fit.surface.intercept(d) == pytest.approx(truth.intercept(d), rel=0.01)


def test_the_map_surface_keeps_the_asymmetry_no_closed_shape_can():
    truth, jaw = _truth_and_map()
    d = np.array([1.0, 0.0, 0.0])  # a push along +y runs onto the tooth, along -y off it
    forward, backward = truth.intercept(d), truth.intercept(-d)
    assert forward / backward - 1.0 > 0.1  # the truth is asymmetric
    caps = truth.capacities()
    fit = ContactMapSurface.fit([jaw], caps.f_y_n, caps.f_z_n, caps.m_x_nm, prior_weight=0.0)
    assert fit.surface.intercept(d) == pytest.approx(forward, rel=0.01)
    assert fit.surface.intercept(-d) == pytest.approx(backward, rel=0.01)


def test_the_public_edge_speaks_n_m_and_load_is_one_on_the_surface():
    truth, jaw = _truth_and_map()
    caps = truth.capacities()
    fit = ContactMapSurface.fit([jaw], caps.f_y_n, caps.f_z_n, caps.m_x_nm)
    # a pure torque about x, in N m: the surface's own intercept in N mm, and no more than the
    # constrained twist's capacity (a free part turns about its friction centre, off the axis)
    torque = fit.intercept(np.array([0.0, 0.0, 1.0]))
    assert torque == pytest.approx(fit.surface.intercept(np.array([0.0, 0.0, 1.0])) / 1000.0, rel=1e-12)
    assert torque <= caps.m_x_nm * (1 + 1e-6)
    w = np.array([0.3 * caps.f_y_n, 0.4 * caps.f_z_n, 0.2 * caps.m_x_nm])
    s = fit.intercept(w)
    assert fit.load(w / np.linalg.norm(w) * s) == pytest.approx(1.0, rel=1e-9)
    assert fit.load(np.zeros(3)) == 0.0


def test_a_mirrored_jaw_is_the_left_one_turned_over():
    _, jaw = _truth_and_map()
    right = JawMap(jaw.penetration_mm[:, ::-1], FOV, mirrored=True)
    ly, lz = jaw.coords()
    ry, rz = right.coords()
    np.testing.assert_allclose(ry[:, ::-1], ly)
    np.testing.assert_allclose(rz, lz)
    a, b = jaw.bases(), right.bases()
    order_a, order_b = np.lexsort((a.z_mm, a.y_mm)), np.lexsort((b.z_mm, b.y_mm))
    np.testing.assert_allclose(b.y_mm[order_b], a.y_mm[order_a])
    np.testing.assert_allclose(b.deformation_n[order_b], a.deformation_n[order_a], atol=1e-12)


def test_a_coarser_map_is_the_area_mean_of_the_fine_one():
    _, jaw = _truth_and_map()
    coarse = jaw.resized((40, 30))
    assert coarse.size == (40, 30)
    assert coarse.cell_area_mm2 == pytest.approx(16 * jaw.cell_area_mm2)
    # the indentation's volume, what the normal force follows, is kept
    assert coarse.penetration_mm.sum() * coarse.cell_area_mm2 == pytest.approx(
        jaw.penetration_mm.sum() * jaw.cell_area_mm2, rel=1e-6
    )


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (dict(f_y_n=0.0), "must be > 0"),
        (dict(m_x_nm=float("nan")), "must be > 0"),
    ],
)
def test_capacities_that_are_no_grip_s_are_refused(bad, message):
    _, jaw = _truth_and_map()
    caps = dict(f_y_n=10.0, f_z_n=10.0, m_x_nm=0.02) | bad
    with pytest.raises(ValueError, match=message):
        ContactMapSurface.fit([jaw], **caps)


def test_a_map_that_is_no_contact_is_refused_by_name():
    with pytest.raises(ValueError, match="show no contact"):
        ContactMapSurface.fit([JawMap(np.zeros((12, 16)), FOV)], 10.0, 10.0, 0.02)
    with pytest.raises(ValueError, match="penetration_mm: must be finite and >= 0"):
        JawMap(-np.ones((12, 16)), FOV)
    with pytest.raises(ValueError, match=r"a \(h, w\) map"):
        JawMap(np.ones(16), FOV)
    with pytest.raises(ValueError, match="gel_mm: shape"):
        JawMap(np.ones((12, 16)), FOV, gel_mm=np.zeros((6, 8)))


def test_a_simulated_grip_s_maps_give_its_integrated_surface():
    """A lateral grip of the gear (a tooth's flank under the pads; the R1.5's domed gel): the map
    surface, weighted to the three true pulls, follows the integrated one in both senses."""
    cfg = SimConfig()
    part = builtin_parts()["gear"]
    grip = simulate_grip(part, "lateral", GripPose(6.0, -2.0, -15.0), 40.0, cfg, np.random.default_rng(0))
    truth = grip.limit_surface()
    caps = truth.capacities()
    fit = ContactMapSurface.fit(grip.contact_maps(), caps.f_y_n, caps.f_z_n, caps.m_x_nm)
    assert fit.misfit < 0.03
    for d in _directions(truth, 6):
        assert fit.surface.intercept(d) == pytest.approx(truth.intercept(d), rel=0.04)
