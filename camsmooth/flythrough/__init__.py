"""Shaping a fitted path into a camera move: a render camera, a level horizon, the output.

``shaping``  :class:`Flythrough`: the step from a path's samples to the frames a renderer
             gets (level horizon, render camera)
``horizon``  the world's up direction and roll-free orientations through the vertical
``export``   :func:`write_options`: what the output file needs beside its frames, by format
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from camsmooth.lazy import lazy_attributes

if TYPE_CHECKING:
    from camsmooth.flythrough.export import ExportOptions, write_options
    from camsmooth.flythrough.shaping import Flythrough, override_intrinsics, render_camera

__all__ = ["ExportOptions", "Flythrough", "override_intrinsics", "render_camera", "write_options"]

# Loaded on first use, as the package's own front door (camsmooth) does.
_LAZY = {
    "ExportOptions": "export",
    "write_options": "export",
    "Flythrough": "shaping",
    "override_intrinsics": "shaping",
    "render_camera": "shaping",
}

__getattr__ = lazy_attributes(__name__, _LAZY)
