"""A pull's tactile frame stream: both jaws' frames at the stream's rate, beside the force log.

On disk it is ``stream.npz`` in the trial's folder (no pickles): ``t`` (n,) s on the pull log's
clock; per jaw the frames encoded one by one (``left``, ``right``: the encoded frames' bytes end
to end, ``left_ends``, ``right_ends``: where each frame's bytes end); ``codec``, ``rate_hz`` and
``size`` (w, h). JPEG (quality :data:`JPEG_QUALITY`) is the default: it is what a GelSight Mini's
USB camera sends (MJPEG), and a stream of PNGs is some ten times larger. PNG keeps every grey
level, for a stream that must be exact.
"""

from __future__ import annotations

import io
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import cv2
import numpy as np

from gripforce.data.images import check_rgb
from gripforce.errors import TrialDataError

__all__ = ["FrameStream", "StreamCodec", "JPEG_QUALITY"]

StreamCodec = Literal["jpeg", "png"]
JPEG_QUALITY = 95
"""The JPEG quality of a stream's frames: a marker's edge moves by under 0.05 px against the
frame it came from (``tests/data/test_streams.py``)."""

_SIDES = ("left", "right")


def _encode(image: np.ndarray, codec: StreamCodec) -> np.ndarray:
    bgr = cv2.cvtColor(image, cv2.COLOR_RGB2BGR)
    if codec == "jpeg":
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    else:
        ok, buf = cv2.imencode(".png", bgr, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:  # pragma: no cover - OpenCV encodes any uint8 RGB frame
        raise TrialDataError(f"stream: {codec} encoding failed")
    return buf.reshape(-1)


@dataclass(frozen=True)
class FrameStream:
    """Both jaws' frames of one pull: ``left[k]`` and ``right[k]`` (RGB uint8, h x w x 3) at ``t[k]``
    (s since the pull's first control cycle, the clock of its :class:`~gripforce.data.records.PullLog`)."""

    t: np.ndarray
    left: Sequence[np.ndarray]
    right: Sequence[np.ndarray]
    rate_hz: float
    codec: StreamCodec = "jpeg"

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=np.float64)
        object.__setattr__(self, "t", t)
        where = "frame stream"
        if t.ndim != 1 or not (len(t) == len(self.left) == len(self.right)):
            raise TrialDataError(
                f"{where}: {t.size} times, {len(self.left)} left and {len(self.right)} right frames: "
                "must be equal in number"
            )
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise TrialDataError(f"{where}: the times must be finite and increasing")
        if not (0 < self.rate_hz <= 1000):
            raise TrialDataError(f"{where}: rate_hz = {self.rate_hz}: must be within (0, 1000]")
        if self.codec not in ("jpeg", "png"):
            raise TrialDataError(f"{where}: codec {self.codec!r}: must be jpeg or png")
        size = self.size
        for side in _SIDES:
            for k, frame in enumerate(getattr(self, side)):
                check_rgb(frame, f"{where}: {side} frame {k}", size)

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def size(self) -> tuple[int, int] | None:
        """The frames' (w, h); None for an empty stream."""
        if not len(self.left):
            return None
        h, w = self.left[0].shape[:2]
        return int(w), int(h)

    def pairs(self) -> Iterator[tuple[float, np.ndarray, np.ndarray]]:
        """``(t, left, right)`` frame by frame."""
        for k in range(len(self)):
            yield float(self.t[k]), self.left[k], self.right[k]

    def to_bytes(self) -> bytes:
        """The ``stream.npz`` file content (uncompressed zip: the frames are compressed already)."""
        arrays: dict[str, np.ndarray] = {}
        for side in _SIDES:
            encoded = [_encode(f, self.codec) for f in getattr(self, side)]
            arrays[side] = np.concatenate(encoded) if encoded else np.zeros(0, np.uint8)
            arrays[f"{side}_ends"] = np.cumsum([e.size for e in encoded], dtype=np.int64)
        w, h = self.size or (0, 0)
        buf = io.BytesIO()
        np.savez(
            buf,
            t=self.t,
            rate_hz=np.float64(self.rate_hz),
            codec=np.array(self.codec),
            size=np.array([w, h], np.int64),
            **arrays,
        )
        return buf.getvalue()

    @classmethod
    def read(cls, path: Path, where: str, size: tuple[int, int] | None = None) -> FrameStream:
        """Read ``stream.npz``; ``where`` names the trial in errors; every frame must decode to
        RGB of the stream's recorded ``size`` (and of ``size`` where given)."""
        name = f"{where}: {path.name}"
        if not path.is_file():
            raise TrialDataError(f"{name}: file is missing ({path})")
        try:
            with np.load(path, allow_pickle=False) as npz:
                missing = [
                    k
                    for k in ("t", "rate_hz", "codec", "size", "left", "left_ends", "right", "right_ends")
                    if k not in npz.files
                ]
                if missing:
                    raise TrialDataError(f"{name}: missing arrays {missing}")
                stored = (int(npz["size"][0]), int(npz["size"][1]))
                if size is not None and len(npz["t"]) and stored != tuple(size):
                    raise TrialDataError(
                        f"{name}: frames are {stored[0]}x{stored[1]} px: the dataset records "
                        f"{size[0]}x{size[1]} px streams"
                    )
                frames = {
                    side: _decode(npz[side], npz[f"{side}_ends"], f"{name}: {side}", stored)
                    for side in _SIDES
                }
                return cls(
                    npz["t"], frames["left"], frames["right"], float(npz["rate_hz"]), str(npz["codec"])
                )  # type: ignore[arg-type]
        except TrialDataError as exc:
            raise TrialDataError(str(exc) if str(exc).startswith(where) else f"{name}: {exc}") from None
        except Exception as exc:  # zipfile/numpy raise many kinds on a corrupt file
            raise TrialDataError(f"{name}: not a readable frame stream (corrupt?): {exc}") from None


def _decode(data: np.ndarray, ends: np.ndarray, where: str, size: tuple[int, int]) -> list[np.ndarray]:
    if (
        data.dtype != np.uint8
        or ends.ndim != 1
        or (ends.size and (np.any(np.diff(ends) <= 0) or ends[-1] != data.size))
    ):
        raise TrialDataError(f"{where}: the frames' byte ranges do not cover the stored bytes")
    out = []
    start = 0
    for k, end in enumerate(ends.tolist()):
        image = cv2.imdecode(data[start:end], cv2.IMREAD_COLOR)
        if image is None:
            raise TrialDataError(f"{where}: frame {k} cannot be decoded (corrupt)")
        if (image.shape[1], image.shape[0]) != size:
            raise TrialDataError(
                f"{where}: frame {k} is {image.shape[1]}x{image.shape[0]} px: the stream records "
                f"{size[0]}x{size[1]}"
            )
        out.append(cv2.cvtColor(image, cv2.COLOR_BGR2RGB))
        start = end
    return out
