"""Shaping a fitted path into a camera move: a render camera, a level horizon, the output.

``shaping``  :class:`Flythrough`: the step from a path's samples to the frames a renderer
             gets (level horizon, render camera)
``horizon``  the world's up direction and roll-free orientations through the vertical
``export``   :func:`write_options`: what the output file needs beside its frames, by format
"""

from camsmooth.flythrough.export import ExportOptions, write_options
from camsmooth.flythrough.shaping import Flythrough, override_intrinsics, render_camera

__all__ = ["ExportOptions", "Flythrough", "override_intrinsics", "render_camera", "write_options"]
