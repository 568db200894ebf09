"""What the learned slip monitor sees of a grip: per frame pair, a fixed vector of features.

Causal: frame ``t``'s vector uses frames up to ``t`` only (the frame at grip time, the previous
frame and the last ``window_frames``). Per jaw and frame (``RAW``) it records the classical
monitor's shear state since the grip (markers, ``shear.JawShear``) and what a small copy of the
frame (80 x 60) shows without markers: its change since the grip and since the last frame, dense
optical flow from the last frame (Farneback, OpenCV; its mean, magnitude, divergence and curl),
and the imprint's texture (the frame against itself blurred). Over the window those become
``WINDOW`` features per jaw; the vector is their maximum over both jaws, then their minimum (so it
does not depend on which jaw is called left).
"""

from __future__ import annotations

from collections import deque

import cv2
import numpy as np

from gripforce.monitor.markers import MarkerParams, MonitorError
from gripforce.monitor.shear import JawShear, ShearParams, ShearState
from gripforce.monitor.slip import FrameSize, MonitorParams, Settling, jaw_named, to_gray

__all__ = ["RAW", "WINDOW", "FEATURES", "FEATURE_SETS", "GripFeatures", "GripWatch", "window_vector"]

SMALL = (80, 60)
"""The small copy's size (w, h): a quarter of the Mini's 320 x 240, where the markers blur out."""

RAW = (
    "shift_x_px",
    "shift_y_px",
    "rotation_deg",
    "residual_px",
    "moved",
    "stick_ratio",
    "imprint_change",
    "markers_seen",
    "change_since_grip",
    "change_since_last",
    "flow_x",
    "flow_y",
    "flow_magnitude",
    "flow_divergence",
    "flow_curl",
    "texture",
    "contrast",
)
_R = {name: i for i, name in enumerate(RAW)}

MARKER_WINDOW = (
    "shift_px",
    "shift_px_delta",
    "rotation_abs_deg",
    "residual_px",
    "stick_ratio_min",
    "imprint_change_max",
    "markers_seen",
)
"""The window's values that come from the marker field (the classical shear state)."""

WINDOW = (
    "change_since_last_mean",
    "change_since_last_max",
    "flow_magnitude_mean",
    "flow_magnitude_max",
    "flow_divergence_mean",
    "flow_curl_abs_mean",
    "flow_sum_magnitude",
    "change_since_grip",
    "change_since_grip_delta",
    *MARKER_WINDOW,
    "texture",
    "texture_delta",
    "contrast_delta",
    "texture_vs_grip",
    "contrast_vs_grip",
    "change_since_grip_vs_texture",
    "texture_delta_vs_grip",
)
FEATURES = tuple(f"{name}_{how}" for how in ("max", "min") for name in WINDOW)
"""The names of a vector's entries, in order."""

FEATURE_SETS: dict[str, tuple[str, ...]] = {
    "markers": tuple(f for f in FEATURES if f.rsplit("_", 1)[0] in MARKER_WINDOW),
    "all": FEATURES,
}
"""The inputs a learned monitor may be fitted on: the marker field's features alone (the shear
state's), or those and the small frame's (change, flow, texture)."""


def window_vector(rows: np.ndarray, grip: np.ndarray) -> np.ndarray:
    """The vector of the last frame of ``rows`` ((frames, 2 jaws, RAW), oldest first, at most the
    window) given the grip frame's raw values ``grip`` ((2, RAW))."""
    r = _R
    cur, old = rows[-1], rows[0]
    shift = np.hypot(cur[:, r["shift_x_px"]], cur[:, r["shift_y_px"]])
    shift_old = np.hypot(old[:, r["shift_x_px"]], old[:, r["shift_y_px"]])
    flow_sum = rows[:, :, [r["flow_x"], r["flow_y"]]].sum(0)
    texture0 = grip[:, r["texture"]] + 1e-3
    per_jaw = np.stack(
        [
            rows[:, :, r["change_since_last"]].mean(0),
            rows[:, :, r["change_since_last"]].max(0),
            rows[:, :, r["flow_magnitude"]].mean(0),
            rows[:, :, r["flow_magnitude"]].max(0),
            rows[:, :, r["flow_divergence"]].mean(0),
            np.abs(rows[:, :, r["flow_curl"]]).mean(0),
            np.hypot(flow_sum[:, 0], flow_sum[:, 1]),
            cur[:, r["change_since_grip"]],
            cur[:, r["change_since_grip"]] - old[:, r["change_since_grip"]],
            shift,
            shift - shift_old,
            np.abs(cur[:, r["rotation_deg"]]),
            cur[:, r["residual_px"]],
            rows[:, :, r["stick_ratio"]].min(0),
            rows[:, :, r["imprint_change"]].max(0),
            cur[:, r["markers_seen"]],
            cur[:, r["texture"]],
            cur[:, r["texture"]] - old[:, r["texture"]],
            cur[:, r["contrast"]] - old[:, r["contrast"]],
            cur[:, r["texture"]] / texture0,
            cur[:, r["contrast"]] / (grip[:, r["contrast"]] + 1e-3),
            cur[:, r["change_since_grip"]] / texture0,
            (cur[:, r["texture"]] - old[:, r["texture"]]) / texture0,
        ],
        axis=1,
    )  # (2 jaws, WINDOW)
    return np.concatenate([per_jaw.max(0), per_jaw.min(0)]).astype(np.float32)


def _shear_row(s: ShearState) -> list[float]:
    return [
        s.shift_px[0],
        s.shift_px[1],
        s.rotation_deg,
        s.residual_px,
        float(s.moved),
        s.stick_ratio,
        s.imprint_change,
        s.markers_seen,
    ]


_IMAGE_RAW = len(RAW) - RAW.index("change_since_grip")
"""The raw values after the shear state's: what the small frame shows."""


class _Jaw:
    """One jaw's raw values frame by frame, against its frame at grip time. Without ``image`` the
    small frame's values are NaN (not computed): a model fitted on the markers alone reads none."""

    def __init__(
        self, rgb: np.ndarray, gray: np.ndarray, shear: ShearParams, markers: MarkerParams, image: bool
    ) -> None:
        self.shear = JawShear(gray, shear, markers)
        self.image = image
        self.grip = self._small(rgb)
        self.last = cv2.cvtColor(self.grip.astype(np.uint8), cv2.COLOR_RGB2GRAY)

    @staticmethod
    def _small(rgb: np.ndarray) -> np.ndarray:
        return cv2.resize(rgb, SMALL, interpolation=cv2.INTER_AREA).astype(np.float32)

    def update(self, rgb: np.ndarray, gray: np.ndarray) -> tuple[ShearState, list[float]]:
        state = self.shear.update(gray)
        if not self.image:
            return state, _shear_row(state) + [float("nan")] * _IMAGE_RAW
        small = self._small(rgb)
        small_gray = cv2.cvtColor(small.astype(np.uint8), cv2.COLOR_RGB2GRAY)
        flow = cv2.calcOpticalFlowFarneback(self.last, small_gray, None, 0.5, 2, 9, 3, 5, 1.1, 0)  # (h, w, 2)
        fx, fy = flow[..., 0], flow[..., 1]
        divergence = np.gradient(fx, axis=1) + np.gradient(fy, axis=0)
        curl = np.gradient(fy, axis=1) - np.gradient(fx, axis=0)
        row = _shear_row(state) + [
            float(np.abs(small - self.grip).mean()),
            float(np.abs(small_gray.astype(np.float32) - self.last.astype(np.float32)).mean()),
            float(fx.mean()),
            float(fy.mean()),
            float(np.hypot(fx, fy).mean()),
            float(divergence.mean()),
            float(curl.mean()),
            float(np.abs(small - cv2.GaussianBlur(small, (0, 0), 6)).mean()),
            float(small.std()),
        ]
        self.last = small_gray
        return state, row


class GripFeatures:
    """Both jaws' feature vector, frame by frame, from the grip's first frame pair on.

    The first pair given to :meth:`update` is the grip's reference (its vector shows no motion).
    Frames are RGB (as the sensor drivers and video files deliver them), one size for both jaws.
    """

    def __init__(
        self,
        window_frames: int,
        shear: ShearParams | None = None,
        markers: MarkerParams | None = None,
        image: bool = True,
    ) -> None:
        self.window_frames = window_frames
        self.image = image
        self.shear = shear or ShearParams()
        self.markers = markers or MarkerParams()
        self._jaws: list[_Jaw] | None = None
        self._rows: deque[np.ndarray] = deque(maxlen=window_frames)
        self._grip_row: np.ndarray | None = None

    def reset(self) -> None:
        """Forgets the grip: the next pair is the new reference."""
        self._jaws = None
        self._rows.clear()
        self._grip_row = None

    def update(
        self, left: np.ndarray, right: np.ndarray, grays: tuple[np.ndarray, np.ndarray]
    ) -> tuple[tuple[ShearState, ShearState], np.ndarray]:
        """Both jaws' shear states and the feature vector (``FEATURES``) of this pair; ``grays``
        are the same frames in grey (the marker tracker's input)."""
        frames = (left, right)
        if self._jaws is None:
            jaws = []
            for side, f, g in zip(("left", "right"), frames, grays):
                with jaw_named(side):
                    jaws.append(_Jaw(f, g, self.shear, self.markers, self.image))
            self._jaws = jaws
        answers = []
        for side, jaw, f, g in zip(("left", "right"), self._jaws, frames, grays):
            with jaw_named(side):
                answers.append(jaw.update(f, g))
        states, rows = zip(*answers)
        row = np.asarray(rows, np.float32)
        if self._grip_row is None:
            self._grip_row = row
        self._rows.append(row)
        return (states[0], states[1]), window_vector(np.stack(self._rows), self._grip_row)


class GripWatch:
    """A grip's feature vectors from the moment it is armed: by :meth:`arm`, or once both gels
    have settled (``Settling``, with ``params``' settle_s and still_px). What the learned monitor
    scores, and what it is fitted on (``learned_fit.trial_vectors``), frame for frame. Without
    ``image`` the vector's small-frame features are NaN (see ``_Jaw``)."""

    def __init__(
        self, fps: float, window_frames: int, params: MonitorParams | None = None, image: bool = True
    ) -> None:
        self.params = params = params or MonitorParams()
        self._settling = Settling(fps, params)
        self._size = FrameSize()
        self._features = GripFeatures(window_frames, params.shear, params.markers, image)
        self._armed = False

    @property
    def armed(self) -> bool:
        return self._armed

    def arm(self) -> None:
        """The next pair is the grip's reference, settled or not."""
        self._features.reset()
        self._size.reset()
        self._armed = True

    def rearm(self) -> None:
        """Forgets the grip: waits for the gels to settle again, and arms then."""
        self._features.reset()
        self._settling.reset()
        self._size.reset()
        self._armed = False

    def update(
        self, left: np.ndarray, right: np.ndarray
    ) -> tuple[tuple[ShearState, ShearState], np.ndarray] | None:
        """Both jaws' shear states and this pair's vector; None while waiting for the gels to
        settle. The pair that completes the settling is the reference."""
        for side, f in (("left", left), ("right", right)):
            if f.ndim != 3 or f.shape[2] != 3:
                raise MonitorError(
                    f"{side}: frame is {f.shape}: the learned monitor takes RGB frames (h, w, 3)"
                )
        if left.shape != right.shape:
            raise MonitorError(
                f"right: frame is {right.shape[1]}x{right.shape[0]} px, the left's {left.shape[1]}x"
                f"{left.shape[0]}: both jaws' frames must be of one size"
            )
        self._size.check(left, right)
        width = self.params.watch_width_px
        grays = (to_gray(left, width), to_gray(right, width))
        if not self._armed:
            if not self._settling.update(grays):
                return None
            self._armed = True
        return self._features.update(left, right, grays)
