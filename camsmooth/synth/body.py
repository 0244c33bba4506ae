"""A camera on a body (vehicle) frame, and the body's yaw-pitch-roll angles.

The body frame is x forward, y left, z up; the camera (OpenCV axes: x right, y down, z
forward) looks along the body's x. Angles are intrinsic ZYX (yaw, pitch, roll) in radians,
positive pitch nose down; quaternions wxyz, world_from_cam.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt

__all__ = ["CAMERA_MOUNT", "camera_from_body_euler", "body_euler"]

Array = NDArray[np.float64]

#: world_from_cam of a camera mounted on a body (vehicle) frame with x forward, y left, z up:
#: camera z (forward) = body x, camera x (right) = body -y, camera y (down) = body -z.
CAMERA_MOUNT = rt.quat_from_matrix(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))


def camera_from_body_euler(yaw: Array, pitch: Array, roll: Array) -> Array:
    """world_from_cam of a camera on a body with intrinsic ZYX angles (radians).

    The body (x forward, y left, z up) has ``R = Rz(yaw) Ry(pitch) Rx(roll)``; positive pitch
    turns the nose down. The camera sits on it through :data:`CAMERA_MOUNT`.
    """
    body = rt.quat_from_euler("ZYX", np.stack([yaw, pitch, roll], axis=-1))
    return qt.multiply(body, CAMERA_MOUNT)


def body_euler(quaternions: Array) -> Array:
    """The body's ``(yaw, pitch, roll)`` (intrinsic ZYX, radians) of world_from_cam poses.

    The inverse of :func:`camera_from_body_euler` (up to the usual Euler ambiguity: pitch is
    reported in ``[-pi/2, pi/2]``, so a pitch beyond 90 degrees comes back as
    ``(yaw + pi, pi - pitch, roll + pi)``: the jump Euler interpolation trips over).
    """
    body = qt.multiply(quaternions, qt.conjugate(CAMERA_MOUNT))
    return rt.euler_from_quat("ZYX", body)
