"""``transforms.json``, the data format of nerfstudio and instant-ngp, both ways.

Poses are OpenGL camera_to_world in the file's world (``applied_transform`` / ``applied_scale``
from the COLMAP world, see :mod:`camsmooth.io.nerfstudio.world`); intrinsics are at the top
level when every frame shares them, else per frame (``fl_x``, ``cx``, OpenCV or fisheye
distortion keys).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import PurePosixPath
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.io.atomic import atomic_path
from camsmooth.io.nerfstudio.world import (
    NS_PROCESS_DATA_TRANSFORM,
    _as4,
    _frame_matrices,
    _from_gl,
    _read_json,
    gl_camera_to_world,
    load_applied_transform,
)
from camsmooth.names import natural_key, outside_dataset
from camsmooth.trajectory import Camera, Trajectory

__all__ = ["transforms_dict", "write_transforms", "read_transforms"]


_FISHEYE = ("OPENCV_FISHEYE",)


# COLMAP's camera models with a focal length and principal point (pycolmap 4's CameraModelId
# but INVALID and EQUIRECTANGULAR): what a Camera holds, and what camsmooth writes here
CENTRAL_MODELS = ("SIMPLE_PINHOLE", "PINHOLE", "SIMPLE_RADIAL", "SIMPLE_RADIAL_FISHEYE", "RADIAL",
                  "RADIAL_FISHEYE", "OPENCV", "OPENCV_FISHEYE", "FULL_OPENCV", "FOV",
                  "THIN_PRISM_FISHEYE", "RAD_TAN_THIN_PRISM_FISHEYE", "SIMPLE_DIVISION", "DIVISION",
                  "SIMPLE_FISHEYE", "FISHEYE", "EUCM")


_OPENCV_KEYS = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")


_FISHEYE_KEYS = ("k1", "k2", "k3", "k4")


def _camera_fields(cam: Camera) -> dict[str, Any]:
    keys = _FISHEYE_KEYS if cam.model in _FISHEYE else _OPENCV_KEYS
    if len(cam.distortion) > len(keys):
        raise CamsmoothError(f"camera model {cam.model}: {len(cam.distortion)} distortion "
                             "coefficients do not fit transforms.json")
    d: dict[str, Any] = {"camera_model": cam.model, "fl_x": cam.fx, "fl_y": cam.fy,
                         "cx": cam.cx, "cy": cam.cy, "w": cam.width, "h": cam.height}
    d.update({k: float(v) for k, v in zip(keys, cam.distortion, strict=False)})
    return d


def _camera_from_fields(f: dict[str, Any], top: dict[str, Any], where: str,
                        path: object) -> Camera:
    def get(k: str) -> Any:
        return f[k] if k in f else top.get(k)

    try:
        w, h = get("w"), get("h")
        if w is None or h is None:
            raise InputError(f"{where}: no image size ('w', 'h')", path)
        w, h = int(w), int(h)
        fx, fy = get("fl_x"), get("fl_y")
        if fx is None and get("camera_angle_x") is not None:
            fx = 0.5 * w / math.tan(0.5 * float(get("camera_angle_x")))
        if fy is None and get("camera_angle_y") is not None:
            fy = 0.5 * h / math.tan(0.5 * float(get("camera_angle_y")))
        if fx is None and fy is None:
            raise InputError(f"{where}: no focal length ('fl_x' or 'camera_angle_x')", path)
        fx = float(fx if fx is not None else fy)
        fy = float(fy if fy is not None else fx)
        cx = float(get("cx")) if get("cx") is not None else w / 2.0
        cy = float(get("cy")) if get("cy") is not None else h / 2.0
        model = get("camera_model")
        if model is not None and model not in CENTRAL_MODELS:
            # nerfstudio's EQUIRECTANGULAR, VR180_L, ORTHOPHOTO, FISHEYE624 ...: read as a
            # pinhole from fl_x they would draw and project wrongly without a word
            raise InputError(f"{where}: 'camera_model' is {model!r}, not a camera camsmooth models "
                             "(a pinhole with COLMAP's distortion models: PINHOLE, OPENCV, "
                             "OPENCV_FISHEYE, ...)", path)
        keys = _FISHEYE_KEYS if model in _FISHEYE else _OPENCV_KEYS
        dist = [float(get(k)) if get(k) is not None else None for k in keys]
        while dist and dist[-1] is None:
            dist.pop()
        dist = [0.0 if v is None else v for v in dist]
        if model is None:
            model = "OPENCV" if any(dist) else "PINHOLE"
        if model == "PINHOLE" and not any(dist):
            dist = []
        return Camera(w, h, fx, fy, cx, cy, model=str(model), distortion=tuple(dist))
    except (TypeError, ValueError) as exc:
        raise InputError(f"{where}: bad intrinsics ({exc})", path) from None
    except CamsmoothError as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"{where}: {exc}", path) from None


def transforms_dict(
    traj: Trajectory,
    *,
    applied_transform: ArrayLike | bool = True,
    image_dir: str = "images",
    camera: Camera | None = None,
) -> dict[str, Any]:
    """transforms.json content for ``traj`` (COLMAP world, OpenCV cameras).

    ``applied_transform``: ``True`` (default) uses ns-process-data's world permutation and
    records it, so the file matches what ``ns-process-data`` writes for the same model;
    ``False`` keeps the COLMAP world (``--keep-original-world-coordinate``); a 3x4/4x4
    matrix applies and records that one. Intrinsics go at the top level when every pose has
    the same camera, else per frame.
    """
    if len(traj) == 0:
        raise CamsmoothError("refusing to write an empty transforms.json")
    cams = traj.cameras if traj.cameras is not None else (
        (camera,) * len(traj) if camera is not None else None)
    if cams is None:
        raise CamsmoothError("transforms.json needs camera intrinsics: the trajectory has none")
    if applied_transform is True:
        A = NS_PROCESS_DATA_TRANSFORM
    elif applied_transform is False:
        A = None
    else:
        A = _as4(applied_transform, "applied_transform", None)
    c2w = gl_camera_to_world(traj, A)
    names = traj.names or tuple(f"frame_{i + 1:05d}.png" for i in range(len(traj)))
    ids = traj.image_ids
    shared = len(set(cams)) == 1
    out: dict[str, Any] = dict(_camera_fields(cams[0])) if shared else {}
    frames = []
    for i in range(len(traj)):
        f: dict[str, Any] = {"file_path": str(PurePosixPath(image_dir) / names[i]),
                             "transform_matrix": c2w[i].tolist()}
        if ids is not None:
            f["colmap_im_id"] = int(ids[i])
        if not shared:
            f.update(_camera_fields(cams[i]))
        frames.append(f)
    out["frames"] = frames
    if A is not None:
        out["applied_transform"] = A[:3].tolist()
    return out


def write_transforms(
    traj: Trajectory,
    path: str | os.PathLike[str],
    *,
    applied_transform: ArrayLike | bool = True,
    image_dir: str = "images",
    camera: Camera | None = None,
) -> None:
    """Write ``traj`` as transforms.json (see :func:`transforms_dict`), atomically. Image
    names must be relative paths inside the dataset (no absolute paths, no ``..``): a
    trainer opens them."""
    for i, name in enumerate(traj.names or ()):
        if outside_dataset(name) or "\n" in name:
            raise CamsmoothError(f"frame {i}: image name {name!r} would point outside the dataset "
                                 "(absolute, '..' or empty): transforms.json is not written")
    text = json.dumps(transforms_dict(traj, applied_transform=applied_transform,
                                      image_dir=image_dir, camera=camera), indent=1, allow_nan=False)
    with atomic_path(path) as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")


def read_transforms(
    path: str | os.PathLike[str],
    *,
    fps: float = 30.0,
    order: str = "name",
    world: str = "colmap",
) -> Trajectory:
    """Read transforms.json into OpenCV world_from_cam poses.

    ``world="colmap"`` (default) undoes ``applied_transform``/``applied_scale`` when the
    file records them, giving the COLMAP world the file came from; ``world="file"`` keeps
    the file's own world. ``order="name"``: natural order of the image names (the path
    after a leading ``./`` and ``images/``); ``"file"``: as listed. Times ``index / fps``.
    """
    if order not in ("name", "file"):
        raise CamsmoothError(f"order must be 'name' or 'file', got {order!r}")
    if world not in ("colmap", "file"):
        raise CamsmoothError(f"world must be 'colmap' or 'file', got {world!r}")
    if not (math.isfinite(fps) and fps > 0):
        raise CamsmoothError(f"fps must be positive, got {fps}")
    d = _read_json(path)
    mats = _frame_matrices(d, path)
    if len(mats) == 0:
        raise InputError("transforms.json has no frames", path)
    frames = d["frames"]
    names = []
    for i, f in enumerate(frames):
        fp = f.get("file_path")
        if not isinstance(fp, str):
            raise InputError(f"frame {i} has no file_path", path)
        parts = PurePosixPath(fp.replace("\\", "/")).parts
        parts = parts[1:] if parts and parts[0] == "." else parts
        parts = parts[1:] if len(parts) > 1 and parts[0] == "images" else parts
        names.append(str(PurePosixPath(*parts)) if parts else fp)
    cams = [_camera_from_fields(f, d, f"frame {i}", path) for i, f in enumerate(frames)]
    A = load_applied_transform(d, path) if world == "colmap" else None
    idx = (sorted(range(len(names)), key=lambda i: natural_key(names[i])) if order == "name"
           else list(range(len(names))))
    ids = [f.get("colmap_im_id") for f in frames]
    meta: dict[str, Any] = {"source": str(path), "format": "transforms", "fps": float(fps),
                            "world": world if A is not None else "file"}
    image_ids = [ids[i] for i in idx] if all(isinstance(v, int) for v in ids) else None
    if A is not None:
        meta["applied_transform"] = A.tolist()
    try:
        return _from_gl(np.arange(len(idx)) / fps, mats[idx], A,
                        names=[names[i] for i in idx], cameras=[cams[i] for i in idx],
                        metadata=meta, image_ids=image_ids)
    except CamsmoothError as exc:
        raise InputError(str(exc), path) from None
