"""Tactile images on disk: RGB uint8 PNG, checked on the way in and on the way out."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from gripforce.errors import TrialDataError

__all__ = ["check_rgb", "encode_png", "read_png"]

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def check_rgb(image: np.ndarray, where: str, size: tuple[int, int] | None = None,
              error: type[Exception] = TrialDataError) -> np.ndarray:
    """Check that ``image`` is an HxWx3 uint8 RGB array, of ``size`` = (width, height) if given;
    raise ``error`` naming ``where`` and the rule otherwise."""
    if not isinstance(image, np.ndarray):
        raise error(f"{where}: expected an image array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise error(f"{where}: dtype {image.dtype}: must be uint8 (0..255)")
    if image.ndim != 3 or image.shape[2] != 3:
        raise error(f"{where}: shape {image.shape}: must be height x width x 3 (RGB)")
    if size is not None and (image.shape[1], image.shape[0]) != tuple(size):
        raise error(f"{where}: image is {image.shape[1]}x{image.shape[0]} px: must be {size[0]}x{size[1]} px (width x height)")
    return image


def encode_png(image: np.ndarray, compression: int = 1) -> bytes:
    """PNG bytes of an RGB image. Level 1: about as small as 9 on sensor frames, many times faster."""
    ok, buf = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, compression])
    if not ok:
        raise TrialDataError("PNG encoding failed")
    return buf.tobytes()


def read_png(path: Path, where: str, size: tuple[int, int] | None = None) -> np.ndarray:
    """Read an RGB PNG; ``where`` names the trial in errors (missing, corrupt, wrong size)."""
    if not path.is_file():
        raise TrialDataError(f"{where}: {path.name}: file is missing ({path})")
    data = path.read_bytes()
    if not data.startswith(_PNG_SIGNATURE):
        raise TrialDataError(f"{where}: {path.name}: not a PNG file (bad signature)")
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise TrialDataError(f"{where}: {path.name}: corrupt PNG (cannot be decoded)")
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise TrialDataError(f"{where}: {path.name}: PNG must be 8-bit RGB, got shape {image.shape} dtype {image.dtype}")
    return check_rgb(cv2.cvtColor(image, cv2.COLOR_BGR2RGB), f"{where}: {path.name}", size)
