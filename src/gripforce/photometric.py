"""A GelSight frame's depth map, by photometric stereo calibrated on ball presses.

Under a GelSight gel's coloured lights, each pixel's change of colour from the sensor's
background frame (the frame with nothing touching) says how the gel's surface slopes there
(Johnson and Adelson, CVPR 2009; Yuan, Dong and Adelson, Sensors 2017). The map from colour to
slope is the sensor unit's own and is calibrated as its maker calibrates it: a ball of known
radius pressed into the gel, each press's contact circle annotated, so that every pixel inside
the circle has a known slope (the ball's) and every pixel far outside slope 0. A small network
maps (dR, dG, dB, x, y) to the slope (d depth / dx, d depth / dy), as the CMU GelSight SDK does
(joehjhuang/gs_sdk, ``calibration``: an MLP on the colour and the pixel's place); its inputs are
the colour change in 0..1 and the place in -0.5..0.5 of the frame. The slopes are integrated
into a depth map by solving Poisson's equation, lap z = div g, with z = 0 on the frame's
border, by the discrete sine transform (the GelSight SDKs' ``fast_poisson``).

Depth is the indentation of the gel's surface, mm, positive into the gel, 0 where it is at
rest. It is the surface the camera sees, not the pressure on it: a real gel sags around an
indenter, and so does taxim's rendering (docs/simulator.md, "The contact maps from the
frames").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from scipy.fft import dstn, idstn

from gripforce.contact_map import JawMap
from gripforce.errors import GripforceError

__all__ = [
    "BallPress",
    "cap_depth_mm",
    "DepthModel",
    "PressError",
    "fit_depth_model",
    "integrate_slopes",
    "press_errors",
    "INNER_SHARE",
    "OUTER_SHARE",
    "CONTACT_MM",
    "FRAME_MAP_MARGIN",
    "jaw_map",
]

INNER_SHARE = 0.85
"""Pixels within this share of a press's annotated contact radius take the ball's slope."""

OUTER_SHARE = 2.0
"""Pixels beyond this multiple of the contact radius take slope 0; the ring between, where the
gel bends from the ball to its rest and the annotation is least sure, is left out."""

CONTACT_MM = 0.02
"""The depth below which a reconstructed cell counts as out of contact, mm: chosen on the
simulated training parts' grips of a prototype census (session 25; 0.2 of the deepest cell did
as well there, 0.3 of it worse), which printed the validation parts' beside them."""

FRAME_MAP_MARGIN = 0.246
"""The largest overestimate of the surface from the frames' maps (:func:`jaw_map`, weighted to
the three true pulls) on the simulated *training* parts at the demo's 128 x 96 frame
(``gripforce sim wrench-census --contact-map --from-frames``; not the validation parts, on which a
decision is scored): the share a decision on those maps shrinks the surface by. It holds for the
simulator's rendering; no real grip has been measured."""

_FORMAT = "gripforce-depth-model/1"


def cap_depth_mm(contact_radius_mm: float, ball_radius_mm: float) -> float:
    """How deep a ball of ``ball_radius_mm`` presses when it cuts the gel in a circle of
    ``contact_radius_mm``: R - sqrt(R^2 - a^2) (a circle wider than the ball: the whole ball)."""
    a = min(contact_radius_mm, ball_radius_mm)
    return float(ball_radius_mm - np.sqrt(ball_radius_mm**2 - a * a))


@dataclass(frozen=True)
class BallPress:
    """One calibration press: a ball pressed into the gel, its contact circle annotated."""

    frame: np.ndarray
    """The pressed frame, (h, w, 3) uint8 RGB."""
    background: np.ndarray
    """The unit's frame with nothing touching, same shape."""
    centre_px: tuple[float, float]
    """The contact circle's centre (x, y), px."""
    radius_px: float
    """The contact circle's radius, px."""
    ball_radius_mm: float
    mm_per_px: float

    def __post_init__(self) -> None:
        f, b = np.shape(self.frame), np.shape(self.background)
        if len(f) != 3 or f[2] != 3 or f != b:
            raise GripforceError(f"ball press: frame {f} and background {b} must be one (h, w, 3) shape")
        if not 0 < self.radius_px * self.mm_per_px <= self.ball_radius_mm:
            raise GripforceError(
                f"ball press at {self.centre_px}: contact radius {self.radius_px * self.mm_per_px:.3f} mm "
                f"must be > 0 and at most the ball's radius {self.ball_radius_mm} mm"
            )

    @property
    def cap_depth_mm(self) -> float:
        """How deep the ball presses (:func:`cap_depth_mm` of its contact radius)."""
        return cap_depth_mm(self.radius_px * self.mm_per_px, self.ball_radius_mm)

    def depth_mm(self) -> np.ndarray:
        """The indentation the ball leaves, (h, w) mm: the cap below the gel's rest."""
        r = self.distance_px() * self.mm_per_px
        R = self.ball_radius_mm
        cap = R - np.sqrt(np.clip(R * R - r * r, 0.0, None))
        return np.maximum(self.cap_depth_mm - np.where(r < R, cap, np.inf), 0.0)

    def distance_px(self) -> np.ndarray:
        """Each pixel's distance from the contact's centre, (h, w) px."""
        h, w = np.shape(self.frame)[:2]
        yy, xx = np.mgrid[:h, :w]
        return np.hypot(xx - self.centre_px[0], yy - self.centre_px[1])

    def slopes(self) -> tuple[np.ndarray, np.ndarray]:
        """The known slopes (d depth / dx, d depth / dy), (h, w) each; they hold inside
        :data:`INNER_SHARE` of the contact radius and beyond :data:`OUTER_SHARE` of it."""
        gy, gx = np.gradient(self.depth_mm(), self.mm_per_px)
        return gx, gy


def _inputs(frame: np.ndarray, background: np.ndarray) -> np.ndarray:
    """(h * w, 5): the colour change in 0..1 and the pixel's place in -0.5..0.5."""
    h, w = np.shape(frame)[:2]
    diff = (np.asarray(frame, np.float32) - np.asarray(background, np.float32)) / 255.0
    yy, xx = np.mgrid[:h, :w].astype(np.float32)
    place = np.stack([(xx + 0.5) / w - 0.5, (yy + 0.5) / h - 0.5], axis=-1)
    return np.concatenate([diff, place], axis=-1).reshape(-1, 5)


def integrate_slopes(gx: np.ndarray, gy: np.ndarray, mm_per_px: float) -> np.ndarray:
    """The depth (h, w) mm whose slopes come nearest ``gx``, ``gy`` (d depth / dx along columns,
    d depth / dy along rows, mm per mm), 0 on the border: lap z = div g solved by DST-I."""
    gx, gy = np.asarray(gx, np.float64), np.asarray(gy, np.float64)
    if gx.shape != gy.shape or gx.ndim != 2 or min(gx.shape) < 3:
        raise GripforceError(
            f"slopes: two (h, w) maps of one shape, at least 3 x 3, got {gx.shape}, {gy.shape}"
        )
    # h^2 div g by central differences, on the interior
    div = (gx[1:-1, 2:] - gx[1:-1, :-2]) / 2.0 + (gy[2:, 1:-1] - gy[:-2, 1:-1]) / 2.0
    n, m = div.shape
    ky = np.arange(1, n + 1)[:, None]
    kx = np.arange(1, m + 1)[None, :]
    eigen = (2.0 * np.cos(np.pi * kx / (m + 1)) - 2.0) + (2.0 * np.cos(np.pi * ky / (n + 1)) - 2.0)
    out = np.zeros_like(gx)
    out[1:-1, 1:-1] = idstn(dstn(div * mm_per_px, type=1) / eigen, type=1)
    return out


@dataclass(frozen=True)
class DepthModel:
    """One sensor unit's colour-to-slope network at one frame size, and the depth it gives."""

    sensor: str
    size: tuple[int, int]
    """The frame (w, h) it was calibrated at, px."""
    mm_per_px: float
    layers: tuple[tuple[np.ndarray, np.ndarray], ...]
    """(weight (in, out), bias (out,)) per layer; ReLU between them."""

    def slopes(self, frame: np.ndarray, background: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The gel's slopes (d depth / dx, d depth / dy), (h, w) each, from a frame and its
        unit's background frame (uint8 RGB, the model's size)."""
        w, h = self.size
        for name, img in (("frame", frame), ("background", background)):
            if np.shape(img) != (h, w, 3):
                raise GripforceError(
                    f"depth model of {self.sensor} at {w}x{h}: the {name} is {np.shape(img)}, "
                    f"not ({h}, {w}, 3)"
                )
        g = self._net(_inputs(frame, background)) - self._rest
        return g[:, 0].reshape(h, w), g[:, 1].reshape(h, w)

    @cached_property
    def _rest(self) -> np.ndarray:
        """(h * w, 2): the network's answer to no change of colour, which must be no slope."""
        w, h = self.size
        x = _inputs(np.zeros((h, w, 3), np.uint8), np.zeros((h, w, 3), np.uint8))
        return self._net(x)

    def _net(self, x: np.ndarray) -> np.ndarray:
        for k, (weight, bias) in enumerate(self.layers):
            x = x @ weight + bias
            if k < len(self.layers) - 1:
                x = np.maximum(x, 0.0)
        return x

    def depth(self, frame: np.ndarray, background: np.ndarray) -> np.ndarray:
        """The gel's indentation (h, w), mm, positive into the gel."""
        return integrate_slopes(*self.slopes(frame, background), self.mm_per_px)

    def save(self, path: Path) -> Path:
        arrays = {f"w{k}": w for k, (w, _) in enumerate(self.layers)}
        arrays |= {f"b{k}": b for k, (_, b) in enumerate(self.layers)}
        with open(path, "wb") as fh:  # np.savez would append .npz to a name without it
            np.savez(
                fh,
                format=np.array(_FORMAT),
                sensor=np.array(self.sensor),
                size=np.array(self.size),
                mm_per_px=np.array(self.mm_per_px),
                **arrays,
            )
        return path

    @classmethod
    def load(cls, path: Path) -> DepthModel:
        """Raises: GripforceError naming ``path`` where it is not a depth model of this format."""
        try:
            with np.load(path, allow_pickle=False) as z:
                if str(z["format"]) != _FORMAT:
                    raise GripforceError(f"{path}: a depth model of format {z['format']}, not {_FORMAT}")
                n = sum(1 for k in z.files if k.startswith("w"))
                layers = tuple((z[f"w{k}"], z[f"b{k}"]) for k in range(n))
                w, h = (int(v) for v in z["size"])
                return cls(str(z["sensor"]), (w, h), float(z["mm_per_px"]), layers)
        except (OSError, KeyError, ValueError) as exc:
            raise GripforceError(f"{path}: not a gripforce depth model ({exc})") from None


def fit_depth_model(
    presses: Sequence[BallPress],
    sensor: str,
    hidden: int = 64,
    epochs: int = 200,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> DepthModel:
    """Fit the colour-to-slope network on ``presses`` (one unit, one frame size): every pixel
    whose slope the press fixes, the far ones drawn down to as many as the near ones per press
    so that the flat gel does not outweigh the slopes. Adam, mean squared slope error.

    Raises:
        GripforceError: no presses, or presses of more than one size or scale.
    """
    import torch

    if not presses:
        raise GripforceError("depth calibration: no ball presses")
    shapes = {np.shape(p.frame) for p in presses}
    scales = {round(p.mm_per_px, 9) for p in presses}
    if len(shapes) != 1 or len(scales) != 1:
        raise GripforceError(
            f"depth calibration: presses of one size and scale, got {shapes}, {scales} mm/px"
        )
    h, w = next(iter(shapes))[:2]
    rng = np.random.default_rng(seed)
    xs, ys = [], []
    for p in presses:
        gx, gy = p.slopes()
        d = p.distance_px()
        near = np.flatnonzero((d < INNER_SHARE * p.radius_px).ravel())
        far = np.flatnonzero((d > OUTER_SHARE * p.radius_px).ravel())
        far = rng.choice(far, size=min(len(far), max(len(near), 1)), replace=False)
        keep = np.concatenate([near, far])
        xs.append(_inputs(p.frame, p.background)[keep])
        ys.append(np.stack([gx.ravel()[keep], gy.ravel()[keep]], axis=1))
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # a 5-input network's steps are too small to share: threads only wait
    try:
        layers = _train(torch, np.vstack(xs), np.vstack(ys), hidden, epochs, seed, progress)
    finally:
        torch.set_num_threads(threads)
    return DepthModel(sensor, (w, h), float(presses[0].mm_per_px), layers)


def _train(
    torch: Any,
    xs: np.ndarray,
    ys: np.ndarray,
    hidden: int,
    epochs: int,
    seed: int,
    progress: Callable[[int, int], None] | None,
) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    x = torch.tensor(xs, dtype=torch.float32)
    y = torch.tensor(ys, dtype=torch.float32)
    torch.manual_seed(seed)
    net = torch.nn.Sequential(
        torch.nn.Linear(5, hidden), torch.nn.ReLU(), torch.nn.Linear(hidden, hidden), torch.nn.ReLU(),
        torch.nn.Linear(hidden, 2),
    )  # fmt: skip
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    batch = int(np.clip(len(x) // 16, 64, 4096))  # a few presses still take many steps an epoch
    gen = torch.Generator().manual_seed(seed)
    for epoch in range(epochs):
        order = torch.randperm(len(x), generator=gen)
        for start in range(0, len(x), batch):
            take = order[start : start + batch]
            loss = ((net(x[take]) - y[take]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        if progress is not None:
            progress(epoch + 1, epochs)
    linear = [m for m in net if isinstance(m, torch.nn.Linear)]
    return tuple(
        (m.weight.detach().numpy().T.astype(np.float64), m.bias.detach().numpy().astype(np.float64))
        for m in linear
    )


@dataclass(frozen=True)
class PressError:
    """A press's reconstructed depth beside the ball's."""

    cap_depth_mm: float
    cap_ratio: float
    """The reconstruction's centre above its contact circle (its mean on the circle), over the
    cap's depth: the slopes inside the contact, whatever the gel does around it."""
    depth_ratio: float
    """The reconstruction's depth at the centre over the cap's depth: above 1 where the gel
    sags around the ball, as a real gel does."""


def press_errors(model: DepthModel, presses: Sequence[BallPress]) -> list[PressError]:
    """How deep ``model`` reconstructs each press, beside its ball's cap."""
    out = []
    for p in presses:
        depth = model.depth(p.frame, p.background)
        d = p.distance_px()
        centre = float(depth[d <= max(1.0, 0.1 * p.radius_px)].mean())
        rim = float(depth[np.abs(d - p.radius_px) <= 0.5].mean())
        out.append(PressError(p.cap_depth_mm, (centre - rim) / p.cap_depth_mm, centre / p.cap_depth_mm))
    return out


def jaw_map(
    depth_mm: np.ndarray,
    fov_mm: tuple[float, float],
    mirrored: bool = False,
    gel_mm: np.ndarray | None = None,
    contact_mm: float = CONTACT_MM,
) -> JawMap:
    """A jaw's contact map (:class:`~gripforce.contact_map.JawMap`) from its reconstructed depth:
    the depth where it exceeds ``contact_mm``, 0 elsewhere."""
    depth = np.asarray(depth_mm, dtype=np.float64)
    return JawMap(np.where(depth > contact_mm, depth, 0.0), fov_mm, mirrored, gel_mm)
