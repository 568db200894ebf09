"""Hardware-in-the-loop checks: they run only with `-m hardware` and the devices' addresses in
the environment, and skip otherwise. By default they only read (no motion, no force):

    GRIPFORCE_UR5E_HOST=192.168.1.10 GRIPFORCE_WSG50_HOST=192.168.1.20 \\
    GRIPFORCE_GELSIGHT_LEFT=http://192.168.1.31:8080/?action=stream \\
    GRIPFORCE_GELSIGHT_RIGHT=http://192.168.1.32:8080/?action=stream \\
    .venv/bin/python -m pytest -m hardware tests/rig/test_hardware.py

GRIPFORCE_HIL_MOTION=1 also lets the gripper home and open (nothing between the jaws!) and the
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
