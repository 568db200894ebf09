"""A lever run (``TrainConfig.target: lever``): where a pull's resistance acts, learned and scored in mm."""

from __future__ import annotations

import json
import sqlite3

import pytest

from gripforce.cli import main
from gripforce.data import Dataset
from gripforce.data.cache import build_cache
from gripforce.errors import DatasetError, GripforceError
from gripforce.labels import LEVER_LABELS, TrialStatus, denormalize, pull_lever
from gripforce.runs import Run
from gripforce.training.config import TrainConfig
from gripforce.training.run import train_run
from tests.conftest import TINY_RUN, add_trial


def test_the_campaign_records_each_translation_pulls_true_lever_and_the_cache_learns_the_logs(learn_data):
    with Dataset.open(learn_data) as ds:
        rows = ds.trials(status=TrialStatus.OK)
        assert rows and all(r.outcome.true_lever_mm is not None for r in rows)
        cache = build_cache(ds, (32, 24), check_labels=False, target="lever")
        row = ds.trial(int(cache.ids[3]))
        log = ds.pull(row.id)
        read = pull_lever(log.t, log.f_z, log.m_x, row.outcome.t_slip_s)
    # the label is the log's lever on the lever rule's scale; the truth the contact's
    assert denormalize(cache.labels[3], LEVER_LABELS.f_min_n, LEVER_LABELS.f_max_norm_n) == pytest.approx(
        read, abs=1e-4
    )
    truth = denormalize(cache.true_labels[3], LEVER_LABELS.f_min_n, LEVER_LABELS.f_max_norm_n)
    assert truth == pytest.approx(row.outcome.true_lever_mm, abs=1e-4)
    assert abs(read - truth) < 1.5  # the UR5e's torque noise moves a lever by well under a millimetre
    assert len({float(v) for v in cache.true_labels}) > 5  # the levers differ from grip to grip


def test_a_lever_run_trains_and_is_scored_in_mm_beside_its_baselines_and_noise_floor(
    learn_data, tmp_path, capsys
):
    out = tmp_path / "lever"
    cv = train_run(learn_data, TrainConfig(**TINY_RUN, target="lever"), out)
    record = Run.open(out).record
    assert record.target == "lever" and record.unit == "mm"
    assert record.labels["f_min_n"] == LEVER_LABELS.f_min_n and cv.trials == 40
    assert main(["evaluate", "--run", str(out), "--data", str(learn_data)]) == 0
    said = capsys.readouterr().out
    assert "unseen parts (ensemble): 9 trials, A ± P = " in said and " mm, label noise floor ± " in said
    assert "RMSE" in said and "mm against the training mean" in said
    report = json.loads((out / "report" / "report.json").read_text())
    assert report["unit"] == "mm"
    unseen = report["splits"]["unseen"]
    assert unseen["label_noise_floor"]["precision_n"] > 0 and "constant" in unseen["baselines"]
    md = (out / "report" / "report.md").read_text()  # a lever has an interval and no safe value below it
    assert "Coverage of the interval (mean ± 2 sqrt(spread² + " in md and "below the safe" not in md
    from gripforce.evaluation.calibrate_part import part_pulls

    with pytest.raises(GripforceError, match="a lever run .*scales a capacity"):
        part_pulls(Run.open(out), learn_data)
    # its fast variant is checked and printed in mm, against a loss allowed in mm
    assert (
        main(["export", "--run", str(out), "--variant", "int8", "--data", str(learn_data), "--ignore-check"])
        == 0
    )
    said = capsys.readouterr().out
    assert "unseen RMSE mm" in said and "unseen RMSE N" not in said and "one prediction from two" in said
    check = Run.open(out).read_variants()["int8"]
    assert check["unit"] == "mm" and check["max_rmse_loss_n"] == 0.06


def test_a_lever_of_a_twist_and_a_dataset_whose_logs_hold_no_torque_are_refused(small_dataset, tmp_path):
    with pytest.raises(ValueError, match="target lever: a twist has no lever"):
        TrainConfig(pull="twist", target="lever")
    with pytest.raises(DatasetError, match="none of its 12 labelled pulls logs the wrist's torque"):
        train_run(
            small_dataset, TrainConfig(**{**TINY_RUN, "max_trials": None}, target="lever"), tmp_path / "r"
        )


def test_an_index_from_before_the_true_lever_reads_it_as_unknown_and_takes_trials_without_it(small_dataset):
    with sqlite3.connect(small_dataset / "index.sqlite") as conn:
        conn.execute("UPDATE trials SET true_lever_mm = 1.5")
    with Dataset.open(small_dataset) as ds:
        assert {r.outcome.true_lever_mm for r in ds.trials()} == {1.5}
        before = ds.fingerprint()
    with sqlite3.connect(small_dataset / "index.sqlite") as conn:
        conn.execute("ALTER TABLE trials DROP COLUMN true_lever_mm")
    with Dataset.open(small_dataset, writable=True) as ds:
        assert ds.fingerprint() == before  # a truth, like the slip force's, is no part of the data's hash
        assert {r.outcome.true_lever_mm for r in ds.trials()} == {None}
        add_trial(ds, 30)
        assert ds.trial(13).outcome.true_lever_mm is None and ds.schema_version == 3
