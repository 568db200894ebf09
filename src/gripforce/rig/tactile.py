"""Tactile sensor drivers: the GelSight R1.5 and the GelSight Mini with OpenCV, the DIGIT
through ``digit-interface`` (docs/sensors.md).

The R1.5 streams from a device index, a /dev/v4l/by-id path or an MJPEG URL (it streams over
Ethernet).

Each frame is converted to RGB, cropped to the gel, unwarped (a perspective transform from
the gel's four corners in the raw frame), flipped to remove the mirror, and resized to the
output size (640 x 480 for the R1.5). Warm-up frames are dropped after opening; a failed read
reopens the source a bounded number of times; every frame is timestamped when it arrives.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from gripforce.errors import MissingPackageError
from gripforce.rig.base import Device, DeviceError, DeviceTimeout, Frame, NotConnectedError
from gripforce.rig.config_tactile import SensorCalibration

__all__ = ["GelSightR15", "GelSightMini", "Digit", "find_camera", "open_sensor"]


_FLIP = {"horizontal": 1, "vertical": 0, "both": -1}


class _Camera(Device):
    """A camera-based sensor: ``read`` delivers the next frame through ``rectify``, ``read_raw``
    as the device sends it; both RGB, with the frame's arrival time (monotonic s)."""

    def _next(self) -> tuple[np.ndarray, float]:
        """The next raw BGR frame and its arrival time."""
        raise NotImplementedError

    def rectify(self, raw_bgr: np.ndarray) -> np.ndarray:
        """One raw BGR frame as the sensor delivers it: RGB at its output size."""
        raise NotImplementedError

    def read(self) -> Frame:
        """The next frame, RGB uint8 at the output size, with its arrival time."""
        raw, stamp = self._next()
        return Frame(self.rectify(raw), stamp)

    def read_raw(self) -> Frame:
        """The next frame as the device delivers it (RGB; not cropped, resized or flipped)."""
        raw, stamp = self._next()
        return Frame(cv2.cvtColor(raw, cv2.COLOR_BGR2RGB), stamp)


class GelSightR15(_Camera):
    """One R1.5 (a TactileSensor); a context manager."""

    def __init__(
        self,
        source: str,
        calibration: SensorCalibration | None = None,
        warmup_frames: int = 5,
        timeout_s: float = 2.0,
        reopen_attempts: int = 3,
    ) -> None:
        self.source, self.calibration = source, calibration or SensorCalibration()
        self.warmup_frames, self.timeout_s, self.reopen_attempts = warmup_frames, timeout_s, reopen_attempts
        self._cap: cv2.VideoCapture | None = None
        self._warp: np.ndarray | None = None

    def _open(self) -> cv2.VideoCapture:
        src: int | str = int(self.source) if self.source.isdigit() else self.source
        ms = int(self.timeout_s * 1000)
        params = [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, ms, cv2.CAP_PROP_READ_TIMEOUT_MSEC, ms]
        cap = cv2.VideoCapture(src, cv2.CAP_ANY, params)
        if not cap.isOpened():
            cap.release()
            raise DeviceError(f"GelSight {self.source}: cannot open the video source")
        for _ in range(self.warmup_frames):  # exposure and white balance settle in the first frames
            if not cap.read()[0]:
                cap.release()
                raise DeviceTimeout(
                    f"GelSight {self.source}: no frame within {self.timeout_s:g} s after opening"
                )
        return cap

    def connect(self) -> None:
        self._cap = self._open()

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None

    def _next(self) -> tuple[np.ndarray, float]:
        if self._cap is None:
            raise NotConnectedError(f"GelSight {self.source}: not connected")
        for attempt in range(self.reopen_attempts + 1):
            ok, raw = self._cap.read()
            stamp = time.monotonic()
            if ok and raw is not None:
                return raw, stamp
            if attempt < self.reopen_attempts:  # the stream dropped: open it again
                self._cap.release()
                try:
                    self._cap = self._open()
                except DeviceError:
                    continue
        raise DeviceError(f"GelSight {self.source}: no frame after {self.reopen_attempts} reopen attempts")

    def rectify(self, raw_bgr: np.ndarray) -> np.ndarray:
        """Crop, unwarp, flip and resize one raw BGR frame into the delivered RGB image."""
        cal = self.calibration
        img = raw_bgr
        if cal.crop is not None:
            x, y, w, h = cal.crop
            if x + w > img.shape[1] or y + h > img.shape[0]:
                raise DeviceError(
                    f"GelSight {self.source}: crop {cal.crop} exceeds the {img.shape[1]}x{img.shape[0]} frame"
                )
            img = img[y : y + h, x : x + w]
        out_w, out_h = cal.output_size
        if cal.corners is not None:
            if self._warp is None:
                dst = np.float32([[0, 0], [out_w - 1, 0], [out_w - 1, out_h - 1], [0, out_h - 1]])
                self._warp = cv2.getPerspectiveTransform(np.float32(cal.corners), dst)
            img = cv2.warpPerspective(img, self._warp, (out_w, out_h), flags=cv2.INTER_LINEAR)
        elif (img.shape[1], img.shape[0]) != (out_w, out_h):
            img = cv2.resize(img, (out_w, out_h), interpolation=cv2.INTER_AREA)
        if cal.flip != "none":
            img = cv2.flip(img, _FLIP[cal.flip])
        return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


class _Grabber:
    """Reads a blocking frame source in a thread of its own, one frame ahead of its reader, so
    that a read waits for a frame with a timeout even where the source's own read has none (a
    stalled USB camera can block OpenCV's read for good). The source is released in that thread
    once it stops (releasing it under a read in progress crashes OpenCV)."""

    def __init__(self, read: Callable[[], np.ndarray | None], release: Callable[[], None], name: str) -> None:
        self._read, self._release, self._name = read, release, name
        self._cond = threading.Condition()
        self._slot: tuple[np.ndarray, float] | None = None
        self._error: str | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"grab {name}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                with self._cond:  # one frame ahead: wait until the reader took the last one
                    self._cond.wait_for(lambda: self._slot is None or self._stop.is_set(), 0.5)
                    if self._slot is not None:
                        continue
                try:
                    frame = self._read()
                except Exception as exc:  # the driver library's own exceptions: reported to the reader
                    frame, error = None, f"{type(exc).__name__}: {exc}"
                else:
                    error = None if frame is not None else "the stream ended"
                with self._cond:
                    if error is not None:
                        self._error = error
                        self._cond.notify_all()
                        return
                    assert frame is not None
                    self._slot = (frame, time.monotonic())
                    self._cond.notify_all()
        finally:
            self._release()

    def next(self, timeout_s: float, max_age_s: float) -> tuple[np.ndarray, float]:
        """The next frame and its arrival time; one that waited longer than ``max_age_s`` is
        stale and dropped for the one after it."""
        deadline = time.monotonic() + timeout_s
        while True:
            with self._cond:
                left = deadline - time.monotonic()
                if not self._cond.wait_for(
                    lambda: self._slot is not None or self._error is not None, max(left, 0)
                ):
                    raise DeviceTimeout(
                        f"{self._name}: no new frame within {timeout_s:g} s (the stream stalled)"
                    )
                if self._slot is None:
                    raise DeviceError(f"{self._name}: {self._error}")
                frame, stamp = self._slot
                self._slot = None
                self._cond.notify_all()
            if time.monotonic() - stamp <= max_age_s:
                return frame, stamp

    def stop(self, timeout_s: float) -> None:
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        self._thread.join(timeout_s)  # a read blocked in the source ends by its own timeout, then releases


def find_camera(
    name: str, by_id: Path = Path("/dev/v4l/by-id"), sysfs: Path = Path("/sys/class/video4linux")
) -> str:
    """The video device whose udev id or name contains ``name`` (a camera's name or serial;
    case and spaces as udev writes them are ignored): its /dev/v4l/by-id path, or /dev/videoN.

    Raises:
        DeviceError: no camera matches, or several do.
    """
    key = name.lower().replace(" ", "_")
    found = (
        sorted(str(p) for p in by_id.glob("*video-index0") if key in p.name.lower()) if by_id.is_dir() else []
    )
    if not found and sysfs.is_dir():
        for node in sorted(sysfs.iterdir()):
            label = (node / "name").read_text().strip() if (node / "name").is_file() else ""
            if key in label.lower().replace(" ", "_"):
                found.append(f"/dev/{node.name}")
    if len(found) == 1:
        return found[0]
    if not found:
        raise DeviceError(
            f"camera '{name}': no video device of that name or serial (looked in {by_id} and {sysfs}); "
            "is it plugged in? 'v4l2-ctl --list-devices' lists the cameras"
        )
    raise DeviceError(
        f"camera '{name}': {len(found)} video devices match ({', '.join(found)}); name its serial"
    )


def _is_device_path(source: str) -> bool:
    return source.isdigit() or source.startswith(("/", ".", "http://", "https://", "rtsp://", "file:"))


class _ThreadedSensor(_Camera):
    """A sensor read through a :class:`_Grabber`: warm-up frames dropped after opening, a bounded
    wait for every frame, the frame's size checked, the source released on every exit."""

    name: str
    timeout_s: float
    warmup_frames: int
    max_age_s: float = 0.5
    _grabber: _Grabber | None = None

    def _start(self, read: Callable[[], np.ndarray | None], release: Callable[[], None]) -> None:
        self._grabber = _Grabber(read, release, self.name)
        try:
            for _ in range(self.warmup_frames):  # exposure and white balance settle in the first frames
                self._next()
        except DeviceError:
            self.close()
            raise

    def close(self) -> None:
        if self._grabber is not None:  # the grabber's thread releases the source
            self._grabber.stop(self.timeout_s)
            self._grabber = None

    def _grab(self, size: tuple[int, int], fix: str) -> tuple[np.ndarray, float]:
        """The next frame (BGR) and its arrival time; it must be ``size`` (w, h), else an error
        that says how to ``fix`` it."""
        if self._grabber is None:
            raise NotConnectedError(f"{self.name}: not connected")
        raw, stamp = self._grabber.next(self.timeout_s, self.max_age_s)
        if (raw.shape[1], raw.shape[0]) != size:
            raise DeviceError(
                f"{self.name}: delivers {raw.shape[1]}x{raw.shape[0]} frames, expected {size[0]}x{size[1]} "
                f"({fix})"
            )
        return raw, stamp


class GelSightMini(_ThreadedSensor):
    """One GelSight Mini, the USB camera it is (a TactileSensor; a context manager).

    ``source``: a device index, a path (/dev/v4l/by-id/..., /dev/videoN, a recorded video
    file), a stream URL, or the camera's name or serial as udev reports it (``GelSight Mini
    R0B 2BG8-8F6N``). Each frame must arrive at ``raw_size`` (the Mini's 3280 x 2464 unless the
    camera is set otherwise); it gets the maker's crop and resize (or the unit calibration's
    crop and unwarp where one is given), to ``calibration.output_size``. Warm-up frames are
    dropped after opening; a read waits at most ``timeout_s`` for a new frame; a frame that
    waited longer than ``max_age_s`` is stale and dropped; a stream that delivers the same
    frame ``stale_frames`` times running is frozen, an error.
    """

    def __init__(
        self,
        source: str,
        calibration: SensorCalibration | None = None,
        raw_size: tuple[int, int] | None = None,
        warmup_frames: int = 10,
        timeout_s: float = 2.0,
        stale_frames: int = 25,
        max_age_s: float = 0.5,
    ) -> None:
        from gripforce.sensors import SENSORS

        self.spec = SENSORS["gelsight_mini"]
        self.source = source
        self.calibration = calibration or SensorCalibration(output_size=self.spec.output_size, flip="none")
        self.raw_size = tuple(raw_size or self.spec.native_size)
        self.warmup_frames, self.timeout_s, self.stale_frames = warmup_frames, timeout_s, stale_frames
        self.max_age_s = max_age_s
        self.name = f"GelSight Mini {source}"
        self._last: np.ndarray | None = None
        self._repeats = 0
        self._unit = (
            GelSightR15(source, self.calibration)
            if (self.calibration.crop or self.calibration.corners)
            else None
        )

    def connect(self) -> None:
        device = self.source if _is_device_path(self.source) else find_camera(self.source)
        src: int | str = int(device) if device.isdigit() else device
        ms = int(self.timeout_s * 1000)
        # OpenCV's own read timeout is the backstop that frees a blocked read after ours has fired:
        # a stall is reported as a DeviceTimeout by the grabber, not as the end of the stream
        params = [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, ms, cv2.CAP_PROP_READ_TIMEOUT_MSEC, 2 * ms + 1000]
        cap = cv2.VideoCapture(src, cv2.CAP_ANY, params)
        if not cap.isOpened():
            cap.release()
            raise DeviceError(f"{self.name}: cannot open {device} (missing, or busy with another program?)")

        def grab() -> np.ndarray | None:
            ok, frame = cap.read()
            return frame if ok else None

        self._last, self._repeats = None, 0
        self._start(grab, cap.release)

    def _next(self) -> tuple[np.ndarray, float]:
        raw, stamp = self._grab(self.raw_size, "set the camera's resolution, or the sensor unit's raw_size")
        if self._last is not None and np.array_equal(raw, self._last):
            self._repeats += 1
            if self._repeats >= self.stale_frames:
                raise DeviceError(
                    f"{self.name}: the same frame {self._repeats + 1} times running (a frozen stream)"
                )
        else:
            self._repeats = 0
        self._last = raw
        return raw, stamp

    def rectify(self, raw_bgr: np.ndarray) -> np.ndarray:
        """The maker's crop and resize (or the unit's own crop and unwarp) of one BGR frame, RGB."""
        if self._unit is not None:
            return self._unit.rectify(raw_bgr)
        out = self.spec.crop_resize(raw_bgr, tuple(self.calibration.output_size))
        if self.calibration.flip != "none":
            out = cv2.flip(out, _FLIP[self.calibration.flip])
        return cv2.cvtColor(out, cv2.COLOR_BGR2RGB)


class Digit(_ThreadedSensor):
    """One DIGIT through ``digit-interface`` (a TactileSensor; a context manager), by serial.

    The stream is QVGA (320 x 240; 60 or 30 fps) or VGA (640 x 480; 30 or 15 fps); the library
    delivers it upright (240 x 320 at QVGA), which is resized to ``output_size`` where that
    differs. ``digit_class`` stands in for ``digit_interface.Digit`` (the tests' fake).
    """

    def __init__(
        self,
        serial: str,
        stream: str = "QVGA",
        fps: int | None = None,
        output_size: tuple[int, int] | None = None,
        timeout_s: float = 2.0,
        warmup_frames: int = 5,
        digit_class: Any = None,
    ) -> None:
        self.serial, self.stream, self.fps = serial, stream, fps
        self.timeout_s, self.warmup_frames = timeout_s, warmup_frames
        self.name = f"DIGIT {serial}"
        self._digit_class = digit_class
        res = _DIGIT_STREAMS[stream]["resolution"]
        self.upright_size = (res[1], res[0])
        self.output_size = tuple(output_size or self.upright_size)

    def _library(self) -> Any:
        if self._digit_class is not None:
            return self._digit_class
        try:
            from digit_interface import Digit as DigitInterface
        except ImportError:
            raise MissingPackageError(
                f"{self.name}: the DIGIT driver needs digit-interface: pip install 'gripforce[digit]'"
            ) from None
        return DigitInterface

    def connect(self) -> None:
        cls = self._library()
        if self.stream not in cls.STREAMS:
            raise DeviceError(
                f"{self.name}: digit-interface has no stream '{self.stream}' (has {', '.join(cls.STREAMS)})"
            )
        rates = list(cls.STREAMS[self.stream]["fps"].values())
        fps = self.fps if self.fps is not None else max(rates)
        if fps not in rates:
            raise DeviceError(
                f"{self.name}: the {self.stream} stream runs at {' or '.join(map(str, rates))} fps, not {fps}"
            )
        try:
            dev = cls(self.serial)  # finds the device by serial (udev)
        except Exception as exc:  # digit-interface raises bare Exceptions: missing, busy
            raise DeviceError(f"{self.name}: {exc}") from None
        try:
            dev.connect()
            dev.set_resolution(cls.STREAMS[self.stream])
            dev.set_fps(fps)
        except Exception as exc:
            with contextlib.suppress(Exception):  # release what was opened; the first error is the one
                dev.disconnect()
            raise DeviceError(f"{self.name}: {exc}") from None
        self._start(dev.get_frame, dev.disconnect)

    def _next(self) -> tuple[np.ndarray, float]:
        return self._grab(self.upright_size, f"its {self.stream} stream")

    def rectify(self, raw_bgr: np.ndarray) -> np.ndarray:
        """One upright BGR frame resized to ``output_size`` where that differs, RGB."""
        if (raw_bgr.shape[1], raw_bgr.shape[0]) != self.output_size:
            raw_bgr = cv2.resize(raw_bgr, self.output_size, interpolation=cv2.INTER_AREA)
        return cv2.cvtColor(raw_bgr, cv2.COLOR_BGR2RGB)


_DIGIT_STREAMS = {"QVGA": {"resolution": (320, 240)}, "VGA": {"resolution": (640, 480)}}
"""digit-interface's streams (w, h) as the camera sends them, before it turns them upright."""


def open_sensor(name: str, unit: Any) -> Device:
    """The driver of sensor model ``name`` for one jaw's unit (a campaign's ``SensorSource``:
    ``source``, ``calibration``, ``stream``, ``fps``, ``raw_size``)."""
    if name == "gelsight_r15":
        return GelSightR15(unit.source, unit.calibration)
    if name == "gelsight_mini":
        return GelSightMini(unit.source, unit.calibration, raw_size=unit.raw_size)
    if name == "digit":
        return Digit(unit.source, unit.stream, unit.fps, tuple(unit.calibration.output_size))
    raise DeviceError(f"sensor '{name}': no driver")
