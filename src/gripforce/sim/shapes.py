"""The simulator's parts: a catalog part (:mod:`gripforce.parts`) with its shape and material.

:meth:`PartSpec.from_part` validates a catalog part's ``shape`` and ``material`` (parametric
gearbox parts, or a mesh, see :mod:`gripforce.sim.mesh`); :meth:`PartSpec.depth` gives the
surface depth a jaw sees at surface coordinates, the input of the contact model.
"""

from __future__ import annotations

from functools import cache, cached_property
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from gripforce.config import ConfigModel, line_in_file, positive, validate_part, within
from gripforce.errors import ConfigError
from gripforce.parts import catalog
from gripforce.parts.catalog import Part, PoseRange
from gripforce.sim import geometry as geo
from gripforce.sim.mesh import MeshShape, load_mesh

__all__ = [
    "Material",
    "PartSpec",
    "GearShape",
    "BearingShape",
    "ShaftShape",
    "Side",
    "builtin_parts",
    "load_part",
    "part_from_mesh",
]

Side = Literal["left", "right"]


class Material(ConfigModel):
    """What no tactile image shows: the surface's friction and adhesion against the gel.

    The capacity model is in :mod:`gripforce.sim.slip`; the values of the built-in parts and
    their sources are in docs/simulator.md.
    """

    name: str = Field("steel", description="A person's name for material and finish.")
    mu: within(0.01, 1.0) = Field(0.2, description="Static friction coefficient of the gel on this surface.")
    kinetic_ratio: within(0.1, 1.0) = Field(0.75, description="Kinetic over static friction.")
    adhesion_n_per_mm2: within(0.0, 0.2) = Field(
        0.02, description="Adhesive shear strength per mm² of contact (Bowden-Tabor)."
    )
    lay_anisotropy: within(0.0, 0.5) = Field(
        0.0,
        description="a_lay: relative drop of mu when pulling along the machining lay, mu (1 - a_lay cos "
        "2(phi_pull - phi_lay)).",
    )
    lay_deg: within(-180, 180) = Field(
        0.0, description="phi_lay: direction of the machining lay in the surface's (a, c) frame, degrees."
    )
    trial_sigma: within(0.0, 0.3) = Field(
        0.04, description="Log-normal spread of mu and tau from trial to trial (wear, contamination)."
    )


class GearShape(ConfigModel):
    """A spur gear: teeth, bore with keyway, hub and a recessed web with optional holes."""

    kind: Literal["gear"] = "gear"
    module_mm: within(0.5, 5.0) = 2.0
    teeth: within(8, 200, int) = 30
    face_width_mm: within(3, 60) = 15.0
    bore_mm: positive() = 20.0
    keyway_mm: within(0, 20) = Field(
        0.0, description="Keyway width in the bore (0: none); depth is half the width."
    )
    hub_mm: within(0, 400) = Field(0.0, description="Hub diameter; 0 for a plain disc gear.")
    rim_inner_mm: within(0, 400) = Field(
        0.0, description="Inner diameter of the rim; the web lies between hub and rim."
    )
    web_recess_mm: within(0, 10) = Field(0.0, description="How far the web lies behind hub and rim faces.")
    holes: within(0, 12, int) = Field(0, description="Number of lightening holes in the web.")
    hole_mm: within(0, 100) = 0.0
    hole_circle_mm: within(0, 400) = 0.0
    chamfer_mm: within(0, 3) = 0.5
    phase_deg: float = Field(0.0, description="Rotation of the gear in its fixture (where tooth 0 points).")

    @property
    def tip_radius(self) -> float:
        return self.module_mm * (self.teeth / 2.0 + 1.0)

    def depth(self, face: str, side: Side, a: np.ndarray, c: np.ndarray) -> np.ndarray:
        if face == "face":
            return self._face(a, c)
        return self._lateral(side, a, c)

    def _face(self, a: np.ndarray, c: np.ndarray) -> np.ndarray:
        r = np.hypot(a, c)
        phi = np.arctan2(c, a)
        m = geo.gear_material(r, phi, self.module_mm, self.teeth, np.deg2rad(self.phase_deg)) & (
            r >= self.bore_mm / 2
        )
        if self.keyway_mm > 0:
            m &= ~((np.abs(c) < self.keyway_mm / 2) & (a > 0) & (a < self.bore_mm / 2 + self.keyway_mm / 2))
        for k in range(self.holes):
            ang = 2 * np.pi * k / self.holes
            cx, cy = self.hole_circle_mm / 2 * np.cos(ang), self.hole_circle_mm / 2 * np.sin(ang)
            m &= np.hypot(a - cx, c - cy) >= self.hole_mm / 2
        depth = np.zeros_like(r)
        if self.web_recess_mm > 0:
            depth = np.where((r > self.hub_mm / 2) & (r < self.rim_inner_mm / 2), self.web_recess_mm, depth)
        depth = (
            depth
            + geo.chamfer_drop(self.tip_radius - r, self.chamfer_mm)
            + geo.chamfer_drop(r - self.bore_mm / 2, self.chamfer_mm)
        )
        return np.where(m, depth, geo.NO_MATERIAL)

    def _lateral(self, side: Side, a: np.ndarray, c: np.ndarray) -> np.ndarray:
        phase = np.deg2rad(self.phase_deg)
        # the right jaw meets the teeth on the far side: the outline turned by 180 degrees
        x = (
            geo.gear_lateral_extent(c, self.module_mm, self.teeth, phase)
            if side == "left"
            else geo.gear_lateral_extent(-c, self.module_mm, self.teeth, phase - np.pi)
        )
        half = self.face_width_mm / 2
        depth = self.tip_radius - x + geo.chamfer_drop(half - np.abs(a), self.chamfer_mm)
        return np.where((np.abs(a) <= half) & np.isfinite(x), depth, geo.NO_MATERIAL)


class BearingShape(ConfigModel):
    """A deep groove ball bearing: inner and outer ring, shields recessed between them."""

    kind: Literal["bearing"] = "bearing"
    outer_mm: within(10, 400) = 52.0
    bore_mm: within(3, 300) = 25.0
    width_mm: within(3, 100) = 15.0
    outer_ring_mm: positive() = Field(5.0, description="Radial thickness of the outer ring's face.")
    inner_ring_mm: positive() = Field(4.0, description="Radial thickness of the inner ring's face.")
    shield_recess_mm: within(0, 3) = Field(0.4, description="How far the shield lies behind the ring faces.")
    edge_radius_mm: within(0, 3) = 1.0

    def depth(self, face: str, side: Side, a: np.ndarray, c: np.ndarray) -> np.ndarray:
        ch = self.edge_radius_mm
        if face == "face":
            r = np.hypot(a, c)
            ro, ri = self.outer_mm / 2, self.bore_mm / 2
            inner_edge, outer_edge = ri + self.inner_ring_mm, ro - self.outer_ring_mm
            depth = np.where((r > inner_edge) & (r < outer_edge), self.shield_recess_mm, 0.0)
            ring = np.where(
                r <= inner_edge,
                geo.chamfer_drop(np.minimum(r - ri, inner_edge - r), ch),
                geo.chamfer_drop(np.minimum(r - outer_edge, ro - r), ch),
            )
            depth = np.where((r <= inner_edge) | (r >= outer_edge), ring, depth)
            return np.where((r >= ri) & (r <= ro), depth, geo.NO_MATERIAL)
        ro = self.outer_mm / 2
        x = geo.cylinder_extent(c, ro)
        half = self.width_mm / 2
        depth = ro - x + geo.chamfer_drop(half - np.abs(a), ch)
        return np.where((np.abs(a) <= half) & np.isfinite(x), depth, geo.NO_MATERIAL)


class ShaftSection(ConfigModel):
    """One cylindrical (or toothed) length of a shaft, in order from the end at a = 0."""

    length_mm: positive()
    diameter_mm: positive()
    chamfer_mm: within(0, 5) = 0.5
    teeth: within(0, 200, int) = Field(0, description="> 0: a toothed section (pinion) of this many teeth.")
    module_mm: within(0, 5) = 0.0


class Keyway(ConfigModel):
    """A slot milled into the shaft, facing one jaw."""

    start_mm: float
    length_mm: positive()
    width_mm: positive()
    depth_mm: positive()
    side: Side = "left"


class ShaftShape(ConfigModel):
    """A stepped shaft: sections with chamfered shoulders, keyways, optional toothed section."""

    kind: Literal["shaft"] = "shaft"
    sections: list[ShaftSection] = Field(min_length=1)
    keyways: list[Keyway] = Field(default_factory=list)
    centre_hole_mm: within(0, 20) = 3.0

    @cached_property
    def _bounds(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum([s.length_mm for s in self.sections])])

    @property
    def max_radius(self) -> float:
        return max(
            s.diameter_mm / 2 if not s.teeth else s.module_mm * (s.teeth / 2 + 1) for s in self.sections
        )

    def depth(self, face: str, side: Side, a: np.ndarray, c: np.ndarray) -> np.ndarray:
        if face == "face":  # the end face at a = 0, seen along the axis
            s = self.sections[0]
            r = np.hypot(a, c)
            depth = geo.chamfer_drop(s.diameter_mm / 2 - r, s.chamfer_mm)
            return np.where((r <= s.diameter_mm / 2) & (r >= self.centre_hole_mm / 2), depth, geo.NO_MATERIAL)
        x = np.full(np.shape(a), -np.inf)
        b = self._bounds
        diam = [s.diameter_mm for s in self.sections]
        for i, s in enumerate(self.sections):
            inside = (a >= b[i]) & (a < b[i + 1])
            if not inside.any():
                continue
            if s.teeth:
                cc = c if side == "left" else -c
                xs = geo.gear_lateral_extent(cc, s.module_mm, s.teeth, 0.0 if side == "left" else -np.pi)
            else:
                # a chamfer on every end that steps down (to a thinner neighbour or the shaft's end)
                drop = np.zeros_like(a)
                if i == 0 or diam[i - 1] < s.diameter_mm:
                    drop = np.maximum(drop, geo.chamfer_drop(a - b[i], s.chamfer_mm))
                if i == len(self.sections) - 1 or diam[i + 1] < s.diameter_mm:
                    drop = np.maximum(drop, geo.chamfer_drop(b[i + 1] - a, s.chamfer_mm))
                xs = geo.cylinder_extent(c, s.diameter_mm / 2 - drop)
            x = np.where(inside, xs, x)
        for k in self.keyways:
            if k.side != side:
                continue
            r = self._radius_at(k.start_mm)
            slot = (a >= k.start_mm) & (a <= k.start_mm + k.length_mm) & (np.abs(c) < k.width_mm / 2)
            x = np.where(slot, np.minimum(x, r - k.depth_mm), x)
        return np.where(np.isfinite(x), self.max_radius - x, geo.NO_MATERIAL)

    def _radius_at(self, a: float) -> float:
        i = int(np.clip(np.searchsorted(self._bounds, a, side="right") - 1, 0, len(self.sections) - 1))
        return self.sections[i].diameter_mm / 2


Shape = Annotated[GearShape | BearingShape | ShaftShape | MeshShape, Field(discriminator="kind")]


class PartSpec(ConfigModel):
    """A part the simulated rig can grip: a catalog part with its shape and material validated."""

    name: str = Field(pattern=r"^[a-z0-9_]+$", description="Identifier, as stored in the dataset.")
    title: str = ""
    role: Literal["train", "validation"] = Field(
        "train", description="The part's default split (the paper's Table I)."
    )
    shape: Shape
    material: Material = Field(default_factory=Material)
    faces: dict[str, PoseRange] = Field(
        description="Grippable surfaces ('face', 'lateral') and their pose ranges."
    )

    @model_validator(mode="after")
    def _faces_known(self) -> PartSpec:
        catalog.check_surfaces(self.faces)
        return self

    @classmethod
    def from_part(cls, part: Part) -> PartSpec:
        """The simulator's view of a catalog part; a mesh path is taken relative to the part's file.

        Raises:
            ConfigError: the part has no shape, or its shape or material breaks a rule (naming
                the part's file, the field and the rule), or its mesh file is missing.
        """
        where = part.source.name if part.source else f"part {part.name}"
        if part.shape is None:
            raise ConfigError(
                f"{where}: part {part.name} has no shape; the simulated rig needs one (docs/simulator.md)"
            )
        shape = validate_part(_ShapeField, {"shape": part.shape}, part.source, ()).shape
        material = validate_part(Material, part.material or {}, part.source, ("material",))
        if isinstance(shape, MeshShape):
            if not shape.path.is_absolute():
                shape.path = ((part.source.parent if part.source else Path.cwd()) / shape.path).resolve()
            try:  # read and checked now, when the campaign loads, not at its first trial
                load_mesh(str(shape.path))
            except ConfigError as exc:
                why = str(exc).removeprefix(f"{shape.path}: ")
                line = line_in_file(part.source, ("shape", "path"))
                raise ConfigError(f"{where}: shape.path = {shape.path}: {why}{line}") from None
        return cls(
            name=part.name, title=part.title, role=part.role, shape=shape, material=material, faces=part.faces
        )

    def as_part(self) -> Part:
        """The catalog part of this part (a generated part's, for the plan)."""
        return Part.model_validate(self.model_dump(mode="json"))

    def depth(self, face: str, side: Side, a: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Surface depth (mm, inf = no material) at surface coordinates ``(a, c)`` in mm."""
        if face not in self.faces:
            raise ConfigError(f"part {self.name}: no surface '{face}' (has: {', '.join(self.faces)})")
        return self.shape.depth(face, side, np.asarray(a, float), np.asarray(c, float))


class _ShapeField(ConfigModel):
    shape: Shape


def load_part(path: str | Path) -> PartSpec:
    """A simulated part from a YAML file (:func:`gripforce.parts.load_part`, then its shape)."""
    return PartSpec.from_part(catalog.load_part(path))


def part_from_mesh(mesh: str | Path, name: str | None = None, view: str = "x") -> PartSpec:
    """A part from a bare mesh file: both surfaces grippable anywhere in its extent, default material."""
    mesh = Path(mesh)
    shape = MeshShape(path=mesh.resolve(), view=view)
    bounds = load_mesh(str(shape.path)).bounds
    k = "xyz".index(view)
    i, j = [ax for ax in range(3) if ax != k]
    rng = PoseRange(
        y_mm=(float(bounds[0][i]), float(bounds[1][i])), z_mm=(float(bounds[0][j]), float(bounds[1][j]))
    )
    clean = "".join(ch if ch.isalnum() else "_" for ch in (name or mesh.stem).lower())
    return PartSpec(name=clean, title=mesh.name, shape=shape, faces={"face": rng})


def builtin_parts() -> dict[str, PartSpec]:
    """The built-in catalog's parts (:func:`gripforce.parts.builtin_parts`) as the simulator
    sees them. Built once per process; the dict is the caller's to change."""
    return dict(_builtin())


@cache
def _builtin() -> dict[str, PartSpec]:
    return {name: PartSpec.from_part(part) for name, part in catalog.builtin_parts().items()}
