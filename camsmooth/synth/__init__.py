"""Synthetic ground truth, noise like real estimates, and scene folders to test against.

``scenes``        the scene registry (:data:`SCENES`), :func:`make_scene`, the scene camera
``builtin``       the built-in scenes: orbit, flythrough, handheld, turntable, gimbal
``tags``          the ``tags`` scene in front of an AprilTag wall, its layout and camera
``clouds``        the scenes' geometry: coloured points on planes, boxes and spheres
``body``          a camera mounted on a body frame, and the body's yaw-pitch-roll
``observations``  what each camera sees of the points (the COLMAP model's tracks)
``noise``         noise, outliers, sign flips, drops and gaps, as estimates have them
``folder``        a scene written as a folder: gt.tum, noisy.tum, points.ply, COLMAP model
``tag_images``    rendered AprilTag image sequences with their ground truth

``DEFAULT_CAMERA`` is the name this package has always given :data:`SCENE_CAMERA`.

Unlike the lazy front doors of :mod:`camsmooth` and :mod:`camsmooth.io`, this one imports its
modules at once: importing them registers the built-in scenes (and then ``tags``) in
:data:`SCENES`, in the order the command line lists them.
"""

from camsmooth.geometry.aim import look_at
from camsmooth.synth import builtin as _builtin  # noqa: F401 - registers the built-in scenes
from camsmooth.synth import tags as _tags  # noqa: F401 - registers the scene "tags" (after them)
from camsmooth.synth.body import CAMERA_MOUNT, body_euler, camera_from_body_euler
from camsmooth.synth.observations import observations
from camsmooth.synth.scenes import (
    SCENE_CAMERA,
    SCENES,
    Motion,
    Scene,
    SceneFunction,
    make_scene,
    register_scene,
    scene_times,
)

DEFAULT_CAMERA = SCENE_CAMERA

__all__ = [
    "CAMERA_MOUNT", "DEFAULT_CAMERA", "SCENE_CAMERA", "SCENES", "Motion", "Scene", "SceneFunction",
    "body_euler", "camera_from_body_euler", "look_at", "make_scene", "observations", "register_scene",
    "scene_times",
]
