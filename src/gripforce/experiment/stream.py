"""Recording a pull's tactile frame stream (``pull.stream`` of a campaign) beside its force log.

:func:`run_pull` polls its recorder once a control cycle with the pull's time. Two recorders
stand behind that one call:

- **The simulated rig** renders both jaws at the stream's size whenever the pull's clock has
  passed the next frame's time: the gels as the pull shears them, the part as it slides
  (:mod:`gripforce.sim.marker_gel`), on the simulated clock, so a frame costs no control cycle.
- **A real rig** reads each jaw in a thread of its own, as fast as the sensor delivers, through
  the same driver (and the same per-read timeout) as ``acquire``; the control loop never waits
  for a camera. A frame is kept where it is at least a period after the last one kept (a
  sensor slower than the rate gives what it gives). Its time is its arrival (monotonic) less the
  pull's start; a frame that arrived before the start (a driver reads one ahead) is dropped.
  At the stop each left frame is paired with the right frame nearest in time.

A stream that fails (a sensor stalls past its timeout, or delivers nothing) fails the trial, as
any device fault does: the trial's label is not recorded without the stream it was asked with.
"""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING, Any, Protocol

import cv2
import numpy as np

from gripforce.data.streams import FrameStream, StreamCodec
from gripforce.rig.base import DeviceError, TactileSensor

if TYPE_CHECKING:
    from gripforce.experiment.campaign import StreamPlan
    from gripforce.experiment.open_rig import Rig

__all__ = ["StreamRecorder", "SimStreamRecorder", "ThreadedStreamRecorder", "stream_recorder"]

JOIN_TIMEOUT_S = 5.0
"""How long the stop waits for a jaw's reader to return from its read (which has its own timeout)."""


class StreamRecorder(Protocol):
    """What :func:`~gripforce.experiment.pull.run_pull` calls: ``start`` before the first control
    cycle, ``poll`` after each with its time (s), ``stop`` on every exit."""

    def start(self) -> None: ...
    def poll(self, t: float) -> None: ...
    def stop(self) -> FrameStream:
        """The stream recorded; raises :class:`DeviceError` where a jaw's stream failed."""
        ...


def _resized(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    if (image.shape[1], image.shape[0]) == tuple(size):
        return image
    return cv2.resize(image, tuple(size), interpolation=cv2.INTER_AREA)


class SimStreamRecorder:
    """The simulated rig's: renders at the pull's clock (see the module)."""

    def __init__(
        self, world: Any, rate_hz: float, size: tuple[int, int], codec: StreamCodec = "jpeg"
    ) -> None:
        self.world, self.rate_hz, self.size, self.codec = world, rate_hz, tuple(size), codec
        self._t: list[float] = []
        self._frames: list[tuple[np.ndarray, np.ndarray]] = []

    def start(self) -> None:
        self._t, self._frames = [], []

    def poll(self, t: float) -> None:
        if self._t and t < self._t[-1] + 1.0 / self.rate_hz - 1e-9:
            return
        self._t.append(t)
        self._frames.append(self.world.stream_frames(self.size))

    def stop(self) -> FrameStream:
        return FrameStream(
            np.asarray(self._t),
            [f[0] for f in self._frames],
            [f[1] for f in self._frames],
            self.rate_hz,
            self.codec,
        )


class _JawReader:
    """Reads one sensor in a thread until stopped, keeping a frame a period."""

    def __init__(self, sensor: TactileSensor, name: str, period_s: float, size: tuple[int, int]) -> None:
        self.sensor, self.name, self.period_s, self.size = sensor, name, period_s, size
        self.frames: list[tuple[float, np.ndarray]] = []
        self.error: str | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"stream {name}", daemon=True)

    def start(self, t0: float) -> None:
        self._t0 = t0
        self._thread.start()

    def _run(self) -> None:
        last = -np.inf
        try:
            while not self._stop.is_set():
                frame = self.sensor.read()  # the driver's own timeout bounds it
                t = frame.timestamp - self._t0
                # a driver holds a frame ahead: one that arrived before the pull is not of it
                if t >= 0 and t >= last + self.period_s - 1e-6:
                    self.frames.append((t, _resized(frame.image, self.size)))
                    last = t
        except Exception as exc:  # the driver's faults: reported by stop()
            self.error = f"{type(exc).__name__}: {exc}"

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(JOIN_TIMEOUT_S)
        if self._thread.is_alive():
            self.error = self.error or f"still in a read {JOIN_TIMEOUT_S:g} s after the pull stopped"


class ThreadedStreamRecorder:
    """A real rig's: one reader thread a jaw (see the module)."""

    def __init__(
        self,
        left: TactileSensor,
        right: TactileSensor,
        rate_hz: float,
        size: tuple[int, int],
        codec: StreamCodec = "jpeg",
    ) -> None:
        self.rate_hz, self.size, self.codec = rate_hz, tuple(size), codec
        self._sensors = {"left": left, "right": right}
        self._readers: dict[str, _JawReader] = {}

    def start(self) -> None:
        t0 = time.monotonic()
        self._readers = {
            side: _JawReader(sensor, side, 1.0 / self.rate_hz, self.size)  # type: ignore[arg-type]
            for side, sensor in self._sensors.items()
        }
        for reader in self._readers.values():
            reader.start(t0)

    def poll(self, t: float) -> None:
        """Nothing: the readers run in their own threads."""

    def stop(self) -> FrameStream:
        for reader in self._readers.values():
            reader.stop()
        for side, reader in self._readers.items():
            if reader.error is not None:
                raise DeviceError(f"frame stream, {side} sensor: {reader.error}")
            if not reader.frames:
                raise DeviceError(f"frame stream, {side} sensor: delivered no frame during the pull")
        left, right = self._readers["left"].frames, self._readers["right"].frames
        t_right = np.array([t for t, _ in right])
        nearest = [int(np.argmin(np.abs(t_right - t))) for t, _ in left]
        return FrameStream(
            np.array([t for t, _ in left]),
            [f for _, f in left],
            [right[k][1] for k in nearest],
            self.rate_hz,
            self.codec,
        )


def stream_recorder(rig: Rig, plan: StreamPlan) -> StreamRecorder:
    """The recorder of ``rig`` (:class:`~gripforce.experiment.open_rig.Rig`) for a campaign's
    ``pull.stream`` (:class:`~gripforce.experiment.campaign.StreamPlan`)."""
    if rig.world is not None:
        return SimStreamRecorder(rig.world, plan.rate_hz, plan.size, plan.codec)
    return ThreadedStreamRecorder(rig.left, rig.right, plan.rate_hz, plan.size, plan.codec)
