"""`gripforce label` on a dataset labelled by the old rule: the dz-stopped slips it censored
become labels, the dead sensor's 'ok' becomes failed, and every old label stays in history."""

import sqlite3

import numpy as np

from gripforce.data import Dataset, DatasetMeta, GripConfig, PullLog, TrialOutcome
from gripforce.data.relabel import label_problems, relabel
from gripforce.labels import LabelParams, TrialStatus
from tests.conftest import SMALL, rgb
from tests.test_labels import _dz_stopped_pull


def _old_dataset(root, with_dz: bool = True) -> None:
    campaign = {"name": "old", "config": {"limits": {"dz_mm": 2.0}}} if with_dz else {"name": "old"}
    t, f_des, f_z = _dz_stopped_pull(last_sample_back_in_band=True)
    z = np.where(t >= 3.8, 0.4 + (t - 3.8) * 40.0, 0.2)  # ends at 2.8 mm, past dz = 2 mm
    dead_t = np.arange(0.0, 3.0, 0.002)
    dead_des = 2.0 + np.floor(dead_t / 0.2 + 1e-9)
    old_rule = [  # what the old rule stored
        (
            PullLog(t, f_des, f_z, z, rate_hz=500.0),
            TrialOutcome(TrialStatus.CENSORED, float(f_z[-1]), float(t[-1]), None, "tracked"),
        ),
        (
            PullLog(dead_t, dead_des, np.zeros_like(dead_t), np.linspace(0, 2.1, dead_t.size), rate_hz=500.0),
            TrialOutcome(TrialStatus.OK, 0.0, 0.0, 0.0),
        ),
    ]
    with Dataset.create(
        root, DatasetMeta(name="old", **SMALL, labels=LabelParams(), campaign=campaign)
    ) as ds:
        for i, (log, outcome) in enumerate(old_rule):
            ds.append(
                GripConfig("gear", "face", float(i), 0.0, 0.0, 40.0), outcome, rgb(2 * i), rgb(2 * i + 1), log
            )


def test_relabel_applies_the_dz_rule_and_keeps_history(tmp_path):
    root = tmp_path / "ds"
    _old_dataset(root)
    with Dataset.open(root) as ds:
        assert len(label_problems(ds)) == 2  # data verify sees both stale labels
    with Dataset.open(root, writable=True) as ds:
        report = relabel(ds, LabelParams())
        rows = {r.grip.y_mm: r.outcome for r in ds.trials()}
        assert report.dz_mm == 2.0 and report.changed == 2
        assert report.transitions == {"no-slip-before-cap -> ok": 1, "ok -> failed": 1}
        assert rows[0.0].status is TrialStatus.OK and rows[0.0].t_slip_s == 3.798
        assert rows[1.0].status is TrialStatus.FAILED and "force signal dead" in rows[1.0].reason
        assert label_problems(ds) == []
    old = (
        sqlite3.connect(root / "index.sqlite")
        .execute("SELECT status FROM label_history ORDER BY trial_id")
        .fetchall()
    )
    assert old == [("no-slip-before-cap",), ("ok",)]


def test_without_a_recorded_dz_no_pull_counts_as_stopped_there(tmp_path):
    root = tmp_path / "ds"
    _old_dataset(root, with_dz=False)
    with Dataset.open(root, writable=True) as ds:
        report = relabel(ds, LabelParams())
        assert report.dz_mm is None and report.transitions == {"ok -> failed": 1}
