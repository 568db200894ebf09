"""The renderer against taxim's real ball presses (`gripforce sim validate`), on a few frames
of each simulated sensor."""

import numpy as np
import pytest

from gripforce.errors import GripforceError
from gripforce.sensors import SENSORS
from gripforce.sim.contact import gel_dome
from gripforce.sim.noise import NoiseScales, fit_noise, noise_field, noise_scales, scaled
from gripforce.sim.validate import press_height_map, summary, validate

R15 = SENSORS["gelsight_r15"]


@pytest.fixture(scope="module")
def r15_presses():
    return summary(validate([0, 20, 41], sensor=R15))


def test_rendered_r15_presses_match_the_real_contact_radius_and_noise(r15_presses):
    assert abs(r15_presses["radius_error_mean"]) < 0.05  # the goal of docs/simulator.md
    for scale in ("fine", "coarse"):  # the noise at both scales, on the odd press (held out of the fit)
        assert abs(r15_presses["noise"][scale]["error"]) < 0.20, scale


@pytest.fixture(scope="module")
def mini_checks():
    return validate([1, 8, 15], sensor=SENSORS["gelsight_mini"])


def test_the_mini_renders_at_its_calibration_and_its_contact_radius_and_noise_hold(mini_checks):
    s = summary(mini_checks)
    assert s["frames"] == 3
    assert abs(np.median([b["radius_error_median"] for b in s["radius_bins"]])) < 0.15
    for scale in ("fine", "coarse"):  # presses 1 and 15, held out of the noise fit
        assert abs(s["noise"][scale]["error"]) < 0.20, scale


@pytest.mark.xfail(
    strict=True,
    reason="the rendered halo is about half as strong as the real one (docs/simulator.md, 'Calibrated on "
    "real frames': taxim keeps the gel at rest outside the rim; a non-local gel model would be needed). "
    "Strict: the day it holds, this test says so and the xfail goes.",
)
def test_rendered_presses_match_the_real_halo(r15_presses):
    assert abs(r15_presses["halo_error_mean"]) < 0.20  # the goal, as for the noise


def test_the_press_is_the_exact_cap_through_the_annotated_circle():
    gel = np.asarray(gel_dome(640, 480))
    hm = press_height_map((320.0, 240.0), 60.0, gel)
    a = 60 * R15.mm_per_px(640)
    R = R15.ball_radius_mm
    depth = R - np.sqrt(R**2 - a**2)
    assert hm[240, 320] == pytest.approx(gel[240, 320] - depth, abs=1e-5)
    # on the annotated circle the ball is back at the gel's level at the centre (the depth is measured there)
    assert hm[240, 380] == pytest.approx(gel[240, 320], abs=1e-5)


def test_the_minis_gel_is_flat_and_the_r15s_a_dome():
    mini = np.asarray(gel_dome(64, 48, SENSORS["gelsight_mini"]))
    assert np.ptp(mini) == 0.0
    assert np.ptp(np.asarray(gel_dome(64, 48, R15))) > 1.0  # mm: the R1.5's corners lie lower


def test_a_flat_gel_is_rendered_tilted_and_a_dome_as_shipped():
    # a flat gel's slope is float rounding, and taxim picks the colour by its direction: the Mini
    # rendered one height map up to 24 grey levels apart over half the frame (docs/simulator.md)
    from gripforce.sim.render import TILT_PX_PER_PX, render_calibration

    mini, r15 = SENSORS["gelsight_mini"], R15
    shipped = np.load(mini.calibration_dir() / "gelmap.npy")
    tilted = np.load(render_calibration(mini) / "gelmap.npy")
    assert np.allclose(np.diff(tilted, axis=1), TILT_PX_PER_PX) and np.all(np.diff(tilted, axis=0) == 0)
    assert tilted[:, 0] == pytest.approx(shipped[:, 0])
    names = {p.name for p in render_calibration(mini).iterdir()}
    assert names == {p.name for p in mini.calibration_dir().iterdir()}
    assert render_calibration(r15) == r15.calibration_dir()
    with (
        np.load(mini.calibration_dir() / "polycalib.npz") as shipped,
        np.load(render_calibration(mini) / "polycalib.npz") as used,
    ):
        assert shipped["grad_r"][0].std(axis=0).max() > 1.0  # the shipped flat row varies by direction
        for k in ("grad_r", "grad_g", "grad_b"):
            assert np.all(used[k][0] == used[k][0][:1])  # one colour for a flat surface, any direction
            assert np.array_equal(used[k][1:], shipped[k][1:])


def test_a_mini_press_leaves_the_gel_far_from_it_as_the_background():
    """Far from a press the Mini's frame is its background frame: the press's faint skirt turns
    the slope direction of the whole flat gel, which must not turn its colour (docs/simulator.md)."""
    from gripforce.sim.config import OpticsConfig
    from gripforce.sim.contact import NO_CONTACT_MM
    from gripforce.sim.render import TaximRenderer
    from gripforce.sim.validate import far_mask

    mini = SENSORS["gelsight_mini"]
    w, h = mini.calibration_size
    maps = np.stack(
        [
            press_height_map((320.0, 240.0), 46.0, np.asarray(gel_dome(w, h, mini)), mini),
            np.full((h, w), NO_CONTACT_MM, np.float32),
        ]
    )
    renderer = TaximRenderer(OpticsConfig(), mini)
    pressed, background = np.asarray(renderer._backend().render(maps, with_shadow=False))
    far = far_mask((h, w), (320.0, 240.0), 46.0)  # beyond three contact radii
    assert np.abs(pressed - background)[far].max() * 255 < 0.5  # grey levels


def test_unknown_frames_are_refused():
    with pytest.raises(
        GripforceError, match=r"press frames \[48\]: taxim's GelSight R1.5 pack has frames 0..47"
    ):
        validate([48])
    with pytest.raises(
        GripforceError, match=r"press frames \[24\]: taxim's GelSight Mini pack has frames 0..23"
    ):
        validate([24], sensor=SENSORS["gelsight_mini"])


def test_the_digit_has_no_simulator():
    with pytest.raises(GripforceError, match="the simulated rig has no DIGIT: no calibration ships"):
        validate([0], sensor=SENSORS["digit"])


def test_the_noise_fit_recovers_a_known_model():
    """Frames drawn from a known model, measured as real ones are: the fit gives the model's
    measure back at both scales."""
    truth = SENSORS["gelsight_mini"].noise
    rng = np.random.default_rng(3)
    mask = np.ones((120, 160), bool)
    a, b = (np.rint(100 + 255 * noise_field(truth, (120, 160, 3), rng)) for _ in range(2))
    real = noise_scales(a - b, mask)
    model, own = fit_noise(real, (120, 160), mask)
    assert own.fine == pytest.approx(real.fine, rel=0.1)
    assert own.coarse == pytest.approx(real.coarse, rel=0.1)
    assert isinstance(own, NoiseScales)


def test_smaller_frames_carry_the_area_averaged_noise():
    """At a quarter of the calibration's width the noise is the full frame's, area-averaged."""
    model = R15.noise
    rng = np.random.default_rng(0)
    import cv2

    full = noise_field(model, (480, 640, 3), rng)
    small = cv2.resize(full, (160, 120), interpolation=cv2.INTER_AREA)
    drawn = noise_field(scaled(model, 4.0), (120, 160, 3), rng)
    assert drawn.std() == pytest.approx(small.std(), rel=0.15)


def test_the_plot_shows_one_press_per_depth_bin(mini_checks, tmp_path):
    from PIL import Image

    from gripforce.sim.validate import plot_presses

    out = plot_presses(mini_checks, tmp_path / "presses.png", sensor=SENSORS["gelsight_mini"])
    with Image.open(out) as image:
        width, height = image.size
    assert height > 2.5 * 3.4 * 90 and width > 800  # three rows of frames and profiles, at 90 dpi
