"""An MJPEG stream server on 127.0.0.1 (multipart/x-mixed-replace), as the R1.5 streams over
Ethernet. Frame k is a 640x480 BGR image whose top-left block holds k (blue channel) and whose
left half is brighter than its right, so tests can see order, colour order and flips."""

from __future__ import annotations

import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import cv2
import numpy as np


def frame(k: int) -> np.ndarray:
    img = np.zeros((480, 640, 3), np.uint8)
    img[:, :320] = (40, 80, 160)  # BGR: the left half is red-ish, brighter
    img[:, 320:] = (10, 20, 40)
    img[:64, :64] = (k % 256, 0, 0)
    return img


class FakeMJPEG:
    def __init__(self, fps: float = 120.0, drop_after: int | None = None) -> None:
        self.fps, self.drop_after = fps, drop_after
        self.connections = 0
        owner = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:
                owner.connections += 1
                self.send_response(200)
                self.send_header("Content-Type", "multipart/x-mixed-replace; boundary=frame")
                self.end_headers()
                for k in range(10_000):
                    if owner.drop_after is not None and k >= owner.drop_after and owner.connections == 1:
                        return  # the first connection drops mid-stream
                    ok, buf = cv2.imencode(".jpg", frame(k), [cv2.IMWRITE_JPEG_QUALITY, 95])
                    try:
                        self.wfile.write(
                            b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: %d\r\n\r\n" % len(buf)
                        )
                        self.wfile.write(buf.tobytes() + b"\r\n")
                    except (BrokenPipeError, ConnectionResetError):
                        return
                    time.sleep(1.0 / owner.fps)

            def log_message(self, *args: object) -> None:
                pass

        self._srv = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self._srv.daemon_threads = True
        self.url = f"http://127.0.0.1:{self._srv.server_address[1]}/stream.mjpg"
        threading.Thread(target=self._srv.serve_forever, daemon=True).start()

    def close(self) -> None:
        self._srv.shutdown()
        self._srv.server_close()
