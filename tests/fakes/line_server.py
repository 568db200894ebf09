"""A line-protocol server on 127.0.0.1 for the device fakes that speak text (the WSG-50's GCL, the
Robotiq URCap's socket): one client at a time, in a thread, each line handed to :meth:`on_line`."""

from __future__ import annotations

import socket
import threading


class LineServer:
    """Subclasses answer lines in :meth:`on_line` and may act on a client's leaving."""

    def __init__(self) -> None:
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

    def on_line(self, conn: socket.socket, line: str) -> bool:
        """Answer one line (without its newline); False ends the connection."""
        raise NotImplementedError

    def on_leave(self, ended_by_server: bool) -> None:
        """The client has gone: it closed (or the link broke), or on_line ended it."""

    def _serve(self) -> None:
        while not self._stop.is_set():  # bounded: accept and recv time out, close() stops it
            try:
                conn, _ = self._srv.accept()
            except TimeoutError:
                continue
            self._client(conn)

    def _client(self, conn: socket.socket) -> None:
        conn.settimeout(0.2)
        buf = b""
        with conn:
            while not self._stop.is_set():
                try:
                    chunk = conn.recv(1024)
                except TimeoutError:
                    continue
                except OSError:
                    break
                if not chunk:
                    break
                buf += chunk
                while b"\n" in buf:
                    raw, buf = buf.split(b"\n", 1)
                    if not self.on_line(conn, raw.decode().strip()):
                        self.on_leave(ended_by_server=True)
                        return
        self.on_leave(ended_by_server=False)
