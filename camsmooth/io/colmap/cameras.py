"""COLMAP cameras and camsmooth's :class:`~camsmooth.trajectory.Camera`, both ways.

``fx, fy, cx, cy`` come from the model's focal and principal-point parameters (``fy = fx``
for the single-focal models), ``model`` is the COLMAP model name and ``distortion`` its
extra parameters in COLMAP's order, which for ``OPENCV`` and ``FULL_OPENCV`` is OpenCV's
``(k1, k2, p1, p2[, k3, k4, k5, k6])``. ``SIMPLE_RADIAL`` ``(k)`` and ``RADIAL`` ``(k1, k2)``
are padded with zeros to OpenCV's four ``(k1, k2, p1, p2)`` so that ``cv2.projectPoints`` can
use them directly; writing takes back only the parameters the model has.
"""

from __future__ import annotations

import numpy as np

from camsmooth.errors import CamsmoothError
from camsmooth.trajectory import Camera

__all__ = ["camera_from_colmap", "colmap_camera"]


# Models whose extra parameters are padded to OpenCV's (k1, k2, p1, p2) on import.
_PADDED = {"SIMPLE_RADIAL": 1, "RADIAL": 2}


# Single-focal models and the two-focal model to use when fx != fy.
_TWO_FOCAL = {"SIMPLE_PINHOLE": "PINHOLE", "SIMPLE_RADIAL": "OPENCV", "RADIAL": "OPENCV"}


def _pycolmap():
    from camsmooth.lazy import import_pycolmap

    pycolmap = import_pycolmap()

    return pycolmap


def camera_from_colmap(cam: object) -> Camera:
    """A :class:`Camera` from a ``pycolmap.Camera`` (see the module notes for the mapping)."""
    params = np.asarray(cam.params, dtype=np.float64)
    fi = list(cam.focal_length_idxs())
    pi = list(cam.principal_point_idxs())
    ei = list(cam.extra_params_idxs())
    if not fi or len(pi) != 2:  # EQUIRECTANGULAR: no pinhole to read it as
        raise CamsmoothError(f"camera {cam.camera_id}: model {cam.model.name} has no focal length and "
                             "principal point; camsmooth models pinhole cameras (with distortion)")
    fx = float(params[fi[0]])
    fy = float(params[fi[1]]) if len(fi) > 1 else fx
    model = cam.model.name
    extra = [float(v) for v in params[ei]]
    if model in _PADDED:
        extra = extra + [0.0] * (4 - len(extra))
    return Camera(int(cam.width), int(cam.height), fx, fy, float(params[pi[0]]),
                  float(params[pi[1]]), model=model, distortion=tuple(extra))


def colmap_camera(camera: Camera, camera_id: int) -> object:
    """A ``pycolmap.Camera`` for ``camera``; the inverse of :func:`camera_from_colmap`.

    A single-focal model with ``fx != fy`` is written as its two-focal relative
    (``SIMPLE_PINHOLE`` -> ``PINHOLE``, ``(SIMPLE_)RADIAL`` -> ``OPENCV``); a ``PINHOLE``
    camera that carries non-zero distortion is written as ``OPENCV`` (4 coefficients) or
    ``FULL_OPENCV`` (up to 8). Coefficients the model cannot hold must be zero.
    """
    pycolmap = _pycolmap()
    model = camera.model or "PINHOLE"
    dist = [float(v) for v in camera.distortion]
    if model not in pycolmap.CameraModelId.__members__ or model == "INVALID":
        raise CamsmoothError(f"camera model {model!r} is not a COLMAP camera model")
    if model == "PINHOLE" and any(dist):
        model = "OPENCV" if len(dist) <= 4 else "FULL_OPENCV"
    if model in _TWO_FOCAL and camera.fx != camera.fy:
        model = _TWO_FOCAL[model]
    cam = pycolmap.Camera.create_from_model_name(camera_id, model, camera.fx, camera.width,
                                                 camera.height)
    params = np.array(cam.params, dtype=np.float64)
    fi = list(cam.focal_length_idxs())
    pi = list(cam.principal_point_idxs())
    ei = list(cam.extra_params_idxs())
    params[fi[0]] = camera.fx
    if len(fi) > 1:
        params[fi[1]] = camera.fy
    params[pi[0]], params[pi[1]] = camera.cx, camera.cy
    n = len(ei)
    if any(dist[n:]):
        raise CamsmoothError(
            f"camera model {model} holds {n} distortion coefficients; "
            f"{len(dist)} non-zero ones given ({dist})"
        )
    params[ei] = (dist + [0.0] * n)[:n]
    cam.params = params
    return cam
