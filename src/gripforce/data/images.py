"""Tactile images on disk: RGB uint8 PNG, checked on the way in and on the way out."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from gripforce.errors import TrialDataError, not_a_file

__all__ = ["check_rgb", "encode_png", "decode_png", "read_png", "MAX_PIXELS"]

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MAX_PIXELS = 4096 * 4096
"""The largest image decoded where no size is expected (checked in the PNG header, before decoding)."""
_COLOUR_TYPES = {0: "grayscale", 2: "RGB", 3: "palette", 4: "grayscale with alpha", 6: "RGBA"}


def check_rgb(
    image: np.ndarray,
    where: str,
    size: tuple[int, int] | None = None,
    error: type[Exception] = TrialDataError,
) -> np.ndarray:
    """Check that ``image`` is an HxWx3 uint8 RGB array, of ``size`` = (width, height) if given;
    raise ``error`` naming ``where`` and the rule otherwise."""
    if not isinstance(image, np.ndarray):
        raise error(f"{where}: expected an image array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise error(f"{where}: dtype {image.dtype}: must be uint8 (0..255)")
    if image.ndim != 3 or image.shape[2] != 3:
        raise error(f"{where}: shape {image.shape}: must be height x width x 3 (RGB)")
    if size is not None and (image.shape[1], image.shape[0]) != tuple(size):
        raise error(
            f"{where}: image is {image.shape[1]}x{image.shape[0]} px: must be {size[0]}x{size[1]} px (width "
            "x height)"
        )
    return image


def encode_png(image: np.ndarray, compression: int = 1) -> bytes:
    """PNG bytes of an RGB image. Level 1: about as small as 9 on sensor frames, many times faster."""
    ok, buf = cv2.imencode(
        ".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, compression]
    )
    if not ok:
        raise TrialDataError("PNG encoding failed")
    return buf.tobytes()


def decode_png(
    data: bytes, where: str, size: tuple[int, int] | None = None, error: type[Exception] = TrialDataError
) -> np.ndarray:
    """An 8-bit RGB PNG's pixels as H x W x 3 uint8 RGB; nothing else is converted or accepted.

    The header (IHDR) is read first: its width and height must be ``size`` = (w, h) where given
    (at most :data:`MAX_PIXELS` otherwise), its bit depth 8 and its colour type RGB, so an
    oversized image is refused before a byte of it is decoded. Raises ``error`` naming ``where``.
    """
    if not data.startswith(_PNG_SIGNATURE):
        raise error(f"{where}: not a PNG file (bad signature)")
    if len(data) < 33 or data[12:16] != b"IHDR":
        raise error(f"{where}: corrupt PNG (no IHDR header)")
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    depth, colour = data[24], data[25]
    if size is not None and (width, height) != tuple(size):
        raise error(f"{where}: image is {width}x{height} px: must be {size[0]}x{size[1]} px (width x height)")
    if width * height > MAX_PIXELS or width == 0 or height == 0:
        raise error(f"{where}: image is {width}x{height} px: must be 1..{MAX_PIXELS:,} pixels")
    if depth != 8 or colour != 2:
        raise error(
            f"{where}: PNG is {depth}-bit {_COLOUR_TYPES.get(colour, f'colour type {colour}')}: must be "
            "8-bit RGB (as the GelSight delivers it); it is not converted"
        )
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None or image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise error(f"{where}: corrupt PNG (cannot be decoded)")
    return check_rgb(cv2.cvtColor(image, cv2.COLOR_BGR2RGB), where, size, error=error)


def read_png(
    path: Path, where: str, size: tuple[int, int] | None = None, error: type[Exception] = TrialDataError
) -> np.ndarray:
    """Read an RGB PNG file (see :func:`decode_png`); errors name ``where`` (the trial, or the
    image's role) and the file once."""
    if not path.is_file():
        raise error(
            f"{where}: {path.name}: {not_a_file(path)}"
            + ("" if path.parent == Path(".") else f" in {path.parent}")
        )
    return decode_png(path.read_bytes(), f"{where}: {path.name}", size, error)
