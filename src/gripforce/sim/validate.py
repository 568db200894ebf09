"""The renderer against real frames: taxim's calibration pack ships 48 real GelSight frames of a
ball pressed into the gel, each with its contact centre and radius annotated, and the real
background frame. Each press is rendered at its annotated centre and depth (the exact spherical
cap through the annotated contact circle, on the real gel dome) and one detector measures real
and rendered frames alike:

- contact radius: the radius of the steepest fall of the radially averaged difference from the
  background frame (the contact's rim);
- halo: the mean difference in the ring from 1.15 to 1.6 times the real frame's contact radius
  (the gel's deformation around the contact);
- background noise: the std of the difference, per channel, farther than three contact radii
  from the centre.

The rendered frame is compared with a rendered background frame carrying its own noise, as the
real frame is with the real background frame (two noisy frames either way).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gripforce.errors import GripforceError
from gripforce.sim.config import OpticsConfig
from gripforce.sim.contact import MM_PER_PX, NO_CONTACT_MM
from gripforce.sim.render import TaximRenderer

__all__ = [
    "BALL_RADIUS_MM",
    "FrameCheck",
    "PressFrames",
    "load_presses",
    "press_height_map",
    "measure",
    "validate",
    "summary",
]

BALL_RADIUS_MM = 2.0
"""The calibration ball of taxim's R1.5 pack (contact radii 59-67 px, 1.7-2.0 mm)."""
_PROFILE_PX = 200


@dataclass(frozen=True)
class PressFrames:
    """The real presses of taxim's calibration pack (BGR uint8 frames, as shipped)."""

    background: np.ndarray
    frames: np.ndarray
    centres_px: np.ndarray
    radii_px: np.ndarray


def load_presses() -> PressFrames:
    """taxim's ``dataPack.npz``: the background frame, 48 ball presses, their annotations."""
    from taxim import CALIB_GELSIGHT

    path = CALIB_GELSIGHT / "dataPack.npz"
    try:
        pack = np.load(path, allow_pickle=False)
        return PressFrames(
            pack["f0"], pack["imgs"], pack["touch_center"].astype(float), pack["touch_radius"].astype(float)
        )
    except (OSError, KeyError, ValueError) as exc:
        raise GripforceError(f"{path}: not taxim's calibration pack ({exc})") from None


def press_height_map(centre_px: tuple[float, float], radius_px: float, gel_mm: np.ndarray) -> np.ndarray:
    """The ball's surface in taxim's convention (mm from the dome's top, negative towards the
    camera), pressed so that it cuts the local gel surface in the annotated contact circle:
    the exact spherical cap, depth R - sqrt(R^2 - a^2)."""
    h, w = gel_mm.shape
    yy, xx = np.mgrid[:h, :w]
    cx, cy = centre_px
    r = np.hypot(xx - cx, yy - cy) * MM_PER_PX
    a = radius_px * MM_PER_PX
    R = BALL_RADIUS_MM
    depth = R - np.sqrt(R * R - a * a)
    local_gel = float(gel_mm[int(round(cy)), int(round(cx))])
    cap = R - np.sqrt(np.clip(R * R - r * r, 0.0, None))
    return np.where(r < R, local_gel - depth + cap, NO_CONTACT_MM).astype(np.float32)


def _profile(diff: np.ndarray, centre: tuple[float, float]) -> np.ndarray:
    h, w = diff.shape
    yy, xx = np.mgrid[:h, :w]
    ring = np.hypot(xx - centre[0], yy - centre[1]).astype(int).ravel()
    keep = ring < _PROFILE_PX
    counts = np.bincount(ring[keep], minlength=_PROFILE_PX)
    return np.bincount(ring[keep], diff.ravel()[keep], _PROFILE_PX) / np.maximum(counts, 1)


@dataclass(frozen=True)
class Measured:
    radius_px: float
    halo: float
    noise: float


def measure(
    frame: np.ndarray, background: np.ndarray, centre: tuple[float, float], halo_ring_px: float | None = None
) -> Measured:
    """The detector: contact radius, halo and background noise of one frame against its
    background (both uint8, same channel order). The halo ring is placed at ``halo_ring_px``
    (default: this frame's own contact radius)."""
    diff = frame.astype(np.float64) - background.astype(np.float64)
    profile = _profile(np.abs(diff).sum(axis=-1), centre)
    smooth = np.convolve(profile, np.ones(5) / 5, mode="same")
    fall = np.diff(smooth)
    radius = float(np.argmin(fall[10 : _PROFILE_PX - 10]) + 10)
    ring = halo_ring_px or radius
    halo = float(profile[int(1.15 * ring) : int(1.6 * ring)].mean())
    h, w = diff.shape[:2]
    yy, xx = np.mgrid[:h, :w]
    far = np.hypot(xx - centre[0], yy - centre[1]) > 3 * ring
    return Measured(radius, halo, float(diff[far].std()))


@dataclass(frozen=True)
class FrameCheck:
    """One real press beside its rendering."""

    index: int
    annotated_radius_px: float
    real: Measured
    rendered: Measured

    @property
    def radius_error(self) -> float:
        return self.rendered.radius_px / self.real.radius_px - 1.0

    @property
    def halo_error(self) -> float:
        return self.rendered.halo / self.real.halo - 1.0

    @property
    def noise_error(self) -> float:
        return self.rendered.noise / self.real.noise - 1.0


def validate(
    frames: list[int] | None = None,
    optics: OpticsConfig | None = None,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> list[FrameCheck]:
    """Render the chosen presses (default: all 48) and measure them beside the real ones; frame
    i's noise is drawn from ``seed + i``, so a frame measures the same alone or among others."""
    from gripforce.sim.contact import gel_dome

    pack = load_presses()
    n = len(pack.frames)
    chosen = list(range(n)) if frames is None else frames
    bad = [i for i in chosen if not 0 <= i < n]
    if bad:
        raise GripforceError(f"press frames {bad}: taxim's pack has frames 0..{n - 1}")
    optics = optics or OpticsConfig()
    renderer = TaximRenderer(optics)
    h, w = pack.background.shape[:2]
    gel = np.asarray(gel_dome(w, h))
    out = []
    no_offset = np.zeros((2, 3))
    for k, i in enumerate(chosen):
        rng = np.random.default_rng(seed + i)
        centre = (float(pack.centres_px[i][0]), float(pack.centres_px[i][1]))
        maps = np.stack(
            [press_height_map(centre, pack.radii_px[i], gel), np.full((h, w), NO_CONTACT_MM, np.float32)]
        )
        pressed, background = renderer.render(maps, no_offset, rng)
        real = measure(pack.frames[i], pack.background, centre)
        rendered = measure(pressed, background, centre, halo_ring_px=real.radius_px)
        out.append(FrameCheck(i, float(pack.radii_px[i]), real, rendered))
        if progress is not None:
            progress(k + 1, len(chosen))
    return out


def summary(checks: list[FrameCheck]) -> dict[str, float]:
    """Means over the frames: relative errors of radius, halo and noise, and the real and
    rendered background noise in grey levels."""
    if not checks:
        raise GripforceError("no press frames to summarise")
    return {
        "frames": len(checks),
        "radius_error_mean": float(np.mean([c.radius_error for c in checks])),
        "radius_error_std": float(np.std([c.radius_error for c in checks])),
        "halo_error_mean": float(np.mean([c.halo_error for c in checks])),
        "noise_real": float(np.mean([c.real.noise for c in checks])),
        "noise_rendered": float(np.mean([c.rendered.noise for c in checks])),
        "noise_error_mean": float(np.mean([c.noise_error for c in checks])),
    }
