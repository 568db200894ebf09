"""The Robotiq 2F-85 and 2F-140 adaptive grippers, over Modbus RTU or the URCap's socket.

The register map is the instruction manual's (2F-85 & 2F-140, section 4, "Control"): the robot
writes three registers from 1000 (0x03E8), the gripper's status is read as three from 2000
(0x07D0); each register holds two bytes, high byte first.

    1000  ACTION REQUEST (rACT bit 0, rGTO bit 3, rATR bit 4) | reserved
    1001  reserved | rPR  position request, 0 open .. 255 closed
    1002  rSP speed 0..255 | rFR force 0..255
    2000  GRIPPER STATUS (gACT bit 0, gGTO bit 3, gSTA bits 4-5, gOBJ bits 6-7) | reserved
    2001  FAULT STATUS (gFLT low nibble, kFLT high nibble) | gPR  echo of rPR
    2002  gPO position 0..255 | gCU  current, about 10 mA a count

Two links carry it. ``modbus-rtu``: RS-485 at 115200 8N1, device 9, function 16 to write, 4 to
read (pymodbus), from a serial port or through an RS-485-to-TCP gateway that passes RTU frames.
``urcap-socket``: the gripper on a UR's tool flange with the Robotiq URCap, whose controller
serves an ASCII socket on port 63352: ``SET ACT 1`` (answered ``ack``), ``GET STA`` (answered
``STA 3``), the same variable names.

gOBJ says what the fingers did: 0 moving, 1 stopped by contact while opening, 2 stopped by
contact while closing (an object is held), 3 at the requested position (nothing there, or the
object was lost). The force setting rFR is a register value, not newtons: a :class:`ForceMap`
maps the campaign's grip force to it, the datasheet's range by default (uncalibrated).
Activation runs the fingers through their full stroke: it happens only in :meth:`Robotiq.recover`,
which the campaign calls with the arm still, never on its own.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from gripforce.rig.base import Device, DeviceError, DeviceTimeout, GripperState, NotConnectedError

__all__ = [
    "RobotiqModel",
    "MODELS",
    "RobotiqStatus",
    "FAULTS",
    "MAJOR_FAULTS",
    "ForceMap",
    "encode_request",
    "decode_status",
    "ModbusLink",
    "UrcapLink",
    "Robotiq",
    "RobotiqFault",
]

REQUEST_REGISTER = 1000
STATUS_REGISTER = 2000
DEVICE_ID = 9
"""The gripper's Modbus device (slave) id as shipped."""


@dataclass(frozen=True)
class RobotiqModel:
    """A model's datasheet facts."""

    name: str
    stroke_mm: float
    force_n: tuple[float, float]
    """The grip force range the force register spans (datasheet)."""
    speed_mm_s: tuple[float, float]


MODELS = {
    "2f-85": RobotiqModel("Robotiq 2F-85", 85.0, (20.0, 235.0), (20.0, 150.0)),
    "2f-140": RobotiqModel("Robotiq 2F-140", 140.0, (10.0, 125.0), (30.0, 250.0)),
}

FAULTS = {
    0x05: "action delayed: the activation (or re-activation) must complete first",
    0x07: "the activation bit must be set before any action",
    0x08: "maximum operating temperature exceeded (85 C or more): let it cool down",
    0x09: "no communication for at least 1 second",
    0x0A: "under the minimum operating voltage",
    0x0B: "automatic release in progress",
    0x0C: "internal fault: contact Robotiq support",
    0x0D: "activation fault: check that nothing is in the fingers' way over their full stroke",
    0x0E: "overcurrent triggered",
    0x0F: "automatic release completed",
}
"""gFLT codes, the manual's words."""
MAJOR_FAULTS = frozenset({0x0A, 0x0B, 0x0C, 0x0D, 0x0E, 0x0F})
"""Faults cleared only by a reset and a new activation (rACT 0, then 1)."""


def fault_text(code: int) -> str:
    return FAULTS.get(code, f"unknown fault code 0x{code:02X}")


class RobotiqFault(DeviceError):
    """The gripper reports a fault (gFLT); ``code`` is it."""

    def __init__(self, message: str, code: int) -> None:
        super().__init__(message)
        self.code = code


@dataclass(frozen=True)
class RobotiqStatus:
    """The status registers, decoded; the manual's names in lower case (gact is gACT, ...)."""

    gact: int
    ggto: int
    gsta: int
    """0 reset, 1 activation in progress, 3 activation complete."""
    gobj: int
    gflt: int
    kflt: int
    gpr: int
    gpo: int
    gcu: int

    @property
    def activated(self) -> bool:
        return self.gact == 1 and self.gsta == 3


def encode_request(act: int, gto: int, atr: int, position: int, speed: int, force: int) -> list[int]:
    """The three request registers (1000..1002) for these fields (0..255 each)."""
    for name, value in (("rPR", position), ("rSP", speed), ("rFR", force)):
        if not 0 <= value <= 255:
            raise DeviceError(f"Robotiq: {name} = {value}: a register byte is 0..255")
    action = (act & 1) | (gto & 1) << 3 | (atr & 1) << 4
    return [action << 8, position, speed << 8 | force]


def decode_status(registers: Sequence[int]) -> RobotiqStatus:
    """The three status registers (2000..2002) decoded; refuses what no gripper sends."""
    if len(registers) != 3 or any(not 0 <= r <= 0xFFFF for r in registers):
        raise DeviceError(f"Robotiq: status registers {list(registers)}: expected three 16-bit values")
    status, faults, position = registers
    byte0 = status >> 8
    return RobotiqStatus(
        gact=byte0 & 1,
        ggto=byte0 >> 3 & 1,
        gsta=byte0 >> 4 & 3,
        gobj=byte0 >> 6 & 3,
        gflt=faults >> 8 & 0x0F,
        kflt=faults >> 12 & 0x0F,
        gpr=faults & 0xFF,
        gpo=position >> 8,
        gcu=position & 0xFF,
    )


@dataclass(frozen=True)
class ForceMap:
    """Grip force (N) against the force register (0..255): a monotonic table, interpolated."""

    registers: tuple[int, ...]
    newtons: tuple[float, ...]
    calibrated: bool
    source: str
    """Where the table comes from: the datasheet's range, or a measurement (gauge, date)."""

    def __post_init__(self) -> None:
        if len(self.registers) < 2 or len(self.registers) != len(self.newtons):
            raise ValueError("a force map needs two or more (register, N) points")
        if np.any(np.diff(self.registers) <= 0) or np.any(np.diff(self.newtons) <= 0):
            raise ValueError("a force map's registers and newtons must both increase")
        if self.registers[0] < 0 or self.registers[-1] > 255:
            raise ValueError("a force map's registers lie within 0..255")

    @classmethod
    def datasheet(cls, model: RobotiqModel) -> ForceMap:
        low, high = model.force_n
        return cls(
            (0, 255), (low, high), False, f"{model.name} datasheet range {low:g}-{high:g} N, uncalibrated"
        )

    @property
    def range_n(self) -> tuple[float, float]:
        return self.newtons[0], self.newtons[-1]

    def to_register(self, force_n: float) -> int:
        low, high = self.range_n
        if not low <= force_n <= high:
            raise DeviceError(
                f"Robotiq: grip force {force_n:g} N outside the force map's {low:g}..{high:g} N "
                f"({self.source})"
            )
        return int(round(float(np.interp(force_n, self.newtons, self.registers))))

    def to_newton(self, register: int) -> float:
        return float(np.interp(register, self.registers, self.newtons))

    def describe(self) -> dict[str, object]:
        """What a dataset records of the mapping that produced F_G."""
        return {
            "registers": list(self.registers),
            "newtons": list(self.newtons),
            "calibrated": self.calibrated,
            "source": self.source,
        }


class Link(Protocol):
    """One way to the gripper's registers."""

    def connect(self) -> None: ...
    def close(self) -> None: ...
    def write(self, act: int, gto: int, atr: int, position: int, speed: int, force: int) -> None: ...
    def read(self) -> RobotiqStatus: ...
    @property
    def where(self) -> str: ...


class ModbusLink:
    """Modbus RTU: a serial port (``/dev/ttyUSB0``, 115200 8N1) or an RTU-over-TCP gateway."""

    def __init__(
        self,
        serial_port: str | None = None,
        host: str | None = None,
        tcp_port: int = 502,
        device_id: int = DEVICE_ID,
        timeout_s: float = 1.0,
    ) -> None:
        if (serial_port is None) == (host is None):
            raise DeviceError("Robotiq modbus-rtu: give a serial port or a gateway's host, one of them")
        self.serial_port, self.host, self.tcp_port = serial_port, host, tcp_port
        self.device_id, self.timeout_s = device_id, timeout_s
        self._client = None

    @property
    def where(self) -> str:
        return (
            f"Modbus RTU {self.serial_port}"
            if self.serial_port
            else f"Modbus RTU {self.host}:{self.tcp_port}"
        )

    def connect(self) -> None:
        from pymodbus import FramerType
        from pymodbus.client import ModbusSerialClient, ModbusTcpClient

        if self.serial_port is not None:
            client = ModbusSerialClient(
                self.serial_port,
                framer=FramerType.RTU,
                baudrate=115200,
                bytesize=8,
                parity="N",
                stopbits=1,
                timeout=self.timeout_s,
                retries=1,
            )
        else:
            assert self.host is not None
            client = ModbusTcpClient(
                self.host,
                port=self.tcp_port,
                framer=FramerType.RTU,
                timeout=self.timeout_s,
                retries=1,
                reconnect_delay=0,
            )
        if not client.connect():
            raise DeviceError(f"Robotiq at {self.where}: cannot connect")
        self._client = client

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    def _call(self, what: str, call):  # type: ignore[no-untyped-def]
        from pymodbus.exceptions import ModbusException

        if self._client is None:
            raise NotConnectedError(f"Robotiq at {self.where}: not connected")
        try:
            reply = call(self._client)
        except ModbusException as exc:
            # pymodbus reports a silent device (timeout) and a dropped link alike
            raise DeviceTimeout(f"Robotiq at {self.where}: no answer to {what} ({exc})") from None
        if reply.isError():
            raise DeviceError(f"Robotiq at {self.where}: {what} refused: {reply}")
        return reply

    def write(self, act: int, gto: int, atr: int, position: int, speed: int, force: int) -> None:
        values = encode_request(act, gto, atr, position, speed, force)
        self._call(
            "the request write",
            lambda c: c.write_registers(REQUEST_REGISTER, values, device_id=self.device_id),
        )

    def read(self) -> RobotiqStatus:
        reply = self._call(
            "the status read",
            lambda c: c.read_input_registers(STATUS_REGISTER, count=3, device_id=self.device_id),
        )
        return decode_status(reply.registers)


class UrcapLink:
    """The Robotiq URCap's ASCII socket on a UR controller (port 63352)."""

    VARIABLES = ("ACT", "GTO", "STA", "OBJ", "FLT", "PRE", "POS")

    def __init__(self, host: str, port: int = 63352, timeout_s: float = 2.0) -> None:
        self.host, self.port, self.timeout_s = host, port, timeout_s
        self._sock: socket.socket | None = None
        self._buffer = b""

    @property
    def where(self) -> str:
        return f"URCap socket {self.host}:{self.port}"

    def connect(self) -> None:
        try:
            self._sock = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
        except OSError as exc:
            raise DeviceError(f"Robotiq at {self.where}: cannot connect: {exc}") from None
        self._buffer = b""

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def _ask(self, line: str) -> str:
        if self._sock is None:
            raise NotConnectedError(f"Robotiq at {self.where}: not connected")
        try:
            self._sock.sendall(line.encode("ascii") + b"\n")
        except OSError as exc:
            raise DeviceError(f"Robotiq at {self.where}: connection lost sending {line!r}: {exc}") from None
        deadline = time.monotonic() + self.timeout_s
        while b"\n" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise DeviceTimeout(
                    f"Robotiq at {self.where}: no answer to {line!r} within {self.timeout_s:g} s"
                )
            self._sock.settimeout(left)
            try:
                chunk = self._sock.recv(1024)
            except TimeoutError:
                continue
            except OSError as exc:
                raise DeviceError(
                    f"Robotiq at {self.where}: connection lost waiting for {line!r}: {exc}"
                ) from None
            if not chunk:
                raise DeviceError(
                    f"Robotiq at {self.where}: the controller closed the connection ({line!r} pending)"
                )
            self._buffer += chunk
        reply, self._buffer = self._buffer.split(b"\n", 1)
        return reply.decode("ascii", errors="replace").strip()

    def write(self, act: int, gto: int, atr: int, position: int, speed: int, force: int) -> None:
        encode_request(act, gto, atr, position, speed, force)  # the same range checks
        line = f"SET ACT {act} GTO {gto} ATR {atr} POS {position} SPE {speed} FOR {force}"
        reply = self._ask(line)
        if reply != "ack":
            raise DeviceError(f"Robotiq at {self.where}: {line!r} answered {reply!r}, not 'ack'")

    def _get(self, name: str) -> int:
        reply = self._ask(f"GET {name}")
        key, _, value = reply.partition(" ")
        if key != name or not value.strip().isdigit():
            raise DeviceError(
                f"Robotiq at {self.where}: 'GET {name}' answered {reply!r}, not '{name} <number>'"
            )
        return int(value)

    def read(self) -> RobotiqStatus:
        v = {name: self._get(name) for name in self.VARIABLES}
        for name, high in (
            ("ACT", 1),
            ("GTO", 1),
            ("STA", 3),
            ("OBJ", 3),
            ("FLT", 15),
            ("PRE", 255),
            ("POS", 255),
        ):
            if v[name] > high:
                raise DeviceError(f"Robotiq at {self.where}: {name} = {v[name]}: outside 0..{high}")
        return RobotiqStatus(v["ACT"], v["GTO"], v["STA"], v["OBJ"], v["FLT"], 0, v["PRE"], v["POS"], 0)


class Robotiq(Device):
    """A Robotiq 2F-85 or 2F-140 behind the :class:`~gripforce.rig.base.Gripper` interface.

    Widths are mapped linearly between the position counts read at full opening and at closed
    fingers (``open_count``, ``closed_count``; the manual's nominal 0 and about 230 for the 2F-85's
    fingertips: set them from ``rig check`` on your unit). The force read back while holding is
    the commanded force through the force map (the gripper measures current, not force)."""

    def __init__(
        self,
        link: Link,
        model: RobotiqModel = MODELS["2f-85"],
        force_map: ForceMap | None = None,
        open_count: int = 0,
        closed_count: int = 230,
        poll_s: float = 0.01,
        motion_timeout_s: float = 10.0,
        activation_timeout_s: float = 15.0,
    ) -> None:
        if not 0 <= open_count < closed_count <= 255:
            raise DeviceError(
                f"Robotiq: open_count {open_count}, closed_count {closed_count}: "
                "need 0 <= open < closed <= 255"
            )
        self.link, self.model = link, model
        self.force_map = force_map or ForceMap.datasheet(model)
        self.open_count, self.closed_count = open_count, closed_count
        self.poll_s, self.motion_timeout_s, self.activation_timeout_s = (
            poll_s,
            motion_timeout_s,
            activation_timeout_s,
        )
        self._held = False
        """True from a confirmed hold to the next opening: closed on nothing then reads LOST."""
        self._force_n = 0.0

    @property
    def where(self) -> str:
        return f"{self.model.name} at {self.link.where}"

    def connect(self) -> None:
        self.link.connect()

    def close(self) -> None:
        self.link.close()

    # -- conversions -------------------------------------------------------------------------

    def width_of(self, count: int) -> float:
        """The opening (mm) at a position count."""
        share = (count - self.open_count) / (self.closed_count - self.open_count)
        return float(np.clip(1.0 - share, 0.0, 1.0) * self.model.stroke_mm)

    def count_of(self, width_mm: float) -> int:
        if not 0.0 <= width_mm <= self.model.stroke_mm:
            raise DeviceError(
                f"{self.where}: opening {width_mm:g} mm outside its 0..{self.model.stroke_mm:g} mm"
            )
        share = 1.0 - width_mm / self.model.stroke_mm
        return int(round(self.open_count + share * (self.closed_count - self.open_count)))

    def speed_register(self, speed_mm_s: float) -> int:
        low, high = self.model.speed_mm_s
        return int(round(255 * (np.clip(speed_mm_s, low, high) - low) / (high - low)))

    # -- status ------------------------------------------------------------------------------

    def status(self) -> RobotiqStatus:
        return self.link.read()

    def _raise_fault(self, s: RobotiqStatus, doing: str) -> None:
        if s.gflt:
            what = "major fault" if s.gflt in MAJOR_FAULTS else "fault"
            raise RobotiqFault(f"{self.where}: {doing}: {what} 0x{s.gflt:02X}: {fault_text(s.gflt)}", s.gflt)

    def _wait(self, doing: str, done, timeout_s: float) -> RobotiqStatus:  # type: ignore[no-untyped-def]
        deadline = time.monotonic() + timeout_s
        while True:
            s = self.status()
            self._raise_fault(s, doing)
            if done(s):
                return s
            if time.monotonic() > deadline:
                raise DeviceTimeout(
                    f"{self.where}: {doing}: not done within {timeout_s:g} s (gSTA {s.gsta}, gOBJ {s.gobj}, "
                    f"position {s.gpo})"
                )
            time.sleep(self.poll_s)

    # -- the Gripper interface ---------------------------------------------------------------

    def activate(self) -> None:
        """Reset and activate: the fingers run their full stroke. Only with the arm still and
        nothing between the jaws that must not move (see :meth:`recover`)."""
        self.link.write(0, 0, 0, 0, 0, 0)  # rACT 0: the reset that clears a major fault
        self._wait("reset", lambda s: s.gsta == 0 and s.gact == 0, self.activation_timeout_s)
        self.link.write(1, 0, 0, 0, 0, 0)
        self._wait("activation", lambda s: s.activated, self.activation_timeout_s)
        self._held = False

    def recover(self) -> str | None:
        """Activate a gripper that is not (after a power cycle, a major fault, a client that left
        it faulted), then open fully. Called only with the arm still. Returns what it found."""
        s = self.status()
        found = None
        if s.gflt in MAJOR_FAULTS:
            found = f"major fault 0x{s.gflt:02X} ({fault_text(s.gflt)}): reset and re-activated"
        elif not s.activated:
            found = "not activated: activated"
        if found is not None:
            self.activate()
        self.home()
        return found

    def home(self) -> None:
        self.open_to(self.model.stroke_mm, self.model.speed_mm_s[1])

    def _require_active(self, doing: str) -> None:
        s = self.status()
        self._raise_fault(s, doing)
        if not s.activated:
            raise DeviceError(f"{self.where}: {doing}: the gripper is not activated (recover activates it)")

    def open_to(self, width_mm: float, speed_mm_s: float = 50.0) -> None:
        target = self.count_of(width_mm)
        self._require_active(f"opening to {width_mm:.1f} mm")
        low_force = 0  # opening: no need to push
        self.link.write(1, 1, 0, target, self.speed_register(speed_mm_s), low_force)
        # gPR echoes the request at once, gOBJ may still tell of the last motion for a moment:
        # at the requested position means there (or stopped by contact)
        s = self._wait(
            f"opening to {width_mm:.1f} mm",
            lambda s: s.gpr == target and (s.gobj == 1 or (s.gobj == 3 and abs(s.gpo - target) <= 3)),
            self.motion_timeout_s,
        )
        if s.gobj == 1:
            raise DeviceError(
                f"{self.where}: opening to {width_mm:.1f} mm: the fingers stopped on contact at "
                f"{self.width_of(s.gpo):.1f} mm (something in their way)"
            )
        self._held = False
        self._force_n = 0.0

    def _closed(self, s: RobotiqStatus) -> bool:
        """A grip is over: stopped on something (gOBJ 2), or closed to the end on nothing (gOBJ 3
        there; a gOBJ 3 left from the last opening, before the motion starts, is not that)."""
        return s.gpr == 255 and (s.gobj == 2 or (s.gobj == 3 and s.gpo >= self.closed_count - 5))

    def _close(self, force_register: int, speed_mm_s: float, doing: str, force_n: float) -> GripperState:
        """Command the fingers closed at a force setting and wait until they stop."""
        self._require_active(doing)
        self._held, self._force_n = False, force_n
        self.link.write(1, 1, 0, 255, self.speed_register(speed_mm_s), force_register)
        return self.state_of(self._wait(doing, self._closed, self.motion_timeout_s))

    def grip(self, force_n: float, width_mm: float | None, speed_mm_s: float = 50.0) -> GripperState:
        """Close with ``force_n`` (through the force map) until contact; it must then hold (gOBJ 2).
        ``width_mm``, the part's nominal width, is checked by the caller against the width read
        back; the fingers are commanded fully closed, as Robotiq's own grip does."""
        state = self._close(
            self.force_map.to_register(force_n), speed_mm_s, f"grip at {force_n:g} N", force_n
        )
        if state.state != "HOLDING":
            raise DeviceError(
                f"{self.where}: after the grip the gripper is {state.state}, not HOLDING "
                f"(closed to {state.width_mm:.1f} mm, nominal {width_mm if width_mm is not None else '?'} mm)"
            )
        self._held = True
        return state

    def grip_register(self, force_register: int, speed_mm_s: float = 20.0) -> GripperState:
        """Close at a raw force setting (0..255), as the force map's calibration does; the fingers
        must stop on something (a gauge between them). Its state's force_n is not known: 0."""
        state = self._close(force_register, speed_mm_s, f"grip at force register {force_register}", 0.0)
        if state.state != "HOLDING":
            raise DeviceError(
                f"{self.where}: at force register {force_register} the fingers closed on nothing "
                f"({state.state}): put the gauge between them"
            )
        return state

    def release(self, pull_back_mm: float = 10.0, speed_mm_s: float = 50.0) -> None:
        """Open ``pull_back_mm`` beyond where the fingers stopped."""
        s = self.status()
        width = min(self.width_of(s.gpo) + pull_back_mm, self.model.stroke_mm)
        self.open_to(width, speed_mm_s)

    def state(self) -> GripperState:
        """IDLE (at a commanded opening, nothing held), HOLDING (gOBJ 2), NO_PART (closed on
        nothing), LOST (held, then closed on: the part slipped out), GRIPPING / POSITIONING (in
        motion), BLOCKED (stopped while opening), ERROR (a fault, or not activated)."""
        return self.state_of(self.status())

    def state_of(self, s: RobotiqStatus) -> GripperState:
        """:meth:`state` of a status already read (no second round trip on the link)."""
        width = self.width_of(s.gpo)
        if s.gflt or not s.activated:
            return GripperState("ERROR", width, 0.0)
        # read from the registers, not remembered: right after a (re)connection it holds too
        if s.gobj == 0:
            # a grip always requests 255 (closed); an opening, less
            return GripperState("GRIPPING" if s.gpr == 255 else "POSITIONING", width, 0.0)
        if s.gobj == 1:
            return GripperState("BLOCKED", width, 0.0)
        if s.gobj == 2:
            return GripperState("HOLDING", width, self._force_n)
        if s.gpr == 255:  # commanded closed and at it: nothing between the fingers
            return GripperState("LOST" if self._held else "NO_PART", width, 0.0)
        return GripperState("IDLE", width, 0.0)
