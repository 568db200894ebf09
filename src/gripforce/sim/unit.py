"""Simulated sensor units: no two units of one sensor model look alike (illumination, gel,
background, noise). A unit is the calibration's appearance with a fixed RGB offset of the
background, gains on the background's level and on the contact's difference from it, and its
own noise level and spectrum, drawn from the optics' :class:`~gripforce.sim.config.UnitRange`
by a seed (the rig's, unless the campaign names a ``unit_seed``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gripforce.sensors import NoiseModel, SensorSpec
from gripforce.sim.config import OpticsConfig

__all__ = ["SensorUnit", "draw_units"]

SIDES = ("left", "right")


@dataclass(frozen=True)
class SensorUnit:
    """One unit's appearance (0..1 scale; gains per RGB channel)."""

    offset: tuple[float, float, float]
    background_gain: tuple[float, float, float] = (1.0, 1.0, 1.0)
    contrast_gain: tuple[float, float, float] = (1.0, 1.0, 1.0)
    noise: NoiseModel | None = None
    """The unit's noise at the calibration's size (None: the sensor's fitted noise)."""

    @property
    def gains_are_one(self) -> bool:
        return self.background_gain == (1.0, 1.0, 1.0) and self.contrast_gain == (1.0, 1.0, 1.0)


def draw_units(
    sensors: dict[str, SensorSpec], optics: OpticsConfig, seed: int, count: int = 1
) -> dict[str, list[SensorUnit]]:
    """``count`` units per jaw. Unit 0's offsets are the draw the simulator has always made
    for a rig seed (``default_rng([seed, 7])``, left then right), so one unit and no spread
    render as before; the gains and noise factors come from a stream of their own."""
    out: dict[str, list[SensorUnit]] = {side: [] for side in SIDES}
    r = optics.units
    for k in range(count):
        offsets = np.random.default_rng([seed, 7] if k == 0 else [seed, 7, k])
        looks = np.random.default_rng([seed, 8, k])
        for side in SIDES:
            offset = tuple(float(v) for v in offsets.normal(0.0, optics.jaw_offset_sigma, 3))
            if not r.spread:
                out[side].append(SensorUnit(offset))  # type: ignore[arg-type]
                continue
            bg = tuple(float(v) for v in looks.uniform(*r.background_gain, 3))
            contrast = tuple(float(v) for v in looks.uniform(*r.contrast_gain, 3))
            scale, length = looks.uniform(*r.noise_scale), looks.uniform(*r.noise_length_scale)
            base = optics.noise(sensors[side])
            noise = NoiseModel(
                base.white_sigma * scale, base.smooth_sigma * scale, base.smooth_length_px * length
            )
            out[side].append(SensorUnit(offset, bg, contrast, noise))  # type: ignore[arg-type]
    return out
