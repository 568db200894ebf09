"""The slip monitor: markers found and followed, rigid motion told from slip, errors that name
the jaw, the benchmark's arithmetic, and the command line on two real GelSight Mini clips."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from gripforce.cli import main
from gripforce.errors import GripforceError
from gripforce.monitor import MonitorParams, SlipMonitor
from gripforce.monitor.bench import TrialResult, never_slips, score
from gripforce.monitor.fit import replay
from gripforce.monitor.markers import MarkerTracker, MonitorError, find_markers
from gripforce.monitor.shear import JawShear, rigid_fit
from gripforce.monitor.slipset import find_trials
from gripforce.monitor.videos import VideoError, video_pair
from tests.monitor.synthetic import SPACING, H, W, lattice, press, render, rotate, texture

CLIPS = Path(__file__).parents[1] / "data" / "slipset"
SLIP = CLIPS / "slip_cheese_tube_1"
WIGGLE = CLIPS / "wiggle_bag_of_peanuts_1"
CENTRE = np.array([W / 2, H / 2])


def gray(frame: np.ndarray) -> np.ndarray:
    return frame.mean(axis=2).astype(np.uint8)


def test_find_markers_is_subpixel_and_finds_every_dot():
    truth = lattice() + np.array([0.3, -0.4])
    found = find_markers(gray(render(truth)))
    assert len(found) == len(truth)
    d = np.linalg.norm(found[:, None] - truth[None], axis=2).min(1)
    assert d.max() < 0.25  # sub-pixel: the dots sit between pixels


def test_tracker_follows_half_a_spacing_a_frame_and_a_long_drift():
    # half a spacing in one frame: past the nearest-neighbour bound (0.45), so optical flow's
    # prediction is what finds the marker; over 6 frames the gel drifts 2.5 spacings
    ref = lattice()
    tracker = MarkerTracker(gray(render(ref, press(*CENTRE))))
    step = np.array([0.5 * SPACING, 0.1 * SPACING])
    for k in range(1, 6):
        disp = tracker.update(gray(render(ref + k * step, press(*(CENTRE + k * step)), seed=k)))
    inside = (ref[:, 0] + 5 * step[0] < W - 8) & (ref[:, 1] + 5 * step[1] < H - 8)
    assert tracker.seen[inside].all()
    assert np.allclose(disp[inside], 5 * step, atol=0.3)


def test_a_lattice_aliases_beyond_half_a_spacing_a_frame():
    # the documented limit: a jump of 0.7 spacings lands on the neighbour (a regular lattice is
    # periodic), which is why the monitor wants 25 fps or more
    ref = lattice()
    tracker = MarkerTracker(gray(render(ref, press(*CENTRE))))
    step = np.array([0.7 * SPACING, 0.0])
    disp = tracker.update(gray(render(ref + step, press(*(CENTRE + step)), seed=1)))
    assert np.median(disp[:, 0]) == pytest.approx(step[0] - SPACING, abs=0.5)


def test_rigid_fit_recovers_rotation_and_shift():
    rng = np.random.default_rng(3)
    p = rng.uniform(0, 100, (20, 2))
    a = np.radians(7.0)
    r = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    rotation, shift = rigid_fit(p, p @ r.T + [4.0, -2.0])
    assert np.allclose(rotation, r) and np.allclose(shift, [4.0, -2.0])


def feed(frames: list[np.ndarray], params: MonitorParams | None = None, fps: float = 25.0):
    """Both jaws see the same frames (the right jaw's copy is as good a test as another's)."""
    monitor = SlipMonitor(fps, params)
    return [monitor.update(f, f) for f in frames]


def test_a_grip_that_moves_rigidly_sticks_and_reports_its_shift_and_rotation():
    ref = lattice()
    rest = [render(ref, texture(*CENTRE), seed=i) for i in range(8)]  # settles, arms
    # the object and the gel under it rotate and shift together, over 10 frames
    moving = []
    for k in range(1, 11):
        pts = rotate(ref, 0.25 * k, CENTRE) + [0.4 * k, 0.25 * k]
        c = CENTRE + [0.4 * k, 0.25 * k]
        moving.append(render(pts, texture(*c), seed=100 + k))
    frames = feed(rest + moving)
    assert frames[0].state == "waiting" and frames[7].state == "stick"
    assert all(f.state == "stick" for f in frames[8:])
    last = frames[-1].jaws[0]
    assert last.rotation_deg == pytest.approx(2.5, abs=0.2)
    assert last.shift_px == pytest.approx((4.0, 2.5), abs=0.5)
    assert last.residual_px < 0.5 and last.markers_seen > 0.9


def test_a_collapsing_stick_region_raises_slip_with_its_time():
    ref = lattice()
    rest = [render(ref, texture(*CENTRE), seed=i) for i in range(8)]
    # the gel is stretched across its width, its edges dragged apart (what a contact whose
    # stick region is gone leaves): no rigid motion explains most of the moved markers. The
    # imprint criterion is off, so that this is the stick ratio's alarm
    sheared = []
    for k in range(1, 10):
        pts = ref.copy()
        pts[:, 0] += 0.5 * k * (ref[:, 0] - W / 2) / SPACING
        sheared.append(render(pts, texture(*CENTRE), seed=200 + k))
    frames = feed(rest + sheared, MonitorParams(imprint_change_max=float("inf")))
    states = [f.state for f in frames]
    assert "slip" in states
    first = states.index("slip")
    assert frames[first].slip_since_s == pytest.approx(first / 25.0)
    assert all(s == "slip" for s in states[first:])  # stays raised until re-armed
    assert min(frames[first].jaws[0].stick_ratio, frames[first].jaws[1].stick_ratio) < 0.5


def test_an_imprint_sliding_over_still_markers_raises_slip():
    ref = lattice()
    rest = [render(ref, texture(*CENTRE), seed=i) for i in range(8)]
    # the object slides over the gel, which (lubricated) does not follow: the markers stay put
    rest = [render(ref, press(*CENTRE), seed=i) for i in range(8)]
    slide = [render(ref, press(CENTRE[0] + 6 * k, CENTRE[1]), seed=300 + k) for k in range(1, 8)]
    frames = feed(rest + slide)
    assert frames[7].state == "stick"
    assert frames[-1].state == "slip"
    assert max(s.imprint_change for s in frames[-1].jaws) > MonitorParams().imprint_change_max


def test_a_disarmed_monitor_does_not_take_the_release_for_a_slip():
    # the gripper opens: the object's imprint leaves a still gel at once. Watched, that is SLIP;
    # disarmed first (what a rig does before it opens the gripper), nothing is watched
    ref = lattice()
    held = [render(ref, press(*CENTRE), seed=i) for i in range(10)]
    released = [render(ref, seed=400 + k) for k in range(6)]
    watched = feed(held + released)
    assert watched[9].state == "stick" and watched[-1].state == "slip"
    monitor = SlipMonitor(25.0)
    answers = [monitor.update(f, f) for f in held]
    monitor.disarm()
    after = [monitor.update(f, f) for f in released]
    assert answers[-1].state == "stick" and not monitor.armed
    assert all(a.state == "disarmed" and a.jaws is None and a.slip_since_s is None for a in after)
    assert after[0].index == len(held)  # the clock runs on
    # the pairs are not read while disarmed: a frame of another size is no error there
    assert monitor.update(held[0][:100], held[0][:100]).state == "disarmed"
    monitor.arm(held[0], held[0])  # the next grip
    assert monitor.update(held[1], held[1]).state == "stick"
    monitor.disarm()
    monitor.rearm()  # or: wait for the gels to settle again
    assert [monitor.update(f, f).state for f in held][:2] == ["waiting", "waiting"]


def test_the_answers_carry_the_capture_times_given():
    ref = lattice()
    frames = [render(ref, press(*CENTRE), seed=i) for i in range(4)]
    monitor = SlipMonitor(25.0)
    times = [monitor.update(f, f, time_s=100.0 + 0.05 * k).time_s for k, f in enumerate(frames)]
    assert times == pytest.approx([0.0, 0.05, 0.10, 0.15])  # since the first pair, not k / 25
    with pytest.raises(MonitorError, match="give every pair's capture time, or none"):
        monitor.update(frames[0], frames[0])
    with pytest.raises(MonitorError, match="time_s: nan at frame pair 0: must be a finite number"):
        SlipMonitor(25.0).update(frames[0], frames[0], time_s=float("nan"))


def _doubled(frame: np.ndarray) -> np.ndarray:
    """The frame at twice its size: what a VGA camera shows of the same gel."""
    return np.repeat(np.repeat(frame, 2, axis=0), 2, axis=1)


def test_a_vga_stream_is_watched_at_the_size_its_settings_are_of():
    ref = lattice()
    rest = [render(ref, texture(*CENTRE), seed=i) for i in range(8)]
    moving = [
        render(
            rotate(ref, 0.25 * k, CENTRE) + [0.4 * k, 0.25 * k],
            texture(*(CENTRE + [0.4 * k, 0.25 * k])),
            seed=100 + k,
        )
        for k in range(1, 11)
    ]
    small = feed(rest + moving)[-1].jaws[0]
    big = feed([_doubled(f) for f in rest + moving])[-1].jaws[0]
    # shrunk back to 320 px wide, the doubled stream reads as the stream itself: the same shift in
    # the watched frame's pixels, not twice it
    assert big.shift_px == pytest.approx(small.shift_px, abs=0.3)
    assert big.rotation_deg == pytest.approx(small.rotation_deg, abs=0.2)
    assert big.moved == pytest.approx(small.moved, abs=3)
    # watched at its own size, the same stream's shift is twice as many pixels
    own = feed([_doubled(f) for f in rest + moving], MonitorParams(watch_width_px=2 * W))[-1].jaws[0]
    assert own.shift_px == pytest.approx(tuple(2 * v for v in small.shift_px), abs=0.6)


def test_a_frame_of_another_size_is_refused_though_it_shrinks_to_the_same():
    good = render(lattice())
    monitor = SlipMonitor(25.0)
    monitor.arm(_doubled(good), _doubled(good))
    monitor.update(_doubled(good), _doubled(good))
    with pytest.raises(
        MonitorError, match=r"^right: frame is 320x240 px: the grip's reference frame is 640x480 px"
    ):
        monitor.update(_doubled(good), good)


def test_a_still_grip_never_raises_slip():
    frames = feed([render(lattice(), texture(*CENTRE), seed=i) for i in range(40)])
    assert {f.state for f in frames[8:]} == {"stick"}


def test_the_thresholds_can_turn_a_criterion_off():
    ref = lattice()
    rest = [render(ref, press(*CENTRE), seed=i) for i in range(8)]
    slide = [render(ref, press(CENTRE[0] + 6 * k, CENTRE[1]), seed=300 + k) for k in range(1, 8)]
    off = MonitorParams(imprint_change_max=float("inf"))
    assert feed(rest + slide, off)[-1].state == "stick"


def test_bad_frames_name_the_jaw_and_the_rule():
    good = render(lattice())
    blank = np.full((H, W, 3), 128, np.uint8)
    monitor = SlipMonitor(25.0)
    with pytest.raises(MonitorError, match=r"^right: the reference frame shows 0 markers"):
        monitor.arm(good, blank)
    monitor.arm(good, good)
    with pytest.raises(
        MonitorError, match=r"^left: frame is 160x120 px: the grip's reference frame is 320x240"
    ):
        monitor.update(good[::2, ::2], good)
    with pytest.raises(MonitorError, match="fps"):
        SlipMonitor(0.0)


def test_bad_settings_are_refused_by_name():
    with pytest.raises(ValueError, match="imprint_change_max"):
        MonitorParams(imprint_change_max=0.0)
    with pytest.raises(ValueError, match="stick_ratio_min"):
        MonitorParams(stick_ratio_min=1.5)


def test_jaw_shear_refuses_a_gel_without_markers():
    with pytest.raises(MonitorError, match="markers"):
        JawShear(np.full((H, W), 90, np.uint8))


def result(key: str, slipped: bool, frames: int, alarms: tuple[int, ...]) -> TrialResult:
    return TrialResult(key, slipped, frames, alarms, 1.0)


def test_score_arithmetic():
    results = [
        result("a/1", True, 100, (30,)),  # caught at 1.2 s
        result("a/2", True, 100, (50, 80)),  # caught at 2.0 s
        result("b/1", True, 100, ()),  # missed
        result("c/1", False, 750, (10, 400)),  # two false alarms
        result("c/2", False, 750, ()),
    ]
    s = score("m", results)
    assert s.recall == pytest.approx(2 / 3)
    assert s.precision == pytest.approx(2 / 3)
    assert s.balanced_accuracy == pytest.approx((2 / 3 + 1 / 2) / 2)
    assert s.false_alarms_per_min == pytest.approx(2 / (1500 / 25 / 60))
    assert s.first_alarm_s_median == pytest.approx(1.6)
    never = score("never", never_slips(results))
    assert never.balanced_accuracy == 0.5 and never.precision is None and never.recall == 0.0
    assert never.false_alarms_per_min == 0.0 and never.first_alarm_s_median is None


def test_replay_counts_each_run_of_hold_frames_once():
    f = np.zeros((12, 5))
    f[:, 0] = 1
    f[:, 1] = f[:, 3] = 1.0
    f[2:6, 2] = 9.0  # a run of 4 frames over imprint 4
    f[8:9, 4] = 9.0  # a run of 1
    assert replay(f, 0.5, 4.0, 3) == 1
    assert replay(f, 0.5, 4.0, 1) == 2
    assert replay(f, 0.5, 10.0, 1) == 0
    f[:, 0] = 0  # not armed: nothing counts
    assert replay(f, 0.5, 4.0, 1) == 0


def slip_set(root: Path) -> Path:
    """A two-trial copy of the slip set's layout in each split, from the vendored clips."""
    for split in ("base_data_for_training", "base_data_for_validation"):
        for clip, obj, slipped in ((SLIP, "cheese_tube", True), (WIGGLE, "bag_of_peanuts", False)):
            trial = root / "base_data" / split / obj / "exp_num_1"
            trial.mkdir(parents=True)
            for name in ("camera_0.avi", "camera_2.avi"):
                shutil.copy(clip / name, trial / name)
            if slipped:
                (trial / "slip.txt").write_text("slip\n")
    return root


def test_find_trials_reads_the_layout_and_refuses_what_is_not(tmp_path):
    root = slip_set(tmp_path / "copy")
    trials = find_trials(root, "validation")
    assert [(t.key, t.slipped) for t in trials] == [
        ("bag_of_peanuts/exp_num_1", False),
        ("cheese_tube/exp_num_1", True),
    ]
    assert find_trials(root / "base_data", "training")[1].videos[0].name == "camera_0.avi"
    with pytest.raises(GripforceError, match="not a copy of the slip set"):
        find_trials(tmp_path, "validation")
    (root / "base_data/base_data_for_validation/cheese_tube/exp_num_1/camera_2.avi").unlink()
    with pytest.raises(GripforceError, match=r"exp_num_1: no camera_2.avi"):
        find_trials(root, "validation")


def test_video_pair_refuses_a_missing_or_corrupt_file(tmp_path):
    bad = tmp_path / "camera_2.avi"
    bad.write_bytes(b"not a video")
    with pytest.raises(VideoError, match=r"camera_2.avi: (not a video|the video has no frame)"):
        list(video_pair(SLIP / "camera_0.avi", bad))
    with pytest.raises(VideoError, match="no such video file"):
        list(video_pair(SLIP / "camera_0.avi", tmp_path / "missing.avi"))


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_monitor_command_raises_slip_on_the_real_slip_and_not_on_the_shake(capsys):
    code, out, _ = run(
        capsys, "monitor", "--left", str(SLIP / "camera_0.avi"), "--right", str(SLIP / "camera_2.avi")
    )
    assert code == 0 and out.strip().splitlines()[-1].endswith("SLIP")
    assert "waiting for the grip to settle" in out
    code, out, _ = run(
        capsys,
        "monitor",
        "--left",
        str(WIGGLE / "camera_0.avi"),
        "--right",
        str(WIGGLE / "camera_2.avi"),
        "--json",
    )
    lines = [json.loads(x) for x in out.strip().splitlines()]
    assert code == 0 and len(lines) == 160
    assert {x["state"] for x in lines} == {"waiting", "stick"}
    armed = [x for x in lines if "jaws" in x]
    assert armed and set(armed[0]["jaws"][0]) >= {"shift_px", "rotation_deg", "stick_ratio", "imprint_change"}


def test_monitor_command_arms_and_disarms_at_the_times_given(capsys):
    videos = ("--left", str(SLIP / "camera_0.avi"), "--right", str(SLIP / "camera_2.avi"))
    code, out, _ = run(capsys, "monitor", *videos, "--arm-at", "0.4", "--disarm-at", "1.0", "--json")
    states = [json.loads(x)["state"] for x in out.strip().splitlines()]
    assert code == 0 and len(states) == 68
    # not watched before 0.4 s (frame 10) nor from 1.0 s (frame 25): the slip at 1.16 s is not seen
    assert states[:10] == ["disarmed"] * 10 and states[10:25] == ["stick"] * 15
    assert set(states[25:]) == {"disarmed"}
    code, out, _ = run(capsys, "monitor", *videos, "--disarm-at", "1.0")
    assert code == 0 and "not watching (disarmed)" in out and " SLIP " not in out
    code, _, err = run(capsys, "monitor", *videos, "--arm-at", "1.0", "--disarm-at", "0.5")
    assert code == 1 and "--disarm-at: 0.5 s: must come after --arm-at (1 s)" in err
    code, _, err = run(capsys, "monitor", *videos, "--arm-at", "9")
    assert code == 1 and "--arm-at: 9 s: the stream ended at 2.68 s, before it" in err


def test_monitor_command_refuses_half_an_input(capsys):
    code, _, err = run(capsys, "monitor", "--left", str(SLIP / "camera_0.avi"))
    assert code == 1 and "--left and --right" in err


def test_bench_slip_scores_beside_never_slips_and_fits_on_training_only(capsys, tmp_path):
    root = slip_set(tmp_path / "copy")
    code, out, err = run(capsys, "bench", "slip", "--data", str(root), "--workers", "1", "--json")
    assert code == 0, err
    body = json.loads(out)
    scores = {s["name"]: s for s in body["scores"]}
    assert scores["slip monitor"]["balanced_accuracy"] == 1.0
    assert scores["never slips"]["balanced_accuracy"] == 0.5
    assert body["split"] == "validation" and len(body["trials"]) == 2
    written = tmp_path / "fitted.yaml"
    code, out, err = run(
        capsys,
        "bench",
        "slip",
        "--data",
        str(root),
        "--workers",
        "1",
        "--fit",
        "--write-params",
        str(written),
    )
    assert code == 0, err
    assert "fitted on 2 training trials" in out and "never slips" in out and written.is_file()
    drawn = tmp_path / "alarms.png"
    code, out, err = run(
        capsys,
        "bench",
        "slip",
        "--data",
        str(root),
        "--workers",
        "1",
        "--params",
        str(written),
        "--plot",
        str(drawn),
    )
    assert code == 0 and "validation: 2 trials of 2 objects, 1 slipped" in out
    assert f"wrote {drawn}" in out and drawn.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, _, err = run(capsys, "bench", "slip", "--data", str(root), "--write-params", str(written))
    assert code == 1 and "give --fit" in err


def test_the_wrong_verdicts_are_drawn_at_the_frame_that_shows_them(capsys, tmp_path):
    from PIL import Image

    from gripforce.monitor.plots import plot_wrong_frames, telling_frame

    trials = find_trials(slip_set(tmp_path / "copy"), "validation")
    n = {t.key: sum(1 for _ in video_pair(*t.videos)) for t in trials}
    missed = result("cheese_tube/exp_num_1", True, n["cheese_tube/exp_num_1"], ())
    alarm = result("bag_of_peanuts/exp_num_1", False, n["bag_of_peanuts/exp_num_1"], (40, 90))
    right = result("bag_of_peanuts/exp_num_1", False, n["bag_of_peanuts/exp_num_1"], ())
    assert telling_frame(missed) == missed.frames - 1 and telling_frame(alarm) == 40
    one = plot_wrong_frames([missed, right], trials, tmp_path / "one.png")
    two = plot_wrong_frames([missed, alarm], trials, tmp_path / "two.png")
    assert one is not None and two is not None
    assert Image.open(two).height > Image.open(one).height  # a row a wrong trial
    assert plot_wrong_frames([right], trials, tmp_path / "none.png") is None
    assert not (tmp_path / "none.png").exists()
    root = tmp_path / "copy"
    code, out, err = run(
        capsys, "bench", "slip", "--data", str(root), "--workers", "1", "--frames", str(tmp_path / "w.png")
    )
    assert code == 0, err
    assert "no trial judged wrongly" in out and not (tmp_path / "w.png").exists()


def test_bench_monitor_times_the_monitor_beside_dense_flow(capsys):
    code, out, err = run(
        capsys,
        "bench",
        "monitor",
        "--left",
        str(WIGGLE / "camera_0.avi"),
        "--right",
        str(WIGGLE / "camera_2.avi"),
        "--sizes",
        "320x240",
        "--json",
    )
    assert code == 0, err
    rows = json.loads(out)
    assert [r["method"] for r in rows] == [
        "slip monitor (update)",
        "learned monitor (update)",
        "baseline: Farneback dense flow",
    ]
    assert [r["pairs"] for r in rows] == [159, 160, 159]  # the learned one is armed to take the first
    assert all(0 < r["p50_ms"] <= r["p99_ms"] <= r["max_ms"] for r in rows)
    code, _, err = run(
        capsys,
        "bench",
        "monitor",
        "--left",
        str(WIGGLE / "camera_0.avi"),
        "--right",
        str(WIGGLE / "camera_2.avi"),
        "--sizes",
        "320by240",
    )
    assert code == 1 and "--sizes '320by240': must be WIDTHxHEIGHT" in err
