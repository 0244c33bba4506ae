"""nerfstudio and instant-ngp files: ``camera_path.json`` (for ``ns-render camera-path``) and
``transforms.json`` (the data format), with nerfstudio's chain of world transforms.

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
``W_R`` its rotation. ``ns-render`` then uses ``fx = fy = (H / 2) / tan(fov / 2)`` (``fov``
vertical, degrees) and the principal point at the image centre.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from pathlib import PurePosixPath
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.geometry import rotations as rt
from camsmooth.io.atomic import atomic_path
from camsmooth.io.text import read_json_object
from camsmooth.timebase import TimeOrigin
from camsmooth.trajectory import Camera, Trajectory

__all__ = [
    "GL_FROM_CV",
    "NS_PROCESS_DATA_TRANSFORM",
    "nerfstudio_world",
    "load_applied_transform",
    "load_dataparser_transform",
    "gl_camera_to_world",
    "camera_path_dict",
    "write_nerfstudio",
    "read_camera_path",
    "transforms_dict",
    "write_transforms",
    "read_transforms",
]

GL_FROM_CV = np.diag([1.0, -1.0, -1.0])
"""Right-multiply an OpenCV camera rotation by this to get the OpenGL one (and back)."""

NS_PROCESS_DATA_TRANSFORM = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
"""ns-process-data's ``applied_transform`` for COLMAP data: ``(x, y, z) -> (x, z, -y)``."""


# -- similarity transforms as 4x4 matrices [[s R, s t], [0, 1]] -------------------------------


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


# -- camera_path.json ------------------------------------------------------------------------


def _render_size(traj: Trajectory, resolution: tuple[int, int] | None) -> tuple[int, int]:
    if resolution is not None:
        w, h = (int(v) for v in resolution)
        if w <= 0 or h <= 0:
            raise CamsmoothError(f"resolution must be positive, got {w}x{h}")
        return w, h
    if traj.cameras is None:
        raise CamsmoothError(
            "camera_path.json needs a render size and field of view: the trajectory has no "
            "camera intrinsics (give `fov` and `resolution`)"
        )
    return traj.cameras[0].width, traj.cameras[0].height


def _fps(traj: Trajectory, fps: float | None) -> float:
    if fps is not None:
        if not (math.isfinite(fps) and fps > 0):
            raise CamsmoothError(f"fps must be positive, got {fps}")
        return float(fps)
    if len(traj) < 2:
        return 30.0
    return float(1.0 / np.median(np.diff(traj.times)))


def camera_path_dict(
    traj: Trajectory,
    *,
    world: ArrayLike | None = None,
    fov: float | None = None,
    resolution: tuple[int, int] | None = None,
    fps: float | None = None,
    camera_type: str = "perspective",
    is_cycle: bool = False,
) -> dict[str, Any]:
    """The ``camera_path.json`` content for ``traj`` (see the module notes).

    ``fps`` (default: from the frame times) and the frame count give ``seconds = frames /
    fps``, as ns-render plays them. ``is_cycle``: the frames are one lap of a closed path,
    the first not repeated at the end.

    ``fov``: vertical field of view in degrees for every frame (default: each pose's camera,
    from ``fy`` and its height). ``resolution``: ``(width, height)`` of the render (default:
    the first camera's). ``fps`` (default: from the median time step); ``seconds`` is
    ``frames / fps``, which is how ns-render times the video.
    """
    if len(traj) == 0:
        raise CamsmoothError("refusing to write an empty camera path")
    w, h = _render_size(traj, resolution)
    if fov is not None:
        if not 0 < fov < 180:
            raise CamsmoothError(f"field of view must be in (0, 180) degrees, got {fov}")
        fovs = np.full(len(traj), float(fov))
    elif traj.cameras is not None:
        fovs = np.array([c.vertical_fov_deg for c in traj.cameras])
        _warn_if_not_centred(traj.cameras[0])
    else:
        raise CamsmoothError("camera_path.json needs a field of view: give `fov`")
    rate = _fps(traj, fps)
    c2w = gl_camera_to_world(traj, world)
    frames = [
        {"camera_to_world": [float(v) for v in c2w[i].reshape(-1)], "fov": float(fovs[i]),
         "aspect": w / h}
        for i in range(len(traj))
    ]
    return {
        "camera_type": camera_type,
        "render_height": h,
        "render_width": w,
        "fps": rate,
        "seconds": len(traj) / rate,
        "is_cycle": bool(is_cycle),
        "smoothness_value": 0.0,
        "keyframes": [],
        "camera_path": frames,
        "camsmooth": {
            "times": [float(t) for t in traj.times],
            **({} if traj.time_origin.is_zero else {"time_origin": traj.time_origin.to_dict()}),
            "note": "written by camsmooth; camera_to_world is OpenGL (x right, y up, z back), "
                    "row-major",
        },
    }


def _warn_if_not_centred(cam: Camera) -> None:
    off = max(abs(cam.cx - cam.width / 2) / cam.width, abs(cam.cy - cam.height / 2) / cam.height)
    if off > 0.01 or abs(cam.fx - cam.fy) > 0.01 * cam.fy or any(cam.distortion):
        warnings.warn(
            "ns-render uses a centred, square-pixel, undistorted pinhole camera: the source "
            f"camera (cx={cam.cx:.1f}, cy={cam.cy:.1f}, fx={cam.fx:.1f}, fy={cam.fy:.1f}"
            f"{', with distortion' if any(cam.distortion) else ''}) is approximated by its "
            "vertical field of view",
            stacklevel=3,
        )


def write_nerfstudio(
    traj: Trajectory,
    path: str | os.PathLike[str],
    *,
    transforms: str | os.PathLike[str] | None = None,
    dataparser_transforms: str | os.PathLike[str] | None = None,
    legacy: bool | None = None,
    fov: float | None = None,
    resolution: tuple[int, int] | None = None,
    fps: float | None = None,
    camera_type: str = "perspective",
    is_cycle: bool = False,
) -> None:
    """Write ``traj`` (COLMAP world) as nerfstudio's ``camera_path.json``, atomically.

    ``transforms`` / ``dataparser_transforms``: the files whose world chain to apply (see
    :func:`nerfstudio_world`); the rest as in :func:`camera_path_dict`.
    """
    W, info = nerfstudio_world(transforms, dataparser_transforms, legacy=legacy)
    d = camera_path_dict(traj, world=W, fov=fov, resolution=resolution, fps=fps,
                         camera_type=camera_type, is_cycle=is_cycle)
    d["camsmooth"]["world"] = {k: v for k, v in info.items() if v is not None}
    d["camsmooth"]["world_from_colmap"] = W.tolist()
    text = json.dumps(d, indent=1)
    with atomic_path(path) as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")


def read_camera_path(path: str | os.PathLike[str], *, world: ArrayLike | None = None) -> Trajectory:
    """Read a ``camera_path.json`` back to OpenCV poses in the COLMAP world.

    ``world``: the 4x4 ``W`` it was written with (default: the one camsmooth recorded in
    the file, else identity). Times: camsmooth's recorded ones, else as ns-render plays the
    file: frame ``i`` of ``N`` at ``i * seconds / N`` (``seconds`` is the video's length),
    else ``index / fps``. Intrinsics: centred pinhole from ``fov`` and the render size.
    """
    d = _read_json(path)
    frames = d.get("camera_path")
    if not isinstance(frames, list) or not frames:
        raise InputError("not a camera_path.json: 'camera_path' must be a non-empty list", path)
    try:
        c2w = np.array([np.asarray(f["camera_to_world"], dtype=np.float64).reshape(4, 4)
                        for f in frames])
        w, h = int(d["render_width"]), int(d["render_height"])
        fovs = [float(f["fov"]) for f in frames]
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"malformed camera_path.json ({type(exc).__name__}: {exc})", path) from None
    extra = d.get("camsmooth", {}) if isinstance(d.get("camsmooth"), dict) else {}
    W = np.asarray(world if world is not None else extra.get("world_from_colmap", np.eye(4)),
                   dtype=np.float64)
    times = extra.get("times")
    if not isinstance(times, list) or len(times) != len(frames):
        times = np.arange(len(frames)) / _playback_fps(d, len(frames), path)
    cams = [Camera.from_fov(w, h, f) for f in fovs]
    try:
        origin = TimeOrigin.from_dict(extra["time_origin"]) if "time_origin" in extra else None
        return _from_gl(times, c2w, W, cameras=cams, time_origin=origin,
                        metadata={"source": str(path), "format": "nerfstudio"})
    except CamsmoothError as exc:
        raise InputError(str(exc), path) from None


def _playback_fps(d: dict[str, Any], frames: int, path: object) -> float:
    """Frames per second as ns-render plays a camera path: ``N / seconds``, else ``fps``."""
    for key, rate in (("seconds", lambda v: frames / v), ("fps", lambda v: v)):
        v = d.get(key)
        if v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            unit = "seconds" if key == "seconds" else "frames per second"
            raise InputError(f"'{key}' must be a positive number of {unit}, got {v!r}", path)
        return float(rate(float(v)))
    return 30.0


# -- ns-export cameras ----------------------------------------------------------------------


def read_ns_cameras(path: str | os.PathLike[str], *, fps: float = 30.0,
                    world: ArrayLike | None = None) -> Trajectory:
    """Read the camera list ``ns-export cameras`` writes (``transforms_train.json``,
    ``transforms_eval.json``): a JSON list of ``{"file_path": ..., "transform": 3x4}``.

    ``transform`` is nerfstudio's OpenGL camera_to_world in its dataparser world (oriented,
    centred, scaled); ``world`` is that world's 4x4 from COLMAP's (default identity: poses
    stay in nerfstudio's world). The list has no times: frame ``i`` is at ``i / fps``.
    Names are the image file names.
    """
    from camsmooth.io.text import read_text

    try:
        d = json.loads(read_text(path, "JSON file"))
    except json.JSONDecodeError as exc:
        raise InputError(f"invalid JSON: {exc.msg}", path, exc.lineno) from None
    except RecursionError:
        raise InputError("JSON nested too deeply", path) from None
    if not isinstance(d, list) or not d:
        raise InputError("an ns-export camera list must be a non-empty JSON list", path)
    mats, names = [], []
    for i, f in enumerate(d):
        if not isinstance(f, dict) or "transform" not in f:
            raise InputError(f"camera {i}: expected an object with 'file_path' and 'transform'", path)
        m = _as4(f["transform"], f"camera {i}: transform", path)
        mats.append(m)
        names.append(str(f.get("file_path", f"{i:05d}")))
    if not (math.isfinite(fps) and fps > 0):
        raise CamsmoothError(f"fps must be positive, got {fps}")
    W = None if world is None else np.asarray(world, dtype=np.float64)
    try:
        return _from_gl(np.arange(len(mats)) / float(fps), np.array(mats), W, names=names,
                        metadata={"source": str(path), "format": "ns-cameras"})
    except CamsmoothError as exc:
        raise InputError(str(exc), path) from None


# -- transforms.json -------------------------------------------------------------------------

_FISHEYE = ("OPENCV_FISHEYE",)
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
    ids = traj.metadata.get("image_ids")
    ids = ids if isinstance(ids, list) and len(ids) == len(traj) else None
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
        parts = PurePosixPath(name.replace("\\", "/")).parts
        if not name or name.startswith(("/", "\\")) or ".." in parts or "\n" in name:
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
    from camsmooth.io.colmap import natural_key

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
    if all(isinstance(v, int) for v in ids):
        meta["image_ids"] = [ids[i] for i in idx]
    if A is not None:
        meta["applied_transform"] = A.tolist()
    try:
        return _from_gl(np.arange(len(idx)) / fps, mats[idx], A,
                        names=[names[i] for i in idx], cameras=[cams[i] for i in idx],
                        metadata=meta)
    except CamsmoothError as exc:
        raise InputError(str(exc), path) from None
