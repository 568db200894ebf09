"""An MJPEG stream server on 127.0.0.1 (multipart/x-mixed-replace), as the R1.5 streams over
Ethernet. Frame k is a 640x480 BGR image whose top-left block holds k (blue channel) and whose
left half is brighter than its right, so tests can see order, colour order and flips."""

from __future__ import annotations

import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import cv2
import numpy as np


def frame(k: int, size: tuple[int, int] = (640, 480)) -> np.ndarray:
    w, h = size
    img = np.zeros((h, w, 3), np.uint8)
    img[:, : w // 2] = (40, 80, 160)  # BGR: the left half is red-ish, brighter
    img[:, w // 2 :] = (10, 20, 40)
    img[: h // 7, : w // 10] = (k % 256, 0, 0)
    return img


class FakeMJPEG:
    """``size``: the frames' (w, h); ``drop_after``: the first connection ends after that many
    frames; ``stall_after``: every connection stops sending after that many frames, yet stays
    open until the server closes (a camera that hangs); ``frames``: BGR images to send instead
    of the counter's, in order and again from the first (a recorded gel)."""

    def __init__(
        self,
        fps: float = 120.0,
        drop_after: int | None = None,
        size: tuple[int, int] = (640, 480),
        stall_after: int | None = None,
        frames: list[np.ndarray] | None = None,
    ) -> None:
        self.fps, self.drop_after, self.size, self.stall_after = fps, drop_after, size, stall_after
        self.frames = frames
        self.connections = 0
        self._closed = threading.Event()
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
                    if owner.stall_after is not None and k >= owner.stall_after:
                        owner._closed.wait(30.0)  # hangs, bounded: until the server closes
                        return
                    image = owner.frames[k % len(owner.frames)] if owner.frames else frame(k, owner.size)
                    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 95])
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
        self._closed.set()
        self._srv.shutdown()
        self._srv.server_close()
