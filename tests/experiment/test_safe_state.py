"""The safe-state table of docs/rig.md, row by row, against the real rig's fakes on loopback.

Each row: a fault at one step of a trial, and what the rig must do then. The rule behind all
of them: the arm never moves while the gripper may still hold the part.
"""

import time

import pytest
import yaml

from gripforce.cli import main
from gripforce.data.store import Dataset
from tests.fakes.real_rig import fake_real_rig, kill_acquire_in_a_pull, requires_ur_rtde

pytestmark = requires_ur_rtde

MOVES = ("movej_ik", "movel")


def _acquire(camp, out, capsys, limit=2):
    code = main(["acquire", str(camp), "--out", str(out), "--limit", str(limit)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, err
    return lines[0]


def _moves_after_last_pull(arm) -> list[str]:
    log = arm.log()
    last = max(i for i, line in enumerate(log) if line == "end_force_mode" or line.startswith("force_mode"))
    return [line for line in log[last:] if line.startswith(MOVES)]


def _trials(out):
    with Dataset.open(out) as ds:
        return [(r.outcome.status.value, r.outcome.fault or "") for r in ds.trials()]


@pytest.mark.parametrize(
    "fault, says",
    [
        ("refused", "RELEASE failed (WSG-50: RELEASE(10.0,50.0) refused: ERR RELEASE 18)"),
        ("dropped", "RELEASE failed (WSG-50: the gripper closed the connection"),
        ("jammed", "after RELEASE the gripper reads HOLDING (opening 30.0 mm), not open"),
    ],
)
def test_a_release_that_fails_ends_the_campaign_with_nothing_moving(tmp_path, capsys, fault, says):
    out = tmp_path / "ds"
    with fake_real_rig(tmp_path, on_fault="continue") as (camp, fakes):
        arm, gripper = fakes["arm"], fakes["gripper"]
        if fault == "refused":
            gripper.fail_on["RELEASE"] = "18"  # E_CMD_FAILED, still holding
        elif fault == "dropped":
            gripper.drop_on = "RELEASE"
        else:
            gripper.release_keeps_hold = True
        code, stdout, err = _acquire(camp, out, capsys)
        assert code == 1 and "recorded 1 now: 0 ok, 0 censored, 1 failed" in stdout
        line = _error_line(err)
        assert says in line and "nothing will move" in line and "rerun the same command" in line
        assert _moves_after_last_pull(arm) == []  # no retreat, no next trial
        assert not arm.state()["force_mode"]
        assert [c.split("(")[0] for c in gripper.log].count("GRIP") == 1  # on_fault 'continue' did not go on
        gripper_log = list(gripper.log)
    trials = _trials(out)
    assert len(trials) == 1 and trials[0][0] == "failed" and says.split(" (")[0] in trials[0][1]
    if fault == "dropped":
        assert "BYE()" not in gripper_log[-1:]


@pytest.mark.parametrize(
    "part_width_mm, says",
    [
        (16.0, "after GRIP the gripper is NO_PART, not HOLDING (width 25.0 mm, nominal 30.0 mm)"),
        (27.0, "the gripper closed at 27.0 mm on a part of nominal width 30.0 mm (tolerance 2 mm)"),
    ],
)
def test_a_grip_at_the_wrong_width_fails_the_trial_releases_retreats_and_goes_on(
    tmp_path, capsys, part_width_mm, says
):
    out = tmp_path / "ds"
    with fake_real_rig(tmp_path, on_fault="continue") as (camp, fakes):
        fakes["gripper"].part_width_mm = part_width_mm
        doc = yaml.safe_load(camp.read_text())
        doc["rig"]["width_tolerance_mm"] = 2.0
        camp.write_text(yaml.safe_dump(doc))
        code, stdout, err = _acquire(camp, out, capsys)
        assert code == 0, err
        assert "recorded 2 now: 0 ok, 0 censored, 2 failed" in stdout
        log = fakes["arm"].log()
        gripper_log = list(fakes["gripper"].log)
    assert [c.split("(")[0] for c in gripper_log if not c.endswith("?")].count("RELEASE") == 2
    assert sum(line.startswith("movel") for line in log) == 2 * 2  # per trial: approach, then retreat
    assert all(s == "failed" and says in f for s, f in _trials(out))


def test_a_dead_force_signal_fails_the_trial_and_the_rig_goes_on(tmp_path, capsys):
    out = tmp_path / "ds"
    with fake_real_rig(tmp_path, on_fault="continue") as (camp, fakes):
        fakes["arm"].set(ft_dead=True)
        code, stdout, err = _acquire(camp, out, capsys, limit=1)
        assert code == 0, err
        assert "1 failed" in stdout
    ((status, fault),) = _trials(out)
    assert status == "failed" and "force signal dead (it reads 0 N)" in fault


def test_killed_mid_pull_then_the_same_command_completes(tmp_path):
    """kill -9 of acquire during a pull: the WSG-50 fast-stops (its client vanished without BYE);
    the rerun acknowledges that once the arm is still, homes, and finishes exactly the plan."""
    out = tmp_path / "ds"
    with fake_real_rig(tmp_path, slip_force_n=1000.0) as (
        camp,
        fakes,
    ):  # every pull runs to the cap: time to kill
        arm, gripper = fakes["arm"], fakes["gripper"]
        kill_acquire_in_a_pull(camp, out, arm)
        deadline = time.monotonic() + 5
        while not gripper.fast_stopped and time.monotonic() < deadline:
            time.sleep(0.02)
        assert gripper.fast_stopped and gripper.state == 7
        arm.set(slip_force_n=12.0)
        assert main(["acquire", str(camp), "--out", str(out), "--limit", "3"]) == 0
        sent = [c for c in gripper.log if not c.endswith("?")]
    assert sent.count("FSACK()") == 1 and sent.index("FSACK()") < len(sent) - 1 - sent[::-1].index("HOME()")
    trials = _trials(out)
    assert len(trials) == 3 and all(s == "ok" for s, _ in trials)
