"""COLMAP models in and out, through pycolmap (binary ``.bin`` or text ``.txt`` layouts).

Conventions at this boundary (docs/conventions.md):

* COLMAP stores **cam_from_world** ``(R_cw, t)``; camsmooth stores world_from_cam, so
  ``q_wc = conj(q_cw)`` and the camera centre is ``c = -R_cw^T t``.
* pycolmap 4's ``Rotation3d.quat`` is ``(x, y, z, w)``; camsmooth is ``(w, x, y, z)``.
* Camera axes are the same in both (x right, y down, z forward); nothing is flipped.
* Intrinsics become :class:`camsmooth.Camera` (:mod:`.cameras`: the COLMAP model name and
  its extra parameters in COLMAP's order, padded to OpenCV's four for the radial models).
* pycolmap 4 needs a rig and a frame for every image: writing uses one trivial rig per
  camera and one trivial frame per image (``frame_id = image_id``).

The package, one concern a module: :mod:`.reader` (model -> trajectory), :mod:`.writer`
(trajectory -> model folder), :mod:`.cameras` (intrinsics both ways), :mod:`.model`
(finding the files, loading them into pycolmap checked), :mod:`.binary` and
:mod:`.text_files` (walking each layout's records), :mod:`.values` (refusing what pycolmap
would let through), :mod:`.points3d` (the scene points as arrays), :mod:`.tables` (what the
walkers hand to the checks). This front door names the public API and loads it on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from camsmooth.lazy import lazy_attributes

if TYPE_CHECKING:
    from camsmooth.io.colmap.cameras import camera_from_colmap, colmap_camera
    from camsmooth.io.colmap.reader import (
        from_reconstruction,
        import_report,
        read_colmap,
        read_points,
        time_from_image_name,
    )
    from camsmooth.io.colmap.writer import build_reconstruction, write_colmap
    from camsmooth.io.reports import ImportReport

__all__ = [
    "read_colmap",
    "import_report",
    "ImportReport",
    "read_points",
    "from_reconstruction",
    "time_from_image_name",
    "build_reconstruction",
    "write_colmap",
    "colmap_camera",
    "camera_from_colmap",
]

_LAZY = {
    "read_colmap": "reader", "import_report": "reader", "read_points": "reader",
    "from_reconstruction": "reader", "time_from_image_name": "reader",
    "build_reconstruction": "writer", "write_colmap": "writer",
    "colmap_camera": "cameras", "camera_from_colmap": "cameras", "ImportReport": "reader",
}

__getattr__ = lazy_attributes(__name__, _LAZY)
