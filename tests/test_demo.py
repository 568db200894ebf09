"""The main job, scaled down: every step runs and leaves what the demo promises."""

import json
from contextlib import contextmanager

from gripforce.demo import run_demo, summary_lines
from gripforce.deploy.predictor import Predictor
from gripforce.runs import Run, SplitKind


class _Bar:
    console = type("C", (), {"print": staticmethod(lambda *a, **k: None)})()

    def add_task(self, *a, **k):
        return 0

    def update(self, *a, **k):
        pass


@contextmanager
def _progress():
    yield _Bar()


SMALL_CAMPAIGN = {
    "rig": {
        "kind": "simulated",
        "seed": 0,
        "image_size": [64, 48],
        "generated_parts": {"count": 3},
        "part_files": ["parts/hex_nut_m24.yaml"],
    },
    "sample": {"train": 60, "validation": 12},
}
SMALL_TRAINING = {"epochs": 1, "folds": 2, "input_size": [64, 48]}


def test_demo_end_to_end_scaled_down(tmp_path):
    lines = []
    result = run_demo(
        tmp_path / "demo",
        lines.append,
        _progress,
        campaign_overrides=SMALL_CAMPAIGN,
        train_overrides=SMALL_TRAINING,
    )
    assert [line[:5] for line in lines if line.startswith("[")] == ["[1/4]", "[2/4]", "[3/4]", "[4/4]"]
    for name in ("snn", "resnet18"):
        report = result.reports[name]
        assert {SplitKind.HELD_OUT, SplitKind.UNSEEN} <= set(report.splits)
        assert (result.runs[name] / "report" / "report.html").is_file()
    assert result.onnx.is_file() and Predictor.load(result.served).backend == "onnx"
    for run in result.runs.values():  # the shipped configs' choice: robust to a sensor unit it never saw
        assert Run.open(run).record.preprocess["frame_norm"] == "per_frame"
    text = "\n".join(summary_lines(result))
    assert (
        "a line in F_G" in text
        and "F_G, surface and theta" in text
        and "label noise floor" in text
        and "per unseen part" in text
    )
    assert "inside the nominal 95 % interval" in text
    assert "| snn |" in result.compare.read_text()
    # rerunning resumes: nothing is acquired or trained again
    lines.clear()
    run_demo(
        tmp_path / "demo",
        lines.append,
        _progress,
        campaign_overrides=SMALL_CAMPAIGN,
        train_overrides=SMALL_TRAINING,
    )
    assert "(72 from before); new: 0 ok" in lines[1]
    assert json.loads((result.runs["snn"] / "cv.json").read_text())["folds_done"] == [0, 1]


def test_the_demo_refuses_an_unknown_frame_norm_before_it_starts(tmp_path, capsys):
    from gripforce.cli import main

    assert main(["demo", "--out", str(tmp_path / "d"), "--frame-norm", "per_unit"]) == 2
    err = " ".join(capsys.readouterr().err.replace("│", " ").split())  # click's box, unwrapped
    assert "'--frame-norm'" in err and "'per_unit' is not one of 'dataset', 'per_frame'" in err
    assert not (tmp_path / "d").exists()
