"""``gripforce monitor --campaign``: the monitor live on a real rig's two sensors, read through
their driver (two GelSight R1.5 MJPEG streams on 127.0.0.1 that send a recorded slip's frames)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from gripforce.cli import main
from tests.fakes.mjpeg import FakeMJPEG

SLIP = Path(__file__).parents[1] / "data" / "slipset" / "slip_cheese_tube_1"


def _frames(video: Path) -> list[np.ndarray]:
    """The clip's BGR frames at the R1.5's native 640 x 480 (the driver's expected size)."""
    capture, frames = cv2.VideoCapture(str(video)), []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(cv2.resize(frame, (640, 480), interpolation=cv2.INTER_LINEAR))
    capture.release()
    return frames


@pytest.fixture
def rig(tmp_path: Path):
    """A real-rig campaign whose two sensors are the slip clip's jaws, streamed at 25 fps."""
    left = FakeMJPEG(fps=25.0, frames=_frames(SLIP / "camera_0.avi"))
    right = FakeMJPEG(fps=25.0, frames=_frames(SLIP / "camera_2.avi"))
    doc = {
        "name": "live-monitor",
        "rig": {
            "kind": "real",
            # the arm and the gripper are named, never reached: the monitor reads the sensors only
            "arm": {"host": "127.0.0.1", "surfaces": {"gear": {"face": [0.4, -0.1, 0.2, 3.14159, 0.0, 0.0]}}},
            "gripper": {"kind": "wsg50", "host": "127.0.0.1", "port": 1},
            "grip_widths_mm": {"gear": {"face": 30.0}},
            "left_sensor": {"source": left.url},
            "right_sensor": {"source": right.url},
        },
        "parts": [{"name": "gear", "surfaces": ["face"]}],
        "grip": {"forces_n": [20, 40]},
        "profile": {"f0_n": 2.0, "df_n": 1.0, "dt_s": 0.04},
        "limits": {"force_cap_n": 30.0, "abort_force_n": 40.0, "dz_mm": 2.0, "speed_limit_mm_s": 20},
    }
    path = tmp_path / "real.yaml"
    path.write_text(yaml.safe_dump(doc))
    try:
        yield path
    finally:
        left.close()
        right.close()


def _states(capsys, *argv: str) -> list[dict]:
    code = main(["monitor", *argv, "--json"])
    out = capsys.readouterr()
    assert code == 0, out.err
    return [json.loads(line) for line in out.out.strip().splitlines()]


def test_the_monitor_watches_a_real_rigs_sensors_and_raises_slip(rig, capsys):
    frames = _states(capsys, "--campaign", str(rig), "--duration-s", "2.5")
    states = [f["state"] for f in frames]
    assert 30 <= len(frames) <= 75  # 25 fps for 2.5 s, each read bounded by the driver's timeout
    assert states[0] == "waiting" and "stick" in states and states[-1] == "slip"
    first = states.index("slip")
    assert all(s == "slip" for s in states[first:])
    assert min(j["stick_ratio"] for j in frames[first]["jaws"]) < 0.5
    # the times are the sensors' capture times (25 fps here), not frame counts at the R1.5's 30
    steps = np.diff([f["time_s"] for f in frames])
    assert frames[0]["time_s"] == 0.0 and 0.036 < np.median(steps) < 0.05


def test_the_live_monitor_arms_and_disarms_at_the_times_given(rig, capsys):
    # on the capture clock: armed at the first pair at or after 0.5 s, disarmed at 0.6 s; SLIP
    # needs its hold (4 frames at the nominal 30 fps), more than the 2 or 3 pairs watched
    argv = ("--campaign", str(rig), "--duration-s", "1.5", "--arm-at", "0.5", "--disarm-at", "0.6")
    frames = _states(capsys, *argv)
    watched = [f for f in frames if 0.5 <= f["time_s"] < 0.6]
    assert len(frames) > 20 and 2 <= len(watched) <= 4
    assert all(f["state"] == "stick" and "jaws" in f for f in watched)
    assert all(f["state"] == "disarmed" for f in frames if not 0.5 <= f["time_s"] < 0.6)
