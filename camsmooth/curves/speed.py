"""A pose path's speed, cheap to evaluate, for arc-length tables.

The path's speed ``sigma(t)`` is one of

* ``rotation``: ``|omega|`` (rad/s), the angular speed;
* ``position``: ``|v|`` (m/s);
* ``both``: ``sqrt(|v|^2 + (L |omega|)^2)`` with a length scale ``L`` (metres per radian).

:class:`PathSpeed` makes ``sigma`` cheap to evaluate, in O(keys) time and memory:
``sigma^2`` (no square-root dips, unlike ``sigma``; nearly a polynomial on a knot segment)
is interpolated per segment from an interpolant of the orientation
(:mod:`camsmooth.curves.angular_speed`: the Hermite interpolant of what a spherical Bezier
segment gives without trigonometry, keys, end derivatives and geodesic midpoints, see
:mod:`camsmooth.curves.segment_data`; else 5 exact orientations per segment) and exact
velocities (the cubic position segments'
derivatives, as polynomials).

Most segments pass every check at the first try. Those are worked on in blocks of
``BLOCK`` segments, each quaternion component a contiguous row (``(nodes, 4, segments)``),
so that one block's temporaries stay in cache and every step is one matrix product or
one pass over rows. The few whose orientation interpolant fails are halved, round by
round, with the same Hermite data computed exactly on the parts, all parts of a round in
one pass; those whose squared speed alone fails (rests, whose ``g`` is rounding noise) go
through the general adaptive halving (:func:`~camsmooth.curves.chebyshev.refine`). The
pieces are merged back in order.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from camsmooth.curves.angular_speed import CHUNK, G_DEGREE, OrientationInterpolant, hermite_omega_squared
from camsmooth.curves.chebyshev import (
    clenshaw,
    leading_columns,
    lobatto_nodes,
    merge_columns,
    refine,
    values_to_coefficients,
)
from camsmooth.curves.segment_data import BLOCK, SegmentOrientations, SegmentVelocities
from camsmooth.errors import CamsmoothError
from camsmooth.vocabulary import SPEED_MODES

Array = NDArray[np.float64]


_G_TINY = 64 * np.finfo(np.float64).tiny  # the squared speed's tail may be this, whatever g (g = 0 at rest)


class PathSpeed:
    """A pose path's speed for arc-length tables: ``sigma = sqrt(g)``, where the squared
    speed ``g = |v|^2 + (L |omega|)^2`` (or one of its terms) is a piecewise polynomial.

    The speed itself has square-root dips wherever the motion nearly reverses, which take
    many cells to integrate; its square does not, and on each piece of the orientation's
    interpolant ``P`` (see :class:`~camsmooth.curves.angular_speed.OrientationInterpolant`)
    it is a polynomial of degree 10 (``4 |P'|^2``, up to ``P``'s normalisation) plus the
    quartic ``|v|^2`` of a cubic position segment. So ``g`` is interpolated at 13
    Chebyshev-Lobatto points per piece (degree 12: the polynomial's 10 and two terms that
    measure the rest), which costs no exact evaluation beyond the orientation interpolant's
    and the velocities at the nodes, and a speed is then a polynomial and a square root. The
    interpolant's top two coefficients measure what is not polynomial; a piece where they
    exceed ``rtol`` of its largest ``g`` is halved (at most ``max_splits`` times).

    ``orientation(t) -> (M, 4)`` and ``velocity(t) -> (M, 3)`` are the exact curves at
    times inside the knots. What the curves know per knot segment saves evaluating them:
    ``segments`` (:class:`~camsmooth.curves.segment_data.SegmentOrientations`) gives the
    orientation interpolant its data on the knot segments, and ``velocities``
    (:class:`~camsmooth.curves.segment_data.SegmentVelocities`) the velocity on each as a
    polynomial. With them, a segment whose first pieces pass is done in one blocked pass
    (see the module docstring).

    Attributes: ``breaks (P + 1,)`` the pieces' bounds, ``by_degree (G_DEGREE + 1, P)`` the
    Chebyshev series of ``g`` on each piece (``x`` in ``[-1, 1]`` across it), one row per
    degree, and ``scale (P,)`` its ``dx/dt``.
    """

    def __init__(
        self,
        mode: str,
        knots: Array,
        orientation: Callable[[Array], Array],
        velocity: Callable[[Array], Array],
        length_scale: float = 1.0,
        rtol: float = 1e-9,
        max_splits: int = 12,
        segments: SegmentOrientations | None = None,
        velocities: SegmentVelocities | None = None,
    ) -> None:
        if mode not in SPEED_MODES:
            raise CamsmoothError(f"unknown speed mode {mode!r}; choose one of {', '.join(SPEED_MODES)}")
        knots = np.asarray(knots, dtype=np.float64)
        self._knots = knots
        self._orientation = None if mode == "position" else orientation
        self._segments = None if mode == "position" else segments
        self._velocity = None if mode == "rotation" else velocity
        self._velocities = None if mode == "rotation" else velocities
        self._weight = float(length_scale) ** 2 if mode == "both" else 1.0
        blocked = (self._orientation is None or segments is not None) and (
            self._velocity is None or velocities is not None
        )
        if blocked:
            room, ok, oriented = self._on_segments(rtol)
            slow = np.flatnonzero(~ok)
        else:
            slow = np.arange(len(knots) - 1)
        if blocked and len(slow):
            s_lo, s_coef = self._slow_pieces(slow, oriented[slow], rtol, max_splits)
            lo, self.by_degree = merge_columns(room, knots[:-1], ok, s_lo, s_coef)
        elif blocked:
            lo, self.by_degree = knots[:-1], leading_columns(room, len(ok))
        else:
            hermite = None
            if self._orientation is not None and self._segments is not None:
                hermite, sound = self._segments.at(slow)
                if not sound.all():  # (midpoints of nearly opposite points)
                    hermite = None
            lo, s_coef = self._refined(knots[:-1], knots[1:], hermite, rtol, max_splits)
            self.by_degree = np.ascontiguousarray(s_coef.T)
        self.breaks = np.append(lo, knots[-1])
        self.scale = 2.0 / np.diff(self.breaks)
        self._segments = self._orientation = None  # only needed to build the pieces

    def __len__(self) -> int:
        return len(self.scale)

    def __call__(self, t: Array) -> Array:
        """``sigma`` at times ``t`` (inside the knots): rad/s, m/s, or m/s for ``both``."""
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        out = np.empty(len(t))
        for a in range(0, len(t), CHUNK):
            tc = t[a : a + CHUNK]
            i = np.clip(np.searchsorted(self.breaks, tc, side="right") - 1, 0, len(self) - 1)
            x = np.clip((tc - self.breaks[i]) * self.scale[i] - 1.0, -1.0, 1.0)
            out[a : a + CHUNK] = clenshaw(np.take(self.by_degree, i, axis=1), x)
        return np.sqrt(np.maximum(out, 0.0, out=out), out=out)

    def _on_segments(self, rtol: float) -> tuple[Array, Array, Array]:
        """``g``'s series on every knot segment as one piece, in the first ``N - 1`` columns of
        ``(G_DEGREE + 1, 2 (N - 1))`` (the rest room for the refined pieces, see
        :func:`~camsmooth.curves.chebyshev.merge_columns`), and which segments pass both
        checks (the orientation's Hermite interpolant, ``g``'s tail) and which the first
        (``True`` without orientation data), block by block, component first."""
        knots = self._knots
        h = np.diff(knots)
        n = len(h)
        room = np.empty((G_DEGREE + 1, 2 * n))
        by_degree = room[:, :n]
        oriented = np.ones(n, dtype=bool)
        ok = np.empty(n, dtype=bool)
        for s in range(0, n, BLOCK):
            e = min(s + BLOCK, n)
            coef = by_degree[:, s:e]
            if self._segments is not None:
                nodes, sound = self._segments.at(slice(s, e))
                w2, fits = hermite_omega_squared(nodes, h[s:e], self._weight)
                oriented[s:e] = fits & sound
                np.matmul(_G_TO_COEF, w2, out=coef)
            else:
                coef[:] = 0.0
            if self._velocities is not None:  # a quartic: exact in five terms
                coef[:5] += _segment_speed_squared(self._velocities.chebyshev_at(slice(s, e)))
            ok[s:e] = oriented[s:e] & _tail_passes(coef, rtol)
        return room, ok, oriented

    def _slow_pieces(
        self, which: Array, oriented: Array, rtol: float, max_splits: int
    ) -> tuple[Array, Array]:
        """Pieces of the knot segments ``which`` (sorted indices), whose first try failed,
        ``oriented`` where only ``g``'s tail did: their starts ``(P,)`` and ``g``'s series
        ``(G_DEGREE + 1, P)``, sorted. A segment whose orientation interpolant failed is
        halved (:meth:`_halved`); one whose ``g`` alone did keeps its interpolant, and ``g``
        is halved (:meth:`_refined`: a rest, whose ``g`` is rounding noise, stays one piece)."""
        knots = self._knots
        starts, series = [], []
        if not oriented.all():
            lo, coef = self._halved(which[~oriented], rtol, max_splits)
            starts.append(lo)
            series.append(coef)
        if oriented.any():
            tail = which[oriented]
            hermite = self._segments.at(tail)[0] if self._segments is not None else None
            lo, coef = self._refined(knots[tail], knots[tail + 1], hermite, rtol, max_splits)
            starts.append(lo)
            series.append(coef.T)
        return _in_order(starts, series)

    def _halved(self, which: Array, rtol: float, max_splits: int) -> tuple[Array, Array]:
        """Pieces of the knot segments ``which`` (sorted indices), whose orientation
        interpolant failed its check or whose quarter points lost digits: their starts
        ``(P,)`` and ``g``'s series ``(G_DEGREE + 1, P)``, sorted.

        Each is halved, and halved again where a half fails, at most ``max_splits`` times
        and to at most 16 pieces a segment plus 4096; each round judges all its parts in
        one pass as :meth:`_on_segments` judges whole segments, from Hermite data computed
        exactly on the parts (:meth:`~camsmooth.curves.segment_data.SegmentOrientations.on_parts`,
        nine orientations a part)."""
        knots = self._knots
        seg = np.repeat(which, 2)
        u0 = np.tile([0.0, 0.5], len(which))
        cap = 16 * len(which) + 4096
        done_lo, done_coef = [], []
        count = 0
        for round_ in range(max(max_splits, 1)):
            start, h = knots[seg], knots[seg + 1] - knots[seg]
            width = 0.5 ** (round_ + 1)
            lo, hi = start + u0 * h, start + (u0 + width) * h
            with np.errstate(divide="ignore", invalid="ignore"):
                nodes = self._segments.on_parts(seg, u0, u0 + width)
                g, ok = hermite_omega_squared(nodes, hi - lo, self._weight)
            if self._velocities is not None:
                g += self._speed_squared_in_segments(_node_times(lo, hi)).T
            coef = _G_TO_COEF @ g
            ok &= _tail_passes(coef, rtol)
            last = round_ == max(max_splits, 1) - 1 or count + len(seg) + int(np.count_nonzero(~ok)) > cap
            if last:
                ok[:] = True  # as fine as the bounds allow: taken as they are
            done_lo.append(lo[ok])
            done_coef.append(coef[:, ok])
            count += int(np.count_nonzero(ok))
            if ok.all():
                break
            seg, u0 = np.repeat(seg[~ok], 2), np.repeat(u0[~ok], 2)
            u0[1::2] += 0.5 * width
        return _in_order(done_lo, done_coef)

    def _refined(
        self, lo: Array, hi: Array, hermite: Array | None, rtol: float, max_splits: int
    ) -> tuple[Array, Array]:
        """Pieces of the sorted, disjoint intervals ``[lo, hi]`` (each inside a knot
        segment; with ``hermite``, the nodes of
        :class:`~camsmooth.curves.segment_data.SegmentOrientations` on them, whole knot
        segments), found by adaptive halving of the orientation's interpolant and then of
        ``g``: their starts ``(P,)`` and ``g``'s series ``(P, G_DEGREE + 1)``, sorted."""
        count = len(lo)
        rotation = None
        if self._orientation is not None:
            rotation = OrientationInterpolant(lo, hi, self._orientation, hermite=hermite)
            lo, hi = rotation.lo, rotation.hi

        def fit(lo: Array, hi: Array, ends: None, round_: int) -> tuple[Array, Array, None]:
            g = self._squared_at_nodes(lo, hi, rotation, on_pieces=round_ == 0)
            coef = g @ _G_TO_COEF.T
            tail = np.abs(coef[:, -2:]).max(axis=1)
            return tail <= rtol * np.abs(g).max(axis=1) + _G_TINY, coef, None

        c_lo, _, coef, _ = refine(lo, hi, None, fit, max_splits, 16 * count + 4096)
        return c_lo, coef

    def _squared_at_nodes(
        self, lo: Array, hi: Array, rotation: OrientationInterpolant | None, on_pieces: bool
    ) -> Array:
        """``g`` at the ``G_DEGREE + 1`` Lobatto nodes of each ``[lo, hi]``, ``(C, G_DEGREE + 1)``.
        ``on_pieces``: the intervals are the orientation's pieces, whose nodes are fixed linear maps of
        the piece's coefficients (no search, no gather)."""
        g = np.zeros((len(lo), G_DEGREE + 1))
        step = max(1, CHUNK // (G_DEGREE + 1))
        for a in range(0, len(lo), step):
            t = _node_times(lo[a : a + step], hi[a : a + step])
            if self._velocities is not None:
                g[a : a + step] = self._speed_squared_in_segments(t)
            elif self._velocity is not None:
                v = np.asarray(self._velocity(t.reshape(-1)), dtype=np.float64)
                g[a : a + step] = np.einsum("ij,ij->i", v, v).reshape(t.shape)
            if rotation is not None:
                on = slice(a, a + step)
                w2 = rotation.omega_squared_on_pieces(on) if on_pieces else rotation.omega_squared(t)
                g[a : a + step] += self._weight * w2
        return g

    def _speed_squared_in_segments(self, t: Array) -> Array:
        """``|v|^2`` at the times ``t (P, K)`` of intervals (each inside one knot segment), from
        the velocity's polynomial on the segment: one segment search per interval, not per time."""
        knots = self._knots
        seg = np.clip(np.searchsorted(knots, 0.5 * (t[:, 0] + t[:, -1]), side="right") - 1, 0, len(knots) - 2)
        u = np.clip((t - knots[seg, None]) / (knots[seg + 1] - knots[seg])[:, None], 0.0, 1.0)
        c = self._velocities.at(seg)  # (3, 3, P): constant, linear, quadratic term of v
        out = np.zeros(t.shape)
        for k in range(3):
            vk = c[2, k, :, None] * u
            vk += c[1, k, :, None]
            vk *= u
            vk += c[0, k, :, None]
            out += vk * vk
        return out


def _segment_speed_squared(a: Array) -> Array:
    """The Chebyshev series of ``|v|^2`` (m^2/s^2) on whole knot segments (``x`` in ``[-1, 1]``
    across each), ``(5, m)``, from the velocity's series ``a (3, 3, m)`` (see
    :meth:`~camsmooth.curves.segment_data.SegmentVelocities.chebyshev_at`): each coordinate's
    ``a0 + a1 T1 + a2 T2`` squared by ``T_i T_j = (T_(i+j) + T_|i-j|) / 2``. Its rounding,
    some ``eps (sum |a|)^2``, is that of any series of ``|v|^2`` (the squared speed's series
    carries it anyway)."""
    a0, a1, a2 = a  # each (coordinate, m)
    out = np.empty((5, a.shape[2]))
    out[0] = (a0 * a0 + 0.5 * (a1 * a1 + a2 * a2)).sum(axis=0)
    out[1] = (a1 * (2.0 * a0 + a2)).sum(axis=0)
    out[2] = (2.0 * a0 * a2 + 0.5 * a1 * a1).sum(axis=0)
    out[3] = (a1 * a2).sum(axis=0)
    out[4] = 0.5 * (a2 * a2).sum(axis=0)
    return out


def _tail_passes(coef: Array, rtol: float) -> Array:
    """Which series of ``g`` (``(G_DEGREE + 1, m)``, by degree) are polynomial enough: the
    top two terms within ``rtol`` of the sum of all (a bound on the largest ``|g|``)."""
    tail = np.maximum(np.abs(coef[-1]), np.abs(coef[-2]))
    return tail <= rtol * np.abs(coef).sum(axis=0) + _G_TINY


def _node_times(lo: Array, hi: Array) -> Array:
    """The times ``(C, G_DEGREE + 1)`` of ``g``'s Lobatto nodes on each ``[lo, hi]``, the
    ends exactly ``lo`` and ``hi``."""
    t = 0.5 * (lo + hi)[:, None] + 0.5 * (hi - lo)[:, None] * _G_NODES[None, :]
    t[:, 0], t[:, -1] = lo, hi
    return t


def _in_order(starts: list[Array], series: list[Array]) -> tuple[Array, Array]:
    """Sets of pieces, their starts and ``g``'s series ``(G_DEGREE + 1, P)`` each, as one
    set sorted by start."""
    lo = np.concatenate(starts)
    order = np.argsort(lo, kind="stable")
    return lo[order], np.concatenate(series, axis=1)[:, order]


# Fixed maps of the squared speed's degree, made once.
_G_NODES = lobatto_nodes(G_DEGREE)
_G_TO_COEF = values_to_coefficients(G_DEGREE)
