"""Synthetic ground truth: smooth, physically plausible camera motions with scene geometry.

Every scene is a function of time in seconds (no per-frame state), so any rate and length can
be sampled and the same ``seed`` gives the same scene. The registry :data:`SCENES` maps a name
to a :data:`SceneFunction`; other modules add scenes with :func:`register_scene`.

Conventions (docs/conventions.md): world z is up (gravity along -z), metres; poses are world_from_cam
with OpenCV camera axes (x right, y down, z forward); quaternions wxyz; time in seconds.

Scenes
------
``orbit``       circling and looking at a centre object, radius and height changing.
``flythrough``  moving forward along a closed curved route, looking ahead along it.
``handheld``    walking down a street with gait bob, sway and small hand shakes.
``turntable``   a fixed-height circle at constant angular speed around an object.
``gimbal``      a gimbal camera whose pitch sweeps through +-90 degrees (looking straight up
                and down): the body yaw-pitch-roll angles (:func:`body_euler`) pass through
                the Euler singularity, where Euler-angle interpolation breaks.

Geometry is a coloured point cloud (ground, walls, objects) around the motion; it is what the
COLMAP output observes (:func:`observations`) and what previews draw.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt
from camsmooth.geometry.lift import lift
from camsmooth.io.points import PointCloud
from camsmooth.trajectory import Camera, Trajectory

__all__ = [
    "SCENES",
    "Motion",
    "Scene",
    "SceneFunction",
    "register_scene",
    "make_scene",
    "scene_times",
    "look_at",
    "CAMERA_MOUNT",
    "body_euler",
    "camera_from_body_euler",
    "observations",
    "DEFAULT_CAMERA",
]

Array = NDArray[np.float64]

#: 1280x720 pixels, 60 degrees vertical field of view, centred principal point.
DEFAULT_CAMERA = Camera.from_fov(1280, 720, 60.0)

#: world_from_cam of a camera mounted on a body (vehicle) frame with x forward, y left, z up:
#: camera z (forward) = body x, camera x (right) = body -y, camera y (down) = body -z.
CAMERA_MOUNT = rt.quat_from_matrix(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))


class Motion(NamedTuple):
    """What a scene function returns: poses at the asked times plus geometry.

    ``quaternions (N, 4)`` world_from_cam, ``positions (N, 3)`` metres; ``points (M, 3)``
    and ``colors (M, 3)`` in ``[0, 1]``; ``targets (N, 3)`` the world point each camera looks
    at (used as the pivot of planar-pose flips), or ``None``; ``info`` free facts for
    ``scene.json``.
    """

    quaternions: Array
    positions: Array
    points: Array
    colors: Array
    targets: Array | None
    info: dict[str, Any]


#: ``f(times (N,) seconds, rng, n_points) -> Motion``; must be smooth in time and use only
#: ``rng`` for randomness, drawing the same numbers whatever ``times`` is.
SceneFunction = Callable[[Array, np.random.Generator, int], Motion]

SCENES: dict[str, SceneFunction] = {}

def register_scene(name: str) -> Callable[[SceneFunction], SceneFunction]:
    """Decorator that adds a scene function to :data:`SCENES` under ``name``."""

    def deco(fn: SceneFunction) -> SceneFunction:
        SCENES[name] = fn
        return fn

    return deco


@dataclass(frozen=True, eq=False)
class Scene:
    """A ground-truth trajectory (with cameras) and the geometry it looks at."""

    name: str
    trajectory: Trajectory
    points: Array
    colors: Array
    targets: Array | None
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def cloud(self) -> PointCloud:
        """The geometry as a :class:`~camsmooth.io.points.PointCloud` (colours 0-255)."""
        return PointCloud(self.points, np.rint(np.clip(self.colors, 0, 1) * 255))


def scene_times(fps: float, frames: int | None = None, duration: float | None = None) -> Array:
    """Frame times ``i / fps`` in seconds: ``frames`` of them, or enough to span ``duration``.

    With neither given, 10 seconds. Giving both is an error.
    """
    if not (np.isfinite(fps) and fps > 0):
        raise CamsmoothError(f"fps must be a positive number, got {fps}")
    if frames is not None and duration is not None:
        raise CamsmoothError("give the length as frames or as duration, not both")
    if frames is None:
        duration = 10.0 if duration is None else float(duration)
        if not (np.isfinite(duration) and duration > 0):
            raise CamsmoothError(f"duration must be a positive number of seconds, got {duration}")
        frames = int(round(duration * fps)) + 1
    if frames < 2:
        raise CamsmoothError(f"a scene needs at least 2 frames, got {frames}")
    return np.arange(frames, dtype=np.float64) / fps


def make_scene(
    name: str,
    *,
    fps: float = 30.0,
    frames: int | None = None,
    duration: float | None = None,
    seed: int = 0,
    camera: Camera | None = None,
    n_points: int = 20000,
) -> Scene:
    """Build the scene ``name`` at ``fps`` frames per second; deterministic in ``seed``.

    The trajectory's times start at 0 s; every pose carries ``camera`` (default
    :data:`DEFAULT_CAMERA`). Quaternions are lifted onto one hemisphere.
    """
    if name not in SCENES:
        raise CamsmoothError(f"unknown scene {name!r}; available: {', '.join(sorted(SCENES))}")
    if n_points < 1:
        raise CamsmoothError(f"n_points must be positive, got {n_points}")
    times = scene_times(fps, frames, duration)
    camera = camera or DEFAULT_CAMERA
    rng = np.random.default_rng(seed)
    m = SCENES[name](times, rng, int(n_points))
    q, _ = lift(qt.normalize(m.quaternions))
    params = {
        "scene": name,
        "fps": float(fps),
        "frames": len(times),
        "duration_s": float(times[-1]),
        "seed": int(seed),
        "n_points": len(m.points),
        "camera": camera.to_dict(),
        **m.info,
    }
    traj = Trajectory(
        times,
        q,
        m.positions,
        names=[f"frame_{i:06d}.png" for i in range(len(times))],
        cameras=camera,
        metadata={"source": f"synth:{name}", "seed": int(seed)},
    )
    return Scene(name, traj, m.points, m.colors, m.targets, params)


# -- orientation helpers -------------------------------------------------------------------


def _unit(v: Array) -> Array:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


_UP = np.array([0.0, 0.0, 1.0])


def look_at(positions: Array, targets: Array, roll: Array | float = 0.0,
            up: Array = _UP) -> Array:
    """world_from_cam quaternions of cameras at ``positions`` looking at ``targets``.

    The camera's z axis points at the target, x to the right with no roll (horizontal),
    y down; then ``roll`` (radians, about the viewing direction, clockwise as seen by the
    camera) is applied. Undefined when looking straight along ``up``. Lifted to one hemisphere.
    """
    f = _unit(np.asarray(targets, float) - np.asarray(positions, float))
    right = np.cross(f, up)
    n = np.linalg.norm(right, axis=-1, keepdims=True)
    if np.any(n < 1e-9):
        raise CamsmoothError("look_at: viewing direction parallel to the up vector")
    right = right / n
    down = np.cross(f, right)
    R = np.stack([right, down, f], axis=-1)
    q = rt.quat_from_matrix(R)
    roll = np.broadcast_to(np.asarray(roll, float), q.shape[:-1])
    q = qt.multiply(q, rt.quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), roll))
    return lift(q)[0]


def camera_from_body_euler(yaw: Array, pitch: Array, roll: Array) -> Array:
    """world_from_cam of a camera on a body with intrinsic ZYX angles (radians).

    The body (x forward, y left, z up) has ``R = Rz(yaw) Ry(pitch) Rx(roll)``; positive pitch
    turns the nose down. The camera sits on it through :data:`CAMERA_MOUNT`.
    """
    body = rt.quat_from_euler("ZYX", np.stack([yaw, pitch, roll], axis=-1))
    return qt.multiply(body, CAMERA_MOUNT)


def body_euler(quaternions: Array) -> Array:
    """The body's ``(yaw, pitch, roll)`` (intrinsic ZYX, radians) of world_from_cam poses.

    The inverse of :func:`camera_from_body_euler` (up to the usual Euler ambiguity: pitch is
    reported in ``[-pi/2, pi/2]``, so a pitch beyond 90 degrees comes back as
    ``(yaw + pi, pi - pitch, roll + pi)``: the jump Euler interpolation trips over).
    """
    body = qt.multiply(quaternions, qt.conjugate(CAMERA_MOUNT))
    return rt.euler_from_quat("ZYX", body)


def _smooth_wobble(t: Array, rng: np.random.Generator, freqs: Array, amps: Array) -> Array:
    """``sum_k a_k sin(2 pi f_k t + phi_k)`` for 3 independent axes: ``(N, 3)``."""
    phases = rng.uniform(0, 2 * np.pi, size=(3, len(freqs)))
    arg = 2 * np.pi * freqs[None, None, :] * t[:, None, None] + phases[None]
    return (amps[None, None, :] * np.sin(arg)).sum(axis=-1)


# -- geometry helpers (vectorised point samplers) ------------------------------------------


def _plane(rng: np.random.Generator, n: int, origin: Array, u: Array, v: Array,
           colors: tuple[Array, Array], checker: float = 1.0) -> tuple[Array, Array]:
    """``n`` points uniform on the parallelogram ``origin + a u + b v`` (a, b in [0, 1]),
    coloured as a checkerboard of cell ``checker`` metres."""
    ab = rng.random((n, 2))
    p = origin + ab[:, :1] * u + ab[:, 1:] * v
    cells = np.floor(ab[:, 0] * np.linalg.norm(u) / checker) + np.floor(
        ab[:, 1] * np.linalg.norm(v) / checker
    )
    c = np.where((cells % 2 == 0)[:, None], colors[0], colors[1])
    c = np.clip(c + rng.normal(0, 0.03, c.shape), 0, 1)
    return p, c


def _box(rng: np.random.Generator, n: int, centre: Array, size: Array, color: Array,
         ) -> tuple[Array, Array]:
    """``n`` points on the surface of an axis-aligned box, faces shaded by orientation."""
    size = np.asarray(size, float)
    areas = np.array([size[1] * size[2], size[0] * size[2], size[0] * size[1]] * 2)
    face = rng.choice(6, size=n, p=areas / areas.sum())
    p = rng.uniform(-0.5, 0.5, (n, 3))
    axis = face % 3
    p[np.arange(n), axis] = np.where(face < 3, 0.5, -0.5)
    shade = np.array([0.85, 0.7, 1.0, 0.6, 0.75, 0.5])[face]
    c = np.clip(color[None] * shade[:, None] + rng.normal(0, 0.02, (n, 3)), 0, 1)
    return centre + p * size, c


def _sphere(rng: np.random.Generator, n: int, centre: Array, r: float, color: Array,
            ) -> tuple[Array, Array]:
    d = _unit(rng.normal(size=(n, 3)))
    band = 0.5 + 0.5 * np.sign(np.sin(6 * np.arctan2(d[:, 1], d[:, 0])))
    c = np.clip(color[None] * (0.6 + 0.4 * band[:, None]) + rng.normal(0, 0.02, (n, 3)), 0, 1)
    return centre + r * d, c


def _hue(h: Array) -> Array:
    """Saturated RGB colours for hues ``h`` in [0, 1)."""
    h = np.asarray(h, float)[..., None]
    k = (np.array([0.0, 2.0 / 3.0, 1.0 / 3.0]) + h) % 1.0
    return np.clip(np.abs(k * 6.0 - 3.0) - 1.0, 0, 1) * 0.8 + 0.1


class _Cloud:
    """Accumulates point samplers, splitting a total budget by weight."""

    def __init__(self, rng: np.random.Generator, n_total: int) -> None:
        self.rng, self.n_total = rng, n_total
        self.parts: list[tuple[float, Callable[[int], tuple[Array, Array]]]] = []

    def add(self, weight: float, sampler: Callable[[int], tuple[Array, Array]]) -> None:
        self.parts.append((weight, sampler))

    def build(self) -> tuple[Array, Array]:
        w = np.array([p[0] for p in self.parts], float)
        counts = np.floor(w / w.sum() * self.n_total).astype(int)
        counts[np.argmax(w)] += self.n_total - counts.sum()
        parts = [s(max(int(c), 0)) for (_, s), c in zip(self.parts, counts, strict=True)]
        return np.concatenate([p for p, _ in parts]), np.concatenate([c for _, c in parts])


_GROUND = (np.array([0.55, 0.55, 0.5]), np.array([0.35, 0.4, 0.35]))
_WALL = (np.array([0.75, 0.7, 0.6]), np.array([0.6, 0.55, 0.5]))


def _ground(cloud: _Cloud, weight: float, lo: Array, hi: Array, z: float = 0.0) -> None:
    o = np.array([lo[0], lo[1], z])
    u = np.array([hi[0] - lo[0], 0, 0])
    v = np.array([0, hi[1] - lo[1], 0])
    cloud.add(weight, lambda n: _plane(cloud.rng, n, o, u, v, _GROUND, 1.0))


def _objects(cloud: _Cloud, weight: float, centres: Array, sizes: Array) -> None:
    hues = cloud.rng.random(len(centres))
    kinds = cloud.rng.random(len(centres)) < 0.6
    for c, s, h, box in zip(centres, sizes, hues, kinds, strict=True):
        col = _hue(h)
        if box:
            cloud.add(weight * float(np.prod(s)) ** (2 / 3),
                      lambda n, c=c, s=s, col=col: _box(cloud.rng, n, c, s, col))
        else:
            r = float(s.mean() / 2)
            centre = c + np.array([0.0, 0.0, r - s[2] / 2])  # resting on the box's base
            cloud.add(weight * r * r * 3,
                      lambda n, c=centre, r=r, col=col: _sphere(cloud.rng, n, c, r, col))


# -- the scenes -----------------------------------------------------------------------------


@register_scene("orbit")
def orbit(t: Array, rng: np.random.Generator, n_points: int) -> Motion:
    """Circle a centre object once per 12 s, radius 4 +- 0.5 m, height 1.6 +- 0.8 m."""
    phase, hphase = rng.uniform(0, 2 * np.pi, 2)
    ang = phase + 2 * np.pi * t / 12.0
    r = 4.0 + 0.5 * np.sin(2 * np.pi * t / 17.0)
    h = 1.6 + 0.8 * np.sin(2 * np.pi * t / 7.0 + hphase)
    pos = np.stack([r * np.cos(ang), r * np.sin(ang), h], axis=-1)
    centre = np.array([0.0, 0.0, 0.7])
    tgt = centre + 0.15 * np.stack([np.sin(t / 3.0), np.cos(t / 4.0), 0 * t], axis=-1)
    cloud = _Cloud(rng, n_points)
    _ground(cloud, 4.0, np.array([-8.0, -8.0]), np.array([8.0, 8.0]))
    ring = 2 * np.pi * np.arange(8) / 8
    pillars = np.stack([7 * np.cos(ring), 7 * np.sin(ring), np.full(8, 1.0)], axis=-1)
    _objects(cloud, 0.6, pillars, np.tile([0.5, 0.5, 2.0], (8, 1)))
    _objects(cloud, 1.0, np.array([[0, 0, 0.5], [0.7, 0.3, 0.3], [-0.5, -0.6, 0.4]]),
             np.array([[0.8, 0.8, 1.0], [0.6, 0.6, 0.6], [0.8, 0.8, 0.8]]))
    pts, cols = cloud.build()
    return Motion(look_at(pos, tgt), pos, pts, cols, tgt,
                  {"description": "orbit: 12 s per turn around (0, 0, 0.7), r 3.5-4.5 m, "
                   "height 0.8-2.4 m"})


def _route(t: Array) -> Array:
    """A closed figure-of-eight route, 40 s per lap, about 2.5 m/s, 1.5-2.5 m high."""
    w = 2 * np.pi * t / 40.0
    return np.stack([15 * np.sin(w), 8 * np.sin(2 * w), 2.0 + 0.5 * np.sin(3 * w)], axis=-1)


@register_scene("flythrough")
def flythrough(t: Array, rng: np.random.Generator, n_points: int) -> Motion:
    """Fly a figure-of-eight route between buildings, looking 1.5 s ahead along it."""
    pos = _route(t)
    tgt = _route(t + 1.5) - np.array([0.0, 0.0, 0.3])
    cloud = _Cloud(rng, n_points)
    _ground(cloud, 5.0, np.array([-22.0, -14.0]), np.array([22.0, 14.0]))
    # Buildings off the route: candidates on a grid, kept where far from the route.
    gx, gy = np.meshgrid(np.arange(-20, 21, 5.0), np.arange(-12, 13, 6.0))
    cand = np.stack([gx.ravel(), gy.ravel()], axis=-1) + rng.uniform(-1, 1, (gx.size, 2))
    route = _route(np.linspace(0, 40, 400))[:, :2]
    dist = np.linalg.norm(cand[:, None] - route[None], axis=-1).min(axis=1)
    cand = cand[dist > 3.0]
    heights = rng.uniform(2.0, 6.0, len(cand))
    centres = np.column_stack([cand, heights / 2])
    sizes = np.column_stack([rng.uniform(1.5, 3.0, (len(cand), 2)), heights])
    _objects(cloud, 0.5, centres, sizes)
    pts, cols = cloud.build()
    return Motion(look_at(pos, tgt), pos, pts, cols, tgt,
                  {"description": "flythrough: figure-of-eight route 30 x 16 m, 40 s per lap, "
                   "looking 1.5 s ahead"})


@register_scene("handheld")
def handheld(t: Array, rng: np.random.Generator, n_points: int) -> Motion:
    """Walk down a street at 1.2 m/s: 1.8 Hz steps bob 2.5 cm, sway 3 cm, small shakes."""
    f_step = 1.8
    x = 1.2 * t
    y = 1.5 * np.sin(2 * np.pi * t / 15.0)
    dx = np.full_like(t, 1.2)
    dy = 1.5 * 2 * np.pi / 15.0 * np.cos(2 * np.pi * t / 15.0)
    heading = _unit(np.stack([dx, dy, 0 * t], axis=-1))
    side = np.stack([-heading[:, 1], heading[:, 0], 0 * t], axis=-1)
    bob = 0.025 * np.sin(2 * np.pi * f_step * t)
    sway = 0.03 * np.sin(np.pi * f_step * t)
    pos = np.stack([x, y, 1.6 + bob], axis=-1) + sway[:, None] * side
    tgt = np.stack([x, y, 1.3 + 0 * t], axis=-1) + 6.0 * heading
    shake = _smooth_wobble(t, rng, np.array([f_step / 2, f_step, 4.3, 7.1]),
                           np.radians([0.8, 0.5, 0.25, 0.12]))
    q = qt.multiply(look_at(pos, tgt), rt.quat_from_rotvec(shake))
    length = 1.2 * max(float(t[-1]), 1.0)
    cloud = _Cloud(rng, n_points)
    lo, hi = np.array([-5.0, -6.0]), np.array([length + 8.0, 6.0])
    _ground(cloud, 3.0, lo, hi)
    for yw in (-5.0, 5.0):  # house fronts along both sides
        o = np.array([lo[0], yw, 0.0])
        u = np.array([hi[0] - lo[0], 0, 0])
        v = np.array([0, 0, 4.0])
        cloud.add(2.0, lambda n, o=o, u=u, v=v: _plane(cloud.rng, n, o, u, v, _WALL, 1.5))
    k = max(int(length / 3), 3)
    cx = rng.uniform(lo[0] + 2, hi[0] - 2, k)
    cy = rng.choice([-3.5, 3.5], k) + rng.uniform(-0.5, 0.5, k)
    sizes = rng.uniform(0.4, 1.2, (k, 3))
    _objects(cloud, 0.5, np.column_stack([cx, cy, sizes[:, 2] / 2]), sizes)
    pts, cols = cloud.build()
    return Motion(lift(q)[0], pos, pts, cols, tgt,
                  {"description": "handheld: walking 1.2 m/s along a street, 1.8 Hz steps, "
                   "shakes 0.1-0.8 deg at 0.9-7.1 Hz"})


@register_scene("turntable")
def turntable(t: Array, rng: np.random.Generator, n_points: int) -> Motion:
    """Constant-speed circle (10 s per turn, radius 3 m, 1.2 m high) around an object."""
    phase = rng.uniform(0, 2 * np.pi)
    ang = phase + 2 * np.pi * t / 10.0
    pos = np.stack([3 * np.cos(ang), 3 * np.sin(ang), np.full_like(t, 1.2)], axis=-1)
    centre = np.array([0.0, 0.0, 0.6])
    tgt = np.broadcast_to(centre, pos.shape).copy()
    cloud = _Cloud(rng, n_points)
    _ground(cloud, 3.0, np.array([-6.0, -6.0]), np.array([6.0, 6.0]))
    cloud.add(1.0, lambda n: _sphere(cloud.rng, n, centre + [0, 0, 0.1], 0.35,
                                     _hue(rng.random())))
    _objects(cloud, 1.0, np.array([[0.0, 0.0, 0.2]]), np.array([[1.0, 1.0, 0.4]]))
    for a in np.arange(4) * np.pi / 2:  # four walls
        d = np.array([np.cos(a), np.sin(a), 0.0])
        s = np.array([-d[1], d[0], 0.0])
        o = 6 * d - 6 * s
        cloud.add(1.5, lambda n, o=o, s=s: _plane(cloud.rng, n, o, 12 * s, np.array([0, 0, 3.0]),
                                                  _WALL, 1.0))
    pts, cols = cloud.build()
    return Motion(look_at(pos, tgt), pos, pts, cols, tgt,
                  {"description": "turntable: 10 s per turn at radius 3 m, 1.2 m high, "
                   "looking at (0, 0, 0.6)"})


@register_scene("gimbal")
def gimbal(t: Array, rng: np.random.Generator, n_points: int) -> Motion:
    """A dolly camera in a room whose pitch sweeps +-109 degrees (through +-90) every 8 s.

    Body angles (intrinsic ZYX, :func:`camera_from_body_euler`): yaw 0.6 sin(2 pi t / 10),
    pitch 1.9 sin(2 pi t / 8), roll 0.2 sin(2 pi t / 6) radians.
    """
    phase = rng.uniform(-0.3, 0.3)
    yaw = 0.6 * np.sin(2 * np.pi * t / 10.0) + phase
    pitch = 1.9 * np.sin(2 * np.pi * t / 8.0)
    roll = 0.2 * np.sin(2 * np.pi * t / 6.0)
    q = camera_from_body_euler(yaw, pitch, roll)
    pos = np.stack([-2.0 + 4.0 * np.sin(2 * np.pi * t / 40.0), 0.3 * np.sin(t / 2.0),
                    np.full_like(t, 1.5)], axis=-1)
    tgt = pos + 3.0 * qt.rotate(q, np.array([0.0, 0.0, 1.0]))
    cloud = _Cloud(rng, n_points)
    lo, hi, top = np.array([-7.0, -5.0]), np.array([7.0, 5.0]), 4.0
    _ground(cloud, 3.0, lo, hi)
    _ground(cloud, 3.0, lo, hi, z=top)  # ceiling
    corners = [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]
    for (x0, y0), (x1, y1) in zip(corners, corners[1:] + corners[:1], strict=True):
        o = np.array([x0, y0, 0.0])
        u = np.array([x1 - x0, y1 - y0, 0.0])
        cloud.add(2.0, lambda n, o=o, u=u: _plane(cloud.rng, n, o, u, np.array([0, 0, top]),
                                                  _WALL, 1.0))
    k = 8
    centres = np.column_stack([rng.uniform(-5, 5, k), rng.uniform(-3.5, 3.5, k), np.zeros(k)])
    sizes = rng.uniform(0.5, 1.2, (k, 3))
    centres[:, 2] = sizes[:, 2] / 2
    _objects(cloud, 0.5, centres, sizes)
    pts, cols = cloud.build()
    return Motion(q, pos, pts, cols, tgt,
                  {"description": "gimbal: pitch 1.9 sin(2 pi t/8) rad (through +-90 deg), "
                   "yaw 0.6 sin(2 pi t/10), roll 0.2 sin(2 pi t/6), in a 14 x 10 x 4 m room"})


# -- what each camera sees ------------------------------------------------------------------


def observations(
    traj: Trajectory,
    points: Array,
    *,
    camera: Camera | None = None,
    max_per_image: int = 800,
    max_depth: float = 30.0,
    occlusion_cell_px: int = 24,
    seed: int = 0,
    chunk: int = 64,
    progress: bool = False,
) -> list[tuple[NDArray[np.intp], Array]]:
    """Pixel observations of ``points`` by every pose of ``traj``: ``[(indices, xy), ...]``.

    A point is seen when it is in front of the camera (depth 0.05 m to ``max_depth``), projects
    inside the image (pinhole, no distortion) and is not hidden: an approximate depth test on
    a grid of ``occlusion_cell_px`` pixel cells keeps points within 5 % (+5 cm) of the nearest
    point in their cell (0 turns occlusion off). At most ``max_per_image`` are kept per image
    (a seeded random subset). ``xy`` are pixel coordinates ``K X / z``
    with (0, 0) at the top-left corner of the image, as COLMAP (OpenCV's pixel centres are
    0.5 less); vectorised over chunks of ``chunk`` frames (``progress``: the frames done on
    stderr, :class:`camsmooth.parallel.ProgressReport`).
    """
    camera = camera or traj.camera or DEFAULT_CAMERA
    pts = np.asarray(points, float)
    rng = np.random.default_rng(seed)
    q_cw, t_cw = traj.cam_from_world()
    R = rt.matrix_from_quat(q_cw)
    out: list[tuple[NDArray[np.intp], Array]] = []
    gw = max(1, -(-camera.width // occlusion_cell_px)) if occlusion_cell_px else 1
    gh = max(1, -(-camera.height // occlusion_cell_px)) if occlusion_cell_px else 1
    from camsmooth.parallel import ProgressReport

    with ProgressReport("observations", len(traj), unit="frames", enabled=progress) as bar:
        for s in range(0, len(traj), chunk):
            Xc = np.einsum("fij,mj->fmi", R[s:s + chunk], pts) + t_cw[s:s + chunk, None, :]
            z = Xc[..., 2]
            zs = np.where(z > 0, z, 1.0)
            u = camera.fx * Xc[..., 0] / zs + camera.cx
            v = camera.fy * Xc[..., 1] / zs + camera.cy
            ok = (z > 0.05) & (z < max_depth) & (u >= 0) & (u < camera.width) & (v >= 0) & (
                v < camera.height)
            if occlusion_cell_px:
                f, m = np.nonzero(ok)
                cell = (f * gh + (v[f, m] // occlusion_cell_px).astype(int)) * gw + (
                    u[f, m] // occlusion_cell_px).astype(int)
                zmin = np.full(len(z) * gh * gw, np.inf)
                np.minimum.at(zmin, cell, z[f, m])
                hidden = z[f, m] > 1.05 * zmin[cell] + 0.05
                ok[f[hidden], m[hidden]] = False
            for k in range(len(z)):  # per image: only list building, the math is above
                idx = np.flatnonzero(ok[k])
                if len(idx) > max_per_image:
                    idx = np.sort(rng.choice(idx, max_per_image, replace=False))
                out.append((idx.astype(np.intp), np.column_stack([u[k, idx], v[k, idx]])))
            bar.advance(min(chunk, len(traj) - s))
    return out
