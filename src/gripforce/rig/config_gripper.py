"""The real rig's gripper in a campaign (``rig.gripper``), apart from the drivers
(:mod:`gripforce.rig.gripper`, :mod:`gripforce.rig.robotiq`) so that loading a campaign imports
no driver."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Discriminator, Field, Tag, model_validator

from gripforce.config import ConfigModel, kind_of, within

__all__ = ["WSG50Config", "RobotiqConfig", "ForceMapConfig", "GripperConfig", "gripper_title"]


class WSG50Config(ConfigModel):
    """A Weiss WSG-50 over its GCL text interface on TCP."""

    kind: Literal["wsg50"] = "wsg50"
    host: str = Field(description="The WSG-50's address.")
    port: within(1, 65535, int) = Field(1000, description="Its GCL port.")


class ForceMapConfig(ConfigModel):
    """Grip force against the Robotiq's force register: a measured table, as ``gripforce rig
    calibrate-grip`` writes it (a gauge between the fingertips, docs/rig.md)."""

    registers: list[within(0, 255, int)] = Field(min_length=2, description="rFR values, increasing.")
    newtons: list[within(0.0, 1000.0)] = Field(
        min_length=2, description="The grip force measured at each, N, increasing."
    )
    source: str = Field(description="How and when it was measured (recorded with every trial).")

    @model_validator(mode="after")
    def _monotonic(self) -> ForceMapConfig:
        if len(self.registers) != len(self.newtons):
            raise ValueError("registers and newtons must have as many entries")
        for name, values in (("registers", self.registers), ("newtons", self.newtons)):
            if any(b <= a for a, b in zip(values, values[1:])):
                raise ValueError(f"{name} must increase")
        return self


class RobotiqConfig(ConfigModel):
    """A Robotiq 2F-85 or 2F-140 (docs/rig.md, "Robotiq 2F-85 / 2F-140")."""

    kind: Literal["robotiq"] = "robotiq"
    model: Literal["2f-85", "2f-140"] = Field("2f-85", description="Which gripper.")
    link: Literal["modbus-rtu", "urcap-socket"] = Field(
        description="modbus-rtu: RS-485 (a USB adapter, serial_port; or an RS-485-to-TCP gateway, host); "
        "urcap-socket: on the UR's tool flange, through the Robotiq URCap's socket on the controller (host)."
    )
    serial_port: str | None = Field(None, description="modbus-rtu: the adapter's device, /dev/ttyUSB0.")
    host: str | None = Field(
        None, description="urcap-socket: the UR controller; modbus-rtu: the gateway passing RTU frames."
    )
    port: within(1, 65535, int) | None = Field(
        None, description="Default 63352 (URCap socket) or 502 (a gateway)."
    )
    device_id: within(1, 247, int) = Field(
        9, description="modbus-rtu: the gripper's device id (9 as shipped)."
    )
    open_count: within(0, 254, int) = Field(
        0, description="The position count read at full opening (rig check shows it)."
    )
    closed_count: within(1, 255, int) = Field(
        230, description="The position count read with the fingertips closed on each other."
    )
    force_map: ForceMapConfig | None = Field(
        None, description="A measured force table; none: the datasheet's range, labelled uncalibrated."
    )
    timeout_s: within(0.05, 30.0) = Field(1.0, description="One request's answer, s.")
    motion_timeout_s: within(0.5, 120.0) = Field(10.0, description="A motion to finish, s.")
    activation_timeout_s: within(1.0, 120.0) = Field(15.0, description="An activation to finish, s.")

    @model_validator(mode="after")
    def _link_has_its_address(self) -> RobotiqConfig:
        if self.link == "urcap-socket" and (self.host is None or self.serial_port is not None):
            raise ValueError("link urcap-socket: give host (the UR controller), not serial_port")
        if self.link == "modbus-rtu" and (self.host is None) == (self.serial_port is None):
            raise ValueError("link modbus-rtu: give serial_port (an RS-485 adapter) or host (a gateway), one")
        if self.open_count >= self.closed_count:
            raise ValueError("open_count must be below closed_count")
        return self


GripperConfig = Annotated[
    Annotated[WSG50Config, Tag("wsg50")] | Annotated[RobotiqConfig, Tag("robotiq")],
    Discriminator(
        kind_of,
        custom_error_type="gripper_kind",
        custom_error_message="rig.gripper.kind must be 'wsg50' or 'robotiq'",
    ),
]


def gripper_title(cfg: WSG50Config | RobotiqConfig) -> str:
    """The gripper as reports name it: its model and where it is reached."""
    if isinstance(cfg, WSG50Config):
        return f"WSG-50 at {cfg.host}:{cfg.port}"
    model = {"2f-85": "Robotiq 2F-85", "2f-140": "Robotiq 2F-140"}[cfg.model]
    if cfg.link == "urcap-socket":
        return f"{model} at URCap socket {cfg.host}:{cfg.port or 63352}"
    where = cfg.serial_port or f"{cfg.host}:{cfg.port or 502}"
    return f"{model} at Modbus RTU {where}"
