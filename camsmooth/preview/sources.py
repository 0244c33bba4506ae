"""Scene points for previews: from a PLY file, a COLMAP model folder, or arrays.

Readers come from :mod:`camsmooth.points` (PLY through open3d) and pycolmap (COLMAP models);
this module only turns them into the renderer's :class:`~camsmooth.preview.renderer.Points`
(colours as floats in [0, 1]) and thins very large clouds.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from .renderer import Points

__all__ = ["load_points", "as_points", "MAX_POINTS"]

MAX_POINTS = 1_000_000  # more than this is thinned at random (fixed seed) for speed


def _colmap_points(path: Path) -> tuple[np.ndarray, np.ndarray]:
    try:
        from ..io.colmap import read_points  # issue 5's reader, when present
    except ImportError:
        read_points = None
    if read_points is not None:
        cloud = read_points(path)
        return np.asarray(cloud.xyz), np.asarray(cloud.rgb)
    import pycolmap

    model = path
    if not any((path / f).exists() for f in ("points3D.bin", "points3D.txt")):
        raise InputError("not a COLMAP model folder (no points3D.bin or points3D.txt)", path)
    try:
        rec = pycolmap.Reconstruction(str(model))
    except Exception as exc:  # pycolmap raises bare RuntimeErrors on bad files
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"cannot read the COLMAP model: {msg}", path) from None
    pts = rec.points3D
    if not len(pts):
        return np.zeros((0, 3)), np.zeros((0, 3), np.uint8)
    xyz = np.array([p.xyz for p in pts.values()], dtype=np.float64)
    rgb = np.array([p.color for p in pts.values()], dtype=np.uint8)
    return xyz, rgb


def as_points(xyz: Any, rgb: Any = None) -> Points:
    """Points from arrays: ``rgb`` uint8 (0..255) or floats in [0, 1]; default grey."""
    p = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    if rgb is None:
        c = np.full((len(p), 3), 0.45)
    else:
        c = np.asarray(rgb)
        c = c.astype(np.float64) / 255.0 if c.dtype == np.uint8 else c.astype(np.float64)
    if len(p) > MAX_POINTS:
        keep = np.random.default_rng(0).choice(len(p), MAX_POINTS, replace=False)
        p, c = p[keep], c[keep]
    return Points(p, np.clip(c.reshape(-1, 3), 0.0, 1.0))


def load_points(path: str | os.PathLike[str]) -> Points:
    """Read scene points from a ``.ply`` file or a COLMAP model folder."""
    p = Path(path)
    if not p.exists():
        raise InputError("no such file or folder", p)
    if p.is_dir():
        xyz, rgb = _colmap_points(p)
    elif p.suffix.lower() == ".ply":
        from ..points import read_ply

        cloud = read_ply(p)
        xyz, rgb = cloud.xyz, cloud.rgb
    else:
        raise InputError("points must be a .ply file or a COLMAP model folder", p)
    if len(xyz) == 0:
        raise InputError("no points in it", p)
    return as_points(xyz, rgb)
