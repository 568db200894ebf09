"""The baselines every model is shown beside, against hand computations."""

import json

import numpy as np
import pytest

from gripforce.baselines import GripFeatures, design_matrix, fit_predict
from gripforce.data.cache import build_cache
from gripforce.data.store import Dataset
from gripforce.evaluation.evaluate import evaluate_run, summarize
from gripforce.evaluation.render import verdict
from gripforce.runs import SplitKind


def _features(forces, lateral=None, theta=None):
    f = np.asarray(forces, float)
    return GripFeatures(
        f,
        np.zeros(f.size, bool) if lateral is None else np.asarray(lateral, bool),
        np.zeros(f.size) if theta is None else np.asarray(theta, float),
    )


def test_constant_and_line_by_hand():
    train = _features([20, 40, 60])
    y = np.array([0.30, 0.50, 0.60])
    test = _features([30, 50])
    assert fit_predict("constant", train, y, test) == pytest.approx([0.4666667, 0.4666667])
    # least squares by hand: slope = sum((x - 40)(y - 0.4667)) / sum((x - 40)^2) = 6 / 800
    slope, intercept = 6.0 / 800.0, 0.4666667 - 6.0 / 800.0 * 40
    assert fit_predict("fg_line", train, y, test) == pytest.approx(
        [intercept + slope * 30, intercept + slope * 50]
    )


def test_the_configuration_regressor_uses_surface_and_theta_and_ignores_what_training_cannot_tell():
    rng = np.random.default_rng(0)
    f = rng.choice([20.0, 40.0, 60.0], 60)
    lat = rng.random(60) < 0.5
    th = rng.choice([-30.0, 0.0, 30.0], 60)
    y = 0.1 + 0.005 * f + 0.1 * lat - 0.001 * np.abs(th)  # in the regressor's span
    x = GripFeatures(f, lat, th)
    assert fit_predict("configuration", x, y, x) == pytest.approx(y, abs=1e-9)
    assert np.abs(fit_predict("fg_line", x, y, x) - y).max() > 0.03  # a line in F_G cannot say the surface
    faces = GripFeatures(f, np.zeros(60, bool), np.zeros(60))  # one surface, one theta
    out = fit_predict(
        "configuration", faces, 0.01 * f, GripFeatures(np.array([30.0]), np.array([True]), np.array([45.0]))
    )
    assert np.isfinite(out).all()
    assert design_matrix("configuration", x).shape == (60, 9)


def test_evaluate_fits_the_baselines_on_the_runs_training_trials_only(tiny_run, learn_data):
    ev = evaluate_run(tiny_run, learn_data, "cpu")
    run = json.loads((tiny_run / "run.json").read_text())
    with Dataset.open(learn_data) as ds:
        cache = build_cache(ds, (64, 48))
    row_of = {int(t): r for r, t in enumerate(cache.ids)}
    train = np.array([row_of[t] for fold in run["fold_trials"] for t in fold])
    val = cache.rows("validation")
    unseen = next(s for s in ev.splits if s.kind is SplitKind.UNSEEN)
    f, y = cache.grip_force_n[train].astype(float), cache.labels[train].astype(float)
    slope, intercept = np.polyfit(f, y, 1)
    assert unseen.baselines["fg_line"] == pytest.approx(intercept + slope * cache.grip_force_n[val], abs=1e-5)
    assert unseen.baselines["constant"] == pytest.approx(np.full(val.size, y.mean()), abs=1e-6)
    held = next(s for s in ev.splits if s.kind is SplitKind.HELD_OUT)
    fold0 = np.array([row_of[t] for t in run["fold_trials"][0]])
    fold1 = np.array([row_of[t] for t in run["fold_trials"][1]])
    # the held-out fold 0's constant is fold 1's mean (its training trials), never its own
    assert held.baselines["constant"][: fold0.size] == pytest.approx(
        np.full(fold0.size, cache.labels[fold1].mean()), abs=1e-6
    )
    s = summarize(ev).split(SplitKind.UNSEEN)
    rmse = np.sqrt(np.mean((unseen.labels - unseen.baselines["fg_line"]) ** 2)) * ev.scale
    assert s.baselines["fg_line"].rmse_n == pytest.approx(rmse)
    words = str(verdict(s, "snn"))
    assert "a line in F_G" in words and ("does NOT beat" in words) == bool(s.loses_to)


def test_on_another_dataset_the_baselines_are_the_runs_own(tiny_run, small_dataset):
    """Trial ids of another dataset name other trials: the baselines then come from the
    coefficients the run stored in cv.json, fitted on its own training trials."""
    from gripforce.baselines import design_matrix

    stored = json.loads((tiny_run / "cv.json").read_text())["baseline_coefficients"]
    ev = evaluate_run(tiny_run, small_dataset, "cpu")
    assert [s.kind for s in ev.splits] == [SplitKind.UNSEEN, SplitKind.UNSEEN_SINGLE]
    with Dataset.open(small_dataset) as ds:
        cache = build_cache(ds, (64, 48))
    val = cache.rows("validation")
    unseen = ev.splits[0]
    for name, coef in stored.items():
        assert unseen.baselines[name] == pytest.approx(
            design_matrix(name, cache.features(val)) @ np.asarray(coef)
        )
    assert ev.info["train_label_mean"] == pytest.approx(stored["constant"][0])
