"""Synthetic ground truth, noise like real estimates, and scene folders to test against.

``scenes``      smooth camera motions with scene geometry, by name (:data:`SCENES`)
``tags``        the ``tags`` scene in front of an AprilTag wall, and its layout
``noise``       noise, outliers, sign flips, drops and gaps, as estimates have them
``folder``      a scene written as a folder: gt.tum, noisy.tum, points.ply, COLMAP model
``tag_images``  rendered AprilTag image sequences with their ground truth
"""

from camsmooth.synth import tags as _tags  # noqa: F401 - registers the scene "tags"
from camsmooth.synth.scenes import (
    CAMERA_MOUNT,
    DEFAULT_CAMERA,
    SCENES,
    Motion,
    Scene,
    SceneFunction,
    body_euler,
    camera_from_body_euler,
    look_at,
    make_scene,
    observations,
    register_scene,
    scene_times,
)

__all__ = [
    "CAMERA_MOUNT", "DEFAULT_CAMERA", "SCENES", "Motion", "Scene", "SceneFunction", "body_euler",
    "camera_from_body_euler", "look_at", "make_scene", "observations", "register_scene", "scene_times",
]
