"""Reading and writing trajectories: one entry point, formats chosen by name or content.

==============  =============================================  ===============================
format          read                                           write
==============  =============================================  ===============================
``tum``         ``timestamp tx ty tz qx qy qz qw`` text        ``*.tum``, ``*.txt``
``euroc``       EuRoC ``data.csv`` (ns stamps, wxyz)           ``*.csv``
``kitti``       KITTI poses (12 numbers a line; ``times``)     ``--format kitti``
``json``        camsmooth JSON (``*.json``)                    ``*.json``
``colmap``      a model folder, or a file in it                a model folder (``--format colmap``)
``nerfstudio``  ``camera_path.json`` (back to COLMAP world)    ``camera_path*.json`` for ns-render
``transforms``  ``transforms.json`` (instant-ngp/ns)           ``transforms.json``
``blender``     -                                              ``*.py``: a Blender script
``ns-cameras``  ``ns-export cameras`` list (``transforms_*``)  -
``bag``         ROS 1 ``.bag``, ROS 2 ``.db3``/``.mcap``/folder  -
==============  =============================================  ===============================

Without ``format`` the reader is chosen by content, not only by extension: a ``.csv`` or
``.txt`` whose header names EuRoC columns is EuRoC, 12 numbers a line is KITTI, a JSON list
is an ns-export camera list, ``images.txt`` means its COLMAP model folder. With ``format``
given and the content saying otherwise, a warning says so. Every writer is atomic: the
output appears whole or not at all.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from camsmooth.io.formats import FORMATS, READ_FORMATS, WRITE_FORMATS
from camsmooth.lazy import lazy_attributes

if TYPE_CHECKING:
    from camsmooth.io.dispatch import (
        batch_inputs,
        guess_read_format,
        guess_write_format,
        read,
        sniff_text_format,
        write,
    )
    from camsmooth.io.jsonfmt import read_json, write_json
    from camsmooth.io.tum import read_tum, write_tum

__all__ = [
    "read",
    "write",
    "read_tum",
    "write_tum",
    "read_json",
    "write_json",
    "FORMATS",
    "READ_FORMATS",
    "WRITE_FORMATS",
    "guess_read_format",
    "guess_write_format",
    "sniff_text_format",
    "batch_inputs",
]

# Loaded on first use: naming a format (the command line's --help) needs no numpy.
_LAZY = {
    "read": "dispatch", "write": "dispatch", "guess_read_format": "dispatch",
    "guess_write_format": "dispatch", "sniff_text_format": "dispatch", "batch_inputs": "dispatch",
    "read_tum": "tum", "write_tum": "tum", "read_json": "jsonfmt", "write_json": "jsonfmt",
}


__getattr__ = lazy_attributes(__name__, _LAZY)
