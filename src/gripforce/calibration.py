"""A per-part calibration: a scale on a run's predicted force, fitted on a few labelled pulls.

No tactile image shows a part's material, so a model trained on other parts carries a bias on
an oiled, coated or other-alloy one. Friction scales the slip force to first order (F_slip is
about 2 mu F_G plus adhesion), so the correction is a scale s on the predicted force,
estimated with its uncertainty from K pulls of that part (label l_i, prediction p_i):

    s ~ N(1, SCALE_PRIOR_SD^2) before any pull (the training parts' materials, on average);
    l_i = s p_i + e_i,  e_i ~ N(0, sigma^2),  sigma the run's cross-validated precision;
    posterior precision 1/sd^2 = 1/prior_sd^2 + sum(p_i^2) / sigma^2,
    posterior mean s = sd^2 (1/prior_sd^2 + sum(l_i p_i) / sigma^2).

A calibrated prediction is s p with the interval's half-width k sqrt(s^2 (spread^2 + cv^2) +
p^2 sd^2): the fewer the pulls, the larger sd, the wider the interval.
"""

from __future__ import annotations

import math

import numpy as np

from gripforce.metrics import interval_half_width

__all__ = ["SCALE_PRIOR_SD", "calibrated_half_width", "fit_scale"]

SCALE_PRIOR_SD = 0.25
"""How far, as a share, a new part's friction may lie from the training parts' before any
pull (one standard deviation): oiled steel about 0.6 of dry, coated or rubbery parts 1.5."""


def fit_scale(predicted_n: np.ndarray, labels_n: np.ndarray, noise_sd_n: float,
              prior_sd: float = SCALE_PRIOR_SD) -> tuple[float, float]:
    """The posterior mean and standard deviation of the scale (module docstring)."""
    p, y = np.asarray(predicted_n, float), np.asarray(labels_n, float)
    if p.shape != y.shape or p.ndim != 1:
        raise ValueError(f"predictions {p.shape} and labels {y.shape}: need two vectors of one length")
    if not (math.isfinite(noise_sd_n) and noise_sd_n > 0):
        raise ValueError(f"noise_sd_n = {noise_sd_n}: must be a positive number (the run's CV precision)")
    precision = 1.0 / prior_sd**2 + float(p @ p) / noise_sd_n**2
    mean = (1.0 / prior_sd**2 + float(y @ p) / noise_sd_n**2) / precision
    return mean, math.sqrt(1.0 / precision)


def calibrated_half_width(force_n: float, spread_n: float, cv_precision_n: float, scale: float, scale_sd: float,
                          k_sigma: float) -> float:
    """The half-width of a calibrated prediction's interval around ``scale * force_n``: the
    uncalibrated interval's terms scaled, and the scale's own doubt, in quadrature."""
    return float(interval_half_width(scale * math.hypot(spread_n, cv_precision_n), force_n * scale_sd, k_sigma))
