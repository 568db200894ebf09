"""The gel's markers: found in a frame, followed from frame to frame.

GelSight Minis (and R1.5s with a marker gel) carry a lattice of dark dots printed on the gel.
They move with the gel's surface, so their displacement since the grip is the gel's shear
field (Yuan et al. 2015). They are found as dark blobs against the frame blurred at the
marker spacing, and followed by nearest neighbour from the previous frame, bounded at
under half the lattice spacing so that a marker never jumps to its neighbour. A shake moves the
gel about that far between two frames at 25 fps, so each marker's search starts where pyramidal
Lucas-Kanade optical flow (OpenCV) carries it from the previous frame, not where it was. A jump
of more than half a spacing in one frame cannot be told from its neighbour's on a regular
lattice, and lands on it (a test shows it): the camera's frame rate must keep up with the shake.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.spatial import cKDTree

from gripforce.config import ConfigModel, within
from gripforce.errors import GripforceError

__all__ = ["MonitorError", "MarkerParams", "find_markers", "MarkerTracker"]


class MonitorError(GripforceError, ValueError):
    """A frame the monitor cannot watch: no markers to follow, or of another size than the grip's."""


class MarkerParams(ConfigModel):
    """How markers are told from the gel, in grey levels and pixels of the frame given."""

    background_sigma_px: within(1.0, 100.0) = 8.0
    """The blur that takes the markers out of the frame, leaving the gel's shading."""
    darker_by: within(1.0, 255.0) = 12.0
    """A marker pixel is this many grey levels (0..255) darker than the blurred frame."""
    min_area_px: within(1, 10_000, int) = 12
    """A dark blob smaller than this is noise, not a marker."""
    max_area_px: within(1, 100_000, int) = 500
    """A dark blob larger than this is the contact's edge, not a marker."""


def find_markers(gray: np.ndarray, params: MarkerParams | None = None) -> np.ndarray:
    """The markers' centroids in one grey frame (uint8 or float 0..255), as (n, 2) (x, y) px."""
    params = params or MarkerParams()
    g = gray.astype(np.float32, copy=False)
    dark = cv2.GaussianBlur(g, (0, 0), params.background_sigma_px) - g
    mask = cv2.morphologyEx((dark > params.darker_by).astype(np.uint8), cv2.MORPH_OPEN, _KERNEL)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask)
    area = stats[1:, cv2.CC_STAT_AREA]
    keep = (area >= params.min_area_px) & (area <= params.max_area_px)
    # each blob's centroid weighted by how dark its pixels are: sub-pixel, where a binary
    # mask's centroid moves in steps as the dot crosses pixel edges
    ys, xs = np.nonzero(labels)
    which = labels[ys, xs]
    weight = dark[ys, xs] - params.darker_by
    total = np.bincount(which, weight, count)[1:]
    cx = np.bincount(which, weight * xs, count)[1:] / np.maximum(total, 1e-9)
    cy = np.bincount(which, weight * ys, count)[1:] / np.maximum(total, 1e-9)
    return np.stack([cx, cy], 1)[keep]


_KERNEL = np.ones((3, 3), np.uint8)


def _as_uint8(gray: np.ndarray) -> np.ndarray:
    return gray if gray.dtype == np.uint8 else np.clip(gray, 0, 255).astype(np.uint8)


class MarkerTracker:
    """Follows the markers found in the reference frame through later frames.

    ``positions`` always holds one row per reference marker: a marker not found in a frame (hidden
    by a dark edge of the contact, say) keeps its last position and is counted as not seen.
    """

    def __init__(self, reference: np.ndarray, params: MarkerParams | None = None) -> None:
        self.params = params = params or MarkerParams()
        self.reference = find_markers(reference, params)
        if len(self.reference) < 6:
            raise MonitorError(
                f"the reference frame shows {len(self.reference)} markers: a marker gel shows dozens "
                "(is this a gel without markers, or a dark or blank frame?)"
            )
        distances, _ = cKDTree(self.reference).query(self.reference, 2)
        self.spacing_px = float(np.median(distances[:, 1]))
        self.positions = self.reference.copy()
        self.seen = np.ones(len(self.reference), bool)
        self._previous = _as_uint8(reference)
        # a window about the lattice spacing, and pyramid levels for a shake's motion
        window = int(2 * round(self.spacing_px / 2) + 1)
        self._flow = {"winSize": (window, window), "maxLevel": 3}

    def update(self, gray: np.ndarray) -> np.ndarray:
        """Moves each marker to the nearest marker of ``gray`` within 0.45 spacings of where
        optical flow carries it; returns the displacements since the reference, (n, 2) px."""
        if gray.shape[:2] != self._previous.shape[:2]:
            h, w = self._previous.shape[:2]
            raise MonitorError(
                f"frame is {gray.shape[1]}x{gray.shape[0]} px: the grip's reference frame is {w}x{h} px"
            )
        current = _as_uint8(gray)
        start = self.positions.astype(np.float32).reshape(-1, 1, 2)
        carried, ok, _ = cv2.calcOpticalFlowPyrLK(self._previous, current, start, None, **self._flow)
        self._previous = current
        predicted = np.where(ok.reshape(-1, 1) == 1, carried.reshape(-1, 2), self.positions)
        self.positions = predicted.astype(np.float64)
        found = find_markers(current, self.params)
        self.seen[:] = False
        if len(found):
            d, j = cKDTree(found).query(self.positions, distance_upper_bound=0.45 * self.spacing_px)
            ok = np.isfinite(d)
            # two markers may not take one blob: the nearer keeps it
            order = np.argsort(d[ok])
            idx = np.flatnonzero(ok)[order]
            _, first = np.unique(j[idx], return_index=True)
            take = idx[first]
            self.positions[take] = found[j[take]]
            self.seen[take] = True
        return self.positions - self.reference
