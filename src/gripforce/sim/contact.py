"""Normal contact of a part with a GelSight pad: the elastic-foundation (Winkler) model.

The pad is a grid over the sensor's field of view (:mod:`gripforce.sensors`). The undeformed
gel is the one of the sensor's calibration that ships with ``taxim`` (``gelmap.npy``): for the
R1.5 a dome, highest at the pad centre and about 1.4 mm lower in the corners; for the Mini
flat. Heights follow taxim's convention: mm from the dome's top,
negative towards the camera.

A part's surface, pushed an approach ``delta`` past the dome's top, penetrates the gel by

    p(x, y) = max(0, delta - (depth(x, y) - gel(x, y)))                    (1)

and each gel cell pushes back with the pressure of a Winkler foundation (Johnson, *Contact
Mechanics*, 1985, sec. 4.3)

    q(x, y) = k * p(x, y)                                                  (2)

The approach is the one where the pressure balances the grip force, sum(q) * cell area = F_G;
(1)-(2) make the total force piecewise linear in delta, so it is solved exactly by sorting the
clearances (no iteration).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from gripforce.errors import GripforceError
from gripforce.sensors import SENSORS, SensorSpec

__all__ = [
    "GripMissError",
    "PadGrid",
    "gel_dome",
    "Contact",
    "solve_contact",
]

NO_CONTACT_MM = 5.0  # height given to cells with no material: far behind the gel (taxim clamps to the gel)


class GripMissError(GripforceError):
    """A grip pose at which a jaw's pad does not touch the part (or touches too little)."""


@dataclass(frozen=True)
class PadGrid:
    """Cell centres of the pad at ``width`` x ``height`` cells over a field of view of
    ``fov_mm`` (w, h; default the R1.5's), in mm from the pad centre.

    ``wy`` grows to the image's right, ``wz`` to the image's top, which is the pull direction
    (+z, off the part).
    """

    width: int
    height: int
    fov_mm: tuple[float, float] = SENSORS["gelsight_r15"].fov_mm

    @property
    def cell_area_mm2(self) -> float:
        return (self.fov_mm[0] / self.width) * (self.fov_mm[1] / self.height)

    def coords(self) -> tuple[np.ndarray, np.ndarray]:
        """``(wy, wz)`` arrays of shape (height, width), mm."""
        return _coords(self.width, self.height, self.fov_mm)


@lru_cache(maxsize=16)
def _coords(width: int, height: int, fov_mm: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    sx = fov_mm[0] / width
    sy = fov_mm[1] / height
    wy = (np.arange(width) - (width - 1) / 2) * sx
    wz = -(np.arange(height) - (height - 1) / 2) * sy
    out = np.meshgrid(wy, wz)
    for arr in out:
        arr.setflags(write=False)
    return out[0], out[1]


@lru_cache(maxsize=16)
def gel_dome(width: int, height: int, sensor: SensorSpec = SENSORS["gelsight_r15"]) -> np.ndarray:
    """The undeformed gel height (mm, max 0 at the top, negative towards the camera) of a
    sensor's calibration at a grid size."""
    calib = sensor.calibration_dir()
    assert sensor.calibration_size is not None  # a sensor with a calibration has its size
    # stored in px of the calibration's frame
    raw = np.load(calib / "gelmap.npy").astype(np.float64) * sensor.mm_per_px(sensor.calibration_size[0])
    raw -= raw.max()
    dome = (
        cv2.resize(raw, (width, height), interpolation=cv2.INTER_AREA)
        if (width, height) != raw.shape[::-1]
        else raw
    )
    dome.setflags(write=False)
    return dome


@dataclass(frozen=True)
class Contact:
    """The solved normal contact of one jaw."""

    approach_mm: float
    """delta of eq. (1): how far the part's outermost plane lies past the dome's top."""
    penetration_mm: np.ndarray
    """p(x, y) of eq. (1), shape (height, width)."""
    material: np.ndarray
    """Where the part has material under the pad (bool, same shape)."""
    stiffness: float
    cell_area_mm2: float

    @property
    def indentation_mm(self) -> float:
        """The deepest penetration."""
        return float(self.penetration_mm.max())

    @property
    def in_contact(self) -> np.ndarray:
        return self.penetration_mm > 0

    @property
    def area_mm2(self) -> float:
        return float(np.count_nonzero(self.penetration_mm > 0) * self.cell_area_mm2)

    @property
    def pressure(self) -> np.ndarray:
        """q(x, y) of eq. (2), N/mm² (MPa)."""
        return self.stiffness * self.penetration_mm

    @property
    def normal_force_n(self) -> float:
        return float(self.pressure.sum() * self.cell_area_mm2)


def solve_contact(
    depth: np.ndarray,
    dome: np.ndarray,
    grip_force_n: float,
    stiffness: float,
    cell_area_mm2: float,
    min_area_mm2: float,
    max_indentation_mm: float,
    where: str,
) -> Contact:
    """Solve eqs. (1)-(2) for the approach at which the gel carries ``grip_force_n``.

    Raises:
        GripMissError: no material under the pad, a contact smaller than ``min_area_mm2``, or
            an indentation deeper than the gel allows (``max_indentation_mm``).
    """
    material = np.isfinite(depth)
    if not material.any():
        raise GripMissError(f"{where}: the pad does not touch the part (no material under the pad)")
    clearance = np.sort((depth - dome)[material])  # c_i = depth - gel >= 0, ascending
    # F(delta) = k A sum_{c_i < delta} (delta - c_i). On the segment where the first m cells
    # touch: F = k A (m delta - S_m) -> delta = (F / (k A) + S_m) / m, valid if c_m <= delta <= c_{m+1}.
    target = grip_force_n / (stiffness * cell_area_mm2)
    m = np.arange(1, clearance.size + 1)
    csum = np.cumsum(clearance)
    delta = (target + csum) / m
    upper = np.append(clearance[1:], np.inf)
    i = int(np.argmax((delta >= clearance) & (delta <= upper)))
    approach = float(delta[i])
    penetration = np.where(material, np.maximum(0.0, approach - (depth - dome)), 0.0)
    contact = Contact(approach, penetration, material, stiffness, cell_area_mm2)
    if contact.area_mm2 < min_area_mm2:
        raise GripMissError(
            f"{where}: contact area {contact.area_mm2:.2f} mm² is below the {min_area_mm2:g} mm² a grip "
            "needs (the pad barely touches the part)"
        )
    if contact.indentation_mm > max_indentation_mm:
        raise GripMissError(
            f"{where}: indentation {contact.indentation_mm:.2f} mm exceeds the gel's {max_indentation_mm:g} "
            "mm (the pad would bottom out on a contact this small)"
        )
    return contact
