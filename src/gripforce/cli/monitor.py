"""``monitor`` and ``bench slip``: the slip monitor, live or on video files, and its benchmark."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import numpy as np
import typer
from rich.table import Table

from gripforce.cli._app import app, bench_app, console, progress_bar
from gripforce.errors import GripforceError

if TYPE_CHECKING:
    from gripforce.monitor.slip import MonitorParams


@app.command("monitor")
def monitor(
    left: Annotated[Path | None, typer.Option(help="The left jaw's tactile video (AVI/MP4).")] = None,
    right: Annotated[Path | None, typer.Option(help="The right jaw's tactile video.")] = None,
    campaign: Annotated[
        str | None, typer.Option(help="Watch a real rig's two sensors instead (campaign YAML).")
    ] = None,
    fps: Annotated[
        float | None, typer.Option(min=1, help="Frame rate; default the video file's, or the sensor's.")
    ] = None,
    duration_s: Annotated[float, typer.Option(min=0.1, help="With --campaign: stop after this long.")] = 10.0,
    every: Annotated[int, typer.Option(min=1, help="Print every Nth frame's state (changes always).")] = 25,
    params: Annotated[
        Path | None,
        typer.Option(help="The monitor's settings (YAML), as 'bench slip --fit --write-params' writes."),
    ] = None,
    method: Annotated[
        str, typer.Option(help="classical (markers, thresholds) or learned (a fitted network).")
    ] = "classical",
    model: Annotated[
        Path | None,
        typer.Option(
            help="With --method learned: the model (JSON, as 'bench slip --fit --write-model' writes)."
        ),
    ] = None,
    arm_at: Annotated[
        float | None,
        typer.Option(
            min=0.0,
            help="Arm on the frame at this time (s from the first frame; the grip, from the robot's log) "
            "instead of once the gels settle.",
        ),
    ] = None,
    disarm_at: Annotated[
        float | None,
        typer.Option(
            min=0.0,
            help="Disarm at this time (s; before the gripper opened): later frames are not watched.",
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON line per frame.")] = False,
) -> None:
    """Watch a grip's two tactile streams and print the shear state; SLIP is raised when a stick
    region collapses (classical) or a fitted network's score stays high (learned; docs/monitor.md)."""
    from gripforce.monitor.learned import LearnedMonitor, load_model
    from gripforce.monitor.slip import PairClock, SlipMonitor
    from gripforce.monitor.videos import video_fps, video_pair

    if method not in ("classical", "learned"):
        raise GripforceError(f"--method: '{method}': must be classical or learned")
    if model is not None and method != "learned":
        raise GripforceError("--model: it is the learned monitor's model: give --method learned")
    if arm_at is not None and disarm_at is not None and disarm_at <= arm_at:
        raise GripforceError(
            f"--disarm-at: {disarm_at:g} s: must come after --arm-at ({arm_at:g} s), or nothing is watched"
        )

    if campaign is not None:
        if left is not None or right is not None:
            raise GripforceError("monitor: give --left and --right (videos) or --campaign (a rig), not both")
        source, rate = _frames_from_rig(campaign, duration_s)
    elif left is not None and right is not None:
        source, rate = ((a, b, None) for a, b in video_pair(left, right)), (fps or video_fps(left))
    else:
        raise GripforceError(
            "monitor: give --left and --right (two videos) or --campaign (a real rig's sensors)"
        )
    settings = _params(params)
    watcher = (
        SlipMonitor(fps or rate, settings)
        if method == "classical"
        else LearnedMonitor(fps or rate, load_model(model), settings)
    )
    if arm_at is not None:
        watcher.disarm()  # nothing is watched before the grip the caller names
    to_arm, to_disarm = arm_at, disarm_at  # each done once, at the first pair at or after its time
    clock = PairClock(fps or rate)  # the monitor's own clock, for the times of --arm-at, --disarm-at
    last, t = None, 0.0
    for a, b, captured in source:
        t = clock.time(captured)
        if to_arm is not None and t >= to_arm:
            watcher.arm(a, b)
            to_arm = None
        if to_disarm is not None and t >= to_disarm:
            watcher.disarm()
            to_disarm = None
        frame = watcher.update(a, b, captured)
        if as_json:
            print(json.dumps(frame.as_dict()), flush=True)
            continue
        if frame.state != last or frame.index % every == 0:
            console.print(_frame_line(frame), highlight=False, markup=False)
        last = frame.state
    if to_arm is not None:
        raise GripforceError(f"--arm-at: {to_arm:g} s: the stream ended at {t:.2f} s, before it")
    if not as_json:
        console.print(f"{frame.index + 1} frames: {frame.state.upper()}", highlight=False, markup=False)


def _params(path: Path | None) -> MonitorParams:
    from gripforce.config import load_config
    from gripforce.monitor.slip import MonitorParams

    return MonitorParams() if path is None else load_config(MonitorParams, path)


def _frames_from_rig(
    campaign: str, duration_s: float
) -> tuple[Iterator[tuple[np.ndarray, np.ndarray, float]], float]:
    """Both jaws' frames from a real rig's sensors for ``duration_s``, each pair with its capture
    time (the later jaw's, s, monotonic), and the sensors' nominal frame rate."""
    from gripforce.cli.options import campaign_path
    from gripforce.experiment.campaign import Campaign, RealRigConfig
    from gripforce.rig.tactile import open_sensor
    from gripforce.sensors import sensor_spec

    rig = Campaign.load(campaign_path(campaign)).rig
    if not isinstance(rig, RealRigConfig):
        raise GripforceError(
            "monitor --campaign: the campaign's rig is simulated, and nothing moves its gels outside a "
            "pull: record the pulls' frame streams (pull.stream, with rig.marker_gel) and score them with "
            "'gripforce bench slip-time', or give two recorded videos with --left and --right"
        )
    names = rig.jaw_sensors()
    rate = min(sensor_spec(names[s]).native_fps for s in ("left", "right"))

    def frames() -> Iterator[tuple[np.ndarray, np.ndarray]]:
        with (
            open_sensor(names["left"], rig.left_sensor) as a,
            open_sensor(names["right"], rig.right_sensor) as b,
        ):
            end = time.monotonic() + duration_s
            while time.monotonic() < end:  # bounded: each read has the driver's own timeout
                fa, fb = a.read(), b.read()
                yield fa.image, fb.image, max(fa.timestamp, fb.timestamp)

    return frames(), rate


def _frame_line(frame) -> str:  # type: ignore[no-untyped-def]
    head = f"{frame.time_s:7.2f} s  frame {frame.index:5d}  {frame.state.upper():8s}"
    if frame.state == "disarmed":
        return head + "  not watching (disarmed)"
    if frame.jaws is None:
        return head + "  waiting for the grip to settle"
    jaws = "  ".join(
        f"{side}: shift {s.shift_magnitude_px:4.1f} px rot {s.rotation_deg:+5.1f} deg "
        f"stick {s.stick_ratio:4.2f} imprint {s.imprint_change:4.1f}"
        for side, s in zip(("L", "R"), frame.jaws)
    )
    score = "" if frame.slip_score is None else f"  score {frame.slip_score:.2f}"
    return f"{head}  {jaws}{score}"


def _figure(value: float) -> str:
    """n/a where the trials scored hold no slip (recall) or no wiggle (false alarms)."""
    return "n/a" if np.isnan(value) else f"{value:.3f}"


@bench_app.command("slip")
def bench_slip(
    data: Annotated[
        Path, typer.Option(help="A local copy of amitparag/Incipient-Slip-Detection (or its base_data).")
    ],
    method: Annotated[
        str,
        typer.Option(
            help="The monitor scored: classical (markers, thresholds) or learned (a fitted network)."
        ),
    ] = "classical",
    fit: Annotated[
        bool,
        typer.Option(
            "--fit",
            help="Fit on the training trials first (the thresholds, or the learned network), then score.",
        ),
    ] = False,
    split: Annotated[
        str, typer.Option(help="The trials scored: validation (unseen objects) or training.")
    ] = "validation",
    workers: Annotated[int, typer.Option(min=1, max=64, help="Processes, one trial a task.")] = 2,
    limit: Annotated[
        int | None, typer.Option(min=1, help="Score only the first N trials (a smoke run).")
    ] = None,
    params: Annotated[
        Path | None, typer.Option(help="The monitor's settings (YAML); default its own.")
    ] = None,
    write_params: Annotated[
        Path | None, typer.Option(help="With --fit (classical): write the fitted settings here (YAML).")
    ] = None,
    model: Annotated[
        Path | None, typer.Option(help="With --method learned: the model (JSON); default the one shipped.")
    ] = None,
    write_model: Annotated[
        Path | None, typer.Option(help="With --fit (learned): write the fitted model here (JSON).")
    ] = None,
    plot: Annotated[
        Path | None, typer.Option(help="Also draw every trial's alarms over its video's time (PNG).")
    ] = None,
    frames: Annotated[
        Path | None,
        typer.Option(
            help="Also draw each wrongly judged trial's frames (PNG): both jaws at its first frame and at "
            "its first alarm (a false alarm) or its last frame (a missed slip)."
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Score a slip monitor on the public GelSight Mini slip set, beside "never slips"."""
    from gripforce.monitor.bench import bench_slip as run
    from gripforce.monitor.bench import never_slips, score
    from gripforce.monitor.slipset import find_trials

    if split not in ("validation", "training"):
        raise GripforceError(f"--split: '{split}': must be validation or training")
    if method not in ("classical", "learned"):
        raise GripforceError(f"--method: '{method}': must be classical or learned")
    learned = method == "learned"
    for flag, value, needs in (
        ("--write-params", write_params, not learned and fit),
        ("--write-model", write_model, learned and fit),
        ("--model", model, learned and not fit),
    ):
        if value is not None and not needs:
            raise GripforceError(
                f"{flag}: "
                + {
                    "--write-params": "it writes what --fit fits for the classical monitor: give --fit",
                    "--write-model": "it writes what --fit fits with --method learned: give both",
                    "--model": "it is the learned monitor's model: give --method learned, without --fit",
                }[flag]
            )
    settings = _params(params)
    say = (lambda _: None) if as_json else console.print
    chosen = None
    if fit:
        train = find_trials(data, "training")
        if learned:
            chosen = _fit_learned(train, data, settings, workers, say, write_model)
        else:
            settings = _fit_classical(train, settings, workers, say, write_params)
    elif learned:
        from gripforce.monitor.learned import load_model

        chosen = load_model(model)
    trials = find_trials(data, split)  # type: ignore[arg-type]
    if limit is not None:
        trials = trials[:limit]
    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task(f"watching the {split} trials", total=len(trials))
        results = run(trials, settings, workers, lambda _: bar.advance(task), chosen)
    name = "learned monitor" if learned else "slip monitor"
    scores = [score(name, results), score("never slips", never_slips(results))]
    if plot is not None:
        from gripforce.monitor.plots import plot_alarms

        drawn = plot_alarms(
            results,
            f"{name} on the {split} trials: balanced accuracy {scores[0].balanced_accuracy:.3f}",
            plot,
        )
        say(f"wrote {drawn}")
    if frames is not None:
        from gripforce.monitor.plots import plot_wrong_frames

        drawn = plot_wrong_frames(results, trials, frames)
        say(f"wrote {drawn}" if drawn is not None else f"no trial judged wrongly: {frames} not written")
    cost = sum(r.update_ms * r.frames for r in results) / sum(r.frames for r in results)
    if as_json:
        print(
            json.dumps(
                {
                    "split": split,
                    "method": method,
                    "params": settings.model_dump(),
                    "model": None if chosen is None else chosen.fitted_on,
                    "scores": [asdict(s) for s in scores],
                    "update_ms": cost,
                    "trials": [asdict(r) for r in results],
                },
                indent=2,
            )
        )
        return
    objects = len({r.key.split("/")[0] for r in results})
    table = Table(
        "monitor",
        "balanced acc",
        "slip precision",
        "slip recall",
        "false alarms / min",
        "first alarm (median)",
        title=f"{split}: {len(results)} trials of {objects} objects, {scores[0].slips} slipped",
    )
    for s in scores:
        table.add_row(
            s.name,
            _figure(s.balanced_accuracy),
            "n/a" if s.precision is None else f"{s.precision:.3f}",
            _figure(s.recall),
            _figure(s.false_alarms_per_min),
            "n/a" if s.first_alarm_s_median is None else f"{s.first_alarm_s_median:.2f} s",
        )
    console.print(table)
    console.print(f"monitor update, both jaws: {cost:.2f} ms a frame pair (one process)", highlight=False)
    wrong = [r for r in results if r.alarmed != r.slipped]
    for r in wrong:
        what = "missed slip" if r.slipped else f"false alarm at frame {r.first_alarm}"
        console.print(f"  wrong: {r.key} ({what}; {r.frames} frames)", highlight=False, markup=False)


def _fit_classical(train, settings, workers, say, write_params):  # type: ignore[no-untyped-def]
    from functools import partial

    from gripforce.monitor.bench import FPS, over_trials
    from gripforce.monitor.fit import fit_thresholds, trial_features

    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task("recording the training trials' features", total=len(train))
        records = over_trials(
            partial(trial_features, params=settings, fps=FPS), train, workers, lambda _: bar.advance(task)
        )
    fitted = fit_thresholds(records, [t.slipped for t in train], settings, FPS)
    settings = fitted.params
    say(
        f"fitted on {len(train)} training trials ({fitted.settings_tried} settings): "
        f"stick_ratio_min {settings.stick_ratio_min}, imprint_change_max {settings.imprint_change_max}, "
        f"hold_s {settings.hold_s} (training balanced accuracy {fitted.balanced_accuracy:.3f}, "
        f"recall {fitted.recall:.3f}, {fitted.false_alarms_per_min:.3f} false alarms/min)"
    )
    if write_params is not None:
        from gripforce.config import dump_config

        say(f"wrote {dump_config(settings, write_params)}")
    return settings


def _fit_learned(train, data: Path, settings, workers: int, say, write_model: Path | None):  # type: ignore[no-untyped-def]
    from functools import partial

    from gripforce.monitor.bench import FPS, over_trials
    from gripforce.monitor.learned_fit import WINDOW_FRAMES, fit_learned, trial_vectors

    # the settling, shear and marker settings the scoring pass will watch with (--params)
    vectors = partial(trial_vectors, window_frames=WINDOW_FRAMES, fps=FPS, params=settings)
    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task("the training trials' feature vectors", total=len(train))
        bags = over_trials(vectors, train, workers, lambda _: bar.advance(task))
    try:
        fitted = fit_learned(
            bags,
            [t.slipped for t in train],
            [t.object for t in train],
            FPS,
            described="base_data_for_training of amitparag/Incipient-Slip-Detection (BSD-2-Clause)",
        )
    except ValueError as exc:
        raise GripforceError(f"--fit: {data}: {exc}") from None
    c = fitted.chosen
    say(
        f"fitted on {len(train)} training trials of {fitted.model.fitted_on['objects']} objects "
        f"({fitted.settings_tried} settings, {fitted.folds}-fold cross-validation by object): "
        f"inputs {c.inputs}, {c.width} hidden units, weight decay {c.decay:g}, threshold {c.threshold}, "
        f"hold {c.hold_frames} frames "
        f"(cross-validated balanced accuracy {c.balanced_accuracy:.3f}, recall {c.recall:.3f}, "
        f"{c.false_alarms_per_min:.3f} false alarms/min)"
    )
    budget = fitted.model.fitted_on["cross_validation"]["false_alarm_budget_per_min"]
    if c.false_alarms_per_min > budget:
        say(f"no setting kept within {budget:g} false alarms/min: this is the one with the fewest")
    if write_model is not None:
        say(f"wrote {fitted.model.save(write_model)}")
    return fitted.model


@bench_app.command("monitor")
def bench_monitor(
    left: Annotated[Path, typer.Option(help="A left jaw's tactile video (a marker gel).")],
    right: Annotated[Path, typer.Option(help="The right jaw's.")],
    sizes: Annotated[
        str, typer.Option(help="Frame sizes WxH, comma-separated (the frames are resized to each).")
    ] = "320x240,640x480",
    params: Annotated[Path | None, typer.Option(help="The monitor's settings (YAML).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """The slip monitor's cost per frame pair (p50, p99, max) at each frame size, beside dense
    optical flow on the same frames; the budget is one frame period at 60 fps (16.7 ms)."""
    from gripforce.cli.options import parse_size
    from gripforce.monitor.bench import bench_speed
    from gripforce.monitor.videos import video_fps, video_pair

    shapes = [parse_size(s.strip(), "--sizes") for s in sizes.split(",")]
    pairs = list(video_pair(left, right))
    if len(pairs) < 10:
        raise GripforceError(f"{left}: {len(pairs)} frames: the bench needs 10 or more")
    rows = bench_speed(pairs, shapes, video_fps(left), _params(params))
    if as_json:
        print(json.dumps([asdict(r) for r in rows], indent=2))
        return
    table = Table(
        "method",
        "frames",
        "pairs",
        "p50 ms",
        "p99 ms",
        "max ms",
        title="one frame pair, both jaws, one process (budget at 60 fps: 16.7 ms)",
    )
    for r in rows:
        table.add_row(
            r.method,
            f"{r.frame_size[0]}x{r.frame_size[1]}",
            str(r.pairs),
            f"{r.p50_ms:.2f}",
            f"{r.p99_ms:.2f}",
            f"{r.max_ms:.2f}",
        )
    console.print(table)


@bench_app.command("slip-time")
def bench_slip_time(
    data: Annotated[Path, typer.Option(help="A gripforce dataset whose campaign recorded pull.stream.")],
    method: Annotated[
        str, typer.Option(help="The monitor scored: classical (markers, thresholds) or learned.")
    ] = "classical",
    split: Annotated[
        str | None, typer.Option(help="Score only this split's pulls (train, validation); default all.")
    ] = None,
    limit: Annotated[int | None, typer.Option(min=1, help="Score only the first N pulls.")] = None,
    params: Annotated[
        Path | None, typer.Option(help="The monitor's settings (YAML); default its own.")
    ] = None,
    model: Annotated[
        Path | None, typer.Option(help="With --method learned: the model (JSON); default the one shipped.")
    ] = None,
    early_s: Annotated[
        float, typer.Option(min=0.0, help="An alarm more than this before T_slip counts as early.")
    ] = 0.5,
    plot: Annotated[
        Path | None, typer.Option(help="Also draw every pull's T_slip and alarm over its time (PNG).")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Score a slip monitor's alarm time against each pull's T_slip on the frame streams a
    campaign recorded, beside "never slips" (docs/monitor.md, "In the pull experiment")."""
    from gripforce.data.store import Dataset
    from gripforce.monitor.learned import load_model
    from gripforce.monitor.pull_slip import never_slips, score_pulls, stream_trials, watch_pulls

    if method not in ("classical", "learned"):
        raise GripforceError(f"--method: '{method}': must be classical or learned")
    if model is not None and method != "learned":
        raise GripforceError("--model: it is the learned monitor's model: give --method learned")
    settings = _params(params)
    chosen = load_model(model) if method == "learned" else None
    with Dataset.open(data) as ds:
        ids = stream_trials(ds, split)
        if limit is not None:
            ids = ids[:limit]
        with progress_bar(detail=False, transient=True) as bar:
            task = bar.add_task("watching the pulls' streams", total=len(ids))
            watches = watch_pulls(ds, ids, settings, chosen, lambda _: bar.advance(task))
        rate, size = ds.meta.stream_rate_hz, ds.meta.stream_size
    name = "learned monitor" if chosen is not None else "slip monitor"
    scores = [score_pulls(name, watches, early_s), score_pulls("never slips", never_slips(watches), early_s)]
    cost = sum(w.update_ms * w.frames for w in watches) / sum(w.frames for w in watches)
    if plot is not None:
        from gripforce.monitor.plots import plot_pull_alarms

        drawn = plot_pull_alarms(
            watches,
            f"{name} on {len(watches)} pulls: {scores[0].caught} of {scores[0].slipped} caught",
            plot,
            early_s,
        )
        if not as_json:
            console.print(f"wrote {drawn}", highlight=False)
    if as_json:
        print(
            json.dumps(
                {
                    "method": method,
                    "early_s": early_s,
                    "scores": [asdict(s) for s in scores],
                    "update_ms": cost,
                    "pulls": [asdict(w) | {"verdict": w.verdict(early_s)} for w in watches],
                },
                indent=2,
            )
        )
        return
    parts = len({w.part for w in watches})
    table = Table(
        "monitor",
        "caught",
        "early",
        "missed",
        "recall",
        "false alarms",
        "delay after T_slip (median, p90)",
        title=f"{len(watches)} pulls of {parts} parts ({rate:g} Hz, {size[0]}x{size[1]}): "
        f"{scores[0].slipped} slipped, {scores[0].held} held to the cap",
    )
    for s in scores:
        table.add_row(
            s.name,
            str(s.caught),
            str(s.early),
            str(s.missed),
            _figure(s.recall),
            f"{s.false_alarms} of {s.held}" + (f" ({s.held_min:.1f} min)" if s.held else ""),
            "n/a" if s.delay_s_median is None else f"{s.delay_s_median:+.2f} s, {s.delay_s_p90:+.2f} s",
        )
    console.print(table)
    groups = Table(
        "pulls", "slipped", "caught", "early", "missed", "held", "false alarms", title=f"{name}, by pull"
    )
    for what, key in (("direction", lambda w: w.pull), ("surface", lambda w: w.face)):
        for value in sorted({key(w) for w in watches}):
            s = score_pulls(name, [w for w in watches if key(w) == value], early_s)
            groups.add_row(
                f"{what} {value}",
                *(str(n) for n in (s.slipped, s.caught, s.early, s.missed, s.held, s.false_alarms)),
            )
    console.print(groups)
    console.print(f"monitor update, both jaws: {cost:.2f} ms a frame pair (one process)", highlight=False)
    for w in watches:
        v = w.verdict(early_s)
        if v in ("caught", "quiet"):
            continue
        when = "never" if w.alarm_s is None else f"at {w.alarm_s:.2f} s"
        slip = "held to the cap" if w.t_slip_s is None or not w.slipped else f"T_slip {w.t_slip_s:.2f} s"
        console.print(
            f"  {v}: trial {w.trial_id} {w.key} (SLIP {when}; {slip}; {w.frames} frames)",
            highlight=False,
            markup=False,
        )
