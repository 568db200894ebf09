"""Nothing read is trusted: checksums before training, labels against their logs, a create killed early."""

import sqlite3

import pytest

from gripforce.data.cache import build_cache
from gripforce.data.relabel import label_problems
from gripforce.data.store import Dataset
from gripforce.errors import TrialDataError
from tests.conftest import SMALL


def test_the_cache_checks_every_file_even_when_it_exists(small_dataset):
    with Dataset.open(small_dataset) as ds:
        build_cache(ds, (32, 24))
    left = small_dataset / "trials" / "000003" / "left.png"
    right = small_dataset / "trials" / "000003" / "right.png"
    swapped = left.read_bytes()
    left.write_bytes(right.read_bytes())  # a swapped pair: each file a valid PNG
    right.write_bytes(swapped)
    with (
        Dataset.open(small_dataset) as ds,
        pytest.raises(
            TrialDataError,
            match=r"2 stored files do not match the index:\n  trial 3: left.png: content "
            r"differs.*\n  trial 3: right.png",
        ),
    ):
        build_cache(ds, (32, 24))


def test_a_rerun_reads_no_file_again(small_dataset, monkeypatch):
    import gripforce.data.store as store

    reads = []
    real = store._sha256_file
    monkeypatch.setattr(store, "_sha256_file", lambda p: reads.append(p) or real(p))
    with Dataset.open(small_dataset) as ds:
        ds.check_files()
        first = len(reads)
        ds.check_files()
    assert first == 12 * 3 and len(reads) == first  # remembered by size and mtime
    path = small_dataset / "trials" / "000001" / "pull.npz"
    path.write_bytes(path.read_bytes())  # same content, new mtime: read once more, still fine
    with Dataset.open(small_dataset) as ds:
        ds.check_files()
    assert len(reads) == first + 1


def test_verify_finds_a_label_changed_in_the_index(small_dataset, capsys):
    from gripforce.cli import main

    with sqlite3.connect(small_dataset / "index.sqlite") as conn:
        conn.execute("UPDATE trials SET label = label + 0.1 WHERE id = 5")
    with Dataset.open(small_dataset) as ds:
        (line,) = label_problems(ds)
    assert (
        line.startswith("trial 5: pull.npz: the index says ok, label ")
        and "the label rule (epsilon 3 N) give ok" in line
    )
    assert main(["data", "verify", str(small_dataset)]) == 1
    assert "trial 5: pull.npz: the index says" in capsys.readouterr().err


@pytest.mark.parametrize(
    "left",
    [
        [".writer.lock", "trials/"],
        [".writer.lock", "trials/", ".index.sqlite.creating", ".index.sqlite.creating-wal"],
    ],
)
def test_a_dataset_killed_at_creation_can_be_created_again(tmp_path, left):
    from gripforce.data.schema import DatasetMeta

    root = tmp_path / "ds"
    root.mkdir()
    for name in left:
        (root / name.rstrip("/")).mkdir() if name.endswith("/") else (root / name).write_bytes(b"half")
    with Dataset.create(root, DatasetMeta(name="again", **SMALL)) as ds:
        assert len(ds) == 0
    (root / "trials" / "000001").mkdir()  # but never over a folder that holds trials
    (root / "index.sqlite").unlink()
    with pytest.raises(Exception, match="folder is not empty"):
        Dataset.create(root, DatasetMeta(name="again", **SMALL))
