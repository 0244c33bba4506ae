"""Level the horizon: remove each camera's roll about its viewing direction.

Camera axes are OpenCV (x right, y down, z forward); poses are world_from_cam, so the
columns of ``R_wc`` are the camera axes in the world. For a world ``up`` vector (unit), the
levelled camera keeps its viewing direction ``f = R_wc e_z`` and takes::

    x' = normalize(f x up)      (right, horizontal)
    y' = f x x'                 (down, in the vertical plane through f)
    z' = f

i.e. the rotation about ``f`` that makes the camera's x axis horizontal with y pointing
down. Where ``f`` is within ``min_tilt`` of straight up or down the roll is undefined and the
camera is left as it is (reported in ``metadata["level_horizon"]["undefined"]``).

The up vector, when not given, is estimated from the cameras' x axes, which stay horizontal
when a level camera pitches (see :func:`estimate_up`); nerfstudio's
``orientation_method="up"`` takes the mean of the up axes instead, which pitch biases.
Levelling is a smooth map of orientations away from
vertical views, so levelling samples of a smooth path keeps it smooth.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import rotations as rt
from .errors import CamsmoothError
from .trajectory import Trajectory

__all__ = ["estimate_up", "roll_angles", "level_orientations", "level_horizon"]


def estimate_up(quaternions: ArrayLike) -> NDArray[np.float64]:
    """World up from upright-ish cameras (world_from_cam, wxyz).

    People hold cameras level more than they hold them unpitched: a camera pitched up or
    down still has a horizontal x axis. So up is the direction most orthogonal to all the
    cameras' x axes (the eigenvector of ``mean(x x^T)`` with the smallest eigenvalue),
    signed to agree with the mean of their up axes (``-y``). When the x axes do not span the
    horizontal plane (the middle eigenvalue at most ``0.17**2``: an RMS angle error under
    about 10 degrees, e.g. all cameras facing one way), the mean up axis is projected onto
    the plane orthogonal to the dominant x direction instead. This is nerfstudio's
    ``orientation_method="vertical"`` (``camera_utils.auto_orient_and_center_poses``), with
    the same threshold. Raises when the mean up axis is shorter than 0.1 (e.g. a camera
    rolled through every angle).
    """
    R = rt.matrix_from_quat(np.asarray(quaternions, dtype=np.float64).reshape(-1, 4))
    if len(R) == 0:
        raise CamsmoothError("cannot estimate the up direction without cameras")
    m = -R[:, :, 1].mean(axis=0)
    n = float(np.linalg.norm(m))
    if n < 0.1:
        raise CamsmoothError(
            "cannot estimate the up direction: the cameras' up axes point every way "
            f"(mean length {n:.3f}); give it explicitly (--up x,y,z)"
        )
    m = m / n
    x = R[:, :, 0]
    lam, vec = np.linalg.eigh(x.T @ x / len(x))  # ascending
    if lam[1] > 0.17**2:  # the x axes span a plane: its normal is up
        up = vec[:, 0]
    else:  # one horizontal direction only: the mean up, minus its part along it
        up = m - vec[:, 2] * (vec[:, 2] @ m)
        if np.linalg.norm(up) < 1e-9:
            up = m
    up = up / np.linalg.norm(up)
    return up if up @ m >= 0 else -up


def _unit_up(up: ArrayLike) -> NDArray[np.float64]:
    u = np.asarray(up, dtype=np.float64).reshape(3)
    n = float(np.linalg.norm(u))
    if not np.isfinite(u).all() or n == 0:
        raise CamsmoothError(f"up direction must be a finite non-zero vector, got {u.tolist()}")
    return u / n


def roll_angles(quaternions: ArrayLike, up: ArrayLike) -> NDArray[np.float64]:
    """Signed roll (radians) of each camera about its viewing direction relative to ``up``.

    Zero when the camera's x axis is horizontal and its y axis points down; positive when
    the camera is turned clockwise about +z (its view of the horizon turns anticlockwise).
    NaN where the viewing direction is vertical.
    """
    u = _unit_up(up)
    R = rt.matrix_from_quat(np.asarray(quaternions, dtype=np.float64).reshape(-1, 4))
    x, f = R[:, :, 0], R[:, :, 2]
    right = np.cross(f, u)
    s = np.linalg.norm(right, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        right = right / s[:, None]
    down = np.cross(f, right)
    # x = cos(r) right + sin(r) down  (rotation by r about f).
    ang = np.arctan2(np.sum(x * down, axis=1), np.sum(x * right, axis=1))
    return np.where(s > 1e-12, ang, np.nan)


def level_orientations(
    quaternions: ArrayLike, up: ArrayLike, *, min_tilt: float = math.radians(1.0)
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """``(levelled quaternions (N, 4), undefined (N,) bool)``; see the module notes.

    ``min_tilt`` (radians): views closer than this to vertical are left unchanged and
    flagged. The sign of each output quaternion follows its input (hemisphere kept).
    """
    u = _unit_up(up)
    q = np.asarray(quaternions, dtype=np.float64).reshape(-1, 4)
    R = rt.matrix_from_quat(q)
    f = R[:, :, 2]
    right = np.cross(f, u)
    s = np.linalg.norm(right, axis=1)  # sin of the angle between f and up
    undefined = s < math.sin(min_tilt)
    safe = np.where(undefined, 1.0, s)
    right = right / safe[:, None]
    down = np.cross(f, right)
    Rn = np.stack([right, down, f], axis=2)
    qn = rt.quat_from_matrix(Rn)
    qn = np.where(undefined[:, None], q / np.linalg.norm(q, axis=1, keepdims=True), qn)
    flip = np.sum(qn * q, axis=1) < 0
    qn[flip] *= -1.0
    return qn, undefined


def level_horizon(
    traj: Trajectory, up: ArrayLike | None = None, *, min_tilt: float = math.radians(1.0)
) -> Trajectory:
    """``traj`` with every camera's roll removed relative to ``up`` (estimated if ``None``).

    Positions, times, names and cameras are unchanged; ``metadata["level_horizon"]`` records
    the up vector used, the largest roll removed (degrees) and how many views were too
    close to vertical to level.
    """
    if len(traj) == 0:
        return traj
    u = estimate_up(traj.quaternions) if up is None else _unit_up(up)
    roll = roll_angles(traj.quaternions, u)
    qn, undefined = level_orientations(traj.quaternions, u, min_tilt=min_tilt)
    meta = dict(traj.metadata)
    finite = roll[np.isfinite(roll) & ~undefined]
    meta["level_horizon"] = {
        "up": [float(v) for v in u],
        "up_estimated": up is None,
        "max_roll_removed_deg": float(np.degrees(np.abs(finite).max())) if len(finite) else 0.0,
        "undefined": int(undefined.sum()),
    }
    return traj.replace(quaternions=qn, metadata=meta)
