"""Surface depth of parametric gearbox parts, as one jaw sees them.

Every function here returns the *depth* of the part's surface behind a reference plane, in mm,
at surface coordinates ``(a, c)`` in mm: the distance along the jaw's closing axis from the
plane through the part's outermost point towards the part. Depth 0 is the most protruding
surface; larger is further from the jaw; ``inf`` where no material lies under the point.

Surface coordinates: for a *face* grip, ``(a, c)`` lie in the flat face with the origin at
the part's axis; for a *lateral* grip, ``a`` runs along the part's axis and ``c`` across it,
with ``c = 0`` on the line where the jaw touches the cylinder.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = [
    "NO_MATERIAL",
    "chamfer_drop",
    "gear_material",
    "gear_lateral_extent",
    "cylinder_extent",
]

NO_MATERIAL = np.inf

_PRESSURE_ANGLE = np.deg2rad(20.0)  # standard involute gears (ISO 53)


def chamfer_drop(distance_to_edge: np.ndarray, size: float) -> np.ndarray:
    """Extra depth of a 45-degree chamfer of leg ``size`` at ``distance_to_edge`` (mm) inside an edge."""
    if size <= 0:
        return np.zeros_like(distance_to_edge)
    return np.clip(size - distance_to_edge, 0.0, size)


def gear_material(r: np.ndarray, phi: np.ndarray, module: float, teeth: int, phase: float) -> np.ndarray:
    """Whether polar point ``(r, phi)`` lies in a spur gear's toothed outline (no bore or web).

    Teeth are trapezoids approximating the involute: tooth half-thickness (arc) at radius r is
    ``pi*m/4 - (r - r_p) * tan(20 deg)``, so ~0.42 m at the tip (addendum m) and wider towards
    the root (dedendum 1.25 m). Tooth 0 is centred at angle ``phase`` (rad).
    """
    r_p = module * teeth / 2.0
    r_f = r_p - 1.25 * module
    r_a = r_p + module
    pitch = 2.0 * np.pi / teeth
    psi = np.mod(phi - phase + pitch / 2.0, pitch) - pitch / 2.0
    half_thickness = np.pi * module / 4.0 - (r - r_p) * np.tan(_PRESSURE_ANGLE)
    with np.errstate(divide="ignore", invalid="ignore"):
        in_tooth = np.abs(psi) * r <= half_thickness
    return (r <= r_f) | ((r <= r_a) & in_tooth)


def gear_lateral_extent(
    c: np.ndarray, module: float, teeth: int, phase: float, samples: int = 64
) -> np.ndarray:
    """Outermost x of a spur gear's outline at height ``c`` (mm) across its axis, the jaw lying
    along +x: the profile a flat jaw pressed on the teeth meets. ``-inf`` beyond the tip circle.

    Computed on a 1-D table over c (it depends on c only) and interpolated.
    """
    r_a = module * (teeth / 2.0 + 1.0)
    c = np.asarray(c, dtype=np.float64)
    table_c, table_x = _gear_extent_table(module, teeth, phase, samples)
    out = np.interp(c, table_c, table_x, left=-np.inf, right=-np.inf)
    return np.where(np.abs(c) <= r_a, out, -np.inf)


@lru_cache(maxsize=64)
def _gear_extent_table(
    module: float, teeth: int, phase: float, samples: int
) -> tuple[np.ndarray, np.ndarray]:
    r_p = module * teeth / 2.0
    r_f = r_p - 1.25 * module
    r_a = r_p + module
    table_c = np.linspace(-r_a, r_a, 8193)
    radii = np.linspace(r_f, r_a, samples)[:, None]
    with np.errstate(invalid="ignore"):
        phi = np.arcsin(np.clip(table_c[None, :] / radii, -1.0, 1.0))
        x = radii * np.cos(phi)
    inside = (np.abs(table_c)[None, :] <= radii) & gear_material(radii, phi, module, teeth, phase)
    x = np.where(inside, x, -np.inf)
    root = np.where(np.abs(table_c) <= r_f, np.sqrt(np.maximum(r_f**2 - table_c**2, 0.0)), -np.inf)
    table_x = np.maximum(x.max(axis=0), root)
    finite = np.isfinite(table_x)
    return table_c[finite], table_x[finite]


def cylinder_extent(c: np.ndarray, radius: np.ndarray | float) -> np.ndarray:
    """Outermost x of a circle of ``radius`` at height ``c``; ``-inf`` beyond it."""
    radius = np.asarray(radius, dtype=np.float64)
    inside = np.abs(c) < radius
    return np.where(inside, np.sqrt(np.maximum(radius**2 - np.square(c), 0.0)), -np.inf)
