"""nerfstudio's ``camera_path.json`` (what ``ns-render camera-path`` plays), both ways.

``camera_to_world`` is OpenGL, row-major, in the target world of the chain
(:mod:`camsmooth.io.nerfstudio.world`). ``ns-render`` uses ``fx = fy = (H / 2) / tan(fov / 2)``
(``fov`` vertical, degrees) and the principal point at the image centre, and plays frame
``i`` of ``N`` at ``i * seconds / N``.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.io.atomic import atomic_path
from camsmooth.io.nerfstudio.training import read_ns_config
from camsmooth.io.nerfstudio.viewer import VIEWER_DEFAULT_FOV_DEG, viewer_keyframes
from camsmooth.io.nerfstudio.world import _from_gl, _read_json, gl_camera_to_world, nerfstudio_world
from camsmooth.timebase import TimeOrigin
from camsmooth.trajectory import Camera, Trajectory

__all__ = ["camera_path_dict", "write_nerfstudio", "read_camera_path"]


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
    keyframes: Trajectory | None = None,
) -> dict[str, Any]:
    """The ``camera_path.json`` content for ``traj`` (see the module notes).

    ``fps`` (default: from the frame times) and the frame count give ``seconds = frames /
    fps``, as ns-render plays them. ``is_cycle``: the frames are one lap of a closed path,
    the first not repeated at the end.

    ``fov``: vertical field of view in degrees for every frame (default: each pose's camera,
    from ``fy`` and its height). ``resolution``: ``(width, height)`` of the render (default:
    the first camera's). ``fps`` (default: from the median time step); ``seconds`` is
    ``frames / fps``, which is how ns-render times the video.

    ``keyframes``: key poses (COLMAP world, OpenCV cameras, times on ``traj``'s clock, as
    :meth:`~camsmooth.curves.path.PosePath.retimed_keys` gives them) for nerfstudio's viewer,
    whose "Load Path" rebuilds a path from ``keyframes`` alone (ns-render reads only
    ``camera_path``). Each is written as the viewer writes one
    (nerfstudio/viewer/render_panel.py): ``matrix``, the row-major OpenGL camera_to_world in
    the same world and scale as ``camera_to_world`` (the viewer multiplies the translation by
    its scene scale, 10, on loading and divides on saving); ``fov`` in degrees; ``aspect``;
    and the time from the key before as an overridden transition, so that the viewer's spline
    passes the keys when this video does.
    ``default_fov`` is the viewer's starting 75 degrees: the viewer overrides a key's field of
    view with its own only where the two differ, as it writes keys whose FOV was overridden.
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
    seconds = len(traj) / rate
    keys: list[dict[str, Any]] = []
    if keyframes is not None:  # the keys' own cameras' fields of view, else the frames'
        key_fov = fov if fov is not None or keyframes.cameras is not None else float(fovs[0])
        keys = viewer_keyframes(keyframes, traj.times, world, key_fov, w / h, seconds, is_cycle)
    transitions = [k["override_transition_sec"] for k in keys if k["override_transition_sec"] is not None]
    return {
        "camera_type": camera_type,
        "render_height": h,
        "render_width": w,
        "fps": rate,
        "seconds": seconds,
        "is_cycle": bool(is_cycle),
        "smoothness_value": 0.0,
        "default_fov": VIEWER_DEFAULT_FOV_DEG,
        "default_transition_sec": max(float(np.mean(transitions)), 0.001) if transitions else 2.0,
        "keyframes": keys,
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
    ns_config: str | os.PathLike[str] | None = None,
    keyframes: Trajectory | None = None,
) -> None:
    """Write ``traj`` (COLMAP world) as nerfstudio's ``camera_path.json``, atomically.

    ``transforms`` / ``dataparser_transforms``: the files whose world chain to apply (see
    :func:`nerfstudio_world`). ``ns_config``: instead of them, the trained model's
    ``outputs/.../config.yml`` (what ``ns-render --load-config`` takes); its
    ``dataparser_transforms.json`` and its dataset's ``transforms.json`` are found from it
    (:func:`read_ns_config`). The rest as in :func:`camera_path_dict`.
    """
    run = None
    if ns_config is not None:
        if transforms is not None or dataparser_transforms is not None:
            raise CamsmoothError("give `ns_config` or the files it names (`transforms`, "
                                 "`dataparser_transforms`), not both")
        run = read_ns_config(ns_config)
        transforms, dataparser_transforms = run.transforms, run.dataparser_transforms
    W, info = nerfstudio_world(transforms, dataparser_transforms, legacy=legacy)
    d = camera_path_dict(traj, world=W, fov=fov, resolution=resolution, fps=fps,
                         camera_type=camera_type, is_cycle=is_cycle, keyframes=keyframes)
    d["camsmooth"]["world"] = {k: v for k, v in info.items() if v is not None}
    if run is not None:
        d["camsmooth"]["world"]["config"] = str(run.config)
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
    kind = d.get("camera_type", "perspective")
    if kind != "perspective":  # 'fov' means another thing for fisheye and equirectangular renders
        raise InputError(f"'camera_type' is {kind!r}: camsmooth reads perspective camera paths only "
                         "(their 'fov' is a pinhole's vertical field of view)", path)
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
