import sqlite3

import numpy as np
import pytest

from gripforce.data import Dataset, DatasetMeta, GripConfig, PullLog, TrialOutcome
from gripforce.errors import DatasetError, DuplicateTrialError, SchemaVersionError, TrialDataError
from gripforce.labels import TrialStatus
from tests.conftest import SMALL, add_trial, rgb, step_pull


def test_create_append_list_filter(tmp_path):
    with Dataset.create(tmp_path / "ds", DatasetMeta(**SMALL)) as ds:
        row = add_trial(ds, 0, part="gear", f_slip=12.0)
        add_trial(ds, 1, part="ball_bearing", f_slip=30.0, splits=("train", "fold-0"))
        assert row.id == 1 and row.status is TrialStatus.OK and row.splits == ("train",)
        assert set(row.files) == {"left.png", "right.png", "pull.npz"}
    with Dataset.open(tmp_path / "ds") as ds:
        assert len(ds) == 2
        assert [r.part for r in ds.trials(part="ball_bearing")] == ["ball_bearing"]
        assert [r.id for r in ds.trials(split="fold-0")] == [2]
        assert ds.trials(status="failed") == []
        left, right = ds.images(1)
        assert np.array_equal(left, rgb(0)) and np.array_equal(right, rgb(1))
        log = ds.pull(2)
        assert np.array_equal(log.f_z, step_pull(30.0).f_z) and log.rate_hz == 100.0
        assert ds.splits() == {"fold-0": 1, "train": 2}


def test_create_refuses_existing_dataset(tmp_path, small_dataset):
    with pytest.raises(DatasetError, match="already exists"):
        Dataset.create(small_dataset)
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "x.txt").write_text("x")
    with pytest.raises(DatasetError, match="not empty"):
        Dataset.create(tmp_path / "junk")


def test_schema_version_is_checked(small_dataset):
    conn = sqlite3.connect(small_dataset / "index.sqlite")
    conn.execute("UPDATE meta SET value = '7' WHERE key = 'schema_version'")
    conn.commit()
    conn.close()
    with pytest.raises(SchemaVersionError, match="schema version 7; gripforce .* reads versions 1, 2"):
        Dataset.open(small_dataset)


def as_version_1(root):
    """The dataset at ``root`` in schema version 1's layout: no ``pull`` column (z pulls only)."""
    conn = sqlite3.connect(root / "index.sqlite")
    conn.execute("ALTER TABLE trials DROP COLUMN pull")
    conn.execute("UPDATE meta SET value = '1' WHERE key = 'schema_version'")
    conn.commit()
    conn.close()
    return root


def test_a_version_1_dataset_reads_as_z_pulls_keeps_its_fingerprint_and_refuses_other_directions(
    small_dataset,
):
    import hashlib

    root = as_version_1(small_dataset)
    with sqlite3.connect(root / "index.sqlite") as conn:  # the fingerprint as version 1 computed it
        h = hashlib.sha256(b"schema 1\n")
        for r in conn.execute(
            "SELECT config_key, status, label, left_sha256, right_sha256, pull_sha256 FROM trials ORDER BY "
            "config_key"
        ):
            h.update(("|".join("" if v is None else str(v) for v in r) + "\n").encode())
    with Dataset.open(root, writable=True) as ds:
        assert ds.schema_version == 1 and ds.fingerprint() == h.hexdigest()
        assert {r.grip.pull for r in ds.trials()} == {"z"} and len(ds.trials(pull="z")) == 12
        assert ds.trials(pull="y") == [] and ds.summary()["by_pull"] == {"z": 12}
        add_trial(ds, 20)  # more z pulls: yes
        grip = GripConfig("gear", "face", 0.0, 0.0, 0.0, 20.0, pull="y")
        log = step_pull(10.0)
        with pytest.raises(TrialDataError, match="a pull along y: .* schema version 1 dataset, which holds"):
            ds.append(grip, TrialOutcome(TrialStatus.FAILED, fault="x"), None, None, log)
        assert len(ds) == 13


def test_pull_directions_are_recorded_and_keyed(tmp_path, capsys):
    with Dataset.create(tmp_path / "ds", DatasetMeta(**SMALL)) as ds:
        assert ds.schema_version == 3
        row = add_trial(ds, 0)
        w, h = SMALL["image_width"], SMALL["image_height"]
        for pull in ("y", "30", "-30.0"):
            grip = GripConfig("gear", "face", 0.0, 0.0, 0.0, 20.0, pull=pull)
            out = TrialOutcome(TrialStatus.OK, 12.0, 1.0, 0.2, seed=0)
            ds.append(grip, out, rgb(0, w, h), rgb(1, w, h), step_pull(12.0))
        assert row.grip.key == "gear/face/y+0.000/z+0.000/th+0.000/F20.000/r0"  # as before directions
        with pytest.raises(DuplicateTrialError):  # -30.0 and -30 are one direction
            ds.append(
                GripConfig("gear", "face", 0, 0, 0, 20.0, pull="-30"),
                out,
                rgb(0, w, h),
                rgb(1, w, h),
                step_pull(9.0),
            )
    with Dataset.open(tmp_path / "ds") as ds:
        assert [r.grip.pull for r in ds.trials()] == ["z", "y", "30", "-30"]
        assert ds.trials(pull="y")[0].grip.key.endswith("/r0/pull+0.000")
        assert ds.summary()["by_pull"] == {"-30": 1, "30": 1, "y": 1, "z": 1}
    from gripforce.cli import main

    assert main(["data", "info", str(tmp_path / "ds")]) == 0
    assert "pulls: 1 along -30, 1 along 30, 1 along y, 1 along z" in capsys.readouterr().out
    with pytest.raises(
        DatasetError, match="pull = 'sideways': pull direction 'sideways': must be z, y, twist or an angle"
    ):
        GripConfig("gear", "face", 0, 0, 0, 20.0, pull="sideways")


def test_not_a_dataset(tmp_path):
    with pytest.raises(DatasetError, match="not a gripforce dataset"):
        Dataset.open(tmp_path)
    (tmp_path / "index.sqlite").write_bytes(b"garbage" * 100)
    with pytest.raises(DatasetError, match="not a gripforce dataset index"):
        Dataset.open(tmp_path)


def test_duplicate_configuration_refused(small_dataset):
    with Dataset.open(small_dataset, writable=True) as ds:
        with pytest.raises(DuplicateTrialError, match="already recorded"):
            add_trial(ds, 3)
        assert len(ds) == 12


def test_wrong_image_size_and_dtype(small_dataset):
    with Dataset.open(small_dataset, writable=True) as ds:
        grip = GripConfig("gear", "face", 99.0, 0.0, 0.0, 20.0)
        log = step_pull(10.0)
        ok = TrialOutcome(TrialStatus.OK, 10.0, 1.0, 10 / 35)
        with pytest.raises(TrialDataError, match=r"left.png: image is 64x24 px: must be 32x24 px"):
            ds.append(grip, ok, rgb(0, 64, 24), rgb(1), log)
        with pytest.raises(TrialDataError, match=r"right.png: dtype float64: must be uint8"):
            ds.append(grip, ok, rgb(0), rgb(1).astype(float), log)
        with pytest.raises(TrialDataError, match="needs both images and the pull log"):
            ds.append(grip, ok, rgb(0), rgb(1), None)
        assert len(ds) == 12 and not list((small_dataset / "trials").glob(".tmp-*"))


def test_failed_trial_without_files(small_dataset):
    with Dataset.open(small_dataset, writable=True) as ds:
        grip = GripConfig("gear", "face", 50.0, 0.0, 0.0, 20.0)
        row = ds.append(
            grip, TrialOutcome(TrialStatus.FAILED, fault="arm: protective stop"), None, None, None
        )
        assert row.files == {} and row.outcome.fault == "arm: protective stop"
    with pytest.raises(DatasetError, match="only ok trials carry a label"):
        TrialOutcome(TrialStatus.FAILED, label=0.3)
    with pytest.raises(DatasetError, match="requires status failed"):
        TrialOutcome(TrialStatus.OK, label=0.3, fault="x")


def test_missing_and_corrupt_images_name_trial_and_file(small_dataset):
    folder = small_dataset / "trials" / "000004"
    (folder / "right.png").unlink()
    data = (small_dataset / "trials" / "000005" / "left.png").read_bytes()
    (small_dataset / "trials" / "000005" / "left.png").write_bytes(data[: len(data) // 2])
    (small_dataset / "trials" / "000006" / "left.png").write_bytes(b"JFIF not a png")
    (small_dataset / "trials" / "000007" / "pull.npz").write_bytes(b"nonsense")
    with Dataset.open(small_dataset) as ds:
        with pytest.raises(TrialDataError, match=r"trial 4: right.png: no such file in .*000004"):
            ds.images(4)
        with pytest.raises(TrialDataError, match=r"trial 5: left.png: corrupt PNG"):
            ds.images(5)
        with pytest.raises(TrialDataError, match=r"trial 6: left.png: not a PNG file"):
            ds.images(6)
        with pytest.raises(TrialDataError, match=r"trial 7: pull.npz: not a readable force log"):
            ds.pull(7)
        problems = ds.verify()
    assert [p.split(" (")[0] for p in problems] == [
        "trial 4: right.png: file is missing",
        "trial 5: left.png: content differs from the recorded checksum",
        "trial 6: left.png: content differs from the recorded checksum",
        "trial 7: pull.npz: content differs from the recorded checksum",
    ]


def test_one_writer_at_a_time(small_dataset):
    with Dataset.open(small_dataset, writable=True):
        with pytest.raises(DatasetError, match=r"open for writing by pid \d+"):
            Dataset.open(small_dataset, writable=True)
        with Dataset.open(small_dataset) as reader:  # readers are welcome
            assert len(reader) == 12
    with Dataset.open(small_dataset) as ro, pytest.raises(DatasetError, match="read-only"):
        add_trial(ro, 100)
    Dataset.open(small_dataset, writable=True).close()  # the lock was released


def test_splits(small_dataset):
    with Dataset.open(small_dataset, writable=True) as ds:
        assert ds.splits() == {"train": 8, "validation": 4}
        with pytest.raises(DatasetError, match="already exists"):
            ds.set_split("train", [1])
        assert ds.set_split("fold-0", [1, 4, 4, 7]) == 3
        assert ds.split_ids("fold-0") == [1, 4, 7]
        with pytest.raises(DatasetError, match=r"unknown trial ids \[99\]"):
            ds.set_split("bad", [99])
        with pytest.raises(DatasetError, match="no split named 'nope'"):
            ds.split_ids("nope")


def test_fingerprint_follows_content(small_dataset, tmp_path):
    with Dataset.open(small_dataset) as ds:
        before = ds.fingerprint()
    with Dataset.open(small_dataset, writable=True) as ds:
        assert ds.fingerprint() == before
        add_trial(ds, 40)
        assert ds.fingerprint() != before


def test_pull_log_validation():
    with pytest.raises(DatasetError, match="equal length, got t=3, f_des=2"):
        PullLog(np.zeros(3), np.zeros(2), np.zeros(3), np.zeros(3))
    with pytest.raises(DatasetError, match="equal length, got t=3, f_des=3, f_z=3, z=3, m_x=2"):
        PullLog(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), m_x=np.zeros(2))


def test_the_wrist_s_torque_is_kept_where_logged_and_none_where_not(tmp_path):
    t = np.arange(5) * 0.002
    with_torque = PullLog(t, t, t, t, rate_hz=500.0, m_x=t * 0.01)
    path = tmp_path / "pull.npz"
    path.write_bytes(with_torque.to_bytes())
    back = PullLog.read(path, "trial 1")
    assert np.array_equal(back.m_x, t * 0.01) and back.rate_hz == 500.0
    path.write_bytes(PullLog(t, t, t, t).to_bytes())  # a twist's, or one logged before the torque was
    assert PullLog.read(path, "trial 1").m_x is None


def test_summary(small_dataset):
    with Dataset.open(small_dataset) as ds:
        info = ds.summary()
        oks = [r.outcome.f_max_n for r in ds.trials(status="ok")]
    assert info["trials"] == 12
    assert info["by_part"]["gear"] == {"ok": 4, "no-slip-before-cap": 0, "failed": 0}
    assert info["by_split"] == {"train": 8, "validation": 4}
    assert info["label_range_n"]["min"] == pytest.approx(min(oks))
    assert info["label_range_n"]["max"] == pytest.approx(max(oks))
    assert len(info["fingerprint"]) == 64
