"""A tactile sensor unit's image calibration in a campaign (which sensor on which jaw is
:class:`gripforce.sensors.JawSensors`), apart from the drivers (:mod:`gripforce.rig.tactile`)
so that loading a campaign imports no OpenCV capture code."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from gripforce.config import ConfigModel, within

__all__ = ["SensorCalibration"]


class SensorCalibration(ConfigModel):
    """Per-unit image geometry (docs/rig.md, "Sensor calibration"). On a GelSight Mini without a
    ``crop`` or ``corners``, the maker's crop applies (a seventh of every border)."""

    crop: tuple[int, int, int, int] | None = Field(
        None, description="x, y, width, height of the gel in the raw frame, px."
    )
    corners: list[tuple[float, float]] | None = Field(
        None,
        min_length=4,
        max_length=4,
        description="The gel's corners in the (cropped) frame: top-left, top-right, bottom-right, "
        "bottom-left, px.",
    )
    flip: Literal["none", "horizontal", "vertical", "both"] = Field(
        "horizontal", description="Removes the mirror's flip."
    )
    output_size: tuple[within(16, 4096, int), within(12, 4096, int)] = Field(
        (640, 480), description="Delivered (w, h), px."
    )
