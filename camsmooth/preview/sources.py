"""Scene points for previews: from a PLY file, a COLMAP model folder, or arrays.

Readers come from :mod:`camsmooth.io.points` (PLY through open3d) and pycolmap (COLMAP models);
this module only turns them into the renderer's :class:`~camsmooth.preview.renderer.Points`
(colours as floats in [0, 1]) and thins very large clouds.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.preview._capture import captured_output
from camsmooth.preview.renderer import Points

__all__ = ["load_points", "as_points", "MAX_POINTS"]

MAX_POINTS = 1_000_000  # more than this is thinned at random (fixed seed) for speed


def _colmap_points(path: Path) -> tuple[np.ndarray, np.ndarray]:
    from camsmooth.io.colmap import read_points

    cloud = read_points(path)
    return np.asarray(cloud.xyz), np.asarray(cloud.rgb)


def _read_ply(path: Path) -> tuple[np.ndarray, np.ndarray]:
    with open(path, "rb") as f:
        head = f.read(4)
    if head not in (b"ply\n", b"ply\r"):
        raise InputError("not a PLY file (it does not start with 'ply')", path, 1)
    from camsmooth.io.points import read_ply
    from camsmooth.preview.renderer import import_open3d

    o3d = import_open3d()
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Warning)
    failure = None
    try:
        with captured_output() as log:
            try:
                cloud = read_ply(path)
            except CamsmoothError as exc:  # e.g. the NaN garbage of a half-read file
                failure = exc
    finally:
        o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    # open3d returns whatever it had read (even garbage) when parsing fails half-way
    bad = [ln for ln in log if "RPly" in ln or "Read PLY failed" in ln]
    if bad:
        detail = next((ln for ln in bad if ln.startswith("RPly")), bad[0])
        detail = re.sub(r"\x1b\[[0-9;]*m", "", detail).removeprefix("RPly: ")
        raise InputError(f"PLY does not parse: {detail}", path)
    if isinstance(failure, InputError):  # it names the file already
        raise failure
    if failure is not None:
        raise InputError(str(failure), path) from None
    return np.asarray(cloud.xyz), np.asarray(cloud.rgb)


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
        xyz, rgb = _read_ply(p)
    else:
        raise InputError("points must be a .ply file or a COLMAP model folder", p)
    if len(xyz) == 0:
        raise InputError("no points in it", p)
    return as_points(xyz, rgb)
