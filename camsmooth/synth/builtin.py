"""The built-in scenes, registered in :data:`camsmooth.synth.SCENES` when the package loads.

Each is a :data:`~camsmooth.synth.scenes.SceneFunction` of time in seconds (conventions as in
:mod:`camsmooth.synth.scenes`: world z up, metres, world_from_cam wxyz, OpenCV camera axes):

``orbit``       circling and looking at a centre object, radius and height changing.
``flythrough``  moving forward along a closed curved route, looking ahead along it.
``handheld``    walking down a street with gait bob, sway and small hand shakes.
``turntable``   a fixed-height circle at constant angular speed around an object.
``gimbal``      a gimbal camera whose pitch sweeps through +-90 degrees (looking straight up
                and down): the body yaw-pitch-roll angles (:func:`~.body.body_euler`) pass
                through the Euler singularity, where Euler-angle interpolation breaks.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt
from camsmooth.geometry.aim import look_at, unit
from camsmooth.geometry.lift import lift
from camsmooth.synth.body import camera_from_body_euler
from camsmooth.synth.clouds import WALL, Cloud, ground, hue, objects, plane, sphere
from camsmooth.synth.scenes import Motion, register_scene

__all__ = ["orbit", "flythrough", "handheld", "turntable", "gimbal"]

Array = NDArray[np.float64]


def _smooth_wobble(t: Array, rng: np.random.Generator, freqs: Array, amps: Array) -> Array:
    """``sum_k a_k sin(2 pi f_k t + phi_k)`` for 3 independent axes: ``(N, 3)``."""
    phases = rng.uniform(0, 2 * np.pi, size=(3, len(freqs)))
    arg = 2 * np.pi * freqs[None, None, :] * t[:, None, None] + phases[None]
    return (amps[None, None, :] * np.sin(arg)).sum(axis=-1)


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
    cloud = Cloud(rng, n_points)
    ground(cloud, 4.0, np.array([-8.0, -8.0]), np.array([8.0, 8.0]))
    ring = 2 * np.pi * np.arange(8) / 8
    pillars = np.stack([7 * np.cos(ring), 7 * np.sin(ring), np.full(8, 1.0)], axis=-1)
    objects(cloud, 0.6, pillars, np.tile([0.5, 0.5, 2.0], (8, 1)))
    objects(cloud, 1.0, np.array([[0, 0, 0.5], [0.7, 0.3, 0.3], [-0.5, -0.6, 0.4]]),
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
    cloud = Cloud(rng, n_points)
    ground(cloud, 5.0, np.array([-22.0, -14.0]), np.array([22.0, 14.0]))
    # Buildings off the route: candidates on a grid, kept where far from the route.
    gx, gy = np.meshgrid(np.arange(-20, 21, 5.0), np.arange(-12, 13, 6.0))
    cand = np.stack([gx.ravel(), gy.ravel()], axis=-1) + rng.uniform(-1, 1, (gx.size, 2))
    route = _route(np.linspace(0, 40, 400))[:, :2]
    dist = np.linalg.norm(cand[:, None] - route[None], axis=-1).min(axis=1)
    cand = cand[dist > 3.0]
    heights = rng.uniform(2.0, 6.0, len(cand))
    centres = np.column_stack([cand, heights / 2])
    sizes = np.column_stack([rng.uniform(1.5, 3.0, (len(cand), 2)), heights])
    objects(cloud, 0.5, centres, sizes)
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
    heading = unit(np.stack([dx, dy, 0 * t], axis=-1))
    side = np.stack([-heading[:, 1], heading[:, 0], 0 * t], axis=-1)
    bob = 0.025 * np.sin(2 * np.pi * f_step * t)
    sway = 0.03 * np.sin(np.pi * f_step * t)
    pos = np.stack([x, y, 1.6 + bob], axis=-1) + sway[:, None] * side
    tgt = np.stack([x, y, 1.3 + 0 * t], axis=-1) + 6.0 * heading
    shake = _smooth_wobble(t, rng, np.array([f_step / 2, f_step, 4.3, 7.1]),
                           np.radians([0.8, 0.5, 0.25, 0.12]))
    q = qt.multiply(look_at(pos, tgt), rt.quat_from_rotvec(shake))
    length = 1.2 * max(float(t[-1]), 1.0)
    cloud = Cloud(rng, n_points)
    lo, hi = np.array([-5.0, -6.0]), np.array([length + 8.0, 6.0])
    ground(cloud, 3.0, lo, hi)
    for yw in (-5.0, 5.0):  # house fronts along both sides
        o = np.array([lo[0], yw, 0.0])
        u = np.array([hi[0] - lo[0], 0, 0])
        v = np.array([0, 0, 4.0])
        cloud.add(2.0, lambda n, o=o, u=u, v=v: plane(cloud.rng, n, o, u, v, WALL, 1.5))
    k = max(int(length / 3), 3)
    cx = rng.uniform(lo[0] + 2, hi[0] - 2, k)
    cy = rng.choice([-3.5, 3.5], k) + rng.uniform(-0.5, 0.5, k)
    sizes = rng.uniform(0.4, 1.2, (k, 3))
    objects(cloud, 0.5, np.column_stack([cx, cy, sizes[:, 2] / 2]), sizes)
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
    cloud = Cloud(rng, n_points)
    ground(cloud, 3.0, np.array([-6.0, -6.0]), np.array([6.0, 6.0]))
    cloud.add(1.0, lambda n: sphere(cloud.rng, n, centre + [0, 0, 0.1], 0.35,
                                     hue(rng.random())))
    objects(cloud, 1.0, np.array([[0.0, 0.0, 0.2]]), np.array([[1.0, 1.0, 0.4]]))
    for a in np.arange(4) * np.pi / 2:  # four walls
        d = np.array([np.cos(a), np.sin(a), 0.0])
        s = np.array([-d[1], d[0], 0.0])
        o = 6 * d - 6 * s
        cloud.add(1.5, lambda n, o=o, s=s: plane(cloud.rng, n, o, 12 * s, np.array([0, 0, 3.0]),
                                                  WALL, 1.0))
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
    cloud = Cloud(rng, n_points)
    lo, hi, top = np.array([-7.0, -5.0]), np.array([7.0, 5.0]), 4.0
    ground(cloud, 3.0, lo, hi)
    ground(cloud, 3.0, lo, hi, z=top)  # ceiling
    corners = [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]
    for (x0, y0), (x1, y1) in zip(corners, corners[1:] + corners[:1], strict=True):
        o = np.array([x0, y0, 0.0])
        u = np.array([x1 - x0, y1 - y0, 0.0])
        cloud.add(2.0, lambda n, o=o, u=u: plane(cloud.rng, n, o, u, np.array([0, 0, top]),
                                                  WALL, 1.0))
    k = 8
    centres = np.column_stack([rng.uniform(-5, 5, k), rng.uniform(-3.5, 3.5, k), np.zeros(k)])
    sizes = rng.uniform(0.5, 1.2, (k, 3))
    centres[:, 2] = sizes[:, 2] / 2
    objects(cloud, 0.5, centres, sizes)
    pts, cols = cloud.build()
    return Motion(q, pos, pts, cols, tgt,
                  {"description": "gimbal: pitch 1.9 sin(2 pi t/8) rad (through +-90 deg), "
                   "yaw 0.6 sin(2 pi t/10), roll 0.2 sin(2 pi t/6), in a 14 x 10 x 4 m room"})
