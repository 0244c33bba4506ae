"""Aiming a camera: unit directions and the orientation of a camera looking at a point.

The one ``look_at`` of the package: synthetic scenes aim their cameras with it and the
preview places its view cameras with it (as matrices, :func:`rotations.matrix_from_quat`).

Conventions (docs/conventions.md): world_from_cam quaternions ``(w, x, y, z)`` with OpenCV
camera axes (x right, y down, z forward); positions in any one length unit; angles in radians.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt
from camsmooth.geometry.lift import lift

__all__ = ["unit", "look_at", "UP"]

Array = NDArray[np.float64]

#: World up of the package's scenes: z (gravity along -z).
UP = np.array([0.0, 0.0, 1.0])


def unit(v: ArrayLike) -> Array:
    """``v / |v|`` along the last axis (float64); raises :class:`CamsmoothError` on a zero vector."""
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(n == 0):
        raise CamsmoothError("a direction has zero length")
    return v / n


def look_at(positions: ArrayLike, targets: ArrayLike, roll: ArrayLike = 0.0,
            up: ArrayLike = UP) -> Array:
    """world_from_cam quaternions ``(..., 4)`` of cameras at ``positions`` looking at ``targets``.

    The camera's z axis points at the target, x to the right and horizontal (perpendicular to
    ``up``), y down (image up leans towards ``up``); then ``roll`` (radians, about the viewing
    direction, clockwise as seen by the camera) is applied. A sequence ``(N, 4)`` is lifted
    onto one hemisphere (:func:`camsmooth.geometry.lift.lift`). Raises
    :class:`CamsmoothError` where a position and its target coincide or the view is parallel
    to ``up``.
    """
    eye, target = np.broadcast_arrays(np.asarray(positions, dtype=np.float64),
                                      np.asarray(targets, dtype=np.float64))
    d = target - eye
    if np.any(np.linalg.norm(d, axis=-1) < 1e-12):
        raise CamsmoothError("look_at: the eye and the target are the same point")
    z = unit(d)
    up = np.broadcast_to(unit(up), z.shape)
    x = np.cross(z, up)
    nx = np.linalg.norm(x, axis=-1, keepdims=True)
    if np.any(nx < 1e-9):
        raise CamsmoothError("look_at: the viewing direction is parallel to the up direction")
    x = x / nx
    y = np.cross(z, x)
    q = rt.quat_from_matrix(np.stack([x, y, z], axis=-1))
    roll = np.broadcast_to(np.asarray(roll, dtype=np.float64), q.shape[:-1])
    q = qt.multiply(q, rt.quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), roll))
    return lift(q)[0] if q.ndim == 2 else q
