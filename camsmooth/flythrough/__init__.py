"""Shaping a fitted path into a camera move: a render camera, a level horizon.

``shaping``  :class:`Flythrough`: a path whose samples carry the render camera and level
``horizon``  the world's up direction and roll-free orientations through the vertical
"""

from camsmooth.flythrough.shaping import Flythrough, override_intrinsics, render_camera

__all__ = ["Flythrough", "override_intrinsics", "render_camera"]
