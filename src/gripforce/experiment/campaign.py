"""A campaign: which rig, which parts and surfaces, the grid of grip configurations, the pull.

Loaded from YAML (``campaigns/quick.yaml``, ``campaigns/paper.yaml``). :meth:`Campaign.plan`
expands it into the ordered list of trials; ``--shard i/n`` takes every n-th of them.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import Discriminator, Field, PrivateAttr, Tag, field_validator, model_validator

from gripforce.config import ConfigModel, FieldError, Seed, kind_of, positive, validate_part, within
from gripforce.data.records import GripConfig
from gripforce.data.streams import StreamCodec
from gripforce.errors import ConfigError
from gripforce.experiment.pull import PullLimits, StepProfile, TwistLimits, TwistProfile
from gripforce.labels import TWIST_LABELS, LabelParams
from gripforce.legacy import campaign_as_hashed, migrate_rig_gripper
from gripforce.parts import Part, PoseRange, builtin_parts, load_part
from gripforce.rig.config_arm import UR5eConfig
from gripforce.rig.config_gripper import GripperConfig
from gripforce.rig.config_tactile import SensorCalibration
from gripforce.sensors import SensorChoice, jaw_sensors
from gripforce.wrench import PullName

if TYPE_CHECKING:
    from gripforce.sim.shapes import PartSpec

__all__ = [
    "SimulatedRigConfig",
    "RealRigConfig",
    "PartChoice",
    "GripGrid",
    "PullPlan",
    "StreamPlan",
    "Campaign",
    "PlannedTrial",
]


class GeneratedParts(ConfigModel):
    """Seeded generated training parts (gripforce.sim.families), added to a simulated campaign."""

    count: within(1, 200, int) = Field(
        description="How many parts; the kinds take turns (gear, bearing, shaft, gear, ...)."
    )
    seed: Seed = Field(0, description="Seed of the draw; another seed gives other parts.")
    kinds: list[Literal["gear", "bearing", "shaft"]] = Field(
        default_factory=lambda: ["gear", "bearing", "shaft"],
        min_length=1,
        description="Which kinds take turns.",
    )


class SimulatedRigConfig(ConfigModel):
    """The simulated rig (the default)."""

    kind: Literal["simulated"] = "simulated"
    seed: Seed = Field(
        0, description="Rig seed; every trial's randomness derives from it and the grip configuration."
    )
    sensor: SensorChoice = Field(
        "gelsight_r15",
        description="The tactile sensor, one name for both jaws or {left: ..., right: ...}: gelsight_r15 or "
        "gelsight_mini (the DIGIT has no simulator; docs/sensors.md).",
    )
    unit_seed: Seed | None = Field(
        None,
        description="Seed of the simulated sensor units' appearance (docs/sensors.md, 'Sensor units'); "
        "None: the rig seed. Another seed records the same grips, labels included, on other units.",
    )
    sensor_units: within(1, 64, int) = Field(
        1,
        description="How many units each jaw's sensor is drawn as; each trial is recorded on one of them, "
        "fixed by its seed (train on several to be robust to the unit in hand).",
    )
    image_size: tuple[within(16, 4096, int), within(12, 4096, int)] = Field(
        (640, 480), description="Rendered image size (w, h), px."
    )
    marker_gel: bool = Field(
        False,
        description="Draw a marker gel's printed dots in every rendered frame, moving with the gel's shear "
        "in a pull (a GelSight Mini's lattice; docs/simulator.md, 'The marker gel'): what the slip monitor "
        "follows.",
    )
    part_files: list[Path] = Field(
        default_factory=list,
        description="Extra parts (YAML files, relative to the campaign file; docs/simulator.md for the "
        "form).",
    )
    sim: dict[str, Any] = Field(
        default_factory=dict, description="Overrides of the simulator's constants (SimConfig fields)."
    )
    generated_parts: GeneratedParts | None = Field(
        None,
        description="Also pull on this many generated training parts (docs/simulator.md, 'Generated parts').",
    )

    @model_validator(mode="after")
    def _simulated_sensors(self) -> SimulatedRigConfig:
        from gripforce.sensors import sensor_spec

        for side, name in self.jaw_sensors().items():
            if sensor_spec(name).taxim_calibration is None:
                raise FieldError(
                    ("sensor",),
                    f"the {side} jaw's '{name}' has no simulator (no calibration ships that the project "
                    "could "
                    "validate; docs/sensors.md): simulate gelsight_r15 or gelsight_mini",
                )
        return self

    def jaw_sensors(self) -> dict[str, str]:
        """Each jaw's sensor name."""
        return jaw_sensors(self.sensor)


class SensorSource(ConfigModel):
    """One jaw's sensor unit: where it streams from, and its image calibration."""

    source: str = Field(
        description="A device index, a /dev/v4l/by-id path or an MJPEG URL; a GelSight Mini also by its "
        "camera's name or serial (e.g. 'GelSight Mini R0B 2BG8-8F6N'); a DIGIT by its serial (e.g. D20576)."
    )
    calibration: SensorCalibration = Field(
        default_factory=SensorCalibration,
        description="Crop, unwarp and flip (docs/rig.md, 'Sensor calibration').",
    )
    stream: Literal["QVGA", "VGA"] = Field(
        "QVGA",
        description="A DIGIT's stream: QVGA (320 x 240, 60 or 30 fps) or VGA (640 x 480, 30 or 15 fps).",
    )
    fps: within(1, 120, int) | None = Field(
        None, description="A DIGIT's frame rate (one its stream offers); None: the stream's fastest."
    )
    raw_size: tuple[within(16, 8192, int), within(12, 8192, int)] | None = Field(
        None,
        description="A GelSight Mini's camera frame (w, h) where the camera is set to another mode than its "
        "native 3280 x 2464; None: the native size.",
    )


class RealRigConfig(ConfigModel):
    """The paper's rig: UR5e over RTDE, WSG-50 over its text interface, two GelSight R1.5."""

    kind: Literal["real"] = "real"
    arm: UR5eConfig
    part_files: list[Path] = Field(
        default_factory=list,
        description="Extra parts (YAML files, relative to the campaign file): name, role and surfaces "
        "with their pose ranges; the real rig needs no shape or material.",
    )
    sensor: SensorChoice = Field(
        "gelsight_r15",
        description="The tactile sensors: one name for both jaws or {left: ..., right: ...}: gelsight_r15, "
        "gelsight_mini or digit (docs/sensors.md).",
    )
    gripper: GripperConfig = Field(
        description="The gripper: {kind: wsg50, host, port} or {kind: robotiq, link: modbus-rtu | "
        "urcap-socket, ...} (docs/rig.md); the older gripper_host and gripper_port name a WSG-50."
    )
    left_sensor: SensorSource
    right_sensor: SensorSource
    image_size: tuple[within(16, 4096, int), within(12, 4096, int)] = Field(
        (640, 480),
        description="The images recorded (w, h), px; each sensor's calibration.output_size must match.",
    )
    grip_widths_mm: dict[str, dict[str, within(0.5, 110)]] = Field(
        default_factory=dict,
        description="Per part and surface, the part's nominal width between the jaws, mm: what the WSG-50's "
        "GRIP command takes (it closes fast to just outside it, then slowly onto the part).",
    )
    width_tolerance_mm: within(0.1, 20) = Field(
        3.0,
        description="The opening the gripper reports after GRIP may differ from the nominal width by this "
        "much, mm; beyond it the grip is a fault (wrong part, wrong surface, a part not seated).",
    )

    def jaw_sensors(self) -> dict[str, str]:
        """Each jaw's sensor name."""
        return jaw_sensors(self.sensor)

    @model_validator(mode="before")
    @classmethod
    def _legacy_gripper(cls, data: Any) -> Any:
        return migrate_rig_gripper(data) if isinstance(data, dict) else data

    @model_validator(mode="after")
    def _sizes_match(self) -> RealRigConfig:
        for side, sensor in (("left_sensor", self.left_sensor), ("right_sensor", self.right_sensor)):
            if tuple(sensor.calibration.output_size) != tuple(self.image_size):
                raise ValueError(
                    f"{side}.calibration.output_size {list(sensor.calibration.output_size)} differs from "
                    f"image_size {list(self.image_size)}"
                )
        return self


def _rig_kind(value: Any) -> str:
    """The rig's tag: ``kind``, or the simulated rig where the campaign leaves it out."""
    return kind_of(value, "simulated")


RigConfig = Annotated[
    Annotated[SimulatedRigConfig, Tag("simulated")] | Annotated[RealRigConfig, Tag("real")],
    Discriminator(
        _rig_kind,
        custom_error_type="rig_kind",
        custom_error_message="rig.kind must be 'simulated' (the default) or 'real'",
    ),
]

MAX_PLAN_TRIALS = 1_000_000
"""The most grip configurations a campaign's grid may expand to, and the most trials its plan
may hold (the paper's: 40,000 of each); both checked before anything is built."""


class PartChoice(ConfigModel):
    """One part of the campaign, by name (built-in or from ``rig.part_files``)."""

    name: str
    role: Literal["train", "validation"] | None = Field(
        None, description="Override the part's default split."
    )
    surfaces: list[str] | None = Field(None, description="A subset of the part's surfaces (default: all).")
    poses: dict[str, dict[str, Any]] = Field(
        default_factory=dict, description="Per surface, overrides of its pose range fields."
    )


class GripGrid(ConfigModel):
    """The grip forces of the grid and the gripper's motion."""

    forces_n: list[within(20, 60)] = Field(
        default_factory=lambda: [float(f) for f in range(20, 61, 5)],
        min_length=1,
        description="Grip forces F_G per jaw, N (the paper: 20..60 N in 5 N steps).",
    )
    opening_mm: within(1, 110) = Field(
        110.0,
        description="The jaws are opened to this (GCL MOVE) before every approach, mm; it must exceed every "
        "part's nominal width (rig.grip_widths_mm) with room to spare.",
    )
    speed_mm_s: within(1, 420) = Field(50.0, description="Closing speed, mm/s.")


class TwistPlan(ConfigModel):
    """The twist's staircase, limits and label rule, in N m and degrees (docs/campaign.md, "The
    twist"). Used only where ``directions`` lists ``twist``."""

    profile: TwistProfile = Field(default_factory=TwistProfile)
    limits: TwistLimits = Field(default_factory=TwistLimits)
    labels: LabelParams = Field(
        default_factory=lambda: TWIST_LABELS.model_copy(),
        description="The label rule in N m: epsilon_n, f_min_n and f_max_norm_n are torques here.",
    )


class StreamPlan(ConfigModel):
    """Record each pull's tactile frame stream beside its force log (docs/monitor.md, "In the
    pull experiment"): both jaws' frames from the first control cycle to the stop."""

    rate_hz: within(1, 120) = Field(
        25.0,
        description="Frames a second; at most each jaw's sensor's frame rate (the Mini's 25, the R1.5's 30, "
        "the DIGIT's 60).",
    )
    size: tuple[within(16, 1280, int), within(12, 960, int)] = Field(
        (320, 240),
        description="The stream's frames (w, h), px: each jaw's frame resized with area averaging (the "
        "simulated rig renders at this size); 320 x 240 is the size the slip monitor's settings hold at.",
    )
    codec: StreamCodec = Field(
        "jpeg",
        description="jpeg (quality 95, as a Mini's camera sends its frames) or png (exact, some ten times "
        "larger).",
    )


class PullPlan(ConfigModel):
    """Which ways each grip is pulled (docs/simulator.md, "The permitted wrench")."""

    directions: list[PullName] = Field(
        default_factory=lambda: ["z"],
        min_length=1,
        description="Pull directions, each a trial of its own: z (the paper's pull), y (across it), an angle "
        "in degrees from +y towards +z in the contact plane, or twist (a torque about the closing axis). On "
        "the real rig, other than z needs rig.arm.closing_axis.",
    )
    twist: TwistPlan = Field(default_factory=TwistPlan)
    stream: StreamPlan | None = Field(
        None, description="Record each pull's tactile frame stream (None: the grip's two images only)."
    )

    @field_validator("directions")
    @classmethod
    def _once_each(cls, names: list[str]) -> list[str]:
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"{dupes} listed more than once")
        return names


class Campaign(ConfigModel):
    """A pull campaign."""

    name: str = "campaign"
    rig: RigConfig = Field(default_factory=SimulatedRigConfig)
    parts: list[PartChoice] = Field(
        default_factory=lambda: [
            PartChoice(name=n)
            for n in ("gear", "ball_bearing", "axle_long", "gear_1", "gear_2", "pinion_shaft")
        ],
        min_length=1,
    )
    grip: GripGrid = Field(default_factory=GripGrid)
    repeats: within(1, 100, int) = Field(1, description="Trials per grip configuration.")
    profile: StepProfile = Field(default_factory=StepProfile)
    limits: PullLimits = Field(default_factory=PullLimits)
    pull: PullPlan = Field(default_factory=PullPlan)
    labels: LabelParams = Field(default_factory=LabelParams)
    sample: dict[Literal["train", "validation"], positive(int)] = Field(
        default_factory=dict,
        description="Draw this many configurations per role from the grid (seeded); default: the whole grid.",
    )
    sample_seed: Seed = Field(0, description="Seed of the draw that ``sample`` makes.")
    on_fault: Literal["continue", "stop"] = Field(
        "continue", description="After a device fault: record it and go on, or stop."
    )

    source: Path | None = Field(None, exclude=True, description="The file it was loaded from (set by load).")
    _resolved: tuple[str, dict[str, Part]] | None = PrivateAttr(None)
    _simulated: tuple[str, dict[str, PartSpec]] | None = PrivateAttr(None)

    @model_validator(mode="after")
    def _unique_parts(self) -> Campaign:
        names = [p.name for p in self.parts]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"parts: {dupes} listed more than once")
        return self

    @model_validator(mode="after")
    def _stream_within_the_sensors_rate(self) -> Campaign:
        """A stream faster than a jaw's camera would repeat its frames (a real rig) or invent
        frames no sensor of that model delivers (the simulated one)."""
        from gripforce.sensors import sensor_spec

        plan = self.pull.stream
        if plan is None:
            return self
        for side, name in self.rig.jaw_sensors().items():
            spec = sensor_spec(name)
            if plan.rate_hz > spec.native_fps:
                raise FieldError(
                    ("pull", "stream", "rate_hz"),
                    f"{plan.rate_hz:g} Hz: must be at most {spec.native_fps:g} Hz, the frame rate of the "
                    f"{side} jaw's {spec.title}",
                )
        return self

    @classmethod
    def load(cls, path: str | Path) -> Campaign:
        from gripforce.config import load_config

        campaign = load_config(cls, path)
        campaign.source = Path(path).resolve()
        campaign.check()
        return campaign

    def _check_torque_noise(self, noise_nm: float, field: str, rig: str) -> None:
        """A twist's label needs a torque reading that stays inside its band while the part
        holds: epsilon at least 2.5 sigma of the wrist's torque noise, as the paper's 3 N is of
        the UR5e's 1.17 N force noise."""
        eps = self.pull.twist.labels.epsilon_n
        if eps < 2.5 * noise_nm:
            default = "; the UR5e datasheet's 0.2 N m precision by default" if rig == "simulated" else ""
            raise ConfigError(
                f"{self._file_name}: pull.directions has twist, but the "
                f"{rig} wrist's torque noise ({field} = {noise_nm:.4g} N m{default}) is more than "
                f"epsilon / 2.5 = {eps / 2.5:.4g} N m (pull.twist.labels.epsilon_n = {eps:g} N m): its "
                "readings would leave the band while the part holds, and the twists' capacities, "
                "0.04-0.22 N m, would drown in it. Set your wrist F/T sensor's torque noise "
                "(docs/campaign.md, 'The twist')"
            )

    def check(self) -> dict[str, Part]:
        """What the loader cannot see field by field: the parts and their pose overrides,
        ``rig.sim`` and the simulated parts' shapes, and the plan's size (before anything is
        built). Returns the resolved parts.

        Raises:
            ConfigError: naming the file, the field, the value and the rule.
        """
        parts = self.resolved_parts()
        other = [d for d in self.pull.directions if d != "z"]
        if other and isinstance(self.rig, RealRigConfig) and self.rig.arm.closing_axis is None:
            raise ConfigError(
                f"{self._file_name}: pull.directions {other} on the real rig "
                "need rig.arm.closing_axis: which way along tool x the gripper frame's x points, which "
                "decides where y is (docs/rig.md, 'Pulls along other directions')"
            )
        if isinstance(self.rig, SimulatedRigConfig):
            from gripforce.sim.config import SimConfig

            sim = validate_part(SimConfig, self.rig.sim, self.source, ("rig", "sim"))
            self.simulated_parts()
            if "twist" in self.pull.directions:
                self._check_torque_noise(
                    sim.pull.torque_noise_nm, "rig.sim.pull.torque_noise_nm", "simulated"
                )
        elif "twist" in self.pull.directions:
            noise = self.rig.arm.torque_noise_nm
            if noise is None:
                raise ConfigError(
                    f"{self._file_name}: pull.directions has twist, but "
                    "rig.arm.torque_noise_nm is not given: state your wrist F/T sensor's torque noise (one "
                    "sigma, N m; the UR5e's own reads to 0.2 N m, 0.067 N m as one sigma), which decides "
                    "whether a twist can be labelled (docs/campaign.md, 'The twist')"
                )
            self._check_torque_noise(noise, "rig.arm.torque_noise_nm", "real")
        # the grid's configurations are built before the sample is drawn; the plan holds the
        # configurations drawn, each pulled along every direction
        per_pose = len(self.grip.forces_n) * self.repeats
        configs = dict.fromkeys(("train", "validation"), 0)
        for part in parts.values():
            configs[part.role] += per_pose * sum(pr.count() for pr in part.faces.values())
        grid = sum(configs.values())
        if grid > MAX_PLAN_TRIALS:
            raise ConfigError(
                f"{self._file_name}: the grid expands to {grid:,} grip configurations, more than the "
                f"{MAX_PLAN_TRIALS:,} a campaign may hold (coarser *_step_* fields, fewer parts or forces)"
            )
        drawn = sum(min(self.sample.get(role, n), n) for role, n in configs.items())
        trials = drawn * len(self.pull.directions)
        if trials > MAX_PLAN_TRIALS:
            raise ConfigError(
                f"{self._file_name}: the plan holds {trials:,} trials ({drawn:,} grip configurations, "
                f"each pulled along {len(self.pull.directions)} directions), more than the "
                f"{MAX_PLAN_TRIALS:,} a campaign may hold (a smaller sample, coarser *_step_* fields, fewer "
                "parts, forces or directions)"
            )
        return parts

    @property
    def _file_name(self) -> str:
        """What an error names the campaign by: its file's name, where it came from one."""
        return self.source.name if self.source else "campaign"

    def fingerprint(self) -> str:
        """A hash of everything that decides the trials' content (not ``on_fault``, nor where the
        open jaws wait before the approach)."""
        data = self.model_dump(mode="json", exclude={"on_fault": True, "grip": {"opening_mm": True}})
        return hashlib.sha256(json.dumps(campaign_as_hashed(data), sort_keys=True).encode()).hexdigest()

    def nominal_width_mm(self, part: str, face: str) -> float | None:
        """The part's nominal width between the jaws on this surface (real rig), or None (the
        simulated rig, whose gripper closes on the geometry itself)."""
        if isinstance(self.rig, RealRigConfig):
            return self.rig.grip_widths_mm[part][face]
        return None

    def resolved_parts(self) -> dict[str, Part]:
        """The campaign's parts with roles, surfaces and pose overrides applied, and on the
        simulated rig its generated parts. The part files are read once per campaign (again
        only if its ``parts`` or ``rig`` change); the dict is the caller's to change."""
        key = self._parts_key()
        if self._resolved is None or self._resolved[0] != key:
            self._resolved = (key, self._resolve_parts())
        return dict(self._resolved[1])

    def part_file_digests(self) -> dict[str, str]:
        """The sha256 of each part file the campaign grips, and of its mesh's where its shape is
        a mesh, by part name: the files' content, which the fingerprint (naming the files) does
        not hash. A dataset records them, and a resume refuses a part file changed since
        (:func:`~gripforce.experiment.runner.open_campaign_dataset`). The parts are the resolved
        ones (read once per campaign); the built-in parts are the package's own."""
        base = self.source.parent if self.source else Path.cwd()
        files = {(f if f.is_absolute() else base / f).resolve() for f in self.rig.part_files}
        out = {}
        for name, part in self.resolved_parts().items():
            if part.source is None or part.source not in files:
                continue
            digest = hashlib.sha256(part.source.read_bytes())
            shape = part.shape or {}
            if shape.get("kind") == "mesh" and isinstance(shape.get("path"), str):
                mesh = part.source.parent / shape["path"]
                if mesh.is_file():  # a missing mesh is refused, naming it, when the part is simulated
                    digest.update(mesh.read_bytes())
            out[name] = digest.hexdigest()
        return out

    def _parts_key(self) -> str:
        """What the resolved parts depend on: the file they are relative to, ``parts`` and ``rig``."""
        return f"{self.source}|{self.model_dump_json(include={'parts', 'rig'})}"

    def simulated_parts(self) -> dict[str, PartSpec]:
        """The resolved parts as the simulator sees them, shapes and materials validated (the
        simulated rig only; the sim layer is imported here alone)."""
        from gripforce.sim.shapes import PartSpec

        key = self._parts_key()
        if (
            self._simulated is None or self._simulated[0] != key
        ):  # validated once: at load, then the rig reuses it
            self._simulated = (
                key,
                {name: PartSpec.from_part(part) for name, part in self.resolved_parts().items()},
            )
        return dict(self._simulated[1])

    def _resolve_parts(self) -> dict[str, Part]:
        available = builtin_parts()
        base = self.source.parent if self.source else Path.cwd()
        for file in self.rig.part_files:
            part = load_part(file if file.is_absolute() else base / file)
            available[part.name] = part
        out = {}
        for i, choice in enumerate(self.parts):
            if choice.name not in available:
                raise ConfigError(
                    f"parts: no part named '{choice.name}' (have: {', '.join(sorted(available))})"
                )
            part = available[choice.name]
            faces = dict(part.faces)
            if choice.surfaces is not None:
                unknown = set(choice.surfaces) - set(faces)
                if unknown:
                    raise ConfigError(
                        f"parts: {choice.name}: unknown surfaces {sorted(unknown)} (has: {', '.join(faces)})"
                    )
                faces = {f: faces[f] for f in choice.surfaces}
            for face, override in choice.poses.items():
                if face not in faces:
                    raise ConfigError(
                        f"parts: {choice.name}: poses for unknown surface '{face}' (has: {', '.join(faces)})"
                    )
                faces[face] = validate_part(
                    PoseRange,
                    {**faces[face].model_dump(), **override},
                    self.source,
                    ("parts", i, "poses", face),
                )
            out[part.name] = part.model_copy(update={"faces": faces, "role": choice.role or part.role})
        if isinstance(self.rig, SimulatedRigConfig) and self.rig.generated_parts is not None:
            from gripforce.sim.families import generate_parts

            gen = self.rig.generated_parts
            for name, spec in generate_parts(gen.count, gen.seed, tuple(gen.kinds)).items():
                if name in out:
                    raise ConfigError(
                        f"parts: '{name}' is listed and also a generated part (rig.generated_parts); rename "
                        "it"
                    )
                out[name] = spec.as_part()
        return out

    def plan(self) -> list[PlannedTrial]:
        """Every trial of the campaign in a fixed order (part, surface, pose, force, repeat, pull
        direction); ``sample`` draws configurations, and each one drawn is pulled along every
        direction, so the directions' trials share their grips."""
        parts = self.check()
        by_role: dict[str, list[tuple[str, str, float, float, float, float, int]]] = {
            "train": [],
            "validation": [],
        }
        for part in parts.values():
            for face, pr in part.faces.items():
                ys, zs, ts = pr.grid()
                for y in ys:
                    for z in zs:
                        for t in ts:
                            for f in self.grip.forces_n:
                                for r in range(self.repeats):
                                    by_role[part.role].append(
                                        (part.name, face, float(y), float(z), float(t), float(f), r)
                                    )
        plan = []
        rng = np.random.default_rng(self.sample_seed)
        for role, configs in by_role.items():
            want = self.sample.get(role)
            if want is not None:
                if want > len(configs):
                    raise ConfigError(
                        f"sample.{role} = {want}: the grid has only {len(configs)} {role} configurations"
                    )
                keep = np.sort(rng.choice(len(configs), size=want, replace=False))
                configs = [configs[i] for i in keep]
            plan.extend(PlannedTrial(GripConfig(*c, d), role) for c in configs for d in self.pull.directions)
        return plan


class PlannedTrial:
    """One trial of the plan: its grip configuration and the split it joins."""

    __slots__ = ("grip", "role")

    def __init__(self, grip: GripConfig, role: str) -> None:
        self.grip = grip
        self.role = role
