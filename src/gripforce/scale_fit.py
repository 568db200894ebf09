"""A per-part calibration: a scale on a run's predicted force, fitted on a few labelled pulls.

No tactile image shows a part's material, so a model trained on other parts carries a bias on
an oiled, coated or other-alloy one. Friction scales the slip force to first order (F_slip is
about 2 mu F_G plus adhesion), so the correction is a scale s on the predicted force,
estimated with its uncertainty from K pulls of that part (label l_i, prediction p_i):

    s ~ N(1, SCALE_PRIOR_SD^2) before any pull (the training parts' materials, on average);
    l_i = s p_i + e_i,  e_i ~ N(0, sigma_i^2);
    posterior precision 1/sd^2 = 1/prior_sd^2 + sum(p_i^2 / sigma_i^2),
    posterior mean s = sd^2 (1/prior_sd^2 + sum(l_i p_i / sigma_i^2)).

sigma_i is the noise of one pull about its part's own scale, a line in the predicted force
(sd = a + b p: a firmer grip slips over a wider range), fitted by :func:`residual_sd_line` on
the run's held-out training predictions at training time (``cv.json``, ``residual_sd``); a run
trained before it has the constant cross-validated precision instead, which also holds the
training parts' own material biases and so weighs the pulls less than they deserve.

A calibrated prediction is s p with the interval's half-width k sqrt(s^2 (spread^2 + cv^2) +
p^2 sd^2): the fewer the pulls, the larger sd, the wider the interval.
"""

from __future__ import annotations

import math

import numpy as np

from gripforce.metrics import interval_half_width

__all__ = ["SCALE_PRIOR_SD", "calibrated_half_width", "fit_scale", "residual_sd_line", "pull_noise_sd"]

SCALE_PRIOR_SD = 0.25
"""How far, as a share, a new part's friction may lie from the training parts' before any
pull (one standard deviation): oiled steel about 0.6 of dry, coated or rubbery parts 1.5."""


def fit_scale(
    predicted_n: np.ndarray,
    labels_n: np.ndarray,
    noise_sd_n: float | np.ndarray,
    prior_sd: float = SCALE_PRIOR_SD,
) -> tuple[float, float]:
    """The posterior mean and standard deviation of the scale (module docstring);
    ``noise_sd_n`` is one sd for every pull or one per pull."""
    p, y = np.asarray(predicted_n, float), np.asarray(labels_n, float)
    if p.shape != y.shape or p.ndim != 1:
        raise ValueError(f"predictions {p.shape} and labels {y.shape}: need two vectors of one length")
    sd = np.broadcast_to(np.asarray(noise_sd_n, float), p.shape)
    if not (np.all(np.isfinite(sd)) and np.all(sd > 0)):
        raise ValueError(f"noise_sd_n = {noise_sd_n}: must be positive numbers (the pulls' noise, N)")
    w = 1.0 / sd**2
    precision = 1.0 / prior_sd**2 + float(np.sum(w * p * p))
    mean = (1.0 / prior_sd**2 + float(np.sum(w * y * p))) / precision
    return mean, math.sqrt(1.0 / precision)


def residual_sd_line(parts: np.ndarray, labels_n: np.ndarray, predicted_n: np.ndarray) -> tuple[float, float]:
    """(a, b) of sd = a + b p: the noise of a pull about its part's own scale, from held-out
    predictions of several parts. Each part's scale is its least-squares one; the line is the
    least-squares fit of |residual| sqrt(pi / 2) (a normal's sd from its mean absolute value)."""
    parts, y, p = np.asarray(parts), np.asarray(labels_n, float), np.asarray(predicted_n, float)
    resid = np.empty_like(y)
    for part in np.unique(parts):
        m = parts == part
        denom = float(p[m] @ p[m])
        resid[m] = y[m] - (float(y[m] @ p[m]) / denom if denom > 0 else 1.0) * p[m]
    design = np.column_stack([np.ones_like(p), p])
    a, b = np.linalg.lstsq(design, np.abs(resid) * math.sqrt(math.pi / 2), rcond=None)[0]
    return float(a), float(b)


def pull_noise_sd(
    predicted_n: np.ndarray, line: tuple[float, float] | None, cv_precision_n: float
) -> np.ndarray:
    """Each pull's noise sd: the run's line where it has one (floored at a tenth of the CV
    precision, so a line fitted on few forces never gives a pull all the weight), else the CV precision."""
    p = np.asarray(predicted_n, float)
    if line is None:
        return np.full(p.shape, float(cv_precision_n))
    return np.maximum(line[0] + line[1] * p, 0.1 * float(cv_precision_n))


def calibrated_half_width(
    force_n: float, spread_n: float, cv_precision_n: float, scale: float, scale_sd: float, k_sigma: float
) -> float:
    """The half-width of a calibrated prediction's interval around ``scale * force_n``: the
    uncalibrated interval's terms scaled, and the scale's own doubt, in quadrature."""
    return float(
        interval_half_width(scale * math.hypot(spread_n, cv_precision_n), force_n * scale_sd, k_sigma)
    )
