"""GelSight R1.5 capture from an MJPEG stream on 127.0.0.1."""

import numpy as np
import pytest

from gripforce.rig.base import DeviceError, NotConnectedError, TactileSensor
from gripforce.rig.config_tactile import SensorCalibration
from gripforce.rig.tactile import GelSightR15
from tests.fakes.mjpeg import FakeMJPEG


@pytest.fixture
def stream():
    s = FakeMJPEG()
    yield s
    s.close()


def test_frames_arrive_in_order_rgb_and_timestamped(stream):
    with GelSightR15(stream.url, SensorCalibration(flip="none"), warmup_frames=3) as cam:
        assert isinstance(cam, TactileSensor)
        frames = [cam.read() for _ in range(4)]
    for f in frames:
        assert f.image.shape == (480, 640, 3) and f.image.dtype == np.uint8
    left_half = frames[0].image[240, 100]
    assert left_half[0] > left_half[2]  # RGB: the red-ish half is red first
    marks = [int(f.image[32, 32, 2]) for f in frames]  # the frame counter, in blue
    assert marks[0] >= 3 - 2 and marks == sorted(marks)  # warm-up frames dropped, order kept (JPEG: +-2)
    assert all(b.timestamp > a.timestamp for a, b in zip(frames, frames[1:]))


def test_crop_unwarp_and_flip(stream):
    cal = SensorCalibration(
        crop=(0, 0, 640, 480),
        flip="horizontal",
        output_size=(320, 240),
        corners=[(0, 0), (639, 0), (639, 479), (0, 479)],
    )
    with GelSightR15(stream.url, cal, warmup_frames=1) as cam:
        img = cam.read().image
    assert img.shape == (240, 320, 3)
    assert img[120, 300].sum() > img[120, 20].sum()  # the mirror removed: the bright half is now on the right


def test_reopens_after_the_stream_drops():
    s = FakeMJPEG(drop_after=8)
    try:
        with GelSightR15(s.url, warmup_frames=2, timeout_s=1.0) as cam:
            for _ in range(12):
                cam.read()
        assert s.connections >= 2
    finally:
        s.close()


def test_unreachable_source_and_not_connected():
    with pytest.raises(DeviceError, match="cannot open the video source|no frame within"):
        GelSightR15("http://127.0.0.1:9/none.mjpg", timeout_s=0.5).connect()
    with pytest.raises(NotConnectedError):
        GelSightR15("0").read()
    with pytest.raises(DeviceError, match="crop .* exceeds"):
        GelSightR15("0", SensorCalibration(crop=(600, 0, 100, 100))).rectify(
            np.zeros((480, 640, 3), np.uint8)
        )
