import numpy as np
import pytest

from gripforce.sim.config import SimConfig
from gripforce.sim.contact import GripMissError
from gripforce.sim.grip import GripPose, simulate_grip
from gripforce.sim.shapes import builtin_parts

PARTS = builtin_parts()
CFG = SimConfig()


def grip(part, face, y, z, theta, force, seed=0):
    return simulate_grip(PARTS[part], face, GripPose(y, z, theta), force, CFG, np.random.default_rng(seed))


def test_the_six_parts_of_table_one():
    roles = {name: p.role for name, p in PARTS.items()}
    assert roles == {
        "gear": "train",
        "ball_bearing": "train",
        "axle_long": "train",
        "gear_1": "validation",
        "gear_2": "validation",
        "pinion_shaft": "validation",
    }


@pytest.mark.parametrize("part, face", [(p, f) for p in PARTS for f in PARTS[p].faces])
def test_force_balance_grows_with_grip_force(part, face):
    r = PARTS[part].faces[face]
    y, z = np.mean(r.y_mm), np.mean(r.z_mm)
    grips = [grip(part, face, y, z, 0.0, f) for f in (20.0, 40.0, 60.0)]
    for g, f in zip(grips, (20.0, 40.0, 60.0)):
        for side in ("left", "right"):
            assert g.contacts[side].normal_force_n == pytest.approx(f, rel=1e-6)
    ind = [g.contacts["left"].indentation_mm for g in grips]
    area = [g.contacts["left"].area_mm2 for g in grips]
    assert ind[0] < ind[1] < ind[2]
    assert area[0] <= area[1] <= area[2] and area[0] < area[2]
    assert ind[0] > 0.2 and ind[2] < 2.5  # a few tenths of a mm to ~2 mm, as real frames


@pytest.mark.parametrize("part, face", [(p, f) for p in PARTS for f in PARTS[p].faces])
def test_every_corner_of_the_pose_range_grips(part, face):
    r = PARTS[part].faces[face]
    for y in r.y_mm:
        for z in r.z_mm:
            for theta in r.theta_deg:
                for force in (20.0, 60.0):
                    grip(part, face, y, z, theta, force)  # raises GripMissError if the pad misses


def test_more_grip_force_holds_more_on_the_same_spot():
    means = [
        np.mean([grip("gear", "face", 0, 30, 0, f, seed=s).slip_force_n for s in range(8)])
        for f in (20, 40, 60)
    ]
    assert means[0] < means[1] < means[2]


def test_grip_that_misses_is_a_clear_error():
    with pytest.raises(
        GripMissError,
        match=r"part gear, face, y = 0 mm, z = 80 mm, theta = 0 deg, left jaw: the pad does not touch",
    ):
        grip("gear", "face", 0, 80, 0, 40)
    with pytest.raises(GripMissError, match="contact area 0.65 mm² is below the 2 mm² a grip needs"):
        grip("gear", "face", 0, 48.7, 0, 40)  # the pad's bottom rows just graze the tooth tips
    with pytest.raises(GripMissError, match="indentation .* exceeds the gel's 2.5 mm"):
        grip("gear", "face", 0, 47.5, 0, 40)


def test_seeded_grips_are_reproducible():
    a, b = (
        grip("axle_long", "lateral", 80, 0, 15, 40, seed=3),
        grip("axle_long", "lateral", 80, 0, 15, 40, seed=3),
    )
    assert a.slip_force_n == b.slip_force_n
    assert grip("axle_long", "lateral", 80, 0, 15, 40, seed=4).slip_force_n != a.slip_force_n
