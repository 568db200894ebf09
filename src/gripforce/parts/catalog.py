"""The part catalog: each part's name, default split (the paper's Table I) and the surfaces a
jaw may grip with their pose ranges; for the simulated rig also its shape and material.

A part is a :class:`Part`, read from YAML (the built-in ones are in ``parts/builtin/*.yaml``;
a campaign adds its own with ``rig.part_files``). The shape and material are the simulator's
to read (:class:`gripforce.sim.shapes.PartSpec` validates them when the simulated rig takes
the part), so a campaign on the real rig loads its parts without the simulator, and a part
that only a real rig grips needs neither.
"""

from __future__ import annotations

import math
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from gripforce.config import ConfigModel, check_ordered, load_config, positive, within

__all__ = ["SURFACES", "PoseRange", "Part", "check_surfaces", "load_part", "builtin_parts"]

SURFACES = ("face", "lateral")
"""The kinds of surface a jaw grips: a part's flat end face, or across its lateral surface."""


class PoseRange(ConfigModel):
    """The grip poses a surface allows: y, z in mm and theta in degrees, with grid steps."""

    y_mm: tuple[float, float] = (0.0, 0.0)
    z_mm: tuple[float, float] = (0.0, 0.0)
    theta_deg: tuple[within(-90, 90), within(-90, 90)] = (0.0, 0.0)
    y_step_mm: positive() = 1.0
    z_step_mm: positive() = 1.0
    theta_step_deg: positive() = 15.0

    @model_validator(mode="after")
    def _ordered(self) -> PoseRange:
        check_ordered(self, "y_mm", "z_mm", "theta_deg")
        return self

    def count(self) -> int:
        """How many grid points :meth:`grid` gives, without building them."""
        n = 1
        for (lo, hi), step in (
            (self.y_mm, self.y_step_mm),
            (self.z_mm, self.z_step_mm),
            (self.theta_deg, self.theta_step_deg),
        ):
            n *= int(math.floor((hi - lo) / step + 1e-9)) + 1
        return n

    def grid(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The y, z and theta values of the grid (bounds included)."""

        def axis(lo: float, hi: float, step: float) -> np.ndarray:
            n = int(np.floor((hi - lo) / step + 1e-9)) + 1
            return np.round(lo + step * np.arange(n), 6)

        return (
            axis(*self.y_mm, self.y_step_mm),
            axis(*self.z_mm, self.z_step_mm),
            axis(*self.theta_deg, self.theta_step_deg),
        )


def check_surfaces(faces: dict[str, PoseRange]) -> None:
    """Raise a ValueError unless ``faces`` names at least one surface, each one of :data:`SURFACES`."""
    unknown = set(faces) - set(SURFACES)
    if unknown:
        raise ValueError(f"faces: unknown surface(s) {sorted(unknown)}: must be one of {', '.join(SURFACES)}")
    if not faces:
        raise ValueError("faces: a part needs at least one grippable surface")


class Part(ConfigModel):
    """A part of the catalog."""

    name: str = Field(pattern=r"^[a-z0-9_]+$", description="Identifier, as stored in the dataset.")
    title: str = ""
    role: Literal["train", "validation"] = Field(
        "train", description="The part's default split (the paper's Table I)."
    )
    faces: dict[str, PoseRange] = Field(
        description="Grippable surfaces ('face', 'lateral') and their pose ranges."
    )
    shape: dict[str, Any] | None = Field(
        None,
        description="The simulator's model of its shape (docs/simulator.md); a part only the real rig grips "
        "needs none.",
    )
    material: dict[str, Any] | None = Field(
        None,
        description="The simulator's model of its surface (docs/simulator.md); None: the default material.",
    )
    source: Path | None = Field(
        None, exclude=True, description="The YAML file it was read from (set by load_part)."
    )

    @model_validator(mode="after")
    def _faces_known(self) -> Part:
        check_surfaces(self.faces)
        return self


def load_part(path: str | Path) -> Part:
    """A part from a YAML file (the files in ``parts/builtin/`` show the form).

    Raises:
        ConfigError: naming the file, the field and the rule broken.
    """
    path = Path(path)
    part = load_config(Part, path)
    part.source = path.resolve()
    return part


def builtin_parts() -> dict[str, Part]:
    """The paper's six parts: gear, ball_bearing, axle_long (training); gear_1, gear_2,
    pinion_shaft (validation). Read once per process; the dict is the caller's to change."""
    return dict(_builtin())


@cache
def _builtin() -> dict[str, Part]:
    out = {}
    folder = resources.files("gripforce.parts") / "builtin"
    for entry in sorted(folder.iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".yaml"):
            with resources.as_file(entry) as path:
                part = load_part(path)
            out[part.name] = part
    return out
