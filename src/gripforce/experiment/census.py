"""How the simulated rig's labels fall per part: the check that the simulator is calibrated
(labels spread over 0..35 N, few censored), that the label noise floor is known, how much of
a label no image can explain, and how far a line in F_G alone gets.

No images are rendered: a census pulls the contact model through the real pull procedure and
label rule, so it runs at about a hundred trials per second.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from gripforce.baselines import GripFeatures, fit_predict
from gripforce.config import parse_config, parse_yaml_value
from gripforce.errors import ConfigError
from gripforce.experiment.pull import PullLimits, StepProfile, run_pull
from gripforce.labels import LabelParams, TrialStatus, label_pull, pull_lever
from gripforce.rig.base import GripPoseCommand
from gripforce.sim.config import SimConfig
from gripforce.sim.contact import GripMissError
from gripforce.sim.devices import SimArm, SimGripper, SimWorld
from gripforce.sim.force_mode import stick_travel_mm
from gripforce.sim.grip import SimulatedGrip
from gripforce.sim.shapes import Material, PartSpec
from gripforce.sim.slip import expected_material
from gripforce.wrench import Z_PULL

__all__ = [
    "FORCES",
    "CensusTrial",
    "WrenchUnseen",
    "blind_material",
    "census_trials",
    "census",
    "summarize",
    "line_residual",
    "vary",
    "with_value",
]

FORCES = tuple(float(f) for f in range(20, 61, 5))


@dataclass(frozen=True)
class CensusTrial:
    """One census pull: what the label rule found beside what the contact model knows."""

    part: str
    grip_force_n: float
    status: TrialStatus
    f_max_n: float | None
    true_slip_force_n: float
    expected_slip_force_n: float
    """At the expected material: the best an image-only predictor can know."""
    blind_slip_force_n: float
    """At the material a model trained on other parts would assume (:func:`blind_material`)."""
    stick_travel_mm: float
    deformation_n: float
    lever_mm: float | None
    """The lever the pull's own torque log measures (:func:`gripforce.labels.pull_lever`); None
    where the pull did not slip or too few samples qualify."""
    true_lever_mm: float
    """The contact model's lever of the pull's resultant at slip (``SimulatedGrip.lever_mm``)."""
    wrench: WrenchUnseen | None = None
    """The grip's capacities along y and for the twist, with its material and at the expected
    one (``census_trials(..., wrench=True)``); None where not asked for."""


@dataclass(frozen=True)
class WrenchUnseen:
    """A grip's constrained capacities along y (N) and about the closing axis (N m), with the
    trial's material and at the expected material: the difference is what no image shows of them,
    as ``true_slip_force_n - expected_slip_force_n`` is along z."""

    true_y_n: float
    expected_y_n: float
    true_twist_nm: float
    expected_twist_nm: float


def census_trials(
    parts: dict[str, PartSpec],
    per_surface: int = 30,
    seed: int = 0,
    cfg: SimConfig | None = None,
    profile: StepProfile | None = None,
    limits: PullLimits | None = None,
    labels: LabelParams | None = None,
    progress: Callable[[int], None] | None = None,
    wrench: bool = False,
) -> list[CensusTrial]:
    """Pull ``per_surface`` random grid poses of every surface at every grip force of the
    paper's grid (20..60 N in 5 N steps); grips the pad cannot make are left out. With
    ``wrench``, each grip's capacities along y and for the twist too, with its material and at
    the expected one (:class:`WrenchUnseen`: two limit surfaces a grip, some 0.2 s)."""
    world = SimWorld(parts, cfg, seed=seed)
    arm, gripper = SimArm(world), SimGripper(world)
    arm.connect()
    gripper.connect()
    profile, limits, labels = profile or StepProfile(), limits or PullLimits(), labels or LabelParams()
    rng = np.random.default_rng(seed)
    blind = blind_material(parts, world.cfg)
    out: list[CensusTrial] = []
    for name, part in parts.items():
        for face, pr in part.faces.items():
            ys, zs, ts = pr.grid()
            for _ in range(per_surface):
                y, z, t = rng.choice(ys), rng.choice(zs), rng.choice(ts)
                for force in FORCES:
                    arm.move_to(GripPoseCommand(name, face, float(y), float(z), float(t)))
                    try:
                        gripper.grip(force, 30.0)
                    except GripMissError:
                        continue
                    grip = world.grip
                    pulled = run_pull(arm, profile, limits)
                    lab = label_pull(
                        pulled.log.t,
                        pulled.log.f_des,
                        pulled.log.f_z,
                        labels,
                        passed_dz=pulled.stopped_by == "displacement",
                    )
                    log = pulled.log
                    lever = (
                        pull_lever(log.t, log.f_z, log.m_x, lab.t_slip_s)
                        if lab.status is TrialStatus.OK and log.m_x is not None and lab.t_slip_s is not None
                        else None
                    )
                    out.append(
                        CensusTrial(
                            name,
                            force,
                            lab.status,
                            lab.f_max_n,
                            grip.slip_force_n,
                            grip.expected_slip_force_n,
                            grip.slip_force_with(blind),
                            stick_travel_mm(grip.slip_force_n, grip.shear_stiffness_n_per_mm),
                            sum(c.deformation_n for c in grip.capacities.values()),
                            lever,
                            grip.lever_mm(Z_PULL),
                            _wrench_unseen(grip, expected_material(part, world.cfg)) if wrench else None,
                        )
                    )
                    gripper.release()
                if progress:
                    progress(len(FORCES))
    return out


def _wrench_unseen(grip: SimulatedGrip, expected: Material) -> WrenchUnseen:
    own, mid = grip.limit_surface(), grip.limit_surface(expected)
    # beta 0 deg: the slide along y; the twist's capacity in N mm from the limit surface
    return WrenchUnseen(
        own.constrained(0.0),
        mid.constrained(0.0),
        own.constrained("twist") / 1000,
        mid.constrained("twist") / 1000,
    )


def _unseen(truth: np.ndarray, expected: np.ndarray) -> dict[str, float]:
    """What no image shows of a capacity: the spread of truth less expected, absolute and as a
    share of the expected capacity, beside the capacities' mean."""
    if truth.size < 2:
        return {}
    return {
        "std": float(np.std(truth - expected, ddof=1)),
        "share": float(np.std((truth - expected) / expected, ddof=1)),
        "mean_capacity": float(truth.mean()),
    }


def blind_material(parts: dict[str, PartSpec], cfg: SimConfig) -> Material:
    """What a model that never sees a material assumes: in the shared track the prior's
    midpoint; in the per-part track the mean of the training parts' materials (no lay)."""
    if cfg.materials == "shared":
        return cfg.prior.midpoint()
    train = [p.material for p in parts.values() if p.role == "train"] or [p.material for p in parts.values()]
    return Material(
        name="mean of the training parts",
        mu=float(np.mean([m.mu for m in train])),
        adhesion_n_per_mm2=float(np.mean([m.adhesion_n_per_mm2 for m in train])),
        kinetic_ratio=float(np.mean([m.kinetic_ratio for m in train])),
        trial_sigma=0.0,
    )


def line_residual(force: np.ndarray, f_max: np.ndarray) -> float:
    """Std of F_max about its least-squares line in F_G: what the robot knows without a sensor."""
    if f_max.size < 3:
        return float("nan")
    grips = GripFeatures(force, np.zeros(force.size, bool), np.zeros(force.size))
    return float(np.std(f_max - fit_predict("fg_line", grips, f_max, grips), ddof=2))


def _mean_std(x: np.ndarray) -> dict[str, float]:
    return {"mean": float(x.mean()), "std": float(x.std(ddof=1))} if x.size > 1 else {}


def summarize(trials: list[CensusTrial], dz_mm: float, labels: LabelParams | None = None) -> dict[str, Any]:
    """The census of a set of trials: counts per status, F_max percentiles, the share within
    the label range, the label noise floor (label - truth), what no image shows (truth - the
    expected material's slip force), the material-blind oracle's error (exact geometry, the
    material of :func:`blind_material`), the residual of a line in F_G alone, the deformation
    term's share, the stick travel against dz, and the lever of the pull's resultant about the
    closing axis: its label's error (the lever from the pull's torque log, less the contact
    model's) beside the true levers' spread, what a constant would miss (mm)."""
    labels = labels or LabelParams()
    ok = [t for t in trials if t.status is TrialStatus.OK]
    fm = np.array([t.f_max_n for t in ok], float)
    truth = np.array([t.true_slip_force_n for t in ok], float)
    expected = np.array([t.expected_slip_force_n for t in ok], float)
    blind = np.array([t.blind_slip_force_n for t in ok], float)
    travel = np.array([t.stick_travel_mm for t in trials], float)
    levered = [t for t in ok if t.lever_mm is not None]
    lever_error = np.array([t.lever_mm - t.true_lever_mm for t in levered], float)
    deformation = np.array([t.deformation_n / t.true_slip_force_n for t in trials], float)
    return {
        "trials": len(trials),
        "by_status": {s.value: sum(t.status is s for t in trials) for s in TrialStatus},
        "f_max_percentiles_n": {str(q): float(np.percentile(fm, q)) for q in (5, 25, 50, 75, 95)}
        if fm.size
        else {},
        "within_label_range": float(np.mean((fm >= labels.f_min_n) & (fm <= labels.f_max_norm_n)))
        if fm.size
        else 0.0,
        "label_error_vs_truth_n": _mean_std(fm - truth),
        "truth_vs_expected_material_n": _mean_std(truth - expected),
        "blind_oracle_vs_truth_n": _mean_std(blind - truth),
        "fg_line_residual_n": line_residual(np.array([t.grip_force_n for t in ok], float), fm),
        "deformation_share": float(deformation.mean()) if deformation.size else 0.0,
        "stick_travel_p95_mm": float(np.percentile(travel, 95)) if travel.size else 0.0,
        "stick_beyond_dz": float(np.mean(travel > dz_mm)) if travel.size else 0.0,
        "lever_error_vs_truth_mm": _mean_std(lever_error),
        "true_lever_mm": _mean_std(np.array([t.true_lever_mm for t in levered], float)),
        **_unseen_by_direction(trials),
    }


def _unseen_by_direction(trials: list[CensusTrial]) -> dict[str, Any]:
    """Per direction, what no image shows on every grip that has its capacities
    (``census_trials(..., wrench=True)``): along z from the slip force, along y and for the twist
    from the limit surface. Nothing where none has them."""
    pairs = [(t, t.wrench) for t in trials if t.wrench is not None]
    if not pairs:
        return {}

    def col(name: str) -> np.ndarray:
        return np.array([getattr(u, name) for _, u in pairs], float)

    return {
        "unseen_by_direction": {
            "z": _unseen(
                np.array([t.true_slip_force_n for t, _ in pairs]),
                np.array([t.expected_slip_force_n for t, _ in pairs]),
            ),
            "y": _unseen(col("true_y_n"), col("expected_y_n")),
            "twist": _unseen(col("true_twist_nm"), col("expected_twist_nm")),
        }
    }


def census(
    parts: dict[str, PartSpec],
    per_surface: int = 30,
    seed: int = 0,
    cfg: SimConfig | None = None,
    profile: StepProfile | None = None,
    limits: PullLimits | None = None,
    labels: LabelParams | None = None,
    progress: Callable[[int], None] | None = None,
    wrench: bool = False,
) -> dict[str, dict[str, Any]]:
    """:func:`census_trials`, summarised per part (with its role) and over all parts ("all")."""
    limits, labels = limits or PullLimits(), labels or LabelParams()
    trials = census_trials(parts, per_surface, seed, cfg, profile, limits, labels, progress, wrench)
    out: dict[str, dict[str, Any]] = {}
    for name, part in parts.items():
        out[name] = {
            "role": part.role,
            **summarize([t for t in trials if t.part == name], limits.dz_mm, labels),
        }
    out["all"] = {"role": "", **summarize(trials, limits.dz_mm, labels)}
    return out


def with_value(cfg: SimConfig, name: str, value: str) -> SimConfig:
    """``cfg`` with the field at dotted path ``name`` (e.g. ``slip.hysteresis_alpha``) set to
    ``value``, validated like a config file.

    Raises:
        ConfigError: an unknown field or a value out of its range, naming both.
    """
    data = cfg.model_dump(mode="json")
    node = data
    keys = name.split(".")
    for key in keys[:-1]:
        node = node.get(key) if isinstance(node, dict) else None
        if not isinstance(node, dict):
            break
    if not isinstance(node, dict) or keys[-1] not in node:
        raise ConfigError(
            f"simulator constant '{name}': no such field of the simulator's config (e.g. "
            "slip.hysteresis_alpha, gel.shear_modulus_mpa, pull.noise_n)"
        )
    node[keys[-1]] = parse_yaml_value(value)
    return parse_config(SimConfig, data, source=f"simulator constant {name} = {value}")


def vary(
    parts: dict[str, PartSpec],
    name: str,
    values: list[str],
    per_surface: int = 10,
    seed: int = 0,
    cfg: SimConfig | None = None,
    limits: PullLimits | None = None,
    labels: LabelParams | None = None,
    progress: Callable[[int], None] | None = None,
    wrench: bool = False,
) -> dict[str, dict[str, Any]]:
    """The census over all parts once per value of one simulator constant (its sensitivity)."""
    cfg, limits = cfg or SimConfig(), limits or PullLimits()
    configs = {v: with_value(cfg, name, v) for v in values}  # every value checked before the first pull
    return {
        v: summarize(
            census_trials(parts, per_surface, seed, c, None, limits, labels, progress, wrench),
            limits.dz_mm,
            labels,
        )
        for v, c in configs.items()
    }
