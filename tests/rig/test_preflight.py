import pytest
import yaml

from gripforce.cli import main
from gripforce.data.images import read_png
from gripforce.errors import ConfigError
from gripforce.experiment.campaign import Campaign
from tests.fakes.real_rig import fake_real_rig, requires_ur_rtde


@requires_ur_rtde
def test_rig_check_reports_every_device_and_moves_nothing(tmp_path, capsys):
    with fake_real_rig(tmp_path) as (camp, fakes):
        code = main(["rig", "check", str(camp)])
        out = capsys.readouterr()
        arm_log = fakes["arm"].log()
        gripper_log = list(fakes["gripper"].log)
    assert code == 0, out.err
    assert "ok     UR5e at 127.0." in out.out and "safety normal, robot mode 7, TCP [" in out.out
    assert "ok     WSG-50 at 127.0.0.1" in out.out and "state IDLE" in out.out
    assert out.out.count("frame 640x480") == 2
    assert not [c for c in gripper_log if c.split("(")[0] in ("HOME", "GRIP", "RELEASE")]  # nothing moved
    assert not [
        line for line in arm_log if line.startswith(("script:", "movel", "movej", "force_mode"))
    ]  # no script, no motion


@requires_ur_rtde
def test_rig_check_reports_a_fast_stopped_gripper_and_acknowledges_nothing(tmp_path, capsys):
    with fake_real_rig(tmp_path) as (camp, fakes):
        fakes["gripper"].fast_stopped, fakes["gripper"].state = True, 7  # a client vanished without BYE
        main(["rig", "check", str(camp)])
        out = capsys.readouterr().out
        assert fakes["gripper"].fast_stopped and "FSACK()" not in fakes["gripper"].log
    assert "state ERROR" in out and "acquire acknowledges it and homes once the arm is still" in out


@requires_ur_rtde
def test_rig_check_reports_a_missing_device(tmp_path, capsys):
    camp = tmp_path / "real.yaml"
    camp.write_text(
        "rig: {kind: real, arm: {host: 127.0.19.8}, gripper_host: 127.0.0.1, gripper_port: 9, "
        "left_sensor: {source: 'http://127.0.0.1:9/a.mjpg'}, right_sensor: {source: 'http://127.0.0.1:9/b.mjpg'}}\n"
    )
    assert main(["rig", "check", str(camp)]) == 1
    out = capsys.readouterr()
    assert out.out.count("FAULT") == 4 and "4 device(s) failed the check" in out.err
    assert "UR5e at 127.0.19.8: cannot connect over RTDE" in out.out


def test_rig_check_of_the_simulated_rig(capsys):
    assert main(["rig", "check", "quick"]) == 0
    assert "simulated rig: 6 parts" in capsys.readouterr().out


def test_rig_snapshot_saves_calibrated_and_raw_frames(tmp_path, capsys):
    with fake_real_rig(tmp_path) as (camp, _):
        doc = yaml.safe_load(camp.read_text())
        doc["rig"]["image_size"] = [320, 240]
        for side in ("left_sensor", "right_sensor"):
            doc["rig"][side]["calibration"] = {
                "crop": [0, 0, 320, 480],
                "flip": "none",
                "output_size": [320, 240],
            }
        camp.write_text(yaml.safe_dump(doc))
        assert main(["rig", "snapshot", str(camp), "--out", str(tmp_path / "cal")]) == 0
        assert main(["rig", "snapshot", str(camp), "--out", str(tmp_path / "raw"), "--raw"]) == 0
    cal = read_png(tmp_path / "cal" / "left.png", "cal")
    raw = read_png(tmp_path / "raw" / "right.png", "raw")
    assert cal.shape == (240, 320, 3) and raw.shape == (480, 640, 3)
    # the crop kept the fake's bright left half only; the raw frame has both halves
    assert cal.mean() > 60 and raw[:, 400:].mean() < 40 < raw[:, 100:300].mean()
    assert "wrote" in capsys.readouterr().out


def test_output_sizes_must_match_the_recorded_size(tmp_path):
    camp = tmp_path / "real.yaml"
    camp.write_text(
        "rig: {kind: real, arm: {host: 127.0.19.7}, gripper_host: 127.0.0.1, image_size: [320, 240], "
        "left_sensor: {source: '0'}, right_sensor: {source: '1'}}\n"
    )
    with pytest.raises(
        ConfigError,
        match=r"left_sensor.calibration.output_size \[640, 480\] differs from image_size \[320, 240\]",
    ):
        Campaign.load(camp)


def test_the_documented_real_rig_campaign_loads_with_every_surface_taught():
    from pathlib import Path

    from gripforce.experiment.open_rig import open_rig

    camp = Campaign.load(Path(__file__).parents[2] / "docs" / "examples" / "real-rig.yaml")
    rig = open_rig(camp)  # checks the taught surfaces; connects to nothing until entered
    assert rig.description["kind"] == "real" and len(camp.plan()) > 100


def test_the_documented_mini_campaign_opens_mini_drivers():
    from pathlib import Path

    from gripforce.experiment.open_rig import open_rig
    from gripforce.rig.tactile import GelSightMini

    camp = Campaign.load(Path(__file__).parents[2] / "docs" / "examples" / "real-rig-mini.yaml")
    rig = open_rig(camp)  # connects to nothing until entered
    assert isinstance(rig.left, GelSightMini) and isinstance(rig.right, GelSightMini)
    assert rig.description["sensors"] == {"left": "gelsight_mini", "right": "gelsight_mini"}
    assert rig.left.calibration.output_size == (320, 240)


def test_rig_snapshot_of_a_mini_takes_the_makers_crop(tmp_path, capsys):
    with fake_real_rig(tmp_path) as (camp, _):
        doc = yaml.safe_load(camp.read_text())
        doc["rig"]["sensor"] = "gelsight_mini"
        doc["rig"]["image_size"] = [320, 240]
        for side in ("left_sensor", "right_sensor"):
            doc["rig"][side]["calibration"] = {"flip": "none", "output_size": [320, 240]}
            doc["rig"][side]["raw_size"] = [640, 480]  # the fake streams 640 x 480 frames
        camp.write_text(yaml.safe_dump(doc))
        assert main(["rig", "snapshot", str(camp), "--out", str(tmp_path / "cal")]) == 0
        assert main(["rig", "snapshot", str(camp), "--out", str(tmp_path / "raw"), "--raw"]) == 0
    cal = read_png(tmp_path / "cal" / "left.png", "cal")
    raw = read_png(tmp_path / "raw" / "left.png", "raw")
    assert cal.shape == (240, 320, 3) and raw.shape == (480, 640, 3)
    # a seventh of every border cut: the frame counter's block in the raw corner is gone
    assert raw[:20, :20].mean() != raw[200, 20].mean() and cal[:5, :5].mean() == pytest.approx(
        cal[100, 5].mean(), abs=3
    )
    assert "wrote" in capsys.readouterr().out
