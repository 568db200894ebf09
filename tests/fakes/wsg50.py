"""A fake WSG-50 on 127.0.0.1 that speaks the GCL text protocol: a state machine with motion
delays, ERR replies with Weiss's numeric status codes, coalesced ACK+FIN writes, GRIP on a
nominal width, and a fast stop when a client leaves without BYE (GRIPSTATE then reads ERROR and
motion is denied with 16, E_ACCESS_DENIED, until FSACK)."""

from __future__ import annotations

import re
import socket
import time

from tests.fakes.line_server import LineServer


class FakeWSG50(LineServer):
    CLAMP_TRAVEL_MM = 5.0  # GRIP finds the part only this close to the nominal width it is given

    def __init__(self, part_width_mm: float | None = 30.0, motion_s: float = 0.02) -> None:
        self.part_width_mm = part_width_mm  # None: nothing between the jaws
        self.motion_s = motion_s
        self.width, self.force, self.state = 110.0, 0.0, 0
        self.fast_stopped = False
        self.fail_next: str | None = None  # a code to answer the next motion command with: ERR NAME <code>
        self.fail_on: dict[str, str] = {}  # command name -> code, every time (a gripper that keeps refusing)
        self.drop_on: str | None = None  # close the connection when this command arrives
        self.release_keeps_hold = False  # RELEASE answers FIN but the jaws stay shut (a jammed finger)
        self.mute_next = False  # accept the next command and never finish it
        self.drop_next = False  # close the connection on the next command (a pulled cable, a reboot)
        self.log: list[str] = []
        self._said_bye = False
        super().__init__()

    def on_line(self, conn: socket.socket, text: str) -> bool:
        self.log.append(text)
        if self.drop_next or (self.drop_on and text.startswith(self.drop_on + "(")):
            self.drop_next, self.drop_on = False, None  # no BYE: the gripper fast-stops as well
            self.fast_stopped, self.state = True, 7
            return False
        if text == "BYE()":
            self._said_bye = True
            conn.sendall(b"ACK BYE\nFIN BYE\n")
            return False
        conn.sendall(self._answer(text))
        return True

    def on_leave(self, ended_by_server: bool) -> None:
        if not self._said_bye:  # the real gripper fast-stops when its client vanishes
            self.fast_stopped = True
            self.state = 7
        self._said_bye = False

    def _answer(self, text: str) -> bytes:
        m = re.fullmatch(r"(\w+)\?", text)
        if m:
            name = m.group(1)
            value = {"GRIPSTATE": self.state, "POS": f"{self.width:.1f}", "FORCE": f"{self.force:.1f}"}.get(
                name
            )
            return f"{name}={value}\n".encode() if value is not None else b"ERR 14\n"
        m = re.fullmatch(r"(\w+)\(([^)]*)\)", text)
        if not m:
            return b"ERR 15\n"  # E_CMD_FORMAT_ERROR
        name, args = m.group(1), [a for a in m.group(2).split(",") if a]
        if name == "FSACK":
            self.fast_stopped, self.state = False, 0
            return b"ACK FSACK\nFIN FSACK\n"  # one write: the client must split the lines itself
        if name not in ("HOME", "GRIP", "RELEASE", "MOVE"):
            return f"ERR {name} 14\n".encode()  # E_CMD_UNKNOWN
        if self.fast_stopped:
            return f"ERR {name} 16\n".encode()  # E_ACCESS_DENIED
        if name in self.fail_on:
            return f"ERR {name} {self.fail_on[name]}\n".encode()
        if self.fail_next:
            code, self.fail_next = self.fail_next, None
            return f"ERR {name} {code}\n".encode()
        if self.mute_next:
            self.mute_next = False
            return f"ACK {name}\n".encode()
        time.sleep(self.motion_s)
        if name == "HOME":
            self.width, self.force, self.state = 110.0, 0.0, 0
        elif name == "GRIP":
            if len(args) != 3:
                return b"ERR GRIP 13\n"  # E_NOT_ENOUGH_PARAMS
            force, nominal = float(args[0]), float(args[1])
            if self.part_width_mm is None or abs(self.part_width_mm - nominal) > self.CLAMP_TRAVEL_MM:
                self.width, self.force, self.state = (
                    max(0.0, nominal - self.CLAMP_TRAVEL_MM),
                    0.0,
                    2,
                )  # end of its travel
            else:
                self.width, self.force, self.state = self.part_width_mm, force, 4
        elif name == "MOVE":
            self.width, self.force, self.state = float(args[0]), 0.0, 0
        elif name == "RELEASE" and self.release_keeps_hold:
            pass
        elif name == "RELEASE":
            self.width, self.force, self.state = self.width + float(args[0] if args else 10.0), 0.0, 0
        return f"ACK {name}\nFIN {name}\n".encode()
