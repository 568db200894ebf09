"""The bad inputs of issue 33, each refused (or accepted, as documented) with one line that
names the input, the place and the rule."""

from __future__ import annotations

import re
import shutil
import sqlite3

import numpy as np
import pytest
import trimesh

from gripforce.cli import main
from gripforce.config import load_config
from gripforce.errors import ConfigError, DatasetError, GripforceError
from gripforce.experiment.campaign import Campaign
from gripforce.training.config import TrainConfig


def _error_lines(capsys) -> list[str]:
    return [line for line in capsys.readouterr().err.splitlines() if line.strip()]


# -- a garbage mesh is refused when the campaign loads, not at every trial

PART = "name: junk\nshape:\n  kind: mesh\n  path: junk.stl\nfaces:\n  face: {y_mm: [-5, 5], z_mm: [-5, 5]}\n"
CAMPAIGN = "name: junk\nparts: [{name: junk}]\nrig: {kind: simulated, part_files: [junk.yaml]}\n"


def test_a_garbage_mesh_is_refused_at_load_naming_the_part_file_field_and_line(tmp_path, capsys):
    (tmp_path / "junk.stl").write_bytes(np.random.default_rng(0).bytes(5000))
    (tmp_path / "junk.yaml").write_text(PART)
    (tmp_path / "c.yaml").write_text(CAMPAIGN)
    with pytest.raises(
        ConfigError, match=r"^junk.yaml: shape.path = .*junk.stl: no triangles in the mesh .*\(line 4\)$"
    ):
        Campaign.load(tmp_path / "c.yaml")
    assert main(["acquire", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "ds")]) == 1
    (line,) = _error_lines(capsys)
    assert line.startswith("error: junk.yaml: shape.path") and "charset_normalizer" not in line
    assert not (tmp_path / "ds").exists()  # nothing recorded


def test_a_flat_mesh_and_a_folder_named_as_the_mesh_are_refused(tmp_path):
    (tmp_path / "junk.yaml").write_text(PART)
    (tmp_path / "c.yaml").write_text(CAMPAIGN)
    (tmp_path / "junk.stl").mkdir()
    with pytest.raises(ConfigError, match=r"junk.stl: mesh file: is a folder, not a file \(line 4\)"):
        Campaign.load(tmp_path / "c.yaml")
    (tmp_path / "junk.stl").rmdir()
    flat = trimesh.Trimesh(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0]], faces=[[0, 1, 2]])
    flat.export(tmp_path / "junk.stl")
    with pytest.raises(ConfigError, match=r"the mesh is flat"):
        Campaign.load(tmp_path / "c.yaml")


def test_an_ascii_stl_reads_with_the_installed_dependencies(tmp_path):
    """trimesh decodes a text mesh with charset_normalizer: the install must carry it."""
    box = trimesh.creation.box(extents=(8.0, 20.0, 20.0))
    (tmp_path / "junk.stl").write_text(trimesh.exchange.stl.export_stl_ascii(box))
    (tmp_path / "junk.yaml").write_text(PART)
    (tmp_path / "c.yaml").write_text(CAMPAIGN)
    parts = Campaign.load(tmp_path / "c.yaml").simulated_parts()
    assert np.isfinite(parts["junk"].depth("face", "left", np.zeros(1), np.zeros(1))).all()


# -- an empty file, a folder given as a file


def test_an_empty_campaign_file_is_refused_and_runs_nothing(tmp_path, capsys):
    (tmp_path / "empty.yaml").write_text("# nothing here yet\n")
    assert main(["acquire", str(tmp_path / "empty.yaml"), "--out", str(tmp_path / "ds")]) == 1
    assert _error_lines(capsys) == [
        "error: empty.yaml: the file is empty (no fields set): a config file sets at least one field"
    ]
    assert not (tmp_path / "ds").exists()


def test_a_folder_given_as_a_campaign_or_an_image_is_named_a_folder(tmp_path, capsys, tiny_run, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "camp").mkdir()
    assert main(["acquire", "camp", "--out", "ds"]) == 1
    (line,) = _error_lines(capsys)
    assert line.startswith("error: campaign 'camp': is a folder, not a campaign file")
    (tmp_path / "img" / "adir").mkdir(parents=True)
    assert main(["predict", "--run", str(tiny_run), "img/adir", "img/adir"]) == 1
    (line,) = _error_lines(capsys)
    assert line == "error: left: adir: is a folder, not a file in img"
    with pytest.raises(ConfigError, match="camp: config file: is a folder, not a file"):
        load_config(TrainConfig, tmp_path / "camp")


# -- messages that point the right way


@pytest.mark.parametrize(
    "written, value",
    [
        ("1.0e300", 1e300),
        ("1e300", 1e300),
        ("1.0e+300", 1e300),
        ("1E3", 1000.0),
        ("6e1", 60.0),
        ("+6.5e1", 65.0),
    ],
)
def test_numbers_with_an_exponent_are_numbers_however_written(tmp_path, written, value):
    """PyYAML (YAML 1.1) reads 1.0e300 as a string; gripforce reads it as YAML 1.2 does, so a
    value out of range is refused for its range, not for being text."""
    path = tmp_path / "c.yaml"
    path.write_text(f"name: x\nparts: [{{name: gear}}]\nlimits: {{max_duration_s: {written}}}\n")
    if value > 3600:
        with pytest.raises(
            ConfigError,
            match=rf"^c.yaml: limits.max_duration_s = {re.escape(format(value, 'g'))}: "
            r"must be within 1..3600 \(line 3\)$",
        ):
            Campaign.load(path)
    else:
        assert Campaign.load(path).limits.max_duration_s == value


def test_words_and_integers_stay_what_they_were(tmp_path):
    from gripforce.config import parse_yaml_value

    assert parse_yaml_value("12") == 12 and isinstance(parse_yaml_value("12"), int)
    assert (
        parse_yaml_value("e300") == "e300"
        and parse_yaml_value("1e") == "1e"
        and parse_yaml_value("0.5") == 0.5
    )


def test_a_flag_overrides_the_config_files_value_before_it_is_checked(tmp_path, capsys, learn_data):
    """docs/training.md: flags override the file; a bad value in the file that a flag replaces is
    no error, and a bad flag is named as the command line's, without a line of the file."""
    path = tmp_path / "bad.yaml"
    path.write_text("folds: 2\nepochs: 0\n")
    with pytest.raises(ConfigError, match=r"^bad.yaml: epochs = 0: must be within 1..1000 \(line 2\)$"):
        load_config(TrainConfig, path)
    cfg = load_config(TrainConfig, path, overrides={"epochs": 1})
    assert (cfg.epochs, cfg.folds) == (1, 2)
    with pytest.raises(ConfigError, match=r"^gripforce train: epochs = -1: must be within 1..1000$"):
        load_config(TrainConfig, path, overrides={"epochs": -1}, overrides_source="gripforce train")
    train = [
        "train",
        "--data",
        str(tmp_path / "nowhere"),
        "--out",
        str(tmp_path / "r"),
        "--config",
        str(path),
    ]
    assert main(train) == 1
    assert _error_lines(capsys) == ["error: bad.yaml: epochs = 0: must be within 1..1000 (line 2)"]
    assert main([*train, "--epochs", "1"]) == 1
    (line,) = _error_lines(capsys)  # got past the config: the dataset is what is missing now
    assert "nowhere: not a gripforce dataset" in line


# -- a label changed in the index is refused by train and evaluate


def _tamper(root, trial_id: int) -> None:
    with sqlite3.connect(root / "index.sqlite") as conn:
        conn.execute("UPDATE trials SET label = label / 2, f_max_n = f_max_n / 2 WHERE id = ?", (trial_id,))


def test_train_refuses_a_dataset_whose_label_disagrees_with_its_log(small_dataset, tmp_path, capsys):
    _tamper(small_dataset, 4)
    args = [
        "train",
        "--data",
        str(small_dataset),
        "--out",
        str(tmp_path / "run"),
        "--folds",
        "2",
        "--epochs",
        "1",
        "--input-size",
        "32x24",
        "--model",
        "snn_narrow",
    ]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "the labels of 1 trials" in err and "trial 4: pull.npz: the index says ok, label" in err
    assert "--skip-label-check" in err and not (tmp_path / "run").exists()


def test_evaluate_refuses_a_changed_label_and_scores_it_only_when_told(learn_data, tiny_run, tmp_path):
    from gripforce.data.store import Dataset
    from gripforce.evaluation.evaluate import evaluate_run

    data = tmp_path / "ds"
    shutil.copytree(learn_data, data)
    with Dataset.open(data) as ds:
        victim = ds.split_ids("validation")[0]
    before = evaluate_run(tiny_run, data)
    _tamper(data, victim)
    with pytest.raises(DatasetError, match=rf"trial {victim}: pull.npz: the index says ok, label"):
        evaluate_run(tiny_run, data)
    after = evaluate_run(tiny_run, data, check_labels=False)  # told to skip: scored as the index says

    def unseen_labels(ev):
        (split,) = [s for s in ev.splits if s.fold is None and s.spread is not None]
        return dict(zip(split.ids, split.labels.tolist()))

    was, now = unseen_labels(before), unseen_labels(after)
    assert now[victim] == pytest.approx(was[victim] / 2) and {
        k: v for k, v in now.items() if k != victim
    } == {k: v for k, v in was.items() if k != victim}


def test_the_label_check_is_remembered_and_redone_when_a_label_changes(small_dataset, monkeypatch):
    from gripforce.data import relabel
    from gripforce.data.store import Dataset

    calls = []
    real = relabel.label_pull
    monkeypatch.setattr(relabel, "label_pull", lambda *a, **k: calls.append(1) or real(*a, **k))
    with Dataset.open(small_dataset) as ds:
        relabel.check_labels(ds)
        first = len(calls)
        relabel.check_labels(ds)
    assert first == 12 and len(calls) == first  # all labelled once, then remembered
    _tamper(small_dataset, 2)
    with Dataset.open(small_dataset) as ds, pytest.raises(DatasetError, match="trial 2: pull.npz"):
        relabel.check_labels(ds)
    assert len(calls) == first + 1  # only the changed trial was read again


def test_a_checkpoint_whose_weights_are_another_models_is_refused_naming_the_file(tmp_path):
    import torch

    from gripforce.data.preprocess import PreprocessSpec
    from gripforce.labels import LabelParams
    from gripforce.models import create_model
    from gripforce.runs.checkpoint import checkpoint_info, load_checkpoint, save_checkpoint

    args = {"input_size": [32, 24], "theta": False}
    net = create_model("snn_narrow", **args)
    info = checkpoint_info(
        "snn_narrow", args, PreprocessSpec(input_size=(32, 24)), False, LabelParams(), "0" * 64, {}, 0, {}
    )
    path = tmp_path / "model.pt"
    save_checkpoint(path, net, info)
    assert load_checkpoint(path)[1]["arch"] == "snn_narrow"
    blob = torch.load(path, weights_only=True)
    blob["info"]["arch_args"] = {**args, "dense": [64, 32]}  # the weights are of another dense stack
    torch.save(blob, path)
    with pytest.raises(
        GripforceError, match=r"model\.pt: its weights do not fit this release's 'snn_narrow'"
    ):
        load_checkpoint(path)
