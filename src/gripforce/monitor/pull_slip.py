"""``gripforce bench slip-time``: a slip monitor's alarm time against the force's slip time, on
the frame streams a campaign recorded (``pull.stream``; docs/monitor.md, "In the pull
experiment").

Each pull's stream is watched from its first frame, the monitor armed on it (the rig knows when
it gripped). The truth is the pull's own: T_slip, the last time the measured force tracked the
command (the label rule's, :func:`gripforce.labels.label_pull`). A pull that slipped (status
``ok``) is **caught** where SLIP was raised within ``early_s`` before T_slip or at any time after
it, **early** where it was raised before that (the stick region collapsing under a load the
grip still held), **missed** where it was never raised. A pull that held to the cap
(``no-slip-before-cap``) never slipped: any SLIP on it is a false alarm. Beside the monitor
stands "never slips", on the same pulls.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from gripforce.data.store import Dataset
from gripforce.errors import DatasetError
from gripforce.labels import TrialStatus
from gripforce.monitor.learned import LearnedMonitor, SlipModel
from gripforce.monitor.slip import MonitorParams, SlipMonitor

__all__ = [
    "EARLY_S",
    "PullWatch",
    "PullSlipScore",
    "watch_pull",
    "watch_pulls",
    "never_slips",
    "score_pulls",
    "stream_trials",
]

EARLY_S = 0.5
"""An alarm more than this before T_slip is early: the grip held on for a while after it."""


@dataclass(frozen=True)
class PullWatch:
    """What the monitor said of one pull's stream."""

    trial_id: int
    key: str
    part: str
    pull: str
    """The pull's direction (``z``, ``y``, ``twist``, an angle)."""
    face: str
    slipped: bool
    """The pull slipped (status ok); else it held to the cap."""
    t_slip_s: float | None
    f_max_n: float | None
    frames: int
    duration_s: float
    alarm_s: float | None
    """When SLIP was first raised, on the pull's clock."""
    load_at_alarm_n: float | None
    """The measured force (or torque) at the alarm."""
    update_ms: float

    @property
    def delay_s(self) -> float | None:
        """The alarm's time after T_slip (negative: before it)."""
        if self.alarm_s is None or self.t_slip_s is None:
            return None
        return self.alarm_s - self.t_slip_s

    def verdict(self, early_s: float = EARLY_S) -> str:
        """caught, early or missed (a slipped pull); quiet or false alarm (one that held)."""
        if not self.slipped:
            return "quiet" if self.alarm_s is None else "false alarm"
        if self.alarm_s is None:
            return "missed"
        assert self.delay_s is not None
        return "early" if self.delay_s < -early_s else "caught"


@dataclass(frozen=True)
class PullSlipScore:
    """The pulls' verdicts, counted."""

    name: str
    pulls: int
    slipped: int
    caught: int
    early: int
    missed: int
    held: int
    false_alarms: int
    held_min: float
    """Minutes of stream over the pulls that held (what the false alarms are counted in)."""
    delay_s_median: float | None
    """Median alarm time after T_slip over the caught pulls."""
    delay_s_p90: float | None

    @property
    def recall(self) -> float:
        return self.caught / self.slipped if self.slipped else float("nan")


def stream_trials(ds: Dataset, split: str | None = None) -> list[int]:
    """The ids of the trials with a frame stream that slipped or held (failed ones have no truth).

    Raises:
        DatasetError: the dataset records no frame streams.
    """
    rows = ds.trials(split=split)
    with_stream = [r for r in rows if "stream.npz" in r.files and r.status is not TrialStatus.FAILED]
    if not with_stream:
        where = f" in split '{split}'" if split else ""
        raise DatasetError(
            f"{ds.root}: no trial{where} holds a frame stream: record one with the campaign's pull.stream "
            "(docs/monitor.md, 'In the pull experiment')"
        )
    return [r.id for r in with_stream]


def watch_pull(
    ds: Dataset, trial_id: int, params: MonitorParams | None = None, model: SlipModel | None = None
) -> PullWatch:
    """A fresh monitor over one pull's stream, armed on its first frame: the learned one where
    ``model`` is given, else the classical one."""
    row = ds.trial(trial_id)
    stream = ds.stream(trial_id)
    if stream is None or not len(stream):
        raise DatasetError(f"{ds.root}: trial {trial_id}: holds no frame stream")
    log = ds.pull(trial_id)
    fps = stream.rate_hz
    monitor: SlipMonitor | LearnedMonitor = (
        SlipMonitor(fps, params) if model is None else LearnedMonitor(fps, model, params)
    )
    monitor.arm(stream.left[0], stream.right[0])
    alarm: float | None = None
    spent = 0.0
    for t, left, right in stream.pairs():
        t0 = time.perf_counter()
        frame = monitor.update(left, right)
        spent += time.perf_counter() - t0
        if frame.state == "slip":
            alarm = t
            break
    load = None if alarm is None else float(np.interp(alarm, log.t, log.f_z))
    return PullWatch(
        trial_id=trial_id,
        key=row.grip.key,
        part=row.part,
        pull=row.grip.pull,
        face=row.grip.face,
        slipped=row.status is TrialStatus.OK,
        t_slip_s=row.outcome.t_slip_s,
        f_max_n=row.outcome.f_max_n,
        frames=len(stream),
        duration_s=float(stream.t[-1] - stream.t[0]) if len(stream) > 1 else 0.0,
        alarm_s=alarm,
        load_at_alarm_n=load,
        update_ms=1000 * spent / len(stream),
    )


def never_slips(watches: Sequence[PullWatch]) -> list[PullWatch]:
    """The trivial monitor's watches of the same pulls: no alarm ever."""
    return [replace(w, alarm_s=None, load_at_alarm_n=None, update_ms=0.0) for w in watches]


def score_pulls(name: str, watches: Sequence[PullWatch], early_s: float = EARLY_S) -> PullSlipScore:
    """The verdicts counted, with the caught pulls' alarm delay after T_slip."""
    verdicts = [w.verdict(early_s) for w in watches]
    delays = [w.delay_s for w, v in zip(watches, verdicts, strict=True) if v == "caught"]
    d = np.asarray([x for x in delays if x is not None])
    return PullSlipScore(
        name=name,
        pulls=len(watches),
        slipped=sum(w.slipped for w in watches),
        caught=verdicts.count("caught"),
        early=verdicts.count("early"),
        missed=verdicts.count("missed"),
        held=sum(not w.slipped for w in watches),
        false_alarms=verdicts.count("false alarm"),
        held_min=sum(w.duration_s for w in watches if not w.slipped) / 60.0,
        delay_s_median=float(np.median(d)) if d.size else None,
        delay_s_p90=float(np.percentile(d, 90)) if d.size else None,
    )


def watch_pulls(
    ds: Dataset,
    ids: Sequence[int],
    params: MonitorParams | None = None,
    model: SlipModel | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[PullWatch]:
    """:func:`watch_pull` over ``ids``, in order."""
    out = []
    for trial_id in ids:
        out.append(watch_pull(ds, trial_id, params, model))
        if progress is not None:
            progress(trial_id)
    return out
