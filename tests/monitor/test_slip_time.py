"""``bench slip-time``: the monitor's alarm against each pull's T_slip, on streams a simulated
campaign recorded with a marker gel."""

from __future__ import annotations

import json

import pytest

from gripforce.cli import main
from tests.conftest import record_campaign

CAMPAIGN = """
name: slip-time
rig: {kind: simulated, seed: 0, sensor: gelsight_mini, image_size: [320, 240], marker_gel: true}
parts:
  - name: gear
    surfaces: [lateral, face]
    poses:
      lateral: {y_mm: [-4, -4], z_mm: [0, 0], theta_deg: [30, 30]}
      face: {y_mm: [-6, -6], z_mm: [30, 30], theta_deg: [-45, -45]}
grip: {forces_n: [40]}
pull: {stream: {rate_hz: 12.5, size: [320, 240]}}
"""


@pytest.fixture(scope="module")
def streamed(tmp_path_factory):
    return record_campaign(tmp_path_factory.mktemp("slip-time"), CAMPAIGN)


def test_the_monitor_is_scored_against_each_pulls_slip_time(streamed, capsys, tmp_path):
    assert main(["bench", "slip-time", "--data", str(streamed), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    pulls = {p["key"].split("/")[1]: p for p in out["pulls"]}
    lateral, face = pulls["lateral"], pulls["face"]
    # the gear's teeth slide across the gel's dots: caught, at the force's slip time
    assert lateral["slipped"] and lateral["verdict"] == "caught"
    assert -0.5 < lateral["alarm_s"] - lateral["t_slip_s"] < 0.4
    # a flat face sliding over the gel shows the camera nothing that moves against the dots
    assert face["slipped"] and face["verdict"] == "missed" and face["alarm_s"] is None
    monitor, never = out["scores"]
    assert (monitor["caught"], monitor["missed"], never["caught"], never["missed"]) == (1, 1, 0, 2)
    assert main(["bench", "slip-time", "--data", str(streamed), "--plot", str(tmp_path / "a.png")]) == 0
    text = capsys.readouterr().out
    assert (tmp_path / "a.png").read_bytes()[:4] == b"\x89PNG"
    assert "2 pulls of 1 parts (12.5 Hz, 320x240): 2 slipped, 0 held to the cap" in text
    assert "missed: trial" in text and "gear/face" in text


def test_a_dataset_without_streams_is_refused_with_how_to_record_one(small_dataset, capsys):
    assert main(["bench", "slip-time", "--data", str(small_dataset)]) != 0
    assert (
        "no trial holds a frame stream: record one with the campaign's pull.stream" in capsys.readouterr().err
    )


def test_a_pulls_stream_is_drawn_with_the_dots_motion(streamed, tmp_path):
    from gripforce.data.store import Dataset
    from gripforce.monitor.plots import plot_stream

    with Dataset.open(streamed) as ds:
        row = ds.trials()[0]
        stream = ds.stream(row.id)
    out = plot_stream(stream, row.outcome.t_slip_s, None, "a pull", tmp_path / "s.png")
    assert out.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_sim_pull_records_watches_and_draws_its_stream(tmp_path, capsys):
    args = ["sim", "pull", "--part", "gear", "--surface", "lateral", "--grip-force", "40", "--y", "-4"]
    assert main([*args, "--theta", "30", "--stream", str(tmp_path / "p.png"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["stream"]["frames"] > 50 and (tmp_path / "p.png").is_file()
    assert abs(out["stream"]["alarm_s"] - out["t_slip_s"]) < 0.5
