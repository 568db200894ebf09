"""The arm's frames and its config checks: pure arithmetic, no controller, no ur_rtde."""

import math

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.spatial.transform import Rotation

from gripforce.rig.arm import grip_tcp_pose
from gripforce.rig.config_arm import UR5eConfig
from tests.fakes.real_rig import REFERENCE


def test_grip_pose_moves_in_the_reference_frame_and_turns_about_the_closing_axis():
    p = grip_tcp_pose(REFERENCE, y_mm=2.0, z_mm=3.0, theta_deg=0.0)
    # tool y and z of the reference are base -y and -z: the pad moves +2 mm in y, +3 mm in z
    assert np.allclose(p[:3], [0.40, -0.098, 0.203])
    turned = Rotation.from_rotvec(grip_tcp_pose(REFERENCE, 0, 0, 30.0)[3:])
    ref = Rotation.from_rotvec(REFERENCE[3:])
    assert np.allclose(turned.apply([1, 0, 0]), ref.apply([1, 0, 0]))  # the closing axis stays
    assert math.isclose(
        np.degrees(np.arccos(turned.apply([0, 0, 1]) @ ref.apply([0, 0, 1]))), 30.0, abs_tol=1e-6
    )


def test_reference_poses_are_checked():
    with pytest.raises(ValidationError, match="6 finite numbers"):
        UR5eConfig(host="x", surfaces={"gear": {"face": [0.1, 0.2, 0.3]}})
    with pytest.raises(ValidationError, match="metres, not mm"):
        UR5eConfig(host="x", surfaces={"gear": {"face": [400, -100, 200, 3.14, 0, 0]}})
