"""The safe-state table's Robotiq rows (docs/rig.md), against the fake Robotiq over both links and
the fake UR controller: a campaign completes and records its force mapping, a fault while
holding and a link lost at release stop it with nothing moving, an object lost during the pull
is released and the campaign goes on, and a kill -9 mid-pull resumes to exactly its plan."""

from __future__ import annotations

import contextlib
import threading
import time

import pytest
import yaml

from gripforce.cli import main
from gripforce.data.store import Dataset
from tests.experiment.test_safe_state import _acquire, _error_line, _moves_after_last_pull, _trials
from tests.fakes.real_rig import fake_real_rig, kill_acquire_in_a_pull, requires_ur_rtde

pytestmark = requires_ur_rtde
LINKS = ("robotiq-modbus", "robotiq-urcap")


@contextlib.contextmanager
def during_the_pull(arm, start, end=lambda: None):
    """Calls ``start`` when force mode first comes on, ``end`` when it first goes off again."""
    stop = threading.Event()

    def watch() -> None:
        while not stop.is_set() and not arm.state()["force_mode"]:
            time.sleep(0.005)
        if stop.is_set():
            return
        start()
        while not stop.is_set() and arm.state()["force_mode"]:
            time.sleep(0.005)
        end()

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join(timeout=5)


@pytest.mark.parametrize("link", LINKS)
def test_a_robotiq_campaign_completes_and_records_its_force_mapping(tmp_path, capsys, link):
    out = tmp_path / "ds"
    with fake_real_rig(tmp_path, gripper=link) as (camp, fakes):
        code, stdout, err = _acquire(camp, out, capsys)
        requests = [line for line in fakes["gripper"].log if line.startswith("request")]
    assert code == 0, err
    assert "recorded 2 now: 2 ok" in stdout
    assert [s for s, _ in _trials(out)] == ["ok", "ok"]
    assert requests[0] == "request act=0 gto=0 pos=0 speed=0 force=0"  # reset, then activation
    grips = [r for r in requests if "pos=255" in r]
    assert [g.rsplit("force=", 1)[1] for g in grips] == ["0", "24"]  # 20 N and 40 N on the datasheet's line
    with Dataset.open(out) as ds:
        rig = ds.meta.rig_description
    assert rig["gripper"].startswith("Robotiq 2F-85 at ")
    assert rig["grip_force_map"]["calibrated"] is False
    assert "datasheet range 20-235 N, uncalibrated" in rig["grip_force_map"]["source"]
    assert main(["data", "info", str(out)]) == 0
    assert "force map: Robotiq 2F-85 datasheet range 20-235 N, uncalibrated" in capsys.readouterr().out


@pytest.mark.parametrize("link", LINKS)
def test_a_fault_while_holding_ends_the_campaign_with_nothing_moving(tmp_path, capsys, link):
    out = tmp_path / "ds"
    with fake_real_rig(tmp_path, gripper=link, on_fault="continue") as (camp, fakes):
        arm, model = fakes["arm"], fakes["gripper"]
        with during_the_pull(arm, lambda: model.fault(0x0E)):
            code, stdout, err = _acquire(camp, out, capsys)
        assert _moves_after_last_pull(arm) == []
        assert not arm.state()["force_mode"]
    line = _error_line(err)
    assert code == 1 and "major fault 0x0E: overcurrent triggered" in line and "nothing will move" in line
    (trial,) = _trials(out)
    assert trial[0] == "failed" and "overcurrent" in trial[1]


@pytest.mark.parametrize("link", LINKS)
def test_a_link_lost_at_release_ends_the_campaign_with_nothing_moving(tmp_path, capsys, link):
    out = tmp_path / "ds"
    with fake_real_rig(tmp_path, gripper=link, on_fault="continue") as (camp, fakes):
        arm, server = fakes["arm"], fakes["gripper_link"]

        def cut() -> None:
            if link == "robotiq-urcap":
                server.drop_on = "SET"  # the next request (the release) closes the connection
            else:
                server.silent = True  # the gateway answers nothing more

        with during_the_pull(arm, cut):
            code, stdout, err = _acquire(camp, out, capsys)
        assert _moves_after_last_pull(arm) == []
    line = _error_line(err)
    says = (
        "the controller closed the connection" if link == "robotiq-urcap" else "no answer to the status read"
    )
    assert code == 1 and "RELEASE failed" in line and says in line and "nothing will move" in line


@pytest.mark.parametrize("link", LINKS)
def test_an_object_lost_during_the_pull_is_released_and_the_campaign_goes_on(tmp_path, capsys, link):
    out = tmp_path / "ds"
    with fake_real_rig(tmp_path, gripper=link) as (camp, fakes):
        arm, model = fakes["arm"], fakes["gripper"]

        def lose() -> None:
            model.lose_object = True

        def found_again() -> None:
            model.lose_object = False

        with during_the_pull(arm, lose, found_again):
            code, stdout, err = _acquire(camp, out, capsys)
        log = arm.log()
    assert code == 0, err
    assert [s for s, _ in _trials(out)] == ["ok", "ok"]  # the force log labels it, as measured
    assert sum(line.startswith("movel") for line in log) == 2 * 2  # approach and retreat, both trials


def test_killed_mid_pull_then_the_same_command_completes(tmp_path):
    """kill -9 of acquire during a pull: the Robotiq keeps holding (it has no fast stop); the
    rerun opens it once the arm is still, and finishes exactly the plan."""
    out = tmp_path / "ds"
    with fake_real_rig(tmp_path, slip_force_n=1000.0, gripper="robotiq-modbus") as (camp, fakes):
        arm, model = fakes["arm"], fakes["gripper"]
        kill_acquire_in_a_pull(camp, out, arm)
        assert model.status()["OBJ"] == 2  # still holding the part
        arm.set(slip_force_n=12.0)
        assert main(["acquire", str(camp), "--out", str(out), "--limit", "3"]) == 0
    trials = _trials(out)
    assert len(trials) == 3 and all(s == "ok" for s, _ in trials)


def test_rig_check_reports_the_robotiqs_raw_state_and_activates_nothing(tmp_path, capsys):
    with fake_real_rig(tmp_path, gripper="robotiq-urcap") as (camp, fakes):
        code = main(["rig", "check", str(camp)])
        out = capsys.readouterr().out
        requests = [line for line in fakes["gripper"].log if line.startswith("request")]
    assert code == 0  # it answered: a device that does not answer is the FAULT; its state is reported
    assert "Robotiq 2F-85 at URCap socket 127.0.0.1:" in out
    assert "state ERROR" in out and "(gSTA 0, gOBJ 0, position count 0)" in out
    assert "acquire resets and activates it" in out
    assert requests == []  # it only read


@pytest.mark.parametrize(
    "part_width_mm, says",
    [
        (None, "after the grip the gripper is NO_PART, not HOLDING"),
        (27.0, "the gripper closed at 27.0 mm on a part of nominal width 30.0 mm (tolerance 2 mm)"),
    ],
)
def test_a_grip_on_nothing_or_at_the_wrong_width_fails_the_trial_releases_retreats_and_goes_on(
    tmp_path, capsys, part_width_mm, says
):
    out = tmp_path / "ds"
    with fake_real_rig(tmp_path, gripper="robotiq-urcap", on_fault="continue") as (camp, fakes):
        fakes["gripper"].part_width_mm = part_width_mm
        doc = yaml.safe_load(camp.read_text())
        doc["rig"]["width_tolerance_mm"] = 2.0
        camp.write_text(yaml.safe_dump(doc))
        code, stdout, err = _acquire(camp, out, capsys)
        log = fakes["arm"].log()
    assert code == 0, err
    assert "recorded 2 now: 0 ok, 0 censored, 2 failed" in stdout
    assert sum(line.startswith("movel") for line in log) == 2 * 2  # per trial: approach, then retreat
    assert all(s == "failed" and says in f for s, f in _trials(out))
