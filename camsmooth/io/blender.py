"""Blender: a Python script that builds the camera path in a Blender scene.

``write_blender`` writes one self-contained script (the data embedded, no other file, pure
Python: only ``bpy`` and the standard library). ``blender --python path.py``, Blender's Text
Editor (Run Script) or ``exec`` in its Python console adds, in a new collection:

* an empty ``NAME`` (the camsmooth world: move or rotate it to place everything at once),
* a camera ``NAME camera`` under it, keyframed: ``location`` and ``rotation_quaternion``
  (``rotation_mode = 'QUATERNION'``), linear between keys, one key per sample at frame
  ``frame_start + (t - t_0) fps``; it becomes the scene camera,
* when there are scene points, a mesh ``NAME points`` of their vertices (with a ``Col``
  colour attribute unless all white). Blender draws loose vertices in Edit Mode; to render
  them, give the object a *Mesh to Points* geometry node.

and sets the scene's frame rate (``render.fps`` / ``render.fps_base``), frame range,
resolution and pixel aspect.

Camera axes. camsmooth cameras are OpenCV (x right, y down, looking along +z); a Blender
camera looks along its -z with y up. The Blender camera's world matrix is
``[[R_wc F, c], [0, 0, 0, 1]]`` with ``F = diag(1, -1, -1)``; as quaternions
``q_blender = q_wc (0, 1, 0, 0)``, then lifted onto one hemisphere so that the keys do not
jump between ``q`` and ``-q``. The world itself is not changed: Blender's z is camsmooth's
z (a COLMAP world is usually not z-up; rotate the empty).

Intrinsics (the first frame's camera): ``sensor_fit = 'HORIZONTAL'`` on a 36 mm wide
sensor, ``lens = fx 36 / W`` (mm); ``fy != fx`` becomes the pixel aspect (Blender keeps
both at least 1); the principal point becomes the lens shift, ``shift_x = (W/2 - cx) / W``
and ``shift_y = (fx / fy) (cy - H/2) / W`` (both in units of the image width, as Blender's
horizontal fit measures them; pixel corners at whole coordinates, as COLMAP). Distortion is
not representable and is dropped with a warning. Without intrinsics the camera keeps
Blender's defaults.

The numbers are embedded as zlib-compressed, base64 little-endian float32: the precision
Blender stores keyframes and vertices in.
"""

from __future__ import annotations

import base64
import math
import os
import warnings
import zlib
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.lift import lift
from camsmooth.io.atomic import write_text
from camsmooth.trajectory import Camera, PointCloud, Trajectory

__all__ = ["SENSOR_WIDTH_MM", "blender_camera_settings", "blender_keys", "blender_script", "write_blender"]

SENSOR_WIDTH_MM = 36.0  # Blender's default sensor width
_Q_FLIP = np.array([0.0, 1.0, 0.0, 0.0])  # 180 degrees about x: diag(1, -1, -1)
_NAME_BYTES = 48  # Blender names hold 63 bytes; room for " camera" / " points" and ".001"


def _rate(traj: Trajectory, fps: float | None) -> float:
    if fps is not None:
        if not (math.isfinite(fps) and fps > 0):
            raise CamsmoothError(f"`fps` must be positive, got {fps}")
        return float(fps)
    if len(traj) < 2:
        return 30.0
    return float(1.0 / np.median(np.diff(traj.times)))


def _scene_rate(rate: float) -> tuple[int, float]:
    """Blender's ``(render.fps, render.fps_base)`` for ``rate`` frames per second:
    ``fps / fps_base == rate`` (29.97 is ``30 / 1.001``)."""
    whole = max(1, min(32767, int(round(rate))))
    base = whole / rate
    return whole, (1.0 if abs(base - 1.0) < 1e-9 else base)


def blender_keys(traj: Trajectory, *, fps: float | None = None,
                 frame_start: int = 1) -> tuple[NDArray[np.float64], float]:
    """``(keys, rate)``: one row ``frame, x, y, z, qw, qx, qy, qz`` per pose, Blender camera
    axes (see the module notes), quaternions on one hemisphere; ``rate`` in frames per
    second (default: from the median time step). Frames within 1e-6 of a whole number are
    rounded to it."""
    rate = _rate(traj, fps)
    frames = frame_start + (traj.times - traj.times[0]) * rate
    whole = np.rint(frames)
    frames = np.where(np.abs(frames - whole) < 1e-6, whole, frames)
    q, _ = lift(qt.multiply(traj.quaternions, _Q_FLIP))
    return np.column_stack([frames, traj.positions, q]), rate


def blender_camera_settings(cam: Camera) -> dict[str, float | int | str]:
    """Blender camera and render settings for the pinhole ``cam`` (module notes): ``lens``
    and ``sensor_width``/``sensor_height`` in mm, ``shift_x``/``shift_y`` in image widths,
    ``pixel_aspect_x``/``pixel_aspect_y``, ``resolution_x``/``resolution_y`` in pixels."""
    w, h = cam.width, cam.height
    ycor = cam.fx / cam.fy  # Blender's pixel_aspect_y / pixel_aspect_x
    return {
        "sensor_fit": "HORIZONTAL",
        "sensor_width": SENSOR_WIDTH_MM,
        "sensor_height": SENSOR_WIDTH_MM * h / w,
        "lens": cam.fx * SENSOR_WIDTH_MM / w,
        "shift_x": (w / 2.0 - cam.cx) / w,
        "shift_y": ycor * (cam.cy - h / 2.0) / w,
        "pixel_aspect_x": max(1.0, 1.0 / ycor),
        "pixel_aspect_y": max(1.0, ycor),
        "resolution_x": w,
        "resolution_y": h,
    }


def _pack(values: ArrayLike, dtype: str) -> str:
    """``values`` as little-endian ``dtype``, zlib, base64, in lines of 100 characters."""
    raw = np.ascontiguousarray(values, dtype=np.dtype(dtype).newbyteorder("<")).tobytes()
    text = base64.b64encode(zlib.compress(raw, 9)).decode("ascii")
    return "\n".join(text[i:i + 100] for i in range(0, len(text), 100))


def _cloud(traj: Trajectory, points: PointCloud | ArrayLike | None) -> PointCloud | None:
    if points is None:
        return traj.points
    return points if isinstance(points, PointCloud) else PointCloud(points)


def _intrinsics(traj: Trajectory) -> Camera | None:
    if traj.cameras is None:
        return None
    cam = traj.cameras[0]
    if any(c != cam for c in traj.cameras):
        warnings.warn("the Blender camera takes the first frame's intrinsics; later frames with other "
                      "intrinsics get them too", stacklevel=3)
    if any(cam.distortion):
        warnings.warn(f"Blender's camera is an undistorted pinhole: the {cam.model} distortion "
                      f"{tuple(cam.distortion)} is dropped", stacklevel=3)
    return cam


def _clip(keys: NDArray[np.float64], cloud: PointCloud | None) -> tuple[float, float]:
    """Clip distances that hold the scene: the extent of the camera centres and points."""
    pts = keys[:, 1:4] if cloud is None or not len(cloud) else np.vstack([keys[:, 1:4], cloud.xyz])
    size = float(np.max(np.ptp(pts, axis=0))) if len(pts) > 1 else 0.0
    near = 0.1 if size <= 0 else min(0.1, max(size * 1e-4, 1e-4))
    return near, max(100.0, 4.0 * size)


def blender_script(
    traj: Trajectory,
    *,
    fps: float | None = None,
    frame_start: int = 1,
    points: PointCloud | ArrayLike | None = None,
    name: str = "camsmooth",
) -> str:
    """The Blender script for ``traj`` (see the module notes and :func:`write_blender`)."""
    if len(traj) == 0:
        raise CamsmoothError("refusing to write an empty camera path")
    if isinstance(frame_start, bool) or int(frame_start) != frame_start or frame_start < 0:
        raise CamsmoothError(f"`frame_start` must be a whole frame number >= 0, got {frame_start}")
    keys, rate = blender_keys(traj, fps=fps, frame_start=int(frame_start))
    scene_fps, fps_base = _scene_rate(rate)
    cloud = _cloud(traj, points)
    cam = _intrinsics(traj)
    settings = blender_camera_settings(cam) if cam is not None else {}
    near, far = _clip(keys, cloud)
    # errors="replace": a file name's bytes that are not UTF-8 (surrogates) become "?"
    label = (name.encode("utf-8", errors="replace")[:_NAME_BYTES].decode("utf-8", errors="ignore")
             or "camsmooth")
    n_points = 0 if cloud is None else len(cloud)
    colors = n_points and not bool(np.all(cloud.rgb == 255))
    lines = [
        '"""Blender scene setup written by camsmooth: a keyframed camera path'
        f'{" and its scene points" if n_points else ""}.',
        "",
        "Run it with `blender --python THIS_FILE`, from Blender's Text Editor (Run Script), or",
        "exec() it in Blender's Python console. It needs nothing but Blender.",
        '"""',
        "import array, base64, sys, zlib",
        "",
        "import bpy",
        "",
        f"NAME = {label!r}",
        f"FPS, FPS_BASE = {scene_fps}, {fps_base!r}  # {rate:.10g} frames per second",
        f"FRAME_START = {int(frame_start)}",
        f"FRAME_END = {int(math.ceil(keys[-1, 0] - 1e-6))}",
        f"CLIP = ({near!r}, {far!r})",
        f"CAMERA = {settings!r}",
        f"KEYS = {len(keys)}  # rows: frame, x, y, z, qw, qx, qy, qz (Blender camera axes)",
        f'KEY_DATA = """\n{_pack(keys, "f4")}\n"""',
        f"POINTS = {n_points}",
        f'POINT_DATA = """\n{_pack(cloud.xyz, "f4") if n_points else ""}\n"""',
        f'COLOR_DATA = """\n{_pack(cloud.rgb, "u1") if colors else ""}\n"""',
        _SCRIPT_BODY,
    ]
    return "\n".join(lines)


_SCRIPT_BODY = '''

def unpack(code, text):
    """The numbers in ``text``: base64 of zlib of little-endian array items."""
    a = array.array(code, zlib.decompress(base64.b64decode(text)))
    if sys.byteorder == "big":
        a.byteswap()
    return a


def keyframe(obj, keys):
    """Key location and rotation_quaternion of ``obj`` at every row of ``keys``."""
    n = len(keys) // 8
    obj.location = keys[1:4]
    obj.rotation_quaternion = keys[4:8]
    obj.keyframe_insert("location", frame=keys[0])
    obj.keyframe_insert("rotation_quaternion", frame=keys[0])
    ad = obj.animation_data
    try:
        curves = ad.action.fcurves  # Blender 4.x
    except AttributeError:  # Blender 5: layered actions
        from bpy_extras import anim_utils

        curves = anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot).fcurves
    linear = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items["LINEAR"].value
    for fc in curves:
        col = {"location": 1, "rotation_quaternion": 4}.get(fc.data_path)
        if col is None:
            continue
        col += fc.array_index
        co = array.array("f", bytes(8 * n))
        co[0::2] = keys[0::8]
        co[1::2] = keys[col::8]
        points = fc.keyframe_points
        if n > len(points):
            points.add(n - len(points))
        points.foreach_set("co", co)
        points.foreach_set("interpolation", [linear] * n)
        fc.update()


def build(scene=None):
    """Add the camera path (and points) to ``scene`` (default: the current one); returns the
    camera object."""
    scene = scene or bpy.context.scene
    coll = bpy.data.collections.new(NAME)
    scene.collection.children.link(coll)
    root = bpy.data.objects.new(NAME, None)
    coll.objects.link(root)

    data = bpy.data.cameras.new(NAME + " camera")
    for key, value in CAMERA.items():
        if hasattr(data, key):
            setattr(data, key, value)
    data.clip_start, data.clip_end = CLIP
    cam = bpy.data.objects.new(NAME + " camera", data)
    coll.objects.link(cam)
    cam.parent = root
    cam.rotation_mode = "QUATERNION"
    keyframe(cam, unpack("f", KEY_DATA))

    if POINTS:
        mesh = bpy.data.meshes.new(NAME + " points")
        mesh.vertices.add(POINTS)
        mesh.vertices.foreach_set("co", unpack("f", POINT_DATA))
        if COLOR_DATA.strip():
            rgb = unpack("B", COLOR_DATA)
            rgba = array.array("f", [1.0]) * (4 * POINTS)
            for i in range(3):
                rgba[i::4] = array.array("f", [v / 255.0 for v in rgb[i::3]])
            attr = mesh.color_attributes.new("Col", "BYTE_COLOR", "POINT")
            attr.data.foreach_set("color_srgb" if hasattr(attr.data[0], "color_srgb") else "color", rgba)
        mesh.update()
        pts = bpy.data.objects.new(NAME + " points", mesh)
        coll.objects.link(pts)
        pts.parent = root

    render = scene.render
    render.fps, render.fps_base = FPS, FPS_BASE
    for key in ("resolution_x", "resolution_y", "pixel_aspect_x", "pixel_aspect_y"):
        if key in CAMERA:
            setattr(render, key, CAMERA[key])
    if CAMERA:
        render.resolution_percentage = 100
    scene.frame_start, scene.frame_end = FRAME_START, max(FRAME_END, FRAME_START)
    scene.camera = cam
    scene.frame_set(FRAME_START)
    return cam


build()
'''


def _default_name(path: str | os.PathLike[str]) -> str:
    stem = Path(path).name
    for ext in (".py", ".blender"):
        if stem.lower().endswith(ext):
            stem = stem[: -len(ext)]
    return stem or "camsmooth"


def write_blender(
    traj: Trajectory,
    path: str | os.PathLike[str],
    *,
    fps: float | None = None,
    frame_start: int = 1,
    points: PointCloud | ArrayLike | None = None,
    name: str | None = None,
) -> None:
    """Write ``traj`` as a Blender Python script (module notes), atomically.

    ``fps``: the scene's frames per second (default: from the median time step); sample the
    path at ``fps`` for one key per frame. ``frame_start``: the frame of the first pose.
    ``points``: scene points for the mesh (default: ``traj.points``; an empty array for
    none). ``name``: the objects' name (default: the file name without ``.blender.py``).
    """
    text = blender_script(traj, fps=fps, frame_start=frame_start, points=points,
                          name=name if name is not None else _default_name(path))
    write_text(path, text)
