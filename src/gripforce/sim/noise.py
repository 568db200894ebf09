"""Frame noise of a simulated sensor unit, and its measure at two scales.

Real GelSight frames differ from their background frame mostly by smooth noise (illumination
flicker, the camera's own processing), little by pixel noise: taxim's R1.5 presses show 0.66
grey levels after a 3 x 3 high-pass and 2.6 after a 9 x 9 low-pass. A unit's noise is white
noise beside white noise blurred by a Gaussian (:class:`gripforce.sensors.NoiseModel`), stated
at the calibration's frame size; at another frame size it is the same field area-averaged:
white noise shrinks by the scale s, and a Gaussian field of length l becomes one of length
sqrt(l^2 + s^2/12) / s px with its variance scaled by l^2 / (l^2 + s^2/12) (a box of s px
averages like a Gaussian of variance s^2/12).

The two measures (:func:`noise_scales`) are what ``gripforce sim validate`` compares: ``fine``
the std of the difference minus its 3 x 3 box mean, ``coarse`` the std of its 9 x 9 box mean
(per channel, about the channel's mean), both over a mask.
"""

from __future__ import annotations

import math
from dataclasses import astuple, dataclass

import cv2
import numpy as np

from gripforce.sensors import NoiseModel

__all__ = ["NoiseScales", "noise_scales", "scaled", "noise_field", "fit_noise"]


@dataclass(frozen=True)
class NoiseScales:
    """The noise of a frame difference, grey levels (0..255)."""

    fine: float
    coarse: float
    total: float


def noise_scales(diff: np.ndarray, mask: np.ndarray) -> NoiseScales:
    """``diff`` (h, w, 3) float, a frame minus its background; ``mask`` (h, w) bool, where to
    measure (far from any contact)."""
    d = diff.astype(np.float32)
    high = d - cv2.blur(d, (3, 3))
    low = cv2.blur(d, (9, 9))[mask]
    return NoiseScales(
        fine=float(high[mask].std()),
        coarse=float((low - low.mean(axis=0)).std()),
        total=float((d[mask] - d[mask].mean(axis=0)).std()),
    )


def scaled(model: NoiseModel, scale: float) -> NoiseModel:
    """``model`` (at the calibration's size) for frames ``scale`` times smaller."""
    s2 = scale * scale / 12.0 if scale > 1 else 0.0
    l2 = model.smooth_length_px**2
    return NoiseModel(
        white_sigma=model.white_sigma / max(scale, 1.0),
        smooth_sigma=model.smooth_sigma * math.sqrt(l2 / (l2 + s2)) if l2 > 0 else 0.0,
        smooth_length_px=math.sqrt(l2 + s2) / max(scale, 1.0),
    )


def _gaussian_norm(length_px: float) -> float:
    """The std of white unit noise after cv2.GaussianBlur with sigma ``length_px``."""
    k = cv2.getGaussianKernel(_ksize(length_px), length_px)[:, 0]
    return float((k**2).sum())  # separable: sqrt(sum(k2d^2)) = sum(k1d^2)


def _ksize(length_px: float) -> int:
    return 2 * math.ceil(3 * length_px) + 1


def noise_field(model: NoiseModel, shape: tuple[int, ...], rng: np.random.Generator) -> np.ndarray:
    """One draw of the noise, float32 of ``shape`` (n, h, w, 3) or (h, w, 3), 0..1 scale."""
    out = rng.normal(0.0, model.white_sigma, shape).astype(np.float32)
    if model.smooth_sigma > 0:
        smooth = rng.normal(0.0, 1.0, shape).astype(np.float32)
        frames = smooth.reshape((-1, *shape[-3:]))
        if model.smooth_length_px >= 0.3:
            k = _ksize(model.smooth_length_px)
            norm = _gaussian_norm(model.smooth_length_px)
            for i in range(frames.shape[0]):
                frames[i] = cv2.GaussianBlur(frames[i], (k, k), model.smooth_length_px) / norm
        out += model.smooth_sigma * smooth
    return out


def fit_noise(
    real: NoiseScales, shape: tuple[int, int], mask: np.ndarray, seed: int = 0
) -> tuple[NoiseModel, NoiseScales]:
    """The noise model whose difference of two draws (a frame against its background frame,
    both noisy) best matches ``real`` at both scales (the overall std breaks ties), with its own
    measure.

    For each smooth length on a grid the variances are linear in the two sigmas squared (and
    the rounding's constant), so they are solved by non-negative least squares on the three
    measures' relative errors.
    """
    from scipy.optimize import nnls

    rng = np.random.default_rng(seed)
    h, w = shape
    unit = 4.0 / 255  # unit models of 4 grey levels: large beside the rounding, small beside 255

    def variances(model: NoiseModel) -> np.ndarray:
        return np.array(astuple(_pair_scales(model, (h, w), mask, rng, rounded=False))) ** 2

    # Rounding to uint8 adds independent uniform noise of 1/12 grey level squared per frame
    # once the noise is about a grey level (it is, in every sensor here): white noise of that size.
    rounding = variances(NoiseModel(math.sqrt(1 / 12) / 255, 0.0, 0.0))
    white = variances(NoiseModel(unit, 0.0, 0.0))
    target = np.array([real.fine, real.coarse, real.total]) ** 2
    best: tuple[float, NoiseModel] | None = None
    for length in (0.5, 0.8, 1.0, 1.3, 1.6, 2.0, 2.5, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0):
        smooth = variances(NoiseModel(0.0, unit, length))
        a = np.stack([white, smooth], axis=1)  # (measure, component): variance per unit sigma squared
        x, _ = nnls(a / target[:, None], 1.0 - rounding / target)
        rel = np.abs(np.sqrt((a @ x + rounding) / target) - 1)
        err = float(max(rel[0], rel[1]) + 0.1 * rel[2])  # the two scales first, the overall std as a tiebreak
        if best is None or err < best[0]:
            best = (err, NoiseModel(unit * math.sqrt(x[0]), unit * math.sqrt(x[1]), length))
    assert best is not None
    model = best[1]
    return model, _pair_scales(model, (h, w), mask, np.random.default_rng(seed + 1))


def _pair_scales(
    model: NoiseModel,
    shape: tuple[int, int],
    mask: np.ndarray,
    rng: np.random.Generator,
    rounded: bool = True,
) -> NoiseScales:
    """The measure of the difference of two draws over one background, grey levels (a model in
    0..1 scale); ``rounded``: each frame rounded to uint8 levels, as a rendered frame is."""
    base = rng.uniform(0.0, 1.0, (*shape, 3)).astype(np.float32)  # the background's fractional level
    a = base + 255.0 * noise_field(model, (*shape, 3), rng)
    b = base + 255.0 * noise_field(model, (*shape, 3), rng)
    return noise_scales(np.rint(a) - np.rint(b) if rounded else a - b, mask)
