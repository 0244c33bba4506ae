"""Coloured 3D point clouds: the scene points that come with a reconstruction, for previews.

A :class:`PointCloud` is two arrays: ``xyz`` ``(M, 3)`` float64 in world coordinates (the same
world as the trajectory's poses, in the model's units) and ``rgb`` ``(M, 3)`` uint8.
Sources: a COLMAP model (:func:`camsmooth.io.colmap.read_points` or the ``"points"`` entry of
the metadata of a trajectory read with :func:`camsmooth.io.colmap.read_colmap`) and PLY files
(:func:`read_ply`, through open3d).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError, InputError

__all__ = ["PointCloud", "read_ply", "write_ply"]


@dataclass(frozen=True, eq=False)
class PointCloud:
    """``xyz`` ``(M, 3)`` float64 world points and ``rgb`` ``(M, 3)`` uint8 colours.

    Both arrays are read-only (open3d's ``Vector3dVector`` refuses read-only arrays: pass
    ``np.array(cloud.xyz)``). ``ids`` optionally keeps the source's point ids (COLMAP
    ``point3D_id``), ``(M,)`` int64.
    """

    xyz: NDArray[np.float64]
    rgb: NDArray[np.uint8]
    ids: NDArray[np.int64] | None = None

    def __init__(self, xyz: ArrayLike, rgb: ArrayLike | None = None,
                 ids: ArrayLike | None = None) -> None:
        p = np.array(xyz, dtype=np.float64).reshape(-1, 3) if np.size(xyz) else np.zeros((0, 3))
        if rgb is None:
            c = np.full((len(p), 3), 255, dtype=np.uint8)
        else:
            c = np.asarray(rgb)
            if c.size == 0:
                c = np.zeros((0, 3), dtype=np.uint8)
            if c.ndim != 2 or c.shape[1] != 3 or len(c) != len(p):
                raise CamsmoothError(f"point colours must have shape ({len(p)}, 3), got {c.shape}")
            if c.dtype != np.uint8:
                c = np.clip(np.rint(c), 0, 255).astype(np.uint8)
            else:
                c = c.copy()
        if not np.isfinite(p).all():
            raise CamsmoothError("point cloud has NaN or infinite coordinates")
        i = None
        if ids is not None:
            i = np.array(ids, dtype=np.int64).reshape(-1)
            if len(i) != len(p):
                raise CamsmoothError(f"point ids: {len(i)} given for {len(p)} points")
            i.setflags(write=False)
        p.setflags(write=False)
        c.setflags(write=False)
        object.__setattr__(self, "xyz", p)
        object.__setattr__(self, "rgb", c)
        object.__setattr__(self, "ids", i)

    def __len__(self) -> int:
        return len(self.xyz)

    def __repr__(self) -> str:  # short: it appears in trajectory metadata and JSON
        return f"PointCloud({len(self)} points)"

    def select(self, index: ArrayLike) -> PointCloud:
        """The points at ``index`` (indices or boolean mask)."""
        return PointCloud(self.xyz[index], self.rgb[index],
                          None if self.ids is None else self.ids[index])

    def transformed(self, matrix: ArrayLike) -> PointCloud:
        """The points mapped by a 4x4 (or 3x4) similarity/rigid transform ``x' = A x + b``."""
        m = np.asarray(matrix, dtype=np.float64)
        return PointCloud(self.xyz @ m[:3, :3].T + m[:3, 3], self.rgb, self.ids)

    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(min (3,), max (3,))``; raises on an empty cloud."""
        if not len(self):
            raise CamsmoothError("empty point cloud has no bounds")
        return self.xyz.min(axis=0), self.xyz.max(axis=0)


def read_ply(path: str | os.PathLike[str]) -> PointCloud:
    """Read the vertices (and colours, if any) of a PLY point cloud with open3d."""
    path = Path(path)
    if not path.is_file():
        raise InputError("no such file", path)
    import open3d as o3d

    pcd = o3d.io.read_point_cloud(str(path), format="ply")
    xyz = np.asarray(pcd.points)
    if len(xyz) == 0:
        raise InputError("no points (not a PLY point cloud, or empty)", path)
    rgb = np.asarray(pcd.colors) * 255.0 if pcd.has_colors() else None
    return PointCloud(xyz, rgb)


def write_ply(cloud: PointCloud, path: str | os.PathLike[str]) -> None:
    """Write ``cloud`` as a binary PLY with open3d, atomically."""
    import open3d as o3d

    from camsmooth.io.atomic import atomic_path

    pcd = o3d.geometry.PointCloud()
    pcd.points = o3d.utility.Vector3dVector(np.array(cloud.xyz))  # open3d needs writeable arrays
    pcd.colors = o3d.utility.Vector3dVector(cloud.rgb.astype(np.float64) / 255.0)
    with atomic_path(path, suffix=".ply") as tmp:
        if not o3d.io.write_point_cloud(str(tmp), pcd, write_ascii=False):
            raise CamsmoothError(f"{path}: open3d could not write the PLY file")
