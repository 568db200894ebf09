"""Shared test helpers: synthetic pull logs and small datasets (no simulator needed)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from gripforce.data import Dataset, DatasetMeta, GripConfig, PullLog, TrialOutcome
from gripforce.labels import LabelParams, label_pull

# The tests never reach the Hugging Face Hub (LeRobot datasets are read from their folders).
os.environ.setdefault("HF_HUB_OFFLINE", "1")

SMALL = {"image_width": 32, "image_height": 24}


def step_pull(
    f_slip: float,
    f0: float = 2.0,
    df: float = 1.0,
    dt: float = 0.2,
    rate: float = 100.0,
    cap: float = 60.0,
    lag_s: float = 0.05,
    noise: float = 0.0,
    seed: int = 0,
) -> PullLog:
    """A pull that tracks the step profile (first-order lag) until F_des passes ``f_slip``,
    then the part slides and the force falls to 40 % of it."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 60.0, 1.0 / rate)
    f_des = np.minimum(f0 + np.floor(t / dt) * df, cap)
    f_z = np.empty_like(t)
    f = 0.0
    slipped_at = None
    for i, fd in enumerate(f_des):
        if slipped_at is None and f > f_slip:
            slipped_at = i
        target = fd if slipped_at is None else 0.4 * f_slip
        f += (target - f) * (1.0 / rate) / lag_s
        f_z[i] = f
    end = t.size if slipped_at is None else min(t.size, slipped_at + int(0.5 * rate))
    z = np.where(np.arange(t.size) < (slipped_at or t.size), 0.0, np.arange(t.size) * 0.01)
    f_z = f_z + rng.normal(0.0, noise, t.size) if noise else f_z
    return PullLog(t[:end], f_des[:end], f_z[:end], z[:end], rate_hz=rate)


def rgb(seed: int, width: int = 32, height: int = 24) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (height, width, 3), dtype=np.uint8)


def add_trial(ds: Dataset, i: int, part: str = "gear", f_slip: float = 15.0, splits=("train",)):
    grip = GripConfig(part, "face", float(i % 5), float(i // 5), 0.0, 20.0 + 5 * (i % 9))
    log = step_pull(f_slip)
    lab = label_pull(log.t, log.f_des, log.f_z, ds.meta.labels)
    outcome = TrialOutcome(
        lab.status, lab.f_max_n, lab.t_slip_s, lab.label, lab.reason, seed=i, true_slip_force_n=f_slip
    )
    w, h = ds.meta.image_width, ds.meta.image_height
    return ds.append(grip, outcome, rgb(2 * i, w, h), rgb(2 * i + 1, w, h), log, splits=splits)


@pytest.fixture
def small_dataset(tmp_path: Path) -> Path:
    """A closed dataset of 12 trials over three parts, two splits."""
    root = tmp_path / "ds"
    with Dataset.create(root, DatasetMeta(name="test", **SMALL, labels=LabelParams())) as ds:
        for i in range(12):
            part = ("gear", "ball_bearing", "gear_1")[i % 3]
            add_trial(
                ds,
                i,
                part=part,
                f_slip=8.0 + 2 * i,
                splits=("validation",) if part == "gear_1" else ("train",),
            )
    return root


LEARN_CAMPAIGN = """
name: learn
rig: {kind: simulated, seed: 1, image_size: [64, 48]}
parts:
  - name: gear
    surfaces: [face]
    poses: {face: {y_mm: [-4, 4], z_mm: [26, 34], theta_deg: [0, 0], y_step_mm: 2, z_step_mm: 2}}
  - {name: gear_2, surfaces: [face], poses: {face: {y_mm: [0, 0], z_mm: [18, 18], theta_deg: [0, 0]}}}
"""


def record_campaign(root: Path, campaign_yaml: str, name: str = "campaign") -> Path:
    """Run the campaign ``campaign_yaml`` (its text, kept as ``root/<name>.yaml``) on the
    simulated rig into ``root/ds``."""
    from gripforce.experiment.campaign import Campaign
    from gripforce.experiment.runner import run_campaign

    (root / f"{name}.yaml").write_text(campaign_yaml)
    run_campaign(Campaign.load(root / f"{name}.yaml"), root / "ds")
    return root / "ds"


@pytest.fixture(scope="session")
def learn_data(tmp_path_factory) -> Path:
    """225 training trials (gear face) and 9 validation trials (gear_2) at 64x48, on the simulated rig."""
    return record_campaign(tmp_path_factory.mktemp("learn"), LEARN_CAMPAIGN, name="learn")


TINY_RUN = {
    "model": "snn",
    "model_args": {"stem": 8, "encoder": [16, 32, 64], "decoder": [32, 16, 8, 8]},
    "input_size": (64, 48),
    "folds": 2,
    "epochs": 1,
    "max_trials": 40,
}
"""The tiny run's training settings: a two-fold narrow SNN, one epoch, 40 trials (fast, not good)."""


@pytest.fixture(scope="session")
def tiny_run(learn_data, tmp_path_factory) -> Path:
    """A two-fold SNN run (narrow widths, one epoch, 40 trials): fast, not good."""
    from gripforce.training.config import TrainConfig
    from gripforce.training.run import train_run

    out = tmp_path_factory.mktemp("runs") / "tiny"
    train_run(learn_data, TrainConfig(**TINY_RUN), out)
    return out


@pytest.fixture(scope="session")
def prior_run(learn_data, tmp_path_factory) -> Path:
    """Like ``tiny_run``, correcting the configuration-only regressor: it takes theta, F_G and the surface."""
    from gripforce.training.config import TrainConfig
    from gripforce.training.run import train_run

    out = tmp_path_factory.mktemp("runs") / "prior"
    cfg = TrainConfig(**TINY_RUN, prior="configuration")
    train_run(learn_data, cfg, out)
    return out


def gripping_sim_arm(size=(64, 48), sensor: str = "gelsight_r15", marker_gel: bool = False):
    """A simulated world and its connected arm holding the gear's face (y -8, z 22, theta -45,
    F_G 20 N: the first grip of a gear campaign's plan), ready to pull."""
    from gripforce.sim.devices import SimArm
    from gripforce.sim.shapes import builtin_parts
    from gripforce.sim.snapshot import grip_on_rig

    world, _ = grip_on_rig(builtin_parts()["gear"], "face", -8.0, 22.0, -45.0, 20.0, size, sensor=sensor)
    world.marker_gel = marker_gel
    arm = SimArm(world)
    arm.connect()
    return world, arm
