"""Scene geometry: coloured point clouds sampled on planes, boxes and spheres.

Points in metres (world z up), colours RGB in ``[0, 1]``. Every sampler draws from the
generator it is given, so a scene's geometry is deterministic in its seed; :class:`Cloud`
splits a scene's point budget between its parts by weight.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from camsmooth.geometry.aim import unit

__all__ = ["Cloud", "plane", "box", "sphere", "hue", "ground", "objects", "GROUND", "WALL"]

Array = NDArray[np.float64]


def plane(rng: np.random.Generator, n: int, origin: Array, u: Array, v: Array,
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


def box(rng: np.random.Generator, n: int, centre: Array, size: Array, color: Array,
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


def sphere(rng: np.random.Generator, n: int, centre: Array, r: float, color: Array,
            ) -> tuple[Array, Array]:
    d = unit(rng.normal(size=(n, 3)))
    band = 0.5 + 0.5 * np.sign(np.sin(6 * np.arctan2(d[:, 1], d[:, 0])))
    c = np.clip(color[None] * (0.6 + 0.4 * band[:, None]) + rng.normal(0, 0.02, (n, 3)), 0, 1)
    return centre + r * d, c


def hue(h: Array) -> Array:
    """Saturated RGB colours for hues ``h`` in [0, 1)."""
    h = np.asarray(h, float)[..., None]
    k = (np.array([0.0, 2.0 / 3.0, 1.0 / 3.0]) + h) % 1.0
    return np.clip(np.abs(k * 6.0 - 3.0) - 1.0, 0, 1) * 0.8 + 0.1


class Cloud:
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


GROUND = (np.array([0.55, 0.55, 0.5]), np.array([0.35, 0.4, 0.35]))
WALL = (np.array([0.75, 0.7, 0.6]), np.array([0.6, 0.55, 0.5]))


def ground(cloud: Cloud, weight: float, lo: Array, hi: Array, z: float = 0.0) -> None:
    o = np.array([lo[0], lo[1], z])
    u = np.array([hi[0] - lo[0], 0, 0])
    v = np.array([0, hi[1] - lo[1], 0])
    cloud.add(weight, lambda n: plane(cloud.rng, n, o, u, v, GROUND, 1.0))


def objects(cloud: Cloud, weight: float, centres: Array, sizes: Array) -> None:
    hues = cloud.rng.random(len(centres))
    kinds = cloud.rng.random(len(centres)) < 0.6
    for c, s, h, is_box in zip(centres, sizes, hues, kinds, strict=True):
        col = hue(h)
        if is_box:
            cloud.add(weight * float(np.prod(s)) ** (2 / 3),
                      lambda n, c=c, s=s, col=col: box(cloud.rng, n, c, s, col))
        else:
            r = float(s.mean() / 2)
            centre = c + np.array([0.0, 0.0, r - s[2] / 2])  # resting on the box's base
            cloud.add(weight * r * r * 3,
                      lambda n, c=centre, r=r, col=col: sphere(cloud.rng, n, c, r, col))
