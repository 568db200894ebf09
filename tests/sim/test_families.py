import numpy as np
import pytest

from gripforce.errors import ConfigError
from gripforce.experiment.campaign import Campaign
from gripforce.sim.config import SimConfig
from gripforce.sim.contact import GripMissError
from gripforce.sim.families import generate_parts
from gripforce.sim.grip import GripPose, simulate_grip


def test_generated_parts_are_seeded_and_take_turns():
    a, b, other = generate_parts(6, seed=3), generate_parts(6, seed=3), generate_parts(6, seed=4)
    assert list(a) == [
        "gen_gear_00",
        "gen_bearing_01",
        "gen_shaft_02",
        "gen_gear_03",
        "gen_bearing_04",
        "gen_shaft_05",
    ]
    assert [p.model_dump() for p in a.values()] == [p.model_dump() for p in b.values()]
    assert [p.model_dump() for p in a.values()] != [p.model_dump() for p in other.values()]
    assert {p.role for p in a.values()} == {"train"}
    with pytest.raises(ValueError, match="unknown kinds"):
        generate_parts(2, kinds=("gear", "spring"))


def test_most_generated_grips_can_be_made():
    """The pose ranges keep the pad on the part: at most a few grid poses miss."""
    parts = generate_parts(9, seed=0)
    cfg, rng = SimConfig(), np.random.default_rng(0)
    made = tried = 0
    for part in parts.values():
        for face, pr in part.faces.items():
            ys, zs, ts = pr.grid()
            for _ in range(6):
                pose = GripPose(float(rng.choice(ys)), float(rng.choice(zs)), float(rng.choice(ts)))
                tried += 1
                try:
                    g = simulate_grip(part, face, pose, 40.0, cfg, rng)
                except GripMissError:
                    continue
                made += 1
                assert 5.0 < g.slip_force_n < 60.0, (part.name, face, pose)
    assert made >= 0.9 * tried


def test_a_campaign_adds_generated_training_parts(tmp_path):
    camp = tmp_path / "c.yaml"
    camp.write_text(
        "rig: {kind: simulated, generated_parts: {count: 4, seed: 1, kinds: [bearing, shaft]}}\n"
        "parts: [{name: gear}, {name: gear_1}]\n"
    )
    parts = Campaign.load(camp).resolved_parts()
    assert list(parts) == [
        "gear",
        "gear_1",
        "gen_bearing_00",
        "gen_shaft_01",
        "gen_bearing_02",
        "gen_shaft_03",
    ]
    assert parts["gen_shaft_01"].role == "train" and parts["gear_1"].role == "validation"
    camp.write_text("rig: {kind: simulated, generated_parts: {count: 4, kinds: [spring]}}\n")
    with pytest.raises(ConfigError, match="kinds"):
        Campaign.load(camp)
