"""The renderer against real frames: taxim's calibration packs ship real frames of a ball
pressed into the gel (48 for the R1.5, 24 for the Mini), each with its contact centre and
radius annotated, and the real background frame. Each press is rendered at its annotated centre
and depth (the exact spherical cap through the annotated contact circle, on the calibration's
gel) and one detector measures real and rendered frames alike:

- contact radius: the radius of the steepest fall of the radially averaged difference from the
  background frame (the contact's rim), reported per depth bin;
- halo: the mean difference in the ring from 1.15 to 1.6 times the real frame's contact radius
  (the gel's deformation around the contact);
- background noise at two scales (:func:`gripforce.sim.noise.noise_scales`: after a 3 x 3
  high-pass, and after a 9 x 9 low-pass), per channel, farther than three contact radii from
  the centre.

The rendered frame is compared with a rendered background frame carrying its own noise, as the
real frame is with the real background frame (two noisy frames either way). The sensor's noise
model is fitted on the even presses (``gripforce sim fit-noise``); the noise figures of
:func:`summary` are those of the odd ones, which the fit never saw.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import numpy as np

from gripforce.errors import GripforceError
from gripforce.photometric import BallPress, cap_depth_mm
from gripforce.sensors import SENSORS, NoiseModel, SensorSpec
from gripforce.sim.config import OpticsConfig
from gripforce.sim.contact import NO_CONTACT_MM
from gripforce.sim.noise import NoiseScales, fit_noise, noise_scales
from gripforce.sim.render import TaximRenderer
from gripforce.sim.unit import SensorUnit

__all__ = [
    "DEPTH_BINS",
    "depth_bins",
    "FrameCheck",
    "Measured",
    "PressFrames",
    "load_presses",
    "press_height_map",
    "measure",
    "validate",
    "plot_presses",
    "summary",
    "fit_sensor_noise",
    "ball_presses",
]

_PROFILE_PX = 200
_R15 = SENSORS["gelsight_r15"]


@dataclass(frozen=True)
class PressFrames:
    """The real presses of a sensor's calibration pack (BGR uint8 frames, as shipped)."""

    sensor: SensorSpec
    background: np.ndarray
    frames: np.ndarray
    centres_px: np.ndarray
    radii_px: np.ndarray

    @property
    def mm_per_px(self) -> float:
        return self.sensor.mm_per_px(self.background.shape[1])

    def depth_mm(self, i: int) -> float:
        """The annotated press's depth: the cap of the ball through its contact circle."""
        assert self.sensor.ball_radius_mm is not None
        return cap_depth_mm(self.radii_px[i] * self.mm_per_px, self.sensor.ball_radius_mm)


def load_presses(sensor: SensorSpec = _R15, path: Path | None = None) -> PressFrames:
    """The sensor's ``dataPack.npz`` (or another pack of taxim's format at ``path``, of a unit
    of that sensor): the background frame, the ball presses, their annotations."""
    path = path or sensor.calibration_dir() / "dataPack.npz"
    try:
        pack = np.load(path, allow_pickle=False)
        return PressFrames(
            sensor,
            pack["f0"],
            pack["imgs"],
            pack["touch_center"].astype(float),
            pack["touch_radius"].astype(float),
        )
    except (OSError, KeyError, ValueError) as exc:
        raise GripforceError(f"{path}: not taxim's calibration pack ({exc})") from None


def press_height_map(
    centre_px: tuple[float, float], radius_px: float, gel_mm: np.ndarray, sensor: SensorSpec = _R15
) -> np.ndarray:
    """The ball's surface in taxim's convention (mm from the gel's top, negative towards the
    camera), pressed so that it cuts the local gel surface in the annotated contact circle:
    the exact spherical cap, depth R - sqrt(R^2 - a^2)."""
    assert sensor.ball_radius_mm is not None
    h, w = gel_mm.shape
    mm = sensor.mm_per_px(w)
    yy, xx = np.mgrid[:h, :w]
    cx, cy = centre_px
    r = np.hypot(xx - cx, yy - cy) * mm
    R = sensor.ball_radius_mm
    depth = cap_depth_mm(radius_px * mm, R)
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
    noise: NoiseScales


def far_mask(shape: tuple[int, ...], centre: tuple[float, float], radius_px: float) -> np.ndarray:
    """Where a frame shows the background only: farther than three contact radii from the centre."""
    h, w = shape[:2]
    yy, xx = np.mgrid[:h, :w]
    return np.hypot(xx - centre[0], yy - centre[1]) > 3 * radius_px


def measure(
    frame: np.ndarray,
    background: np.ndarray,
    centre: tuple[float, float],
    halo_ring_px: float | None = None,
    contact_px: float = 0.0,
) -> Measured:
    """The detector: contact radius, halo and background noise of one frame against its
    background (both uint8, same channel order). The halo ring is placed at ``halo_ring_px``
    (default: this frame's own contact radius); the noise is measured farther than three times
    the larger of that and ``contact_px`` (the annotated contact radius) from the centre."""
    diff = frame.astype(np.float64) - background.astype(np.float64)
    profile = _profile(np.abs(diff).sum(axis=-1), centre)
    smooth = np.convolve(profile, np.ones(5) / 5, mode="same")
    fall = np.diff(smooth)
    radius = float(np.argmin(fall[10 : _PROFILE_PX - 10]) + 10)
    ring = halo_ring_px or radius
    halo = float(profile[int(1.15 * ring) : int(1.6 * ring)].mean())
    return Measured(radius, halo, noise_scales(diff, far_mask(diff.shape, centre, max(ring, contact_px))))


@dataclass(frozen=True)
class FrameCheck:
    """One real press beside its rendering."""

    index: int
    annotated_radius_px: float
    depth_mm: float
    real: Measured
    rendered: Measured

    @property
    def radius_error(self) -> float:
        return self.rendered.radius_px / self.real.radius_px - 1.0

    @property
    def halo_error(self) -> float:
        return self.rendered.halo / self.real.halo - 1.0


class _PressRenderer:
    """Renders the presses of one pack beside their rendered background frame."""

    def __init__(self, pack: PressFrames, optics: OpticsConfig) -> None:
        from gripforce.sim.contact import gel_dome

        self.pack = pack
        self.renderer = TaximRenderer(optics, pack.sensor)
        h, w = pack.background.shape[:2]
        self.gel = np.asarray(gel_dome(w, h, pack.sensor))

    def centre(self, i: int) -> tuple[float, float]:
        return (float(self.pack.centres_px[i][0]), float(self.pack.centres_px[i][1]))

    def render(self, i: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """Press i and a background frame, each with its own noise drawn from ``seed + i``
        (uint8 RGB: the pack's own frames are BGR; the measures sum over channels)."""
        pack = self.pack
        h, w = pack.background.shape[:2]
        maps = np.stack(
            [
                press_height_map(self.centre(i), pack.radii_px[i], self.gel, pack.sensor),
                np.full((h, w), NO_CONTACT_MM, np.float32),
            ]
        )
        plain = [SensorUnit((0.0, 0.0, 0.0))] * 2  # the calibration's unit, no offset
        pressed, background = self.renderer.render(maps, plain, np.random.default_rng(seed + i))
        return pressed, background


def validate(
    frames: list[int] | None = None,
    optics: OpticsConfig | None = None,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    sensor: SensorSpec = _R15,
) -> list[FrameCheck]:
    """Render the chosen presses of ``sensor``'s pack (default: all) and measure them beside the
    real ones; frame i's noise is drawn from ``seed + i``, so a frame measures the same alone or
    among others."""
    pack = load_presses(sensor)
    chosen = _chosen(pack, frames)
    presses = _PressRenderer(pack, optics or OpticsConfig())
    out = []
    for k, i in enumerate(chosen):
        centre = presses.centre(i)
        pressed, background = presses.render(i, seed)
        real = measure(pack.frames[i], pack.background, centre, contact_px=pack.radii_px[i])
        rendered = measure(
            pressed, background, centre, halo_ring_px=real.radius_px, contact_px=pack.radii_px[i]
        )
        out.append(FrameCheck(i, float(pack.radii_px[i]), pack.depth_mm(i), real, rendered))
        if progress is not None:
            progress(k + 1, len(chosen))
    return out


def _chosen(pack: PressFrames, frames: list[int] | None) -> list[int]:
    n = len(pack.frames)
    chosen = list(range(n)) if frames is None else frames
    bad = [i for i in chosen if not 0 <= i < n]
    if bad:
        raise GripforceError(f"press frames {bad}: taxim's {pack.sensor.title} pack has frames 0..{n - 1}")
    return chosen


def plot_presses(
    checks: list[FrameCheck],
    out: Path,
    optics: OpticsConfig | None = None,
    seed: int = 0,
    sensor: SensorSpec = _R15,
) -> Path:
    """One press per depth bin (the one nearest the bin's median depth) as the real frame, its
    rendering and the radial profiles of both frames' difference from their background, with
    the annotated radius and each frame's detected rim marked; PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not checks:
        raise GripforceError("no press frames to plot")
    pack = load_presses(sensor)
    presses = _PressRenderer(pack, optics or OpticsConfig())
    shown = []
    for group in depth_bins(checks):
        middle = float(np.median([c.depth_mm for c in group]))
        shown.append(min(group, key=lambda c: abs(c.depth_mm - middle)))
    fig, axes = plt.subplots(len(shown), 3, figsize=(11, 3.4 * len(shown)), squeeze=False)
    for row, c in zip(axes, shown, strict=True):
        centre = presses.centre(c.index)
        pressed, background = presses.render(c.index, seed)
        half = int(3 * c.annotated_radius_px)
        x0, y0 = max(int(centre[0]) - half, 0), max(int(centre[1]) - half, 0)
        # the pack's frames are BGR, the renderer's RGB
        for ax, frame, name in (
            (row[0], pack.frames[c.index][..., ::-1], "real"),
            (row[1], pressed, "rendered"),
        ):
            ax.imshow(frame[y0 : y0 + 2 * half, x0 : x0 + 2 * half])
            ax.set_title(f"press {c.index}, {name} (depth {c.depth_mm:.2f} mm)", fontsize=9)
            ax.axis("off")
        for frame, bg, name, colour, rim in (
            (pack.frames[c.index], pack.background, "real", "k", c.real.radius_px),
            (pressed, background, "rendered", "tab:red", c.rendered.radius_px),
        ):
            diff = np.abs(frame.astype(np.float64) - bg.astype(np.float64)).sum(axis=-1)
            row[2].plot(_profile(diff, centre), color=colour, label=f"{name} (rim {rim:.0f} px)")
            row[2].axvline(rim, color=colour, ls=":")
        row[2].axvline(c.annotated_radius_px, color="tab:blue", ls="--", label="annotated radius")
        row[2].set_xlabel("distance from the centre (px)")
        row[2].set_ylabel("|frame - background|, RGB summed")
        row[2].legend(fontsize=8)
    fig.suptitle(f"{sensor.title}: taxim's real ball presses and their rendering", fontsize=11)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


DEPTH_BINS = 3
"""The presses are split into this many depth bins of equal count."""

T = TypeVar("T")


def _depth_of(check: FrameCheck) -> float:
    return check.depth_mm


def depth_bins(items: Sequence[T], depth: Callable[[T], float] = _depth_of) -> list[list[T]]:
    """``items`` by depth (default: a :class:`FrameCheck`'s ``depth_mm``), split into
    :data:`DEPTH_BINS` bins of equal count (fewer where there are fewer items)."""
    ordered = sorted(items, key=depth)
    return [
        [ordered[i] for i in part]
        for part in np.array_split(np.arange(len(ordered)), min(DEPTH_BINS, len(ordered)))
    ]


def _rel(a: float, b: float) -> float:
    return a / b - 1.0


def summary(checks: list[FrameCheck]) -> dict[str, object]:
    """The radius error per depth bin (the median over its presses: the detector misses a real
    rim now and then; beside it the real radii's press-to-press spread, std over mean, and the
    median over the bin's even and its odd presses apart, which says how well the bin's presses
    pin the real radius down) and overall, the halo error, and the background noise at both scales,
    real and rendered in grey levels, on the odd presses (the noise fit's held-out half; all
    presses where only even ones were chosen)."""
    if not checks:
        raise GripforceError("no press frames to summarise")
    bins = []
    for group in depth_bins(checks):
        errors = [c.radius_error for c in group]
        real_radii = [c.real.radius_px for c in group]
        halves = {
            f"radius_error_median_{name}": (
                float(np.median([c.radius_error for c in half])) if half else None
            )
            for name, half in (
                ("even", [c for c in group if c.index % 2 == 0]),
                ("odd", [c for c in group if c.index % 2 == 1]),
            )
        }
        bins.append(
            {
                "depth_mm": [group[0].depth_mm, group[-1].depth_mm],
                "frames": len(group),
                "radius_real_px": float(np.mean(real_radii)),
                "radius_real_spread": float(np.std(real_radii) / np.mean(real_radii)),
                "radius_rendered_px": float(np.mean([c.rendered.radius_px for c in group])),
                "radius_error_median": float(np.median(errors)),
                **halves,
            }
        )
    held_out = [c for c in checks if c.index % 2 == 1] or checks
    noise = {}
    for scale in ("fine", "coarse"):
        real = float(np.mean([getattr(c.real.noise, scale) for c in held_out]))
        rendered = float(np.mean([getattr(c.rendered.noise, scale) for c in held_out]))
        noise[scale] = {"real": real, "rendered": rendered, "error": _rel(rendered, real)}
    return {
        "frames": len(checks),
        "noise_frames": len(held_out),
        "radius_error_mean": float(np.mean([c.radius_error for c in checks])),
        "radius_error_std": float(np.std([c.radius_error for c in checks])),
        "radius_bins": bins,
        "halo_error_mean": float(np.mean([c.halo_error for c in checks])),
        "noise": noise,
    }


def fit_sensor_noise(sensor: SensorSpec, seed: int = 0) -> tuple[NoiseModel, NoiseScales, NoiseScales]:
    """Fit ``sensor``'s noise model on the even presses of its pack (their background regions,
    measured as :func:`measure` does): the model, the real measure and the model's own."""
    pack = load_presses(sensor)
    even = range(0, len(pack.frames), 2)
    scales, mask = [], None
    for i in even:
        centre = (float(pack.centres_px[i][0]), float(pack.centres_px[i][1]))
        m = measure(pack.frames[i], pack.background, centre, contact_px=pack.radii_px[i])
        scales.append(m.noise)
        if mask is None:
            mask = far_mask(pack.background.shape, centre, max(m.radius_px, pack.radii_px[i]))
    real = NoiseScales(
        *(float(np.mean([getattr(s, k) for s in scales])) for k in ("fine", "coarse", "total"))
    )
    assert mask is not None
    model, own = fit_noise(real, pack.background.shape[:2], mask, seed)
    return model, real, own


def ball_presses(
    sensor: SensorSpec,
    size: tuple[int, int],
    source: str = "simulated",
    frames: Sequence[int] | None = None,
    optics: OpticsConfig | None = None,
    seed: int = 0,
    pack_path: Path | None = None,
) -> list[BallPress]:
    """The presses of ``sensor``'s pack at ``size`` (w, h) as depth-calibration presses
    (:mod:`gripforce.photometric`): ``real``, the pack's own frames area-averaged to ``size``;
    ``simulated``, the simulated sensor's rendering of the same presses there (each at its
    annotated centre and depth, with a background frame of its own noise, as
    :func:`validate` renders them). Chosen by index (default: all). ``pack_path``: another pack of
    taxim's format, of a unit of ``sensor`` (real presses only)."""
    import cv2

    from gripforce.sim.contact import gel_dome

    if source not in ("real", "simulated"):
        raise GripforceError(f"ball presses: source {source!r} is not 'real' or 'simulated'")
    if pack_path is not None and source != "real":
        raise GripforceError("ball presses: a pack of your own holds real presses (source 'real')")
    pack = load_presses(sensor, pack_path)
    chosen = _chosen(pack, list(frames) if frames is not None else None)
    w, h = size
    s = w / pack.background.shape[1]
    mm = sensor.mm_per_px(w)
    assert sensor.ball_radius_mm is not None

    def small(img: np.ndarray) -> np.ndarray:
        return cv2.resize(img[..., ::-1], (w, h), interpolation=cv2.INTER_AREA)  # BGR -> RGB

    renderer = TaximRenderer(optics or OpticsConfig(), sensor) if source == "simulated" else None
    gel = np.asarray(gel_dome(w, h, sensor)) if renderer is not None else None
    out = []
    for i in chosen:
        centre = (float(pack.centres_px[i][0]) * s, float(pack.centres_px[i][1]) * s)
        radius = float(pack.radii_px[i]) * s
        if renderer is None or gel is None:
            frame, background = small(pack.frames[i]), small(pack.background)
        else:
            maps = np.stack(
                [press_height_map(centre, radius, gel, sensor), np.full((h, w), NO_CONTACT_MM, np.float32)]
            )
            plain = [SensorUnit((0.0, 0.0, 0.0))] * 2
            frame, background = renderer.render(maps, plain, np.random.default_rng(seed + i))
        out.append(BallPress(frame, background, centre, radius, sensor.ball_radius_mm, mm))
    return out
