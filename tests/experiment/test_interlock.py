"""The motion interlock and the force-signal check, without devices."""

import numpy as np
import pytest

from gripforce.experiment.interlock import ClampedError, Interlock
from gripforce.experiment.pull import ForceSignalFault, check_force_signal
from gripforce.rig.base import GripperState, GripPoseCommand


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
    with pytest.raises(ClampedError, match="refused moving to gear/face: the gripper has not been confirmed open"):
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
    with pytest.raises(ForceSignalFault, match=r"dead \(it reads 0 N\): 1500 samples unchanged while F_des went 2.0 -> 16.0 N"):
        check_force_signal(*_pull(np.zeros(1500)))
    saturated = np.minimum(2.0 + np.arange(1500) / 100.0, 9.5)
    with pytest.raises(ForceSignalFault, match="saturated at 9.50 N"):
        check_force_signal(*_pull(saturated))
    with pytest.raises(ForceSignalFault, match="flat: F_z spans 0.40 N while F_des rose by 14.0 N"):
        check_force_signal(*_pull(0.2 * np.sin(np.arange(1500.0))))
