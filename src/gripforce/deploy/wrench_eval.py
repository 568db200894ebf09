"""The wrench decision scored against the simulated grips' integrated limit surfaces.

For each sampled unseen-part grip of a simulated dataset, the simulator solves the grip again
(the trial's own seed, so its z capacity is the recorded ``true_slip_force_n``, checked) and
integrates its limit surface (:mod:`gripforce.limit_surface`). Along ``directions`` wrench
directions per grip, the decision's safe intercept (how far along the direction it would still
PROCEED, :mod:`gripforce.deploy.wrench_decision`) is set beside the true intercept. A safe
intercept beyond the true one is a wrench the decision would PROCEED with and the grip would not
carry. The same rule is scored on capacities from four sources, on the same grips and
directions: the three runs; the training mean and a line in F_G per component (each with
its interval, 2 times its residual's std on the training trials of the run's dataset); and
the true capacities (the rule's own cost, no model error). Given the two lever runs, two more:
the three runs with the centre in the levers' intervals, and the true capacities at the true
centre (the shape's own cost). With ``contact_map``, two more of another shape: the surface
computed from the grip's two indentation maps (:mod:`gripforce.contact_map`; the simulator's
maps at the dataset's frame size, what a perfect depth reconstruction of the frames would give)
weighted to the runs' lower ends, and to the true capacities; it needs no centre, the maps place
the contact. With ``from_frames`` too, that surface from the maps a rig would have: each grip's
frames rendered again and turned into depth by photometric stereo
(:class:`~gripforce.sim.frame_maps.FrameMaps`), shrunk by
:data:`~gripforce.photometric.FRAME_MAP_MARGIN`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gripforce.baselines import GripFeatures, fit_predict
from gripforce.contact_map import MAP_MARGIN, ContactMapSurface, JawMap
from gripforce.data.cache import trial_lever
from gripforce.deploy.wrench_decision import COMPONENTS, LEVERS, WrenchPredictor, WrenchRule, safe_surfaces
from gripforce.errors import GripforceError
from gripforce.limit_surface import fibonacci_sphere
from gripforce.metrics import INTERVAL_K_SIGMA
from gripforce.photometric import FRAME_MAP_MARGIN
from gripforce.runs import Run

__all__ = [
    "FRAME_SOURCES",
    "MAP_SOURCES",
    "SOURCE_NAMES",
    "SOURCES",
    "WrenchScore",
    "evaluate_wrench",
    "plot_ratios",
    "safe_intercepts",
    "safe_map_intercepts",
]

SOURCE_NAMES = {
    "models": "the three runs",
    "models_levers": "the runs and their levers",
    "constant": "the training mean",
    "fg_line": "a line in F_G",
    "truth": "the true capacities",
    "truth_centre": "and the true centre",
    "models_map": "the three runs on the contact maps",
    "truth_map": "the true capacities on the contact maps",
    "models_frames": "the three runs on the frames' maps",
    "truth_frames": "the true capacities on the frames' maps",
}
"""Where the capacities (and the centre) come from, in the order the table shows them, and how
tables and plots name each."""

SOURCES: tuple[str, ...] = tuple(SOURCE_NAMES)

LEVER_SOURCES = ("models_levers", "truth_centre")
"""The sources scored only where lever runs are given."""

MAP_SOURCES = ("models_map", "truth_map")
"""The sources scored only with ``contact_map``."""

FRAME_SOURCES = ("models_frames", "truth_frames")
"""The sources scored only with ``from_frames``."""

_UNITS = {"y": "N", "z": "N", "twist": "N m", "lever_z": "mm", "lever_y": "mm"}


@dataclass(frozen=True)
class WrenchScore:
    """How one source's decisions fall against the integrated surfaces."""

    source: str
    unsafe_share: float
    """Share of (grip, direction) where the safe intercept lies beyond the true one."""
    worst_over: float
    """The largest safe / true intercept less 1 (above 0: PROCEED on a wrench not carried)."""
    median_usable: float
    """The median safe / true intercept: how much of the true surface the decision permits."""
    nothing_share: float
    """Share of grips on which it permits no wrench at all (an interval at or below zero, or a
    centre where no torque is assured)."""


def safe_intercepts(
    low: tuple[float, float, float],
    rule: WrenchRule,
    wrenches: np.ndarray,
    box: tuple[tuple[float, float], tuple[float, float]] | None = None,
) -> np.ndarray:
    """How many times each of ``wrenches`` (D, 3; N, N, N m) the rule would still PROCEED with,
    on capacities whose lower ends are ``low`` and the centre in ``box`` (else the rule's disc):
    1 / ((1 + shape_margin) max over centres load), 0 where it permits nothing."""
    if not all(v > 0 for v in low):
        return np.zeros(len(wrenches))
    _, shapes = safe_surfaces(low, rule, box)
    if any(s is None for s in shapes):
        return np.zeros(len(wrenches))
    worst = np.max([s.load(wrenches) for s in shapes if s is not None], axis=0)
    return 1.0 / ((1.0 + rule.shape_margin) * worst)


def safe_map_intercepts(
    low: tuple[float, float, float], maps: tuple[JawMap, ...], dirs: np.ndarray, margin: float = MAP_MARGIN
) -> np.ndarray:
    """How far along each of ``dirs`` (D, 3; N, N, N mm) the surface from ``maps``, weighted to
    the lower ends ``low`` (F_y N, F_z N, M_x N m) and shrunk by ``margin``, still PROCEEDs, in
    multiples of the unit direction; 0 where a lower end is not above zero."""
    if not all(v > 0 for v in low):
        return np.zeros(len(dirs))
    surface = ContactMapSurface.fit(maps, *low).surface
    return np.array([surface.intercept(d) for d in dirs]) / (1.0 + margin)


def _training_labels(run: Path) -> tuple[GripFeatures, np.ndarray]:
    """The run's own dataset's labelled training trials along its direction: features and F_max
    (a lever run's: the levers its logs give, mm)."""
    from gripforce.data.store import Dataset

    folder = Run.open(run)
    record = folder.record
    split = record.config.get("train_split", "train")
    with Dataset.open(Path(record.dataset)) as ds:
        rows = [
            r for r in ds.trials(status="ok", split=split, pull=record.pull) if r.outcome.f_max_n is not None
        ]
        if record.target == "lever":
            levers = [trial_lever(ds, r) for r in rows]
            rows = [r for r, v in zip(rows, levers, strict=True) if v is not None]
            y = np.array([v for v in levers if v is not None], dtype=np.float64)
        else:
            y = np.array([r.outcome.f_max_n for r in rows], dtype=np.float64)
    if not rows:
        raise GripforceError(f"{run}: its dataset {record.dataset} has no labelled training trials left")
    x = GripFeatures(
        np.array([r.grip.grip_force_n for r in rows]),
        np.array([r.grip.face == "lateral" for r in rows]),
        np.array([r.grip.theta_deg for r in rows]),
    )
    return x, y


def _noise_floor(run: Path, data: Path, rows: list[Any], pull: str, lever: bool = False) -> float | None:
    """The label's RMSE against the simulated truth on the same grips pulled along ``pull``,
    found in ``data`` or else in the run's own dataset (None where neither holds them labelled);
    with ``lever``, the logs' levers against the contact's (``true_lever_mm``)."""
    from contextlib import ExitStack
    from dataclasses import replace

    from gripforce.data.store import Dataset
    from gripforce.errors import DatasetError

    errors = []
    own = Path(Run.open(run).record.dataset)
    with ExitStack() as stack:
        sources = [stack.enter_context(Dataset.open(p)) for p in dict.fromkeys([Path(data), own])]
        for r in rows:
            key = replace(r.grip, pull=pull).key
            for ds in sources:
                try:
                    row = ds.trial_of_key(key)
                except DatasetError:
                    continue
                o = row.outcome
                if lever:
                    read = trial_lever(ds, row) if o.label is not None else None
                    if read is not None and o.true_lever_mm is not None:
                        errors.append(read - o.true_lever_mm)
                elif o.f_max_n is not None and o.true_slip_force_n is not None and o.label is not None:
                    errors.append(o.f_max_n - o.true_slip_force_n)
                break
    return float(np.sqrt(np.mean(np.square(errors)))) if errors else None


def _baseline_low(name: str, x: GripFeatures, y: np.ndarray, at: GripFeatures) -> np.ndarray:
    """The baseline's interval lower ends for grips ``at``: its prediction less INTERVAL_K_SIGMA (2) times its
    residual's std on the training trials."""
    fitted = fit_predict(name, x, y, x)
    sigma = float(np.std(y - fitted))
    return fit_predict(name, x, y, at) - INTERVAL_K_SIGMA * sigma


def evaluate_wrench(
    runs: Mapping[str, str | Path],
    data: Path,
    rule: WrenchRule | None = None,
    grips: int = 100,
    directions: int = 20,
    seed: int = 0,
    split: str = "validation",
    progress: Callable[[int, int], None] | None = None,
    contact_map: bool = False,
    from_frames: bool = False,
) -> dict[str, Any]:
    """Score the wrench decision of the three ``runs`` (and the two lever runs, where ``runs``
    holds them) on ``grips`` sampled grips of ``data``'s ``split`` (a simulated dataset: its
    campaign is rebuilt to integrate each grip's surface); with ``contact_map``, the surface from
    the grips' indentation maps beside (:data:`MAP_SOURCES`; some five times the time), and with
    ``from_frames`` also from the maps of the grips' frames (:data:`FRAME_SOURCES`)."""
    from gripforce.data.store import Dataset
    from gripforce.experiment.open_rig import sim_world
    from gripforce.rig.base import GripPoseCommand
    from gripforce.training.fresh_grips import campaign_of

    rule = rule or WrenchRule()
    wp = WrenchPredictor.load(runs, "torch")
    with Dataset.open(data) as ds:
        meta = ds.meta
        rows = [r for r in ds.trials(split=split, pull="z") if r.outcome.true_slip_force_n is not None]
        if not rows:
            raise GripforceError(f"{data}: no z pulls with a simulated slip force in split '{split}'")
        rng = np.random.default_rng(seed)
        rows = [rows[i] for i in np.sort(rng.choice(len(rows), size=min(grips, len(rows)), replace=False))]
        images = {r.id: ds.images(r.id) for r in rows}
    if (meta.image_width, meta.image_height) != wp.frame_size:
        raise GripforceError(
            f"{data}: frames of {meta.image_width}x{meta.image_height} px; the runs take "
            f"{wp.frame_size[0]}x{wp.frame_size[1]} px"
        )
    world = sim_world(campaign_of(meta, data))
    levers = all(k in runs for k in LEVERS)
    sources = [
        s
        for s in SOURCES
        if (levers or s not in LEVER_SOURCES)
        and (contact_map or s not in MAP_SOURCES)
        and (from_frames or s not in FRAME_SOURCES)
    ]
    frame = (meta.image_width, meta.image_height)
    if from_frames:
        from gripforce.sim.frame_maps import FrameMaps

        made = FrameMaps(world.cfg, frame, seed)
    names = COMPONENTS + (LEVERS if levers else ())
    train = {name: _training_labels(Path(runs[name])) for name in names}
    at = GripFeatures(
        np.array([r.grip.grip_force_n for r in rows]),
        np.array([r.grip.face == "lateral" for r in rows]),
        np.array([r.grip.theta_deg for r in rows]),
    )
    base_low = {
        b: np.stack([_baseline_low(b, *train[name], at) for name in COMPONENTS], axis=1)
        for b in ("constant", "fg_line")
    }
    sphere = fibonacci_sphere(directions)
    ratios: dict[str, list[np.ndarray]] = {s: [] for s in sources}
    truth_caps, model_caps, parts, centres, torque_radii = [], [], [], [], []
    for k, r in enumerate(rows):
        g = r.grip
        world.move_to(GripPoseCommand(g.part, g.face, g.y_mm, g.z_mm, g.theta_deg))
        grip = world.do_grip(g.grip_force_n)
        ls = grip.limit_surface()
        caps = ls.capacities()
        recorded = float(r.outcome.true_slip_force_n)
        if not math.isclose(caps.f_z_n, recorded, rel_tol=1e-6, abs_tol=1e-9):
            raise GripforceError(
                f"{data}: trial {r.id} ({g.part}, {g.face}): the simulator gives a z capacity of "
                f"{caps.f_z_n:.4f} N, the dataset recorded {recorded:.4f} N: this gripforce's simulator is "
                "not the one that recorded it"
            )
        world.release()
        y_c, z_c = ls.friction_centre()
        centres.append(math.hypot(y_c, z_c))
        # the torque the contact carries turning about its own centre (N mm) over its mean pull (N)
        torque_radii.append(ls.torque_about(y_c, z_c) / (0.5 * (caps.f_y_n + caps.f_z_n)))
        dirs = sphere * np.array([1.0, 1.0, ls.length_mm])  # N, N, N mm
        true_s = np.array([ls.intercept(d) for d in dirs])  # along unit (N, N, N mm) directions
        unit_nm = dirs / np.linalg.norm(dirs, axis=1, keepdims=True) * np.array([1.0, 1.0, 1e-3])
        pred = wp.predict(*images[r.id], **_grip_inputs(wp, r))
        true_caps = (caps.f_y_n, caps.f_z_n, caps.m_x_nm)
        lows = {
            "models": (pred.lower(), None),
            "models_levers": (pred.lower(), pred.centre_box()),
            "constant": (tuple(base_low["constant"][k]), None),
            "fg_line": (tuple(base_low["fg_line"][k]), None),
            "truth": (true_caps, None),
            "truth_centre": (true_caps, ((y_c, y_c), (z_c, z_c))),
        }
        along = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
        maps = {}
        if contact_map:  # the simulator's maps at the frame size: a perfect depth reconstruction
            maps["map"] = (tuple(m.resized(frame) for m in grip.contact_maps()), MAP_MARGIN)
        if from_frames:  # what the grip's frames show, its noise drawn for this trial alone
            maps["frames"] = (made(grip, np.random.default_rng([seed, 2, r.id])), FRAME_MAP_MARGIN)
        for source in sources:  # both intercepts in multiples of the same wrench unit_nm
            if source in MAP_SOURCES or source in FRAME_SOURCES:
                low = pred.lower() if source.startswith("models") else true_caps
                jaws, margin = maps["map" if source in MAP_SOURCES else "frames"]
                ratios[source].append(safe_map_intercepts(low, jaws, along, margin) / true_s)
                continue
            low, box = lows[source]
            ratios[source].append(safe_intercepts(low, rule, unit_nm, box) / true_s)
        truth_caps.append(true_caps + ((y_c, -z_c) if levers else ()))
        model_caps.append(tuple(getattr(pred, name).force_n for name in names))
        parts.append(g.part)
        if progress:
            progress(k + 1, len(rows))
    scores = []
    for source in sources:
        rr = np.stack(ratios[source])  # (grips, directions)
        scores.append(
            WrenchScore(
                source,
                float((rr > 1.0).mean()),
                float(rr.max() - 1.0),
                float(np.median(rr)),
                float((rr.max(axis=1) == 0).mean()),
            )
        )
    t, m = np.array(truth_caps), np.array(model_caps)
    components = {}
    for j, name in enumerate(names):
        x, y = train[name]
        components[name] = {
            "unit": _UNITS[name],
            "rmse_models": float(np.sqrt(np.mean((m[:, j] - t[:, j]) ** 2))),
            "rmse_constant": float(np.sqrt(np.mean((fit_predict("constant", x, y, at) - t[:, j]) ** 2))),
            "rmse_fg_line": float(np.sqrt(np.mean((fit_predict("fg_line", x, y, at) - t[:, j]) ** 2))),
            "truth_mean": float(t[:, j].mean()),
            "noise_floor": _noise_floor(
                Path(runs[name]), data, rows, name.removeprefix("lever_"), lever=name in LEVERS
            ),
        }
    return {
        "data": str(data),
        "runs": {name: str(runs[name]) for name in names},
        "sources": sources,
        "split": split,
        "grips": len(rows),
        "parts": sorted(set(parts)),
        "directions": directions,
        "rule": rule.model_dump(),
        "map_margin": MAP_MARGIN if contact_map else None,
        "frame_map_margin": FRAME_MAP_MARGIN if from_frames else None,
        "frame": list(frame),
        "centres_outside": int((np.array(centres) > rule.centre_radius_mm).sum()),
        "centre_p95_mm": float(np.percentile(centres, 95)),
        "centre_p99_mm": float(np.percentile(centres, 99)),
        "torque_radius_p1_mm": float(np.percentile(torque_radii, 1)),
        "torque_radius_p50_mm": float(np.median(torque_radii)),
        "scores": [asdict(s) for s in scores],
        "ratios": {source: np.stack(ratios[source]).tolist() for source in sources},
        "components": components,
    }


def _grip_inputs(wp: WrenchPredictor, row: Any) -> dict[str, Any]:
    """The grip parameters of a trial that any of the runs takes."""
    ps = wp.predictors.values()
    g = row.grip
    return {
        "theta_deg": g.theta_deg if any(p.theta for p in ps) else None,
        "grip_force_n": g.grip_force_n if any(p.grip_force for p in ps) else None,
        "surface": g.face if any(p.surface for p in ps) else None,
    }


def plot_ratios(result: dict[str, Any], out: Path) -> Path:
    """The share of (grip, direction) whose safe / true intercept is at most x, per source: a
    curve right of 1 is a PROCEED on a wrench the grip does not carry; PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    shown = list(result["ratios"])
    for source in shown:
        r = np.sort(np.ravel(result["ratios"][source]))
        ax.step(r, np.arange(1, r.size + 1) / r.size, where="post", label=SOURCE_NAMES[source])
    ax.axvline(1.0, color="k", lw=1.0, ls="--", label="the true limit surface")
    ax.set_xlabel("safe intercept / true intercept along the wrench direction")
    ax.set_ylabel("share of grips and directions at most x")
    ax.set_xlim(0.0, max(1.2, min(3.0, max(np.max(result["ratios"][s]) for s in shown) * 1.05)))
    ax.set_title(
        f"the wrench decision on {result['grips']} grips ({result['split']}), "
        f"{result['directions']} directions each"
    )
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
