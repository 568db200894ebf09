"""The simulated rig behind the same Arm, Gripper and TactileSensor interfaces as the real one.

One :class:`SimWorld` holds the scene (which part, where the gripper is, the grip) and the
three devices act on it. Randomness is drawn per trial from the rig's seed and the grip
configuration, so a trial's outcome does not depend on which trials ran before it (shards and
resumed campaigns reproduce a single run exactly).
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Mapping, Sequence

import numpy as np

from gripforce.rig.base import (
    Device,
    DeviceError,
    ForceModeLimits,
    Frame,
    GripperState,
    GripPoseCommand,
    NotConnectedError,
    SafetyState,
)
from gripforce.sensors import sensor_spec
from gripforce.sim.config import SimConfig
from gripforce.sim.contact import NO_CONTACT_MM
from gripforce.sim.force_mode import Compliance, PullPhysics, SensorNoise
from gripforce.sim.grip import SIDES, GripPose, SimulatedGrip, height_map, simulate_grip
from gripforce.sim.marker_gel import GelMotion, gel_motion, lattice_mm, marker_positions_mm, marker_shade
from gripforce.sim.render import TaximRenderer
from gripforce.sim.shapes import PartSpec, Side
from gripforce.sim.unit import draw_units
from gripforce.wrench import TWIST, PullDirection

__all__ = ["SimWorld", "SimArm", "SimGripper", "SimTactile", "trial_seed"]

TORQUE_NOISE_STREAM = 0x7A
"""Mixed with the trial's seed for the wrist torque's noise: a stream apart from the trial's own,
whose draws (the force noise among them) stay as they were before the torque was logged."""


STREAM_NOISE_STREAM = 0x5F
"""Mixed with the trial's seed for the noise of a pull's frame stream (as the torque's)."""


def trial_seed(rig_seed: int, part: str, face: str, y: float, z: float, theta: float, force: float) -> int:
    """The seed of one grip configuration on a rig with ``rig_seed``: stable across runs and orders."""
    key = f"{part}/{face}/{y:.3f}/{z:.3f}/{theta:.3f}/{force:.3f}".encode()
    return (rig_seed * 1_000_003 + zlib.crc32(key)) % (2**31)


class SimWorld:
    """The simulated scene shared by the simulated devices."""

    def __init__(
        self,
        parts: dict[str, PartSpec],
        cfg: SimConfig | None = None,
        image_size: tuple[int, int] = (640, 480),
        seed: int = 0,
        sensors: Mapping[Side, str] | None = None,
        unit_seed: int | None = None,
        units: int = 1,
        marker_gel: bool = False,
    ) -> None:
        self.parts = parts
        self.cfg = cfg or SimConfig()
        self.image_size = image_size
        self.seed = seed
        names = dict(sensors or {"left": "gelsight_r15", "right": "gelsight_r15"})
        self.sensors = {side: sensor_spec(names[side]) for side in SIDES}
        renderers = {spec.name: TaximRenderer(self.cfg.optics, spec) for spec in self.sensors.values()}
        self.renderers = {side: renderers[self.sensors[side].name] for side in SIDES}
        self.units = draw_units(
            self.sensors, self.cfg.optics, seed if unit_seed is None else unit_seed, units
        )
        """Each jaw's sensor units; a trial is recorded on one of them (:meth:`unit_index`)."""
        self.pose: GripPoseCommand | None = None
        self.grip: SimulatedGrip | None = None
        self.last_grip: SimulatedGrip | None = None
        """The latest trial's grip, kept after the release (for the contact maps a recording shows)."""
        self.physics: PullPhysics | None = None
        self.rng = np.random.default_rng(seed)
        self.current_seed: int | None = None
        self._frames: dict[Side, np.ndarray] = {}
        self.clock = 0.0
        self.marker_gel = marker_gel
        """Whether the gels carry printed markers (:mod:`gripforce.sim.marker_gel`)."""
        self.pull_frame: tuple[float, bool] = (90.0, False)
        """The running pull's direction (deg from +y towards +z) and whether it is a twist."""
        self._stream_rng: np.random.Generator | None = None
        self._frames_key: float | None = None

    def move_to(self, pose: GripPoseCommand) -> None:
        if pose.part not in self.parts:
            raise DeviceError(
                f"simulated rig: no part '{pose.part}' on the board (have: {', '.join(sorted(self.parts))})"
            )
        part = self.parts[pose.part]
        if pose.face not in part.faces:
            raise DeviceError(
                f"simulated rig: part {pose.part} has no surface '{pose.face}' (it has: "
                f"{', '.join(part.faces)})"
            )
        self.release()
        self.last_grip = None
        self.pose = pose
        self.clock = 0.0  # each trial on its own clock: its log does not depend on what ran before

    def do_grip(self, force_n: float) -> SimulatedGrip:
        if self.pose is None:
            raise DeviceError("simulated rig: grip before the arm moved to a pose")
        p = self.pose
        self.current_seed = trial_seed(self.seed, p.part, p.face, p.y_mm, p.z_mm, p.theta_deg, force_n)
        self.rng = np.random.default_rng(self.current_seed)
        self.grip = simulate_grip(
            self.parts[p.part],
            p.face,
            GripPose(p.y_mm, p.z_mm, p.theta_deg),
            force_n,
            self.cfg,
            self.rng,
            self.sensors,
        )
        self.last_grip = self.grip
        self._frames = {}
        # a stream's frames draw their noise apart from the trial's own stream, so that recording
        # one changes no force reading, and no label
        self._stream_rng = np.random.default_rng([self.current_seed, STREAM_NOISE_STREAM])
        return self.grip

    def release(self) -> None:
        self.grip = None
        self.physics = None
        self._frames = {}

    def unit_index(self) -> int:
        """Which of the jaws' units the current trial is recorded on: fixed by the trial's seed
        (so shards and resumed campaigns agree), unit 0 before the first grip."""
        return 0 if self.current_seed is None else self.current_seed % len(self.units["left"])

    @property
    def renderer(self) -> TaximRenderer:
        """The renderer of both jaws (they carry one sensor model)."""
        if self.renderers["left"] is not self.renderers["right"]:
            raise DeviceError("simulated rig: the jaws carry two sensor models; each has its own renderer")
        return self.renderers["left"]

    def motion(self) -> GelMotion:
        """The gels' motion in the running pull (at rest outside one)."""
        p = self.physics
        if p is None or self.grip is None:
            return GelMotion.at_rest()
        direction, twist = self.pull_frame
        return gel_motion(p.z, p.force, p.slip_force_n, p.k_t, p.slipped, twist, direction)

    def frame(self, side: Side) -> np.ndarray:
        """The current image of one jaw at the rig's image size; both jaws are rendered together
        (one batched call where they carry one sensor model). In a pull, the gels as the pull
        has sheared them and the part as it has slid."""
        key = None if self.physics is None else self.clock  # a pull moves the gels every cycle
        if side not in self._frames or self._frames_key != key:
            self._frames = dict(zip(SIDES, self._render(self.image_size, self.rng)))
            self._frames_key = key
        return self._frames[side]

    def stream_frames(self, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """Both jaws' frames now, at ``size`` (a pull's frame stream), with noise of their own."""
        if self._stream_rng is None:
            self._stream_rng = np.random.default_rng([self.current_seed or 0, STREAM_NOISE_STREAM])
        left, right = self._render(size, self._stream_rng)
        return left, right

    def _render(self, size: tuple[int, int], rng: np.random.Generator) -> list[np.ndarray]:
        w, h = size
        motion = self.motion()
        if self.grip is None:
            maps = np.full((2, h, w), NO_CONTACT_MM, np.float32)
        else:
            maps = np.stack([height_map(self.grip, s, w, h, motion) for s in SIDES])
        shade = self._marker_shade(motion, w, h) if self.marker_gel else None
        k = self.unit_index()
        units = [self.units[s][k] for s in SIDES]
        if self.renderers["left"] is self.renderers["right"]:
            return list(self.renderers["left"].render(maps, units, rng, shade))
        return [
            self.renderers[s].render(
                maps[i : i + 1], units[i : i + 1], rng, None if shade is None else shade[i : i + 1]
            )[0]
            for i, s in enumerate(SIDES)
        ]

    def _marker_shade(self, motion: GelMotion, w: int, h: int) -> np.ndarray:
        """Both jaws' dots (2, h, w) where they are now."""
        out = []
        for side in SIDES:
            fov = self.sensors[side].fov_mm
            if self.grip is None:
                points = lattice_mm(fov)
            else:
                points = marker_positions_mm(
                    self.grip.contacts[side], motion, fov, self.cfg.gel.thickness_mm, side == "right"
                )
            out.append(marker_shade(points, fov, w, h))
        return np.stack(out)


class _Device(Device):
    def __init__(self, world: SimWorld, name: str) -> None:
        self.world = world
        self.name = name
        self.connected = False

    def connect(self) -> None:
        self.connected = True

    def close(self) -> None:
        self.connected = False

    def _check(self) -> None:
        if not self.connected:
            raise NotConnectedError(f"{self.name}: not connected")


class SimArm(_Device):
    """A simulated UR5e: force mode along the pull frame's z (turned about the closing axis by
    ``ForceModeLimits.tilt_deg``), or about its x for a twist, at the pull config's rate, on a
    simulated clock."""

    def __init__(self, world: SimWorld) -> None:
        super().__init__(world, "simulated arm")
        self.period_s = 1.0 / world.cfg.pull.rate_hz
        self._wrench_z = 0.0
        self._frame: tuple[float, bool] = (0.0, False)
        self._in_force_mode = False
        self._measured = 0.0
        self._z = 0.0
        self._lever_mm = 0.0
        self._torque_noise: SensorNoise | None = None
        self._torque = 0.0
        self._safety = SafetyState.NORMAL

    def close(self) -> None:
        self.stop_force_mode()
        super().close()

    def move_to(self, pose: GripPoseCommand) -> None:
        self._check()
        self.stop_force_mode()
        self.world.move_to(pose)
        self._z = 0.0
        self._measured = 0.0
        self._torque, self._torque_noise = 0.0, None
        self._frame = (0.0, False)  # the next pull's force mode sets its own

    def zero_ft_sensor(self) -> None:
        self._check()
        self._measured = 0.0
        self._torque = 0.0

    def force_mode(self, wrench: Sequence[float], limits: ForceModeLimits) -> None:
        self._check()
        if self._safety is not SafetyState.NORMAL:
            raise DeviceError(f"simulated arm: force mode refused in safety state {self._safety.value}")
        if len(wrench) != 6 or not all(math.isfinite(w) for w in wrench):
            raise DeviceError(f"simulated arm: wrench must be 6 finite values, got {list(wrench)}")
        if self.world.grip is None:
            raise DeviceError("simulated arm: force mode with nothing gripped")
        frame = (limits.tilt_deg, limits.twist)
        if self.world.physics is None:
            grip = self.world.grip
            cfg = self.world.cfg.pull
            if limits.twist:
                self._torque_noise = None  # the twist's torque is its load, read by the physics
                k_r, gyration_mm2 = grip.twist_stiffness()
                self.world.physics = PullPhysics(
                    grip.capacity_along(TWIST),
                    grip.material.kinetic_ratio,
                    k_r,
                    cfg,
                    self.world.rng,
                    Compliance.twist(cfg, gyration_mm2),
                )
            else:
                direction = PullDirection(90.0 + limits.tilt_deg)  # along the turned frame's z
                self.world.physics = PullPhysics(
                    grip.capacity_along(direction),
                    grip.material.kinetic_ratio,
                    grip.shear_stiffness_n_per_mm,  # a thin gel layer in simple shear: alike every way
                    cfg,
                    self.world.rng,
                )
                # the wrist's torque about x: the force through its lever at slip, with the torque's
                # noise from a stream of its own (the force's, and so every label, stay as they were)
                self._lever_mm = grip.lever_mm(direction)
                seed = self.world.current_seed or 0
                self._torque_noise = SensorNoise(
                    cfg.torque_noise_nm,
                    cfg.noise_corr_s,
                    self.period_s,
                    np.random.default_rng([seed, TORQUE_NOISE_STREAM]),
                )
            self._frame = frame
            self.world.pull_frame = (90.0 + limits.tilt_deg, limits.twist)
        elif frame != self._frame:
            raise DeviceError(
                f"simulated arm: force mode changed from {_frame_name(self._frame)} to {_frame_name(frame)} "
                "within one pull"
            )
        self._wrench_z = float(wrench[3] if limits.twist else wrench[2])
        self._in_force_mode = True

    def stop_force_mode(self) -> None:
        self._in_force_mode = False
        self._wrench_z = 0.0

    @property
    def in_force_mode(self) -> bool:
        return self._in_force_mode

    def wait_cycle(self) -> float:
        self._check()
        w = self.world
        if self._in_force_mode and w.physics is not None:
            self._measured, self._z = w.physics.step(self._wrench_z)
            if self._torque_noise is not None:
                self._torque = w.physics.force * self._lever_mm / 1000.0 + self._torque_noise.step()
        w.clock += self.period_s
        return w.clock

    def tcp_wrench(self) -> np.ndarray:
        self._check()
        if self._frame[1]:
            return np.array([0.0, 0.0, 0.0, self._measured, 0.0, 0.0])
        return np.array([0.0, 0.0, self._measured, self._torque, 0.0, 0.0])

    def closing_torque_nm(self) -> float | None:
        self._check()
        return self._measured if self._frame[1] else self._torque

    def tcp_z_mm(self) -> float:
        self._check()
        return 0.0 if self._frame[1] else self._z

    def tcp_turn_deg(self) -> float:
        self._check()
        return self._z if self._frame[1] else 0.0

    def safety(self) -> SafetyState:
        return self._safety

    def retreat(self) -> None:
        self._check()
        self.stop_force_mode()
        self._z = 0.0


def _frame_name(frame: tuple[float, bool]) -> str:
    return "a twist" if frame[1] else f"a pull turned by {frame[0]:g} degrees"


class SimGripper(_Device):
    """A simulated WSG-50."""

    def __init__(self, world: SimWorld) -> None:
        super().__init__(world, "simulated gripper")
        self._state = GripperState("IDLE", 110.0, 0.0)

    def recover(self) -> str | None:
        self.home()
        return None

    def home(self) -> None:
        self._check()
        self.world.release()
        self._state = GripperState("IDLE", 110.0, 0.0)

    def open_to(self, width_mm: float, speed_mm_s: float = 50.0) -> None:
        self._check()
        if self.world.grip is not None:
            raise DeviceError("simulated gripper: MOVE while holding a part (release it first)")
        self._state = GripperState("IDLE", width_mm, 0.0)

    def grip(self, force_n: float, width_mm: float | None, speed_mm_s: float = 50.0) -> GripperState:
        self._check()
        if not 5.0 <= force_n <= 80.0:
            raise DeviceError(f"simulated gripper: grip force {force_n} N outside the WSG-50's 5..80 N")
        self.world.do_grip(force_n)  # GripMissError when the pads miss the part
        self._state = GripperState("HOLDING", 30.0 if width_mm is None else width_mm, force_n)
        return self._state

    def release(self) -> None:
        self._check()
        self.world.release()
        self._state = GripperState("IDLE", self._state.width_mm + 10.0, 0.0)

    def state(self) -> GripperState:
        self._check()
        return self._state


class SimTactile(_Device):
    """A simulated GelSight R1.5 on one jaw."""

    def __init__(self, world: SimWorld, side: Side) -> None:
        super().__init__(world, f"simulated GelSight ({side})")
        self.side = side

    def read(self) -> Frame:
        self._check()
        return Frame(self.world.frame(self.side), self.world.clock)
