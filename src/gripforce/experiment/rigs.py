"""Devices for a campaign's rig, real or simulated, behind the same interfaces."""

from __future__ import annotations

from contextlib import ExitStack
from dataclasses import dataclass, field
from typing import Any

from gripforce.errors import NotBuiltError
from gripforce.experiment.campaign import Campaign, SimulatedRigConfig
from gripforce.rig.base import Arm, Gripper, TactileSensor

__all__ = ["Rig", "open_rig"]


@dataclass
class Rig:
    """The connected devices of one rig; a context manager that closes all of them."""

    arm: Arm
    gripper: Gripper
    left: TactileSensor
    right: TactileSensor
    description: dict[str, Any]
    world: Any = None
    """The simulated scene, on the simulated rig (None on the real one)."""
    _stack: ExitStack = field(default_factory=ExitStack)

    def __enter__(self) -> "Rig":
        for dev in (self.arm, self.gripper, self.left, self.right):
            self._stack.enter_context(dev)
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()


def open_rig(campaign: Campaign) -> Rig:
    """The rig a campaign names, not yet connected (use it with ``with``)."""
    if isinstance(campaign.rig, SimulatedRigConfig):
        from gripforce import __version__
        from gripforce.sim.config import SimConfig
        from gripforce.sim.rig import SimArm, SimGripper, SimTactile, SimWorld

        cfg = SimConfig.model_validate(campaign.rig.sim)
        world = SimWorld(campaign.resolved_parts(), cfg, image_size=tuple(campaign.rig.image_size), seed=campaign.rig.seed)
        description = {
            "kind": "simulated", "simulator": f"gripforce {__version__}", "seed": campaign.rig.seed,
            "sim": cfg.model_dump(mode="json"),
        }
        return Rig(SimArm(world), SimGripper(world), SimTactile(world, "left"), SimTactile(world, "right"), description, world)
    raise NotBuiltError("the real rig's UR5e driver (over RTDE) is not built yet, so a real-rig campaign cannot run; "
                        "the WSG-50 and GelSight drivers are (tracked as issue 9)")
