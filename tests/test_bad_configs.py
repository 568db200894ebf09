"""Each kind of bad config named in the trust issue: one ConfigError naming file, field, value and rule."""

import time
from dataclasses import replace

import pytest

from gripforce.cli import main
from gripforce.config import load_config
from gripforce.errors import ConfigError
from gripforce.experiment.campaign import Campaign
from gripforce.training.config import TrainConfig
from gripforce.training.space import SearchSpace

GEAR = "parts:\n  - name: gear\n    surfaces: [face]\n"


def _campaign(tmp_path, text):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "text, says",
    [
        (
            GEAR + "    poses: {face: {y_step_mm: abc}}\n",
            "c.yaml: parts[0].poses.face.y_step_mm = 'abc': input should be a valid number (line 4)",
        ),
        (
            GEAR + "    poses: {face: {y_mm: [5, -5]}}\n",
            "c.yaml: parts[0].poses.face: y_mm: lower bound 5 above upper bound -5",
        ),
        ("rig: {sim: {no_such: 1}}\n" + GEAR, "c.yaml: rig.sim.no_such = 1: unknown field (line 1)"),
        ("repeats: true\n" + GEAR, "c.yaml: repeats = True: input should be a valid integer (line 1)"),
        (
            "repeats: 2\nrepeats: 3\n" + GEAR,
            "c.yaml: not valid YAML: duplicate key: key 'repeats' appears twice (first on line 1) (line 2",
        ),
        ("rig: {kind: robot}\n" + GEAR, "rig.kind must be 'simulated' (the default) or 'real'"),
        ("rig: {seed: -4}\n" + GEAR, "c.yaml: rig.seed = -4: must be within 0..4.29497e+09 (line 1)"),
    ],
)
def test_bad_campaigns(tmp_path, text, says):
    with pytest.raises(ConfigError) as err:
        Campaign.load(_campaign(tmp_path, text))
    assert says in str(err.value)


def test_a_huge_grid_is_refused_before_it_is_built(tmp_path):
    path = _campaign(
        tmp_path,
        GEAR + "    poses: {face: {y_mm: [-20, 20], z_mm: [10, 40], y_step_mm: 0.001, z_step_mm: 0.001}}\n",
    )
    t0 = time.monotonic()
    with pytest.raises(
        ConfigError,
        match=r"c.yaml: the grid expands to [\d,]{14,} grip configurations, more than the 1,000,000",
    ):
        Campaign.load(path)
    assert time.monotonic() - t0 < 5  # nothing was built (it would take gigabytes)


GRID_388K = GEAR + "    poses: {face: {y_mm: [-20, 20], z_mm: [10, 40], y_step_mm: 0.4, z_step_mm: 0.5}}\n"
"""388,143 configurations: within the cap, but not when each is pulled along three directions."""


def test_a_plan_of_more_trials_than_the_cap_is_refused_naming_its_directions(tmp_path):
    path = _campaign(tmp_path, GRID_388K + "pull: {directions: [z, y, 45]}\n")
    with pytest.raises(ConfigError) as err:
        Campaign.load(path)
    assert (
        "c.yaml: the plan holds 1,164,429 trials (388,143 grip configurations, each pulled along 3 "
        "directions), more than the 1,000,000"
    ) in str(err.value)


def test_a_sample_of_a_large_grid_may_be_pulled_along_several_directions(tmp_path):
    """The cap counts the configurations the grid builds and the trials the plan holds: a sample
    of a grid within the cap, each configuration pulled along three directions, is a small plan."""
    path = _campaign(tmp_path, GRID_388K + "pull: {directions: [z, y, 45]}\nsample: {train: 100}\n")
    plan = Campaign.load(path).plan()
    assert len(plan) == 300
    assert [t.grip.pull for t in plan[:3]] == ["z", "y", "45"]
    assert len({replace(t.grip, pull="z") for t in plan}) == 100  # each configuration along every direction


def test_a_rig_without_kind_is_the_simulated_one(tmp_path):
    campaign = Campaign.load(_campaign(tmp_path, "rig: {seed: 2, image_size: [64, 48]}\n" + GEAR))
    assert campaign.rig.kind == "simulated" and campaign.rig.seed == 2


@pytest.mark.parametrize(
    "text, says",
    [
        ("model_args: {stem: -4}\n", "t.yaml: model 'snn': model_args {'stem': -4}"),
        ("model_args: {widths: 3}\n", "t.yaml: model 'snn': widths: Extra inputs are not permitted"),
        ("theta: 1\n", "t.yaml: theta = 1: input should be a valid boolean (line 1)"),
        ("input_size: 64by48\n", "t.yaml: input_size = '64by48'"),
    ],
)
def test_bad_train_configs(tmp_path, text, says):
    path = tmp_path / "t.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_config(TrainConfig, path).check_model(path.name)
    assert says in str(err.value)


@pytest.mark.parametrize(
    "text, says",
    [
        (
            "params: {no_such: {type: float, low: 0, high: 1}}\n",
            "s.yaml: params.no_such: not a TrainConfig field",
        ),
        (
            "params: {lr: {type: float, low: 0, high: 1, log: true}}\n",
            "s.yaml: params.lr.low = 0: a log range needs low > 0, got 0 (line 1)",
        ),
        (
            "params: {input_size: {type: categorical, choices: [64by48]}}\n",
            "s.yaml: params.input_size.choices[0] = '64by48': choice '64by48' is not WIDTHxHEIGHT",
        ),
        (
            "params: {lr: {type: float, low: 0.1, high: 1}}\nmin_epochs: 5\nmax_epochs: 2\n",
            "s.yaml: min_epochs = 5: min_epochs (5) must not exceed max_epochs (2) (line 2)",
        ),
        ("params: {}\n", "s.yaml: params: name at least one parameter to search (line 1)"),
        (
            "params: {lr: {type: float, low: 0.1, high: 1}}\nfixed: {lrr: 1}\n",
            "s.yaml: fixed.lrr = 1: not a TrainConfig field (did you mean 'lr'?) (line 2)",
        ),
        (
            "params: {input_size: {type: categorical, choices: [16x12]}}\n",
            "params.input_size: '16x12' (with fixed {}) gives a training config that breaks input_size.0",
        ),
        (
            "params: {lr: {type: float, low: 0.1, high: 1}}\nfixed: {batch_size: x}\n",
            "breaks batch_size: Input should be a valid integer",
        ),
        (
            "params: {lr: {type: float, low: 0.1, high: 1}}\nfixed: {epochs: 30}\n",
            "s.yaml: fixed.epochs = 30: the space's own 'max_epochs' sets it; set that instead (line 2)",
        ),
        # each error names the line its field is on, not the top of the file (issue 33)
        (
            "max_epochs: 4\nparams:\n  lr: {type: float, low: 0.1, high: 1}\n  batch_size:\n    type: "
            "categorical\n    choices: []\n",
            "s.yaml: params.batch_size.choices: a categorical parameter needs choices (line 6)",
        ),
        (
            "folds: 3\nparams:\n  lr: {type: float, low: 0.1, high: 1}\n\n  nosuch: "
            "{type: float, low: 0, high: 1}\n",
            "s.yaml: params.nosuch: not a TrainConfig field, model_args.<arg> or one of ['dense_width', "
            "'encoder_blocks', 'width'] (line 5)",
        ),
    ],
)
def test_bad_search_spaces(tmp_path, text, says):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_config(SearchSpace, path)
    assert says in str(err.value) and str(err.value).startswith("s.yaml: ")


def test_the_cli_prints_one_error_line(tmp_path, capsys):
    path = _campaign(tmp_path, GEAR + "    poses: {face: {z_step_mm: -1}}\n")
    assert main(["acquire", str(path), "--out", str(tmp_path / "ds")]) == 1
    err = capsys.readouterr().err
    assert [line for line in err.splitlines() if line.strip()] == [
        "error: c.yaml: parts[0].poses.face.z_step_mm = -1: must be > 0 (line 4)"
    ]
    assert not (tmp_path / "ds").exists()
