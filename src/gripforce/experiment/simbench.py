"""``gripforce bench sim``: simulated trials per second, and where the time goes."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from gripforce.experiment.pull import PullLimits, StepProfile, run_pull
from gripforce.rig.base import GripPoseCommand
from gripforce.sim.config import OpticsConfig, SimConfig
from gripforce.sim.devices import SimArm, SimGripper, SimTactile, SimWorld
from gripforce.sim.grip import SIDES, height_map
from gripforce.sim.shapes import builtin_parts
from gripforce.sim.unit import SensorUnit

__all__ = ["bench_sim"]

_CASES = [
    ("gear", "face", 0.0, 30.0),
    ("ball_bearing", "lateral", 0.0, 0.0),
    ("axle_long", "lateral", 60.0, 0.0),
]


def _one_setting(size: tuple[int, int], shadow: bool, trials: int, batch: int) -> dict[str, Any]:
    cfg = SimConfig(optics=OpticsConfig(shadow=shadow))
    world = SimWorld(builtin_parts(), cfg, image_size=size, seed=0)
    arm, gripper, left, right = (
        SimArm(world),
        SimGripper(world),
        SimTactile(world, "left"),
        SimTactile(world, "right"),
    )
    for dev in (arm, gripper, left, right):
        dev.connect()
    t_grip = t_render = t_pull = 0.0
    maps = []
    for k in range(trials + 1):  # trial 0 warms up taxim's JIT for this size
        part, face, y, z = _CASES[k % len(_CASES)]
        arm.move_to(GripPoseCommand(part, face, y, z, 15.0 * (k % 3)))
        t0 = time.perf_counter()
        gripper.grip(20.0 + 5 * (k % 9), 30.0)
        t1 = time.perf_counter()
        left.read(), right.read()
        t2 = time.perf_counter()
        run_pull(arm, StepProfile(), PullLimits())
        t3 = time.perf_counter()
        maps.extend(height_map(world.grip, s, *size) for s in SIDES)
        gripper.release()
        if k:
            t_grip, t_render, t_pull = t_grip + t1 - t0, t_render + t2 - t1, t_pull + t3 - t2
    per_trial = (t_grip + t_render + t_pull) / trials
    out: dict[str, Any] = {
        "size": f"{size[0]}x{size[1]}",
        "shadow": shadow,
        "trials": trials,
        "grip_ms": 1e3 * t_grip / trials,
        "render_pair_ms": 1e3 * t_render / trials,
        "pull_ms": 1e3 * t_pull / trials,
        "trials_per_s": 1.0 / per_trial,
    }
    # the same images rendered `batch` trials at a time (2 * batch maps per taxim call)
    stack = np.stack((maps * ((2 * batch) // len(maps) + 1))[: 2 * batch])
    offsets = [SensorUnit((0.0, 0.0, 0.0))] * stack.shape[0]
    rng = np.random.default_rng(0)
    world.renderer.render(stack, offsets, rng)  # JIT for this batch shape
    t0 = time.perf_counter()
    world.renderer.render(stack, offsets, rng)
    batched_pair = (time.perf_counter() - t0) / batch
    out["batched_render_pair_ms"] = 1e3 * batched_pair
    out["batched_trials_per_s"] = 1.0 / ((t_grip + t_pull) / trials + batched_pair)
    out["batch"] = batch
    return out


def bench_sim(
    sizes: list[tuple[int, int]],
    trials: int = 4,
    batch: int = 8,
    shadows: tuple[bool, ...] = (False, True),
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Measure every (size, shadow) setting; returns one row per setting, each also given to
    ``progress`` as it is measured."""
    rows = []
    for size in sizes:
        for shadow in shadows:
            rows.append(_one_setting(size, shadow, trials, batch))
            if progress is not None:
                progress(rows[-1])
    return rows
