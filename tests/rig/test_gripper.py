"""The WSG-50 driver against a fake that speaks GCL on 127.0.0.1."""

import socket
import time

import pytest

from gripforce.rig.base import DeviceError, DeviceTimeout, Gripper, NotConnectedError
from gripforce.rig.gripper import WSG50
from tests.fakes.wsg50 import FakeWSG50


@pytest.fixture
def fake():
    f = FakeWSG50()
    yield f
    f.close()


def test_home_grip_release_bye(fake):
    with WSG50("127.0.0.1", fake.port, timeout_s=2) as g:
        assert isinstance(g, Gripper)
        g.home()
        state = g.grip(40.0, 30.0, 50.0)
        assert (state.state, state.width_mm, state.force_n) == ("HOLDING", 30.0, 40.0)
        g.release()
        assert g.state().state == "IDLE"
    deadline = time.monotonic() + 3
    while fake.log[-1] != "BYE()" and time.monotonic() < deadline:  # the fake reads it on its own thread
        time.sleep(0.02)
    assert fake.log[:2] == ["HOME()", "GRIP(40.0,30.0,50.0)"] and fake.log[-1] == "BYE()"
    time.sleep(0.3)
    assert not fake.fast_stopped  # a client that says BYE leaves the gripper alone


def test_no_part_is_an_error(fake):
    fake.part_width_mm = None
    with (
        WSG50("127.0.0.1", fake.port, timeout_s=2) as g,
        pytest.raises(DeviceError, match="after GRIP the gripper is NO_PART, not HOLDING"),
    ):
        g.grip(30.0, 30.0)


def test_err_replies_and_fast_stop(fake):
    with WSG50("127.0.0.1", fake.port, timeout_s=2) as g:
        fake.fail_next = "29"  # E_AXIS_BLOCKED
        with pytest.raises(DeviceError, match=r"GRIP.* refused: ERR GRIP 29"):
            g.grip(30.0, 30.0)
        fake.fast_stopped = True
        with pytest.raises(DeviceError, match=r"HOME\(\) refused: ERR HOME 16"):
            g.home()
        g.acknowledge_fast_stop()  # its ACK and FIN arrive in one write
        g.home()
        with pytest.raises(DeviceError, match="outside its 5..80 N"):
            g.grip(120.0, 30.0)


def test_every_wait_times_out(fake):
    with WSG50("127.0.0.1", fake.port, timeout_s=0.5, motion_timeout_s=0.5) as g:
        fake.mute_next = True
        t0 = time.monotonic()
        with pytest.raises(DeviceTimeout, match=r"no reply to HOME\(\) within its timeout"):
            g.home()
        assert time.monotonic() - t0 < 2.0


def test_leaving_without_bye_fast_stops_the_gripper(fake):
    g = WSG50("127.0.0.1", fake.port, timeout_s=2)
    g.connect()
    g.home()
    g._sock.close()  # the client vanishes
    g._sock = None
    deadline = time.monotonic() + 3
    while not fake.fast_stopped and time.monotonic() < deadline:
        time.sleep(0.05)
    assert fake.fast_stopped


def test_not_connected_and_unreachable():
    g = WSG50("127.0.0.1", 9, timeout_s=0.5)
    with pytest.raises(NotConnectedError, match="not connected"):
        g.home()
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    with pytest.raises(DeviceError, match="cannot connect"):
        WSG50("127.0.0.1", port, timeout_s=0.5).connect()


def test_nonsense_reply_is_an_error():
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    port = srv.getsockname()[1]
    import threading

    def answer():
        conn, _ = srv.accept()
        conn.recv(100)
        conn.sendall(b"HELLO THERE\n")
        time.sleep(0.5)
        conn.close()

    t = threading.Thread(target=answer, daemon=True)
    t.start()
    g = WSG50("127.0.0.1", port, timeout_s=1)
    g.connect()
    with pytest.raises(DeviceError, match="unexpected reply 'HELLO THERE'"):
        g.home()
    t.join()
    srv.close()


def test_a_dropped_connection_mid_command_is_an_error_not_a_hang(fake):
    with WSG50("127.0.0.1", fake.port, timeout_s=5) as g:
        g.home()
        fake.drop_next = True
        t0 = time.monotonic()
        with pytest.raises(DeviceError, match="closed the connection while GRIP"):
            g.grip(40.0, 30.0, 50.0)
        assert time.monotonic() - t0 < 2.0  # told at once, not after the timeout


def test_grip_sends_the_nominal_width_and_a_wrong_one_finds_no_part(fake):
    fake.part_width_mm = 16.0
    with WSG50("127.0.0.1", fake.port, timeout_s=2) as g:
        assert g.grip(40.0, 16.0).width_mm == 16.0
        g.release()
        with pytest.raises(DeviceError, match="NO_PART, not HOLDING .*nominal 30.0 mm"):
            g.grip(40.0, 30.0)  # the old campaign-wide 30 mm: a real WSG-50 finds no part there
        with pytest.raises(DeviceError, match="needs the part's nominal width"):
            g.grip(40.0, None)
        g.open_to(60.0)
        assert g.state().width_mm == 60.0
    assert "GRIP(40.0,16.0,50.0)" in fake.log and "MOVE(60.0,50.0)" in fake.log


@pytest.mark.parametrize("shows_error", [True, False])
def test_recover_acknowledges_a_dead_clients_fast_stop_then_homes(fake, shows_error):
    with WSG50("127.0.0.1", fake.port, timeout_s=2) as g:
        g.grip(40.0, 30.0)
        g._sock.close()  # the client vanishes without BYE, as after kill -9
        g._sock = None
    deadline = time.monotonic() + 3
    while not fake.fast_stopped and time.monotonic() < deadline:
        time.sleep(0.02)
    assert fake.fast_stopped
    if not shows_error:  # a gripper whose GRIPSTATE does not show the fast stop: HOME is denied instead
        fake.state = 4
    before = len(fake.log)
    with WSG50("127.0.0.1", fake.port, timeout_s=2) as g:
        found = g.recover()
        assert g.state().state == "IDLE" and g.state().width_mm == 110.0
    assert "fast stop" in found and not fake.fast_stopped
    sent = [
        c for c in fake.log[before:] if not c.endswith("?") and c != "BYE()"
    ]  # BYE is logged on the fake's thread
    assert sent == (["FSACK()", "HOME()"] if shows_error else ["HOME()", "FSACK()", "HOME()"])


def test_recover_on_a_healthy_gripper_only_homes(fake):
    with WSG50("127.0.0.1", fake.port, timeout_s=2) as g:
        assert g.recover() is None
    assert "FSACK()" not in fake.log and "HOME()" in fake.log
