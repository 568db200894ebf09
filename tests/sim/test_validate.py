"""The renderer against taxim's real ball presses (`gripforce sim validate`), on a few frames."""

import numpy as np
import pytest

from gripforce.errors import GripforceError
from gripforce.sim.contact import MM_PER_PX, gel_dome
from gripforce.sim.validate import BALL_RADIUS_MM, press_height_map, summary, validate


@pytest.fixture(scope="module")
def three_presses():
    return summary(validate([0, 20, 40]))


def test_rendered_presses_match_the_real_contact_radius_and_noise(three_presses):
    assert abs(three_presses["radius_error_mean"]) < 0.05  # the goal of docs/simulator.md
    assert abs(three_presses["noise_error_mean"]) < 0.20


@pytest.mark.xfail(
    strict=True,
    reason="the rendered halo is about half as strong as the real one (docs/simulator.md, 'Calibrated on "
    "real frames': taxim keeps the gel at rest outside the rim; a non-local gel model would be needed). "
    "Strict: the day it holds, this test says so and the xfail goes.",
)
def test_rendered_presses_match_the_real_halo(three_presses):
    assert abs(three_presses["halo_error_mean"]) < 0.20  # the goal, as for the noise


def test_the_press_is_the_exact_cap_through_the_annotated_circle():
    gel = np.asarray(gel_dome(640, 480))
    hm = press_height_map((320.0, 240.0), 60.0, gel)
    a = 60 * MM_PER_PX
    depth = BALL_RADIUS_MM - np.sqrt(BALL_RADIUS_MM**2 - a**2)
    assert hm[240, 320] == pytest.approx(gel[240, 320] - depth, abs=1e-5)
    # on the annotated circle the ball is back at the gel's level at the centre (the depth is measured there)
    assert hm[240, 380] == pytest.approx(gel[240, 320], abs=1e-5)


def test_unknown_frames_are_refused():
    with pytest.raises(GripforceError, match=r"press frames \[48\]: taxim's pack has frames 0..47"):
        validate([48])
