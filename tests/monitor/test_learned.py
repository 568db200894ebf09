"""The learned slip monitor: its features, its fit from trial labels, its model file, its commands."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from gripforce.errors import GripforceError
from gripforce.monitor.features import FEATURES, GripFeatures
from gripforce.monitor.learned import DEFAULT_MODEL, LearnedMonitor, SlipModel, load_model
from gripforce.monitor.learned_fit import alarm_runs, fit_learned, fit_network, trial_vectors
from gripforce.monitor.markers import MonitorError
from gripforce.monitor.slip import to_gray
from gripforce.monitor.slipset import SlipTrial
from gripforce.monitor.videos import read_video
from tests.monitor.synthetic import H, W, lattice, render, texture
from tests.monitor.test_monitor import SLIP, WIGGLE, run

F = len(FEATURES)


def test_a_still_grip_shows_no_motion_and_a_shifted_gel_shows_its_flow():
    frame = render(lattice(), texture(W / 2, H / 2))
    features = GripFeatures(10)
    for _ in range(5):
        _, x = features.update(frame, frame, (to_gray(frame), to_gray(frame)))
    named = dict(zip(FEATURES, x))
    assert x.shape == (F,)
    assert named["flow_magnitude_max_max"] < 0.01 and named["change_since_grip_max"] < 1e-3
    assert named["texture_vs_grip_min"] == pytest.approx(1.0, abs=1e-3)
    moved = render(lattice() + [8.0, 0.0], texture(W / 2 + 8, H / 2))  # 2 px of the small copy
    states, x = features.update(moved, frame, (to_gray(moved), to_gray(frame)))
    named = dict(zip(FEATURES, x))
    assert named["flow_magnitude_max_max"] > 0.5 and named["flow_magnitude_max_min"] < 0.01  # one jaw
    assert states[0].shift_px[0] == pytest.approx(8.0, abs=0.5) and states[1].shift_magnitude_px < 0.1
    features.reset()
    _, x = features.update(moved, frame, (to_gray(moved), to_gray(frame)))
    assert dict(zip(FEATURES, x))["flow_magnitude_max_max"] < 0.01  # a new reference


def test_alarm_runs_counts_each_run_of_hold_frames_once():
    s = np.array([0.1, 0.9, 0.9, 0.9, 0.1, 0.9, 0.9, 0.9, 0.9, 0.9, 0.9])
    assert alarm_runs(s, 0.5, 3) == 3  # 3 frames, then 6 = two more runs of 3
    assert alarm_runs(s, 0.5, 4) == 1
    assert alarm_runs(s, 0.95, 1) == 0


def bags(n_objects: int, seed: int = 0) -> tuple[list[np.ndarray], list[bool], list[str]]:
    """Trials whose frames are noise; a slipped trial holds a few frames where feature 3 is high,
    anywhere in it (as the slip set's labels say whether, not when)."""
    rng = np.random.default_rng(seed)
    out, slipped, objects = [], [], []
    for k in range(n_objects):
        for s in (True, False, True, False):
            x = rng.normal(size=(rng.integers(40, 80), F)).astype(np.float32)
            if s:
                at = rng.integers(0, len(x) - 4)
                x[at : at + 4, 3] += 6.0
            out.append(x)
            slipped.append(s)
            objects.append(f"object{k}")
    return out, slipped, objects


def test_the_network_learns_from_trial_labels_which_frames_slip():
    train, slipped, _ = bags(6)
    mean, scale, weights = fit_network(train, slipped, width=8, decay=1e-3, epochs=150)
    w1, b1, w2, b2 = weights
    assert w1.shape == (8, F) and b1.shape == (8,) and w2.shape == (8,)
    test, test_slipped, _ = bags(3, seed=1)
    model = SlipModel(
        features=list(FEATURES),
        window_frames=10,
        fps=25.0,
        mean=mean.tolist(),
        scale=scale.tolist(),
        hidden_weights=w1.tolist(),
        hidden_bias=b1.tolist(),
        out_weights=w2.tolist(),
        out_bias=float(b2),
        threshold=0.5,
        hold_frames=1,
    )
    peaks = [model.scores(x).max() for x in test]
    slip_peaks = [p for p, s in zip(peaks, test_slipped) if s]
    still_peaks = [p for p, s in zip(peaks, test_slipped) if not s]
    assert min(slip_peaks) > max(still_peaks)
    with pytest.raises(ValueError, match="slipped and trials that did not"):
        fit_network(train[:1], slipped[:1], 8, 1e-3)


def test_fit_learned_chooses_by_cross_validation_over_objects():
    train, slipped, objects = bags(6)
    fit = fit_learned(train, slipped, objects, 25.0, inputs=("all",), widths=(8,), decays=(1e-3,), epochs=150)
    assert fit.folds == 5 and fit.settings_tried == 7 * 4  # thresholds x holds
    assert fit.chosen.balanced_accuracy > 0.9 and fit.chosen.false_alarms_per_min <= 0.1
    cv = fit.model.fitted_on["cross_validation"]
    assert cv["grouped_by"] == "object" and fit.model.fitted_on["trials"] == len(train)
    with pytest.raises(ValueError, match="needs 5 objects or more"):
        fit_learned(train[:12], slipped[:12], objects[:12], 25.0)


def test_a_model_file_is_checked_and_its_errors_name_the_file_and_field(tmp_path):
    shipped = load_model()
    assert set(shipped.features) <= set(FEATURES) and shipped.fitted_on["trials"] == 150
    doc = shipped.model_dump(mode="json")
    for change, match in (
        ({"format": "gripforce-slip-mlp/9"}, "format: .* reads gripforce-slip-mlp/1"),
        (
            {"features": ["no_such_feature", *doc["features"][1:]]},
            "the model: the model was fitted on features this gripforce does not make",
        ),
        ({"features": doc["features"][::-1]}, "the model: the inputs must be named in the order of"),
        ({"scale": [0.0] * len(doc["features"])}, "the model: mean, scale: .*scale above 0"),
        ({"threshold": 1.5}, r"threshold: .*within 0\.\.1"),
    ):
        path = tmp_path / "model.json"
        path.write_text(json.dumps({**doc, **change}))
        with pytest.raises(GripforceError, match=f"model.json: {match}"):
            load_model(path)
    path.write_text("{not json")
    with pytest.raises(GripforceError, match="model.json: not a slip model"):
        load_model(path)
    with pytest.raises(GripforceError, match="no such slip model file"):
        load_model(tmp_path / "missing.json")


def test_the_learned_monitor_answers_what_one_pass_of_its_features_scores():
    model = load_model()
    left, fps = read_video(SLIP / "camera_0.avi")
    right, _ = read_video(SLIP / "camera_2.avi")
    monitor = LearnedMonitor(fps, model)
    answers = [monitor.update(a, b) for a, b in zip(left, right)]
    waiting = [a for a in answers if a.state == "waiting"]
    assert waiting and all(a.slip_score is None and a.jaws is None for a in waiting)
    assert answers.index(waiting[-1]) == len(waiting) - 1  # it waits for the gels to settle, first
    one_pass = trial_vectors(
        SlipTrial("x", "cheese_tube", "1", True, (SLIP / "camera_0.avi", SLIP / "camera_2.avi")),
        model.window_frames,
    )
    scores = [a.slip_score for a in answers[len(waiting) :]]
    assert len(one_pass) == len(scores) and np.allclose(scores, model.scores(one_pass), atol=1e-9)
    armed = LearnedMonitor(fps, model)
    armed.arm()
    assert armed.update(left[0], right[0]).state == "stick"  # the pair after arm() is the grip
    armed.disarm()  # before the gripper opens: nothing is watched, until armed again
    later = [armed.update(a, b) for a, b in zip(left[1:], right[1:])]
    assert {a.state for a in later} == {"disarmed"} and all(a.slip_score is None for a in later)
    armed.arm()
    assert armed.update(left[0], right[0]).slip_score is not None
    with pytest.raises(MonitorError, match="fitted at 25 fps"):
        LearnedMonitor(60.0, model)
    with pytest.raises(MonitorError, match="left: frame is .*takes RGB frames"):
        LearnedMonitor(fps, model).update(left[0, ..., 0], right[0])
    with pytest.raises(MonitorError, match="both jaws' frames must be of one size"):
        LearnedMonitor(fps, model).update(left[0], right[0, :100])


def copy_set(root: Path, objects: int | None) -> Path:
    """Five objects, each with a slip and a shake trial, in each split (the vendored clips)."""
    for split in ("base_data_for_training", "base_data_for_validation"):
        for k in range(objects or 0):
            for clip, trial, slipped in ((SLIP, "exp_num_1", True), (WIGGLE, "exp_num_2", False)):
                folder = root / "base_data" / split / f"object{k}" / trial
                folder.mkdir(parents=True)
                for name in ("camera_0.avi", "camera_2.avi"):
                    shutil.copy(clip / name, folder / name)
                if slipped:
                    (folder / "slip.txt").write_text("slip\n")
    return root


@pytest.mark.slow
def test_bench_slip_fits_the_learned_monitor_on_training_and_scores_validation(capsys, tmp_path):
    root = copy_set(tmp_path / "copy", 5)
    written = tmp_path / "model.json"
    code, out, err = run(
        capsys,
        "bench",
        "slip",
        "--data",
        str(root),
        "--method",
        "learned",
        "--fit",
        "--write-model",
        str(written),
    )
    assert code == 0, err
    assert "fitted on 10 training trials of 5 objects" in out and "5-fold cross-validation by object" in out
    assert "learned monitor" in out and "never slips" in out and written.is_file()
    model = load_model(written)
    assert model.fitted_on["trials"] == 10 and model.fitted_on["cross_validation"]["folds"] == 5
    code, out, err = run(
        capsys, "bench", "slip", "--data", str(root), "--method", "learned", "--model", str(written), "--json"
    )
    assert code == 0, err
    body = json.loads(out)
    assert body["method"] == "learned" and body["model"]["trials"] == 10 and len(body["trials"]) == 10


def test_the_learned_monitor_from_the_command_line_and_its_refusals(capsys, tmp_path):
    code, out, err = run(
        capsys,
        "monitor",
        "--left",
        str(SLIP / "camera_0.avi"),
        "--right",
        str(SLIP / "camera_2.avi"),
        "--method",
        "learned",
        "--json",
    )
    assert code == 0, err
    lines = [json.loads(x) for x in out.strip().splitlines()]
    armed = [x for x in lines if x["state"] != "waiting"]
    assert len(lines) == 68 and lines[0]["state"] == "waiting" and "slip_score" not in lines[0]
    assert armed and all(0.0 <= x["slip_score"] <= 1.0 and "jaws" in x for x in armed)
    code, _, err = run(capsys, "monitor", "--left", "a", "--right", "b", "--model", str(DEFAULT_MODEL))
    assert code == 1 and "give --method learned" in err
    code, _, err = run(capsys, "monitor", "--left", "a", "--right", "b", "--method", "deep")
    assert code == 1 and "must be classical or learned" in err
    root = copy_set(tmp_path / "copy", 1)
    code, _, err = run(capsys, "bench", "slip", "--data", str(root), "--write-model", "m.json")
    assert code == 1 and "give both" in err
    code, _, err = run(capsys, "bench", "slip", "--data", str(root), "--method", "learned", "--fit")
    assert code == 1 and "needs 5 objects or more" in err
