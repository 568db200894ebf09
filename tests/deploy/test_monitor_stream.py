"""The service's slip-monitor WebSocket on a real server on 127.0.0.1: frame pairs in, the same
states out as the monitor in process, and refusals that name the rule."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from gripforce.monitor import SlipMonitor
from gripforce.monitor.videos import video_pair
from tests.deploy.conftest import AUTH

CLIP = Path(__file__).parents[1] / "data" / "slipset" / "slip_cheese_tube_1"


@pytest.fixture(scope="module")
def clip() -> list[tuple[np.ndarray, np.ndarray]]:
    return list(video_pair(CLIP / "camera_0.avi", CLIP / "camera_2.avi"))


def ws_url(server_url: str, query: str = "fps=25&width=320&height=240&channels=3") -> str:
    return server_url.replace("http://", "ws://") + "/v1/monitor?" + query


def open_socket(url: str, headers: dict[str, str] | None = AUTH):
    return connect(url, additional_headers=headers, open_timeout=5, close_timeout=5)


def test_the_stream_answers_each_pair_as_the_monitor_does_in_process(server, clip):
    url, _, _ = server
    local = SlipMonitor(25.0)
    expected = [local.update(a, b).as_dict() for a, b in clip]
    with open_socket(ws_url(url)) as ws:
        got = []
        for a, b in clip:
            ws.send(a.tobytes() + b.tobytes())
            got.append(json.loads(ws.recv(timeout=5)))
    assert [g["index"] for g in got] == list(range(len(clip)))
    assert [g["state"] for g in got] == [e["state"] for e in expected]
    assert got[-1]["state"] == "slip" and got[-1]["slip_since_s"] == expected[-1]["slip_since_s"]
    assert got[-1]["jaws"][0]["stick_ratio"] == pytest.approx(expected[-1]["jaws"][0]["stick_ratio"])


def test_arm_takes_the_next_pair_as_the_grip_and_grey_frames_are_taken(server, clip):
    url, _, _ = server
    with open_socket(ws_url(url, "fps=25&width=320&height=240&channels=1")) as ws:
        ws.send(json.dumps({"arm": True}))
        grey = [a.mean(axis=2).astype(np.uint8) for a, _ in clip[:3]]
        answers = []
        for g in grey:
            ws.send(g.tobytes() + g.tobytes())
            answers.append(json.loads(ws.recv(timeout=5)))
    assert [a["state"] for a in answers] == ["stick"] * 3  # armed at once, no settling wait
    assert answers[0]["jaws"][0]["shift_px"] == [0.0, 0.0]


def test_disarm_stops_the_watch_until_the_next_arm(server, clip):
    url, _, _ = server
    with open_socket(ws_url(url)) as ws:
        ws.send(json.dumps({"arm": True}))
        answers = []
        for k, (a, b) in enumerate(clip[:6]):
            if k == 3:
                ws.send(json.dumps({"disarm": True}))
            if k == 5:
                ws.send(json.dumps({"arm": True}))
            ws.send(a.tobytes() + b.tobytes())
            answers.append(json.loads(ws.recv(timeout=5)))
    assert [a["state"] for a in answers] == ["stick"] * 3 + ["disarmed"] * 2 + ["stick"]
    assert "jaws" not in answers[3] and answers[3]["index"] == 3


def test_pairs_may_carry_their_capture_times(server, clip):
    url, _, _ = server
    with open_socket(ws_url(url, "fps=25&width=320&height=240&channels=3&time=1")) as ws:
        times = []
        for k, (a, b) in enumerate(clip[:3]):
            ws.send(np.float64(50.0 + 0.05 * k).astype("<f8").tobytes() + a.tobytes() + b.tobytes())
            times.append(json.loads(ws.recv(timeout=5))["time_s"])
        assert times == pytest.approx([0.0, 0.05, 0.10])  # since the first pair's, not k / 25
        ws.send(clip[3][0].tobytes() + clip[3][1].tobytes())  # no time: 8 bytes short
        detail, code = refusal(ws)
    assert code == 1003
    assert detail == (
        "frame pair 3: 460800 bytes: a pair of 320x240x3 frames with its capture time (time=1) is "
        "460808 bytes (the time's 8, then left, then right)"
    )


def test_a_wrong_token_is_refused_at_the_handshake(server):
    url, _, _ = server
    with pytest.raises(InvalidStatus) as refused:
        open_socket(ws_url(url), {"Authorization": "Bearer wrong"})
    assert refused.value.response.status_code == 403


def refusal(ws) -> tuple[str, int]:
    detail = json.loads(ws.recv(timeout=5))["detail"]
    with pytest.raises(ConnectionClosed):
        ws.recv(timeout=5)
    return detail, ws.close_code


def test_a_pair_of_the_wrong_size_is_refused_by_name(server, clip):
    url, _, _ = server
    with open_socket(ws_url(url)) as ws:
        ws.send(clip[0][0].tobytes())  # one frame, not a pair
        detail, code = refusal(ws)
    assert code == 1003
    assert (
        detail == "frame pair 0: 230400 bytes: a pair of 320x240x3 frames is 460800 bytes (left, then right)"
    )


def test_a_frame_without_markers_names_the_jaw(server, clip):
    url, _, _ = server
    blank = np.full((240, 320, 3), 128, np.uint8)
    with open_socket(ws_url(url)) as ws:
        ws.send(json.dumps({"arm": True}))
        ws.send(clip[0][0].tobytes() + blank.tobytes())
        detail, code = refusal(ws)
    assert code == 1007 and detail.startswith("frame pair 0: right: the reference frame shows 0 markers")


@pytest.mark.parametrize(
    ("query", "rule"),
    [
        ("width=320&height=240", "fps: missing"),
        ("fps=0&width=320&height=240", "fps=0: must be within [1, 10000]"),
        ("fps=25&width=320&height=240&channels=2", "channels=2: must be 1 (grey) or 3 (RGB)"),
        ("fps=25&width=wide&height=240", "width='wide': not a number"),
        ("fps=25&width=320&height=240&time=2", "time=2: must be within [0, 1]"),
    ],
)
def test_a_bad_query_is_refused_by_name(server, query, rule):
    url, _, _ = server
    with open_socket(ws_url(url, query)) as ws:
        detail, code = refusal(ws)
    assert code == 1003 and detail.startswith(rule)


def test_an_unknown_command_and_an_idle_socket_are_closed(server):
    url, _, _ = server
    with open_socket(ws_url(url)) as ws:
        ws.send("stop")
        detail, code = refusal(ws)
    assert code == 1003 and "the commands are" in detail
    with open_socket(ws_url(url)) as ws:  # the test server's idle timeout is 2 s
        detail, code = refusal(ws)
    assert code == 1001 and detail == "no message for 2 s: closing"


def test_the_learned_stream_answers_as_the_learned_monitor_does_and_takes_rgb_only(server, clip):
    from gripforce.monitor.learned import LearnedMonitor

    url, _, _ = server
    local = LearnedMonitor(25.0)
    expected = [local.update(a, b).as_dict() for a, b in clip[:30]]
    with open_socket(ws_url(url, "fps=25&width=320&height=240&channels=3&method=learned")) as ws:
        got = []
        for a, b in clip[:30]:
            ws.send(a.tobytes() + b.tobytes())
            got.append(json.loads(ws.recv(timeout=5)))
    assert [g.get("slip_score") for g in got] == [e.get("slip_score") for e in expected]
    assert sum("slip_score" in g for g in got) > 10  # armed once the gels settled
    assert [g["state"] for g in got] == [e["state"] for e in expected]
    with open_socket(ws_url(url, "fps=25&width=320&height=240&channels=1&method=learned")) as ws:
        detail, code = refusal(ws)
    assert code == 1003 and "learned monitor takes RGB frames" in detail
    with open_socket(ws_url(url, "fps=60&width=320&height=240&method=learned")) as ws:
        detail, code = refusal(ws)
    assert code == 1003 and "fitted at 25 fps" in detail
    with open_socket(ws_url(url, "fps=25&width=320&height=240&method=deep")) as ws:
        detail, code = refusal(ws)
    assert code == 1003 and "must be classical or learned" in detail
