"""A pull's frame stream on disk: exact in PNG, within a marker's twentieth of a pixel in JPEG,
checked on the way in and out, refused by a dataset of an older layout."""

from __future__ import annotations

import io
import sqlite3

import numpy as np
import pytest

from gripforce.data import Dataset, DatasetMeta, GripConfig, TrialOutcome
from gripforce.data.streams import FrameStream
from gripforce.errors import TrialDataError
from gripforce.labels import label_pull
from gripforce.monitor.markers import find_markers
from tests.conftest import SMALL, rgb, step_pull
from tests.monitor import synthetic


def _stream(n: int = 4, codec: str = "png", w: int = 32, h: int = 24) -> FrameStream:
    return FrameStream(
        np.arange(n) * 0.04,
        [rgb(k, w, h) for k in range(n)],
        [rgb(10 + k, w, h) for k in range(n)],
        25.0,
        codec,
    )


def test_a_png_stream_round_trips_exactly(tmp_path):
    s = _stream()
    (tmp_path / "stream.npz").write_bytes(s.to_bytes())
    back = FrameStream.read(tmp_path / "stream.npz", "trial 1", (32, 24))
    assert len(back) == 4 and back.rate_hz == 25.0 and back.codec == "png"
    assert np.array_equal(back.t, s.t)
    assert all(np.array_equal(a, b) for a, b in zip(back.left + back.right, s.left + s.right, strict=True))


def test_a_jpeg_stream_keeps_the_markers_where_they_were(tmp_path):
    rest = synthetic.lattice() + np.array([0.3, -0.2])  # sub-pixel positions
    frame = synthetic.render(rest, synthetic.press(150, 120))
    s = FrameStream(np.array([0.0]), [frame], [frame], 25.0, "jpeg")
    (tmp_path / "stream.npz").write_bytes(s.to_bytes())
    back = FrameStream.read(tmp_path / "stream.npz", "trial 1")
    grey = lambda im: im.astype(np.float32).mean(axis=2)  # noqa: E731
    a, b = find_markers(grey(frame)), find_markers(grey(back.left[0]))
    assert len(a) == len(b) == len(rest)
    assert np.abs(np.sort(a, axis=0) - np.sort(b, axis=0)).max() < 0.05
    assert len(s.to_bytes()) < 0.25 * len(FrameStream(s.t, s.left, s.right, 25.0, "png").to_bytes())


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (
            lambda: FrameStream(np.array([0.0, 0.0]), [rgb(0)] * 2, [rgb(1)] * 2, 25.0),
            "finite and increasing",
        ),
        (lambda: FrameStream(np.array([0.0, 0.1]), [rgb(0)] * 2, [rgb(1)], 25.0), "must be equal in number"),
        (
            lambda: FrameStream(np.array([0.0, 0.1]), [rgb(0), rgb(0, 16, 12)], [rgb(1)] * 2, 25.0),
            "left frame 1: image is 16x12 px: must be 32x24",
        ),
        (lambda: FrameStream(np.array([0.0]), [rgb(0)], [rgb(1)], 0.0), "rate_hz = 0.0"),
    ],
)
def test_a_malformed_stream_is_refused_naming_the_rule(build, match):
    with pytest.raises(TrialDataError, match=match):
        build()


def test_a_corrupt_stream_file_names_the_trial_and_the_file(tmp_path):
    path = tmp_path / "stream.npz"
    path.write_bytes(b"PK\x03\x04 not a zip")
    with pytest.raises(TrialDataError, match=r"trial 7: stream.npz: not a readable frame stream"):
        FrameStream.read(path, "trial 7")
    with np.load(io.BytesIO(_stream(codec="jpeg").to_bytes())) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["left"] = arrays["left"].copy()
    arrays["left"][:3] = 0  # the first JPEG's start marker gone, the zip itself whole
    np.savez(path, **arrays)
    with pytest.raises(TrialDataError, match=r"trial 7: stream.npz: left: frame 0 cannot be decoded"):
        FrameStream.read(path, "trial 7")


def _trial(ds: Dataset, i: int, stream: FrameStream | None):
    grip = GripConfig("gear", "face", float(i), 0.0, 0.0, 20.0)
    log = step_pull(12.0)
    lab = label_pull(log.t, log.f_des, log.f_z, ds.meta.labels)
    out = TrialOutcome(lab.status, lab.f_max_n, lab.t_slip_s, lab.label, seed=i)
    return ds.append(grip, out, rgb(0), rgb(1), log, stream=stream)


def test_a_dataset_keeps_a_trials_stream_checks_it_and_hashes_it(tmp_path):
    meta = DatasetMeta(**SMALL, stream_rate_hz=25.0, stream_size=(32, 24))
    with Dataset.create(tmp_path / "ds", meta) as ds:
        row = _trial(ds, 0, _stream())
        _trial(ds, 1, None)
        assert "stream.npz" in row.files
        before = ds.fingerprint()
    with Dataset.open(tmp_path / "ds") as ds:
        back = ds.stream(1)
        assert back is not None and np.array_equal(back.left[2], rgb(2))
        assert ds.stream(2) is None
        assert ds.summary()["streams"] == {"trials": 1, "rate_hz": 25.0, "size": [32, 24]}
        ds.check_files()
    (tmp_path / "ds" / "trials" / "000001" / "stream.npz").write_bytes(_stream(3).to_bytes())
    with Dataset.open(tmp_path / "ds") as ds:
        assert ds.fingerprint() == before  # the index's checksums, not the files, are hashed ...
        with pytest.raises(TrialDataError, match=r"trial 1: stream.npz: content differs from the recorded"):
            ds.check_files()  # ... and the files are checked against them


def test_a_version_2_dataset_takes_trials_but_no_stream(small_dataset):
    conn = sqlite3.connect(small_dataset / "index.sqlite")
    conn.execute("ALTER TABLE trials DROP COLUMN stream_sha256")
    conn.execute("UPDATE meta SET value = '2' WHERE key = 'schema_version'")
    conn.commit()
    conn.close()
    with Dataset.open(small_dataset, writable=True) as ds:
        assert ds.schema_version == 2 and ds.summary()["streams"] is None
        _trial(ds, 50, None)
        with pytest.raises(
            TrialDataError, match="a frame stream: .* schema version 2 dataset, which holds no"
        ):
            _trial(ds, 51, _stream())
        assert len(ds) == 13 and ds.stream(13) is None
