"""Offscreen rendering with Open3D's legacy ``Visualizer`` (EGL on Mesa, no X server, CPU).

This is the one module that talks to Open3D's renderer. A :class:`Renderer` owns one hidden
window of a fixed size; :meth:`Renderer.render` draws the static scene (meshes and point
clouds, uploaded once) from a camera given as world_from_cam (OpenCV axes: x right, y down,
z forward) with pinhole intrinsics, and returns an ``(H, W, 3)`` uint8 RGB image.

Open3D's legacy view control accepts only a centred principal point, square pixels and a
vertical field of view of at most 90 degrees. Other intrinsics are met exactly by rendering
a larger centred image and resampling it with one affine warp (OpenCV), so that a world point
lands at ``K @ (R_cw X + t_cw)`` in the output for any ``fx, fy, cx, cy``.

``K`` follows COLMAP and :class:`camsmooth.Camera`: pixel ``(i, j)`` spans
``[i, i + 1) x [j, j + 1)``, its centre at ``(i + 0.5, j + 0.5)``; a centred camera has
``cx = width / 2``. (Open3D and OpenCV put pixel centres at integers; the half pixel is
converted here.)
"""

from __future__ import annotations

import math
import os
import re
import tempfile
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.lazy import MissingExtra, optional_import
from camsmooth.preview._capture import captured_output
from camsmooth.preview.geometry import MeshData

__all__ = [
    "RenderError", "Renderer", "Marker", "Points", "Scene", "DEBIAN_PACKAGES", "MAX_VFOV_DEG",
]

DEBIAN_PACKAGES = "libusb-1.0-0 libgl1 libegl1 libegl-mesa0 libgl1-mesa-dri"
MAX_VFOV_DEG = 90.0  # open3d's legacy ViewControl clamps its field of view to [5, 90]
MIN_VFOV_DEG = 5.0


class RenderError(CamsmoothError):
    """Open3D cannot render on this machine (missing system libraries or no EGL)."""


def _help(detail: str) -> str:
    return (
        f"open3d cannot render offscreen here ({detail}); on Debian/Ubuntu install the system "
        f"packages: sudo apt-get install -y {DEBIAN_PACKAGES}"
    )


def import_open3d() -> Any:
    """Import open3d quietly, or raise :class:`~camsmooth.lazy.MissingExtra` (not installed)
    or :class:`RenderError` (installed, but the system packages it loads are missing)."""
    # Mesa's EGL probes Wayland and complains on stderr when XDG_RUNTIME_DIR is unset.
    if not os.environ.get("XDG_RUNTIME_DIR"):
        os.environ["XDG_RUNTIME_DIR"] = tempfile.mkdtemp(prefix="camsmooth-xdg-")
    try:
        o3d = optional_import("open3d", "rendering previews")
    except MissingExtra:
        raise
    except (ImportError, OSError) as exc:  # libusb / libGL missing: import itself fails
        raise RenderError(_help(f"import failed: {str(exc).splitlines()[0]}")) from None
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    return o3d


@dataclass(frozen=True)
class Points:
    """A coloured point cloud: ``xyz`` (N, 3), ``rgb`` (N, 3) in [0, 1]."""

    xyz: NDArray[np.float64]
    rgb: NDArray[np.float64]


@dataclass(frozen=True)
class Marker:
    """The current-pose frustum, drawn over each frame as 2D lines (not by open3d: updating
    a mesh every frame cost more than the rest of the frame). ``size`` in scene units,
    ``vertical_fov_deg`` and ``aspect`` of the frustum, ``color`` RGB in [0, 1]."""

    size: float
    aspect: float = 4.0 / 3.0
    vertical_fov_deg: float = 50.0
    color: tuple[float, float, float] = (0.85, 0.0, 0.35)


@dataclass(frozen=True)
class Scene:
    """What a renderer draws: static meshes and point clouds, plus an optional marker.

    ``marker`` (a :class:`Marker`) is placed per frame at a world_from_cam pose and drawn by
    :mod:`camsmooth.preview.frames`. ``point_size`` is in pixels; ``background`` RGB in
    [0, 1]. Meshes are drawn with back faces culled (tubes are closed to the eye outside).
    """

    meshes: tuple[MeshData, ...] = ()
    points: tuple[Points, ...] = ()
    marker: Marker | None = None
    point_size: float = 2.0
    background: tuple[float, float, float] = (1.0, 1.0, 1.0)
    lighting: bool = True


def _o3d_mesh(o3d: Any, m: MeshData) -> Any:
    mesh = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(np.array(m.vertices, dtype=np.float64)),
        o3d.utility.Vector3iVector(np.array(m.triangles, dtype=np.int32)),
    )
    mesh.vertex_normals = o3d.utility.Vector3dVector(m.normals)
    mesh.vertex_colors = o3d.utility.Vector3dVector(np.clip(m.colors, 0.0, 1.0))
    return mesh


class _Plan:
    """How to meet intrinsics ``K`` at ``width x height``: the centred window and the warp."""

    def __init__(self, K: NDArray[np.float64], width: int, height: int) -> None:
        fx, fy = float(K[0, 0]), float(K[1, 1])
        cx, cy = float(K[0, 2]) - 0.5, float(K[1, 2]) - 0.5  # integer pixel centres from here
        vfov = math.degrees(2.0 * math.atan2(0.5 * height, fy))
        self.width, self.height = width, height
        centred = abs(cx - (width / 2 - 0.5)) < 1e-9 and abs(cy - (height / 2 - 0.5)) < 1e-9
        if centred and abs(fx - fy) < 1e-9 * fy and MIN_VFOV_DEG <= vfov <= MAX_VFOV_DEG:
            self.window = (width, height)
            self.f = fy
            self.warp = None
            return
        # rendered with focal f_r (square pixels) in a window centred on (cxr, cyr); output
        # pixel (u, v) is rendered (cxr + (u - cx) f_r / fx, cyr + (v - cy) f_r / fy)
        half_h = max(cy + 0.5, height - 0.5 - cy)  # half-heights the render must cover
        half_w = max(cx + 0.5, width - 0.5 - cx)
        f_r = fy
        hr = 2 * math.ceil(half_h) + 2
        wr = 2 * math.ceil(half_w * f_r / fx) + 2
        vfov_r = math.degrees(2.0 * math.atan2(0.5 * hr, f_r))
        if not MIN_VFOV_DEG <= vfov_r <= MAX_VFOV_DEG:
            raise CamsmoothError(
                f"vertical field of view {vfov:.1f} degrees (fy={fy:g} px for {height} px) is "
                f"outside the {MIN_VFOV_DEG:g} to {MAX_VFOV_DEG:g} degrees open3d's renderer "
                "allows; choose another focal length or image height"
            )
        self.window = (wr, hr)
        self.f = f_r
        cxr, cyr = wr / 2 - 0.5, hr / 2 - 0.5
        # output = A @ [u_r, v_r, 1]
        sx, sy = fx / f_r, fy / f_r
        self.warp = np.array([[sx, 0.0, cx - sx * cxr], [0.0, sy, cy - sy * cyr]])

    def finish(self, img: NDArray[np.uint8]) -> NDArray[np.uint8]:
        if self.warp is None:
            return img
        cv2 = optional_import("cv2", "rendering previews", "preview")

        return cv2.warpAffine(
            img, self.warp, (self.width, self.height), flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_REPLICATE,
        )


class Renderer:
    """One hidden Open3D window that renders ``scene`` with intrinsics ``K`` at a fixed size.

    Use as a context manager (or call :meth:`close`). ``near``/``far`` are the clipping
    distances in scene units.
    """

    ever_opened = False  # EGL state survives destroy_window: forked children cannot render

    def __init__(
        self,
        scene: Scene,
        K: ArrayLike,
        width: int,
        height: int,
        *,
        near: float = 0.01,
        far: float = 1e4,
    ) -> None:
        self.o3d = import_open3d()
        self.plan = _Plan(np.asarray(K, dtype=np.float64), int(width), int(height))
        self.near, self.far = float(near), float(far)
        wr, hr = self.plan.window
        self.vis = self.o3d.visualization.Visualizer()
        Renderer.ever_opened = True
        # Mesa and GLFW print their complaints straight to the terminal: keep them for the
        # one-line error instead
        try:
            with captured_output() as log:
                ok = self.vis.create_window(width=wr, height=hr, visible=False)
        except RuntimeError as exc:  # pragma: no cover - depends on the machine
            raise RenderError(_help(str(exc).splitlines()[0])) from None
        if not ok:
            why = next((ln for ln in log if "EGL" in ln and "INFO" not in ln), "")
            why = re.sub(r"\x1b\[[0-9;]*m", "", why)[:160]
            raise RenderError(_help("no EGL/OpenGL context could be created"
                                    + (f": {why}" if why else "")))
        opt = self.vis.get_render_option()
        opt.background_color = np.asarray(scene.background, dtype=np.float64)
        opt.point_size = float(scene.point_size)
        opt.mesh_show_back_face = False  # culling: about 25 % faster
        opt.light_on = bool(scene.lighting)
        added = 0
        for m in scene.meshes:
            if not m.empty:
                self.vis.add_geometry(_o3d_mesh(self.o3d, m), reset_bounding_box=True)
                added += 1
        for p in scene.points:
            if len(p.xyz):
                pc = self.o3d.geometry.PointCloud(
                    self.o3d.utility.Vector3dVector(np.array(p.xyz, dtype=np.float64))
                )
                pc.colors = self.o3d.utility.Vector3dVector(np.clip(p.rgb, 0.0, 1.0))
                self.vis.add_geometry(pc, reset_bounding_box=True)
                added += 1
        if added == 0:
            raise CamsmoothError("nothing to render: the scene is empty")
        self._params = self.o3d.camera.PinholeCameraParameters()
        self._params.intrinsic = self.o3d.camera.PinholeCameraIntrinsic(
            wr, hr, self.plan.f, self.plan.f, wr / 2 - 0.5, hr / 2 - 0.5
        )

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        vis = getattr(self, "vis", None)
        if vis is not None:
            vis.destroy_window()
            self.vis = None

    def render(self, world_from_cam: ArrayLike) -> NDArray[np.uint8]:
        """The scene seen from the camera ``world_from_cam`` (4x4), as (H, W, 3) uint8 RGB."""
        m = np.asarray(world_from_cam, dtype=np.float64)
        ext = np.eye(4)
        R = m[:3, :3]
        ext[:3, :3] = R.T
        ext[:3, 3] = -R.T @ m[:3, 3]
        self._params.extrinsic = ext
        ctr = self.vis.get_view_control()
        if not ctr.convert_from_pinhole_camera_parameters(self._params, allow_arbitrary=False):
            raise CamsmoothError("open3d refused the camera parameters")  # pragma: no cover
        ctr.set_constant_z_near(self.near)
        ctr.set_constant_z_far(self.far)
        # capture(do_render=True) draws once; poll_events + update_renderer before it would
        # draw the same frame a second time
        buf = np.asarray(self.vis.capture_screen_float_buffer(do_render=True))
        img = (np.clip(buf, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        return self.plan.finish(img)

