"""Per-part calibration: the scale's estimate, its storage in the run, and its use."""

import json
import shutil

import httpx
import numpy as np
import pytest

from gripforce.cli import main
from gripforce.data import Dataset
from gripforce.data.images import encode_png
from gripforce.errors import GripforceError
from gripforce.runs import PartCalibration, Run
from gripforce.scale_fit import (
    SCALE_PRIOR_SD,
    calibrated_half_width,
    fit_scale,
    pull_noise_sd,
    residual_sd_line,
)


def test_the_scale_of_synthetic_predictions_is_recovered_and_its_doubt_shrinks_with_pulls():
    rng = np.random.default_rng(0)
    predicted = rng.uniform(5, 30, 400)
    labels = 0.8 * predicted + rng.normal(0, 1.0, 400)  # a part 20 % less grippy than the training parts
    scale, sd = fit_scale(predicted, labels, noise_sd_n=1.0)
    assert scale == pytest.approx(0.8, abs=3 * sd) and sd < 0.005
    assert fit_scale(predicted[:0], labels[:0], 1.0) == (
        1.0,
        pytest.approx(SCALE_PRIOR_SD),
    )  # no pull: the prior
    sds = [fit_scale(predicted[:k], labels[:k], 1.0)[1] for k in (1, 3, 10, 30)]
    assert sds == sorted(sds, reverse=True) and sds[0] < SCALE_PRIOR_SD
    few = fit_scale(predicted[:3], labels[:3], 1.0)[0]
    assert abs(few - 0.8) < 0.05  # three pulls take it most of the way from 1 to the truth
    widths = [calibrated_half_width(20.0, 0.5, 1.0, 0.8, s, 2.0) for s in sds]
    assert widths == sorted(widths, reverse=True)  # the fewer the pulls, the wider the interval
    assert calibrated_half_width(20.0, 0.5, 1.0, 1.0, 0.0, 2.0) == pytest.approx(2.0 * np.hypot(0.5, 1.0))
    with pytest.raises(ValueError, match="noise_sd_n = 0.0: must be positive"):
        fit_scale(predicted, labels, 0.0)


def test_the_noise_line_is_recovered_past_each_parts_own_scale_and_weighs_the_quiet_pulls_more():
    """Held-out predictions of parts with their own scales and a noise that grows with the
    force: the line comes back, the parts' scales do not leak into it, and a scale fitted
    with it is closer to the truth on average than one fitted with a constant noise."""
    rng = np.random.default_rng(1)
    parts = np.repeat(np.array(["a", "b", "c", "d"]), 500)
    predicted = rng.uniform(5, 35, parts.size)
    true_scale = {"a": 0.7, "b": 0.9, "c": 1.0, "d": 1.2}
    sd = 0.3 + 0.06 * predicted
    labels = np.array([true_scale[q] for q in parts]) * predicted + rng.normal(0, 1, parts.size) * sd
    a, b = residual_sd_line(parts, labels, predicted)
    assert a == pytest.approx(0.3, abs=0.15) and b == pytest.approx(0.06, abs=0.01)
    noise = pull_noise_sd(predicted, (a, b), cv_precision_n=5.0)
    assert noise.min() >= 0.5 and np.allclose(pull_noise_sd(predicted, None, 5.0), 5.0)
    errors = {"line": [], "constant": []}
    for _ in range(300):
        pick = rng.choice(parts.size, 10, replace=False)
        p, y = predicted[pick], 0.8 * predicted[pick] + rng.normal(0, 1, 10) * sd[pick]
        errors["line"].append(abs(fit_scale(p, y, pull_noise_sd(p, (a, b), 5.0), prior_sd=10)[0] - 0.8))
        errors["constant"].append(abs(fit_scale(p, y, 1.5, prior_sd=10)[0] - 0.8))
    assert np.mean(errors["line"]) < np.mean(errors["constant"])


def test_a_run_lists_and_removes_calibrations_and_never_replaces_one_silently(tmp_path):
    run = Run(tmp_path)
    assert run.calibrations() == {}
    cal = PartCalibration(part="gear_2", scale=0.9, scale_sd=0.05, pulls=10)
    run.add_calibration(cal)
    assert run.calibrations() == {"gear_2": cal}
    with pytest.raises(
        GripforceError, match="'gear_2' is calibrated already .* remove that calibration first"
    ):
        run.add_calibration(cal.model_copy(update={"scale": 1.2}))
    assert run.calibrations()["gear_2"].scale == 0.9
    assert run.remove_calibration("gear_2") == cal and run.calibrations() == {}
    with pytest.raises(GripforceError, match="'gear_2' has no calibration"):
        run.remove_calibration("gear_2")


@pytest.fixture
def calibrated(tiny_run, learn_data, tmp_path):
    """A copy of the tiny run with gear_2 calibrated on 3 pulls through the CLI."""
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    (run / "model.onnx").unlink(missing_ok=True)
    assert (
        main(["calibrate", "--run", str(run), "--data", str(learn_data), "--part", "gear_2", "--pulls", "3"])
        == 0
    )
    return run


def test_predict_and_the_service_apply_a_stored_calibration(calibrated, learn_data, capsys):
    from gripforce.deploy.predictor import Predictor
    from tests.deploy.conftest import AUTH, serving

    cal = Run.open(calibrated).calibrations()["gear_2"]
    with Dataset.open(learn_data) as ds:
        row = ds.trials(part="gear_2")[0]
        ids = [r.id for r in sorted(ds.trials(part="gear_2"), key=lambda r: r.id)][:3]
        frames = ds.images(row.id)
    assert cal.pulls == 3 and cal.trial_ids == ids and 0 < cal.scale_sd < SCALE_PRIOR_SD
    pred = Predictor.load(calibrated, "torch")
    plain, known, other = (
        pred.predict(*frames),
        pred.predict(*frames, part="gear_2"),
        pred.predict(*frames, part="gear"),
    )
    assert known.force_n == pytest.approx(cal.scale * plain.force_n)
    half = calibrated_half_width(
        plain.force_n, plain.spread_n, plain.cv_precision_n, cal.scale, cal.scale_sd, plain.k_sigma
    )
    assert known.upper_n - known.lower_n == pytest.approx(2 * half)
    assert known.calibration == {"scale": cal.scale, "scale_sd": cal.scale_sd, "pulls": 3}
    assert (
        other.calibration is None and other.force_n == plain.force_n and other.part == "gear"
    )  # uncalibrated: as before
    capsys.readouterr()
    for side, img in zip("lr", frames):
        (calibrated / f"{side}.png").write_bytes(encode_png(img))
    args = [
        "predict",
        "--run",
        str(calibrated),
        str(calibrated / "l.png"),
        str(calibrated / "r.png"),
        "--backend",
        "torch",
    ]
    assert main([*args, "--part", "gear_2"]) == 0
    assert f"part gear_2: calibrated on 3 pulls, scale {cal.scale:.3f}" in capsys.readouterr().out
    assert main([*args, "--part", "gear"]) == 0
    assert "part gear: uncalibrated" in capsys.readouterr().out
    with serving(pred) as url:
        files = {
            "left": ("l.png", encode_png(frames[0]), "image/png"),
            "right": ("r.png", encode_png(frames[1]), "image/png"),
        }
        body = httpx.post(
            f"{url}/v1/predict", files=files, data={"part": "gear_2"}, headers=AUTH, timeout=30
        ).json()
        assert body["prediction"]["force_n"] == pytest.approx(known.force_n, abs=1e-6)
        assert body["prediction"]["calibration"]["pulls"] == 3 and body["prediction"]["part"] == "gear_2"
        info = httpx.get(f"{url}/v1/model", headers=AUTH).json()
        assert info["calibrated_parts"] == ["gear_2"]


def test_calibrate_lists_removes_and_refuses_bad_requests(calibrated, learn_data, capsys):
    capsys.readouterr()
    assert main(["calibrate", "--run", str(calibrated), "--list"]) == 0
    assert "gear_2: scale" in capsys.readouterr().out
    assert (
        main(
            [
                "calibrate",
                "--run",
                str(calibrated),
                "--data",
                str(learn_data),
                "--part",
                "gear_2",
                "--pulls",
                "3",
            ]
        )
        == 1
    )
    assert "calibrated already" in capsys.readouterr().err
    assert (
        main(
            [
                "calibrate",
                "--run",
                str(calibrated),
                "--data",
                str(learn_data),
                "--part",
                "nut",
                "--pulls",
                "3",
            ]
        )
        == 1
    )
    assert "no labelled pulls of part(s) nut" in capsys.readouterr().err
    assert (
        main(
            [
                "calibrate",
                "--run",
                str(calibrated),
                "--data",
                str(learn_data),
                "--part",
                "gear",
                "--pulls",
                "100000",
            ]
        )
        == 1
    )
    assert "pulls = 100000" in capsys.readouterr().err
    assert main(["calibrate", "--run", str(calibrated), "--remove", "gear_2"]) == 0
    assert json.loads((calibrated / "calibrations.json").read_text()) == {}


def test_bench_calibrate_scores_each_unseen_part_on_pulls_it_did_not_calibrate_on(
    tiny_run, learn_data, capsys
):
    assert (
        main(
            [
                "bench",
                "calibrate",
                "--run",
                str(tiny_run),
                "--data",
                str(learn_data),
                "--pulls",
                "0",
                "--pulls",
                "3",
                "--draws",
                "4",
                "--json",
            ]
        )
        == 0
    )
    rows = json.loads(capsys.readouterr().out)
    by_k = {r["pulls"]: r for r in rows if r["part"] == "gear_2"}
    assert set(by_k) == {0, 3} and by_k[0]["scale"] == 1.0 and by_k[0]["draws"] == 1
    assert by_k[3]["scored_pulls"] == by_k[0]["scored_pulls"] - 3 and by_k[3]["draws"] == 4


def test_training_records_the_noise_line_a_calibration_weighs_pulls_by(tiny_run):
    cv = Run.open(tiny_run).cv()
    a, b = cv.residual_sd
    assert np.isfinite([a, b]).all() and a + b * 20.0 > 0
