"""What a path's curves give on each knot segment without a general evaluation, for the
speed of :mod:`camsmooth.curves.speed`: the orientation at five points of each spherical
Bezier segment and its rate at the ends (:func:`segment_orientations`, geodesic midpoints
and tangents: no trigonometry but one ``atan2`` per end), and the velocity of each cubic
position segment as a polynomial (:func:`velocity_polynomials`).

Both come component first (one contiguous row per quaternion component or coordinate,
over the segments), computed ``BLOCK`` segments at a time so that a block's temporaries
stay in cache.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from camsmooth.curves.hermite import HermiteCurve
from camsmooth.curves.sbezier import SphericalBezier

Array = NDArray[np.float64]


BLOCK = 2048  # knot segments worked on at once, component first: a block's temporaries stay in cache


@dataclass(frozen=True)
class SegmentOrientations:
    """What a curve knows of its orientation on each knot segment without a general
    evaluation (a spherical Bezier: its keys, the first and last control arcs, and
    geodesic midpoints), for :class:`PathSpeed`'s orientation interpolant.

    ``nodes (7, 4, N - 1)``, component first (each quaternion component of a node is a
    contiguous row over the segments): rows 0 to 4 are the orientation at ``u = 0, 1/4,
    1/2, 3/4, 1`` of each segment (``u`` the fraction of the segment's time), rows 5 and 6
    ``dq/dt`` (1/s) where the segment leaves its first key and reaches its second. All
    exact, up to rounding.
    """

    nodes: Array

    def __len__(self) -> int:
        return self.nodes.shape[2]


def velocity_polynomials(curve: HermiteCurve) -> Array:
    """The velocity (m/s) on each segment of ``curve`` as monomial coefficients in the
    segment's parameter ``u`` in [0, 1], ``(3, 3, N - 1)``: constant, linear and quadratic
    term; coordinate; segment (segments last: contiguous rows)."""
    c = np.asarray(curve.coefficients, dtype=np.float64)  # position: (N - 1, 4, 3) in u
    h = np.diff(np.asarray(curve.times, dtype=np.float64))
    out = c[:, 1:].transpose(1, 2, 0) / h  # (3, 3, N - 1)
    out[1] *= 2.0
    out[2] *= 3.0
    return out


def _log_at(p: Array, q: Array) -> Array:
    """``p log(p* q)`` for unit quaternions given as component rows ``(4, m)``: the tangent at
    ``p`` of the arc to ``q``, as long as the arc (``atan2(|vec|, w)`` of ``p* q``, half the
    rotation angle). Without a product: ``p (p* q - (p . q)) = q - (p . q) p``, whose norm is
    ``|vec(p* q)|``."""
    c = p[0] * q[0]
    c += p[1] * q[1]
    c += p[2] * q[2]
    c += p[3] * q[3]
    t = q - c * p
    s = t[0] * t[0]
    s += t[1] * t[1]
    s += t[2] * t[2]
    s += t[3] * t[3]
    np.sqrt(s, out=s)
    arc = np.arctan2(s, c)
    t *= np.divide(arc, s, out=np.ones_like(s), where=s > 0)  # t = 0 where s = 0
    return t


def segment_orientations(curve: SphericalBezier) -> SegmentOrientations | None:
    """What :class:`PathSpeed` needs of ``curve`` on each segment, without De Casteljau's
    trigonometry: the keys; ``dq/dt`` where a segment leaves its first key and reaches its
    second (the cubic starts along its first control arc at three times its rate,
    ``3 q_n log(q_n* a_n) / h_n``, and ends along ``b_n -> q_{n+1}``); and the segment at
    ``u = 1/4, 1/2, 3/4``, where every slerp of the construction is one or two geodesic
    midpoints ``(p + q) / |p + q|``. ``None`` where two control points are nearly opposite
    (a midpoint there would lose digits: every later midpoint is of closer points)."""
    keys, a, b = (np.asarray(x, dtype=np.float64) for x in (curve.keys, curve.a, curve.b))
    q0, q1 = keys[:-1], keys[1:]

    least = [1.0]

    def mid(p: Array, q: Array, watch: bool = False) -> Array:  # on component-first (4, m) blocks
        m = p + q
        n = m[0] * m[0]
        n += m[1] * m[1]
        n += m[2] * m[2]
        n += m[3] * m[3]
        np.sqrt(n, out=n)
        if watch:  # the first midpoints' norms bound every later one's (their points are closer)
            least[0] = min(least[0], float(n.min(initial=2.0)))
        m *= np.reciprocal(n, out=n)  # one division per point, not four
        return m

    rate = 3.0 / np.diff(np.asarray(curve.times, dtype=np.float64))

    n = len(a)
    nodes = np.empty((7, 4, n))
    for s in range(0, n, BLOCK):  # a block's temporaries stay in cache
        e = min(s + BLOCK, n)
        k0, ka, kb, k1 = (np.ascontiguousarray(x[s:e].T) for x in (q0, a, b, q1))
        with np.errstate(divide="ignore", invalid="ignore"):  # opposite points: None below
            m0, m1, m2 = mid(k0, ka, True), mid(ka, kb, True), mid(kb, k1, True)
            nodes[2, :, s:e] = mid(mid(m0, m1), mid(m1, m2))
            p01, p11, p21 = mid(k0, m0), mid(ka, m1), mid(kb, m2)  # u = 1/4
            p02, p12 = mid(p01, mid(p01, p11)), mid(p11, mid(p11, p21))
            nodes[1, :, s:e] = mid(p02, mid(p02, p12))
            p01, p11, p21 = mid(m0, ka), mid(m1, kb), mid(m2, k1)  # u = 3/4
            p02, p12 = mid(mid(p01, p11), p11), mid(mid(p11, p21), p21)
            nodes[3, :, s:e] = mid(mid(p02, p12), p12)
        nodes[0, :, s:e], nodes[4, :, s:e] = k0, k1
        nodes[5, :, s:e] = _log_at(k0, ka) * rate[s:e]
        nodes[6, :, s:e] = _log_at(k1, kb) * -rate[s:e]
    if least[0] < 1e-3:
        return None
    return SegmentOrientations(nodes)
