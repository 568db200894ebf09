"""Generated training parts: seeded spur gears, ball bearings and stepped shafts.

Three training parts teach a model three geometries; a model that must read *any* part's grip
from its contact needs to have seen many. A family draws the dimensions of a part type from
ranges of general catalog practice (DIN 780 modules, ISO 15 bearing proportions, shafts with
shoulders and keyways), never from the validation parts, and gives each part grip ranges
that keep the pad on it. Names are ``gen_<kind>_<k>``; every generated part has the default
material (on the ``shared`` track every part draws its material from one prior anyway) and
the role ``train``. The same (count, seed) always gives the same parts.
"""

from __future__ import annotations

import numpy as np

from gripforce.parts import PoseRange
from gripforce.sim.shapes import BearingShape, GearShape, Keyway, PartSpec, ShaftSection, ShaftShape

__all__ = ["generate_parts", "KINDS"]

KINDS = ("gear", "bearing", "shaft")
_THETA = (-45.0, 45.0)
_MODULES = (1.0, 1.25, 1.5, 2.0, 2.5, 3.0)  # DIN 780 series 1


def generate_parts(count: int, seed: int = 0, kinds: tuple[str, ...] = KINDS) -> dict[str, PartSpec]:
    """``count`` training parts, kinds taking turns, each drawn from its own seeded stream."""
    unknown = sorted(set(kinds) - set(KINDS))
    if unknown:
        raise ValueError(f"generated parts: unknown kinds {unknown} (have: {', '.join(KINDS)})")
    out = {}
    for k in range(count):
        kind = kinds[k % len(kinds)]
        rng = np.random.default_rng([seed, k, 2718])
        part = _DRAW[kind](rng, f"gen_{kind}_{k:02d}")
        out[part.name] = part
    return out


def _r(x: float, step: float = 0.5) -> float:
    return float(np.round(x / step) * step)


def _gear(rng: np.random.Generator, name: str) -> PartSpec:
    module = float(rng.choice(_MODULES))
    teeth = int(rng.integers(20, 61))
    pitch = module * teeth
    tip_r = module * (teeth / 2 + 1)
    face_width = _r(rng.uniform(8, 24))
    bore = _r(pitch * rng.uniform(0.2, 0.35))
    style = rng.choice(["web", "disc", "holes"])
    shape: dict = dict(
        module_mm=module,
        teeth=teeth,
        face_width_mm=face_width,
        bore_mm=bore,
        keyway_mm=_r(bore / 4),
        chamfer_mm=_r(rng.uniform(0.3, 1.0), 0.1),
        phase_deg=_r(rng.uniform(0, 360 / teeth), 0.25),
    )
    root_r = tip_r - 2.25 * module
    if style == "web":
        hub = _r(bore + (root_r - bore / 2) * rng.uniform(0.35, 0.6))
        rim = _r(2 * root_r - 2 * rng.uniform(3, 6) * module)
        if rim > hub + 6:
            shape.update(hub_mm=hub, rim_inner_mm=rim, web_recess_mm=_r(rng.uniform(1.0, 3.0), 0.25))
    elif style == "holes":
        circle = _r((bore / 2 + root_r) * rng.uniform(0.9, 1.1))
        room = min(circle / 2 - bore / 2, root_r - circle / 2) * 2 - 4
        n = int(rng.integers(4, 9))
        hole = _r(min(room, np.pi * circle / n - 4) * rng.uniform(0.6, 0.9))
        if hole >= 4:
            shape.update(holes=n, hole_mm=hole, hole_circle_mm=circle)
    z_lo = _r(bore / 2 + 0.35 * (tip_r - bore / 2))
    faces = {
        "face": PoseRange(
            y_mm=(-8, 8), z_mm=(z_lo, max(z_lo, _r(tip_r - 6))), theta_deg=_THETA, y_step_mm=2, z_step_mm=2
        ),
        "lateral": _lateral(face_width / 2 - 2),
    }
    return PartSpec(
        name=name,
        title=f"generated gear m{module:g} z{teeth} ({style})",
        role="train",
        shape=GearShape(**shape),
        faces=faces,
    )


def _bearing(rng: np.random.Generator, name: str) -> PartSpec:
    outer = _r(rng.uniform(35, 100), 1)
    bore = _r(outer * rng.uniform(0.4, 0.55), 1)
    radial = (outer - bore) / 2
    width = _r(rng.uniform(0.25, 0.35) * outer + 2, 1)
    shape = BearingShape(
        outer_mm=outer,
        bore_mm=bore,
        width_mm=width,
        outer_ring_mm=_r(radial * rng.uniform(0.25, 0.4)),
        inner_ring_mm=_r(radial * rng.uniform(0.22, 0.35)),
        shield_recess_mm=_r(rng.uniform(0.2, 0.6), 0.1),
        edge_radius_mm=_r(rng.uniform(0.5, 1.5), 0.1),
    )
    z_lo, z_hi = _r(bore / 2 + 1), _r(outer / 2 - 5)
    faces = {
        "face": PoseRange(
            y_mm=(-8, 8), z_mm=(z_lo, max(z_lo, z_hi)), theta_deg=_THETA, y_step_mm=2, z_step_mm=2
        ),
        "lateral": _lateral(width / 2 - 3),
    }
    return PartSpec(
        name=name,
        title=f"generated bearing {outer:g}x{bore:g}x{width:g}",
        role="train",
        shape=shape,
        faces=faces,
    )


def _shaft(rng: np.random.Generator, name: str) -> PartSpec:
    n = int(rng.integers(2, 5))
    sections = []
    for i in range(n):
        d = _r(rng.uniform(15, 40))
        if i == 1 and rng.uniform() < 0.35:  # a pinion: a toothed section
            module = float(rng.choice(_MODULES[:4]))
            teeth = int(rng.integers(10, 20))
            sections.append(
                ShaftSection(
                    length_mm=_r(rng.uniform(20, 40)),
                    diameter_mm=module * (teeth + 2),
                    teeth=teeth,
                    module_mm=module,
                )
            )
        else:
            sections.append(
                ShaftSection(
                    length_mm=_r(rng.uniform(25, 80)),
                    diameter_mm=d,
                    chamfer_mm=_r(rng.uniform(0.3, 1.5), 0.1),
                )
            )
    total = sum(s.length_mm for s in sections)
    keyways = []
    if rng.uniform() < 0.5:
        i = int(np.argmax([s.diameter_mm if not s.teeth else 0 for s in sections]))
        s, start = sections[i], sum(x.length_mm for x in sections[:i])
        w = _r(s.diameter_mm * 0.28)
        length = _r(min(s.length_mm - 6, rng.uniform(20, 50)))
        if length > 5:
            keyways.append(
                Keyway(
                    start_mm=start + (s.length_mm - length) / 2,
                    length_mm=length,
                    width_mm=w,
                    depth_mm=_r(w / 2),
                    side=str(rng.choice(["left", "right"])),
                )
            )
    margin = 10.0
    faces = {
        "lateral": PoseRange(
            y_mm=(margin, _r(total - margin)), z_mm=(-4, 4), theta_deg=_THETA, y_step_mm=4, z_step_mm=2
        )
    }
    return PartSpec(
        name=name,
        title=f"generated shaft, {n} sections",
        role="train",
        shape=ShaftShape(sections=sections, keyways=keyways),
        faces=faces,
    )


def _lateral(half_y: float) -> PoseRange:
    h = max(0.0, _r(half_y, 2))
    return PoseRange(y_mm=(-h, h), z_mm=(-4, 4), theta_deg=_THETA, y_step_mm=2, z_step_mm=2)


_DRAW = {"gear": _gear, "bearing": _bearing, "shaft": _shaft}
