"""Each jaw's contact map as a rig would have it, from the simulated grip's rendered frames:
the frames and background frames rendered on the calibration's unit with their noise, turned
into depth by photometric stereo (:mod:`gripforce.photometric`, calibrated on the simulated
sensor's own ball presses at the frame size) and cut at
:data:`~gripforce.photometric.CONTACT_MM`."""

from __future__ import annotations

import numpy as np

from gripforce.contact_map import JawMap
from gripforce.errors import GripforceError
from gripforce.photometric import DepthModel, fit_depth_model, jaw_map
from gripforce.sim.config import SimConfig
from gripforce.sim.contact import NO_CONTACT_MM, gel_dome
from gripforce.sim.grip import SIDES, SimulatedGrip, height_map
from gripforce.sim.render import TaximRenderer
from gripforce.sim.unit import SensorUnit
from gripforce.sim.validate import ball_presses

__all__ = ["FrameMaps"]


class FrameMaps:
    """Each jaw's contact map as a rig would have it, from the grip's rendered frames at one size:
    a depth model calibrated on the simulated sensor's ball presses there (fitted on first use),
    the frames and background frames rendered on the calibration's unit with their noise."""

    def __init__(self, cfg: SimConfig, size: tuple[int, int], seed: int = 0) -> None:
        self.cfg = cfg
        self.size = size
        self.seed = seed
        self._models: dict[str, tuple[TaximRenderer, DepthModel]] = {}

    def _model(self, grip: SimulatedGrip) -> tuple[TaximRenderer, DepthModel]:
        sensor = grip.sensors["left"]
        if grip.sensors["right"] != sensor:
            raise GripforceError("maps from frames: both jaws must carry one sensor model")
        if sensor.name not in self._models:
            presses = ball_presses(sensor, self.size, "simulated", optics=self.cfg.optics, seed=self.seed)
            self._models[sensor.name] = (
                TaximRenderer(self.cfg.optics, sensor),
                fit_depth_model(presses, sensor.name, seed=self.seed),
            )
        return self._models[sensor.name]

    def __call__(self, grip: SimulatedGrip, rng: np.random.Generator) -> tuple[JawMap, ...]:
        renderer, model = self._model(grip)
        w, h = self.size
        heights = [height_map(grip, side, w, h) for side in SIDES]
        flat = np.full((h, w), NO_CONTACT_MM, np.float32)
        frames = renderer.render(np.stack([*heights, flat, flat]), [SensorUnit((0.0, 0.0, 0.0))] * 4, rng)
        return tuple(
            jaw_map(
                model.depth(frames[k], frames[k + 2]),
                grip.sensors[side].fov_mm,
                side == "right",
                np.asarray(gel_dome(w, h, grip.sensors[side])),
            )
            for k, side in enumerate(SIDES)
        )
