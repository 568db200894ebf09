"""A slip benchmark's verdicts as a figure: every trial's video (or pull's stream) as a line in
time, its alarms on it."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from gripforce.monitor.bench import FPS, TrialResult
from gripforce.monitor.pull_slip import EARLY_S, PullWatch

__all__ = ["plot_alarms", "plot_pull_alarms"]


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
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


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
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
