"""The marker gel: printed dots on the gel that move with its surface, and that surface's shear
in a pull (what the slip monitor follows; docs/simulator.md, "The marker gel").

**The lattice** was measured on the vendored GelSight Mini slip clip (``tests/data/slipset``,
320 x 240 at 0.0634 mm a pixel): the dots' median nearest-neighbour distance is 43.0 px (2.73 mm),
their dark blobs 167 px (a radius of 7.3 px at the monitor's threshold; the dot itself about
6.6 px, 0.42 mm), their centres 0.4 of the gel's level around them. The dots lie on a square
lattice centred on the pad.

**The shear** follows the pull's own contact law (:mod:`gripforce.sim.force_mode`, eq. 8,
Mindlin's partial slip). While the part sticks, the gel's surface under the stick region moves
with the part by the whole travel z, and the stick region shrinks from the contact's edge inward
as the load F nears the slip force F_s: for a circular contact its radius is
``c / a = (1 - F / F_s)^(1/3)`` (Johnson, *Contact Mechanics*, 1985, eq. 7.37). On a contact of
any shape this is applied to each point's depth into the contact (its distance from the
contact's edge over the deepest one's): a point deeper than ``1 - c / a`` sticks. A point of
the slip annulus has slid on the part, and is carried half the way at the edge, rising linearly
to the whole at the stick region's rim; beyond the contact the gel's shear fades over its
thickness h as ``exp(-d / h)`` from half at the edge. Once the part slips, the traction is
uniform at the kinetic force F_k: the gel's surface under the contact is sheared by
``F_k / k_t`` (a thin layer in simple shear), and the part slides over it by the rest of the
travel, ``z - F_k / k_t``, carrying its imprint. A twist is the same about the closing axis,
in degrees (k_r for k_t). Both are in the pad's own frame; the right jaw's image is the
mirror of the left's (:func:`gripforce.sim.grip.surface_coords`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from gripforce.sim.contact import Contact

__all__ = [
    "MARKER_PITCH_MM",
    "MARKER_RADIUS_MM",
    "MARKER_SHADE",
    "GelMotion",
    "gel_motion",
    "lattice_mm",
    "marker_positions_mm",
    "marker_shade",
]

MARKER_PITCH_MM = 2.73
"""The dots' spacing (measured on the vendored Mini clip: 43.0 px at 0.0634 mm/px)."""
MARKER_RADIUS_MM = 0.42
"""A dot's radius (6.6 px of the same clip)."""
MARKER_SHADE = 0.4
"""A dot's centre over the gel's level around it (the same clip: 25-36 grey levels in 61-71)."""


@dataclass(frozen=True)
class GelMotion:
    """One jaw's gel and part at one instant of a pull, in the pad's frame.

    A translation along ``direction_deg`` (from +y towards +z; 90 is the paper's pull) in mm, or
    for a twist a turn about the closing axis in degrees.
    """

    twist: bool
    direction_deg: float
    shear: float
    """How far the stick region (or, once sliding, the whole contact) moved with the part."""
    stick_share: float
    """c / a: 1 while the whole contact sticks, falling towards 0 as the load nears F_s; 0 sliding."""
    slide: float
    """How far the part has slid over the gel (its imprint's shift)."""

    @classmethod
    def at_rest(cls) -> GelMotion:
        return cls(False, 90.0, 0.0, 1.0, 0.0)


def gel_motion(
    travel: float,
    load: float,
    slip_load: float,
    stiffness: float,
    slipped: bool,
    twist: bool,
    direction_deg: float = 90.0,
) -> GelMotion:
    """The gel's motion from the pull's state (:class:`~gripforce.sim.force_mode.PullPhysics`:
    its travel z, its true load F, F_s, k_t and whether it slipped), as the module says."""
    if slipped:
        shear = min(max(load, 0.0) / stiffness, max(travel, 0.0))
        return GelMotion(twist, direction_deg, shear, 0.0, max(travel - shear, 0.0))
    ratio = min(max(load, 0.0) / slip_load, 1.0) if slip_load > 0 else 0.0
    return GelMotion(twist, direction_deg, travel, (1.0 - ratio) ** (1.0 / 3.0), 0.0)


def lattice_mm(fov_mm: tuple[float, float], pitch_mm: float = MARKER_PITCH_MM) -> np.ndarray:
    """The dots' rest positions (n, 2) as (wy, wz) mm from the pad centre: a square lattice of
    ``pitch_mm`` centred on the pad, every dot at least a radius inside the field of view."""
    axes = []
    for extent in fov_mm:
        n = int((extent - 2 * MARKER_RADIUS_MM) // pitch_mm) + 1
        axes.append((np.arange(n) - (n - 1) / 2) * pitch_mm)
    wy, wz = np.meshgrid(*axes)
    return np.stack([wy.ravel(), wz.ravel()], 1)


def _depth_maps(contact: Contact, fov_mm: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Each physics cell's depth into the contact (0 at its edge, 1 at the deepest point) and
    its distance outside the contact (mm; 0 inside)."""
    inside = contact.in_contact.astype(np.uint8)
    h, w = inside.shape
    cell = fov_mm[0] / w
    depth = cv2.distanceTransform(inside, cv2.DIST_L2, 5) * cell
    depth = depth / depth.max() if depth.max() > 0 else depth
    outside = cv2.distanceTransform(1 - inside, cv2.DIST_L2, 5) * cell
    return depth, outside


def _sample(field: np.ndarray, points: np.ndarray, fov_mm: tuple[float, float]) -> np.ndarray:
    """``field`` (h, w) over the pad, at ``points`` (n, 2) (wy, wz) mm: the nearest cell's value."""
    h, w = field.shape
    col = np.clip(np.rint(points[:, 0] / fov_mm[0] * w + (w - 1) / 2), 0, w - 1).astype(int)
    row = np.clip(np.rint(-points[:, 1] / fov_mm[1] * h + (h - 1) / 2), 0, h - 1).astype(int)
    return field[row, col]


def _carried_share(
    contact: Contact,
    points: np.ndarray,
    fov_mm: tuple[float, float],
    stick_share: float,
    sliding: bool,
    gel_mm: float,
) -> np.ndarray:
    """The share of the stick region's motion each point at ``points`` (pad frame, mm) takes."""
    depth, outside = _depth_maps(contact, fov_mm)
    d_in, d_out = _sample(depth, points, fov_mm), _sample(outside, points, fov_mm)
    if sliding:
        edge = 1.0
        share = np.ones_like(d_in)
    else:
        edge = 0.5
        annulus = max(1.0 - stick_share, 1e-9)
        share = np.where(d_in >= annulus, 1.0, 0.5 + 0.5 * d_in / annulus)
    return np.where(d_out > 0, edge * np.exp(-d_out / gel_mm), share)


def marker_positions_mm(
    contact: Contact, motion: GelMotion, fov_mm: tuple[float, float], gel_mm: float, mirrored: bool
) -> np.ndarray:
    """The dots' positions (n, 2) (wy, wz) mm in the jaw's own image frame under ``motion``.

    The stick region moves against the pad with the part, whose motion against the pad is the
    pull's opposite (the gripper pulls off the part along +z): dots and imprint move along -e.
    ``mirrored``: the right jaw, whose image is the mirror of the left's along wy.
    """
    rest = lattice_mm(fov_mm)
    if motion.shear == 0.0:
        return rest
    flip = np.array([-1.0 if mirrored else 1.0, 1.0])
    frame = rest * flip  # into the left jaw's frame, where the pull's direction is given
    share = _carried_share(contact, rest, fov_mm, motion.stick_share, motion.stick_share == 0.0, gel_mm)
    if motion.twist:
        angle = -np.deg2rad(motion.shear * share)
        c, s = np.cos(angle), np.sin(angle)
        moved = np.stack([c * frame[:, 0] - s * frame[:, 1], s * frame[:, 0] + c * frame[:, 1]], 1)
    else:
        e = np.array(
            [math.cos(math.radians(motion.direction_deg)), math.sin(math.radians(motion.direction_deg))]
        )
        moved = frame - (motion.shear * share)[:, None] * e
    return moved * flip


def marker_shade(points_mm: np.ndarray, fov_mm: tuple[float, float], width: int, height: int) -> np.ndarray:
    """(height, width) float32 factors on the rendered frame: :data:`MARKER_SHADE` at each dot's
    centre, an anti-aliased disc of :data:`MARKER_RADIUS_MM`, 1 elsewhere."""
    sx, sy = fov_mm[0] / width, fov_mm[1] / height
    cols = points_mm[:, 0] / sx + (width - 1) / 2
    rows = -points_mm[:, 1] / sy + (height - 1) / 2
    radius = MARKER_RADIUS_MM / sx
    cover = np.zeros((height, width), np.float32)
    reach = int(math.ceil(radius + 1))
    for x, y in zip(cols, rows, strict=True):
        x0, x1 = max(int(x) - reach, 0), min(int(x) + reach + 2, width)
        y0, y1 = max(int(y) - reach, 0), min(int(y) + reach + 2, height)
        if x0 >= x1 or y0 >= y1:
            continue
        yy, xx = np.mgrid[y0:y1, x0:x1]
        # a pixel's covered share, linear over the one pixel about the rim
        disc = np.clip(radius + 0.5 - np.hypot(xx - x, yy - y), 0.0, 1.0)
        cover[y0:y1, x0:x1] = np.maximum(cover[y0:y1, x0:x1], disc)
    return 1.0 - (1.0 - MARKER_SHADE) * cover
