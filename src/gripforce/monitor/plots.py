"""A slip benchmark's verdicts as a figure: every trial's video (or pull's stream) as a line in
time, its alarms on it."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from gripforce.data.streams import FrameStream
from gripforce.monitor.bench import FPS, TrialResult
from gripforce.monitor.pull_slip import EARLY_S, PullWatch
from gripforce.monitor.slipset import SlipTrial

__all__ = ["plot_alarms", "plot_pull_alarms", "plot_stream", "plot_wrong_frames", "telling_frame"]


def plot_alarms(results: Sequence[TrialResult], title: str, out: Path, fps: float = FPS) -> Path:
    """One row a trial (the slipped ones first, then the rest, each in the order given): a bar
    over its video's length, a mark at each alarm; a row's label is the trial and its verdict.
    PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in results if r.slipped] + [r for r in results if not r.slipped]
    fig, ax = plt.subplots(figsize=(9, 1.0 + 0.2 * len(rows)))
    for y, r in enumerate(rows):
        colour = "tab:red" if r.slipped else "tab:blue"
        ax.barh(y, r.frames / fps, height=0.55, color=colour, alpha=0.25)
        if r.alarms:
            ax.plot([a / fps for a in r.alarms], [y] * len(r.alarms), "kv", markersize=5)
    labels = []
    for r in rows:
        right = r.alarmed == r.slipped
        what = ("caught" if right else "missed") if r.slipped else ("quiet" if right else "false alarm")
        labels.append(f"{r.key}: {what}")
    ax.set_yticks(range(len(rows)), labels, fontsize=6)
    ax.invert_yaxis()
    ax.set_xlabel("time in the trial's video, s")
    ax.set_title(f"{title}\nred: slipped, blue: did not; triangles: SLIP raised", fontsize=9)
    ax.grid(axis="x", alpha=0.3)
    return _save(fig, out, 120)


def telling_frame(result: TrialResult) -> int:
    """The frame that shows why a verdict is wrong: a false alarm's first alarm, else (a missed
    slip) the trial's last frame, what the gels showed when its video ended."""
    return result.first_alarm if result.first_alarm is not None else result.frames - 1


def plot_wrong_frames(
    results: Sequence[TrialResult], trials: Sequence[SlipTrial], out: Path, fps: float = FPS
) -> Path | None:
    """One row for each trial whose verdict is wrong, in the order given: both jaws' first frame
    beside both jaws' :func:`telling_frame` (``bench slip --frames``). PNG; None where no verdict
    is wrong (nothing written)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gripforce.monitor.videos import video_pair

    videos = {t.key: t.videos for t in trials}
    wrong = [r for r in results if r.alarmed != r.slipped]
    if not wrong:
        return None
    fig, axes = plt.subplots(len(wrong), 4, figsize=(8.0, 1.75 * len(wrong)), squeeze=False)
    for row, r in enumerate(wrong):
        k = telling_frame(r)
        shown = {}
        for index, pair in enumerate(video_pair(*videos[r.key])):
            if index in (0, k):
                shown[index] = pair
            if index >= k:
                break
        what = "missed slip: its last frame" if r.slipped else "false alarm: its first alarm"
        for col, (index, jaw) in enumerate(((0, 0), (0, 1), (k, 0), (k, 1))):
            ax = axes[row][col]
            ax.imshow(shown[index][jaw])
            ax.set_xticks([])
            ax.set_yticks([])
            side = ("left", "right")[jaw]
            ax.set_title(f"{side}, frame {index} ({index / fps:.2f} s)", fontsize=6)
        axes[row][0].set_ylabel(f"{r.key}\n{what}", fontsize=6)
    fig.suptitle("the wrong verdicts: each trial's first frame, then the frame that shows it", fontsize=9)
    return _save(fig, out, 72)


def plot_pull_alarms(watches: Sequence[PullWatch], title: str, out: Path, early_s: float = EARLY_S) -> Path:
    """One row a pull, in the order given: a bar over its stream, a tick at T_slip (the force's
    slip), a triangle where SLIP was first raised; a row's label is the pull and its verdict
    (``bench slip-time --plot``). PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 1.0 + 0.16 * len(watches)))
    colours = {"caught": "tab:green", "early": "tab:orange", "missed": "tab:red"}
    for y, w in enumerate(watches):
        verdict = w.verdict(early_s)
        ax.barh(y, w.duration_s, height=0.55, color=colours.get(verdict, "tab:blue"), alpha=0.3)
        if w.t_slip_s is not None and w.slipped:
            ax.plot([w.t_slip_s, w.t_slip_s], [y - 0.35, y + 0.35], "k-", linewidth=1.2)
        if w.alarm_s is not None:
            ax.plot([w.alarm_s], [y], "kv", markersize=4)
    ax.set_yticks(range(len(watches)), [f"{w.key}: {w.verdict(early_s)}" for w in watches], fontsize=5)
    ax.invert_yaxis()
    ax.set_xlabel("time in the pull, s")
    ax.set_title(
        f"{title}\ngreen: caught, orange: early, red: missed, blue: held; bar: T_slip; triangle: SLIP",
        fontsize=9,
    )
    ax.grid(axis="x", alpha=0.3)
    return _save(fig, out, 120)


def plot_stream(
    stream: FrameStream,
    t_slip_s: float | None,
    alarm_s: float | None,
    title: str,
    out: Path,
    gain: float = 5.0,
) -> Path:
    """Three frames of a pull's stream, both jaws: at the grip, the last before T_slip and the
    last; on each, the dots' displacement since the grip as the slip monitor's tracker reads it,
    drawn ``gain`` times longer than it is. PNG."""
    import cv2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gripforce.monitor.markers import MarkerTracker

    n = len(stream)
    before = n - 1 if t_slip_s is None else max(int(np.searchsorted(stream.t, t_slip_s)) - 1, 0)
    picks = sorted({0, before, n - 1})
    shown: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {k: [] for k in picks}
    for side in ("left", "right"):
        frames = getattr(stream, side)
        gray = [cv2.cvtColor(f, cv2.COLOR_RGB2GRAY) for f in frames]
        tracker = MarkerTracker(gray[0])
        for k in range(n):
            moved = tracker.update(gray[k]) if k else np.zeros_like(tracker.reference)
            if k in shown:
                shown[k].append((tracker.reference.copy(), moved.copy()))
    fig, axes = plt.subplots(2, len(picks), figsize=(3.2 * len(picks), 5.0), squeeze=False)
    for col, k in enumerate(picks):
        for row, side in enumerate(("left", "right")):
            ax = axes[row][col]
            ax.imshow(getattr(stream, side)[k])
            ref, moved = shown[k][row]
            ax.quiver(
                ref[:, 0],
                ref[:, 1],
                gain * moved[:, 0],
                gain * moved[:, 1],
                color="yellow",
                angles="xy",
                scale_units="xy",
                scale=1,
                width=0.006,
            )
            ax.set_xticks([])
            ax.set_yticks([])
            what = "grip" if k == 0 else ("before T_slip" if k == before else "last")
            ax.set_title(f"{side}, {what}: t = {stream.t[k]:.2f} s", fontsize=8)
    slip = "none" if t_slip_s is None else f"{t_slip_s:.2f} s"
    alarm = "never" if alarm_s is None else f"{alarm_s:.2f} s"
    fig.suptitle(
        f"{title}\nT_slip {slip}; SLIP raised {alarm}; arrows: the dots' motion x{gain:g}", fontsize=9
    )
    return _save(fig, out, 80)


def _save(fig, out: Path, dpi: int) -> Path:  # type: ignore[no-untyped-def]
    """Lay ``fig`` out, write it to ``out`` (its folder made), close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
