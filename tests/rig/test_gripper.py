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
    with WSG50("127.0.0.1", fake.port, timeout_s=2) as g:
        with pytest.raises(DeviceError, match="after GRIP the gripper is NO_PART, not HOLDING"):
            g.grip(30.0, 30.0)


def test_err_replies_and_fast_stop(fake):
    with WSG50("127.0.0.1", fake.port, timeout_s=2) as g:
        fake.fail_next = "E_AXIS_BLOCKED"
        with pytest.raises(DeviceError, match="GRIP.* refused: ERR GRIP E_AXIS_BLOCKED"):
            g.grip(30.0, 30.0)
        fake.fast_stopped = True
        with pytest.raises(DeviceError, match="E_FAST_STOPPED"):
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
