"""The WSG-50 gripper over its GCL text interface on TCP (Weiss Robotics; default port 1000).

Every command is one line, ``NAME(args)\\n`` or a query ``NAME?\\n``. The gripper answers
``ACK NAME`` when it accepts a command and ``FIN NAME`` when it has finished it, or
``ERR NAME <code>`` (``ERR <code>`` for a line it could not parse), the code being a number
of Weiss's status table (16 E_ACCESS_DENIED, 18 E_CMD_FAILED, ...); a query's answer is
``NAME=value``. Replies are read line by line from a buffer, since an ACK and its FIN (or
several lines) can arrive in one read. Every wait has a timeout.

``GRIP(force, width, speed)`` takes the part's *nominal* width: the jaws move fast to just
outside it, then close slowly on the part; a part not found there is NO_PART. ``MOVE(width,
speed)`` positions the open jaws. ``BYE()`` before closing tells the gripper the client leaves on
purpose; a client that vanishes without it (a crash, ``kill -9``, a pulled cable) makes the
WSG-50 fast-stop: GRIPSTATE reads ERROR and every motion command is refused with
E_ACCESS_DENIED until ``FSACK()``. :meth:`WSG50.recover` acknowledges that, then homes.
"""

from __future__ import annotations

import socket
import time

from gripforce.rig.base import Device, DeviceError, DeviceTimeout, GripperState, NotConnectedError

__all__ = ["WSG50", "GripperRefused", "GRIP_STATES"]

# GRIPSTATE codes of the GCL manual.
GRIP_STATES = {
    0: "IDLE",
    1: "GRIPPING",
    2: "NO_PART",
    3: "LOST",
    4: "HOLDING",
    5: "RELEASING",
    6: "POSITIONING",
    7: "ERROR",
}
E_ACCESS_DENIED = "16"  # Weiss status code: what a fast-stopped gripper answers to motion


class GripperRefused(DeviceError):
    """The gripper answered ``ERR``; ``code`` is its status code (``"16"``, ``"E_..."``, ...)."""

    def __init__(self, message: str, code: str) -> None:
        super().__init__(message)
        self.code = code


class WSG50(Device):
    """A WSG-50 on ``host:port``; a context manager."""

    def __init__(
        self, host: str, port: int = 1000, timeout_s: float = 5.0, motion_timeout_s: float = 15.0
    ) -> None:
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
            except TimeoutError:
                raise DeviceTimeout(f"WSG-50: no reply to {waiting_for} within its timeout") from None
            except OSError as exc:
                raise DeviceError(f"WSG-50: connection lost waiting for {waiting_for}: {exc}") from None
            if not chunk:
                raise DeviceError(
                    f"WSG-50: the gripper closed the connection while {waiting_for} was pending"
                )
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
                raise GripperRefused(f"WSG-50: {text} refused: {line}", line.rsplit(" ", 1)[-1])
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

    def recover(self) -> str | None:
        """Acknowledge a fast stop left by a client that vanished, then home (the jaws open fully).

        Safe only while the arm is still: the campaign runner calls it after the arm reports its
        normal safety state with force mode off, and moves the arm only once the gripper reads
        open. Returns what it found, or None.
        """
        state = self.state()
        found = None
        if state.state == "ERROR":
            self.acknowledge_fast_stop()
            found = "fast stop (ERROR state) acknowledged"
        try:
            self.home()
        except GripperRefused as exc:
            if exc.code != E_ACCESS_DENIED or found:
                raise
            self.acknowledge_fast_stop()  # fast-stopped without showing ERROR: acknowledge, home once more
            found = "fast stop (HOME denied) acknowledged"
            self.home()
        return found

    def home(self) -> None:
        self.command("HOME()", self.motion_timeout_s)

    def open_to(self, width_mm: float, speed_mm_s: float = 50.0) -> None:
        if not 0.0 <= width_mm <= 110.0:
            raise DeviceError(f"WSG-50: opening {width_mm} mm outside its 0..110 mm")
        self.command(f"MOVE({width_mm:.1f},{speed_mm_s:.1f})", self.motion_timeout_s)

    def grip(self, force_n: float, width_mm: float | None, speed_mm_s: float = 50.0) -> GripperState:
        """Close with ``force_n`` on a part of nominal width ``width_mm`` (GCL's GRIP takes it);
        the gripper must then report HOLDING."""
        if not 5.0 <= force_n <= 80.0:
            raise DeviceError(f"WSG-50: grip force {force_n} N outside its 5..80 N")
        if width_mm is None or not 0.0 < width_mm <= 110.0:
            raise DeviceError(f"WSG-50: GRIP needs the part's nominal width within 0..110 mm, got {width_mm}")
        self.command(f"GRIP({force_n:.1f},{width_mm:.1f},{speed_mm_s:.1f})", self.motion_timeout_s)
        state = self.state()
        if state.state != "HOLDING":
            raise DeviceError(
                f"WSG-50: after GRIP the gripper is {state.state}, not HOLDING (width {state.width_mm:.1f} "
                f"mm, nominal {width_mm:.1f} mm)"
            )
        return state

    def release(self, pull_back_mm: float = 10.0, speed_mm_s: float = 50.0) -> None:
        self.command(f"RELEASE({pull_back_mm:.1f},{speed_mm_s:.1f})", self.motion_timeout_s)

    def acknowledge_fast_stop(self) -> None:
        """``FSACK()``: motion is allowed again. Only with the arm still (see :meth:`recover`)."""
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
