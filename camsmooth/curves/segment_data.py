"""What a path's curves give on each knot segment without a general evaluation, for the
speed of :mod:`camsmooth.curves.speed`: the orientation at five points of each spherical
Bezier segment and its rate at the ends (:class:`SegmentOrientations`, geodesic midpoints
and tangents: no trigonometry but one ``atan2`` per end), and the velocity of each cubic
position segment as a polynomial (:class:`SegmentVelocities`). Where a segment must be cut
(its quarter points are not enough), :meth:`SegmentOrientations.on_parts` gives the same
orientation data on its parts, exactly.

Both are computed for the segments asked and come component first (one contiguous row per
quaternion component or coordinate, over the segments); callers ask ``BLOCK`` segments at
a time, so that a block's temporaries stay in cache and no array over all segments is made.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from camsmooth.curves.hermite import HermiteCurve
from camsmooth.curves.sbezier import SphericalBezier, de_casteljau_rows
from camsmooth.geometry.quaternion import dot_rows

Array = NDArray[np.float64]


BLOCK = 2048  # knot segments worked on at once, component first: a block's temporaries stay in cache


Segments = slice | NDArray[np.intp]  # which knot segments: a block, or sorted indices


class SegmentOrientations:
    """What a spherical Bezier ``curve`` knows of its orientation on each knot segment
    without a general evaluation (its keys, the first and last control arcs, and geodesic
    midpoints), for the orientation interpolant of :mod:`~camsmooth.curves.angular_speed`:
    computed for the segments asked (:meth:`at`), so that a caller working in blocks never
    holds them all.
    """

    def __init__(self, curve: SphericalBezier) -> None:
        keys = np.asarray(curve.keys, dtype=np.float64)
        self._q0, self._q1 = keys[:-1], keys[1:]
        self._a, self._b = (np.asarray(x, dtype=np.float64) for x in (curve.a, curve.b))
        times = np.asarray(curve.times, dtype=np.float64)
        self._rate = 3.0 / (times[1:] - times[:-1])

    def __len__(self) -> int:
        return len(self._a)

    def at(self, which: Segments) -> tuple[Array, Array]:
        """``nodes (7, 4, m)`` of the segments ``which``, component first (each quaternion
        component of a node a contiguous row over the segments): rows 0 to 4 the orientation
        at ``u = 0, 1/4, 1/2, 3/4, 1`` of each segment (``u`` the fraction of its time), rows
        5 and 6 ``dq/dt`` (1/s) where it leaves its first key and reaches its second; and
        ``sound (m,)``: whether they are exact up to rounding.

        ``dq/dt``: the cubic starts along its first control arc at three times its rate,
        ``3 q_n log(q_n* a_n) / h_n``, and ends along ``b_n -> q_{n+1}``. At ``u = 1/4, 1/2,
        3/4`` every slerp of De Casteljau's construction is one or two geodesic midpoints
        ``(p + q) / |p + q|``, which lose digits only where two control points are nearly
        opposite: a segment is not sound where a first midpoint's ``|p + q|`` is under 1e-3
        (every later midpoint is of closer points).
        """
        k0, ka, kb, k1 = (np.ascontiguousarray(x[which].T) for x in (self._q0, self._a, self._b, self._q1))
        nodes = np.empty((7, 4, k0.shape[1]))
        with np.errstate(divide="ignore", invalid="ignore"):  # opposite points: not sound
            (m0, n0), (m1, n1), (m2, n2) = _mid_norm(k0, ka), _mid_norm(ka, kb), _mid_norm(kb, k1)
            nodes[2] = _mid(_mid(m0, m1), _mid(m1, m2))
            p01, p11, p21 = _mid(k0, m0), _mid(ka, m1), _mid(kb, m2)  # u = 1/4
            p02, p12 = _mid(p01, _mid(p01, p11)), _mid(p11, _mid(p11, p21))
            nodes[1] = _mid(p02, _mid(p02, p12))
            p01, p11, p21 = _mid(m0, ka), _mid(m1, kb), _mid(m2, k1)  # u = 3/4
            p02, p12 = _mid(_mid(p01, p11), p11), _mid(_mid(p11, p21), p21)
            nodes[3] = _mid(_mid(p02, p12), p12)
        nodes[0], nodes[4] = k0, k1
        rate = self._rate[which]
        nodes[5] = _log_at(k0, ka) * rate
        nodes[6] = _log_at(k1, kb) * -rate
        sound = (n0 >= 1e-3) & (n1 >= 1e-3) & (n2 >= 1e-3)
        return nodes, sound

    def on_parts(self, which: NDArray[np.intp], u0: Array, u1: Array) -> Array:
        """The same nodes, ``(7, 4, P)``, on parts of segments: from ``u0`` to ``u1`` (each in
        ``[0, 1]``) of the segments ``which``, exactly, for the parts a segment is cut into
        when its quarter points are not enough (its interpolant fails its check) or lose
        digits. The orientations are De Casteljau by slerp on the segment's own control
        points; ``dq/dt`` at ``u0`` and ``u1`` is the central difference of the same
        formula at ``u +- 2^-17`` (it continues smoothly past the segment's ends): in ``u``,
        off by the third derivative times 1e-11 and by 1.5e-11 of rounding over the step,
        some 1e-10 of the rate on segments that turn 25 deg, which the interpolant's own
        error (1e-6 and more, see :mod:`~camsmooth.curves.angular_speed`) dwarfs."""
        step = 2.0**-17
        frac = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
        u = np.concatenate([u0[:, None] + (u1 - u0)[:, None] * frac, np.c_[u0 - step, u0 + step, u1 - step,
                                                                             u1 + step]], axis=1)  # (P, 9)
        k = len(frac) + 4
        curve = (self._q0, self._a, self._b, self._q1)
        rows = [np.ascontiguousarray(np.repeat(x[which], k, axis=0).T) for x in curve]  # (4, 9 P)
        at = de_casteljau_rows(*rows, u.reshape(-1)).reshape(4, len(which), k).transpose(2, 0, 1)  # (9, 4, P)
        nodes = np.empty((7, 4, len(which)))
        nodes[:5] = at[:5]
        rate = self._rate[which] / (6.0 * step)  # dq/du / h over the central difference's 2 step
        np.multiply(at[6] - at[5], rate, out=nodes[5])
        np.multiply(at[8] - at[7], rate, out=nodes[6])
        return nodes


class SegmentVelocities:
    """The velocity (m/s) on each segment of a cubic position ``curve``, as a polynomial in
    the segment's parameter ``u`` in [0, 1], for the segments asked (:meth:`at`)."""

    def __init__(self, curve: HermiteCurve) -> None:
        self._c = np.asarray(curve.coefficients, dtype=np.float64)  # position: (N - 1, 4, 3) in u
        times = np.asarray(curve.times, dtype=np.float64)
        self._h = times[1:] - times[:-1]

    def __len__(self) -> int:
        return len(self._h)

    def at(self, which: Segments) -> Array:
        """``(3, 3, m)``: the constant, linear and quadratic term in ``u``; coordinate;
        segment (segments last: contiguous rows)."""
        out = self._over_h(which)
        out[1] *= 2.0
        out[2] *= 3.0
        return out

    def chebyshev_at(self, which: Segments) -> Array:
        """The same velocities as Chebyshev series in ``x = 2 u - 1`` (``x`` in ``[-1, 1]``
        across each segment), ``(3, 3, m)``: the ``T0``, ``T1`` and ``T2`` terms; coordinate;
        segment. From the position's ``p1 u + p2 u^2 + p3 u^3``: ``v h = (p1 + p2 + 9/8 p3)
        + (p2 + 3/2 p3) T1 + 3/8 p3 T2``."""
        c = self._over_h(which)  # p1, p2, p3
        out = np.empty_like(c)
        np.multiply(c[2], 1.125, out=out[0])
        out[0] += c[1]
        out[0] += c[0]
        np.multiply(c[2], 1.5, out=out[1])
        out[1] += c[1]
        np.multiply(c[2], 0.375, out=out[2])
        return out

    def _over_h(self, which: Segments) -> Array:
        """The position's ``p1``, ``p2``, ``p3`` (of ``u``, ``u^2``, ``u^3``) over the
        segment's duration, ``(3, 3, m)``: term; coordinate; segment (a new array)."""
        out = np.ascontiguousarray(self._c[which, 1:].transpose(1, 2, 0))
        out /= self._h[which]
        return out


def _mid_norm(p: Array, q: Array) -> tuple[Array, Array]:
    """The geodesic midpoint of component rows ``p``, ``q (4, m)``, and ``|p + q|``."""
    m = p + q
    n = dot_rows(m, m)
    np.sqrt(n, out=n)
    m *= 1.0 / n  # one division per point, not four
    return m, n


def _mid(p: Array, q: Array) -> Array:
    return _mid_norm(p, q)[0]


def _log_at(p: Array, q: Array) -> Array:
    """``p log(p* q)`` for unit quaternions given as component rows ``(4, m)``: the tangent at
    ``p`` of the arc to ``q``, as long as the arc (``atan2(|vec|, w)`` of ``p* q``, half the
    rotation angle). Without a product: ``p (p* q - (p . q)) = q - (p . q) p``, whose norm is
    ``|vec(p* q)|``."""
    c = dot_rows(p, q)
    t = q - c * p
    s = dot_rows(t, t)
    np.sqrt(s, out=s)
    arc = np.arctan2(s, c)
    t *= np.divide(arc, s, out=np.ones_like(s), where=s > 0)  # t = 0 where s = 0
    return t
