"""One grip on the simulated rig: where each jaw's pad lies on the part, the contact it makes
under the grip force, and the slip force that results."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from gripforce.contact_map import JawMap
from gripforce.limit_surface import LimitSurface
from gripforce.sensors import SENSORS, SensorSpec
from gripforce.sim.config import SimConfig
from gripforce.sim.contact import NO_CONTACT_MM, Contact, PadGrid, gel_dome, solve_contact
from gripforce.sim.marker_gel import GelMotion
from gripforce.sim.shapes import Material, PartSpec, Side
from gripforce.sim.slip import JawCapacity, expected_material, jaw_capacity, slip_force, trial_material
from gripforce.sim.wrench import jaw_cells
from gripforce.wrench import PullDirection

__all__ = ["GripPose", "SimulatedGrip", "surface_coords", "simulate_grip", "height_map"]

SIDES: tuple[Side, Side] = ("left", "right")
_R15_PAIR: Mapping[Side, SensorSpec] = {"left": SENSORS["gelsight_r15"], "right": SENSORS["gelsight_r15"]}


@dataclass(frozen=True)
class GripPose:
    """The grip pose on a part's surface: pad centre (y, z) in mm, rotation theta in degrees."""

    y_mm: float
    z_mm: float
    theta_deg: float


def surface_coords(
    pose: GripPose, side: Side, grid: PadGrid, motion: GelMotion | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Surface coordinates ``(a, c)`` (mm) under each pad cell.

    The right jaw faces the left one, so its image is the mirror of the left's: its cell at
    image column ``wy`` lies at ``-wy`` in the part's frame. theta turns the pad about the
    closing axis. ``motion``: the pad has slid over the part by ``motion.slide`` along the pull
    (or turned by it, in degrees, about the closing axis) since the grip.
    """
    wy, wz = grid.coords()
    if side == "right":
        wy = -wy
    if motion is not None and motion.slide:
        if motion.twist:
            r = np.deg2rad(motion.slide)
            wy, wz = np.cos(r) * wy - np.sin(r) * wz, np.sin(r) * wy + np.cos(r) * wz
        else:
            d = np.deg2rad(motion.direction_deg)
            wy, wz = wy + motion.slide * np.cos(d), wz + motion.slide * np.sin(d)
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
    material: Material
    """This trial's material (drawn from the shared prior, or the part's own with its spread)."""
    expected_slip_force_n: float
    """The slip force at the expected material (:func:`~gripforce.sim.slip.expected_material`):
    the best any image-only predictor can do; ``slip_force_n`` minus it is what no image shows."""
    shear_stiffness_n_per_mm: float
    """k_t of both pads, G (A_left + A_right) / h."""
    slid_clearance: dict[Side, np.ndarray]
    """depth - gel under each cell once the pad has slid ``slip.slide_mm`` along the pull (eq. 5)."""
    cfg: SimConfig
    sensors: Mapping[Side, SensorSpec] = field(default_factory=lambda: _R15_PAIR)
    """Each jaw's sensor: its pad's field of view and gel."""

    def slip_force_with(self, material: Material) -> float:
        """The slip force this grip would have with another material (an oracle that knows
        the geometry exactly but not the material)."""
        caps = _capacities(
            self.contacts, self.slid_clearance, self.grip_force_n, material, self.pose.theta_deg, self.cfg
        )
        return slip_force(caps["left"], caps["right"])

    def capacity_along(self, direction: PullDirection) -> float:
        """The capacity of a pull along ``direction`` with the other axes held, in its unit (N,
        N m for the twist): the slip force of eq. (3) itself for the paper's pull, else the limit
        surface's constrained capacity."""
        if direction.twist:
            return self.limit_surface().constrained("twist") / 1000.0
        if direction.beta_deg == 90.0:
            return self.slip_force_n
        return self.limit_surface().constrained(direction.beta_deg)

    def twist_stiffness(self) -> tuple[float, float]:
        """k_r, the pads' initial stiffness against a turn about the closing axis (N m per degree),
        and the contact's squared radius of gyration about it (mm^2).

        A thin gel layer in simple shear: a cell at r from the axis shears by r omega, so
        k_r = (G / h) sum r^2 dA over the cells in contact, the torsional counterpart of
        k_t = G A / h (polar moment of the contact area in place of the area)."""
        polar, area = 0.0, 0.0
        for side in SIDES:
            grid = PadGrid(*self.cfg.gel.physics_grid, fov_mm=self.sensors[side].fov_mm)
            wy, wz = grid.coords()
            c = self.contacts[side]
            touching = c.penetration_mm > 0
            polar += float(((wy**2 + wz**2) * touching).sum() * c.cell_area_mm2)
            area += float(touching.sum() * c.cell_area_mm2)
        k_r = self.cfg.gel.shear_modulus_mpa / self.cfg.gel.thickness_mm * polar  # N mm per rad
        return k_r / 1000.0 * np.pi / 180.0, polar / max(area, 1e-12)

    def lever_mm(self, direction: PullDirection) -> float:
        """The lever about the closing axis of a pull's resultant at slip along ``direction``, mm
        (:meth:`LimitSurface.lever_mm`): what the wrist's torque m_x over the pull force reads. The
        paper's pull takes it from the slide along z this grip has solved already (no depth
        query); other directions from the limit surface.

        Raises:
            ValueError: ``direction`` is the twist (its load is the torque itself)."""
        if direction.twist:
            raise ValueError("a twist has no lever: its load is the torque about the closing axis")
        if direction.beta_deg == 90.0:
            return self._z_surface.lever_mm(90.0)
        return self._own_surface.lever_mm(direction.beta_deg)

    @cached_property
    def _z_surface(self) -> LimitSurface:
        """The limit surface along +z alone with this trial's material, made once (the simulated
        wrist and the recorded truth both ask it for the z pull's lever)."""
        return self._surface(self.material, along_z_only=True)

    @cached_property
    def _own_surface(self) -> LimitSurface:
        """The limit surface with this trial's material, made once (a pull along y or an angle
        asks it for the capacity and then the lever)."""
        return self._surface(self.material, along_z_only=False)

    def limit_surface(self, material: Material | None = None, along_z_only: bool = False) -> LimitSurface:
        """Both jaws' limit surface (:mod:`gripforce.limit_surface`) with this trial's material, or
        ``material``. Costs eight depth queries per jaw (the deformation's slide directions), once
        per grip for its own material; with ``along_z_only`` none, the deformation known along +z
        alone (from the grip's own slid clearance): then only a slide along +z may be asked of it."""
        if material is None and not along_z_only:
            return self._own_surface
        return self._surface(self.material if material is None else material, along_z_only)

    @cached_property
    def _slid_memo(self) -> dict[tuple[Side, float], np.ndarray]:
        """The clearances under each jaw's cells after a slide, by jaw and slide direction, as the
        limit surfaces have asked for them: geometry alone, the same for every material, so each
        is a depth query once per grip however many materials a census takes."""
        return {}

    def _surface(self, m: Material, along_z_only: bool) -> LimitSurface:
        jaws = []
        memo = self._slid_memo
        for side in SIDES:
            grid = PadGrid(*self.cfg.gel.physics_grid, fov_mm=self.sensors[side].fov_mm)
            dome = gel_dome(grid.width, grid.height, self.sensors[side])
            a, c = surface_coords(self.pose, side, grid)
            wy, wz = grid.coords()
            y = -wy if side == "right" else wy  # the right pad's image is mirrored (surface_coords)
            t = np.deg2rad(self.pose.theta_deg)
            h = self.cfg.slip.slide_mm

            def slid(phi_deg: float, a=a, c=c, dome=dome, t=t, h=h, side=side) -> np.ndarray:
                if along_z_only:  # no material under any cell off +z: only +z's column is real
                    return self.slid_clearance[side] if phi_deg == 90.0 else np.full(a.shape, np.inf)
                if (side, phi_deg) not in memo:
                    dy, dz = h * np.cos(np.deg2rad(phi_deg)), h * np.sin(np.deg2rad(phi_deg))
                    da, dc = np.cos(t) * dy - np.sin(t) * dz, np.sin(t) * dy + np.cos(t) * dz
                    memo[side, phi_deg] = self.part.depth(self.face, side, a + da, c + dc) - dome
                return memo[side, phi_deg]

            jaws.append(
                jaw_cells(
                    self.contacts[side],
                    y,
                    wz,
                    slid,
                    m.mu,
                    m.adhesion_n_per_mm2,
                    m.lay_anisotropy,
                    self.pose.theta_deg - m.lay_deg,
                    self.cfg.slip.hysteresis_alpha,
                    h,
                )
            )
        return LimitSurface(tuple(jaws))

    def contact_maps(self) -> tuple[JawMap, JawMap]:
        """Each jaw's indentation map at the physics grid, with its gel's dome: what a perfect
        depth reconstruction of its tactile frame shows (:mod:`gripforce.contact_map`)."""
        maps = []
        for side in SIDES:
            sensor = self.sensors[side]
            grid = PadGrid(*self.cfg.gel.physics_grid, fov_mm=sensor.fov_mm)
            dome = gel_dome(grid.width, grid.height, sensor)
            maps.append(JawMap(self.contacts[side].penetration_mm, sensor.fov_mm, side == "right", dome))
        return maps[0], maps[1]

    def summary(self) -> dict[str, float | dict[str, float]]:
        """Indentation, area and capacity terms per jaw, and the slip force (for JSON)."""
        return {
            "slip_force_n": self.slip_force_n,
            "expected_slip_force_n": self.expected_slip_force_n,
            "shear_stiffness_n_per_mm": self.shear_stiffness_n_per_mm,
            "material": self.material.model_dump(mode="json"),
            **{
                side: {
                    "indentation_mm": self.contacts[side].indentation_mm,
                    "contact_area_mm2": self.contacts[side].area_mm2,
                    "approach_mm": self.contacts[side].approach_mm,
                    "friction_n": self.capacities[side].friction_n,
                    "adhesion_n": self.capacities[side].adhesion_n,
                    "deformation_n": self.capacities[side].deformation_n,
                }
                for side in SIDES
            },
        }


def simulate_grip(
    part: PartSpec,
    face: str,
    pose: GripPose,
    grip_force_n: float,
    cfg: SimConfig,
    rng: np.random.Generator,
    sensors: Mapping[Side, SensorSpec] = _R15_PAIR,
) -> SimulatedGrip:
    """Solve both jaws' contacts under F_G (each on its sensor's pad), draw the trial's
    material and give the slip force.

    Raises:
        GripMissError: a jaw does not touch the part (well enough) at this pose.
    """
    h = cfg.slip.slide_mm
    t = np.deg2rad(pose.theta_deg)
    slid_pose = GripPose(
        pose.y_mm - h * np.sin(t), pose.z_mm + h * np.cos(t), pose.theta_deg
    )  # the pad moved h along +z
    contacts, slid = {}, {}
    for side in SIDES:
        grid = PadGrid(*cfg.gel.physics_grid, fov_mm=sensors[side].fov_mm)
        dome = gel_dome(grid.width, grid.height, sensors[side])
        depth = part.depth(face, side, *surface_coords(pose, side, grid))
        where = (
            f"part {part.name}, {face}, y = {pose.y_mm:g} mm, z = {pose.z_mm:g} mm, "
            f"theta = {pose.theta_deg:g} deg, {side} jaw"
        )
        contacts[side] = solve_contact(
            depth,
            dome,
            grip_force_n,
            cfg.gel.stiffness_n_per_mm3,
            grid.cell_area_mm2,
            cfg.gel.min_contact_mm2,
            cfg.gel.max_indentation_mm,
            where,
        )
        slid[side] = part.depth(face, side, *surface_coords(slid_pose, side, grid)) - dome

    material = trial_material(part, cfg, rng)
    caps = _capacities(contacts, slid, grip_force_n, material, pose.theta_deg, cfg)
    expected = _capacities(contacts, slid, grip_force_n, expected_material(part, cfg), pose.theta_deg, cfg)
    k_t = cfg.gel.shear_modulus_mpa * sum(c.area_mm2 for c in contacts.values()) / cfg.gel.thickness_mm
    return SimulatedGrip(
        part,
        face,
        pose,
        grip_force_n,
        contacts,
        caps,
        slip_force(caps["left"], caps["right"]),
        material,
        slip_force(expected["left"], expected["right"]),
        k_t,
        slid,
        cfg,
        dict(sensors),
    )


def _capacities(
    contacts: dict[Side, Contact],
    slid: dict[Side, np.ndarray],
    grip_force_n: float,
    material: Material,
    theta_deg: float,
    cfg: SimConfig,
) -> dict[Side, JawCapacity]:
    return {
        side: jaw_capacity(
            contacts[side], slid[side], cfg.slip.slide_mm, grip_force_n, material, theta_deg, cfg.slip
        )
        for side in SIDES
    }


def height_map(
    grip: SimulatedGrip, side: Side, width: int, height: int, motion: GelMotion | None = None
) -> np.ndarray:
    """The part's surface for taxim at ``width`` x ``height``: mm from the dome's top, negative
    towards the camera, pressed in by the approach solved at the physics grid; with ``motion``,
    slid over the gel as a pull has slid it."""
    grid = PadGrid(width, height, fov_mm=grip.sensors[side].fov_mm)
    depth = grip.part.depth(grip.face, side, *surface_coords(grip.pose, side, grid, motion))
    hm = depth - grip.contacts[side].approach_mm
    return np.where(np.isfinite(hm), np.minimum(hm, NO_CONTACT_MM), NO_CONTACT_MM).astype(np.float32)
