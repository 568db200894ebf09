"""``data show --rerun`` and ``acquire --rerun``: recordings read back with Rerun's own reader."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from gripforce.cli import main
from gripforce.data import Dataset
from gripforce.data.rerun_log import TrialRecorder
from gripforce.errors import GripforceError, MissingPackageError
from tests.data.test_lerobot import TINY_CAMPAIGN, synthetic

rerun_dataframe = pytest.importorskip(
    "rerun.dataframe", reason="rerun-sdk is not installed (pip install '.[rerun]')"
)


def entities(path: Path) -> set[str]:
    recording = rerun_dataframe.load_recording(path)
    return {c.entity_path for c in recording.schema().component_columns()}


def series(path: Path, entity: str) -> np.ndarray:
    """The scalars logged at ``entity`` along the pull_time timeline, in time order."""
    view = rerun_dataframe.load_recording(path).view(index="pull_time", contents=entity)
    table = view.select().read_all()
    (column,) = [c for c in table.schema.names if c.startswith(entity + ":")]
    values = []
    for v in table.column(column).to_pylist():
        while isinstance(v, list):  # one scalar per row, nested as the reader's batches have it
            (v,) = v
        values.append(v)
    return np.array(values)


def test_data_show_logs_every_trial_as_its_own_entity_tree(tmp_path, capsys):
    src = synthetic(tmp_path / "ds", failed=True)
    rrd = tmp_path / "all.rrd"
    assert main(["data", "show", str(src), "--rerun", str(rrd)]) == 0
    assert f"logged 4 trials to Rerun -> {rrd}" in capsys.readouterr().out
    found = entities(rrd)
    for trial in ("000001", "000002", "000003"):
        for leaf in ("", "/label", "/images/left", "/images/right", "/pull/f_z", "/pull/f_des", "/pull/z"):
            assert f"/trials/{trial}{leaf}" in found
    # the failed trial has its values and label, and no images or log to show
    assert "/trials/000004" in found and "/trials/000004/images/left" not in found
    with Dataset.open(src) as ds:
        log = ds.pull(2)
        left, _ = ds.images(2)
    for name in ("f_z", "f_des", "z"):
        assert np.array_equal(series(rrd, f"/trials/000002/pull/{name}"), getattr(log, name))
    images = rerun_dataframe.load_recording(rrd).view(index="trial", contents="/trials/000002/images/left")
    table = images.select().read_all()
    (buffer,) = [c for c in table.schema.names if c.endswith("Image:buffer")]
    assert bytes(table.column(buffer).to_pylist()[0][0]) == left.tobytes()


def test_one_trial_and_the_refusals(tmp_path, capsys):
    src = synthetic(tmp_path / "ds")
    assert main(["data", "show", str(src), "2", "--rerun", str(tmp_path / "one.rrd")]) == 0
    assert {e for e in entities(tmp_path / "one.rrd") if e.startswith("/trials/")} >= {"/trials/000002"}
    assert not any(e.startswith("/trials/000001") for e in entities(tmp_path / "one.rrd"))
    capsys.readouterr()
    assert main(["data", "show", str(src), "--rerun", str(tmp_path / "one.rrd")]) == 1
    assert "already exists; a recording is never overwritten" in capsys.readouterr().err
    assert main(["data", "show", str(src), "--rerun", str(tmp_path / "one.png")]) == 1
    assert (
        "must be a .rrd file to write, 'viewer', or a viewer's rerun+http:// address"
        in capsys.readouterr().err
    )
    assert main(["data", "show", str(src)]) == 1
    assert "name a trial id (or log every trial with --rerun FILE.rrd)" in capsys.readouterr().err


def test_acquire_logs_each_trial_with_the_simulated_contact_maps(tmp_path, capsys):
    (tmp_path / "tiny.yaml").write_text(TINY_CAMPAIGN)
    rrd = tmp_path / "campaign.rrd"
    code = main(["acquire", str(tmp_path / "tiny.yaml"), "--out", str(tmp_path / "ds"), "--rerun", str(rrd)])
    assert code == 0
    assert f"logged 2 trials to Rerun -> {rrd}" in capsys.readouterr().out
    found = entities(rrd)
    for trial in ("000001", "000002"):
        for leaf in ("/images/left", "/contact/left", "/contact/right", "/pull/f_z"):
            assert f"/trials/{trial}{leaf}" in found
    with Dataset.open(tmp_path / "ds") as ds:
        assert np.array_equal(series(rrd, "/trials/000002/pull/f_z"), ds.pull(2).f_z)


def test_without_rerun_the_error_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "rerun", None)
    with pytest.raises(MissingPackageError, match=r"pip install 'gripforce\[rerun\]'"):
        TrialRecorder(str(tmp_path / "a.rrd"))
    assert issubclass(MissingPackageError, GripforceError)


def test_a_pulls_frame_stream_is_logged_on_the_pull_clock(tmp_path, capsys):
    (tmp_path / "tiny.yaml").write_text(TINY_CAMPAIGN + "pull: {stream: {rate_hz: 10, size: [40, 30]}}\n")
    rrd = tmp_path / "campaign.rrd"
    code = main(["acquire", str(tmp_path / "tiny.yaml"), "--out", str(tmp_path / "ds"), "--rerun", str(rrd)])
    assert code == 0
    assert "/trials/000001/stream/left" in entities(rrd) and "/trials/000002/stream/right" in entities(rrd)
    view = rerun_dataframe.load_recording(rrd).view(index="pull_time", contents="/trials/000001/stream/left")
    times = view.select().read_all().column("pull_time").to_pylist()
    with Dataset.open(tmp_path / "ds") as ds:
        stream = ds.stream(1)
    assert stream is not None and len(times) == len(stream)
    assert [t.total_seconds() for t in times] == pytest.approx(list(stream.t), abs=1e-6)
