"""A fake Robotiq 2F-85 written from its instruction manual, on 127.0.0.1 over both of its links:
Modbus RTU frames over TCP (a pymodbus server, device 9, the manual's registers 1000.. and
2000..), and the URCap's ASCII socket (``SET ACT 1 ...`` -> ``ack``, ``GET OBJ`` -> ``OBJ 2``).

One state machine behind both: activation (the fingers run their stroke; gSTA 1, then 3),
motion at the commanded speed, contact with a part of ``part_width_mm`` while closing (gOBJ 2),
gOBJ 3 at the requested position, and faults to inject: a refused or slow activation, an object
lost while held, a fault code, a link that drops or goes silent."""

from __future__ import annotations

import asyncio
import socket
import threading
import time

from pymodbus import FramerType
from pymodbus.constants import ExcCodes
from pymodbus.server import ModbusTcpServer
from pymodbus.simulator import DataType, SimData, SimDevice

from tests.fakes.line_server import LineServer

STROKE_MM = 85.0
CLOSED_COUNT = 230  # the position count at closed fingertips (the driver's default)


class FakeRobotiqModel:
    """The gripper itself: its registers, advanced by the clock on every access."""

    def __init__(self, part_width_mm: float | None = 30.0, activation_s: float = 0.05) -> None:
        self.part_width_mm = part_width_mm  # None: nothing between the fingers
        self.activation_s = activation_s
        self.lock = threading.Lock()
        self.act = self.gto = self.atr = 0
        self.rpr = self.rsp = self.rfr = 0
        self.gsta, self.gobj, self.gflt = 0, 0, 0
        self.position = 0.0  # counts, 0 open
        self._activating_since: float | None = None
        self._moves_at: float | None = None
        self.motion_delay_s = 0.0  # from a request to the motion's start
        self._last = time.monotonic()
        # faults to inject
        self.refuse_activation = False  # activation ends in gFLT 0x0D
        self.lose_object = False  # a held part slips out: gOBJ 3 at closed
        self.log: list[str] = []

    def fault(self, code: int) -> None:
        """The gripper raises gFLT ``code`` (a major one stops it until a reset)."""
        with self.lock:
            self.gflt = code

    def width_count(self) -> float | None:
        if self.part_width_mm is None:
            return None
        return (1.0 - self.part_width_mm / STROKE_MM) * CLOSED_COUNT

    def request(self, act: int, gto: int, atr: int, rpr: int, rsp: int, rfr: int) -> None:
        with self.lock:
            self._advance()
            self.log.append(f"request act={act} gto={gto} pos={rpr} speed={rsp} force={rfr}")
            if act == 0:  # reset: clears a major fault
                self.gsta, self.gflt, self._activating_since = 0, 0, None
            elif self.act == 0 and act == 1:
                self.gsta, self._activating_since = 1, time.monotonic()
            self.act, self.gto, self.atr = act, gto, atr
            if gto and self.gsta == 3 and not self.gflt:
                # a goal: the fingers move (or find themselves there at once), after the latency
                # during which gPR already echoes the request and gOBJ still tells of the last one
                self._moves_at = time.monotonic() + self.motion_delay_s
            self.rpr, self.rsp, self.rfr = rpr, rsp, rfr

    def _advance(self) -> None:
        now = time.monotonic()
        dt, self._last = now - self._last, now
        if self._activating_since is not None and now - self._activating_since >= self.activation_s:
            self._activating_since = None
            if self.refuse_activation:
                self.gsta, self.gflt = 0, 0x0D
            else:
                self.gsta, self.position, self.gobj = 3, 0.0, 3
        if self.gsta != 3 or not self.gto or self.gflt:
            return
        if self._moves_at is not None and now >= self._moves_at:
            self._moves_at, self.gobj = None, 0
        if self.gobj == 2 and self.lose_object:
            self.gobj = 0  # the part slips out: the fingers close on, to the requested position
        if self.gobj != 0:
            return
        rate = 300.0 + 1500.0 * self.rsp / 255  # counts a second
        target = float(self.rpr)
        contact = self.width_count()
        if target > self.position:  # closing
            stop = target
            if contact is not None and not self.lose_object and self.position <= contact <= target:
                stop = contact
            self.position = min(stop, self.position + rate * dt)
            if self.position >= stop:
                self.gobj = 2 if stop != target else 3
        else:
            self.position = max(target, self.position - rate * dt)
            if self.position <= target:
                self.gobj = 3

    def status_registers(self) -> list[int]:
        with self.lock:
            self._advance()
            gact = 1 if self.act else 0
            byte0 = gact | self.gto << 3 | self.gsta << 4 | self.gobj << 6
            gpo = int(round(min(self.position, 255)))
            current = 40 if self.gobj == 2 else 0
            return [byte0 << 8, self.gflt << 8 | self.rpr, gpo << 8 | current]

    def status(self) -> dict[str, int]:
        r = self.status_registers()
        return {
            "ACT": r[0] >> 8 & 1,
            "GTO": r[0] >> 11 & 1,
            "STA": r[0] >> 12 & 3,
            "OBJ": r[0] >> 14 & 3,
            "FLT": r[1] >> 8 & 0x0F,
            "PRE": r[1] & 0xFF,
            "POS": r[2] >> 8,
        }


class FakeRobotiqModbus:
    """The model behind a Modbus server (RTU frames over TCP) on 127.0.0.1."""

    def __init__(self, model: FakeRobotiqModel | None = None) -> None:
        self.model = model or FakeRobotiqModel()
        self.silent = False  # answer nothing (the client times out)
        sock = socket.socket()
        sock.bind(("127.0.0.1", 0))
        self.port = sock.getsockname()[1]
        sock.close()
        self._loop = asyncio.new_event_loop()
        self._server: ModbusTcpServer | None = None
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        if not self._ready.wait(10):
            raise RuntimeError("the fake Robotiq's Modbus server did not start")

    async def _action(self, function_code, start_address, address, count, current_registers, set_values):  # type: ignore[no-untyped-def]
        if self.silent:  # no answer within any client's timeout
            await asyncio.sleep(3.0)
            return ExcCodes.GATEWAY_NO_RESPONSE
        if function_code == 16 and address == 1000 and set_values is not None and count == 3:
            r0, r1, r2 = set_values
            byte0 = r0 >> 8
            self.model.request(byte0 & 1, byte0 >> 3 & 1, byte0 >> 4 & 1, r1 & 0xFF, r2 >> 8, r2 & 0xFF)
            return None
        if function_code in (3, 4) and address == 2000 and count == 3:
            current_registers[1000:1003] = self.model.status_registers()
            return None
        return ExcCodes.ILLEGAL_ADDRESS

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)

        async def serve() -> None:
            device = SimDevice(
                id=9,
                simdata=[
                    SimData(1000, count=3, values=0, datatype=DataType.REGISTERS),
                    SimData(2000, count=3, values=0, datatype=DataType.REGISTERS),
                ],
                action=self._action,
            )
            self._server = ModbusTcpServer(device, framer=FramerType.RTU, address=("127.0.0.1", self.port))
            await self._server.serve_forever(background=True)
            self._ready.set()
            await self._server.serving

        self._loop.run_until_complete(serve())

    def close(self) -> None:
        if self._server is not None and self._loop.is_running():
            asyncio.run_coroutine_threadsafe(self._server.shutdown(), self._loop).result(5)
        self._thread.join(timeout=5)


class FakeRobotiqUrcap(LineServer):
    """The model behind the URCap's ASCII socket on 127.0.0.1."""

    def __init__(self, model: FakeRobotiqModel | None = None) -> None:
        self.model = model or FakeRobotiqModel()
        self.drop_on: str | None = None  # close the connection when a line holding this arrives
        self.mute_on: str | None = None  # never answer a line holding this
        super().__init__()

    def on_line(self, conn: socket.socket, line: str) -> bool:
        if self.drop_on and self.drop_on in line:
            return False
        if not (self.mute_on and self.mute_on in line):
            conn.sendall(self._answer(line).encode() + b"\n")
        return True

    def _answer(self, line: str) -> str:
        words = line.split()
        if len(words) >= 3 and words[0] == "SET" and len(words) % 2 == 1:
            pairs = dict(zip(words[1::2], words[2::2]))
            try:
                values = {k: int(v) for k, v in pairs.items()}
            except ValueError:
                return "nak"
            s = self.model.status()
            self.model.request(
                values.get("ACT", s["ACT"]),
                values.get("GTO", s["GTO"]),
                values.get("ATR", 0),
                values.get("POS", s["PRE"]),
                values.get("SPE", self.model.rsp),
                values.get("FOR", self.model.rfr),
            )
            return "ack"
        if len(words) == 2 and words[0] == "GET":
            s = self.model.status()
            if words[1] in s:
                return f"{words[1]} {s[words[1]]}"
        return "nak"
