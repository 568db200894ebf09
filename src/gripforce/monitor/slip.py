"""The slip monitor: both jaws' shear states frame by frame, and SLIP when a stick region collapses."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from typing import Annotated, Any, Literal

import cv2
import numpy as np
from pydantic import AfterValidator, Field, Strict

from gripforce.config import ConfigModel, within
from gripforce.monitor.markers import MarkerParams, MarkerTracker, MonitorError
from gripforce.monitor.shear import JawShear, ShearParams, ShearState

__all__ = [
    "MonitorParams",
    "MonitorFrame",
    "SlipMonitor",
    "Settling",
    "FrameSize",
    "PairClock",
    "State",
    "jaw_named",
    "to_gray",
]

State = Literal["waiting", "stick", "slip", "disarmed"]
"""waiting: for the gels to settle; stick: watching a grip that holds; slip: SLIP raised;
disarmed: told to stop watching (the gripper is about to open) until armed again."""


def _above_zero(value: float) -> float:
    if not value > 0:  # inf is allowed: it turns the criterion off
        raise ValueError("must be > 0 (inf turns the criterion off)")
    return value


class MonitorParams(ConfigModel):
    """The monitor's settings; times in seconds, so that they hold at any frame rate. The SLIP
    thresholds' defaults are set from the physics, not fitted: ``gripforce bench slip --fit``
    fits them on the slip set's training trials (docs/monitor.md)."""

    watch_width_px: within(32, 4096, int) = 320
    """Frames wider than this are watched shrunk to it (area averaging, the aspect kept): every
    pixel setting here, in ``shear`` and in ``markers`` is one of a frame this wide, as the slip
    set's 320 x 240 Mini frames are. A VGA stream (an R1.5 with a marker gel, a DIGIT's VGA mode)
    is then watched at the scale the thresholds were set at, and within a 60 fps period
    (docs/monitor.md, "Speed"). The shear states' pixels are the watched frame's."""
    settle_s: within(0.0, 60.0) = 0.2
    """Unless armed by the caller, the monitor arms once both gels have been still this long."""
    still_px: within(0.0, 100.0) = 0.3
    """Still: the markers moved less than this (mean, px of a 320 x 240 frame) since the last frame."""
    stick_ratio_min: within(0.0, 1.0) = 0.5
    """SLIP when fewer than this share of a jaw's moved markers follow its rigid motion (half the
    contact slipping, Cattaneo-Mindlin's collapse of the stick region); 0 turns it off ..."""
    imprint_change_max: Annotated[float, Strict(), AfterValidator(_above_zero)] = 2.5
    """... or the imprint changed by more than this (grey levels, 0..255) beyond what the gel's
    motion explains over the window (a still Mini gel: 0.35; the vendored training clip's shake:
    up to 1.1; a synthetic gel moved rigidly by 2.5 deg and 5 px: 1.8; an object sliding 6 px a
    frame over it: 6); inf turns it off ..."""
    hold_s: within(0.0, 10.0) = 0.12
    """... for this long without a break (3 frames at 25 fps)."""
    shear: ShearParams = Field(default_factory=ShearParams)
    markers: MarkerParams = Field(default_factory=MarkerParams)


@dataclass(frozen=True)
class MonitorFrame:
    """What the monitor says of one frame pair."""

    index: int
    time_s: float
    state: State
    jaws: tuple[ShearState, ShearState] | None
    """Both jaws' shear states since the grip; None while waiting for the grip to settle, or
    disarmed."""
    slip_since_s: float | None
    """When SLIP was first raised (the time of the frame that completed ``hold_s``)."""
    slip_score: float | None = None
    """The learned monitor's score of this pair (0..1; ``LearnedMonitor``); None from the classical."""

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON types, as ``gripforce monitor --json`` prints and the service streams."""
        body: dict[str, Any] = {"index": self.index, "time_s": round(self.time_s, 4), "state": self.state}
        if self.jaws is not None:
            body["jaws"] = [asdict(s) for s in self.jaws]
        if self.slip_since_s is not None:
            body["slip_since_s"] = round(self.slip_since_s, 4)
        if self.slip_score is not None:
            body["slip_score"] = round(self.slip_score, 4)
        return body


@contextmanager
def jaw_named(side: str) -> Iterator[None]:
    """Names the jaw in what the monitor refuses of its frame."""
    try:
        yield
    except MonitorError as exc:
        raise MonitorError(f"{side}: {exc}") from None


def to_gray(frame: np.ndarray, width_px: int | None = None) -> np.ndarray:
    """The frame in grey (RGB in, or grey already), shrunk by area averaging to ``width_px``
    wide (aspect kept) where it is wider: the size the monitor's pixel settings are of."""
    gray = frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
    h, w = gray.shape[:2]
    if width_px is None or w <= width_px:
        return gray
    return cv2.resize(gray, (width_px, max(1, round(h * width_px / w))), interpolation=cv2.INTER_AREA)


class FrameSize:
    """The size (as given, before :func:`to_gray` shrinks them) of the frames a grip is watched
    in: set by the first pair since :meth:`reset`, and every later frame must have it."""

    def __init__(self) -> None:
        self.size: tuple[int, int] | None = None

    def reset(self) -> None:
        self.size = None

    def check(self, left: np.ndarray, right: np.ndarray) -> None:
        """Raises MonitorError naming the jaw whose frame is of another size."""
        for side, frame in (("left", left), ("right", right)):
            h, w = frame.shape[:2]
            if self.size is None:
                self.size = (w, h)
            elif (w, h) != self.size:
                raise MonitorError(
                    f"{side}: frame is {w}x{h} px: the grip's reference frame is "
                    f"{self.size[0]}x{self.size[1]} px"
                )


class PairClock:
    """A monitor's time for each frame pair: the pair's index over ``fps``, or, where the caller
    gives capture times, the time since the first pair's (one or the other for a whole stream)."""

    def __init__(self, fps: float) -> None:
        self.fps = fps
        self.index = -1  # the last pair's index (-1 before the first)
        self._first: float | None = None

    def time(self, time_s: float | None) -> float:
        """The next pair's time (s); counts it (``index``)."""
        self.index += 1
        if time_s is not None and not np.isfinite(time_s):
            raise MonitorError(f"time_s: {time_s!r} at frame pair {self.index}: must be a finite number")
        if self.index == 0 and time_s is not None:
            self._first = time_s
        if (time_s is None) != (self._first is None):
            raise MonitorError(
                f"time_s: {time_s!r} at frame pair {self.index}: give every pair's capture time, or none"
            )
        if time_s is None or self._first is None:
            return self.index / self.fps
        return time_s - self._first


class Settling:
    """Whether both gels have been still for ``settle_s`` since watching began (or :meth:`reset`).

    A camera's first frame may be stale (the slip set's trials often start with a frame from
    before the grasp), and a grip settles before it holds: either monitor arms only once the
    markers have moved less than ``still_px`` a frame for ``settle_s``.
    """

    def __init__(self, fps: float, params: MonitorParams) -> None:
        self.params = params
        self._frames = max(1, round(params.settle_s * fps))
        self.reset()

    def reset(self) -> None:
        self._trackers: list[MarkerTracker] | None = None
        self._last: list[np.ndarray] = []
        self._still = 0

    def update(self, grays: Sequence[np.ndarray]) -> bool:
        """Takes the next grey frame pair; True once the gels have settled."""
        if self._trackers is None:
            trackers = []
            for side, g in zip(("left", "right"), grays):
                with jaw_named(side):
                    trackers.append(MarkerTracker(g, self.params.markers))
            self._trackers = trackers
            self._last = [t.positions.copy() for t in trackers]
            return False
        moves = []
        for k, (side, tracker, g) in enumerate(zip(("left", "right"), self._trackers, grays)):
            with jaw_named(side):
                tracker.update(g)
            moves.append(float(np.linalg.norm(tracker.positions - self._last[k], axis=1).mean()))
            self._last[k] = tracker.positions.copy()
        self._still = self._still + 1 if max(moves) < self.params.still_px else 0
        return self._still >= self._frames


class SlipMonitor:
    """Watches two jaws' tactile streams from grip time on.

    Feed it frame pairs (RGB as the sensor drivers deliver them, or grey; one size) with
    :meth:`update`. It arms itself once both gels have settled after the grip, or when
    :meth:`arm` is called (a rig calls it when the gripper reports the grip). SLIP, once
    raised, stays raised until :meth:`arm` or :meth:`rearm` is called. :meth:`disarm` stops the
    watch before the gripper opens (a part let go looks like a part lost): the pairs after it are
    answered ``disarmed``, unread, until :meth:`arm` or :meth:`rearm`.
    """

    def __init__(self, fps: float, params: MonitorParams | None = None) -> None:
        if not (fps > 0 and np.isfinite(fps)):
            raise MonitorError(f"fps: {fps!r}: must be a finite number above 0")
        self.fps = float(fps)
        self.params = params = params or MonitorParams()
        self._hold_frames = max(1, round(params.hold_s * fps))
        self._jaws: list[JawShear] | None = None
        self._settling = Settling(fps, params)
        self._size = FrameSize()
        self._over = 0
        self._slip_since: float | None = None
        self._disarmed = False
        self._clock = PairClock(self.fps)

    def arm(self, left: np.ndarray, right: np.ndarray) -> None:
        """Takes this frame pair as the grip's reference and clears SLIP."""
        self._size.reset()
        self._size.check(left, right)
        width = self.params.watch_width_px
        self._arm([to_gray(left, width), to_gray(right, width)])
        self._disarmed = False

    def _arm(self, grays: Sequence[np.ndarray]) -> None:
        p = self.params
        jaws = []
        for side, g in zip(("left", "right"), grays, strict=True):
            with jaw_named(side):
                jaws.append(JawShear(g, p.shear, p.markers))
        self._jaws = jaws
        self._over = 0
        self._slip_since = None

    def rearm(self) -> None:
        """Forgets the grip: waits for the gels to settle again and arms then (clears SLIP)."""
        self._forget(disarmed=False)

    def disarm(self) -> None:
        """Forgets the grip and stops watching (clears SLIP): a rig calls it before its gripper
        opens. The pairs after it are answered ``disarmed`` until :meth:`arm` or :meth:`rearm`."""
        self._forget(disarmed=True)

    def _forget(self, disarmed: bool) -> None:
        self._jaws = None
        self._settling.reset()
        self._size.reset()
        self._over = 0
        self._slip_since = None
        self._disarmed = disarmed

    @property
    def armed(self) -> bool:
        return self._jaws is not None

    def update(self, left: np.ndarray, right: np.ndarray, time_s: float | None = None) -> MonitorFrame:
        """The monitor's answer for the next frame pair. ``time_s``: the pair's capture time (s,
        on any clock; a live sensor's timestamp), which the answers' times count from the first
        pair's; without it a pair's time is its index over ``fps``. The hold is frames at ``fps``."""
        t = self._clock.time(time_s)
        index = self._clock.index
        if self._disarmed:
            return MonitorFrame(index, t, "disarmed", None, None)
        self._size.check(left, right)
        width = self.params.watch_width_px
        grays = [to_gray(left, width), to_gray(right, width)]
        if self._jaws is None:
            if not self._settling.update(grays):
                return MonitorFrame(index, t, "waiting", None, None)
            self._arm(grays)
        assert self._jaws is not None
        with jaw_named("left"):
            left_state = self._jaws[0].update(grays[0])
        with jaw_named("right"):
            right_state = self._jaws[1].update(grays[1])
        states = (left_state, right_state)
        p = self.params
        over = any(
            s.stick_ratio < p.stick_ratio_min or s.imprint_change > p.imprint_change_max for s in states
        )
        self._over = self._over + 1 if over else 0
        if self._slip_since is None and self._over >= self._hold_frames:
            self._slip_since = t
        state: State = "slip" if self._slip_since is not None else "stick"
        return MonitorFrame(index, t, state, states, self._slip_since)
