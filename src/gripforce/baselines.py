"""What the robot knows without a tactile sensor, as predictors every model is shown beside.

- ``constant``: the mean label of the training trials;
- ``fg_line``: a least-squares line in the commanded grip force F_G;
- ``configuration``: a least-squares fit on the whole grip configuration the robot commands,
  F_G, the surface (face or lateral) and theta, with their interactions (all the robot knows
  without the sensor).

Each is fitted on training trials only and scored on others, exactly like a model: a model
that does not beat them has learned nothing from the images that the robot did not know.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "BASELINES",
    "GripFeatures",
    "describe",
    "design_columns",
    "design_matrix",
    "fit_coefficients",
    "fit_predict",
]

BASELINES: tuple[str, ...] = ("constant", "fg_line", "configuration")
"""Their names, in the order reports show them."""

_DESCRIPTIONS = {
    "constant": "the training mean",
    "fg_line": "a line in F_G",
    "configuration": "F_G, surface and theta",
}


@dataclass(frozen=True)
class GripFeatures:
    """The commanded configuration of n grips: grip force (N), lateral surface or not, theta (deg)."""

    grip_force_n: np.ndarray
    lateral: np.ndarray
    theta_deg: np.ndarray

    def take(self, rows: np.ndarray) -> GripFeatures:
        return GripFeatures(self.grip_force_n[rows], self.lateral[rows], self.theta_deg[rows])

    def __len__(self) -> int:
        return int(np.asarray(self.grip_force_n).size)


def describe(name: str) -> str:
    """A few words for a baseline's name, for tables and sentences."""
    return _DESCRIPTIONS[name]


def design_columns(name: str, grip_force_n: Any, lateral: Any, theta_deg: Any) -> list[Any]:
    """The columns baseline ``name`` is a linear fit on, one per coefficient.

    Arithmetic only, so that it serves NumPy arrays (:func:`design_matrix`) and torch tensors
    alike (a model's prior in :class:`gripforce.models.layers.Interpreter`): the one home of
    the baselines' features."""
    f = grip_force_n / 60.0  # O(1) columns for a well-conditioned fit
    one = f * 0.0 + 1.0
    if name == "constant":
        return [one]
    if name == "fg_line":
        return [one, f]
    if name == "configuration":
        lat = lateral * 1.0
        t = abs(theta_deg) / 90.0
        return [one, f, f * f, lat, lat * f, t, t * t, lat * t, f * t]
    raise ValueError(f"baseline '{name}': unknown (have: {', '.join(BASELINES)})")


def design_matrix(name: str, x: GripFeatures) -> np.ndarray:
    """The columns a baseline is a linear fit on, shape (n, k)."""
    cols = design_columns(
        name, np.asarray(x.grip_force_n, float), np.asarray(x.lateral, float), np.asarray(x.theta_deg, float)
    )
    return np.stack(cols, axis=1)


def fit_coefficients(name: str, train: GripFeatures, y_train: np.ndarray) -> np.ndarray:
    """The least-squares coefficients of baseline ``name``'s columns (:func:`design_matrix`).

    Columns a training set cannot determine (one surface only, one theta) get no weight:
    ``lstsq``'s minimum-norm solution."""
    coef, *_ = np.linalg.lstsq(design_matrix(name, train), np.asarray(y_train, float), rcond=None)
    return coef


def fit_predict(name: str, train: GripFeatures, y_train: np.ndarray, test: GripFeatures) -> np.ndarray:
    """Fit baseline ``name`` on (train, y_train) by least squares and predict ``test``."""
    return design_matrix(name, test) @ fit_coefficients(name, train, y_train)
