"""GelSight images with taxim (Si and Yuan, RA-L 2022), from the real calibrations it ships
(the R1.5's and the Mini's; :mod:`gripforce.sensors` names the folder).

taxim renders a height map (mm from the gel's top, negative towards the camera) into the
sensor's RGB image over the real background frame; the image size is the height map's. On top,
each jaw's sensor gets its own fixed RGB offset of the background (two real sensors never match)
and every frame its own noise, white and smooth, as fitted on the sensor's real frames
(:mod:`gripforce.sim.noise`).
"""

from __future__ import annotations

import atexit
import json
import shutil
import tempfile
import warnings
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from gripforce.errors import GripforceError
from gripforce.sensors import SENSORS, SensorSpec
from gripforce.sim.config import OpticsConfig
from gripforce.sim.contact import NO_CONTACT_MM
from gripforce.sim.noise import noise_field, scaled
from gripforce.sim.unit import SensorUnit

__all__ = ["TaximRenderer", "flat_slope_table", "render_calibration", "taxim_params"]


def taxim_params(
    cfg: OpticsConfig, sensor: SensorSpec = SENSORS["gelsight_r15"]
) -> dict[str, dict[str, Any]]:
    """The overrides of the sensor's shipped ``params.json`` that ``cfg`` asks for."""
    shipped = json.loads((sensor.calibration_dir() / "params.json").read_text())["simulator"]
    contact_scale, blur_scale = cfg.render_scales(sensor)
    pyramid = [[s * blur_scale for s in axis] for axis in shipped["deform_pyramid_sigma_rel"]]
    return {"simulator": {"contact_scale": contact_scale, "deform_pyramid_sigma_rel": pyramid}}


TILT_PX_PER_PX = 1e-3
"""The slope given to a flat gel map for taxim (px of height per px along x)."""


def flat_slope_table(table: np.ndarray) -> np.ndarray:
    """taxim's colour table (slope magnitude bin, slope direction bin, 6 polynomial terms) with
    the first magnitude bin made one entry, its mean over the directions.

    Below the first bin (0.72 deg) a surface is flat to the table, and a flat surface's colour
    cannot depend on the direction it does not slope in. The shipped Mini table's first row
    varies with the direction by a std of 2.7 grey levels in its constant term (a calibration
    artifact: nothing a flat surface shows depends on it), so on the Mini's flat gel every pixel's
    colour hinged on the direction of its float32-scale slope: a press's faint skirt turned
    the directions of the whole frame, and the frame differed from the background by some
    3 grey levels of fine-scale pattern everywhere, which ``sim validate`` counted as noise.
    """
    out = np.array(table, copy=True)
    out[0] = table[0].mean(axis=0, keepdims=True)
    return out


@lru_cache(maxsize=8)
def render_calibration(sensor: SensorSpec) -> Path:
    """The calibration folder taxim renders ``sensor`` from: the shipped one, except for a flat
    gel map (the Mini's is one constant), where the gel is tilted by :data:`TILT_PX_PER_PX`
    along x (0.02 mm over its 640 px) and the colour table's flat row is made one entry
    (:func:`flat_slope_table`).

    taxim looks each pixel's colour up by the surface's slope and its direction. On a flat gel
    every undeformed pixel falls in the table's first slope bin, and its slope is float32
    rounding, which varies with the thread partitioning of XLA's convolutions, and so did the
    direction and the colour: the Mini rendered the same height map differently from one call
    to the next, by up to 24 grey levels over half a 640 x 480 frame. The tilt gives every
    undeformed pixel one direction, far above the rounding and far below taxim's first slope
    bin (arctan 0.001 = 0.06 deg); the flat row makes that direction not matter. A gel that is
    not flat (the R1.5's dome, 0.45 % of whose pixels are in the first bin) is left as
    shipped. The other files are linked, not copied.
    """
    shipped = sensor.calibration_dir()
    gel = np.load(shipped / "gelmap.npy")
    if gel.min() != gel.max():
        return shipped
    folder = Path(tempfile.mkdtemp(prefix=f"gripforce-{sensor.name}-calib-"))
    atexit.register(shutil.rmtree, folder, True)
    for item in shipped.iterdir():
        if item.name not in ("gelmap.npy", "polycalib.npz"):
            (folder / item.name).symlink_to(item)
    np.save(folder / "gelmap.npy", gel + TILT_PX_PER_PX * np.arange(gel.shape[1])[None, :])
    with np.load(shipped / "polycalib.npz") as table:
        np.savez(
            folder / "polycalib.npz",
            **{k: flat_slope_table(table[k]) if k.startswith("grad_") else table[k] for k in table.files},
        )
    return folder


@lru_cache(maxsize=8)
def _taxim_for(sensor: SensorSpec, backend: str, contact_scale: float, blur_scale: float) -> Any:
    """One taxim instance per sensor, backend, optics and process: its JIT cache is per instance."""
    params = taxim_params(
        OpticsConfig(backend=backend, contact_scale=contact_scale, deform_blur_scale=blur_scale), sensor
    )
    calib = render_calibration(sensor)
    try:
        from taxim import Taxim
    except ImportError as exc:  # pragma: no cover - taxim is a dependency
        raise GripforceError(f"the simulated rig needs the taxim package: {exc}") from None
    try:
        with warnings.catch_warnings():  # taxim 1.4 passes jit's deprecated `device` argument
            warnings.simplefilter("ignore", DeprecationWarning)
            return Taxim(calib_folder=calib, backend=backend, params=params)
    except ImportError as exc:
        raise GripforceError(f"taxim backend '{backend}' is not installed: {exc}") from None


class TaximRenderer:
    """Renders batches of height maps of one sensor; the taxim backend is created on first use
    (JIT warm-up takes a second or two per image size).

    Raises:
        NoSimulatorError: the sensor has no calibration to render with (the DIGIT).
    """

    def __init__(self, cfg: OpticsConfig, sensor: SensorSpec = SENSORS["gelsight_r15"]) -> None:
        sensor.calibration_dir()  # refuse a sensor without a simulator now, not at the first frame
        self.cfg = cfg
        self.sensor = sensor
        self._taxim: Any = None
        self._backgrounds: dict[tuple[int, int], np.ndarray] = {}

    def _backend(self) -> Any:
        if self._taxim is None:
            self._taxim = _taxim_for(self.sensor, self.cfg.backend, *self.cfg.render_scales(self.sensor))
        return self._taxim

    def _background(self, h: int, w: int) -> np.ndarray:
        """The rendered background frame (no contact, no noise) at ``h`` x ``w``, 0..1."""
        key = (h, w)
        if key not in self._backgrounds:
            flat = np.full((1, h, w), NO_CONTACT_MM, np.float32)
            self._backgrounds[key] = np.asarray(self._backend().render(flat, with_shadow=self.cfg.shadow))[0]
        return self._backgrounds[key]

    def render(
        self,
        height_maps: np.ndarray,
        units: Sequence[SensorUnit],
        rng: np.random.Generator,
        shade: np.ndarray | None = None,
    ) -> np.ndarray:
        """``height_maps`` (n, h, w) float32 mm, one :class:`~gripforce.sim.unit.SensorUnit` per
        map -> (n, h, w, 3) uint8 RGB: the unit's gains on the background and on the contact's
        difference from it, its offset, and its noise. ``shade`` (n, h, w): factors on the light
        that reaches the camera, before the offset and the noise (a marker gel's dots,
        :func:`gripforce.sim.marker_gel.marker_shade`)."""
        raw = np.asarray(
            self._backend().render(height_maps, with_shadow=self.cfg.shadow)
        )  # (n, h, w, 3) in 0..1
        if not all(u.gains_are_one for u in units):
            bg = self._background(*raw.shape[1:3])
            bg_gain = np.array([u.background_gain for u in units], np.float32)[:, None, None, :]
            contrast = np.array([u.contrast_gain for u in units], np.float32)[:, None, None, :]
            raw = bg * bg_gain + (raw - bg) * contrast
        if shade is not None:
            raw = raw * shade[..., None]
        assert self.sensor.calibration_size is not None
        scale = self.sensor.calibration_size[0] / raw.shape[2]
        models = [u.noise or self.cfg.noise(self.sensor) for u in units]
        if all(m == models[0] for m in models):  # one draw for the batch, as the simulator always made it
            noise = noise_field(scaled(models[0], scale), raw.shape, rng)
        else:
            noise = np.stack([noise_field(scaled(m, scale), raw.shape[1:], rng) for m in models])
        offsets = np.array([u.offset for u in units])
        noisy = raw + offsets[:, None, None, :] + noise
        return np.clip(np.rint(noisy * 255.0), 0, 255).astype(np.uint8)
