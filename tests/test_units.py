"""Simulated sensor units (no two look alike) and a run scored on units it never saw."""

from __future__ import annotations

import numpy as np
import pytest

from gripforce.data import Dataset
from gripforce.errors import ConfigError
from gripforce.experiment.campaign import Campaign
from gripforce.parts import builtin_parts
from gripforce.rig.base import GripPoseCommand
from gripforce.sensors import SENSORS
from gripforce.sim.config import OpticsConfig, SimConfig, UnitRange
from gripforce.sim.devices import SimWorld
from gripforce.sim.render import TaximRenderer
from gripforce.sim.shapes import PartSpec
from gripforce.sim.unit import SensorUnit, draw_units

R15 = {"left": SENSORS["gelsight_r15"], "right": SENSORS["gelsight_r15"]}


def test_one_unit_without_spread_is_the_offset_the_rig_always_drew():
    units = draw_units(R15, OpticsConfig(), seed=3)
    old = np.random.default_rng([3, 7])  # the simulator's draw before units: left, then right
    for side in ("left", "right"):
        assert units[side][0].offset == pytest.approx(tuple(old.normal(0.0, 0.02, 3)))
        assert units[side][0].gains_are_one and units[side][0].noise is None


def test_units_with_a_spread_differ_and_reproduce():
    optics = OpticsConfig(units=UnitRange.typical())
    a, b = draw_units(R15, optics, seed=3, count=3), draw_units(R15, optics, seed=3, count=3)
    assert a == b
    gains = {u.contrast_gain for u in a["left"]}
    assert len(gains) == 3 and all(0.85 <= g <= 1.15 for gain in gains for g in gain)
    assert a["left"][0].offset == draw_units(R15, OpticsConfig(), seed=3)["left"][0].offset


def test_a_units_contrast_gain_scales_the_contact_and_keeps_the_background():
    optics = OpticsConfig(noise_white_sigma=0.0, noise_smooth_sigma=0.0)
    r = TaximRenderer(optics)
    h, w = 48, 64
    yy, xx = np.mgrid[:h, :w]
    dent = np.where(np.hypot(xx - 32, yy - 24) < 8, -0.5, 5.0).astype(np.float32)
    maps = np.stack([dent, np.full((h, w), 5.0, np.float32)])
    plain = r.render(maps, [SensorUnit((0.0, 0.0, 0.0))] * 2, np.random.default_rng(0)).astype(float)
    strong = SensorUnit((0.0, 0.0, 0.0), contrast_gain=(1.5, 1.5, 1.5))
    bright = r.render(maps, [strong] * 2, np.random.default_rng(0)).astype(float)
    assert np.abs(bright[1] - plain[1]).max() <= 1  # the background alone: unchanged
    d_plain, d_bright = plain[0] - plain[1], bright[0] - bright[1]
    big = np.abs(d_plain) > 10
    assert np.median(d_bright[big] / d_plain[big]) == pytest.approx(1.5, abs=0.05)


def test_another_unit_records_the_same_grip_and_label_with_other_images():
    parts = {"gear": PartSpec.from_part(builtin_parts()["gear"])}
    cfg = SimConfig(optics=OpticsConfig(units=UnitRange.typical()))
    frames, forces = [], []
    for unit_seed in (None, 11):
        world = SimWorld(parts, cfg, image_size=(64, 48), seed=0, unit_seed=unit_seed)
        world.move_to(GripPoseCommand("gear", "face", 0.0, 30.0, 0.0))
        forces.append(world.do_grip(30.0).slip_force_n)
        frames.append(world.frame("left").astype(float))
    assert forces[0] == forces[1]  # the physics draws nothing from the unit
    assert np.abs(frames[0] - frames[1]).mean() > 1.0


def test_a_trial_is_recorded_on_the_unit_its_seed_picks():
    parts = {"gear": PartSpec.from_part(builtin_parts()["gear"])}
    world = SimWorld(parts, SimConfig(), image_size=(64, 48), seed=0, units=3)
    assert len(world.units["left"]) == 3 and world.unit_index() == 0
    world.move_to(GripPoseCommand("gear", "face", 0.0, 30.0, 0.0))
    world.do_grip(30.0)
    assert world.unit_index() == world.current_seed % 3


def test_bench_units_scores_the_run_on_units_it_never_saw(tiny_run, learn_data, tmp_path):
    from gripforce.evaluation.units import units_bench

    campaign = Campaign.load(learn_data.parent / "learn.yaml")
    rows = units_bench(tiny_run, campaign, [5], tmp_path / "units")
    own, other = rows
    assert own["unit"] == "own" and other["unit_seed"] == 5
    assert own["trials"] == other["trials"] == 9  # the same unseen-part grips
    assert own["baselines"] == pytest.approx(other["baselines"])  # they see no image: every unit alike
    assert own["rmse_n"] != other["rmse_n"]
    with Dataset.open(tmp_path / "units" / "unit-5") as ds:
        assert len(ds) == 9 and set(ds.splits()) == {"validation"}
    with pytest.raises(ConfigError, match="other units than the run's own"):
        units_bench(tiny_run, campaign, [1], tmp_path / "units")


def test_the_demos_campaign_on_another_sensor_and_several_units():
    from gripforce.demo import campaign_overrides, shipped

    assert campaign_overrides() is None  # the shipped campaign, as it is
    base = Campaign.load(shipped("gripforce.campaigns", "demo.yaml"))
    over = campaign_overrides("gelsight_mini", 4)
    camp = Campaign.model_validate({**base.model_dump(), **over})
    camp.source = base.source  # its part files lie beside the shipped campaign, as run_demo sets it
    assert camp.name == "demo-gelsight-mini-4-units"
    assert camp.rig.jaw_sensors()["left"] == "gelsight_mini" and camp.rig.sensor_units == 4
    assert SimConfig.model_validate(camp.rig.sim).optics.units == UnitRange.typical()
    assert camp.plan()[0].grip == base.plan()[0].grip  # the same grips
    assert camp.fingerprint() != base.fingerprint()  # a dataset of its own


def test_bench_units_names_the_demos_variants_only_with_the_demo(tiny_run, tmp_path, capsys):
    from gripforce.cli import main

    argv = ["bench", "units", "--run", str(tiny_run), "--out", str(tmp_path / "u"), "--campaign", "quick"]
    assert main([*argv, "--sensor-units", "4"]) == 1
    assert "--sensor, --sensor-units: they name the demo's variants" in capsys.readouterr().err
    assert main(argv) == 1  # the tiny run's dataset is not the quick campaign's
    assert "was recorded by another campaign" in capsys.readouterr().err
    assert not (tmp_path / "u").exists()
