"""Parts from mesh files (STL, OBJ, ... through trimesh).

A mesh part is seen by the jaws along one of its axes (``view``): the left jaw from the low
side, the right jaw from the high side. The surface coordinates ``(a, c)`` are the mesh's two
other axes, in the mesh's own units scaled to mm. The depth a jaw sees is an orthographic
depth map of the mesh, rasterised once per side (a small z-buffer: trimesh has no rasteriser,
and its ray casting is slow without embree) and sampled bilinearly at each grip.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import cv2
import numpy as np
from pydantic import Field

from gripforce.config import ConfigModel, positive, within
from gripforce.errors import ConfigError, not_a_file

if TYPE_CHECKING:
    import trimesh

__all__ = ["MeshShape", "depth_atlas", "load_mesh"]

_AXES = {"x": 0, "y": 1, "z": 2}


class MeshShape(ConfigModel):
    """A part from a triangle mesh file."""

    kind: Literal["mesh"] = "mesh"
    path: Path = Field(
        description="STL, OBJ, PLY or any format trimesh reads; relative paths from the current folder."
    )
    scale_to_mm: positive() = Field(1.0, description="Multiply the mesh's coordinates by this to get mm.")
    view: Literal["x", "y", "z"] = Field("x", description="The mesh axis the jaws close along.")
    resolution_mm: within(0.005, 1.0) = Field(0.03, description="Cell size of the rasterised depth map.")

    def depth(self, face: str, side: str, a: np.ndarray, c: np.ndarray) -> np.ndarray:
        atlas, origin = depth_atlas(
            str(Path(self.path).resolve()), self.scale_to_mm, self.view, side, self.resolution_mm
        )
        map_x = ((a - origin[0]) / self.resolution_mm).astype(np.float32)
        map_y = ((c - origin[1]) / self.resolution_mm).astype(np.float32)
        out = cv2.remap(
            atlas,
            map_x,
            map_y,
            interpolation=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=np.nan,
        )
        return np.where(np.isfinite(out), out, np.inf).astype(np.float64)


@lru_cache(maxsize=16)
def load_mesh(path: str) -> trimesh.Trimesh:
    """The triangle mesh in the file at ``path``, checked: readable, at least one triangle, every
    vertex finite, an extent in each axis. Read once per process.

    Raises:
        ConfigError: naming the file and what is wrong with it.
    """
    import trimesh

    if not Path(path).is_file():
        raise ConfigError(f"{path}: mesh file: {not_a_file(Path(path))}")
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as exc:
        raise ConfigError(f"{path}: cannot read mesh: {exc}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ConfigError(
            f"{path}: no triangles in the mesh (not a mesh file trimesh reads, or an empty one)"
        )
    verts = np.asarray(mesh.vertices, dtype=np.float64)
    if not np.isfinite(verts).all():
        raise ConfigError(f"{path}: the mesh has vertices that are not finite numbers (NaN or inf)")
    extent = verts.max(0) - verts.min(0)
    if not (extent > 0).all():
        raise ConfigError(
            f"{path}: the mesh is flat (extent {extent.round(3).tolist()} in x, y, z): a part needs volume"
        )
    return mesh


@lru_cache(maxsize=16)
def depth_atlas(
    path: str, scale: float, view: str, side: str, res: float
) -> tuple[np.ndarray, tuple[float, float]]:
    """The mesh's depth behind its outermost plane on ``side``, over its extent in the two other
    axes, at ``res`` mm per cell. NaN where no triangle projects. Returns (atlas, (a0, c0))."""
    mesh = load_mesh(path)
    verts = np.asarray(mesh.vertices, dtype=np.float64) * scale
    k = _AXES[view]
    i, j = [ax for ax in range(3) if ax != k]
    d = verts[:, k] - verts[:, k].min() if side == "left" else verts[:, k].max() - verts[:, k]
    u, v = verts[:, i], verts[:, j]
    u0, v0 = u.min(), v.min()
    w = int(np.ceil((u.max() - u0) / res)) + 1
    h = int(np.ceil((v.max() - v0) / res)) + 1
    if w * h > 60_000_000:
        raise ConfigError(f"{path}: depth map of {w}x{h} cells at {res} mm is too large; raise resolution_mm")
    zbuf = np.full((h, w), np.inf)
    pu, pv = (u - u0) / res, (v - v0) / res
    for tri in np.asarray(mesh.faces):
        x, y, z = pu[tri], pv[tri], d[tri]
        x_lo, x_hi = int(np.ceil(x.min())), int(np.floor(x.max()))
        y_lo, y_hi = int(np.ceil(y.min())), int(np.floor(y.max()))
        if x_hi < x_lo or y_hi < y_lo:
            continue
        gx, gy = np.meshgrid(np.arange(x_lo, x_hi + 1), np.arange(y_lo, y_hi + 1))
        den = (y[1] - y[2]) * (x[0] - x[2]) + (x[2] - x[1]) * (y[0] - y[2])
        if abs(den) < 1e-12:  # edge-on to the jaw: contributes no area
            continue
        l0 = ((y[1] - y[2]) * (gx - x[2]) + (x[2] - x[1]) * (gy - y[2])) / den
        l1 = ((y[2] - y[0]) * (gx - x[2]) + (x[0] - x[2]) * (gy - y[2])) / den
        l2 = 1.0 - l0 - l1
        inside = (l0 >= -1e-9) & (l1 >= -1e-9) & (l2 >= -1e-9)
        if not inside.any():
            continue
        depth = l0 * z[0] + l1 * z[1] + l2 * z[2]
        ys, xs = gy[inside], gx[inside]
        zbuf[ys, xs] = np.minimum(zbuf[ys, xs], depth[inside])
    atlas = np.where(np.isfinite(zbuf), zbuf, np.nan).astype(np.float32)
    return atlas, (float(u0), float(v0))
