from gripforce.cli import EXIT_NOT_BUILT, main
from tests.fakes.mjpeg import FakeMJPEG
from tests.fakes.wsg50 import FakeWSG50


def test_rig_check_reports_every_device_and_moves_nothing(tmp_path, capsys):
    gripper, left, right = FakeWSG50(), FakeMJPEG(), FakeMJPEG()
    try:
        camp = tmp_path / "real.yaml"
        camp.write_text(f"rig: {{kind: real, arm_host: 127.0.0.1, gripper_host: 127.0.0.1, gripper_port: {gripper.port}, "
                        f"left_sensor: {{source: '{left.url}'}}, right_sensor: {{source: '{right.url}'}}}}\n")
        code = main(["rig", "check", str(camp)])
        out = capsys.readouterr()
        assert "ok           WSG-50 at 127.0.0.1" in out.out and "state IDLE" in out.out
        assert out.out.count("frame 640x480") == 2
        assert "not checked  UR5e" in out.out
        assert code == EXIT_NOT_BUILT  # the arm could not be checked: not a pass
        assert not [c for c in gripper.log if c.split("(")[0] in ("HOME", "GRIP", "RELEASE")]  # nothing moved
    finally:
        gripper.close()
        left.close()
        right.close()


def test_rig_check_reports_a_missing_device(tmp_path, capsys):
    camp = tmp_path / "real.yaml"
    camp.write_text("rig: {kind: real, arm_host: 127.0.0.1, gripper_host: 127.0.0.1, gripper_port: 9, "
                    "left_sensor: {source: 'http://127.0.0.1:9/a.mjpg'}, right_sensor: {source: 'http://127.0.0.1:9/b.mjpg'}}\n")
    assert main(["rig", "check", str(camp)]) == 1
    out = capsys.readouterr()
    assert out.out.count("FAULT") == 3 and "3 device(s) failed the check" in out.err


def test_rig_check_of_the_simulated_rig(capsys):
    assert main(["rig", "check", "quick"]) == 0
    assert "simulated rig: 6 parts" in capsys.readouterr().out
