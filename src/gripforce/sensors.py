"""The tactile sensors gripforce knows: each one's facts in one place (docs/sensors.md).

A sensor is a named choice, ``gelsight_r15``, ``gelsight_mini`` or ``digit``, made per jaw in a
campaign (``rig.sensor``) and recorded in the dataset and the run. Its :class:`SensorSpec` holds
what the maker's documents and software say about the camera (native frame size and rate), the
gel's field of view, the crop and resize from the camera's frame to the delivered frame, and,
where the project validates one, the simulator's calibration and fitted appearance.

Sources:

- GelSight R1.5: taxim's shipped R1.5 calibration (``calib/gelsight``: 640 x 480 px at
  0.0295 mm/px, the frames of the paper's rig).
- GelSight Mini: the maker's SDK (gelsightinc/gsrobotics ``examples/gsdevice.py``:
  ``resize_crop_mini`` cuts a seventh of the frame from every border and resizes to 320 x 240)
  and the CMU SDK built on it (joehjhuang/gs_sdk ``examples/configs/gsmini.yaml``: raw frame
  3280 x 2464 at 25 fps, 0.0634 mm per pixel at 320 x 240, so 20.3 x 15.2 mm of gel).
- DIGIT: ``digit-interface`` 0.2.1 (``Digit.STREAMS``: VGA 640 x 480 at 30 or 15 fps, QVGA
  320 x 240 at 60 or 30 fps; ``get_frame`` turns the frame upright, so it arrives 240 wide and
  320 high at QVGA) and gs_sdk's ``digit.yaml`` (0.0405 mm per pixel at 320 x 240).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

import numpy as np
from pydantic import Field

from gripforce.config import ConfigModel
from gripforce.errors import ConfigError, GripforceError

__all__ = [
    "SensorName",
    "SENSOR_NAMES",
    "NoiseModel",
    "SensorSpec",
    "SENSORS",
    "sensor_spec",
    "describe_jaws",
    "NoSimulatorError",
    "JawSensors",
    "SensorChoice",
    "jaw_sensors",
]

SensorName = Literal["gelsight_r15", "gelsight_mini", "digit"]
SENSOR_NAMES: tuple[str, ...] = get_args(SensorName)


class NoSimulatorError(GripforceError):
    """A sensor the simulated rig cannot render (no calibration the project validated)."""


@dataclass(frozen=True)
class NoiseModel:
    """A unit's frame-to-frame noise, at the calibration's frame size (0..1 scale): white noise
    beside a smooth component (white noise blurred by a Gaussian of ``smooth_length_px``) that
    real frames are mostly made of. Fitted by ``gripforce sim fit-noise`` on the even presses
    of the sensor's calibration pack (docs/simulator.md, "Calibrated on real frames")."""

    white_sigma: float
    smooth_sigma: float
    smooth_length_px: float


@dataclass(frozen=True)
class SensorSpec:
    """One sensor model's facts."""

    name: str
    title: str
    """The maker's name, as a person writes it (what a dataset's ``sensor`` held before)."""
    native_size: tuple[int, int]
    """The camera's frame (w, h), px, as it arrives from the device."""
    native_fps: float
    output_size: tuple[int, int]
    """The delivered frame (w, h), px, after the maker's crop and resize."""
    fov_mm: tuple[float, float]
    """The gel seen by the delivered frame (w, h), mm."""
    crop_fraction: float
    """The share of the camera frame cut from every border before the resize (0: none)."""
    taxim_calibration: str | None
    """The folder of taxim's shipped calibration the simulator renders with (None: no simulator)."""
    calibration_size: tuple[int, int] | None
    """The frame (w, h) of that calibration, px."""
    ball_radius_mm: float | None
    """The calibration presses' ball radius, mm (None: no presses)."""
    noise: NoiseModel | None
    """The fitted frame noise at ``calibration_size`` (None: no simulator)."""
    contact_scale: float | None
    """taxim's ``contact_scale`` that matches the calibration presses' contact radius: the share
    of the press depth below which the gel is blurred, not held to the part (taxim ships 0.4)."""
    deform_blur_scale: float | None
    """The scale of taxim's gel-deformation blur pyramid fitted beside it (taxim ships 1)."""

    def mm_per_px(self, width: int) -> float:
        """The pixel size of a frame ``width`` px wide that shows the whole field of view."""
        return self.fov_mm[0] / width

    def calibration_dir(self) -> Path:
        """taxim's calibration folder for this sensor.

        Raises:
            NoSimulatorError: the sensor has none (the DIGIT).
        """
        if self.taxim_calibration is None:
            raise NoSimulatorError(
                f"sensor '{self.name}' ({self.title}): the simulated rig has no {self.title}: no calibration "
                "ships that the project could validate (docs/sensors.md); record it on the real rig"
            )
        from taxim import CALIB_GELSIGHT  # the calibration files only; no backend is imported

        return CALIB_GELSIGHT.parent / self.taxim_calibration

    def crop_resize(self, raw: np.ndarray, size: tuple[int, int] | None = None) -> np.ndarray:
        """The maker's crop and resize of one camera frame (any channel order) to ``size``
        (default: the delivered ``output_size``): cut ``crop_fraction`` of each border, cut the
        longer side further to the target's aspect ratio (centred), resize with area averaging.

        Raises:
            GripforceError: the frame is not an H x W x 3 array.
        """
        import cv2

        if raw.ndim != 3 or raw.shape[2] != 3:
            raise GripforceError(
                f"{self.title} frame: expected an H x W x 3 image, got shape {tuple(raw.shape)}"
            )
        out_w, out_h = size or self.output_size
        h, w = raw.shape[:2]
        by, bx = int(h * self.crop_fraction), int(w * self.crop_fraction)
        img = raw[by : h - by, bx : w - bx]
        h, w = img.shape[:2]
        if w * out_h > h * out_w:  # too wide for the target: cut the sides
            keep = round(h * out_w / out_h)
            x0 = (w - keep) // 2
            img = img[:, x0 : x0 + keep]
        elif w * out_h < h * out_w:  # too tall: cut top and bottom
            keep = round(w * out_h / out_w)
            y0 = (h - keep) // 2
            img = img[y0 : y0 + keep]
        if (img.shape[1], img.shape[0]) == (out_w, out_h):
            return np.ascontiguousarray(img)
        return cv2.resize(img, (out_w, out_h), interpolation=cv2.INTER_AREA)


SENSORS: dict[str, SensorSpec] = {
    "gelsight_r15": SensorSpec(
        name="gelsight_r15",
        title="GelSight R1.5",
        native_size=(640, 480),
        native_fps=30.0,
        output_size=(640, 480),
        fov_mm=(640 * 0.0295, 480 * 0.0295),
        crop_fraction=0.0,  # cropped and unwarped per unit (rig.left_sensor.calibration)
        taxim_calibration="gelsight",
        calibration_size=(640, 480),
        ball_radius_mm=2.0,
        noise=NoiseModel(white_sigma=0.00156, smooth_sigma=0.00740, smooth_length_px=6.0),
        contact_scale=0.0,
        deform_blur_scale=2.0,
    ),
    "gelsight_mini": SensorSpec(
        name="gelsight_mini",
        title="GelSight Mini",
        native_size=(3280, 2464),
        native_fps=25.0,
        output_size=(320, 240),
        fov_mm=(320 * 0.0634, 240 * 0.0634),
        crop_fraction=1 / 7,
        taxim_calibration="gelsight_mini",
        calibration_size=(640, 480),
        ball_radius_mm=3.0,  # the pack does not say: fitted (docs/simulator.md)
        noise=NoiseModel(white_sigma=0.00090, smooth_sigma=0.00369, smooth_length_px=1.3),
        contact_scale=0.8,
        deform_blur_scale=1.0,
    ),
    "digit": SensorSpec(
        name="digit",
        title="DIGIT",
        native_size=(320, 240),  # QVGA, the library's default stream; VGA is 640 x 480
        native_fps=60.0,
        output_size=(240, 320),  # upright, as digit-interface's get_frame delivers it
        fov_mm=(240 * 0.0405, 320 * 0.0405),
        crop_fraction=0.0,
        taxim_calibration=None,
        calibration_size=None,
        ball_radius_mm=None,
        noise=None,
        contact_scale=None,
        deform_blur_scale=None,
    ),
}


def sensor_spec(name: str) -> SensorSpec:
    """The facts of the sensor ``name``.

    Raises:
        ConfigError: no such sensor.
    """
    try:
        return SENSORS[name]
    except KeyError:
        raise ConfigError(f"sensor '{name}': no such sensor (have: {', '.join(SENSOR_NAMES)})") from None


def describe_jaws(sensors: Mapping[str, str]) -> str:
    """``GelSight Mini on both jaws`` or ``left GelSight Mini, right GelSight R1.5``."""
    left, right = (
        SENSORS[sensors[s]].title if sensors[s] in SENSORS else sensors[s] for s in ("left", "right")
    )
    return f"{left} on both jaws" if left == right else f"left {left}, right {right}"


class JawSensors(ConfigModel):
    """One sensor model per jaw (docs/sensors.md)."""

    left: SensorName = Field("gelsight_r15", description="The left jaw's sensor.")
    right: SensorName = Field("gelsight_r15", description="The right jaw's sensor.")


SensorChoice = SensorName | JawSensors
"""A campaign's ``rig.sensor``: one name for both jaws, or ``{left: ..., right: ...}``."""


def jaw_sensors(choice: SensorChoice) -> dict[str, str]:
    """``{"left": name, "right": name}`` of a campaign's ``rig.sensor``."""
    if isinstance(choice, JawSensors):
        return {"left": choice.left, "right": choice.right}
    return {"left": choice, "right": choice}
