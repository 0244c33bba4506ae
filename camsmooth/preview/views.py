"""Where the preview camera stands: orbit, top, follow and fixed views (NumPy only).

Every function returns world_from_cam matrices ``(N, 4, 4)`` with OpenCV camera axes
(x right, y down, z forward), the convention of the whole package. "Up" is a world
direction chosen by the caller or guessed by :func:`guess_up` from the cameras themselves.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.geometry import rotations as rt
from camsmooth.geometry.aim import look_at, unit
from camsmooth.trajectory import Camera

__all__ = [
    "VIEWS",
    "view_matrices",
    "guess_up",
    "scene_bounds",
    "orbit_poses",
    "top_pose",
    "side_view",
    "fit_distance",
    "fit_camera",
    "interpolate_poses",
]

Array = NDArray[np.float64]
VIEWS = ("orbit", "top", "follow", "fixed")


def view_matrices(eye: ArrayLike, target: ArrayLike, up: ArrayLike) -> Array:
    """world_from_cam ``(..., 4, 4)`` of cameras at ``eye`` looking at ``target``.

    The orientation is :func:`camsmooth.geometry.aim.look_at`'s (camera +z at the target,
    camera -y, image up, leaning towards ``up``); it raises :class:`CamsmoothError` when eye
    and target coincide or the view is parallel to ``up``.
    """
    eye, target = np.broadcast_arrays(np.asarray(eye, dtype=np.float64),
                                      np.asarray(target, dtype=np.float64))
    m = np.zeros(eye.shape[:-1] + (4, 4))
    m[..., :3, :3] = rt.matrix_from_quat(look_at(eye, target, up=up))
    m[..., :3, 3] = eye
    m[..., 3, 3] = 1.0
    return m


def guess_up(world_from_cam: ArrayLike) -> Array:
    """The world "up" of a capture: the mean of the cameras' -y axes, or +z if they disagree.

    Hand-held and robot cameras are mostly upright, so their image-up directions agree; when
    the mean is short (cameras rolled every which way) the world +z axis is used.
    """
    m = np.asarray(world_from_cam, dtype=np.float64).reshape(-1, 4, 4)
    if len(m) == 0:
        return np.array([0.0, 0.0, 1.0])
    mean = -m[:, :3, 1].mean(axis=0)
    n = np.linalg.norm(mean)
    if n < 0.3:
        return np.array([0.0, 0.0, 1.0])
    return mean / n


def scene_bounds(*point_sets: ArrayLike, robust: ArrayLike | None = None) -> tuple[Array, float]:
    """Centre and radius of a sphere around all ``point_sets`` (kept whole) and the central
    96 % of ``robust`` (a point cloud, whose stray points should not set the framing)."""
    pts = [np.asarray(p, dtype=np.float64).reshape(-1, 3) for p in point_sets]
    pts = [p for p in pts if len(p)]
    if robust is not None and len(robust):
        r = np.asarray(robust, dtype=np.float64).reshape(-1, 3)
        lo, hi = np.percentile(r, [2, 98], axis=0)
        pts.append(np.array([lo, hi]))
    if not pts:
        raise CamsmoothError("nothing to frame: no positions and no points")
    allp = np.concatenate(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    return centre, max(radius, 1e-3)


def _horizontal_basis(up: Array) -> tuple[Array, Array]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = helper - up * (helper @ up)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    return e1, e2


def _distance(radius: float, camera: Camera, margin: float) -> float:
    half = np.radians(min(camera.vertical_fov_deg, camera.horizontal_fov_deg)) / 2.0
    return margin * radius / np.sin(half)


def fit_distance(
    points: ArrayLike, centre: ArrayLike, rotation: ArrayLike, camera: Camera, margin: float = 1.15
) -> Array:
    """How far from ``centre``, along each camera's -z, cameras of orientation ``rotation``
    ``(..., 3, 3)`` (world_from_cam, OpenCV axes) must stand to see every one of ``points``
    (N, 3) inside ``camera``'s view, ``margin`` to spare (1.15: the farthest point 1/1.15 of
    the way from the centre to the edge). Perspective is exact: a point nearer the camera
    needs more room. Scene units; returns one distance per rotation."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3) - np.asarray(centre, dtype=np.float64)
    R = np.asarray(rotation, dtype=np.float64)
    local = np.einsum("nk,...kj->...nj", p, R)  # x right, y down, z forward of each camera
    tan_h = camera.width / (2.0 * camera.fx) / margin
    tan_v = camera.height / (2.0 * camera.fy) / margin
    need = np.maximum(np.abs(local[..., 0]) / tan_h, np.abs(local[..., 1]) / tan_v) - local[..., 2]
    floor = 1e-3 * max(float(np.ptp(p, axis=0).max(initial=0.0)) if len(p) else 0.0, 1e-3)
    return np.maximum(need.max(axis=-1, initial=0.0), floor)


MAX_FRAMED = 4000  # points kept for framing; beyond, evenly thinned (their extremes kept)


def _framed(points: ArrayLike) -> Array:
    """At most :data:`MAX_FRAMED` of ``points``, always including each axis' extremes."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(p) <= MAX_FRAMED:
        return p
    keep = np.unique(np.concatenate([np.linspace(0, len(p) - 1, MAX_FRAMED).astype(int),
                                     p.argmin(axis=0), p.argmax(axis=0)]))
    return p[keep]


def orbit_poses(
    centre: ArrayLike,
    radius: float,
    up: ArrayLike,
    camera: Camera,
    n: int,
    *,
    elevation_deg: float = 30.0,
    turns: float = 1.0,
    start_deg: float = 0.0,
    margin: float = 1.1,
    points: ArrayLike | None = None,
) -> Array:
    """``n`` cameras circling ``centre`` at ``elevation_deg`` above the horizon, looking at it;
    ``turns`` full circles in all. Without ``points``, far enough that a sphere of ``radius``
    fits the view (``margin`` to spare); with them (the positions to frame), each camera as
    close as fits them all (:func:`fit_distance`, 15 % to spare): a sphere around a flat path
    leaves it a third of the picture, the points themselves fill it."""
    up = unit(up)
    c = np.asarray(centre, dtype=np.float64)
    e1, e2 = _horizontal_basis(up)
    az = np.radians(start_deg) + 2.0 * np.pi * turns * np.arange(n) / max(n, 1)
    el = np.radians(elevation_deg)
    dirs = (np.cos(el) * (np.cos(az)[:, None] * e1 + np.sin(az)[:, None] * e2) + np.sin(el) * up)
    if points is None:
        return view_matrices(c + _distance(radius, camera, margin) * dirs, c, up)
    return _fitted_views(_framed(points), c, dirs, up, camera)


def _fitted_views(points: Array, centre: Array, dirs: Array, up: Array, camera: Camera,
                  rounds: int = 2) -> Array:
    """Cameras looking along ``-dirs`` (n, 3) that fit ``points``: each round centres the
    points' projected box in the picture (the target moves across the view, the direction
    stays) and moves the camera as close as fits them (:func:`fit_distance`). Centred on the
    box, its longer side fills 1/1.15 of the picture; around the 3D centre alone a path seen
    at an angle filled 40-60 %."""
    target = np.repeat(centre[None], len(dirs), axis=0)
    R = view_matrices(target + dirs, target, up)[:, :3, :3]  # the direction never changes
    for _ in range(rounds + 1):
        dist = np.stack([fit_distance(points, target[i], R[i][None], camera)[0]
                         for i in range(len(dirs))])
        eye = target + dist[:, None] * dirs
        local = np.einsum("nk,ikj->inj", points, R) - np.einsum("ik,ikj->ij", eye, R)[:, None, :]
        z = np.maximum(local[..., 2], 1e-9 * dist[:, None])
        u, v = local[..., 0] / z, local[..., 1] / z  # tangents of the view angles
        mid_u = 0.5 * (u.max(axis=1) + u.min(axis=1))
        mid_v = 0.5 * (v.max(axis=1) + v.min(axis=1))
        if _ == rounds or (np.abs(mid_u).max() < 1e-4 and np.abs(mid_v).max() < 1e-4):
            break
        target = target + dist[:, None] * (mid_u[:, None] * R[:, :, 0] + mid_v[:, None] * R[:, :, 1])
    m = np.zeros((len(dirs), 4, 4))
    m[:, :3, :3], m[:, :3, 3], m[:, 3, 3] = R, eye, 1.0
    return m


def top_pose(
    centre: ArrayLike, radius: float, up: ArrayLike, camera: Camera, *, margin: float = 1.1,
    points: ArrayLike | None = None,
) -> Array:
    """One camera straight above ``centre`` looking down (image up = a horizontal axis), as
    far as fits a sphere of ``radius`` or, given, every one of ``points`` (see
    :func:`orbit_poses`)."""
    up = unit(up)
    c = np.asarray(centre, dtype=np.float64)
    e1, _ = _horizontal_basis(up)
    # a fake up (the horizontal e1) so that the view is not parallel to it
    if points is None:
        return view_matrices(c + _distance(radius, camera, margin) * up, c, e1)
    return _fitted_views(_framed(points), c, up[None], e1, camera)[0]


def side_view(
    positions: ArrayLike,
    forward: ArrayLike,
    up: ArrayLike,
    camera: Camera,
    *,
    elevation_deg: float = 35.0,
    margin: float = 1.15,
) -> tuple[Array, Array]:
    """``(eye, target)`` of a camera that sees ``positions`` (N, 3) side on: from across the
    stretch's main horizontal direction, on the side the cameras look away from (``forward``,
    their mean viewing direction, so that they are seen from behind), ``elevation_deg`` above
    the horizon, as close as fits every position inside ``camera``'s view with ``margin``
    (1.15: 15 % to spare on each side). Scene units; ``up`` the world up."""
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    if len(p) == 0:
        raise CamsmoothError("nothing to frame: no positions")
    up = unit(up)
    centre = 0.5 * (p.min(axis=0) + p.max(axis=0))
    flat = (p - centre) - np.outer((p - centre) @ up, up)
    e1, e2 = _horizontal_basis(up)
    if len(p) > 1 and np.abs(flat).max() > 0:
        _, _, vt = np.linalg.svd(flat, full_matrices=False)
        along = vt[0] - up * (vt[0] @ up)
        along = along / np.linalg.norm(along) if np.linalg.norm(along) > 1e-12 else e1
    else:
        along = e1
    side = np.cross(up, along)
    if np.dot(np.asarray(forward, dtype=np.float64), side) > 0:
        side = -side  # stand behind the cameras
    el = np.radians(elevation_deg)
    view_dir = -(np.cos(el) * side + np.sin(el) * up)  # from the eye to the centre
    cam = rt.matrix_from_quat(look_at(centre - view_dir, centre, up=up))
    dist = float(fit_distance(p, centre, cam[None], camera, margin)[0])
    return centre - dist * view_dir, centre


def fit_camera(camera: Camera | None, width: int | None, height: int | None,
               default_vfov_deg: float = 50.0) -> Camera:
    """The intrinsics to render with at ``width x height``.

    Without ``camera``: a centred pinhole with ``default_vfov_deg``. With one: its own size
    when no size is asked; otherwise scaled uniformly by the height ratio and re-centred
    horizontally, so that the vertical field of view is kept and pixels stay square.
    Principal points follow COLMAP (and :class:`Camera`): pixel ``(i, j)`` spans
    ``[i, i + 1) x [j, j + 1)``, so a centred camera has ``cx = width / 2``.
    """
    if camera is None:
        w, h = width or 1280, height or 720
        return Camera.from_fov(w, h, default_vfov_deg)
    if width is None and height is None:
        return camera
    h = height or int(round(camera.height * (width / camera.width)))
    w = width or int(round(camera.width * (h / camera.height)))
    s = h / camera.height
    return Camera(
        w, h, camera.fx * s, camera.fy * s,
        camera.cx * s + (w - camera.width * s) / 2.0,
        camera.cy * s,
    )


def interpolate_poses(
    times: ArrayLike, quaternions: ArrayLike, positions: ArrayLike, at: ArrayLike
) -> Array:
    """world_from_cam ``(M, 4, 4)`` at times ``at``: slerp and lerp between neighbouring poses.

    For placing preview cameras and markers on an already dense path (not a fit): times
    outside the range are clamped to the ends.
    """
    from camsmooth.geometry import quaternion as qt

    t = np.asarray(times, dtype=np.float64)
    q = np.asarray(quaternions, dtype=np.float64)
    p = np.asarray(positions, dtype=np.float64)
    s = np.clip(np.asarray(at, dtype=np.float64), t[0], t[-1])
    if len(t) == 1:
        i = np.zeros(len(s), dtype=int)
        u = np.zeros(len(s))
        j = i
    else:
        i = np.clip(np.searchsorted(t, s, side="right") - 1, 0, len(t) - 2)
        j = i + 1
        u = (s - t[i]) / (t[j] - t[i])
    qa, qb = q[i], q[j]
    qb = np.where((np.sum(qa * qb, axis=1) < 0)[:, None], -qb, qb)
    qi = qt.normalize(qt.slerp(qa, qb, u))
    m = np.zeros((len(s), 4, 4))
    m[:, :3, :3] = rt.matrix_from_quat(qi)
    m[:, :3, 3] = (1.0 - u)[:, None] * p[i] + u[:, None] * p[j]
    m[:, 3, 3] = 1.0
    return m
