"""GelSight images with taxim (Si and Yuan, RA-L 2022), from the real R1.5 calibration it ships.

taxim renders a height map (mm from the gel dome's top, negative towards the camera) into the
sensor's RGB image over the real background frame; the image size is the height map's. On top,
each jaw's sensor gets its own fixed RGB offset of the background (two real sensors never match)
and every frame its own pixel noise.
"""

from __future__ import annotations

import warnings
from functools import lru_cache
from typing import Any

import numpy as np

from gripforce.errors import GripforceError
from gripforce.sim.config import OpticsConfig

__all__ = ["TaximRenderer", "taxim_params"]


def taxim_params(cfg: OpticsConfig) -> dict[str, dict[str, Any]]:
    """The overrides of taxim's shipped ``params.json`` that ``cfg`` asks for."""
    import json

    from taxim import CALIB_GELSIGHT  # the calibration files only; no backend is imported

    shipped = json.loads((CALIB_GELSIGHT / "params.json").read_text())["simulator"]
    pyramid = [[s * cfg.deform_blur_scale for s in axis] for axis in shipped["deform_pyramid_sigma_rel"]]
    return {"simulator": {"contact_scale": cfg.contact_scale, "deform_pyramid_sigma_rel": pyramid}}


def _taxim(cfg: OpticsConfig) -> Any:
    return _taxim_for(cfg.backend, cfg.contact_scale, cfg.deform_blur_scale)


@lru_cache(maxsize=4)
def _taxim_for(backend: str, contact_scale: float, blur_scale: float) -> Any:
    """One taxim instance per backend, optics and process: its JIT cache is per instance."""
    params = taxim_params(
        OpticsConfig(backend=backend, contact_scale=contact_scale, deform_blur_scale=blur_scale)
    )
    try:
        from taxim import Taxim
    except ImportError as exc:  # pragma: no cover - taxim is a dependency
        raise GripforceError(f"the simulated rig needs the taxim package: {exc}") from None
    try:
        with warnings.catch_warnings():  # taxim 1.4 passes jit's deprecated `device` argument
            warnings.simplefilter("ignore", DeprecationWarning)
            return Taxim(backend=backend, params=params)
    except ImportError as exc:
        raise GripforceError(f"taxim backend '{backend}' is not installed: {exc}") from None


class TaximRenderer:
    """Renders batches of height maps; the taxim backend is created on first use (JIT warm-up
    takes a second or two per image size)."""

    def __init__(self, cfg: OpticsConfig) -> None:
        self.cfg = cfg
        self._taxim: Any = None

    def _backend(self) -> Any:
        if self._taxim is None:
            self._taxim = _taxim(self.cfg)
        return self._taxim

    def render(
        self, height_maps: np.ndarray, jaw_offsets: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        """``height_maps`` (n, h, w) float32 mm and ``jaw_offsets`` (n, 3) in 0..1 -> (n, h, w, 3) uint8
        RGB."""
        raw = np.asarray(
            self._backend().render(height_maps, with_shadow=self.cfg.shadow)
        )  # (n, h, w, 3) in 0..1
        noisy = raw + jaw_offsets[:, None, None, :] + rng.normal(0.0, self.cfg.frame_noise_sigma, raw.shape)
        return np.clip(np.rint(noisy * 255.0), 0, 255).astype(np.uint8)
