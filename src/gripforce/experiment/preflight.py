"""``gripforce rig check``: connect to every device of a campaign, say what is there, move nothing."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from gripforce.errors import ConfigError, GripforceError
from gripforce.experiment.campaign import Campaign, RealRigConfig
from gripforce.rig.base import GripperState
from gripforce.rig.config_gripper import ForceMapConfig

__all__ = ["DeviceReport", "check_rig", "snapshot", "calibrate_grip", "CALIBRATION_REGISTERS"]

CALIBRATION_REGISTERS = (0, 32, 64, 96, 128, 160, 192, 224, 255)
"""The force settings a grip-force calibration measures by default."""


@dataclass
class DeviceReport:
    device: str
    ok: bool | None
    """True: found and answering; False: a fault."""
    detail: str


def check_rig(campaign: Campaign) -> list[DeviceReport]:
    """One report per device. Only queries: no motion, no force, no grip."""
    rig = campaign.rig
    if not isinstance(rig, RealRigConfig):
        parts = campaign.resolved_parts()
        return [
            DeviceReport(
                "simulated rig",
                True,
                f"{len(parts)} parts: {', '.join(parts)}; images "
                f"{rig.image_size[0]}x{rig.image_size[1]}, seed {rig.seed}",
            )
        ]
    from gripforce.rig.arm import probe_arm
    from gripforce.rig.config_gripper import RobotiqConfig, gripper_title
    from gripforce.rig.grippers import open_gripper
    from gripforce.rig.tactile import open_sensor
    from gripforce.sensors import sensor_spec

    names = rig.jaw_sensors()
    robotiq = isinstance(rig.gripper, RobotiqConfig)

    def gripper() -> str:
        with open_gripper(rig.gripper) as g:
            raw = g.status() if robotiq else None  # type: ignore[attr-defined]
            s = g.state() if raw is None else g.state_of(raw)  # type: ignore[attr-defined]
        text = f"state {s.state}, opening {s.width_mm:.1f} mm, force {s.force_n:.1f} N"
        if raw is not None:
            from gripforce.rig.robotiq import fault_text

            text += (
                f" (gSTA {raw.gsta}, gOBJ {raw.gobj}, position count {raw.gpo}"
                + (f", fault 0x{raw.gflt:02X}: {fault_text(raw.gflt)}" if raw.gflt else "")
                + ")"
            )
        # left so: acknowledging or activating here would be a decision rig check must not take
        if s.state == "ERROR" and robotiq:
            text += (
                "; faulted or not activated: acquire resets and activates it (the fingers run their full "
                "stroke) once the arm is still"
            )
        elif s.state == "ERROR":
            text += (
                "; fast-stopped or faulted (a client that left without BYE?): acquire acknowledges it and "
                "homes once the arm is still"
            )
        elif s.state == "HOLDING":
            text += "; it holds a part: acquire homes it open before the arm moves"
        return text

    def sensor(side: str, source) -> str:
        with open_sensor(names[side], source) as cam:
            f = cam.read()
        return f"frame {f.image.shape[1]}x{f.image.shape[0]}, mean level {f.image.mean():.0f}"

    checks = [
        (f"UR5e at {rig.arm.host}", lambda: probe_arm(rig.arm)),
        (gripper_title(rig.gripper), gripper),
        (
            f"{sensor_spec(names['left']).title} left ({rig.left_sensor.source})",
            lambda: sensor("left", rig.left_sensor),
        ),
        (
            f"{sensor_spec(names['right']).title} right ({rig.right_sensor.source})",
            lambda: sensor("right", rig.right_sensor),
        ),
    ]
    reports = []
    for device, check in checks:
        try:
            reports.append(DeviceReport(device, True, check()))
        except GripforceError as exc:  # the driver's message, without the device it already names
            reports.append(DeviceReport(device, False, str(exc).replace(f"{device}: ", "")))
    return reports


def snapshot(campaign: Campaign, out: Path, raw: bool = False) -> list[Path]:
    """One frame from each sensor of a real rig as ``left.png`` and ``right.png`` in ``out``:
    calibrated (as the campaign records them) or, with ``raw``, as the camera delivers them
    (RGB, uncropped, unflipped: to read the calibration's crop and corners from)."""
    rig = campaign.rig
    if not isinstance(rig, RealRigConfig):
        raise ConfigError(
            "rig snapshot: the campaign's rig is simulated; use 'gripforce sim render' for its images"
        )
    from gripforce.data.images import encode_png
    from gripforce.rig.tactile import open_sensor

    out.mkdir(parents=True, exist_ok=True)
    written = []
    for side, sensor in (("left", rig.left_sensor), ("right", rig.right_sensor)):
        with open_sensor(rig.jaw_sensors()[side], sensor) as cam:
            image = cam.read_raw().image if raw else cam.read().image
        path = out / f"{side}.png"
        path.write_bytes(encode_png(image))
        written.append(path)
    return written


def calibrate_grip(
    campaign: Campaign,
    read_gauge: Callable[[int, GripperState], float],
    registers: Sequence[int] = CALIBRATION_REGISTERS,
    source: str = "a force gauge between the fingertips",
    speed_mm_s: float = 20.0,
) -> ForceMapConfig:
    """A Robotiq's measured force map: at each force register it closes on the gauge, asks
    ``read_gauge(register, state)`` for the gauge's reading (N), and opens again. Only the
    gripper moves: the arm is not connected. The gripper must be activated already (activation
    runs the fingers through their stroke: ``acquire`` does it with the arm still)."""
    from datetime import date

    from gripforce.rig.config_gripper import RobotiqConfig, gripper_title
    from gripforce.rig.grippers import open_gripper

    rig = campaign.rig
    if not isinstance(rig, RealRigConfig) or not isinstance(rig.gripper, RobotiqConfig):
        raise ConfigError(
            "rig calibrate-grip: the campaign's gripper is not a Robotiq (a WSG-50 takes its grip force in N)"
        )
    if (
        list(registers) != sorted(set(registers))
        or len(registers) < 2
        or not 0 <= registers[0] <= registers[-1] <= 255
    ):
        raise ConfigError(
            f"--registers {list(registers)}: two or more force settings within 0..255, increasing"
        )
    newtons = []
    with open_gripper(rig.gripper) as gripper:
        for register in registers:
            state = gripper.grip_register(register, speed_mm_s)  # type: ignore[attr-defined]
            try:
                newtons.append(float(read_gauge(register, state)))
            finally:
                gripper.release()
    try:
        return ForceMapConfig(
            registers=list(registers),
            newtons=newtons,
            source=f"{source}, {gripper_title(rig.gripper)}, gripforce rig calibrate-grip {date.today()}",
        )
    except ValueError as exc:
        raise ConfigError(
            f"the gauge readings {newtons} N at force settings {list(registers)} do not make a force map "
            f"({exc}): measure again"
        ) from None
