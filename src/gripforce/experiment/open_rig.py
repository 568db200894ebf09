"""Devices for a campaign's rig, real or simulated, behind the same interfaces."""

from __future__ import annotations

from contextlib import ExitStack
from dataclasses import dataclass, field
from typing import Any

from gripforce.config import validate_part
from gripforce.errors import ConfigError
from gripforce.experiment.campaign import Campaign, SimulatedRigConfig
from gripforce.rig.base import Arm, Gripper, TactileSensor

__all__ = ["Rig", "open_rig", "sim_world"]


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

    def __enter__(self) -> Rig:
        for dev in (self.arm, self.gripper, self.left, self.right):
            self._stack.enter_context(dev)
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()


def sim_world(campaign: Campaign, seed: int | None = None) -> Any:
    """The simulated scene of a campaign on the simulated rig: its parts, simulator settings,
    image size, sensors and sensor units; ``seed`` (default the rig's) draws other noise on the
    same sensor units."""
    from gripforce.sim.config import SimConfig
    from gripforce.sim.devices import SimWorld

    rig = campaign.rig
    if not isinstance(rig, SimulatedRigConfig):
        raise ConfigError(f"{campaign.name}: recorded on a real rig; no simulated scene to rebuild")
    return SimWorld(
        campaign.simulated_parts(),
        validate_part(SimConfig, rig.sim, campaign.source, ("rig", "sim")),
        image_size=tuple(rig.image_size),
        seed=rig.seed if seed is None else seed,
        sensors=rig.jaw_sensors(),
        unit_seed=rig.seed if rig.unit_seed is None else rig.unit_seed,
        units=rig.sensor_units,
        marker_gel=rig.marker_gel,
    )


def open_rig(campaign: Campaign) -> Rig:
    """The rig a campaign names, not yet connected (use it with ``with``)."""
    if isinstance(campaign.rig, SimulatedRigConfig):
        from gripforce import __version__
        from gripforce.legacy import sim_as_recorded
        from gripforce.sim.config import PullConfig, UnitRange
        from gripforce.sim.devices import SimArm, SimGripper, SimTactile

        world = sim_world(campaign)
        cfg = world.cfg
        description = {
            "kind": "simulated",
            "simulator": f"gripforce {__version__}",
            "seed": campaign.rig.seed,
            "sensors": campaign.rig.jaw_sensors(),
            "unit_seed": campaign.rig.seed if campaign.rig.unit_seed is None else campaign.rig.unit_seed,
            "sensor_units": campaign.rig.sensor_units,
            **({"marker_gel": True} if campaign.rig.marker_gel else {}),
            "sim": sim_as_recorded(
                cfg.model_dump(mode="json"),
                UnitRange().model_dump(mode="json"),
                PullConfig().model_dump(mode="json"),
            ),
        }
        return Rig(
            SimArm(world),
            SimGripper(world),
            SimTactile(world, "left"),
            SimTactile(world, "right"),
            description,
            world,
        )
    return _real_rig(campaign)


def _real_rig(campaign: Campaign) -> Rig:
    from importlib.metadata import PackageNotFoundError, version

    from gripforce.rig.arm import UR5e
    from gripforce.rig.config_gripper import RobotiqConfig, gripper_title
    from gripforce.rig.grippers import force_map_of, open_gripper
    from gripforce.rig.tactile import open_sensor

    rig = campaign.rig
    surfaces = [(name, face) for name, part in campaign.resolved_parts().items() for face in part.faces]
    missing = [f"{name}/{face}" for name, face in surfaces if face not in rig.arm.surfaces.get(name, {})]
    if missing:
        raise ConfigError(
            f"rig.arm.surfaces: no reference pose taught for {', '.join(missing)} "
            "(docs/rig.md, 'Teaching the reference poses')"
        )
    missing = [f"{name}/{face}" for name, face in surfaces if face not in rig.grip_widths_mm.get(name, {})]
    if missing:
        raise ConfigError(
            f"rig.grip_widths_mm: no nominal width for {', '.join(missing)} (the WSG-50's GRIP "
            "takes the part's width between the jaws; docs/rig.md, 'WSG-50')"
        )
    too_wide = [
        f"{name}/{face} ({rig.grip_widths_mm[name][face]:g} mm)"
        for name, face in surfaces
        if rig.grip_widths_mm[name][face] + 2.0 > campaign.grip.opening_mm
    ]
    if too_wide:
        raise ConfigError(
            f"grip.opening_mm = {campaign.grip.opening_mm:g}: the jaws would not clear "
            f"{', '.join(too_wide)}; open at least 2 mm wider than every part"
        )
    if isinstance(rig.gripper, RobotiqConfig):
        from gripforce.rig.robotiq import MODELS

        stroke = MODELS[rig.gripper.model].stroke_mm
        if campaign.grip.opening_mm > stroke:
            raise ConfigError(
                f"grip.opening_mm = {campaign.grip.opening_mm:g}: beyond the {gripper_title(rig.gripper)}'s "
                f"{stroke:g} mm stroke"
            )
    try:
        ur_rtde = version("ur_rtde")
    except PackageNotFoundError:
        ur_rtde = "not installed"
    description = {
        "kind": "real",
        "arm": f"UR5e at {rig.arm.host} (ur_rtde {ur_rtde})",
        "gripper": gripper_title(rig.gripper),
        "sensors": rig.jaw_sensors(),
        "left_sensor": rig.left_sensor.model_dump(mode="json"),
        "right_sensor": rig.right_sensor.model_dump(mode="json"),
        "arm_config": rig.arm.model_dump(mode="json"),
    }
    if isinstance(rig.gripper, RobotiqConfig):  # which mapping turned F_G into the force register
        description["grip_force_map"] = force_map_of(rig.gripper).describe()
    return Rig(
        UR5e(rig.arm),
        open_gripper(rig.gripper),
        open_sensor(rig.jaw_sensors()["left"], rig.left_sensor),
        open_sensor(rig.jaw_sensors()["right"], rig.right_sensor),
        description,
    )
