"""A fake WSG-50 on 127.0.0.1 that speaks the GCL text protocol: a state machine with motion
delays, ERR replies, coalesced ACK+FIN writes, and a fast stop when a client leaves without BYE."""

from __future__ import annotations

import re
import socket
import threading
import time


class FakeWSG50:
    def __init__(self, part_width_mm: float | None = 30.0, motion_s: float = 0.02) -> None:
        self.part_width_mm = part_width_mm  # None: nothing between the jaws
        self.motion_s = motion_s
        self.width, self.force, self.state = 110.0, 0.0, 0
        self.fast_stopped = False
        self.fail_next: str | None = None  # "ERR <code>" to answer the next motion command with
        self.mute_next = False  # accept the next command and never finish it
        self.drop_next = False  # close the connection on the next command (a pulled cable, a reboot)
        self.log: list[str] = []
        self._srv = socket.socket()
        self._srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._srv.bind(("127.0.0.1", 0))
        self._srv.listen(4)
        self._srv.settimeout(0.2)
        self.port = self._srv.getsockname()[1]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self._srv.close()

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self._srv.accept()
            except socket.timeout:
                continue
            self._client(conn)

    def _client(self, conn: socket.socket) -> None:
        conn.settimeout(0.2)
        buf = b""
        said_bye = False
        with conn:
            while not self._stop.is_set():
                try:
                    chunk = conn.recv(1024)
                except socket.timeout:
                    continue
                except OSError:
                    break
                if not chunk:
                    break
                buf += chunk
                while b"\n" in buf:
                    line, buf = buf.split(b"\n", 1)
                    text = line.decode().strip()
                    self.log.append(text)
                    if self.drop_next:  # no BYE: the gripper fast-stops as well
                        self.drop_next, self.fast_stopped, self.state = False, True, 7
                        return
                    if text == "BYE()":
                        said_bye = True
                        conn.sendall(b"ACK BYE\nFIN BYE\n")
                        return
                    conn.sendall(self._answer(text))
        if not said_bye:  # the real gripper fast-stops when its client vanishes
            self.fast_stopped = True
            self.state = 7

    def _answer(self, text: str) -> bytes:
        m = re.fullmatch(r"(\w+)\?", text)
        if m:
            name = m.group(1)
            value = {"GRIPSTATE": self.state, "POS": f"{self.width:.1f}", "FORCE": f"{self.force:.1f}"}.get(name)
            return f"{name}={value}\n".encode() if value is not None else b"ERR E_CMD_UNKNOWN\n"
        m = re.fullmatch(r"(\w+)\(([^)]*)\)", text)
        if not m:
            return b"ERR E_CMD_FORMAT_ERROR\n"
        name, args = m.group(1), [a for a in m.group(2).split(",") if a]
        if name == "FSACK":
            self.fast_stopped, self.state = False, 0
            return b"ACK FSACK\nFIN FSACK\n"  # one write: the client must split the lines itself
        if self.fast_stopped:
            return f"ERR {name} E_FAST_STOPPED\n".encode()
        if self.fail_next:
            code, self.fail_next = self.fail_next, None
            return f"ERR {name} {code}\n".encode()
        if name not in ("HOME", "GRIP", "RELEASE"):
            return f"ERR {name} E_CMD_UNKNOWN\n".encode()
        if self.mute_next:
            self.mute_next = False
            return f"ACK {name}\n".encode()
        time.sleep(self.motion_s)
        if name == "HOME":
            self.width, self.force, self.state = 110.0, 0.0, 0
        elif name == "GRIP":
            if len(args) != 3:
                return b"ERR GRIP E_INSUFFICIENT_PARAMS\n"
            force = float(args[0])
            if self.part_width_mm is None:
                self.width, self.force, self.state = 0.0, 0.0, 2
            else:
                self.width, self.force, self.state = self.part_width_mm, force, 4
        elif name == "RELEASE":
            self.width, self.force, self.state = self.width + float(args[0] if args else 10.0), 0.0, 0
        return f"ACK {name}\nFIN {name}\n".encode()
