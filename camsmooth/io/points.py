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


# open3d reads PLY headers with RPly, whose line buffer is 1024 bytes: a longer header line
# (a comment of 3000 characters) aborts the process inside C (SIGABRT, exit 134), beyond the
# reach of any exception. So the header is checked here first, read with a bound.
MAX_PLY_LINE = 1000  # bytes, the newline included
MAX_PLY_HEADER = 64 * 1024


def _check_header(path: Path) -> None:
    """Refuse a PLY file whose header RPly cannot read: no ``ply`` magic line, a header line
    longer than :data:`MAX_PLY_LINE`, or no ``end_header`` within :data:`MAX_PLY_HEADER`."""
    with open(path, "rb") as f:
        head = f.read(MAX_PLY_HEADER)
    if not head.startswith((b"ply\n", b"ply\r\n")):
        raise InputError("not a PLY file (it does not start with 'ply')", path)
    end = head.find(b"end_header")
    if end < 0:
        raise InputError(f"no end_header in the first {MAX_PLY_HEADER // 1024} KiB: not a PLY header", path)
    for number, line in enumerate(head[:end].split(b"\n"), start=1):
        if len(line) + 1 > MAX_PLY_LINE:
            raise InputError(f"header line {number} has {len(line) + 1} bytes; PLY readers take at most "
                             f"{MAX_PLY_LINE}", path)


def read_ply(path: str | os.PathLike[str]) -> PointCloud:
    """Read the vertices (and colours, if any) of a PLY point cloud with open3d."""
    path = Path(path)
    if not path.is_file():
        raise InputError("no such file", path)
    o3d = optional_import("open3d", "reading PLY point clouds", "preview")
    _check_header(path)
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
