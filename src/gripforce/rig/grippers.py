"""The gripper a campaign names (``rig.gripper``), opened: the one place that picks the driver."""

from __future__ import annotations

from typing import TYPE_CHECKING

from gripforce.rig.base import Gripper
from gripforce.rig.config_gripper import RobotiqConfig, WSG50Config

if TYPE_CHECKING:
    from gripforce.rig.robotiq import ForceMap

__all__ = ["open_gripper", "force_map_of"]


def force_map_of(cfg: RobotiqConfig) -> ForceMap:
    """The Robotiq's force map: the campaign's measured table, else the datasheet's range."""
    from gripforce.rig.robotiq import MODELS, ForceMap

    if cfg.force_map is None:
        return ForceMap.datasheet(MODELS[cfg.model])
    m = cfg.force_map
    return ForceMap(tuple(m.registers), tuple(m.newtons), True, m.source)


def open_gripper(cfg: WSG50Config | RobotiqConfig) -> Gripper:
    """The driver for ``cfg``, not yet connected (``with`` connects it)."""
    if isinstance(cfg, WSG50Config):
        from gripforce.rig.gripper import WSG50

        return WSG50(cfg.host, cfg.port)
    from gripforce.rig.robotiq import MODELS, ModbusLink, Robotiq, UrcapLink

    link: ModbusLink | UrcapLink
    if cfg.link == "urcap-socket":
        assert cfg.host is not None
        link = UrcapLink(cfg.host, cfg.port or 63352, cfg.timeout_s)
    else:
        link = ModbusLink(cfg.serial_port, cfg.host, cfg.port or 502, cfg.device_id, cfg.timeout_s)
    return Robotiq(
        link,
        MODELS[cfg.model],
        force_map_of(cfg),
        cfg.open_count,
        cfg.closed_count,
        motion_timeout_s=cfg.motion_timeout_s,
        activation_timeout_s=cfg.activation_timeout_s,
    )
