"""Sub-pixel tag corners from the four edges: fit a line to each edge, intersect neighbours.

OpenCV's ``CORNER_REFINE_SUBPIX`` puts the outer corners of a blurred black square about
0.1-0.3 px inside the true corner (measured on rendered tags, 40-130 px wide), which shrinks
the tag and biases the distance by the same fraction. The edges themselves are unbiased
under symmetric blur, so this refinement samples intensity profiles across each edge
(bilinear, all tags and edges in one ``cv2.remap``), takes the centroid of the dark-to-bright
gradient as the edge position, fits a line per edge (total least squares) and intersects
adjacent lines. Corners whose edges lack contrast keep their input position.

Corner order and pixel convention as in :mod:`camsmooth.apriltag.detect`.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray

from camsmooth.lazy import optional_import

cv2 = optional_import("cv2", "AprilTag detection")

__all__ = ["refine_edges"]

# corner k's neighbours along the quad (fancy indexing: much cheaper than np.roll per call)
_NEXT = np.array([1, 2, 3, 0])
_PREV = np.array([3, 0, 1, 2])


@functools.lru_cache(maxsize=8)
def _grid(samples: int, step: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Profile offsets (units of the reach) and positions along the edge (fractions)."""
    offs = np.arange(-1.0, 1.0 + 1e-9, step / 3.0)  # fine enough for a 3 px reach
    return offs, np.linspace(0.12, 0.88, samples)


def refine_edges(gray: NDArray[np.uint8], corners: NDArray[np.float64], *, cells: int = 8,
                 samples: int = 24, step: float = 0.25) -> NDArray[np.float64]:
    """Refined corners ``(M, 4, 2)``; ``cells`` is the tag's black-square edge in cells."""
    c = np.asarray(corners, dtype=np.float64)
    m = len(c)
    if m == 0:
        return c.copy()
    a, b = c, c[:, _NEXT]  # edge k runs from corner k to corner k+1
    e = b - a
    length = np.linalg.norm(e, axis=-1, keepdims=True)  # (M, 4, 1)
    d = e / np.maximum(length, 1e-9)
    # outward normal: corners run clockwise in the image (y down) -> (dy, -dx)
    area = 0.5 * np.sum(c[:, :, 0] * b[:, :, 1] - b[:, :, 0] * c[:, :, 1], axis=1)
    sign = np.where(area > 0, 1.0, -1.0)[:, None, None]
    nrm = sign * np.stack([d[..., 1], -d[..., 0]], axis=-1)
    # profile half-length: within the one-cell black border, at most 3 px
    reach = np.clip(0.4 * length / cells, 0.75, 3.0)  # (M, 4, 1)
    offs, u = _grid(int(samples), float(step))
    base = a[:, :, None, :] + u[None, None, :, None] * e[:, :, None, :]  # (M, 4, S, 2)
    prof_off = reach[..., None] * offs  # (M, 4, 1, P)
    pts = base[..., None, :] + prof_off[..., None] * nrm[:, :, None, None, :]  # (M,4,S,P,2)
    shape = pts.shape[:-1]
    # sample only the region the profiles cover (no full-frame float copy)
    h, w = gray.shape[:2]
    px, py = pts[..., 0], pts[..., 1]
    x0 = min(max(math.floor(px.min()) - 1, 0), w - 1)
    y0 = min(max(math.floor(py.min()) - 1, 0), h - 1)
    x1 = min(max(math.ceil(px.max()) + 2, x0 + 1), w)
    y1 = min(max(math.ceil(py.max()) + 2, y0 + 1), h)
    roi = gray[y0:y1, x0:x1].astype(np.float32)
    mx = (px - x0).reshape(-1, len(offs)).astype(np.float32)
    my = (py - y0).reshape(-1, len(offs)).astype(np.float32)
    vals = cv2.remap(roi, mx, my, cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE).reshape(shape)
    g = np.diff(vals, axis=-1)  # dark inside -> bright outside: positive
    g = np.where(g > 0, g, 0.0)
    mid = 0.5 * (prof_off[..., 1:] + prof_off[..., :-1])  # (M, 4, 1, P-1)
    wsum = g.sum(axis=-1)
    contrast = vals[..., -1] - vals[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        pos = (g * mid).sum(axis=-1) / wsum  # (M, 4, S) offset along the normal
    ok = (wsum > 0) & (contrast > 10.0) & np.isfinite(pos)
    edge_pts = base + pos[..., None] * nrm[:, :, None, :]
    # total-least-squares line per edge: point p0 and direction
    w = ok.astype(np.float64)
    n_ok = w.sum(axis=-1)  # (M, 4)
    with np.errstate(invalid="ignore", divide="ignore"):
        p0 = (edge_pts * w[..., None]).sum(axis=2) / n_ok[..., None]
    q = np.where(ok[..., None], edge_pts - p0[:, :, None, :], 0.0)
    # principal direction of each edge's 2x2 scatter matrix, in closed form
    sxx = np.einsum("mks,mks->mk", q[..., 0], q[..., 0])
    syy = np.einsum("mks,mks->mk", q[..., 1], q[..., 1])
    sxy = np.einsum("mks,mks->mk", q[..., 0], q[..., 1])
    theta = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    ldir = np.stack([np.cos(theta), np.sin(theta)], axis=-1)  # (M, 4, 2)
    good = n_ok >= max(6, samples // 3)
    # corner k is where edge k-1 (into k) meets edge k (out of k)
    p1, d1 = p0[:, _PREV], ldir[:, _PREV]
    p2, d2 = p0, ldir
    A = np.stack([d1, -d2], axis=-1)  # (M, 4, 2, 2)
    det = A[..., 0, 0] * A[..., 1, 1] - A[..., 0, 1] * A[..., 1, 0]
    rhs = p2 - p1
    with np.errstate(invalid="ignore", divide="ignore"):
        s = (rhs[..., 0] * A[..., 1, 1] - rhs[..., 1] * A[..., 0, 1]) / det
    new = p1 + s[..., None] * d1
    use = good & good[:, _PREV] & (np.abs(det) > 0.2) & np.isfinite(new).all(-1)
    use &= np.linalg.norm(new - c, axis=-1) < 2.0  # a polish, not a re-detection
    return np.where(use[..., None], new, c)
