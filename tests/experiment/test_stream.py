"""Recording each pull's tactile frame stream: on the simulated rig (the labels it records are
those of the same campaign without a stream; an interrupted campaign resumes to the single run)
and from real sensor drivers (MJPEG streams on 127.0.0.1; a stalled one fails the trial)."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from gripforce.data.store import Dataset
from gripforce.experiment.campaign import Campaign
from gripforce.experiment.plan_slice import PlanSlice
from gripforce.experiment.pull import PullLimits, StepProfile, run_pull
from gripforce.experiment.runner import run_campaign
from gripforce.experiment.stream import ThreadedStreamRecorder
from gripforce.rig.base import DeviceError
from gripforce.rig.tactile import GelSightMini
from tests.conftest import gripping_sim_arm
from tests.experiment.test_campaign import tiny
from tests.fakes.mjpeg import FakeMJPEG

STREAM = "pull: {stream: {rate_hz: 10, size: [40, 30], codec: png}}\n"


def _outcomes(ds: Dataset) -> list[tuple]:
    return [
        (r.grip.key, r.status, r.outcome.f_max_n, r.outcome.t_slip_s, r.files["left.png"])
        for r in ds.trials()
    ]


def test_a_campaign_records_each_pulls_stream_and_the_labels_of_the_campaign_without(tmp_path):
    plain, streamed = Campaign.load(tiny(tmp_path)), Campaign.load(tiny(tmp_path, STREAM, name="s.yaml"))
    assert plain.fingerprint() != streamed.fingerprint()
    run_campaign(plain, tmp_path / "plain", PlanSlice(limit=4))
    run_campaign(streamed, tmp_path / "streamed", PlanSlice(limit=4))
    with Dataset.open(tmp_path / "plain") as a, Dataset.open(tmp_path / "streamed") as b:
        assert _outcomes(a) == _outcomes(b)  # same labels, same grip images
        assert a.summary()["streams"] is None
        assert b.meta.stream_rate_hz == 10 and b.meta.stream_size == (40, 30)
        for row in b.trials():
            stream, log = b.stream(row.id), b.pull(row.id)
            assert stream is not None and stream.size == (40, 30) and stream.codec == "png"
            assert np.allclose(np.diff(stream.t), 0.1, atol=0.0021)  # a frame every 0.1 s, on the log's clock
            assert stream.t[0] == log.t[0] and stream.t[-1] > log.t[-1] - 0.1
            moved = np.abs(stream.left[-1].astype(int) - stream.left[0].astype(int)).mean()
            assert moved > 0.5  # the part slid: the last frame is not the first


def test_an_interrupted_streamed_campaign_resumes_to_the_single_run(tmp_path):
    camp = Campaign.load(tiny(tmp_path, STREAM))
    run_campaign(camp, tmp_path / "single", PlanSlice(limit=5))
    run_campaign(camp, tmp_path / "resumed", PlanSlice(limit=2))
    report = run_campaign(camp, tmp_path / "resumed", PlanSlice(limit=5))
    assert report.already_done == 2
    with Dataset.open(tmp_path / "single") as a, Dataset.open(tmp_path / "resumed") as b:
        assert a.fingerprint() == b.fingerprint()  # the streams' checksums included
        assert [r.files["stream.npz"] for r in a.trials()] == [r.files["stream.npz"] for r in b.trials()]


def test_a_stream_plan_out_of_range_names_the_field(tmp_path):
    from gripforce.errors import ConfigError

    with pytest.raises(ConfigError, match=r"pull\.stream\.rate_hz"):
        Campaign.load(tiny(tmp_path, "pull: {stream: {rate_hz: 500}}\n"))


def _gripping_arm():
    """A simulated arm holding a gear, ready to pull."""
    return gripping_sim_arm()[1]


def _mini(url: str, timeout_s: float = 0.6) -> GelSightMini:
    return GelSightMini(url, raw_size=(80, 60), warmup_frames=1, timeout_s=timeout_s)


def test_real_sensors_stream_in_threads_of_their_own_at_the_rate_asked():
    servers = [FakeMJPEG(fps=60.0, size=(80, 60)) for _ in range(2)]
    try:
        with _mini(servers[0].url) as left, _mini(servers[1].url) as right:
            rec = ThreadedStreamRecorder(left, right, 20.0, (40, 30), "png")
            rec.start()
            time.sleep(0.8)
            stream = rec.stop()
    finally:
        for s in servers:
            s.close()
    assert 8 <= len(stream) <= 17 and stream.size == (40, 30)
    assert np.all(np.diff(stream.t) >= 0.05 - 1e-6)  # a frame a period at most
    assert stream.t[0] >= 0 and stream.t[-1] < 1.5


class _Watched:
    """A sensor whose failed read is signalled (``failed``), so that a test waits on the fault
    itself rather than on how long the simulated pull happens to last."""

    def __init__(self, sensor: GelSightMini) -> None:
        self.sensor, self.failed = sensor, threading.Event()

    def read(self):
        try:
            return self.sensor.read()
        except Exception:
            self.failed.set()
            raise


class _HeldUntil(ThreadedStreamRecorder):
    """A threaded recorder whose pull is held at its first control cycle until ``event`` is set
    (at most 5 s): the stall falls within the pull however fast the simulated pull runs."""

    def __init__(self, event: threading.Event, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._event, self._held = event, False

    def poll(self, t: float) -> None:
        if not self._held:
            self._held = True
            assert self._event.wait(5.0), "the stalled sensor never timed out"


def test_a_stalled_sensor_fails_the_pull_naming_its_jaw_after_force_mode_stops():
    good, stalled = FakeMJPEG(fps=60.0, size=(80, 60)), FakeMJPEG(fps=60.0, size=(80, 60), stall_after=4)
    arm = _gripping_arm()
    try:
        with _mini(good.url) as left, _mini(stalled.url) as right:
            watched = _Watched(right)
            rec = _HeldUntil(watched.failed, left, watched, 20.0, (40, 30))
            start = time.monotonic()
            with pytest.raises(
                DeviceError, match=r"frame stream, right sensor: DeviceTimeout: .*no new frame"
            ):
                run_pull(arm, StepProfile(), PullLimits(), recorder=rec)
            assert time.monotonic() - start < 10
    finally:
        good.close()
        stalled.close()
    assert not arm.in_force_mode


def test_streamed_shards_merge_into_the_single_run(tmp_path):
    from gripforce.data.merge import merge_datasets

    camp = Campaign.load(tiny(tmp_path, STREAM + "sample: {train: 2, validation: 2}\n"))
    run_campaign(camp, tmp_path / "single")
    for i in (0, 1):
        run_campaign(camp, tmp_path / f"s{i}", PlanSlice(shard=f"{i}/2"))
    assert merge_datasets(tmp_path / "merged", [tmp_path / "s0", tmp_path / "s1"]) == 4
    with Dataset.open(tmp_path / "single") as a, Dataset.open(tmp_path / "merged") as b:
        assert a.fingerprint() == b.fingerprint() and b.verify() == []
        assert b.summary()["streams"]["trials"] == 4


def test_a_stream_faster_than_the_jaws_camera_is_refused(tmp_path):
    from gripforce.errors import ConfigError
    from tests.experiment.test_campaign import TINY

    mini = TINY.replace("rig: {kind: simulated,", "rig: {kind: simulated, sensor: gelsight_mini,")
    (tmp_path / "fast.yaml").write_text(mini + "pull: {stream: {rate_hz: 30}}\n")
    with pytest.raises(
        ConfigError, match=r"pull\.stream\.rate_hz = 30.*at most 25 Hz, the frame rate of the left"
    ):
        Campaign.load(tmp_path / "fast.yaml")
    (tmp_path / "ok.yaml").write_text(mini + "pull: {stream: {rate_hz: 25}}\n")
    assert Campaign.load(tmp_path / "ok.yaml").pull.stream.rate_hz == 25


class _Recorder:
    """A recorder that counts its calls; ``fail`` is raised by its stop."""

    def __init__(self, fail: Exception | None = None) -> None:
        self.polls, self.stopped, self.fail = 0, False, fail

    def start(self) -> None:
        pass

    def poll(self, t: float) -> None:
        self.polls += 1

    def stop(self):
        self.stopped = True
        if self.fail is not None:
            raise self.fail
        return None


def test_the_recorder_is_stopped_even_where_force_modes_stop_raises(monkeypatch):
    arm, rec = _gripping_arm(), _Recorder()

    def refuse() -> None:
        raise DeviceError("RTDE: no answer to forceModeStop")

    monkeypatch.setattr(arm, "stop_force_mode", refuse)
    with pytest.raises(DeviceError, match="no answer to forceModeStop"):
        run_pull(arm, StepProfile(), PullLimits(), recorder=rec)
    assert rec.stopped and rec.polls > 100


def test_a_recorder_that_breaks_fails_the_pull_as_a_device_fault():
    arm, rec = _gripping_arm(), _Recorder(ValueError("bad frame"))
    with pytest.raises(DeviceError, match="frame stream: bad frame"):
        run_pull(arm, StepProfile(), PullLimits(), recorder=rec)
    assert not arm.in_force_mode
