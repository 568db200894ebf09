"""The limit surface (sim/wrench.py) against the closed forms of soft-contact mechanics, and
against today's pull where the wrench is a pure f_z."""

import dataclasses
import json

import numpy as np
import pytest

from gripforce.cli import main
from gripforce.limit_surface import LimitSurface, unit_twist
from gripforce.sim.config import SimConfig
from gripforce.sim.contact import Contact, PadGrid
from gripforce.sim.grip import GripPose, simulate_grip
from gripforce.sim.shapes import Material, builtin_parts
from gripforce.sim.wrench import jaw_cells
from gripforce.sim.wrench_census import best_superellipsoid, closed_forms, symmetric_floor
from gripforce.wrench import FITTED_EXPONENT, TORQUE_EXPONENT, ApproxLimitSurface, PullDirection

MU, N, A_MM = 0.3, 40.0, 4.0
GRID = PadGrid(300, 300, fov_mm=(10.0, 10.0))  # 0.033 mm cells: 120 across the 4 mm patch radius
WY, WZ = GRID.coords()
R = np.hypot(WY, WZ)


def _patch(profile: np.ndarray, mu=MU, tau=0.0) -> LimitSurface:
    """A circular patch of radius A_MM whose pressure follows ``profile``, scaled to carry N."""
    k = 1.0
    pen = profile * N / (k * profile.sum() * GRID.cell_area_mm2)
    contact = Contact(float(pen.max()), pen, pen > 0, k, GRID.cell_area_mm2)
    return LimitSurface((jaw_cells(contact, WY, WZ, None, mu, tau),))


UNIFORM = np.where(R < A_MM, 1.0, 0.0)
HERTZ = np.sqrt(np.clip(1.0 - (R / A_MM) ** 2, 0.0, None))


@pytest.mark.parametrize(
    ("profile", "closed_form"),
    [(UNIFORM, 2.0 / 3.0), (HERTZ, 3.0 * np.pi / 16.0)],
    ids=["uniform: 2/3 mu N a", "Hertz: 3 pi/16 mu N a"],
)
def test_the_torque_capacity_of_a_circular_patch_is_the_closed_form(profile, closed_form):
    ls = _patch(profile)
    assert ls.constrained("twist") == pytest.approx(closed_form * MU * N * A_MM, rel=0.02)
    # a translation in any direction carries mu N, whatever the distribution
    for direction in ("y", "z", 30.0, 135.0):
        assert ls.constrained(direction) == pytest.approx(MU * N, rel=1e-9)


def test_adhesion_integrates_over_the_distance_from_the_centre_of_rotation():
    tau = 0.02
    ls = _patch(UNIFORM, mu=0.0, tau=tau)
    area = np.count_nonzero(UNIFORM) * GRID.cell_area_mm2
    assert ls.constrained("z") == pytest.approx(tau * area, rel=1e-9)
    assert ls.constrained("twist") == pytest.approx(2.0 / 3.0 * tau * np.pi * A_MM**3, rel=0.02)


def test_the_wrench_of_a_slide_does_the_slide_s_dissipation_and_a_pure_twist_has_no_net_force():
    ls = _patch(HERTZ, tau=0.01)
    rng = np.random.default_rng(0)
    twists = rng.normal(size=(20, 3)) * [1.0, 1.0, 0.3]
    d, w = ls.dissipation_and_wrench(twists)
    assert np.allclose((w * twists).sum(axis=1), d, rtol=1e-9)
    _, w_twist = ls.dissipation_and_wrench(unit_twist("twist"))
    assert np.abs(w_twist[0, :2]).max() < 1e-6 * w_twist[0, 2]


def test_a_centred_patch_s_free_intercepts_are_its_constrained_capacities():
    ls = _patch(UNIFORM)
    assert ls.intercept(np.array([0.0, 1.0, 0.0])) == pytest.approx(ls.constrained("z"), rel=1e-3)
    assert ls.intercept(np.array([0.0, 0.0, 1.0])) == pytest.approx(ls.constrained("twist"), rel=1e-3)


def test_an_off_centre_patch_turns_under_a_pull_through_the_axis_and_not_under_one_through_itself():
    """A patch centred 2 mm off the closing axis: a free pull along z through the axis is carried
    only up to the intercept, below D(z), because turning about a point costs less; the same pull
    through the patch's centre (m_x = 2 mm f_z) is carried up to D(z)."""
    shifted = np.where(np.hypot(WY - 2.0, WZ) < 2.0, 1.0, 0.0)
    pen = shifted * N / (shifted.sum() * GRID.cell_area_mm2)
    contact = Contact(float(pen.max()), pen, pen > 0, 1.0, GRID.cell_area_mm2)
    ls = LimitSurface((jaw_cells(contact, WY, WZ, None, MU, 0.0),))
    assert ls.constrained("z") == pytest.approx(MU * N, rel=1e-9)
    assert ls.intercept(np.array([0.0, 1.0, 0.0])) < 0.9 * MU * N
    through_centre = np.array([0.0, 1.0, 2.0]) / np.sqrt(5.0)
    assert ls.intercept(through_centre) * through_centre[1] == pytest.approx(MU * N, rel=1e-3)


@pytest.mark.parametrize(("part", "face", "theta"), [("gear", "lateral", 0.0), ("gear", "face", 30.0)])
def test_a_pure_z_pull_is_today_s_slip_force_exactly(part, face, theta):
    cfg = SimConfig(materials="per-part")
    grip = simulate_grip(
        builtin_parts()[part],
        face,
        GripPose(0.0, 30.0 if face == "face" else 0.0, theta),
        40.0,
        cfg,
        np.random.default_rng(1),
    )
    ls = grip.limit_surface()
    assert ls.constrained("z") == pytest.approx(grip.slip_force_n, rel=1e-9)
    caps = ls.capacities()
    assert caps.f_z_n == pytest.approx(grip.slip_force_n, rel=1e-9)
    assert caps.f_y_n > 0 and caps.m_x_nm > 0


def test_teeth_resist_a_slide_across_them_more_than_one_along_them():
    """The gear's lateral surface at theta 0: its teeth run along the gear's axis, which is the
    pad's y, so a pull along z crosses them and one along y does not."""
    cfg = SimConfig()
    grip = simulate_grip(
        builtin_parts()["gear"], "lateral", GripPose(0.0, 0.0, 0.0), 40.0, cfg, np.random.default_rng(0)
    )
    no_deformation = cfg.model_copy(update={"slip": cfg.slip.model_copy(update={"hysteresis_alpha": 0.0})})
    flat = simulate_grip(
        builtin_parts()["gear"],
        "lateral",
        GripPose(0.0, 0.0, 0.0),
        40.0,
        no_deformation,
        np.random.default_rng(0),
    ).limit_surface()
    ls = grip.limit_surface()
    extra_y = ls.constrained("y") - flat.constrained("y")
    extra_z = ls.constrained("z") - flat.constrained("z")
    assert extra_z > 2 * extra_y >= 0


def test_lay_anisotropy_follows_the_slide_direction():
    mat = Material(mu=0.2, adhesion_n_per_mm2=0.0, lay_anisotropy=0.3, lay_deg=0.0)
    pen = UNIFORM * N / (UNIFORM.sum() * GRID.cell_area_mm2)
    contact = Contact(float(pen.max()), pen, pen > 0, 1.0, GRID.cell_area_mm2)
    ls = LimitSurface((jaw_cells(contact, WY, WZ, None, mat.mu, 0.0, mat.lay_anisotropy, 0.0 - mat.lay_deg),))
    assert ls.constrained("y") == pytest.approx(0.2 * 0.7 * N, rel=1e-9)  # along the lay
    assert ls.constrained("z") == pytest.approx(0.2 * 1.3 * N, rel=1e-9)  # across it


def test_the_closed_shape_carries_its_own_intercepts_and_takes_the_torque_about_its_centre():
    shape = ApproxLimitSurface(f_y_n=20.0, f_z_n=25.0, m_c_nm=0.1, y_c_mm=2.0, z_c_mm=0.0, exponent=1.8)
    assert shape.load(np.array([20.0, 0.0, 0.0])) == pytest.approx(1.0)
    # a pull along z through the friction centre (m_x = y_c f_z) is carried up to F_z ...
    assert shape.load(np.array([0.0, 25.0, 25.0 * 2e-3])) == pytest.approx(1.0)
    # ... and the same pull through the closing axis also has to turn the contact about its centre
    assert shape.load(np.array([0.0, 25.0, 0.0])) > 1.0
    assert shape.margin(np.array([0.0, 12.5, 12.5 * 2e-3])) == pytest.approx(0.5)
    d = np.array([1.0, 1.0, 0.01])
    assert shape.load(d * shape.intercept(d) / np.linalg.norm(d)) == pytest.approx(1.0)


@pytest.mark.parametrize("exponent", [2.0, 1.7])
def test_a_shape_is_made_again_from_its_own_pulls_and_levers(exponent):
    """What a rig measures of a closed shape (its constrained pulls along y and z, its twist about
    the axis with the translations held, and the z and y pulls' levers), found numerically as the
    most work each held slide can take, gives that shape back."""
    from scipy.optimize import minimize

    shape = ApproxLimitSurface(
        f_y_n=20.0, f_z_n=25.0, m_c_nm=0.06, y_c_mm=1.5, z_c_mm=-2.0, exponent=exponent
    )

    def pull(twist: np.ndarray) -> np.ndarray:  # the carried wrench that does the most work on the twist
        best = minimize(
            lambda w: -(w @ twist),
            x0=np.zeros(3),
            constraints=[{"type": "ineq", "fun": lambda w: 1 - shape.load(w)}],
        )
        return best.x

    w_z, w_y, w_t = (
        pull(np.array([0.0, 1.0, 0.0])),
        pull(np.array([1.0, 0.0, 0.0])),
        pull(np.array([0.0, 0.0, 1.0])),
    )
    made = ApproxLimitSurface.from_pulls(
        w_y[0],
        w_z[1],
        w_t[2],
        lever_z_mm=1000 * w_z[2] / w_z[1],
        lever_y_mm=1000 * w_y[2] / w_y[0],
        exponent=exponent,
        torque_exponent=None,  # the shape's own dual: exact for a shape of the family
    )
    assert made.y_c_mm == pytest.approx(1.5, abs=0.02) and made.z_c_mm == pytest.approx(-2.0, abs=0.02)
    assert made.m_c_nm == pytest.approx(0.06, rel=0.02)
    # by default M_c follows M_x by the m fitted on the simulator, not the shape's own dual
    fitted = ApproxLimitSurface.from_pulls(
        w_y[0], w_z[1], w_t[2], 1000 * w_z[2] / w_z[1], 1000 * w_y[2] / w_y[0], exponent=exponent
    )
    m = TORQUE_EXPONENT
    slides = abs(w_y[0] * made.z_c_mm / 1000) ** m + abs(w_z[1] * made.y_c_mm / 1000) ** m
    assert fitted.m_c_nm == pytest.approx((w_t[2] ** m - slides) ** (1 / m), rel=1e-9)
    assert fitted.m_c_nm < made.m_c_nm  # m below the dual: less torque left about an off-axis centre
    with pytest.raises(ValueError, match="not the pulls of one contact"):
        ApproxLimitSurface.from_pulls(20.0, 25.0, 0.01, lever_z_mm=1.5, lever_y_mm=2.0)


def _disc_surface(deform: bool) -> LimitSurface:
    """A uniform 3 mm disc at 30 N, mu 0.3, 1.5 mm off the axis in y: pure Coulomb, or with a
    deformation term that resists a slide towards +y only (a tooth on that side)."""
    grid = PadGrid(60, 60, fov_mm=(10.0, 10.0))
    wy, wz = grid.coords()
    disc = np.where(np.hypot(wy - 1.5, wz) < 3.0, 1.0, 0.0)
    pen = disc * 30.0 / (disc.sum() * grid.cell_area_mm2)
    jaw = jaw_cells(Contact(float(pen.max()), pen, pen > 0, 1.0, grid.cell_area_mm2), wy, wz, None, 0.3, 0.0)
    if deform:
        towards_y = np.array([1.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5])  # the 8 exact slide directions
        jaw = dataclasses.replace(jaw, deformation_n=np.outer(jaw.friction_n * 0.3, towards_y))
    return LimitSurface((jaw,))


def test_the_census_floors_no_centrally_symmetric_shape_beats_an_asymmetric_contact():
    coulomb, toothed = _disc_surface(False), _disc_surface(True)
    # Coulomb friction resists a slide and its reverse alike: nothing keeps a symmetric shape off it
    assert symmetric_floor(coulomb, directions=12) < 2e-3
    floor = symmetric_floor(toothed, directions=12)
    assert floor > 0.03  # a slide towards +y costs 30 % more than one away from it
    best, shape = best_superellipsoid(toothed, toothed.approximation(), directions=12)
    assert best >= floor - 1e-6  # the fitted superellipsoid is symmetric: it cannot beat the floor
    made, _ = best_superellipsoid(coulomb, coulomb.approximation(), directions=12)
    assert made < 0.05 and shape.y_c_mm == pytest.approx(1.5, abs=1.0)


def test_the_census_fits_n_and_m_on_the_training_grips_that_all_make_a_shape():
    from gripforce.sim.wrench_census import EXPONENTS, TORQUE_EXPONENTS, GripShapeErrors, _fitted_pair

    def grip(role: str, best: tuple[int, int], nan_at: tuple[int, int] | None = None) -> GripShapeErrors:
        errors = np.full((len(EXPONENTS), len(TORQUE_EXPONENTS), 4), 0.2)
        errors[best] = 0.05
        if nan_at is not None:
            errors[nan_at] = np.nan
            errors[nan_at][0] = 0.0  # would win, were a grip whose shape is not made left out
        z = np.zeros(4)
        return GripShapeErrors("p", role, "face", (0, 0, 0), (1, 1, 0.1), (0, 0), z, z, errors[:, 0], errors)

    train = [grip("train", (3, 5)), grip("train", (3, 5), nan_at=(1, 1))]
    assert _fitted_pair(train) == (3, 5)


def test_the_closed_forms_table_is_within_two_percent():
    for row in closed_forms():
        assert abs(row["error"]) < 0.02, row
        assert row["pull_n"] == pytest.approx(row["mu_n"], rel=1e-9)


def test_sim_wrench_cli_gives_each_pull_and_the_shape_s_error(tmp_path, capsys):
    args = ["sim", "wrench", "--part", "gear_2", "--surface", "face", "--z", "18", "--grip-force", "35"]
    code = main([*args, "--directions", "6", "--plot", str(tmp_path / "ls.png"), "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["pulls"]["z_n"] == pytest.approx(out["slip_force_n"], rel=1e-9)
    n, m = FITTED_EXPONENT, TORQUE_EXPONENT
    assert out["pulls"]["twist_nm"] > 0 and out["shape"]["exponent"] == n
    assert set(out["error"]) == {
        "ellipsoid_max",
        "centred_max",
        f"n{n:g}_max",
        f"from_pulls_n{n:g}_m{m:g}_max",
    }
    assert (
        out["error"][f"from_pulls_n{n:g}_m{m:g}_max"] > 0
    )  # the shape from what the pulls measure, scored too
    assert (tmp_path / "ls.png").stat().st_size > 10_000
    assert main([*args[:5], "lateral_oops", *args[6:]]) == 1
    assert "no surface 'lateral_oops'" in capsys.readouterr().err


def test_sim_pull_cli_pulls_along_a_direction_or_twists(capsys):
    args = ["sim", "pull", "--part", "gear", "--surface", "lateral", "--grip-force", "40"]
    assert main([*args, "--direction", "y", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["direction"], out["beta_deg"], out["status"]) == ("y", 0.0, "ok")
    assert abs(out["f_max_n"] - out["true_capacity_n"]) < 3.0  # within epsilon of the y capacity
    assert main([*args, "--direction", "twist", "--torque-noise", "0.005", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["direction"], out["unit"], out["beta_deg"], out["status"]) == ("twist", "N m", None, "ok")
    assert abs(out["f_max_n"] - out["true_capacity_n"]) < 0.015  # within the twist's epsilon, N m
    assert main([*args, "--direction", "sideways"]) == 1
    assert "must be z, y, twist or an angle in degrees" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("part", "face", "y", "z"), [("gear", "face", 6.0, 29.0), ("axle_long", "lateral", 0.0, 0.0)]
)
def test_a_pull_s_lever_is_the_friction_centre_and_the_z_pull_s_needs_no_depth_query(part, face, y, z):
    grip = simulate_grip(
        builtin_parts()[part], face, GripPose(y, z, 20.0), 40.0, SimConfig(), np.random.default_rng(2)
    )
    y_c, z_c = grip.limit_surface().friction_centre()
    calls = []
    depth = grip.part.depth
    grip.part.__dict__["depth"] = lambda *a: calls.append(a) or depth(*a)  # count the depth queries
    try:
        lever_z = grip.lever_mm(PullDirection.parse("z"))
    finally:
        del grip.part.__dict__["depth"]
    assert lever_z == pytest.approx(y_c, rel=1e-9, abs=1e-12) and not calls
    assert grip.lever_mm(PullDirection.parse("y")) == pytest.approx(-z_c, rel=1e-9, abs=1e-12)
    with pytest.raises(ValueError, match="a twist has no lever"):
        grip.lever_mm(PullDirection.parse("twist"))


def test_another_material_s_surface_reuses_the_grip_s_slid_depths_and_equals_a_fresh_grip_s():
    def grip():
        return simulate_grip(
            builtin_parts()["gear"],
            "lateral",
            GripPose(6.0, -2.0, -15.0),
            40.0,
            SimConfig(),
            np.random.default_rng(3),
        )

    other = Material(mu=0.45, adhesion_n_per_mm2=0.01)
    fresh = grip().limit_surface(other)
    g = grip()
    g.limit_surface()  # the trial's own material: the depth queries are made here
    calls = []
    depth = g.part.depth
    g.part.__dict__["depth"] = lambda *a: calls.append(a) or depth(*a)  # count the depth queries
    try:
        again = g.limit_surface(other)
    finally:
        del g.part.__dict__["depth"]
    assert not calls
    for direction in (0.0, 90.0, "twist"):
        assert again.constrained(direction) == pytest.approx(fresh.constrained(direction), rel=1e-12)
    assert again.constrained("twist") != pytest.approx(g.limit_surface().constrained("twist"), rel=1e-3)


def test_the_census_with_bounds_reports_each_parts_floors_beside_the_fitted_shapes():
    from gripforce.sim.wrench_census import wrench_census

    parts = {  # one face each: a training part and a validation part, two grips
        k: v.model_copy(update={"faces": {"face": v.faces["face"]}})
        for k, v in builtin_parts().items()
        if k in ("ball_bearing", "gear_2")
    }
    result = wrench_census(parts, per_surface=1, bounds=True)
    assert result["exponent_fitted_on"] == ["ball_bearing"]  # the validation part fits nothing
    assert result["from_pulls_train_outside"] is not None
    for name, r in result["parts"].items():
        assert 0 <= r["symmetric_floor_max"] < 0.2, name
        # the fitted superellipsoid is centrally symmetric and scored on opposite pairs: at the floor or above
        assert r["best_fit_max"] >= r["symmetric_floor_max"] - 1e-9, name
    assert all(g["best_fit"] is not None and g["symmetric_floor"] is not None for g in result["grips"])


def test_the_census_scores_the_contact_map_shape_at_each_map_size_beside_the_closed_ones():
    from gripforce.sim.wrench_census import wrench_census

    parts = {
        "gear": builtin_parts()["gear"].model_copy(
            update={"faces": {"face": builtin_parts()["gear"].faces["face"]}}
        )
    }
    result = wrench_census(parts, per_surface=1, contact_map=True)
    r = result["parts"]["gear"]
    assert set(r["contact_map_max"]) == {"physics", "128x96"}
    for key, worst in r["contact_map_max"].items():
        # a face grip of the gear: the map surface follows the integrated one far closer than the
        # closed shape from the same three pulls does
        assert worst < 0.05 < r["from_pulls_max"], key
        assert r["contact_map_outside"][key] <= worst
    (grip,) = result["grips"]
    assert grip["contact_map_max"] == r["contact_map_max"]


@pytest.mark.slow
def test_the_maps_from_a_grip_s_frames_place_the_contact_where_the_true_maps_do():
    from gripforce.sim.frame_maps import FrameMaps
    from gripforce.sim.wrench_census import contact_map_errors

    cfg = SimConfig()
    part = builtin_parts()["gear"]
    pr = part.faces["face"]
    pose = GripPose(float(np.mean(pr.y_mm)), float(np.mean(pr.z_mm)), 0.0)
    grip = simulate_grip(part, "face", pose, 40.0, cfg, np.random.default_rng(0))
    made = FrameMaps(cfg, (128, 96))
    for true, rebuilt in zip(grip.contact_maps(), made(grip, np.random.default_rng(1)), strict=True):
        a, b = true.resized((128, 96)).penetration_mm > 0, rebuilt.penetration_mm > 0
        assert (a & b).sum() / (a | b).sum() > 0.6  # the contact, as the frames show it
        assert rebuilt.mirrored == true.mirrored and rebuilt.fov_mm == true.fov_mm
    errors = contact_map_errors(grip, grip.limit_surface(), directions=12, frames=[made])
    assert set(errors) == {"physics", "128x96", "frames 128x96"}
    # off by more than the true maps, as docs/simulator.md measures, but the same surface
    assert np.abs(errors["128x96"]).max() < np.abs(errors["frames 128x96"]).max() < 0.25
