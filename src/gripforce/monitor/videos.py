"""Tactile video files: one per jaw, read whole or frame by frame, with errors that name the file."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from gripforce.errors import GripforceError

__all__ = ["VideoError", "read_video", "video_fps", "video_pair"]


class VideoError(GripforceError):
    """A video file that is missing, cannot be decoded, or does not match its pair."""


def _open(path: Path) -> cv2.VideoCapture:
    if not path.is_file():
        raise VideoError(f"{path}: no such video file")
    capture = cv2.VideoCapture(str(path))
    if not capture.isOpened():
        raise VideoError(f"{path}: not a video OpenCV can decode (an AVI, MP4 or MKV file)")
    return capture


def _frames(path: Path) -> Iterator[np.ndarray]:
    capture = _open(path)
    try:
        count = 0
        while True:
            ok, frame = capture.read()
            if not ok:
                break
            count += 1
            yield cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
        if count == 0:
            raise VideoError(f"{path}: the video has no frame that decodes")
    finally:
        capture.release()


def video_fps(path: Path) -> float:
    """The frame rate ``path`` declares; refuses a file that declares none."""
    capture = _open(path)
    fps = float(capture.get(cv2.CAP_PROP_FPS) or 0.0)
    capture.release()
    if not (fps > 0 and np.isfinite(fps)):
        raise VideoError(f"{path}: declares no frame rate: give it with --fps")
    return fps


def read_video(path: Path) -> tuple[np.ndarray, float]:
    """All frames of ``path`` as (n, h, w, 3) uint8 RGB, and the file's frame rate (fps)."""
    capture = _open(path)
    fps = float(capture.get(cv2.CAP_PROP_FPS)) or 0.0
    capture.release()
    return np.stack(list(_frames(path))), fps


def video_pair(left: Path, right: Path) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """The two jaws' frames in step, RGB; refuses files whose frame sizes or lengths differ."""
    a, b = _frames(left), _frames(right)
    index = 0
    for fa in a:
        fb = next(b, None)
        if fb is None:
            raise VideoError(f"{right}: ends at frame {index}, before {left}")
        if fa.shape != fb.shape:
            raise VideoError(
                f"{right}: frame {index} is {fb.shape[1]}x{fb.shape[0]} px, "
                f"{left}'s is {fa.shape[1]}x{fa.shape[0]}: both jaws' videos must be of one size"
            )
        index += 1
        yield fa, fb
    if next(b, None) is not None:
        raise VideoError(f"{left}: ends at frame {index}, before {right}")
