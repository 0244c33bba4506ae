"""COLMAP models in and out, through pycolmap (binary ``.bin`` or text ``.txt`` layouts).

Conventions at this boundary (DESIGN.md):

* COLMAP stores **cam_from_world** ``(R_cw, t)``; camsmooth stores world_from_cam, so
  ``q_wc = conj(q_cw)`` and the camera centre is ``c = -R_cw^T t``.
* pycolmap 4's ``Rotation3d.quat`` is ``(x, y, z, w)``; camsmooth is ``(w, x, y, z)``.
* Camera axes are the same in both (x right, y down, z forward); nothing is flipped.
* Intrinsics become :class:`camsmooth.Camera`: ``fx, fy, cx, cy`` from the model's focal and
  principal-point parameters (``fy = fx`` for the single-focal models), ``model`` is the
  COLMAP model name and ``distortion`` its extra parameters in COLMAP's order, which for
  ``OPENCV`` and ``FULL_OPENCV`` is OpenCV's ``(k1, k2, p1, p2[, k3, k4, k5, k6])``.
  ``SIMPLE_RADIAL`` ``(k)`` and ``RADIAL`` ``(k1, k2)`` are padded with zeros to OpenCV's
  four ``(k1, k2, p1, p2)`` so that ``cv2.projectPoints`` can use them directly; writing
  takes back only the parameters the model has.
* pycolmap 4 needs a rig and a frame for every image: writing uses one trivial rig per
  camera and one trivial frame per image (``frame_id = image_id``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..errors import CamsmoothError
from ..rotations import xyzw_from_quat
from ..trajectory import Camera, Trajectory
from .atomic import atomic_dir

__all__ = [
    "build_reconstruction",
    "write_colmap",
    "colmap_camera",
    "camera_from_colmap",
]

# Models whose extra parameters are padded to OpenCV's (k1, k2, p1, p2) on import.
_PADDED = {"SIMPLE_RADIAL": 1, "RADIAL": 2}
# Single-focal models and the two-focal model to use when fx != fy.
_TWO_FOCAL = {"SIMPLE_PINHOLE": "PINHOLE", "SIMPLE_RADIAL": "OPENCV", "RADIAL": "OPENCV"}


def _pycolmap():
    import pycolmap

    return pycolmap


def camera_from_colmap(cam: object) -> Camera:
    """A :class:`Camera` from a ``pycolmap.Camera`` (see the module notes for the mapping)."""
    params = np.asarray(cam.params, dtype=np.float64)
    fi = list(cam.focal_length_idxs())
    pi = list(cam.principal_point_idxs())
    ei = list(cam.extra_params_idxs())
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


def _observations_arrays(
    observations: Sequence[tuple[ArrayLike, ArrayLike]] | None, n_poses: int, n_points: int
) -> list[tuple[np.ndarray, np.ndarray]] | None:
    if observations is None:
        return None
    if len(observations) != n_poses:
        raise CamsmoothError(f"observations: {len(observations)} given for {n_poses} poses")
    out = []
    for i, (idx, xy) in enumerate(observations):
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2) if np.size(xy) else np.zeros((0, 2))
        if len(idx) != len(xy):
            raise CamsmoothError(
                f"observations of frame {i}: {len(idx)} point indices but {len(xy)} pixels"
            )
        if len(idx) and (idx.min() < 0 or idx.max() >= n_points):
            raise CamsmoothError(
                f"observations of frame {i}: point index out of range [0, {n_points})"
            )
        if len(np.unique(idx)) != len(idx):
            raise CamsmoothError(f"observations of frame {i}: a point is observed twice")
        if not np.isfinite(xy).all():
            raise CamsmoothError(f"observations of frame {i}: NaN or infinite pixel")
        out.append((idx, xy))
    return out


def build_reconstruction(
    traj: Trajectory,
    *,
    points: ArrayLike | None = None,
    colors: ArrayLike | None = None,
    observations: Sequence[tuple[ArrayLike, ArrayLike]] | None = None,
    camera: Camera | None = None,
) -> object:
    """A ``pycolmap.Reconstruction`` holding ``traj``'s poses as registered images.

    * One COLMAP camera (ids 1, 2, ...) per distinct :class:`Camera` of ``traj.cameras`` (or
      ``camera`` for every pose when the trajectory has none), each with its trivial rig.
    * Image ``i`` (id ``i + 1``) is named ``traj.names[i]`` or ``frame_{i:06d}.png``, and
      has the pose ``cam_from_world`` of ``traj`` pose ``i`` in a trivial frame.
    * ``points`` ``(M, 3)`` world points (ids ``1..M`` in order), ``colors`` ``(M, 3)``
      uint8 (default grey 128).
    * ``observations``: ``None`` or one ``(point_indices (K,), xy (K, 2))`` per pose: pixel
      observations (COLMAP pixel convention: the centre of the top-left pixel is
      ``(0.5, 0.5)``) of the 0-based ``points`` indices. They become the images' 2D points
      and the points' tracks.
    """
    pycolmap = _pycolmap()
    n = len(traj)
    if n == 0:
        raise CamsmoothError("cannot build a COLMAP model from an empty trajectory")
    if traj.cameras is not None:
        cams = traj.cameras
    elif camera is not None:
        cams = (camera,) * n
    else:
        raise CamsmoothError(
            "a COLMAP model needs camera intrinsics: the trajectory has none "
            "(give a camera, e.g. --fov and --resolution)"
        )
    names = traj.names if traj.names is not None else [f"frame_{i:06d}.png" for i in range(n)]
    if len(set(names)) != n:
        seen: set[str] = set()
        dup = next(s for s in names if s in seen or seen.add(s))
        raise CamsmoothError(f"image names must be unique for COLMAP; {dup!r} repeats")

    xyz = np.zeros((0, 3)) if points is None else np.asarray(points, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise CamsmoothError(f"points must have shape (M, 3), got {xyz.shape}")
    if not np.isfinite(xyz).all():
        raise CamsmoothError("points: NaN or infinite coordinate")
    m = len(xyz)
    if colors is None:
        rgb = np.full((m, 3), 128, dtype=np.uint8)
    else:
        rgb = np.asarray(colors)
        if rgb.shape != (m, 3):
            raise CamsmoothError(f"colors must have shape ({m}, 3), got {rgb.shape}")
        rgb = np.clip(np.rint(rgb), 0, 255).astype(np.uint8) if rgb.dtype != np.uint8 else rgb
    obs = _observations_arrays(observations, n, m)

    rec = pycolmap.Reconstruction()
    cam_ids: dict[Camera, int] = {}
    for cam in cams:
        if cam not in cam_ids:
            cam_ids[cam] = len(cam_ids) + 1
            rec.add_camera_with_trivial_rig(colmap_camera(cam, cam_ids[cam]))

    q_cw, t_cw = traj.cam_from_world()
    xyzw = xyzw_from_quat(q_cw)
    for i in range(n):
        image_id = i + 1
        if obs is not None and len(obs[i][0]):
            image = pycolmap.Image(name=names[i], keypoints=obs[i][1],
                                   camera_id=cam_ids[cams[i]], image_id=image_id)
        else:
            image = pycolmap.Image(name=names[i], camera_id=cam_ids[cams[i]], image_id=image_id)
        pose = pycolmap.Rigid3d(pycolmap.Rotation3d(xyzw[i]), t_cw[i])
        rec.add_image_with_trivial_frame(image, pose)

    # Tracks: group every (image, 2D index) by its 3D point, with one sort.
    if obs is not None and m:
        pt = np.concatenate([o[0] for o in obs])
        img = np.concatenate([np.full(len(o[0]), i + 1, dtype=np.int64) for i, o in enumerate(obs)])
        p2d = np.concatenate([np.arange(len(o[0]), dtype=np.int64) for o in obs])
        order = np.argsort(pt, kind="stable")
        pt, img, p2d = pt[order], img[order], p2d[order]
        bounds = np.searchsorted(pt, np.arange(m + 1))
        img_l, p2d_l = img.tolist(), p2d.tolist()
        for j in range(m):
            a, b = bounds[j], bounds[j + 1]
            track = pycolmap.Track(
                [pycolmap.TrackElement(img_l[k], p2d_l[k]) for k in range(a, b)]
            )
            rec.add_point3D(xyz[j], track, rgb[j])
    else:
        empty = pycolmap.Track()
        for j in range(m):
            rec.add_point3D(xyz[j], empty, rgb[j])
    return rec


def write_colmap(
    traj: Trajectory,
    path: str | os.PathLike[str],
    *,
    points: ArrayLike | None = None,
    colors: ArrayLike | None = None,
    observations: Sequence[tuple[ArrayLike, ArrayLike]] | None = None,
    camera: Camera | None = None,
    text: bool = False,
) -> None:
    """Write ``traj`` as a COLMAP model folder ``path`` (binary, or text with ``text=True``).

    The folder is written whole or not at all (it replaces an existing one); its parent
    must exist. See :func:`build_reconstruction` for ids, names and ``observations``.
    ``points``/``colors`` default to the trajectory's own ``metadata["points"]`` when it
    holds a :class:`camsmooth.points.PointCloud` and no observations are given.
    """
    if points is None and observations is None:
        cloud = traj.metadata.get("points")
        if cloud is not None and hasattr(cloud, "xyz") and len(cloud):
            points, colors = cloud.xyz, cloud.rgb
    rec = build_reconstruction(traj, points=points, colors=colors, observations=observations,
                               camera=camera)
    path = Path(path)
    with atomic_dir(path) as tmp:
        try:
            if text:
                rec.write_text(str(tmp))
            else:
                rec.write(str(tmp))
        except Exception as exc:  # pycolmap reports I/O failures as RuntimeError/ValueError
            raise CamsmoothError(f"{path}: could not write the COLMAP model ({exc})") from None
