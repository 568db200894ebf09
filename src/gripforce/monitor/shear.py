"""One jaw's shear state: the gel's displacement field since the grip, its rigid part and residual,
and, over the last moments, the stick region and the imprint's motion over the gel. After Dong,
Yuan and Adelson (2017) and Yuan, Li, Adelson and Srinivasan (2015).

Where a contact sticks, the gel under it moves with the object as one rigid body (translation
and rotation in the sensor's plane); where it starts to slip, at its edge first (Cattaneo-Mindlin
partial slip), the markers fall behind that rigid motion. So a rigid transform is fitted, in
closed form (Umeyama 1991), to the markers that moved over the last ``window_s``, the worst
dropped and the fit repeated; the moved markers within ``stick_tolerance_px`` of it are the
stick region, their share the stick ratio. Beside the markers, the object's imprint (Dong et
al.'s object-versus-marker motion): the frame of ``window_s`` ago is warped by the gel's
displacement since (the markers' displacements spread by a Gaussian of the lattice spacing);
what the current frame differs from it by is change the gel's motion does not explain: the
object moving over the gel, or leaving it. Both are measured over a window, not since the grip,
so a contact that re-seats and sticks again reads as sticking.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np

from gripforce.config import ConfigModel, within
from gripforce.monitor.markers import MarkerParams, MarkerTracker

__all__ = ["ShearState", "ShearParams", "rigid_fit", "JawShear"]


@dataclass(frozen=True)
class ShearState:
    """One jaw's shear state in one frame (px of the frame given)."""

    shift_px: tuple[float, float]
    """Since the grip: the rigid part's translation (x, y) at the moved markers' centroid."""
    rotation_deg: float
    """Since the grip: the rigid part's rotation in the sensor's plane."""
    residual_px: float
    """Since the grip: RMS distance of the moved markers from the rigid motion (the non-rigid part)."""
    moved: int
    """Markers displaced more than ``moved_px`` since the grip (the loaded region)."""
    stick_ratio: float
    """Over the window: the share of the moved markers that follow the rigid motion (1.0 with
    fewer than ``min_moved`` moved: a still gel sticks)."""
    imprint_change: float
    """Over the window: mean grey-level change (0..255) the gel's displacement does not explain."""
    markers_seen: float
    """The share of the reference markers found in this frame."""

    @property
    def shift_magnitude_px(self) -> float:
        return float(np.hypot(*self.shift_px))


def rigid_fit(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rotation ``R`` (2 x 2) and translation ``t`` (2,) minimising sum |R p + t - q|^2 over
    the rows p, q of ``source`` and ``target`` (Umeyama 1991, without scale)."""
    ps, qs = source.mean(0), target.mean(0)
    u, _, vt = np.linalg.svd((source - ps).T @ (target - qs))
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    rotation = vt.T @ np.diag([1.0, d]) @ u.T
    return rotation, qs - rotation @ ps


@dataclass(frozen=True)
class _Rigid:
    rotation: np.ndarray
    shift: np.ndarray
    errors: np.ndarray
    centre: np.ndarray


def _robust_rigid(src: np.ndarray, dst: np.ndarray, tolerance: float) -> _Rigid:
    keep = np.ones(len(src), bool)
    for _ in range(3):  # drop the markers that slip, fit the stick region again
        rotation, shift = rigid_fit(src[keep], dst[keep])
        errors = np.linalg.norm(src @ rotation.T + shift - dst, axis=1)
        new = errors <= max(tolerance, float(np.median(errors)))
        if new.sum() < 3 or (new == keep).all():
            break
        keep = new
    return _Rigid(rotation, shift, errors, src[keep].mean(0))


class ShearParams(ConfigModel):
    """The shear estimator's settings, in pixels of the frame given (a 320 x 240 Mini frame)."""

    moved_px: within(0.01, 100.0) = 1.0
    """A marker displaced more than this (since the grip, or over the window) has moved."""
    min_moved: within(3, 10_000, int) = 6
    """Fewer moved markers than this: no rigid fit (the stick ratio reads 1.0)."""
    stick_tolerance_px: within(0.01, 100.0) = 1.0
    """A moved marker within this of the rigid motion sticks."""
    window_frames: within(1, 1_000_000, int) = 5
    """The stick ratio and the imprint change compare the frame with the one this many frames back."""
    imprint_scale: within(1, 16, int) = 4
    """The imprint is compared at 1/``imprint_scale`` of the frame's size."""


class JawShear:
    """Follows one jaw's gel from the frame at grip time (``reference``, grey uint8)."""

    def __init__(
        self,
        reference: np.ndarray,
        params: ShearParams | None = None,
        markers: MarkerParams | None = None,
    ) -> None:
        self.params = params = params or ShearParams()
        self.tracker = MarkerTracker(reference, markers)
        h, w = reference.shape[:2]
        s = params.imprint_scale
        self._small = (max(1, w // s), max(1, h // s))
        ys, xs = np.mgrid[0 : self._small[1], 0 : self._small[0]].astype(np.float32)
        self._grid = np.stack([xs.ravel(), ys.ravel()], 1)
        self._history: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=params.window_frames + 1)
        self._history.append((self._shrink(reference), self.tracker.positions.copy()))

    SMOOTH = 1.0
    """The small frames' smoothing (Gaussian sigma, small frame's px)."""

    def _shrink(self, gray: np.ndarray) -> np.ndarray:
        small = cv2.resize(gray, self._small, interpolation=cv2.INTER_AREA).astype(np.float32)
        # smoothed over a pixel, so that a sub-pixel warp interpolates it (a marker is about two
        # pixels across at this size: unsmoothed, a shift of a quarter pixel reads as change)
        small = cv2.GaussianBlur(small, (0, 0), self.SMOOTH)
        return small - small.mean()  # a change of exposure is not a change of contact

    def _spread(self, at: np.ndarray, disp: np.ndarray) -> np.ndarray:
        """A dense displacement field (small frame's px, (h * w, 2)) from the markers': each
        marker's displacement splatted at its pixel, blurred by a Gaussian of the lattice spacing
        and divided by the blurred weights (a Nadaraya-Watson average, at image-filter cost)."""
        s = self.params.imprint_scale
        w, h = self._small
        acc = np.zeros((3, h, w), np.float32)
        cols = np.clip(np.rint(at[:, 0] / s).astype(int), 0, w - 1)
        rows = np.clip(np.rint(at[:, 1] / s).astype(int), 0, h - 1)
        np.add.at(acc[0], (rows, cols), 1.0)
        np.add.at(acc[1], (rows, cols), disp[:, 0] / s)
        np.add.at(acc[2], (rows, cols), disp[:, 1] / s)
        sigma = self.tracker.spacing_px / s
        blurred = [cv2.GaussianBlur(a, (0, 0), sigma, borderType=cv2.BORDER_CONSTANT) for a in acc]
        weight = np.maximum(blurred[0], 1e-6)
        return np.stack([(blurred[1] / weight).ravel(), (blurred[2] / weight).ravel()], 1)

    def update(self, gray: np.ndarray) -> ShearState:
        """The shear state of ``gray`` (same size as the reference)."""
        p = self.params
        disp = self.tracker.update(gray)
        ref, now = self.tracker.reference, self.tracker.positions.copy()
        small = self._shrink(gray)
        then_small, then = self._history[0]
        self._history.append((small, now))

        moved = np.linalg.norm(disp, axis=1) > p.moved_px
        if moved.sum() >= p.min_moved:
            fit = _robust_rigid(ref[moved], now[moved], p.stick_tolerance_px)
            residual = float(np.sqrt((fit.errors**2).mean()))
            step = fit.rotation @ fit.centre + fit.shift - fit.centre
            shift = (float(step[0]), float(step[1]))
            angle = float(np.degrees(np.arctan2(fit.rotation[1, 0], fit.rotation[0, 0])))
        else:
            residual, shift, angle = 0.0, (0.0, 0.0), 0.0

        recent = now - then
        moving = np.linalg.norm(recent, axis=1) > p.moved_px
        if moving.sum() >= p.min_moved:
            window = _robust_rigid(then[moving], now[moving], p.stick_tolerance_px)
            stick = float((window.errors <= p.stick_tolerance_px).mean())
        else:
            stick = 1.0

        # backward warp: the current frame at x shows what the old frame showed at x - field(x)
        field = self._spread(then, recent)
        maps = (self._grid - field).reshape(self._small[1], self._small[0], 2)
        predicted = cv2.remap(
            then_small, maps[..., 0], maps[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
        )
        return ShearState(
            shift_px=shift,
            rotation_deg=angle,
            residual_px=residual,
            moved=int(moved.sum()),
            stick_ratio=stick,
            imprint_change=float(np.abs(small - predicted).mean()),
            markers_seen=float(self.tracker.seen.mean()),
        )
