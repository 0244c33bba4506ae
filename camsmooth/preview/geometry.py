"""Triangle meshes for previews, built with NumPy only: tubes, frustums, speed colours.

Open3D's legacy renderer ignores line width, so every thick line here is a tube: one open
cylinder of ``sides`` facets per segment, with outward vertex normals so that lighting
shades it. Everything is vectorised over segments (no per-segment Python loop).

Units are the scene's (metres, or the model's units). Poses are world_from_cam, camera
axes x right, y down, z forward (OpenCV/COLMAP), as everywhere in camsmooth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.lazy import optional_import

__all__ = [
    "MeshData",
    "merge",
    "tube_segments",
    "polyline_tube",
    "dashed_tube",
    "frustum_segments",
    "frustums",
    "speed_colors",
]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MeshData:
    """A triangle mesh as plain arrays (picklable, renderer-agnostic).

    ``vertices`` (V, 3), ``triangles`` (T, 3) int32, ``normals`` (V, 3) unit,
    ``colors`` (V, 3) RGB in [0, 1].
    """

    vertices: Array
    triangles: NDArray[np.int32]
    normals: Array
    colors: Array

    @property
    def empty(self) -> bool:
        return len(self.triangles) == 0


def _empty() -> MeshData:
    z = np.zeros((0, 3))
    return MeshData(z, np.zeros((0, 3), np.int32), z, z)


def merge(meshes: list[MeshData]) -> MeshData:
    """One mesh holding all of ``meshes`` (triangle indices shifted)."""
    meshes = [m for m in meshes if not m.empty]
    if not meshes:
        return _empty()
    offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
    return MeshData(
        np.concatenate([m.vertices for m in meshes]),
        np.concatenate(
            [m.triangles + o for m, o in zip(meshes, offsets, strict=True)]
        ).astype(np.int32),
        np.concatenate([m.normals for m in meshes]),
        np.concatenate([m.colors for m in meshes]),
    )


def _perpendicular_frames(d: Array) -> tuple[Array, Array]:
    """Two unit vectors ``u, v`` perpendicular to each unit row of ``d`` (and to each other)."""
    helper = np.zeros_like(d)
    use_x = np.abs(d[:, 0]) < 0.9
    helper[use_x, 0] = 1.0
    helper[~use_x, 1] = 1.0
    u = np.cross(d, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(d, u)
    return u, v


def tube_segments(
    starts: ArrayLike,
    ends: ArrayLike,
    radius: float,
    colors: ArrayLike,
    sides: int = 8,
) -> MeshData:
    """An open cylinder of ``radius`` around each segment ``starts[i] -> ends[i]``.

    ``colors`` is one RGB for all, or one per segment (N, 3). Zero-length segments are
    dropped. Each segment has ``2 * sides`` vertices and ``2 * sides`` triangles.
    """
    a = np.asarray(starts, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(ends, dtype=np.float64).reshape(-1, 3)
    col = np.broadcast_to(np.asarray(colors, dtype=np.float64), (len(a), 3))
    d = b - a
    length = np.linalg.norm(d, axis=1)
    keep = length > 1e-12 * max(1.0, float(np.abs(a).max(initial=0.0)))
    a, b, d, length, col = a[keep], b[keep], d[keep], length[keep], col[keep]
    n = len(a)
    if n == 0 or radius <= 0:
        return _empty()
    d = d / length[:, None]
    u, v = _perpendicular_frames(d)
    theta = np.linspace(0.0, 2.0 * np.pi, sides, endpoint=False)
    # ring normals (N, sides, 3)
    cos, sin = np.cos(theta)[None, :, None], np.sin(theta)[None, :, None]
    ring = cos * u[:, None, :] + sin * v[:, None, :]
    verts = np.concatenate([a[:, None, :] + radius * ring, b[:, None, :] + radius * ring], axis=1)
    normals = np.concatenate([ring, ring], axis=1)
    j = np.arange(sides)
    jn = (j + 1) % sides
    # per segment: quad (j, jn, sides+jn, sides+j) as two triangles, outward winding
    t1 = np.stack([j, jn, sides + jn], axis=1)
    t2 = np.stack([j, sides + jn, sides + j], axis=1)
    local = np.concatenate([t1, t2])  # (2*sides, 3)
    base = (np.arange(n) * 2 * sides)[:, None, None]
    tris = (local[None, :, :] + base).reshape(-1, 3).astype(np.int32)
    colors_v = np.repeat(col, 2 * sides, axis=0)
    return MeshData(verts.reshape(-1, 3), tris, normals.reshape(-1, 3), colors_v)


def polyline_tube(
    points: ArrayLike, radius: float, colors: ArrayLike, sides: int = 8
) -> MeshData:
    """A tube along the polyline ``points`` (N, 3); ``colors`` one RGB or one per point.

    Per-point colours give each segment the mean of its two ends.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(p) < 2:
        return _empty()
    c = np.asarray(colors, dtype=np.float64)
    if c.ndim == 2 and len(c) == len(p):
        c = 0.5 * (c[:-1] + c[1:])
    return tube_segments(p[:-1], p[1:], radius, c, sides)


def dashed_tube(
    points: ArrayLike, radius: float, color: ArrayLike, dash: float, sides: int = 8
) -> MeshData:
    """A tube along the polyline ``points`` (N, 3) drawn in dashes: ``dash`` long (scene
    units, along the line), then a gap as long. A dashed tube thicker than a solid one on the
    same line leaves both visible, alternately."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(p) < 2 or dash <= 0:
        return _empty()
    # split every segment at the dash boundaries it crosses, then keep the even dashes
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    cuts = np.arange(0.0, s[-1], dash)
    at = np.union1d(s, cuts)
    q = np.stack([np.interp(at, s, p[:, k]) for k in range(3)], axis=1)
    mid = 0.5 * (at[:-1] + at[1:])
    on = (np.floor(mid / dash).astype(np.int64) % 2) == 0
    return tube_segments(q[:-1][on], q[1:][on], radius, color, sides)


def frustum_segments(
    world_from_cam: ArrayLike,
    size: float,
    *,
    aspect: float = 4.0 / 3.0,
    vertical_fov_deg: float = 50.0,
) -> tuple[Array, Array]:
    """Edge segments (starts, ends), each (8 * N, 3), of a pyramid per camera.

    The apex is the camera centre, the base lies ``size`` ahead along camera +z with the
    given field of view. Edge order per camera: 4 apex-to-corner (TL, TR, BR, BL), then the
    4 base edges starting with the top one (TL -> TR, camera -y side), which
    :func:`frustums` draws thicker so that roll can be read.
    """
    m = np.asarray(world_from_cam, dtype=np.float64).reshape(-1, 4, 4)
    h = size * np.tan(np.radians(vertical_fov_deg) / 2.0)
    w = h * aspect
    # corners in camera frame: TL, TR, BR, BL (y down)
    corners_c = np.array([[-w, -h, size], [w, -h, size], [w, h, size], [-w, h, size]])
    R, c = m[:, :3, :3], m[:, :3, 3]
    corners = np.einsum("nij,kj->nki", R, corners_c) + c[:, None, :]  # (N, 4, 3)
    apex = np.repeat(c[:, None, :], 4, axis=1)
    nxt = np.roll(corners, -1, axis=1)
    starts = np.concatenate([apex, corners], axis=1)  # (N, 8, 3)
    ends = np.concatenate([corners, nxt], axis=1)
    return starts.reshape(-1, 3), ends.reshape(-1, 3)


def frustums(
    world_from_cam: ArrayLike,
    size: float,
    radius: float,
    color: ArrayLike,
    *,
    aspect: float = 4.0 / 3.0,
    vertical_fov_deg: float = 50.0,
    sides: int = 6,
) -> MeshData:
    """Wire-frame frustums as tubes; the top edge of each base (camera up) is twice as thick."""
    m = np.asarray(world_from_cam, dtype=np.float64).reshape(-1, 4, 4)
    if len(m) == 0:
        return _empty()
    s, e = frustum_segments(m, size, aspect=aspect, vertical_fov_deg=vertical_fov_deg)
    s, e = s.reshape(-1, 8, 3), e.reshape(-1, 8, 3)
    top = 4  # the TL -> TR base edge
    rest = [i for i in range(8) if i != top]
    return merge(
        [
            tube_segments(s[:, rest].reshape(-1, 3), e[:, rest].reshape(-1, 3), radius, color,
                          sides),
            tube_segments(s[:, top], e[:, top], 2.0 * radius, color, sides),
        ]
    )


def speed_colors(
    times: ArrayLike, positions: ArrayLike, cmap: str = "viridis"
) -> tuple[Array, Array, tuple[float, float]]:
    """Per-point colours by speed (scene units per second, central differences).

    Returns ``(colors (N, 3), speeds (N,), (vmin, vmax))``; the range is what the legend's
    colour bar shows.
    """
    matplotlib = optional_import("matplotlib", "colouring by speed", "preview")

    t = np.asarray(times, dtype=np.float64)
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    if len(t) < 2:
        speed = np.zeros(len(t))
    else:
        speed = np.linalg.norm(np.gradient(p, t, axis=0), axis=1)
    lo, hi = float(speed.min(initial=0.0)), float(speed.max(initial=0.0))
    span = hi - lo if hi > lo else 1.0
    rgba = matplotlib.colormaps[cmap]((speed - lo) / span)
    return np.asarray(rgba[:, :3], dtype=np.float64), speed, (lo, hi)
