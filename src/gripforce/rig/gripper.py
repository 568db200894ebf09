"""The WSG-50 gripper over its GCL text interface on TCP (Weiss Robotics; default port 1000).

Every command is one line, ``NAME(args)\\n`` or a query ``NAME?\\n``. The gripper answers
``ACK NAME`` when it accepts a command and ``FIN NAME`` when it has finished it, or
``ERR NAME <code>`` (``ERR <code>`` for a line it could not parse); a query's answer is
``NAME=value``. Replies are read line by line from a buffer, since an ACK and its FIN (or
several lines) can arrive in one read. Every wait has a timeout. After a fast stop (``ERR ...
E_FAST_STOPPED``) the gripper refuses motion until ``FSACK()``. ``BYE()`` before closing tells
it the client leaves on purpose; a client that vanishes without it makes the WSG-50 fast-stop.
"""

from __future__ import annotations

import socket
import time

from gripforce.rig.base import Device, DeviceError, DeviceTimeout, GripperState, NotConnectedError

__all__ = ["WSG50", "GRIP_STATES"]

# GRIPSTATE codes of the GCL manual.
GRIP_STATES = {0: "IDLE", 1: "GRIPPING", 2: "NO_PART", 3: "LOST", 4: "HOLDING", 5: "RELEASING", 6: "POSITIONING", 7: "ERROR"}


class WSG50(Device):
    """A WSG-50 on ``host:port``; a context manager."""

    def __init__(self, host: str, port: int = 1000, timeout_s: float = 5.0, motion_timeout_s: float = 15.0) -> None:
        self.host, self.port = host, port
        self.timeout_s, self.motion_timeout_s = timeout_s, motion_timeout_s
        self._sock: socket.socket | None = None
        self._buffer = b""

    # -- connection ------------------------------------------------------------------------------

    def connect(self) -> None:
        try:
            self._sock = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
        except OSError as exc:
            raise DeviceError(f"WSG-50 at {self.host}:{self.port}: cannot connect: {exc}") from None
        self._buffer = b""

    def close(self) -> None:
        if self._sock is None:
            return
        try:
            self._send("BYE()")
        except DeviceError:
            pass
        finally:
            self._sock.close()
            self._sock = None

    # -- the protocol ----------------------------------------------------------------------------

    def _send(self, line: str) -> None:
        if self._sock is None:
            raise NotConnectedError(f"WSG-50 at {self.host}:{self.port}: not connected")
        try:
            self._sock.sendall(line.encode("ascii") + b"\n")
        except OSError as exc:
            raise DeviceError(f"WSG-50: connection lost while sending {line!r}: {exc}") from None

    def _line(self, deadline: float, waiting_for: str) -> str:
        assert self._sock is not None
        while b"\n" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise DeviceTimeout(f"WSG-50: no reply to {waiting_for} within its timeout")
            self._sock.settimeout(left)
            try:
                chunk = self._sock.recv(4096)
            except socket.timeout:
                raise DeviceTimeout(f"WSG-50: no reply to {waiting_for} within its timeout") from None
            except OSError as exc:
                raise DeviceError(f"WSG-50: connection lost waiting for {waiting_for}: {exc}") from None
            if not chunk:
                raise DeviceError(f"WSG-50: the gripper closed the connection while {waiting_for} was pending")
            self._buffer += chunk
        line, self._buffer = self._buffer.split(b"\n", 1)
        return line.decode("ascii", errors="replace").strip()

    def command(self, text: str, timeout_s: float | None = None) -> None:
        """Send a command and wait for its ACK and FIN; ERR raises DeviceError with the code."""
        name = text.split("(", 1)[0]
        self._send(text)
        deadline = time.monotonic() + (timeout_s or self.timeout_s)
        acked = False
        while True:
            line = self._line(deadline, text)
            if line.startswith("ERR"):
                raise DeviceError(f"WSG-50: {text} refused: {line}")
            if line == f"ACK {name}":
                acked = True
            elif line == f"FIN {name}":
                if not acked:
                    raise DeviceError(f"WSG-50: {text}: FIN before ACK (got {line!r})")
                return
            else:
                raise DeviceError(f"WSG-50: {text}: unexpected reply {line!r}")

    def query(self, name: str) -> str:
        """``NAME?`` -> the value of its ``NAME=value`` answer."""
        self._send(f"{name}?")
        deadline = time.monotonic() + self.timeout_s
        line = self._line(deadline, f"{name}?")
        if line.startswith("ERR"):
            raise DeviceError(f"WSG-50: {name}? refused: {line}")
        key, sep, value = line.partition("=")
        if not sep or key != name:
            raise DeviceError(f"WSG-50: {name}?: unexpected reply {line!r}")
        return value

    # -- the Gripper interface -------------------------------------------------------------------

    def home(self) -> None:
        self.command("HOME()", self.motion_timeout_s)

    def grip(self, force_n: float, width_mm: float, speed_mm_s: float = 50.0) -> GripperState:
        """Close on a part of ``width_mm`` with ``force_n``; the gripper must then report HOLDING."""
        if not 5.0 <= force_n <= 80.0:
            raise DeviceError(f"WSG-50: grip force {force_n} N outside its 5..80 N")
        self.command(f"GRIP({force_n:.1f},{width_mm:.1f},{speed_mm_s:.1f})", self.motion_timeout_s)
        state = self.state()
        if state.state != "HOLDING":
            raise DeviceError(f"WSG-50: after GRIP the gripper is {state.state}, not HOLDING (width {state.width_mm:.1f} mm)")
        return state

    def release(self, pull_back_mm: float = 10.0, speed_mm_s: float = 50.0) -> None:
        self.command(f"RELEASE({pull_back_mm:.1f},{speed_mm_s:.1f})", self.motion_timeout_s)

    def acknowledge_fast_stop(self) -> None:
        self.command("FSACK()")

    def state(self) -> GripperState:
        code = self.query("GRIPSTATE")
        try:
            name = GRIP_STATES[int(code)]
        except (ValueError, KeyError):
            raise DeviceError(f"WSG-50: GRIPSTATE? answered {code!r}, not a known state code") from None
        try:
            width, force = float(self.query("POS")), float(self.query("FORCE"))
        except ValueError as exc:
            raise DeviceError(f"WSG-50: POS?/FORCE? answered a non-number: {exc}") from None
        return GripperState(name, width, force)
