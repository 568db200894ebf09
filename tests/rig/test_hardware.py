"""Hardware-in-the-loop checks: they run only with `-m hardware` and the devices' addresses in
the environment, and skip otherwise. By default they only read (no motion, no force):

    GRIPFORCE_UR5E_HOST=192.168.1.10 GRIPFORCE_WSG50_HOST=192.168.1.20 \\
    GRIPFORCE_GELSIGHT_LEFT=http://192.168.1.31:8080/?action=stream \\
    GRIPFORCE_GELSIGHT_RIGHT=http://192.168.1.32:8080/?action=stream \\
    .venv/bin/python -m pytest -m hardware tests/rig/test_hardware.py

A Robotiq is named by GRIPFORCE_ROBOTIQ_URCAP_HOST (the UR controller, with the URCap) or
GRIPFORCE_ROBOTIQ_SERIAL (/dev/ttyUSB0). GRIPFORCE_HIL_MOTION=1 also lets the gripper home and
open (nothing between the jaws!; a Robotiq is activated, and closes once on nothing) and the
arm upload its control script, zero the F/T sensor and hold 2 N in force mode for half a
second with the speed limited to 5 mm/s (the gripper open, the arm in free space).
"""

import os

import numpy as np
import pytest

from gripforce.rig.base import ForceModeLimits, SafetyState

pytestmark = pytest.mark.hardware

MOTION = os.environ.get("GRIPFORCE_HIL_MOTION") == "1"


def _env(name: str) -> str:
    value = os.environ.get(name)
    if not value:
        pytest.skip(f"{name} not set: no such device to test")
    return value


def test_ur5e_answers_and_is_in_normal_mode():
    from gripforce.rig.arm import probe_arm
    from gripforce.rig.config_arm import UR5eConfig

    report = probe_arm(UR5eConfig(host=_env("GRIPFORCE_UR5E_HOST")))
    assert report.startswith("safety normal, robot mode 7"), report


@pytest.mark.skipif(not MOTION, reason="GRIPFORCE_HIL_MOTION=1 not set")
def test_ur5e_force_mode_holds_and_stops():
    from gripforce.rig.arm import UR5e
    from gripforce.rig.config_arm import UR5eConfig

    with UR5e(UR5eConfig(host=_env("GRIPFORCE_UR5E_HOST"))) as arm:
        arm.zero_ft_sensor()
        t0 = arm.wait_cycle()
        stamps = []
        try:
            while (t := arm.wait_cycle()) - t0 < 0.5:
                arm.force_mode([0, 0, 2.0, 0, 0, 0], ForceModeLimits(speed_mm_s=5.0, deviation_mm=2.0))
                stamps.append(t)
                assert arm.safety() is SafetyState.NORMAL, arm.fault_detail
        finally:
            arm.stop_force_mode()
        assert abs(arm.tcp_z_mm()) < 5.0
        period = np.median(np.diff(stamps))
        assert abs(period - arm.period_s) < 1e-4, f"control period {period * 1000:.2f} ms"


def test_wsg50_reports_its_state():
    from gripforce.rig.gripper import WSG50

    with WSG50(_env("GRIPFORCE_WSG50_HOST"), int(os.environ.get("GRIPFORCE_WSG50_PORT", "1000"))) as g:
        state = g.state()
    assert state.state and 0.0 <= state.width_mm <= 110.0


@pytest.mark.skipif(not MOTION, reason="GRIPFORCE_HIL_MOTION=1 not set")
def test_wsg50_homes_and_releases():
    from gripforce.rig.gripper import WSG50

    with WSG50(_env("GRIPFORCE_WSG50_HOST"), int(os.environ.get("GRIPFORCE_WSG50_PORT", "1000"))) as g:
        g.home()
        g.release()
        assert g.state().width_mm > 50.0


@pytest.mark.parametrize("side", ["LEFT", "RIGHT"])
def test_gelsight_delivers_timestamped_frames(side):
    from gripforce.rig.tactile import GelSightR15

    with GelSightR15(_env(f"GRIPFORCE_GELSIGHT_{side}")) as cam:
        a, b = cam.read(), cam.read()
    assert a.image.shape == (480, 640, 3) and a.image.dtype == np.uint8
    assert b.timestamp > a.timestamp and a.image.std() > 1.0  # a live image, not a blank one


def _robotiq():
    """The Robotiq named by GRIPFORCE_ROBOTIQ_URCAP_HOST (a UR controller with the URCap) or
    GRIPFORCE_ROBOTIQ_SERIAL (an RS-485 adapter's device)."""
    from gripforce.rig.robotiq import ModbusLink, Robotiq, UrcapLink

    host, serial = os.environ.get("GRIPFORCE_ROBOTIQ_URCAP_HOST"), os.environ.get("GRIPFORCE_ROBOTIQ_SERIAL")
    if not host and not serial:
        pytest.skip("GRIPFORCE_ROBOTIQ_URCAP_HOST or GRIPFORCE_ROBOTIQ_SERIAL not set: no Robotiq to test")
    return Robotiq(UrcapLink(host) if host else ModbusLink(serial_port=serial))


def test_robotiq_answers_with_a_status_that_decodes():
    with _robotiq() as gripper:
        s = gripper.status()
    assert s.gsta in (0, 1, 3) and 0 <= s.gpo <= 255, s


@pytest.mark.skipif(not MOTION, reason="GRIPFORCE_HIL_MOTION=1 not set")
def test_robotiq_activates_opens_and_closes_on_nothing():
    """Nothing between the fingers: it closes to its closed count, reads NO_PART, and opens again."""
    from gripforce.rig.base import DeviceError

    with _robotiq() as gripper:
        gripper.recover()
        assert gripper.state().state == "IDLE"
        with pytest.raises(DeviceError, match="NO_PART"):
            gripper.grip(gripper.force_map.range_n[0], None, 20.0)
        closed = gripper.status().gpo
        gripper.home()
        counts = f"open {gripper.status().gpo}, closed {closed}"
        print(f"position counts: {counts} (the campaign's rig.gripper.open_count and closed_count)")
        assert gripper.state().state == "IDLE"
