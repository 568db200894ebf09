"""GelSight R1.5 capture with OpenCV: from a device index, a /dev/v4l/by-id path or an MJPEG
URL (the R1.5 streams over Ethernet).

Each frame is converted to RGB, cropped to the gel, unwarped (a perspective transform from
the gel's four corners in the raw frame), flipped to remove the mirror, and resized to the
output size (640 x 480 for the R1.5). Warm-up frames are dropped after opening; a failed read
reopens the source a bounded number of times; every frame is timestamped when it arrives.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from gripforce.rig.base import Device, DeviceError, DeviceTimeout, Frame, NotConnectedError
from gripforce.rig.config_tactile import SensorCalibration

__all__ = ["GelSightR15"]


_FLIP = {"horizontal": 1, "vertical": 0, "both": -1}


class GelSightR15(Device):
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

    def read(self) -> Frame:
        """The next frame, RGB uint8 at the output size, with its arrival time (monotonic s)."""
        raw, stamp = self._next()
        return Frame(self.rectify(raw), stamp)

    def read_raw(self) -> Frame:
        """The next frame as the camera delivers it (RGB, not cropped, unwarped or flipped)."""
        raw, stamp = self._next()
        return Frame(cv2.cvtColor(raw, cv2.COLOR_BGR2RGB), stamp)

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
