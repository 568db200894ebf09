"""`gripforce sim census`: the labels per part beside what the contact model knows, the lever of
the pull's resultant included (no images rendered)."""

import pytest

from gripforce.experiment.census import census_trials, summarize
from gripforce.labels import TrialStatus
from gripforce.sim.config import SimConfig
from gripforce.sim.shapes import builtin_parts


def _gear():
    return {"gear": builtin_parts()["gear"]}


@pytest.fixture(scope="module")
def quiet_wrist():
    """A wrist whose torque reading is 100 times finer than the UR5e's."""
    cfg = SimConfig.model_validate({"pull": {"torque_noise_nm": 0.2 / 300.0}})
    return census_trials(_gear(), per_surface=2, seed=3, cfg=cfg)


def test_each_slipped_pull_measures_its_lever_from_its_own_torque(quiet_wrist):
    ok = [t for t in quiet_wrist if t.status is TrialStatus.OK]
    assert len(ok) > 20
    assert all(t.lever_mm is not None for t in ok)
    s = summarize(quiet_wrist, dz_mm=2.0)
    err, truth = s["lever_error_vs_truth_mm"], s["true_lever_mm"]
    assert truth["std"] > 0.3  # the grips' levers differ, mm
    assert abs(err["mean"]) < 0.1 and err["std"] < 0.2  # a quiet wrist reads each to a tenth of a mm


def test_the_ur5es_torque_noise_is_the_levers_noise_floor(quiet_wrist):
    noisy = summarize(census_trials(_gear(), per_surface=2, seed=3), dz_mm=2.0)
    quiet = summarize(quiet_wrist, dz_mm=2.0)
    # the same grips and the same force labels: only the torque reading's noise differs
    assert noisy["label_error_vs_truth_n"] == quiet["label_error_vs_truth_n"]
    assert noisy["lever_error_vs_truth_mm"]["std"] > 3 * quiet["lever_error_vs_truth_mm"]["std"]


def test_what_no_image_shows_per_direction_is_the_materials_share_of_each_capacity():
    """With ``wrench``, each grip's capacities along y and for the twist with its drawn material
    beside the expected one: spread by the shared prior's few per cent, and nothing when the prior
    is one material (the midpoint is then every trial's material)."""
    drawn = summarize(census_trials(_gear(), per_surface=1, seed=3, wrench=True), dz_mm=2.0)
    u = drawn["unseen_by_direction"]
    assert drawn["by_status"]["ok"] == drawn["trials"]  # every pull slipped: the same grips in both
    assert u["z"]["std"] == pytest.approx(drawn["truth_vs_expected_material_n"]["std"], rel=1e-9)
    for direction, capacity in (("z", (5.0, 60.0)), ("y", (5.0, 60.0)), ("twist", (0.02, 0.4))):
        assert capacity[0] < u[direction]["mean_capacity"] < capacity[1], direction
        assert 0.005 < u[direction]["share"] < 0.05, (direction, u[direction])
    one = SimConfig.model_validate(
        {"prior": {"mu": [0.17, 0.17], "adhesion_n_per_mm2": [0.035, 0.035], "kinetic_ratio": [0.75, 0.75]}}
    )
    fixed = summarize(census_trials(_gear(), per_surface=1, seed=3, cfg=one, wrench=True), dz_mm=2.0)
    assert all(fixed["unseen_by_direction"][d]["std"] < 1e-9 for d in ("z", "y", "twist"))
    assert "unseen_by_direction" not in summarize(census_trials(_gear(), per_surface=1, seed=3), dz_mm=2.0)
