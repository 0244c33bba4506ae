"""A tag-friendly synthetic scene and its default layout.

World frame as in :mod:`camsmooth.synth`: z up, metres. The tags stand on the wall plane
``x = 0`` facing +x (their frame: x = world +y, y = world +z, z = world +x, i.e. WPILib's
"x out of the face, z up" convention). The camera wanders in front of them at a distance
that oscillates between ``near`` and ``far`` metres, looking at a point that drifts around
the tags, with a small roll: smooth and deterministic in ``seed``.

The scene ``tags`` is registered in :data:`camsmooth.synth.SCENES` when the package
loads. :mod:`.tag_images` renders its images with :data:`TAG_CAMERA` and :func:`wall_layout`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from camsmooth.apriltag.layouts import WPI_FROM_CS, Layout
from camsmooth.geometry.aim import look_at
from camsmooth.synth.scenes import Motion, register_scene
from camsmooth.trajectory import Camera, Trajectory

__all__ = ["wall_layout", "tag_motion", "tag_trajectory", "TAG_CAMERA"]

Array = NDArray[np.float64]

#: The camera of the tag sequences: 1280x720, f = 1000 px (about 64 degrees horizontal field
#: of view), principal point at the image centre in OpenCV's pixel-centre convention.
TAG_CAMERA = Camera(1280, 720, 1000.0, 1000.0, 639.5, 359.5)


def wall_layout(size: float = 0.10, ids: tuple[int, ...] = (0,), spacing: float = 0.3,
                family: str = "36h11") -> Layout:
    """Tags of edge ``size`` on the wall ``x = 0`` at height 0, ``spacing`` apart along y."""
    n = len(ids)
    m = np.tile(np.eye(4), (n, 1, 1))
    m[:, :3, :3] = WPI_FROM_CS
    m[:, 1, 3] = (np.arange(n) - (n - 1) / 2.0) * spacing
    return Layout(np.array(ids), m, np.full(n, float(size)), family, "wall")


def tag_motion(t: Array, rng: np.random.Generator, near: float = 0.5,
               far: float = 2.0) -> tuple[Array, Array, Array]:
    """Camera ``(quaternions wxyz, positions, targets)`` at times ``t`` (s) in front of the wall."""
    t = np.asarray(t, float)
    ph = rng.uniform(0, 2 * np.pi, 6)
    mid, amp = 0.5 * (near + far), 0.5 * (far - near)
    dist = mid + amp * np.sin(2 * np.pi * t / 9.0 + ph[0])
    az = np.radians(35.0) * np.sin(2 * np.pi * t / 7.0 + ph[1])
    el = np.radians(20.0) * np.sin(2 * np.pi * t / 11.0 + ph[2])
    pos = np.stack([dist * np.cos(el) * np.cos(az), dist * np.cos(el) * np.sin(az),
                    dist * np.sin(el)], axis=-1)
    tgt = np.stack([np.zeros_like(t), 0.04 * np.sin(2 * np.pi * t / 5.0 + ph[3]),
                    0.03 * np.sin(2 * np.pi * t / 6.0 + ph[4])], axis=-1)
    roll = np.radians(10.0) * np.sin(2 * np.pi * t / 8.0 + ph[5])
    return look_at(pos, tgt, roll), pos, tgt


def tag_trajectory(n: int = 60, fps: float = 30.0, *, seed: int = 0, near: float = 0.5,
                   far: float = 2.0, camera: Camera | None = None) -> Trajectory:
    """``n`` frames of :func:`tag_motion` as a Trajectory (world_from_cam)."""
    t = np.arange(n) / float(fps)
    q, p, _ = tag_motion(t, np.random.default_rng(seed), near, far)
    return Trajectory(t, q, p, cameras=camera or TAG_CAMERA,
                      metadata={"scene": "tags", "near_m": near, "far_m": far, "seed": seed})


@register_scene("tags")
def tags(t: Array, rng: np.random.Generator, n_points: int) -> Motion:
    """A camera 0.5-2 m in front of a 10 cm tag36h11 (id 0) on the wall x = 0."""
    q, p, tgt = tag_motion(t, rng)
    lay = wall_layout()
    # geometry: the wall around the tag (light grey) and the tag square (black)
    uv = rng.uniform(-0.5, 0.5, (n_points, 2)) * [1.0, 0.6]
    pts = np.column_stack([np.zeros(n_points), uv])
    inside = (np.abs(uv) <= lay.sizes[0] / 2).all(axis=1)
    col = np.where(inside[:, None], 0.05, 0.8) * np.ones((1, 3))
    return Motion(q, p, pts, col, tgt, {"layout": lay.to_json(), "tag_size_m": 0.10,
                                        "note": "render its images with synth --images"})
