"""The trajectory formats camsmooth reads and writes: one declaration per format.

Everything that depends on the format's name is declared here once: its reader and writer,
whether its stamps are real times (so ``strict`` applies), whether plain text is told apart by
content, and the file ending a batch writes it under. :mod:`camsmooth.io.dispatch` reads and
writes through this table, and the command line builds its ``--format`` / ``--input-format``
choices, its ``--strict`` check and its batch outputs from it.

Importing this module costs no numpy (the command line's ``--help`` lists the formats):
readers and writers are named as ``"module:function"`` and imported on first use.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from importlib import import_module
from typing import Any

__all__ = ["Format", "TABLE", "FORMATS", "READ_FORMATS", "WRITE_FORMATS", "TIMED_FORMATS",
           "BATCH_SUFFIXES", "by_name"]


@dataclass(frozen=True)
class Format:
    """One trajectory format.

    ``reader`` / ``writer``: ``"module:function"`` of its reader and writer (``None``: not
    read, or not written). ``timed``: its stamps are real times, which may repeat or run
    backwards (the reader takes ``strict``). ``sniffed``: plain text whose kind the first
    lines tell (an explicit format that the content contradicts is warned). ``batch_suffix``:
    the ending of each file when many trajectories are written into a folder (``None``: not
    written in a batch; a folder or a sidecar-free single file per input is needed).
    """

    name: str
    reader: str | None = None
    writer: str | None = None
    timed: bool = False
    sniffed: bool = False
    batch_suffix: str | None = None

    def load_reader(self) -> Callable[..., Any] | None:
        return _load(self.reader)

    def load_writer(self) -> Callable[..., Any] | None:
        return _load(self.writer)


def _load(ref: str | None) -> Callable[..., Any] | None:
    if ref is None:
        return None
    module, _, name = ref.partition(":")
    return getattr(import_module(module), name)


# In the order the command line lists them.
TABLE: tuple[Format, ...] = (
    Format("tum", "camsmooth.io.tum:read_tum", "camsmooth.io.tum:write_tum",
           timed=True, sniffed=True, batch_suffix=".tum"),
    Format("euroc", "camsmooth.io.euroc:read_euroc", "camsmooth.io.euroc:write_euroc",
           timed=True, sniffed=True, batch_suffix=".csv"),
    Format("kitti", "camsmooth.io.kitti:read_kitti", "camsmooth.io.kitti:write_kitti",
           timed=True, sniffed=True, batch_suffix=".txt"),
    Format("json", "camsmooth.io.jsonfmt:read_json", "camsmooth.io.jsonfmt:write_json",
           batch_suffix=".json"),
    Format("colmap", "camsmooth.io.colmap:read_colmap", "camsmooth.io.colmap:write_colmap"),
    Format("nerfstudio", "camsmooth.io.nerfstudio:read_camera_path",
           "camsmooth.io.nerfstudio:write_nerfstudio"),
    Format("transforms", "camsmooth.io.nerfstudio:read_transforms",
           "camsmooth.io.nerfstudio:write_transforms"),
    Format("ns-cameras", "camsmooth.io.nerfstudio:read_ns_cameras"),
    Format("bag", "camsmooth.io.rosbag:read_bag", timed=True),
    Format("blender", writer="camsmooth.io.blender:write_blender"),
)

_BY_NAME = {f.name: f for f in TABLE}

READ_FORMATS = tuple(f.name for f in TABLE if f.reader is not None)
WRITE_FORMATS = tuple(f.name for f in TABLE if f.writer is not None)
FORMATS = WRITE_FORMATS  # the output formats (the CLI's --format)
TIMED_FORMATS = tuple(f.name for f in TABLE if f.timed)
BATCH_SUFFIXES = {f.name: f.batch_suffix for f in TABLE if f.batch_suffix is not None}


def by_name(name: str) -> Format | None:
    """The format called ``name``, or ``None``."""
    return _BY_NAME.get(name)
