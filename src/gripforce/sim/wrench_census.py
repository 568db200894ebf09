"""How well the closed shapes of :mod:`gripforce.wrench` follow the integrated limit surface.

Per grip (random poses of every surface on its campaign grid, at one grip force), the integrated
surface's intercept (:meth:`~gripforce.sim.wrench.LimitSurface.intercept`) along ``DIRECTIONS``
wrench directions is set beside each shape's: the ellipsoid through the three constrained pulls'
capacities (F_y, F_z, M_x about the closing axis), the ellipsoid moved to the friction centre
(n = 2), and the same with an exponent n fitted on the training parts' grips only (the one that
makes their largest error smallest), then scored on every part; the shape made from what the
pulls measure (:meth:`~gripforce.wrench.ApproxLimitSurface.from_pulls`) with its n and its torque
exponent m fitted the same way. With ``bounds``, two floors no shape of the family can beat on a
grip: half the surface's own asymmetry (the intercept along w against the one along -w; every
shape of :mod:`gripforce.wrench` is centrally symmetric about its centre) and the error of the
superellipsoid fitted to that grip's own surface, all six numbers free. With ``contact_map``, the
shape of another kind: the surface computed from both jaws' indentation maps
(:class:`~gripforce.contact_map.ContactMapSurface`), weighted to the three true pulls, at the
physics grid and at each of :data:`MAP_SIZES`; with ``from_frames`` too, that surface from the
maps a rig would have, from each grip's frames at each of :data:`MAP_SIZES`
(:class:`~gripforce.sim.frame_maps.FrameMaps`). The closed forms of circular patches come first
(:func:`closed_forms`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gripforce.contact_map import ContactMapSurface, JawMap
from gripforce.limit_surface import LimitSurface, fibonacci_sphere
from gripforce.sim.config import SimConfig
from gripforce.sim.contact import Contact, GripMissError, PadGrid
from gripforce.sim.frame_maps import FrameMaps
from gripforce.sim.grip import GripPose, SimulatedGrip, simulate_grip
from gripforce.sim.shapes import PartSpec
from gripforce.sim.wrench import jaw_cells
from gripforce.wrench import FITTED_EXPONENT, ApproxLimitSurface

__all__ = [
    "DIRECTIONS",
    "MAP_SIZES",
    "EXPONENTS",
    "TORQUE_EXPONENTS",
    "best_superellipsoid",
    "contact_map_errors",
    "symmetric_floor",
    "GripShapeErrors",
    "closed_forms",
    "shape_errors",
    "wrench_census",
    "plot_slices",
]

DIRECTIONS = 40
"""Wrench directions per grip, spread evenly on the sphere in units where a torque of one
friction-weighted radius (:attr:`~gripforce.sim.wrench.LimitSurface.length_mm`) counts as a force:
20 and their reverses."""
EXPONENTS = tuple(round(1.5 + 0.05 * k, 2) for k in range(21))
"""The exponents n tried for the fitted shape: 1.5 to 2.5."""
TORQUE_EXPONENTS = tuple(round(1.5 + 0.1 * k, 1) for k in range(16))
"""The torque exponents m tried for the shape from the pulls: 1.5 to 3.0."""
MAP_SIZES: tuple[tuple[int, int], ...] = ((128, 96),)
"""Map sizes (w, h) the contact-map shape is also scored at, beside the physics grid: the demo's
stored frame (an R1.5's 640 x 480 shrunk five times)."""


def closed_forms(
    mu: float = 0.3, force_n: float = 40.0, radius_mm: float = 4.0
) -> list[dict[str, float | str]]:
    """The torque capacity of circular patches on a 300 x 300 grid over 10 mm, against the closed
    forms 2/3 mu N a (uniform pressure) and 3 pi / 16 mu N a (Hertzian)."""
    grid = PadGrid(300, 300, fov_mm=(10.0, 10.0))
    wy, wz = grid.coords()
    r = np.hypot(wy, wz)
    rows = []
    for name, profile, factor in (
        ("uniform", np.where(r < radius_mm, 1.0, 0.0), 2.0 / 3.0),
        ("Hertzian", np.sqrt(np.clip(1.0 - (r / radius_mm) ** 2, 0.0, None)), 3.0 * np.pi / 16.0),
    ):
        pen = profile * force_n / (profile.sum() * grid.cell_area_mm2)
        contact = Contact(float(pen.max()), pen, pen > 0, 1.0, grid.cell_area_mm2)
        ls = LimitSurface((jaw_cells(contact, wy, wz, None, mu, 0.0),))
        want = factor * mu * force_n * radius_mm
        got = ls.constrained("twist")
        rows.append(
            {
                "patch": name,
                "closed_form_nmm": want,
                "integrated_nmm": got,
                "error": got / want - 1.0,
                "pull_n": ls.constrained("z"),
                "mu_n": mu * force_n,
            }
        )
    return rows


@dataclass(frozen=True)
class GripShapeErrors:
    """One grip's intercepts and each shape's relative error along every direction."""

    part: str
    role: str
    face: str
    pose: tuple[float, float, float]
    capacities: tuple[float, float, float]
    """F_y (N), F_z (N), M_x (N m): the constrained pulls."""
    centre_mm: tuple[float, float]
    ellipsoid: np.ndarray
    centred: np.ndarray
    """Shape (DIRECTIONS,): the moved ellipsoid's error, intercept / integrated - 1."""
    by_exponent: np.ndarray
    """Shape (len(EXPONENTS), DIRECTIONS): the moved shape's error at each exponent."""
    from_pulls: np.ndarray
    """Shape (len(EXPONENTS), len(TORQUE_EXPONENTS), DIRECTIONS): at each n and m, the error of
    the shape made from what the pulls measure (:meth:`ApproxLimitSurface.from_pulls`); NaN
    where they are not of one contact there."""
    symmetric_floor: float | None = None
    """With bounds: the least largest error any centrally symmetric shape has on this grip."""
    best_fit: float | None = None
    """With bounds: the largest error of the superellipsoid fitted to this grip's own surface."""
    contact_map: dict[str, np.ndarray] | None = None
    """With contact_map: per map size ("physics", "128x96", ...), the error of the surface from
    the jaws' indentation maps (:func:`contact_map_errors`), shape (DIRECTIONS,)."""


def contact_map_errors(
    grip: SimulatedGrip,
    ls: LimitSurface,
    sizes: Iterable[tuple[int, int]] = MAP_SIZES,
    directions: int = DIRECTIONS,
    truth: np.ndarray | None = None,
    frames: Iterable[FrameMaps] = (),
    rng: np.random.Generator | None = None,
) -> dict[str, np.ndarray]:
    """The error along the census's directions of the surface computed from ``grip``'s two
    indentation maps, weighted to its three true pulls (``ls``'s), at the physics grid
    ("physics") and area-averaged to each of ``sizes`` ("WxH"), and from each of ``frames``'
    maps ("frames WxH", the frames' noise drawn from ``rng``). ``truth`` as for
    :func:`symmetric_floor`."""
    dirs, truth = _truth(ls, directions, truth)
    caps = ls.capacities()
    maps = grip.contact_maps()
    sources: list[tuple[str, tuple[JawMap, ...]]] = [("physics", maps)]
    sources += [(f"{w}x{h}", tuple(m.resized((w, h)) for m in maps)) for w, h in sizes]
    for made in frames:
        sources.append((f"frames {made.size[0]}x{made.size[1]}", made(grip, rng or np.random.default_rng(0))))
    out = {}
    for key, jaws in sources:
        shape = ContactMapSurface.fit(jaws, caps.f_y_n, caps.f_z_n, caps.m_x_nm).surface
        out[key] = np.array([shape.intercept(d) for d in dirs]) / truth - 1.0
    return out


def shape_errors(
    ls: LimitSurface, directions: int = DIRECTIONS, truth: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, ApproxLimitSurface]:
    """(ellipsoid, centred, by_exponent, from_pulls) errors of one integrated surface along
    ``directions`` wrench directions, as in :class:`GripShapeErrors`, and the centred shape at
    n = 2. ``truth`` as for :func:`symmetric_floor`."""
    # intercepts along the unit (N, N, N mm) directions
    dirs, truth = _truth(ls, directions, truth)
    unit_nm = dirs / np.linalg.norm(dirs, axis=1, keepdims=True) * np.array([1.0, 1.0, 1e-3])
    approx = ls.approximation()
    m_x = ls.constrained("twist") / 1000.0
    plain = ApproxLimitSurface(f_y_n=approx.f_y_n, f_z_n=approx.f_z_n, m_c_nm=m_x)
    ellipsoid = 1.0 / plain.load(unit_nm) / truth - 1.0
    centred = 1.0 / approx.load(unit_nm) / truth - 1.0
    by_exponent = np.stack(
        [1.0 / approx.model_copy(update={"exponent": n}).load(unit_nm) / truth - 1.0 for n in EXPONENTS]
    )
    levers = (approx.y_c_mm, -approx.z_c_mm)  # the z and y pulls' levers are the centre, by its definition
    from_pulls = np.full((len(EXPONENTS), len(TORQUE_EXPONENTS), len(dirs)), np.nan)
    for k, n in enumerate(EXPONENTS):
        for j, m in enumerate(TORQUE_EXPONENTS):
            try:
                measured = ApproxLimitSurface.from_pulls(
                    approx.f_y_n, approx.f_z_n, m_x, *levers, exponent=n, torque_exponent=m
                )
            except ValueError:
                continue
            from_pulls[k, j] = 1.0 / measured.load(unit_nm) / truth - 1.0
    return ellipsoid, centred, by_exponent, from_pulls, approx


def _truth(
    ls: LimitSurface, directions: int, truth: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The census's wrench directions for ``ls``, (directions, 3) in N, N, N mm, and the
    integrated intercepts along them (``truth`` where already found). The directions lie evenly
    on the sphere where a torque of one friction-weighted radius counts as a force, in opposite
    pairs (the first half, then its reverse; an odd count drops the last reverse)."""
    half = fibonacci_sphere((directions + 1) // 2)
    dirs = np.concatenate([half, -half])[:directions] * np.array([1.0, 1.0, ls.length_mm])
    return dirs, (np.array([ls.intercept(d) for d in dirs]) if truth is None else truth)


def symmetric_floor(ls: LimitSurface, directions: int = DIRECTIONS, truth: np.ndarray | None = None) -> float:
    """The least largest error a centrally symmetric shape can have on ``ls`` along the census's
    directions (an even count: opposite pairs). A shape with one intercept s along w and -w,
    against the true r+ and r-, errs by at least (r_max - r_min) / (r_max + r_min) there (s = 2
    r+ r- / (r+ + r-)). ``truth``: the intercepts along the directions, where already found."""
    if directions % 2:
        raise ValueError(f"directions = {directions}: the floor takes opposite pairs, an even count")
    _, truth = _truth(ls, directions, truth)
    plus, minus = truth[: directions // 2], truth[directions // 2 :]
    return float(np.max(np.abs(plus - minus) / (plus + minus)))


def best_superellipsoid(
    ls: LimitSurface,
    approx: ApproxLimitSurface,
    directions: int = DIRECTIONS,
    truth: np.ndarray | None = None,
) -> tuple[float, ApproxLimitSurface]:
    """The shape of :class:`ApproxLimitSurface` whose largest error along the census's directions
    on ``ls`` is smallest, all six numbers free (F_y, F_z, M_c on a log scale, the centre, n in
    1..4): Nelder-Mead on that largest error from ``approx`` at the fitted n, restarted twice.
    ``truth`` as for :func:`symmetric_floor`. Returns (its largest error, the shape)."""
    from scipy.optimize import minimize

    dirs, truth = _truth(ls, directions, truth)
    unit_nm = dirs / np.linalg.norm(dirs, axis=1, keepdims=True) * np.array([1.0, 1.0, 1e-3])

    def shape(x: np.ndarray) -> ApproxLimitSurface:
        return ApproxLimitSurface(
            f_y_n=float(np.exp(x[0])),
            f_z_n=float(np.exp(x[1])),
            m_c_nm=float(np.exp(x[2])),
            y_c_mm=float(x[3]),
            z_c_mm=float(x[4]),
            exponent=float(np.clip(x[5], 1.0, 4.0)),
        )

    def worst(x: np.ndarray) -> float:
        return float(np.abs(1.0 / shape(x).load(unit_nm) / truth - 1.0).max())

    x = np.log([approx.f_y_n, approx.f_z_n, approx.m_c_nm]).tolist()
    x = np.array([*x, approx.y_c_mm, approx.z_c_mm, FITTED_EXPONENT])
    for _ in range(3):
        x = minimize(
            worst, x, method="Nelder-Mead", options={"maxiter": 4000, "xatol": 1e-5, "fatol": 1e-7}
        ).x
    return worst(x), shape(x)


def _fitted_pair(train: list[GripShapeErrors]) -> tuple[int, int]:
    """The (n, m) indices whose largest error over the training grips is smallest, among those
    that make every training grip's shape."""
    worst = np.full((len(EXPONENTS), len(TORQUE_EXPONENTS)), np.inf)
    for k in range(len(EXPONENTS)):
        for j in range(len(TORQUE_EXPONENTS)):
            errors = [g.from_pulls[k, j] for g in train]
            if not any(np.isnan(e).any() for e in errors):
                worst[k, j] = max(np.abs(e).max() for e in errors)
    k, j = np.unravel_index(int(np.argmin(worst)), worst.shape)
    return int(k), int(j)


def _median(errors: Iterable[np.ndarray]) -> float | None:
    """The median size of the errors over the grips whose shape could be made."""
    made = [np.abs(e) for e in errors if not np.isnan(e).any()]
    return float(np.median(np.concatenate(made))) if made else None


def _worst(errors: Iterable[np.ndarray], signed: bool = False) -> float | None:
    """The largest error (or overestimate, ``signed``) over the grips whose shape could be made."""
    made = [e for e in errors if not np.isnan(e).any()]
    if not made:
        return None
    return float(max(e.max() if signed else np.abs(e).max() for e in made))


def _per_map(grips: list[GripShapeErrors], signed: bool) -> dict[str, float]:
    """The contact-map shape's largest error (or overestimate) over ``grips``, per map size."""
    keys = grips[0].contact_map or {}
    return {
        k: float(max(g.contact_map[k].max() if signed else np.abs(g.contact_map[k]).max() for g in grips))
        for k in keys
    }


def wrench_census(
    parts: dict[str, PartSpec],
    per_surface: int = 3,
    grip_force_n: float = 40.0,
    seed: int = 0,
    cfg: SimConfig | None = None,
    progress: Callable[[int], None] | None = None,
    bounds: bool = False,
    contact_map: bool = False,
    from_frames: bool = False,
) -> dict[str, object]:
    """Every part surface's ``per_surface`` random grid poses: each shape's largest error per part,
    the exponents fitted on the training parts, and the closed forms; with ``bounds``, each part's
    floors (:func:`symmetric_floor`, :func:`best_superellipsoid`; twice the time); with
    ``contact_map``, the surface from the indentation maps (:func:`contact_map_errors`; five
    times the time), and with ``from_frames`` also from the maps of the grips' frames at each
    of :data:`MAP_SIZES` (:class:`~gripforce.sim.frame_maps.FrameMaps`)."""
    cfg = cfg or SimConfig()
    rng = np.random.default_rng(seed)
    frames = [FrameMaps(cfg, size, seed) for size in MAP_SIZES] if contact_map and from_frames else []
    frame_rng = np.random.default_rng([seed, 1])  # the frames' noise: the grips' draws stay as they were
    grips: list[GripShapeErrors] = []
    for name, part in parts.items():
        for face, pr in part.faces.items():
            ys, zs, ts = pr.grid()
            for _ in range(per_surface):
                pose = GripPose(float(rng.choice(ys)), float(rng.choice(zs)), float(rng.choice(ts)))
                try:
                    grip = simulate_grip(part, face, pose, grip_force_n, cfg, rng)
                except GripMissError:
                    if progress:
                        progress(1)
                    continue
                ls = grip.limit_surface()
                _, truth = _truth(ls, DIRECTIONS)
                ellipsoid, centred, by_exponent, from_pulls, approx = shape_errors(ls, truth=truth)
                grips.append(
                    GripShapeErrors(
                        name,
                        part.role,
                        face,
                        (pose.y_mm, pose.z_mm, pose.theta_deg),
                        (approx.f_y_n, approx.f_z_n, ls.constrained("twist") / 1000.0),
                        (approx.y_c_mm, approx.z_c_mm),
                        ellipsoid,
                        centred,
                        by_exponent,
                        from_pulls,
                        symmetric_floor(ls, truth=truth) if bounds else None,
                        best_superellipsoid(ls, approx, truth=truth)[0] if bounds else None,
                        (
                            contact_map_errors(grip, ls, truth=truth, frames=frames, rng=frame_rng)
                            if contact_map
                            else None
                        ),
                    )
                )
                if progress:
                    progress(1)
    train = [g for g in grips if g.role == "train"] or grips
    worst_train = np.array(
        [max(np.abs(g.by_exponent[k]).max() for g in train) for k in range(len(EXPONENTS))]
    )
    k_best = int(np.argmin(worst_train))
    k_fp, j_fp = _fitted_pair(train)
    per_part: dict[str, dict[str, object]] = {}
    for name in parts:
        mine = [g for g in grips if g.part == name]
        if not mine:
            continue
        per_part[name] = {
            "role": parts[name].role,
            "grips": len(mine),
            "ellipsoid_max": float(max(np.abs(g.ellipsoid).max() for g in mine)),
            "centred_max": float(max(np.abs(g.centred).max() for g in mine)),
            "fitted_max": float(max(np.abs(g.by_exponent[k_best]).max() for g in mine)),
            "fitted_median": float(np.median(np.concatenate([np.abs(g.by_exponent[k_best]) for g in mine]))),
            "fitted_outside": float(max(g.by_exponent[k_best].max() for g in mine)),
            "from_pulls_max": _worst(g.from_pulls[k_fp, j_fp] for g in mine),
            "from_pulls_median": _median(g.from_pulls[k_fp, j_fp] for g in mine),
            "from_pulls_outside": _worst((g.from_pulls[k_fp, j_fp] for g in mine), signed=True),
            "from_pulls_failed": sum(bool(np.isnan(g.from_pulls[k_fp, j_fp]).any()) for g in mine),
            "symmetric_floor_max": max(g.symmetric_floor for g in mine) if bounds else None,
            "best_fit_max": max(g.best_fit for g in mine) if bounds else None,
            "contact_map_max": _per_map(mine, signed=False) if contact_map else None,
            "contact_map_outside": _per_map(mine, signed=True) if contact_map else None,
        }
    return {
        "closed_forms": closed_forms(),
        "grip_force_n": grip_force_n,
        "per_surface": per_surface,
        "directions": DIRECTIONS,
        "exponent": EXPONENTS[k_best],
        "from_pulls_exponent": EXPONENTS[k_fp],
        "torque_exponent": TORQUE_EXPONENTS[j_fp],
        "from_pulls_train_outside": _worst((g.from_pulls[k_fp, j_fp] for g in train), signed=True),
        "exponent_fitted_on": sorted({g.part for g in train}),
        "parts": per_part,
        "grips": [
            {
                "part": g.part,
                "face": g.face,
                "pose": g.pose,
                "capacities": g.capacities,
                "centre_mm": g.centre_mm,
                "ellipsoid_max": float(np.abs(g.ellipsoid).max()),
                "centred_max": float(np.abs(g.centred).max()),
                "fitted_max": float(np.abs(g.by_exponent[k_best]).max()),
                "from_pulls_max": _worst([g.from_pulls[k_fp, j_fp]]),
                "symmetric_floor": g.symmetric_floor,
                "best_fit": g.best_fit,
                "contact_map_max": (
                    {k: float(np.abs(e).max()) for k, e in g.contact_map.items()} if g.contact_map else None
                ),
            }
            for g in grips
        ],
    }


def plot_slices(
    ls: LimitSurface, approx: ApproxLimitSurface, out: Path, title: str, points: int = 72
) -> Path:
    """Two slices of a grip's limit surface, the integrated one beside the closed shape: (f_y,
    f_z) with no torque, and (f_z, m_x) with no f_y; PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    angles = np.linspace(0.0, 2.0 * np.pi, points, endpoint=False)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.8))
    length = ls.length_mm
    for ax, (i, j), labels in (
        (axes[0], (0, 1), ("f_y (N)", "f_z (N)")),
        (axes[1], (1, 2), ("f_z (N)", f"m_x / {length:.1f} mm (N)")),
    ):
        dirs = np.zeros((points, 3))
        dirs[:, i], dirs[:, j] = np.cos(angles), np.sin(angles)
        scaled = dirs * np.array([1.0, 1.0, length])  # a torque of one length counts as a force
        truth = np.array([ls.intercept(d) for d in scaled])
        unit = scaled / np.linalg.norm(scaled, axis=1, keepdims=True)
        shape = 1.0 / approx.load(unit * np.array([1.0, 1.0, 1e-3]))
        for radius, style, name in (
            (truth, "-", "integrated"),
            (shape, "--", f"closed shape, n = {approx.exponent:g}"),
        ):
            pts = unit * radius[:, None] / np.array([1.0, 1.0, length])
            ax.plot(np.append(pts[:, i], pts[0, i]), np.append(pts[:, j], pts[0, j]), style, label=name)
        ax.axhline(0, color="0.8", lw=0.8)
        ax.axvline(0, color="0.8", lw=0.8)
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        ax.set_aspect("equal")
    axes[0].legend(loc="lower left")
    fig.suptitle(title)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
