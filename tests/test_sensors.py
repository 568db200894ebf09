"""The sensor as a named, typed choice: in the campaign, the simulated rig, the dataset and the
run; refused where sensors would mix."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from gripforce.data import Dataset, DatasetMeta
from gripforce.deploy.predictor import InputError, Predictor
from gripforce.errors import ConfigError, GripforceError
from gripforce.experiment.campaign import Campaign
from gripforce.labels import LabelParams
from gripforce.legacy import campaign_as_hashed
from gripforce.sensors import SENSORS, describe_jaws, sensor_spec
from tests.conftest import add_trial, record_campaign

MINI = """
name: mini
rig: {kind: simulated, seed: 1, image_size: [64, 48], sensor: gelsight_mini}
parts:
  - name: gear
    surfaces: [face]
    poses: {face: {y_mm: [0, 2], z_mm: [30, 30], theta_deg: [0, 0], y_step_mm: 2}}
"""


def test_the_campaign_names_a_sensor_per_jaw(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(MINI)
    assert Campaign.load(path).rig.jaw_sensors() == {"left": "gelsight_mini", "right": "gelsight_mini"}
    path.write_text(
        MINI.replace("sensor: gelsight_mini", "sensor: {left: gelsight_mini, right: gelsight_r15}")
    )
    assert Campaign.load(path).rig.jaw_sensors() == {"left": "gelsight_mini", "right": "gelsight_r15"}


def test_a_simulated_digit_is_refused_at_its_field(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(MINI.replace("sensor: gelsight_mini", "sensor: digit"))
    with pytest.raises(ConfigError, match=r"rig.sensor.*'digit' has no simulator"):
        Campaign.load(path)
    path.write_text(MINI.replace("sensor: gelsight_mini", "sensor: gelsight_r2"))
    with pytest.raises(ConfigError, match=r"rig.sensor"):
        Campaign.load(path)
    with pytest.raises(ConfigError, match="sensor 'gelsight_r2': no such sensor"):
        sensor_spec("gelsight_r2")


def test_the_r15_default_keeps_the_fingerprint_of_earlier_campaigns(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(MINI.replace(", sensor: gelsight_mini", ""))
    dumped = Campaign.load(path).model_dump(mode="json")
    assert "sensor" not in campaign_as_hashed(dumped)["rig"]  # as before the choice came
    path.write_text(MINI)
    assert campaign_as_hashed(Campaign.load(path).model_dump(mode="json"))["rig"]["sensor"] == "gelsight_mini"


@pytest.fixture(scope="module")
def mini_data(tmp_path_factory) -> Path:
    return record_campaign(tmp_path_factory.mktemp("mini"), MINI)


def test_the_dataset_records_the_sensor_and_data_info_shows_it(mini_data, capsys):
    from gripforce.cli import main

    with Dataset.open(mini_data) as ds:
        assert ds.meta.sensors.model_dump() == {"left": "gelsight_mini", "right": "gelsight_mini"}
        assert ds.meta.rig_description["sensors"] == {"left": "gelsight_mini", "right": "gelsight_mini"}
        row = ds.trials()[0]
        left, _ = ds.images(row.id)
    assert left.shape == (48, 64, 3)
    main(["data", "info", str(mini_data)])
    assert "GelSight Mini on both jaws" in capsys.readouterr().out


def test_the_mini_renders_at_its_native_geometry():
    """A Mini grip rendered at its calibration's 640 x 480: the contact shows against the Mini's
    background, and the pad spans the Mini's field of view."""
    from gripforce.parts import builtin_parts
    from gripforce.rig.base import GripPoseCommand
    from gripforce.sim.devices import SimWorld
    from gripforce.sim.shapes import PartSpec

    parts = {"gear": PartSpec.from_part(builtin_parts()["gear"])}
    world = SimWorld(
        parts, image_size=(640, 480), seed=0, sensors={"left": "gelsight_mini", "right": "gelsight_mini"}
    )
    world.move_to(GripPoseCommand("gear", "face", 0.0, 30.0, 0.0))
    world.do_grip(30.0)
    pressed = world.frame("left").astype(float)
    world.release()
    background = world.frame("left").astype(float)
    assert pressed.shape == (480, 640, 3)
    assert np.abs(pressed - background).max() > 40  # the contact

    def corr(name: str) -> float:  # the background's light pattern against a sensor's real background
        real = np.load(SENSORS[name].calibration_dir() / "dataPack.npz")["f0"][..., ::-1].astype(float)
        return float(np.corrcoef(background.ravel(), real.ravel())[0, 1])

    assert corr("gelsight_mini") > 0.9 > corr("gelsight_r15")  # the Mini's light, not the R1.5's
    pad = world.grip.contacts["left"] if world.grip else None
    assert pad is None  # released
    assert world.sensors["left"].fov_mm == pytest.approx((20.288, 15.216))


def test_an_old_dataset_reads_as_the_r15(tmp_path):
    root = tmp_path / "old"
    with Dataset.create(
        root, DatasetMeta(name="old", image_width=32, image_height=24, labels=LabelParams())
    ) as ds:
        add_trial(ds, 0)
    con = sqlite3.connect(root / "index.sqlite")
    (value,) = con.execute("SELECT value FROM meta WHERE key = 'dataset'").fetchone()
    meta = json.loads(value)
    meta.pop("sensors")
    meta["sensor"] = "GelSight R1.5"  # as datasets stored it before the choice
    con.execute("UPDATE meta SET value = ? WHERE key = 'dataset'", (json.dumps(meta),))
    con.commit()
    con.close()
    with Dataset.open(root) as ds:
        assert ds.meta.sensors.model_dump() == {"left": "gelsight_r15", "right": "gelsight_r15"}


def test_train_refuses_a_dataset_whose_jaws_mix_sensors(tmp_path):
    from gripforce.training.config import TrainConfig
    from gripforce.training.run import train_run

    root = tmp_path / "mixed"
    meta = DatasetMeta(
        name="mixed", image_width=32, image_height=24, labels=LabelParams(),
        sensors={"left": "gelsight_mini", "right": "gelsight_r15"},
    )  # fmt: skip
    with Dataset.create(root, meta) as ds:
        for i in range(4):
            add_trial(ds, i)
    cfg = TrainConfig(model="snn", input_size=(32, 24), folds=2, epochs=1)
    with pytest.raises(
        ConfigError, match=r"two sensor models \(left gelsight_mini, right gelsight_r15\).*--mixed-sensors"
    ):
        train_run(root, cfg, tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_predict_refuses_frames_of_another_sensor(tiny_run, learn_data):
    pred = Predictor.load(tiny_run, "torch")
    assert pred.sensors == {"left": "gelsight_r15", "right": "gelsight_r15"}
    with Dataset.open(learn_data) as ds:
        left, right = ds.images(ds.trials()[0].id)
    pred.predict(left, right, sensor="gelsight_r15")
    with pytest.raises(
        InputError, match=r"sensor = 'gelsight_mini': this run was trained on GelSight R1.5 on both jaws"
    ):
        pred.predict(left, right, sensor="gelsight_mini")
    small = np.zeros((24, 32, 3), np.uint8)
    with pytest.raises(
        InputError,
        match=r"left: image is 32x24 px: must be 64x48 px .*GelSight R1.5 on both jaws frames of 64x48",
    ):
        pred.predict(small, right)


def test_describe_jaws():
    assert describe_jaws({"left": "digit", "right": "digit"}) == "DIGIT on both jaws"
    assert (
        describe_jaws({"left": "gelsight_mini", "right": "gelsight_r15"})
        == "left GelSight Mini, right GelSight R1.5"
    )


def test_merge_refuses_datasets_of_different_sensors(tmp_path):
    from gripforce.data.merge import merge_datasets

    for name, sensors in (("a", "gelsight_r15"), ("b", "gelsight_mini")):
        meta = DatasetMeta(
            name="m", image_width=32, image_height=24, labels=LabelParams(),
            sensors={"left": sensors, "right": sensors},
        )  # fmt: skip
        with Dataset.create(tmp_path / name, meta) as ds:
            add_trial(ds, 0 if name == "a" else 1)
    with pytest.raises(GripforceError, match="sensors differs"):
        merge_datasets(tmp_path / "out", [tmp_path / "a", tmp_path / "b"])


def test_sim_render_renders_the_sensor_asked_for(tmp_path, capsys):
    from gripforce.cli import main

    argv = ["sim", "render", "--part", "gear", "--surface", "face", "--grip-force", "30", "--size", "64x48"]
    assert main([*argv, "--out", str(tmp_path / "mini"), "--sensor", "gelsight_mini"]) == 0
    assert json.loads((tmp_path / "mini" / "grip.json").read_text())["sensor"] == "gelsight_mini"
    assert "on the gelsight_mini" in capsys.readouterr().out
    assert main([*argv, "--out", str(tmp_path / "digit"), "--sensor", "digit"]) == 1
    assert "the simulated rig has no DIGIT" in capsys.readouterr().err
    assert not (tmp_path / "digit").exists()


def test_evaluate_refuses_a_dataset_of_another_sensor(tiny_run, mini_data):
    from gripforce.evaluation.evaluate import evaluate_run

    with pytest.raises(
        GripforceError, match=r"recorded with GelSight Mini on both jaws, but .* trained on GelSight R1.5"
    ):
        evaluate_run(tiny_run, mini_data)
