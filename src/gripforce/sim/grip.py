"""One grip on the simulated rig: where each jaw's pad lies on the part, the contact it makes
under the grip force, and the slip force that results."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gripforce.sim.config import SimConfig
from gripforce.sim.contact import NO_CONTACT_MM, Contact, PadGrid, gel_dome, solve_contact
from gripforce.sim.parts import PartSpec, Side
from gripforce.sim.slip import JawCapacity, jaw_capacity, slip_force

__all__ = ["GripPose", "SimulatedGrip", "surface_coords", "simulate_grip", "height_map"]

SIDES: tuple[Side, Side] = ("left", "right")


@dataclass(frozen=True)
class GripPose:
    """The grip pose on a part's surface: pad centre (y, z) in mm, rotation theta in degrees."""

    y_mm: float
    z_mm: float
    theta_deg: float


def surface_coords(pose: GripPose, side: Side, grid: PadGrid) -> tuple[np.ndarray, np.ndarray]:
    """Surface coordinates ``(a, c)`` (mm) under each pad cell.

    The right jaw faces the left one, so its image is the mirror of the left's: its cell at
    image column ``wy`` lies at ``-wy`` in the part's frame. theta turns the pad about the
    closing axis.
    """
    wy, wz = grid.coords()
    if side == "right":
        wy = -wy
    t = np.deg2rad(pose.theta_deg)
    a = pose.y_mm + np.cos(t) * wy - np.sin(t) * wz
    c = pose.z_mm + np.sin(t) * wy + np.cos(t) * wz
    return a, c


@dataclass(frozen=True)
class SimulatedGrip:
    """The solved grip: contacts at the physics grid, capacities and the true slip force."""

    part: PartSpec
    face: str
    pose: GripPose
    grip_force_n: float
    contacts: dict[Side, Contact]
    capacities: dict[Side, JawCapacity]
    slip_force_n: float

    def summary(self) -> dict[str, float | dict[str, float]]:
        """Indentation, area and capacity terms per jaw, and the slip force (for JSON)."""
        return {
            "slip_force_n": self.slip_force_n,
            **{
                side: {
                    "indentation_mm": self.contacts[side].indentation_mm,
                    "contact_area_mm2": self.contacts[side].area_mm2,
                    "approach_mm": self.contacts[side].approach_mm,
                    "friction_n": self.capacities[side].friction_n,
                    "adhesion_n": self.capacities[side].adhesion_n,
                    "edge_n": self.capacities[side].edge_n,
                    "cut_fraction": self.capacities[side].cut_fraction,
                }
                for side in SIDES
            },
        }


def simulate_grip(
    part: PartSpec, face: str, pose: GripPose, grip_force_n: float, cfg: SimConfig, rng: np.random.Generator
) -> SimulatedGrip:
    """Solve both jaws' contacts under F_G and the slip force of eq. (5).

    Raises:
        GripMissError: a jaw does not touch the part (well enough) at this pose.
    """
    grid = PadGrid(*cfg.gel.physics_grid)
    dome = gel_dome(grid.width, grid.height)
    contacts, capacities = {}, {}
    for side in SIDES:
        depth = part.depth(face, side, *surface_coords(pose, side, grid))
        where = (
            f"part {part.name}, {face}, y = {pose.y_mm:g} mm, z = {pose.z_mm:g} mm, "
            f"theta = {pose.theta_deg:g} deg, {side} jaw"
        )
        contacts[side] = solve_contact(
            depth, dome, grip_force_n, cfg.gel.stiffness_n_per_mm3, grid.cell_area_mm2,
            cfg.gel.min_contact_mm2, cfg.gel.max_indentation_mm, where,
        )
        capacities[side] = jaw_capacity(contacts[side], grip_force_n, part.material, pose.theta_deg, cfg.slip)
    f_slip = slip_force(capacities["left"], capacities["right"], part.material, cfg.slip, rng)
    return SimulatedGrip(part, face, pose, grip_force_n, contacts, capacities, f_slip)


def height_map(grip: SimulatedGrip, side: Side, width: int, height: int) -> np.ndarray:
    """The part's surface for taxim at ``width`` x ``height``: mm from the dome's top, negative
    towards the camera, pressed in by the approach solved at the physics grid."""
    grid = PadGrid(width, height)
    depth = grip.part.depth(grip.face, side, *surface_coords(grip.pose, side, grid))
    hm = depth - grip.contacts[side].approach_mm
    return np.where(np.isfinite(hm), np.minimum(hm, NO_CONTACT_MM), NO_CONTACT_MM).astype(np.float32)
