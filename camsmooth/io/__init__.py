"""Reading and writing trajectories: one entry point, formats chosen by name or content.

=============  ======================================  ================================
format         read                                    write
=============  ======================================  ================================
``tum``        ``*.tum``, ``*.txt``                    ``*.tum``, ``*.txt``
``json``       camsmooth JSON (``*.json``)             ``*.json``
``colmap``     a model folder (``.bin`` or ``.txt``)   a model folder (``--format colmap``)
``nerfstudio`` ``camera_path.json`` (back to COLMAP world)  ``camera_path*.json`` for ns-render
``transforms`` ``transforms.json`` (instant-ngp/ns)    ``transforms.json``
=============  ======================================  ================================

Every writer is atomic: the output appears whole or not at all.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ..errors import CamsmoothError, InputError
from ..trajectory import Trajectory
from .jsonfmt import read_json, write_json
from .text import read_json_object
from .tum import read_tum, write_tum

__all__ = [
    "read",
    "write",
    "read_tum",
    "write_tum",
    "read_json",
    "write_json",
    "FORMATS",
    "guess_read_format",
    "guess_write_format",
]

FORMATS = ("tum", "json", "colmap", "nerfstudio", "transforms")


def guess_read_format(path: str | os.PathLike[str]) -> str:
    """The format of an existing input, from its kind and extension (or JSON content)."""
    p = Path(path)
    if not p.exists():
        raise InputError("no such file or folder", p)
    if p.is_dir():
        return "colmap"
    ext = p.suffix.lower()
    if ext in (".tum", ".txt", ".csv"):
        return "tum"
    if ext == ".json":
        head = read_json_object(p)
        if "frames" in head:
            return "transforms"
        if "camera_path" in head:
            return "nerfstudio"
        return "json"
    if ext == ".bin":
        return "colmap"
    raise InputError(
        f"cannot tell the format from the extension {ext!r}; use .tum, .json or a COLMAP folder", p
    )


def guess_write_format(path: str | os.PathLike[str]) -> str:
    """The format an output path asks for by its extension (a path without one: COLMAP)."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext in (".tum", ".txt"):
        return "tum"
    if ext == ".json":
        if p.name == "transforms.json":
            return "transforms"
        return "nerfstudio" if p.name.startswith("camera_path") else "json"
    if ext == "" or str(path).endswith(os.sep):
        return "colmap"
    raise CamsmoothError(
        f"{p}: cannot tell the output format from {ext!r}; use .tum, .json, a folder, or --format"
    )


def read(path: str | os.PathLike[str], format: str | None = None, **options: Any) -> Trajectory:
    """Read a trajectory: TUM, camsmooth JSON, a COLMAP model folder or transforms.json.

    ``options`` go to the format's reader (for COLMAP: ``order``, ``time_from_name``, ``fps``,
    ``camera``; see :func:`camsmooth.io.colmap.read_colmap`).
    """
    fmt = format or guess_read_format(path)
    if fmt == "tum":
        return read_tum(path, **options)
    if fmt == "json":
        return read_json(path, **options)
    if fmt == "colmap":
        from .colmap import read_colmap

        return read_colmap(path, **options)
    if fmt == "transforms":
        from .nerfstudio import read_transforms

        return read_transforms(path, **options)
    if fmt == "nerfstudio":
        from .nerfstudio import read_camera_path

        return read_camera_path(path, **options)
    raise CamsmoothError(f"{path}: cannot read format {fmt!r} (readable: tum, json, colmap, transforms)")


def write(traj: Trajectory, path: str | os.PathLike[str], format: str | None = None, **options: Any) -> None:
    """Write ``traj`` to ``path`` atomically; the format comes from ``format`` or the extension."""
    fmt = format or guess_write_format(path)
    if len(traj) == 0:
        raise CamsmoothError(f"{path}: refusing to write an empty trajectory")
    if fmt == "tum":
        return write_tum(traj, path, **options)
    if fmt == "json":
        return write_json(traj, path, **options)
    if fmt == "colmap":
        from .colmap import write_colmap

        return write_colmap(traj, path, **options)
    if fmt == "nerfstudio":
        from .nerfstudio import write_nerfstudio

        return write_nerfstudio(traj, path, **options)
    if fmt == "transforms":
        from .nerfstudio import write_transforms

        return write_transforms(traj, path, **options)
    raise CamsmoothError(f"{path}: unknown output format {fmt!r} (one of {', '.join(FORMATS)})")
