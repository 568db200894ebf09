"""The motion interlock, the runner's safe-state steps and the force-signal check, with stand-in
devices: the rows of docs/rig.md's "Safe state" table that the fakes cannot produce (ur_rtde's
driver never fails to end force mode; it falls back to the dashboard's stop)."""

import numpy as np
import pytest

from gripforce.experiment.interlock import ClampedError, Interlock
from gripforce.experiment.pull import ForceSignalFault, check_force_signal
from gripforce.experiment.runner import _leave_still, _make_safe, _start, _Stop
from gripforce.rig.base import DeviceError, GripperState, GripPoseCommand, SafetyState


class _Arm:
    def __init__(self):
        self.moves = []

    def move_to(self, pose):
        self.moves.append(pose)

    def retreat(self):
        self.moves.append("retreat")


class _Gripper:
    def __init__(self, after_release="IDLE", width=40.0):
        self.after_release, self.width, self.now = after_release, width, "IDLE"

    def grip(self, force_n, width_mm, speed_mm_s):
        self.now = "HOLDING"
        return GripperState("HOLDING", 30.0, force_n)

    def release(self):
        self.now = self.after_release

    def open_to(self, width_mm, speed_mm_s):
        self.width = width_mm

    def state(self):
        return GripperState(self.now, self.width, 0.0)

    def recover(self):
        return None


POSE = GripPoseCommand("gear", "face", 0.0, 0.0, 0.0)


def test_no_motion_before_the_jaws_are_confirmed_open():
    arm, gripper = _Arm(), _Gripper()
    lock = Interlock(arm, gripper)
    with pytest.raises(
        ClampedError, match="refused moving to gear/face: the gripper has not been confirmed open"
    ):
        lock.move_to(POSE)
    lock.recover()
    lock.move_to(POSE)
    lock.grip(30.0, 30.0, 50.0)
    with pytest.raises(ClampedError, match="refused retreating"):
        lock.retreat()
    lock.release(part_width_mm=30.0)
    lock.retreat()
    assert arm.moves == [POSE, "retreat"]


def test_a_release_that_leaves_the_jaws_shut_or_narrow():
    lock = Interlock(_Arm(), _Gripper(after_release="HOLDING"))
    lock.recover()
    lock.grip(30.0, 30.0, 50.0)
    with pytest.raises(ClampedError, match="after RELEASE the gripper reads HOLDING") as err:
        lock.release(30.0)
    assert "nothing will move" in str(err.value) and not lock.open
    narrow = _Gripper(width=31.0)  # open, but RELEASE backed off too little: opened to the campaign's opening
    lock = Interlock(_Arm(), narrow, opening_mm=90.0)
    lock.recover()
    lock.grip(30.0, 35.0, 50.0)
    lock.release(35.0)
    assert lock.open and narrow.width == 90.0


def _pull(f_z):
    f_des = 2.0 + np.floor(np.arange(f_z.size) / 100.0)  # 1 N every 100 samples
    return f_des, f_z


def test_force_signal_check():
    rng = np.random.default_rng(0)
    f_des, f_z = _pull(np.minimum(2.0 + np.floor(np.arange(1500) / 100.0), 12.0) + rng.normal(0, 1.3, 1500))
    check_force_signal(f_des, f_z)  # a live, noisy signal that slips at 12 N passes
    with pytest.raises(
        ForceSignalFault,
        match=r"dead \(it reads 0 N\): 1500 samples unchanged while F_des went 2.0 -> 16.0 N",
    ):
        check_force_signal(*_pull(np.zeros(1500)))
    saturated = np.minimum(2.0 + np.arange(1500) / 100.0, 9.5)
    with pytest.raises(ForceSignalFault, match="saturated at 9.50 N"):
        check_force_signal(*_pull(saturated))
    with pytest.raises(ForceSignalFault, match="flat: F_z spans 0.40 N while F_des rose by 14.0 N"):
        check_force_signal(*_pull(0.2 * np.sin(np.arange(1500.0))))


class _Rig:
    """Just what the runner's safe-state steps touch."""

    def __init__(self, arm, gripper):
        self.arm, self.gripper = arm, gripper


class _StuckArm(_Arm):
    def __init__(self, stop_fails=False, retreat_fails=False, safety="normal"):
        super().__init__()
        self.stop_fails, self.retreat_fails, self._safety = stop_fails, retreat_fails, safety

    def stop_force_mode(self):
        if self.stop_fails:
            raise DeviceError("forceModeStop refused")

    def safety(self):
        return SafetyState(self._safety)

    def retreat(self):
        if self.retreat_fails:
            raise DeviceError("moveL did not complete")
        super().retreat()


class _CountingGripper(_Gripper):
    def __init__(self):
        super().__init__()
        self.released = 0

    def release(self):
        self.released += 1
        super().release()


def _holding(arm):
    gripper = _CountingGripper()
    lock = Interlock(arm, gripper)
    lock.recover()
    lock.grip(30.0, None, 50.0)
    return _Rig(arm, gripper), lock


def test_force_mode_not_confirmed_off_keeps_the_jaws_shut_and_the_arm_still():
    rig, lock = _holding(_StuckArm(stop_fails=True))
    with pytest.raises(
        ClampedError, match="force mode could not be confirmed off .* so the jaws were not opened"
    ):
        _make_safe(rig, lock, None)
    assert rig.gripper.released == 0 and rig.arm.moves == [] and not lock.open


def test_a_retreat_that_fails_stops_the_campaign_with_the_jaws_open():
    rig, lock = _holding(_StuckArm(retreat_fails=True))
    halted = _make_safe(rig, lock, None)
    assert halted.startswith("the arm could not retreat (moveL did not complete); the gripper is open")
    assert rig.gripper.released == 1


def test_a_stopped_arm_is_not_moved_but_the_jaws_open():
    rig, lock = _holding(_StuckArm(safety="protective_stop"))
    assert "the arm is in protective_stop; the gripper is open" in _make_safe(rig, lock, None)
    assert rig.gripper.released == 1 and rig.arm.moves == []


def test_an_interrupt_opens_the_jaws_and_moves_nothing():
    rig, lock = _holding(_StuckArm())
    _leave_still(rig, lock, None)
    assert rig.gripper.released == 1 and rig.arm.moves == []


def test_nothing_moves_at_start_up_while_the_arm_is_stopped():
    arm = _StuckArm(safety="protective_stop")
    gripper = _CountingGripper()
    with pytest.raises(_Stop, match="the arm is in protective_stop before the first trial: nothing moved"):
        _start(_Rig(arm, gripper), Interlock(arm, gripper))
    assert gripper.now == "IDLE" and arm.moves == []
