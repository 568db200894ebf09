"""The decision on a process wrench: its rule on known capacities, then three real runs end to end."""

from __future__ import annotations

import json
import math
from pathlib import Path

import httpx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gripforce.cli import main
from gripforce.data import Dataset
from gripforce.deploy.predictor import InputError, Prediction, Predictor
from gripforce.deploy.wrench_decision import (
    CapacityPrediction,
    WrenchPredictor,
    WrenchRule,
    decide_wrench,
    parse_wrench,
)
from gripforce.errors import GripforceError
from gripforce.wrench import SHAPE_MARGIN, ApproxLimitSurface


def _pred(value: float, half: float, pull: str, spread: float = 0.0) -> Prediction:
    return Prediction(
        value, spread, half / 1.96, value - half, value + half, 1.96, [value], "test", pull=pull
    )


def _caps(f_y=(8.0, 2.0), f_z=(10.0, 2.0), m_x=(0.08, 0.02), spread=0.0) -> CapacityPrediction:
    return CapacityPrediction(
        _pred(*f_y, "y", spread), _pred(*f_z, "z", spread), _pred(*m_x, "twist", spread * 0.001)
    )


def test_a_pure_pull_along_z_on_a_centred_shape_is_its_force_over_the_lower_end_shrunk_by_the_margin():
    rule = WrenchRule(centre_radius_mm=0.0)
    d = decide_wrench(_caps(), (0.0, 4.0, 0.0), rule)
    assert d.safe_capacities == (6.0, 8.0, 0.06)
    assert d.load == pytest.approx((1 + SHAPE_MARGIN) * 4.0 / 8.0)
    assert d.action == "PROCEED" and d.margin == pytest.approx(1 - d.load)
    # the safe scale is where the decision turns: just inside PROCEED, just beyond REGRIP
    edge = d.safe_scale * 4.0
    assert decide_wrench(_caps(), (0.0, edge * 0.999, 0.0), rule).action == "PROCEED"
    assert decide_wrench(_caps(), (0.0, edge * 1.001, 0.0), rule).action == "REGRIP"


def test_a_wrench_outside_the_surface_is_regrip_though_each_component_alone_is_carried():
    rule = WrenchRule(centre_radius_mm=0.0, shape_margin=0.0)
    caps = _caps()
    for one in ((5.5, 0.0, 0.0), (0.0, 7.5, 0.0), (0.0, 0.0, 0.055)):
        assert decide_wrench(caps, one, rule).action == "PROCEED"
    d = decide_wrench(caps, (5.5, 7.5, 0.055), rule)  # each under its lower end, together far outside
    assert d.action == "REGRIP" and d.load > 1.5 and d.margin < 0
    assert "> 1" in d.reason


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-10, 10),
    st.floats(-10, 10),
    st.floats(-0.1, 0.1),
    st.floats(0.5, 4.0),
)
def test_an_unknown_centre_never_lets_more_through_than_the_centred_shape(f_y, f_z, m_x, radius):
    caps = _caps(m_x=(0.2, 0.02))
    centred = decide_wrench(caps, (f_y, f_z, m_x), WrenchRule(centre_radius_mm=0.0))
    off = decide_wrench(caps, (f_y, f_z, m_x), WrenchRule(centre_radius_mm=radius))
    assert off.load >= centred.load - 1e-12
    if off.action == "PROCEED":
        assert centred.action == "PROCEED"


def test_the_worst_centre_is_the_shape_the_decision_is_built_on():
    rule = WrenchRule(centre_radius_mm=2.0, shape_margin=0.0)
    caps = _caps(m_x=(0.2, 0.02))
    w = (0.0, 6.0, 0.0)
    d = decide_wrench(caps, w, rule)
    y_c, z_c = d.worst_centre_mm
    # a pull through the axis turns a contact centred off it: the worst centre is on the rim at z_c = 0
    assert abs(y_c) == pytest.approx(2.0) and z_c == pytest.approx(0.0, abs=1e-9)
    floor = rule.torque_radius_mm * 0.5 * (6.0 + 8.0) / 1000.0
    shape = ApproxLimitSurface.from_pulls(6.0, 8.0, 0.18, y_c, -z_c, exponent=rule.exponent, min_m_c_nm=floor)
    assert d.load == pytest.approx(float(shape.load(np.array(w))))
    assert d.load > decide_wrench(caps, w, WrenchRule(centre_radius_mm=0.0, shape_margin=0.0)).load


def test_the_torque_about_the_centre_has_a_floor_and_without_it_a_weak_twist_regrips_naming_why():
    caps = _caps(
        m_x=(0.02, 0.015)
    )  # M_x's lower end 0.005 N m: less than F_z's slide about a centre 3 mm off
    bare = decide_wrench(caps, (0.0, 1.0, 0.0), WrenchRule(centre_radius_mm=3.0, torque_radius_mm=0.0))
    assert bare.action == "REGRIP" and math.isinf(bare.load) and bare.safe_scale == 0.0
    assert "no torque about it is assured" in bare.reason
    assert bare.to_dict()["load"] is None  # JSON has no inf
    json.dumps(bare.to_dict())
    floored = decide_wrench(caps, (0.0, 1.0, 0.0), WrenchRule(centre_radius_mm=3.0, torque_radius_mm=3.0))
    assert math.isfinite(floored.load) and floored.load > 0
    # the floor is the torque about the worst centre: 3 mm x the mean of the lower ends 6 and 8 N
    shape = ApproxLimitSurface.from_pulls(6.0, 8.0, 0.005, 3.0, 0.0, exponent=1.7, min_m_c_nm=0.021)
    assert shape.m_c_nm == pytest.approx(0.021)


def test_a_grip_whose_capacity_or_members_fail_regrips_naming_why():
    none = decide_wrench(_caps(f_z=(1.0, 2.0)), (0.0, 0.1, 0.0))
    assert none.action == "REGRIP" and "F_z's interval reaches -1 N" in none.reason
    split = decide_wrench(_caps(spread=6.0), (0.0, 0.1, 0.0))
    assert split.action == "REGRIP" and "the y run's fold models disagree: spread 6 N > 5 N" in split.reason


@pytest.mark.parametrize(
    ("wrench", "message"),
    [
        ((1.0, 2.0), "2 numbers given; must be three"),
        ((1.0, float("nan"), 0.0), "wrench.f_z_n = nan: must be a finite number"),
        ((1.0, 2.0, 500.0), "wrench.m_x_nm = 500.0: must lie within +-100"),
        ((True, 2.0, 0.0), "wrench.f_y_n = True: must be a finite number"),
        (5.0, "wrench: must be three numbers"),
    ],
)
def test_a_wrench_that_is_not_three_finite_numbers_is_refused_naming_the_component(wrench, message):
    with pytest.raises(InputError, match=message.replace("+", r"\+")):
        parse_wrench(wrench)


WRENCH_CAMPAIGN = """
name: wrench
rig: {kind: simulated, seed: 1, image_size: [64, 48], sim: {pull: {torque_noise_nm: 0.005}}}
grip: {forces_n: [30, 50]}
pull: {directions: [z, y, twist]}
parts:
  - name: gear
    surfaces: [face]
    poses: {face: {y_mm: [-4, 4], z_mm: [28, 32], theta_deg: [0, 0], y_step_mm: 2, z_step_mm: 2}}
  - {name: gear_2, surfaces: [face], poses: {face: {y_mm: [0, 0], z_mm: [18, 18], theta_deg: [0, 0]}}}
"""


@pytest.fixture(scope="module")
def wrench_runs(tmp_path_factory) -> tuple[Path, dict[str, Path]]:
    """A dataset pulled along z and y and twisted, and a tiny run for each capacity."""
    from tests.conftest import record_campaign

    root = tmp_path_factory.mktemp("wrench")
    data = record_campaign(root, WRENCH_CAMPAIGN)
    args = ["--model", "snn", "--folds", "2", "--epochs", "1", "--input-size", "32x24", "--fold-by", "trial"]
    runs = {}
    for pull in ("y", "z", "twist"):
        runs[pull] = root / f"run-{pull}"
        assert main(["train", "--data", str(data), *args, "--pull", pull, "--out", str(runs[pull])]) == 0
    return data, runs


def _capacity_runs(runs: dict[str, Path]) -> list[str]:
    """The three capacity runs as the wrench commands take them."""
    return ["--run", str(runs["z"]), "--run-y", str(runs["y"]), "--run-twist", str(runs["twist"])]


@pytest.fixture(scope="module")
def frames(wrench_runs) -> list[str]:
    data, _ = wrench_runs
    with Dataset.open(data) as ds:
        folder = ds.trial_dir(ds.trials(pull="z", status="ok")[0].id)
    return [str(folder / "left.png"), str(folder / "right.png")]


def test_predict_decides_on_a_wrench_from_the_three_runs_capacities(wrench_runs, frames, capsys):
    _, runs = wrench_runs
    base = ["predict", *frames, *_capacity_runs(runs)]
    assert main([*base, "--wrench", "0", "0.5", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["capacities"]) == {"y", "z", "twist"}
    assert [out["capacities"][k]["pull"] for k in ("y", "z", "twist")] == ["y", "z", "twist"]
    low = [out["capacities"][k]["lower_n"] for k in ("y", "z", "twist")]
    assert out["decision"]["safe_capacities"] == pytest.approx(low)
    assert out["decision"]["wrench"] == [0.0, 0.5, 0.0] and out["units"]["m_x"] == "N m"
    assert main([*base, "--wrench", "-500", "900", "50"]) == 0  # far outside any grip: REGRIP, said in words
    said = capsys.readouterr().out
    assert "REGRIP: wrench (-500 N, 900 N, 50 N m)" in said and "F_y " in said and "M_x " in said


def test_predict_with_a_wrench_needs_all_three_runs_each_of_its_own_direction(wrench_runs, frames, capsys):
    _, runs = wrench_runs
    assert main(["predict", *frames, "--run", str(runs["z"]), "--wrench", "0", "1", "0"]) == 1
    assert "--run-y, --run-twist: a decision on a process wrench takes" in capsys.readouterr().err
    swapped = ["--run", str(runs["y"]), "--run-y", str(runs["z"]), "--run-twist", str(runs["twist"])]
    assert main(["predict", *frames, *swapped, "--wrench", "0", "1", "0"]) == 1
    assert (
        "learned the capacity along z, not y; give the run trained with --pull y" in capsys.readouterr().err
    )
    both = _capacity_runs(runs)
    assert main(["predict", *frames, *both, "--wrench", "0", "1", "0", "--required-force", "3"]) == 1
    assert "with --wrench the wrench decides" in capsys.readouterr().err


def test_the_python_api_refuses_a_grip_parameter_none_of_the_runs_takes(wrench_runs, frames):
    from gripforce.data.images import read_png

    _, runs = wrench_runs
    wp = WrenchPredictor.load(runs, "torch")
    left, right = (
        read_png(Path(f), side, wp.frame_size, InputError) for f, side in zip(frames, ("left", "right"))
    )
    caps = wp.predict(left, right)
    assert caps.z.lower_n < caps.z.force_n < caps.z.upper_n
    with pytest.raises(InputError, match="theta_deg = 5.0: none of the three runs takes it"):
        wp.predict(left, right, theta_deg=5.0)
    with pytest.raises(GripforceError, match="no run for the twist capacity"):
        WrenchPredictor({k: Predictor.load(v, "torch") for k, v in runs.items() if k != "twist"})


def test_the_service_answers_a_process_wrench_over_http(wrench_runs, frames):
    from gripforce.deploy.service import create_app
    from tests.deploy.conftest import AUTH, serving_app

    _, runs = wrench_runs
    wp = WrenchPredictor.load(runs, "torch")
    app = create_app(
        wp.predictors["z"], token="s3cret", wrench=wp, wrench_rule=WrenchRule(centre_radius_mm=1.0)
    )
    files = {
        side: (Path(f).name, Path(f).read_bytes(), "image/png") for f, side in zip(frames, ("left", "right"))
    }
    with serving_app(app) as url:
        r = httpx.post(
            f"{url}/v1/predict/wrench",
            files=files,
            data={"f_y_n": 0, "f_z_n": 0.5, "m_x_nm": 0},
            headers=AUTH,
        )
        assert r.status_code == 200, r.text
        body = r.json()
        assert body["decision"]["action"] in ("PROCEED", "REGRIP") and body["rule"]["centre_radius_mm"] == 1.0
        assert body["decision"]["safe_capacities"][1] == pytest.approx(body["capacities"]["z"]["lower_n"])
        bad = httpx.post(
            f"{url}/v1/predict/wrench",
            files=files,
            data={"f_y_n": 0, "f_z_n": 0.5, "m_x_nm": 101},
            headers=AUTH,
        )
        assert bad.status_code == 422 and "m_x_nm" in bad.json()["detail"]
        missing = httpx.post(f"{url}/v1/predict/wrench", files=files, data={"f_z_n": 1}, headers=AUTH)
        assert missing.status_code == 422 and "f_y_n" in missing.json()["detail"]
        import base64

        from gripforce.data.images import read_png

        def raw(f: str, side: str) -> dict:
            img = read_png(Path(f), side, wp.frame_size, InputError)
            return {"shape": list(img.shape), "data": base64.b64encode(img.tobytes()).decode()}

        body_raw = {"left": raw(frames[0], "left"), "right": raw(frames[1], "right")}
        r = httpx.post(
            f"{url}/v1/predict/wrench/raw",
            json={**body_raw, "f_y_n": 0, "f_z_n": 0.5, "m_x_nm": 0},
            headers=AUTH,
        )
        assert r.status_code == 200, r.text
        assert r.json()["decision"]["load"] == pytest.approx(
            body["decision"]["load"]
        )  # PNG or raw: one answer
        r = httpx.post(
            f"{url}/v1/predict/wrench/raw", json={**body_raw, "f_y_n": 0, "f_z_n": 0.5}, headers=AUTH
        )
        assert r.status_code == 422 and "m_x_nm" in r.json()["detail"]
        r = httpx.post(
            f"{url}/v1/predict/wrench/raw",
            json={**body_raw, "f_y_n": 0, "f_z_n": 0.5, "m_x_nm": 0, "required_force_n": 3},
            headers=AUTH,
        )
        assert r.status_code == 422 and "required_force_n" in r.json()["detail"]
        info = httpx.get(f"{url}/v1/model", headers=AUTH).json()
        assert set(info["wrench"]["runs"]) == {"y", "z", "twist"}
    plain = create_app(wp.predictors["z"], token="s3cret")
    with serving_app(plain) as url:  # served without the y and twist runs, there is no wrench endpoint
        r = httpx.post(
            f"{url}/v1/predict/wrench", files=files, data={"f_y_n": 0, "f_z_n": 1, "m_x_nm": 0}, headers=AUTH
        )
        assert r.status_code == 404


def test_evaluate_wrench_scores_the_decision_against_the_resimulated_grips_surfaces(
    wrench_runs, capsys, tmp_path
):
    from gripforce.deploy.wrench_eval import evaluate_wrench

    data, runs = wrench_runs
    out = evaluate_wrench(runs, data, WrenchRule(), grips=2, directions=6)
    assert out["grips"] == 2 and out["parts"] == ["gear_2"]  # the unseen part only
    scores = {s["source"]: s for s in out["scores"]}
    assert set(scores) == {"models", "constant", "fg_line", "truth"}
    # on the true capacities the rule's shrink and disc keep every decision inside the true surface
    assert scores["truth"]["unsafe_share"] == 0.0 and 0 < scores["truth"]["median_usable"] < 1
    loose = evaluate_wrench(
        runs,
        data,
        WrenchRule(shape_margin=0.0, centre_radius_mm=0.0, torque_radius_mm=0.0),
        grips=2,
        directions=6,
    )
    assert {s["source"]: s for s in loose["scores"]}["truth"]["median_usable"] > scores["truth"][
        "median_usable"
    ]
    assert out["components"]["twist"]["unit"] == "N m" and out["components"]["z"]["rmse_fg_line"] > 0
    args = _capacity_runs(runs)
    png = tmp_path / "ratios.png"
    cmd = [
        "evaluate-wrench",
        *args,
        "--data",
        str(data),
        "--grips",
        "1",
        "--directions",
        "4",
        "--plot",
        str(png),
    ]
    assert main(cmd) == 0
    shown = capsys.readouterr().out
    assert "PROCEED beyond the surface" in shown and "the true capacities" in shown
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main([*cmd[:-2], "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert "ratios" not in printed and printed["grips"] == 1


def test_evaluate_wrench_refuses_a_dataset_the_simulator_does_not_reproduce(wrench_runs, tmp_path):
    import shutil
    import sqlite3

    from gripforce.deploy.wrench_eval import evaluate_wrench

    data, runs = wrench_runs
    copy = tmp_path / "ds"
    shutil.copytree(data, copy)
    with sqlite3.connect(copy / "index.sqlite") as conn:
        conn.execute("UPDATE trials SET true_slip_force_n = true_slip_force_n + 1 WHERE pull = 'z'")
    with pytest.raises(GripforceError, match="the simulator gives a z capacity of .* the dataset recorded"):
        evaluate_wrench(runs, copy, grips=1, directions=4)


# -- the friction centre from two lever runs ------------------------------------------------------


def _lever(value: float, half: float, pull: str) -> Prediction:
    return Prediction(
        value, 0.0, half / 1.96, value - half, value + half, 1.96, [value], "test", pull=pull, target="lever"
    )


def test_levers_put_the_centre_in_their_box_and_a_narrow_box_permits_more_than_the_disc():
    disc = _caps()
    near = CapacityPrediction(disc.y, disc.z, disc.twist, _lever(0.5, 0.3, "z"), _lever(-0.2, 0.3, "y"))
    (y_lo, y_hi), (z_lo, z_hi) = near.centre_box()
    assert (y_lo, y_hi, z_lo, z_hi) == pytest.approx((0.2, 0.8, -0.1, 0.5))
    rule = WrenchRule()
    centres = rule.centres(near.centre_box())
    assert centres.shape == (25, 2) and centres[:, 0].min() == pytest.approx(0.2)
    assert centres[:, 1].max() == pytest.approx(0.5)
    w = (0.0, 2.0, 0.01)
    on_disc, in_box = decide_wrench(disc, w, rule), decide_wrench(near, w, rule)
    assert in_box.load < on_disc.load  # the disc's worst centre lies 6.6 mm out; the box's within 1 mm
    assert "within the levers' intervals (y_c +0.2..+0.8, z_c -0.1..+0.5 mm)" in in_box.reason
    y_c, z_c = in_box.worst_centre_mm
    assert 0.2 - 1e-9 <= y_c <= 0.8 + 1e-9 and -0.1 - 1e-9 <= z_c <= 0.5 + 1e-9
    # a box beyond the disc, on the side the torque adds to, costs more: the centre is where the levers say
    far = CapacityPrediction(disc.y, disc.z, disc.twist, _lever(-9.0, 0.3, "z"), _lever(0.0, 0.3, "y"))
    assert decide_wrench(far, w, rule).load > on_disc.load


def test_a_lever_run_whose_members_disagree_regrips_naming_it():
    c = _caps()
    wide = _lever(0.0, 1.0, "z")
    wide = Prediction(**{**wide.to_dict(), "spread_n": 3.0})
    d = decide_wrench(CapacityPrediction(c.y, c.z, c.twist, wide, _lever(0.0, 1.0, "y")), (0.0, 1.0, 0.0))
    assert d.action == "REGRIP" and "the z lever run's fold models disagree: spread 3 mm > 2 mm" in d.reason


def test_a_lever_prediction_decides_nothing_on_a_required_force():
    from gripforce.deploy.decision import DecisionRule, answer, decide

    lever = _lever(1.0, 0.5, "z")
    with pytest.raises(GripforceError, match="a lever run predicts where the z pull's resistance acts"):
        decide(lever, 1.0)
    with pytest.raises(GripforceError, match="alone it decides nothing"):
        answer(lever, DecisionRule())


def test_bench_predict_times_the_wrench_decision_beside_each_of_its_runs(wrench_runs, capsys):
    _, runs = wrench_runs
    args = ["bench", "predict", *_capacity_runs(runs), "--repeats", "5"]
    assert main([*args, "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["wrench"]
    assert [r["what"] for r in rows] == [
        "y run alone",
        "z run alone",
        "twist run alone",
        "the wrench decision (3 runs)",
    ]
    assert [r["run"] for r in rows[:3]] == [str(runs[k]) for k in ("y", "z", "twist")]
    assert all(r["calls"] == 5 and 0 < r["min_ms"] <= r["p50_ms"] <= r["p99_ms"] for r in rows)
    assert rows[-1]["members"] == sum(r["members"] for r in rows[:3]) == 6  # 2 folds a run
    assert main(args) == 0
    assert "a decision on a process wrench" in capsys.readouterr().out
    assert main(["bench", "predict", "--run", str(runs["z"]), "--run-y", str(runs["y"])]) == 1
    assert "the wrench decision is timed with its three capacity runs" in capsys.readouterr().err
    assert main([*args, "--members", "1"]) == 1
    assert "each run is timed as predict --wrench loads it" in capsys.readouterr().err


def test_the_wrench_decisions_onnx_sessions_do_not_spin_and_a_run_alone_does(wrench_runs, tmp_path):
    import shutil

    from gripforce.deploy.predictor import Predictor
    from gripforce.deploy.wrench_decision import WrenchPredictor

    _, runs = wrench_runs
    copies = {
        k: Path(shutil.copytree(v, tmp_path / k)) for k, v in runs.items()
    }  # the export writes in a run
    for run in copies.values():
        assert main(["export", "--run", str(run), "--format", "onnx"]) == 0
    entry = "session.intra_op.allow_spinning"
    wp = WrenchPredictor.load(copies)
    assert {p.backend for p in wp.predictors.values()} == {"onnx"}
    assert {
        p._runner.get_session_options().get_session_config_entry(entry) for p in wp.predictors.values()
    } == {"0"}
    alone = Predictor.load(copies["z"])
    assert (
        alone.backend == "onnx" and alone._runner.get_session_options().get_session_config_entry(entry) == "1"
    )


@pytest.fixture(scope="module")
def lever_runs(wrench_runs) -> dict[str, Path]:
    """Tiny lever runs on the wrench dataset's z and y pulls."""
    data, runs = wrench_runs
    args = ["--model", "snn", "--folds", "2", "--epochs", "1", "--input-size", "32x24", "--fold-by", "trial"]
    out = {}
    for pull in ("z", "y"):
        out[f"lever_{pull}"] = runs["z"].parent / f"run-lever-{pull}"
        cmd = ["train", "--data", str(data), *args, "--pull", pull, "--target", "lever"]
        assert main([*cmd, "--out", str(out[f"lever_{pull}"])]) == 0
    return out


def test_predict_takes_the_centre_from_the_lever_runs(wrench_runs, lever_runs, frames, capsys):
    _, runs = wrench_runs
    base = ["predict", *frames, *_capacity_runs(runs)]
    levers = ["--run-lever-z", str(lever_runs["lever_z"]), "--run-lever-y", str(lever_runs["lever_y"])]
    assert main([*base, *levers, "--wrench", "0", "0.5", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    lz, ly = out["capacities"]["lever_z"], out["capacities"]["lever_y"]
    assert (lz["pull"], lz["target"], ly["pull"], ly["target"]) == ("z", "lever", "y", "lever")
    y_c, z_c = out["decision"]["worst_centre_mm"]
    assert lz["lower_n"] - 1e-9 <= y_c <= lz["upper_n"] + 1e-9
    assert -ly["upper_n"] - 1e-9 <= z_c <= -ly["lower_n"] + 1e-9
    # swapped, or one alone: refused by name
    swapped = ["--run-lever-z", str(lever_runs["lever_y"]), "--run-lever-y", str(lever_runs["lever_z"])]
    assert main([*base, *swapped, "--wrench", "0", "0.5", "0"]) == 1
    assert (
        "learned the lever along y, not z; give the run trained with --pull z --target lever"
        in capsys.readouterr().err
    )
    assert main([*base, *levers[:2], "--wrench", "0", "0.5", "0"]) == 1
    assert "a lever run along z alone; the friction centre takes both" in capsys.readouterr().err
    # a lever run alone says where the pull acts, in mm, and decides nothing
    assert main(["predict", *frames, "--run", str(lever_runs["lever_z"])]) == 0
    assert "lever of the z pull (the friction centre's y_c)" in capsys.readouterr().out
    assert main(["predict", *frames, "--run", str(lever_runs["lever_z"]), "--required-force", "2"]) == 1
    assert "a lever run predicts where the pull's resistance acts" in capsys.readouterr().err


def test_a_lever_run_is_not_served_as_the_capacity_run(lever_runs):
    from gripforce.deploy.service import create_app

    with pytest.raises(GripforceError, match="a lever run \\(target lever\\) decides nothing alone"):
        create_app(Predictor.load(lever_runs["lever_z"], "torch"))


def test_evaluate_wrench_with_levers_scores_the_centre_they_give(wrench_runs, lever_runs):
    from gripforce.deploy.wrench_eval import evaluate_wrench

    data, runs = wrench_runs
    out = evaluate_wrench({**runs, **lever_runs}, data, WrenchRule(), grips=2, directions=6)
    scores = {s["source"]: s for s in out["scores"]}
    assert set(scores) == {"models", "models_levers", "constant", "fg_line", "truth", "truth_centre"}
    # the true capacities at the true centre permit more than at the disc's worst centre
    assert scores["truth_centre"]["median_usable"] > scores["truth"]["median_usable"]
    lever = out["components"]["lever_z"]
    assert lever["unit"] == "mm" and lever["noise_floor"] is not None and lever["rmse_constant"] > 0


def test_evaluate_wrench_on_the_contact_maps_needs_no_centre_and_permits_more(wrench_runs):
    from gripforce.deploy.wrench_eval import evaluate_wrench

    data, runs = wrench_runs
    out = evaluate_wrench(runs, data, WrenchRule(), grips=2, directions=6, contact_map=True)
    scores = {s["source"]: s for s in out["scores"]}
    assert {"models_map", "truth_map"} <= set(scores) and out["frame"] == [64, 48]
    # the true capacities on the maps: within the map shape's margin of the true surface, and far
    # more of it than the closed shape with its centre unknown on the disc leaves
    assert scores["truth_map"]["worst_over"] <= 0.0
    assert scores["truth_map"]["median_usable"] > max(0.8, scores["truth"]["median_usable"])
    ratios = np.asarray(out["ratios"]["truth_map"])
    assert ratios.shape == (2, 6) and (ratios > 0).all()


@pytest.mark.slow
def test_evaluate_wrench_on_the_frames_maps_renders_each_grip_and_shrinks_by_its_margin(wrench_runs):
    from gripforce.deploy.wrench_eval import evaluate_wrench
    from gripforce.photometric import FRAME_MAP_MARGIN

    data, runs = wrench_runs
    out = evaluate_wrench(runs, data, WrenchRule(), grips=2, directions=6, from_frames=True)
    scores = {s["source"]: s for s in out["scores"]}
    assert {"models_frames", "truth_frames"} <= set(scores) and "truth_map" not in scores
    assert out["frame_map_margin"] == FRAME_MAP_MARGIN and out["map_margin"] is None
    ratios = np.asarray(out["ratios"]["truth_frames"])
    assert ratios.shape == (2, 6) and np.isfinite(ratios).all() and (ratios > 0).all()
    # the runs' lower ends are below the true capacities: the same maps permit less on them
    assert scores["models_frames"]["median_usable"] < scores["truth_frames"]["median_usable"]
