"""Synthetic marker gels: a lattice of dark dots on a shaded gel, displaced as a test prescribes."""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np

W, H = 320, 240
SPACING = 26.0


def lattice() -> np.ndarray:
    """The markers' rest positions (n, 2) (x, y) px: a 12 x 9 lattice, as a Mini's gel shows."""
    xs = np.arange(12) * SPACING + (W - 11 * SPACING) / 2
    ys = np.arange(9) * SPACING + (H - 8 * SPACING) / 2
    return np.array([(x, y) for y in ys for x in xs], float)


def _shading() -> np.ndarray:
    ys, xs = np.mgrid[0:H, 0:W].astype(np.float32)
    base = 150 + 30 * np.sin(xs / 90.0) + 20 * np.cos(ys / 70.0)
    return np.repeat(base[..., None], 3, axis=2)


def render(
    markers: np.ndarray,
    imprint: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    seed: int = 0,
) -> np.ndarray:
    """An RGB uint8 frame with dots at ``markers`` (sub-pixel, anti-aliased) and, where given, an
    imprint: a function of the pixel grid (x, y) returning grey levels to add."""
    frame = _shading()
    if imprint is not None:
        ys, xs = np.mgrid[0:H, 0:W].astype(np.float32)
        frame += imprint(xs, ys)[..., None]
    frame = np.clip(frame, 0, 255).astype(np.uint8)
    for x, y in markers:
        cv2.circle(frame, (int(round(x * 16)), int(round(y * 16))), 5 * 16, (40, 40, 40), -1, cv2.LINE_AA, 4)
    noise = np.random.default_rng(seed).normal(0, 1.5, frame.shape)
    return np.clip(frame + noise, 0, 255).astype(np.uint8)


def rotate(points: np.ndarray, deg: float, about: np.ndarray) -> np.ndarray:
    a = np.radians(deg)
    r = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return (points - about) @ r.T + about


def texture(cx: float, cy: float) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """An object's imprint: a ridged blob centred at (cx, cy)."""

    def draw(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        r2 = (xs - cx) ** 2 + (ys - cy) ** 2
        return 40 * np.exp(-r2 / (2 * 45.0**2)) * np.sin((xs - cx) / 5.0) * np.cos((ys - cy) / 7.0)

    return draw


def press(cx: float, cy: float) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """An object pressed into the gel: the shading of a smooth dome of contact at (cx, cy)."""

    def draw(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        dx, dy = xs - cx, ys - cy
        return 50 * np.exp(-(dx**2 + dy**2) / (2 * 50.0**2)) * (1 + dx / 60.0)

    return draw
