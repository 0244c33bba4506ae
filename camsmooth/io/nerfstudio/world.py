"""nerfstudio's chain of world transforms, and its OpenGL camera axes.

Camera axes. camsmooth is OpenCV (x right, y down, z forward); nerfstudio and instant-ngp are
OpenGL (x right, y up, z backwards): ``R_gl = R_cv F`` with ``F = diag(1, -1, -1)``.

The world chain. A point ``x`` of the COLMAP world reaches the world a trained nerfstudio
model renders in through two maps::

    x_T = a A x                      transforms.json world  (ns-process-data)
    x_N = s (D_R x_T + D_t)          model world            (ns-train's dataparser)

* ``A`` is ``applied_transform`` (3x4) recorded in transforms.json; ns-process-data uses the
  axis permutation ``(x, y, z) -> (x, z, -y)`` unless run with
  ``--keep-original-world-coordinate`` (then no ``applied_transform``, ``A = I``); ``a`` is
  ``applied_scale`` (default 1).
* ``D = [D_R | D_t]`` (``transform``) and ``s`` (``scale``) are in
  ``outputs/.../dataparser_transforms.json``: auto-orientation, centring and scaling.
  Current nerfstudio stores ``D`` already composed with ``A`` (and ``s`` with ``a``), so
  that it maps the COLMAP world straight to the model world: ``x_N = s (D_R x + D_t)``.
  Older versions stored the part after the transforms.json world only. With both files
  given, camsmooth tells the two apart by which of them reproduces nerfstudio's own
  normalisation of the training cameras (centred, largest coordinate 1; see
  :func:`nerfstudio_world`).

A camera pose ``(R_wc, c)`` of the COLMAP world maps to ``camera_to_world`` of the model
world as ``[[W_R R_wc F, W(c)], [0, 0, 0, 1]]`` where ``W`` is the composed similarity and
``W_R`` its rotation. Similarities are 4x4 matrices ``[[s R, s t], [0, 1]]``.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.geometry import rotations as rt
from camsmooth.io.text import read_json_object
from camsmooth.trajectory import Trajectory

__all__ = ["GL_FROM_CV", "NS_PROCESS_DATA_TRANSFORM", "nerfstudio_world", "load_applied_transform",
           "load_dataparser_transform", "gl_camera_to_world"]


GL_FROM_CV = np.diag([1.0, -1.0, -1.0])
"""Right-multiply an OpenCV camera rotation by this to get the OpenGL one (and back)."""


NS_PROCESS_DATA_TRANSFORM = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
"""ns-process-data's ``applied_transform`` for COLMAP data: ``(x, y, z) -> (x, z, -y)``."""


def _as4(m: ArrayLike, what: str, path: object) -> NDArray[np.float64]:
    try:
        a = np.asarray(m, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{what} must be a finite 3x4 or 4x4 matrix of numbers", path) from None
    if a.shape == (3, 4):
        a = np.vstack([a, [0.0, 0.0, 0.0, 1.0]])
    if a.shape != (4, 4) or not np.isfinite(a).all():
        raise InputError(f"{what} must be a finite 3x4 or 4x4 matrix, got shape {a.shape}", path)
    return a


def _split(m: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
    """``(scale, rotation)`` of a similarity ``[[s R, s t], [0, 1]]``; raises otherwise."""
    lin = m[:3, :3]
    det = float(np.linalg.det(lin))
    if not det > 0:
        raise CamsmoothError(f"world transform is not a proper similarity (det {det:.3g})")
    s = det ** (1.0 / 3.0)
    R = lin / s
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-6:
        raise CamsmoothError("world transform is not a similarity (rotation part not orthogonal)")
    return s, R


def _read_json(path: str | os.PathLike[str]) -> dict[str, Any]:
    return read_json_object(path)


def load_applied_transform(transforms: str | os.PathLike[str] | dict[str, Any],
                           path: object = None) -> NDArray[np.float64] | None:
    """``a A`` (4x4) from a transforms.json (path or dict), or ``None`` when it has neither
    ``applied_transform`` nor ``applied_scale``."""
    d = transforms if isinstance(transforms, dict) else _read_json(transforms)
    where = path if path is not None else transforms if not isinstance(transforms, dict) else None
    if "applied_transform" not in d and "applied_scale" not in d:
        return None
    A = _as4(d.get("applied_transform", np.eye(4)[:3]), "applied_transform", where)
    try:
        a = float(d.get("applied_scale", 1.0))
    except (TypeError, ValueError):
        raise InputError("applied_scale must be a number", where) from None
    if not (math.isfinite(a) and a > 0):
        raise InputError(f"applied_scale must be positive, got {a}", where)
    S = np.diag([a, a, a, 1.0])
    return S @ A


def load_dataparser_transform(path: str | os.PathLike[str]) -> NDArray[np.float64]:
    """``[[s D_R, s D_t], [0, 1]]`` from a dataparser_transforms.json."""
    d = _read_json(path)
    if "transform" not in d or "scale" not in d:
        raise InputError("not a dataparser_transforms.json: needs 'transform' and 'scale'", path)
    D = _as4(d["transform"], "transform", path)
    try:
        s = float(d["scale"])
    except (TypeError, ValueError):
        raise InputError("scale must be a number", path) from None
    if not (math.isfinite(s) and s > 0):
        raise InputError(f"scale must be positive, got {s}", path)
    out = D.copy()
    out[:3, :] *= s
    try:
        _split(out)
    except CamsmoothError as exc:
        raise InputError(str(exc), path) from None
    return out


def _frame_matrices(d: dict[str, Any], path: object) -> NDArray[np.float64]:
    frames = d.get("frames")
    if not isinstance(frames, list):
        raise InputError("transforms.json needs a 'frames' list", path)
    out = []
    for i, f in enumerate(frames):
        try:
            out.append(_as4(f["transform_matrix"], f"frame {i}: transform_matrix", path))
        except (KeyError, TypeError):
            raise InputError(f"frame {i} has no transform_matrix", path) from None
    return np.array(out).reshape(-1, 4, 4)


def _normalisation_misfit(centres: NDArray[np.float64]) -> float:
    """How far camera centres are from nerfstudio's default normalisation (mean 0 with
    ``center_method="poses"``, largest absolute coordinate 1 with ``auto_scale_poses``)."""
    big = float(np.abs(centres).max())
    if big == 0:
        return math.inf
    return float(np.linalg.norm(centres.mean(axis=0))) / big + abs(big - 1.0)


def nerfstudio_world(
    transforms: str | os.PathLike[str] | None = None,
    dataparser_transforms: str | os.PathLike[str] | None = None,
    *,
    legacy: bool | None = None,
) -> tuple[NDArray[np.float64], dict[str, Any]]:
    """``(W, info)``: the 4x4 similarity from the COLMAP world to the target world.

    * neither file: ``W = I`` (the COLMAP world, OpenGL camera axes);
    * ``transforms`` only: the transforms.json world, ``W = a A``;
    * ``dataparser_transforms`` only: the model world, ``W = s D`` (current nerfstudio);
    * both: ``W = s D`` or, for an older nerfstudio whose ``D`` starts from the
      transforms.json world, ``W = s D a A``. ``legacy`` forces the choice; by default the
      one under which the transforms.json frames land centred with largest coordinate 1
      (nerfstudio's default normalisation) is taken, and recorded in ``info``.
    """
    info: dict[str, Any] = {"transforms": None, "dataparser_transforms": None}
    W = np.eye(4)
    A = None
    tdict = None
    if transforms is not None:
        tdict = _read_json(transforms)
        A = load_applied_transform(tdict, transforms)
        info["transforms"] = str(transforms)
        info["applied_transform"] = None if A is None else A.tolist()
    if dataparser_transforms is None:
        if A is not None:
            W = A
        return W, info
    D = load_dataparser_transform(dataparser_transforms)
    info["dataparser_transforms"] = str(dataparser_transforms)
    if A is None:
        info["chain"] = "dataparser"
        return D, info
    if legacy is None:
        mats = _frame_matrices(tdict, transforms)
        if len(mats) == 0:
            legacy = False
        else:
            c_T = mats[:, :, 3]
            modern = (D @ np.linalg.inv(A) @ c_T.T).T[:, :3]
            old = (D @ c_T.T).T[:, :3]
            legacy = _normalisation_misfit(old) < _normalisation_misfit(modern)
            info["misfit_modern"] = _normalisation_misfit(modern)
            info["misfit_legacy"] = _normalisation_misfit(old)
    info["chain"] = "dataparser o applied (legacy nerfstudio)" if legacy else "dataparser"
    return (D @ A if legacy else D), info


def gl_camera_to_world(traj: Trajectory, world: ArrayLike | None = None) -> NDArray[np.float64]:
    """``(N, 4, 4)`` OpenGL camera_to_world matrices of ``traj`` in ``W``'s target world."""
    W = np.eye(4) if world is None else np.asarray(world, dtype=np.float64)
    _, WR = _split(W)
    out = np.zeros((len(traj), 4, 4))
    out[:, :3, :3] = WR @ traj.rotation_matrices() @ GL_FROM_CV
    out[:, :3, 3] = traj.positions @ W[:3, :3].T + W[:3, 3]
    out[:, 3, 3] = 1.0
    return out


def _from_gl(times: ArrayLike, c2w: NDArray[np.float64], world: NDArray[np.float64] | None,
             **kwargs: Any) -> Trajectory:
    """Inverse of :func:`gl_camera_to_world`: OpenCV world_from_cam in the COLMAP world."""
    W = np.eye(4) if world is None else world
    s, WR = _split(W)
    Winv = np.linalg.inv(W)
    rt.check_rotation_matrices(c2w[:, :3, :3], "camera")
    R = rt.orthonormalize(c2w[:, :3, :3])
    R_cv = WR.T @ R @ GL_FROM_CV
    c = c2w[:, :3, 3] @ Winv[:3, :3].T + Winv[:3, 3]
    return Trajectory(times, rt.quat_from_matrix(R_cv), c, **kwargs)
