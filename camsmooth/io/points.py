"""Coloured 3D point clouds in and out of PLY files: the scene points of a reconstruction.

A :class:`~camsmooth.trajectory.PointCloud` (defined with the data model, re-exported here) is
two arrays: ``xyz`` ``(M, 3)`` float64 in world coordinates (the same world as the
trajectory's poses, in the model's units) and ``rgb`` ``(M, 3)`` uint8.
Sources: a COLMAP model (:func:`camsmooth.io.colmap.read_points`, or the ``points`` attribute
of a trajectory read with :func:`camsmooth.io.colmap.read_colmap`) and PLY files
(:func:`read_ply`, through open3d).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.lazy import optional_import
from camsmooth.trajectory import PointCloud

__all__ = ["PointCloud", "read_ply", "write_ply"]


def read_ply(path: str | os.PathLike[str]) -> PointCloud:
    """Read the vertices (and colours, if any) of a PLY point cloud with open3d."""
    path = Path(path)
    if not path.is_file():
        raise InputError("no such file", path)
    o3d = optional_import("open3d", "reading PLY point clouds", "preview")

    pcd = o3d.io.read_point_cloud(str(path), format="ply")
    xyz = np.asarray(pcd.points)
    if len(xyz) == 0:
        raise InputError("no points (not a PLY point cloud, or empty)", path)
    rgb = np.asarray(pcd.colors) * 255.0 if pcd.has_colors() else None
    return PointCloud(xyz, rgb)


def write_ply(cloud: PointCloud, path: str | os.PathLike[str]) -> None:
    """Write ``cloud`` as a binary PLY with open3d, atomically."""
    from camsmooth.io.atomic import atomic_path

    o3d = optional_import("open3d", "writing PLY point clouds", "preview")

    pcd = o3d.geometry.PointCloud()
    pcd.points = o3d.utility.Vector3dVector(np.array(cloud.xyz))  # open3d needs writeable arrays
    pcd.colors = o3d.utility.Vector3dVector(cloud.rgb.astype(np.float64) / 255.0)
    with atomic_path(path, suffix=".ply") as tmp:
        if not o3d.io.write_point_cloud(str(tmp), pcd, write_ascii=False):
            raise CamsmoothError(f"{path}: open3d could not write the PLY file")
