"""The GelSight Mini (a USB camera: here a recorded video file and an MJPEG stream on
127.0.0.1) and the DIGIT (digit-interface's Digit class, faked at the library's boundary)."""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from gripforce.rig.base import DeviceError, DeviceTimeout, TactileSensor
from gripforce.rig.config_tactile import SensorCalibration
from gripforce.rig.tactile import Digit, GelSightMini, find_camera, open_sensor
from gripforce.sensors import SENSORS
from tests.fakes.mjpeg import FakeMJPEG, frame

RAW = (280, 210)  # a Mini set to a small 4:3 mode, so the recording stays small


@pytest.fixture
def recording(tmp_path: Path) -> Path:
    """A recorded Mini stream: 40 frames, the counter in the top-left block."""
    path = tmp_path / "mini.avi"
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, RAW)
    assert out.isOpened()
    for k in range(40):
        out.write(frame(k * 5, RAW))
    out.release()
    return path


@pytest.mark.parametrize("name", ["gelsight_r15", "gelsight_mini", "digit"])
def test_each_sensors_crop_and_resize_of_a_native_frame(name):
    spec = SENSORS[name]
    w, h = spec.native_size
    raw = np.zeros((h, w, 3), np.uint8)
    bx, by = int(w * spec.crop_fraction), int(h * spec.crop_fraction)
    raw[by : h - by, bx : w - bx] = 200  # the gel: what the crop keeps
    out = spec.crop_resize(raw, spec.output_size)
    assert (out.shape[1], out.shape[0]) == spec.output_size
    # the crop removed the whole border (the dark frame around the gel)
    assert out.min() == 200 if w * spec.output_size[1] == h * spec.output_size[0] else out.mean() > 100
    assert spec.mm_per_px(spec.output_size[0]) * spec.output_size[0] == pytest.approx(spec.fov_mm[0])


def test_the_makers_mini_crop_cuts_a_seventh_of_every_border():
    spec = SENSORS["gelsight_mini"]
    raw = np.zeros((2464, 3280, 3), np.uint8)
    raw[:, : 3280 // 7] = 255  # the left seventh: cut away
    out = spec.crop_resize(raw)
    assert out.shape == (240, 320, 3)
    assert out[:, :2].max() < 60  # (the area-averaged edge of the cut)
    assert spec.fov_mm == pytest.approx((20.288, 15.216))


def test_mini_frames_arrive_from_a_recording(recording):
    cal = SensorCalibration(output_size=(64, 48), flip="none")
    with GelSightMini(str(recording), cal, raw_size=RAW, warmup_frames=3) as cam:
        assert isinstance(cam, TactileSensor)
        frames = [cam.read() for _ in range(4)]
    for f in frames:
        assert f.image.shape == (48, 64, 3) and f.image.dtype == np.uint8
    assert frames[0].image[24, 5, 0] > frames[0].image[24, 5, 2]  # RGB: the red-ish half is red first
    assert all(b.timestamp >= a.timestamp for a, b in zip(frames, frames[1:]))


def test_a_mini_of_the_wrong_size_names_itself(recording):
    with pytest.raises(
        DeviceError, match=r"GelSight Mini .*mini.avi: delivers 280x210 frames, expected 3280x2464"
    ):
        GelSightMini(str(recording), warmup_frames=1).connect()


def test_a_recording_that_ends_is_an_error_not_a_hang(recording):
    cam = GelSightMini(str(recording), raw_size=RAW, warmup_frames=0, timeout_s=2.0)
    with cam, pytest.raises(DeviceError, match="the stream ended"):
        for _ in range(60):
            cam.read()


def test_a_stalled_mini_stream_is_an_error_within_its_timeout():
    s = FakeMJPEG(size=RAW, stall_after=6)
    try:
        with GelSightMini(s.url, raw_size=RAW, warmup_frames=2, timeout_s=0.8) as cam:
            start = time.monotonic()
            with pytest.raises(DeviceTimeout, match=r"no new frame within 0.8 s \(the stream stalled\)"):
                for _ in range(20):
                    cam.read()
            assert time.monotonic() - start < 0.8 * 20 + 1
    finally:
        s.close()


def test_a_frozen_mini_stream_is_an_error(tmp_path):
    path = tmp_path / "frozen.avi"
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, RAW)
    for _ in range(12):
        out.write(frame(7, RAW))
    out.release()
    cam = GelSightMini(str(path), raw_size=RAW, warmup_frames=0, stale_frames=5)
    with cam, pytest.raises(DeviceError, match="the same frame 6 times running"):
        for _ in range(12):
            cam.read()


def test_a_missing_mini_names_itself(tmp_path):
    by_id = tmp_path / "by-id"
    by_id.mkdir()
    (by_id / "usb-GelSight_Inc._GelSight_Mini_R0B_2BG8-8F6N-video-index0").touch()
    (by_id / "usb-GelSight_Inc._GelSight_Mini_R0B_2BKR-XY12-video-index0").touch()
    assert find_camera("2BG8-8F6N", by_id, tmp_path / "none").endswith("2BG8-8F6N-video-index0")
    with pytest.raises(DeviceError, match=r"camera 'GelSight Mini': 2 video devices match"):
        find_camera("GelSight Mini", by_id, tmp_path / "none")
    with pytest.raises(DeviceError, match=r"camera 'R0B 9999': no video device of that name or serial"):
        find_camera("R0B 9999", by_id, tmp_path / "none")
    with pytest.raises(DeviceError, match=r"GelSight Mini /nonexistent/video9: cannot open"):
        GelSightMini("/nonexistent/video9", timeout_s=0.5).connect()


class FakeDigit:
    """digit-interface's Digit at its boundary: found by serial, QVGA/VGA streams, upright
    BGR frames of the chosen stream (its counter in the top-left block)."""

    STREAMS = {
        "VGA": {"resolution": {"width": 640, "height": 480}, "fps": {"30fps": 30, "15fps": 15}},
        "QVGA": {"resolution": {"width": 320, "height": 240}, "fps": {"60fps": 60, "30fps": 30}},
    }
    present = {"D20576"}
    opened: list[FakeDigit] = []

    def __init__(self, serial: str) -> None:
        if serial not in self.present:
            raise Exception(f"Cannot find DIGIT with serial {serial}")
        self.serial, self.resolution, self.fps, self.k, self.closed = serial, None, 0, 0, False
        self.stall = False
        FakeDigit.opened.append(self)

    def connect(self) -> None:
        self.resolution = self.STREAMS["QVGA"]["resolution"]

    def set_resolution(self, stream: dict) -> None:
        self.resolution = stream["resolution"]

    def set_fps(self, fps: int) -> None:
        self.fps = fps

    def get_frame(self) -> np.ndarray:
        while self.stall and not self.closed:
            time.sleep(0.01)
        time.sleep(0.002)
        self.k += 1
        w, h = self.resolution["width"], self.resolution["height"]
        img = np.full((w, h, 3), (30, 60, 120), np.uint8)  # upright: w rows, h columns
        img[:20, :20] = (self.k % 256, 0, 0)
        return img

    def disconnect(self) -> None:
        self.closed = True


def test_digit_streams_by_serial_at_its_resolution_and_rate():
    with Digit("D20576", "VGA", 15, digit_class=FakeDigit) as cam:
        assert isinstance(cam, TactileSensor)
        f = cam.read()
        dev = FakeDigit.opened[-1]
    assert f.image.shape == (640, 480, 3)  # upright VGA: 480 wide, 640 high
    assert f.image[300, 300, 2] == 30 and f.image[300, 300, 0] == 120  # BGR turned RGB
    assert dev.fps == 15 and dev.closed
    with Digit("D20576", output_size=(120, 160), digit_class=FakeDigit) as cam:
        assert cam.read().image.shape == (160, 120, 3)
        assert FakeDigit.opened[-1].fps == 60  # QVGA's fastest


def test_digit_errors_name_the_device():
    with pytest.raises(DeviceError, match="DIGIT D99999: Cannot find DIGIT with serial D99999"):
        Digit("D99999", digit_class=FakeDigit).connect()
    with pytest.raises(DeviceError, match="DIGIT D20576: the QVGA stream runs at 60 or 30 fps, not 15"):
        Digit("D20576", "QVGA", 15, digit_class=FakeDigit).connect()
    cam = Digit("D20576", timeout_s=0.3, digit_class=FakeDigit)
    with cam:
        FakeDigit.opened[-1].stall = True
        with pytest.raises(DeviceTimeout, match=r"DIGIT D20576: no new frame within 0.3 s"):
            cam.read()


def test_the_campaigns_sensor_picks_the_driver():
    class Unit:
        source, calibration, stream, fps, raw_size = (
            "D20576",
            SensorCalibration(output_size=(240, 320)),
            "QVGA",
            None,
            None,
        )

    assert isinstance(open_sensor("digit", Unit()), Digit)
    assert isinstance(open_sensor("gelsight_mini", Unit()), GelSightMini)
