"""Constant-speed re-timing: the paper's open question of arc-length parameterisation.

The path's speed ``sigma(t)`` is one of

* ``rotation``: ``|omega|`` (rad/s), the angular speed;
* ``position``: ``|v|`` (m/s);
* ``both``: ``sqrt(|v|^2 + (L |omega|)^2)`` with a length scale ``L`` (metres per radian).

Two stages, each O(keys) in time and memory:

* :class:`PathSpeed` makes ``sigma`` cheap to evaluate: ``sigma^2`` (no square-root dips,
  unlike ``sigma``; nearly a polynomial on a knot segment) is interpolated per segment from
  an interpolant of the orientation (the Hermite interpolant of what a spherical Bezier
  segment gives without trigonometry: keys, end derivatives and geodesic midpoints; else 5
  exact orientations per segment) and exact velocities.
* :class:`ArcLengthTable` replaces ``sigma`` on cells of the knot segments by Chebyshev
  interpolants ``p`` (degree 16, at Chebyshev-Lobatto points) and integrates them exactly,
  so the arc length ``S(t)`` is a polynomial on each cell and re-timing solves ``S(t) = s``
  there (safeguarded Newton). The re-timed speed is then ``sigma / p``: a relative error of
  the interpolant is that relative error of the re-timed speed, and nothing else is. So
  that is what is refined for: the speed is computed at the 33 Lobatto points of degree 32,
  the degree-16 interpolant on the even ones (the one kept) is compared with the speed at
  the odd ones between (measured, not assumed), and a cell is halved while it misses by
  more than ``rtol`` (1e-4, ten times inside the promised 0.1 percent). Only failing cells
  are evaluated again, speeds are computed over sorted times in chunks of 32768 (on a
  :class:`PathSpeed`'s pieces, from its squared speed's series rebased onto each cell: a
  matrix product and a square root), and a cell keeps 18 numbers. A knot segment of a
  noisy 300 Hz path needs one to two cells.

An optional ease (a fraction of the duration at each end) turns the constant speed into a
smooth trapezoid: speed ramps up with a smoothstep, holds, and ramps down to rest.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.polynomial import chebyshev as cheb
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError

Array = NDArray[np.float64]

MODES = ("rotation", "position", "both")

_DEGREE = 16  # Chebyshev-Lobatto degree of the speed on a cell (even: the check nests in it)
_CHUNK = 1 << 15  # speeds, and re-timed frames, are computed this many at a time
# A cell whose miss, over its duration, is worth less than rtol * _FLOOR of the whole arc
# length passes without meeting rtol relative: rests and rounding noise have no relative
# accuracy to meet, and a frame of more than _FLOOR of the length (under a billion frames)
# still gets its arc within about rtol.
_FLOOR = 1e-9
_NEWTON_STEPS = 100  # bisection halves the bracket when Newton would leave it: 60 reach eps


def _lobatto(n: int) -> Array:
    """``n + 1`` Chebyshev-Lobatto points in ``[-1, 1]``, ascending, ends included."""
    x = -np.cos(np.pi * np.arange(n + 1) / n)
    x[0], x[-1] = -1.0, 1.0
    if n % 2 == 0:
        x[n // 2] = 0.0
    return x


def _values_to_coefficients(n: int) -> Array:
    """``(n + 1, n + 1)`` matrix: values at :func:`_lobatto` points -> Chebyshev coefficients
    of the interpolant (the discrete cosine transform, written out)."""
    x = _lobatto(n)
    T = np.cos(np.outer(np.arange(n + 1), np.arccos(x)))  # T[k, j] = T_k(x_j)
    w = np.full(n + 1, 2.0 / n)
    w[[0, -1]] /= 2.0
    A = T * w[None, :]
    A[[0, -1]] /= 2.0
    return A


def _nested_check(n: int) -> Array:
    """``(n/2, n + 1)``: values at the :func:`_lobatto` nodes -> the miss of the degree-``n/2``
    interpolant on the even nodes at each odd node."""
    x = _lobatto(n)
    T_odd = np.cos(np.outer(np.arange(n // 2 + 1), np.arccos(x[1::2])))
    check = np.zeros((n // 2, n + 1))
    check[:, 1::2] = np.eye(n // 2)
    check[:, ::2] -= T_odd.T @ _values_to_coefficients(n // 2)
    return check


def _operators(m: int, n: int) -> tuple[Array, Array, Array, Array]:
    """Linear maps used on every cell, for the kept degree ``n``:

    * ``check (m/2, m + 1)``: values at the degree-``m`` nodes -> the miss of the
      degree-``m/2`` interpolant on the even nodes at each odd node;
    * ``integral (n + 2, n + 1)``: values -> Chebyshev coefficients of ``Q(x) = int_-1^x p``;
    * ``derivative (n + 1, n + 2)``: coefficients of ``Q`` -> those of ``p = Q'``;
    * ``weights (n + 1,)``: values -> ``Q(1)`` (Clenshaw-Curtis weights).
    """
    check = _nested_check(m)
    integral = cheb.chebint(_values_to_coefficients(n), lbnd=-1.0, axis=0)
    derivative = cheb.chebder(np.eye(n + 2), axis=0)
    return check, integral, derivative, integral.sum(axis=0)


# The speed is computed at the Lobatto points of degree 2 * _DEGREE: the even ones are the
# kept interpolant's nodes, the odd ones (between them) check it.
_CHECK, _INTEGRAL, _DERIVATIVE, _WEIGHTS = _operators(2 * _DEGREE, _DEGREE)
_X = _lobatto(2 * _DEGREE)


class ArcLengthTable:
    """Cumulative arc length ``s`` at cell boundaries ``t`` and its inverse ``t(s)``.

    ``speed(t) -> (M,)`` must be exact and non-negative (it is called with sorted times, a
    chunk at a time); ``knots`` are the curve's key times (the speed is smooth between
    them). Cells start as ``per_segment`` equal parts of each knot segment (of each of the
    speed's pieces, for a :class:`PathSpeed` on these knots) and are halved,
    at most ``max_rounds`` times, while the interpolated speed misses the exact one by more
    than ``rtol`` relative (see the module docstring), unless the miss is worth less than
    ``rtol * 1e-9`` of the whole arc length over the cell (speeds at rest, rounding noise).
    The table holds at most ``max_cells`` cells (default 16 per segment plus 4096), which
    bounds time and memory to O(keys) whatever the speed; cells left coarser by that cap or
    by ``max_rounds`` are counted in ``unresolved`` (with a warning).

    Attributes: ``t (C + 1,)`` cell boundaries, ``s (C + 1,)`` arc length there,
    ``node_speed (C + 1,)`` the speed there, ``cells`` (C), ``coefficients (C, 18)``
    the Chebyshev series of ``Q`` per cell: arc length ``(t_hi - t_lo) / 2 * Q(x)`` from
    the cell's start to ``x`` in ``[-1, 1]`` across it.
    """

    def __init__(
        self,
        knots: Array,
        speed: Callable[[Array], Array],
        per_segment: int = 1,
        rtol: float = 1e-4,
        max_rounds: int = 40,
        max_cells: int | None = None,
    ) -> None:
        knots = np.asarray(knots, dtype=np.float64)
        cap = 16 * per_segment * (len(knots) - 1) + 4096 if max_cells is None else int(max_cells)
        floor = [0.0]

        def judge(f: Array, lo: Array, hi: Array, round_: int) -> tuple[Array, Array]:
            """Accept cells by their speeds ``f`` at the nodes ``_X``; the kept ``Q``."""
            h = hi - lo
            kept = f[:, ::2]
            if round_ == 0:  # a tiny fraction of the whole length, from the first pass
                floor[0] = rtol * _FLOOR * float(np.sum(0.5 * h * (kept @ _WEIGHTS)))
            miss = np.abs(f @ _CHECK.T)
            ok = np.all(miss <= rtol * f[:, 1::2], axis=1) | (miss.max(axis=1) * h <= floor[0])
            # and no halving where the halves would not be representable (a few ulps wide)
            ok |= h <= 64 * np.finfo(np.float64).eps * np.maximum(np.abs(lo), np.abs(hi))
            return ok, kept @ _INTEGRAL.T

        if isinstance(speed, PathSpeed) and np.isin(knots, speed.breaks).all() and (
            speed.breaks[0] == knots[0] and speed.breaks[-1] == knots[-1]
        ):
            # Cells are parts of the speed's pieces, each with the Chebyshev series of the
            # squared speed rebased onto it: the speeds at the nodes are one matrix product
            # and a square root, and a halved cell's halves get theirs by two more.
            coef = speed.coefficients
            if per_segment > 1:
                parts = [coef @ _rebase(k / per_segment, (k + 1) / per_segment).T for k in range(per_segment)]
                coef = np.stack(parts, axis=1).reshape(-1, _G_DEGREE + 1)
            lo, hi = _parts(speed.breaks, per_segment)
            cap = max(cap, len(lo))

            def fit(lo: Array, hi: Array, coef: Array, round_: int) -> tuple[Array, Array, Array]:
                f = coef @ _G_AT_X.T
                np.sqrt(np.maximum(f, 0.0, out=f), out=f)
                return (*judge(f, lo, hi, round_), coef)

            c_lo, c_hi, self.coefficients, self.unresolved = _refine(
                lo, hi, coef, fit, max_rounds, cap, split=_split_series
            )
        else:
            lo, hi = _parts(knots, per_segment)
            cap = max(cap, len(lo))
            bounds = _speeds(speed, np.append(lo, knots[-1]))

            def fit(lo: Array, hi: Array, ends: tuple[Array, Array], round_: int) -> tuple[Array, ...]:
                f = _node_speeds(speed, lo, hi, *ends, knots[0], knots[-1])
                return (*judge(f, lo, hi, round_), f)

            c_lo, c_hi, self.coefficients, self.unresolved = _refine(
                lo, hi, (bounds[:-1], bounds[1:]), fit, max_rounds, cap
            )
        if self.unresolved:
            warnings.warn(
                f"constant speed: {self.unresolved} of {len(c_lo)} arc-length cells are coarser than "
                f"rtol={rtol:g} (at the {cap}-cell or {max_rounds}-halving limit)",
                stacklevel=3,
            )
        ds = np.maximum(0.5 * (c_hi - c_lo) * self.coefficients.sum(axis=1), 0.0)  # Q(1): the sum
        self.t = np.append(c_lo, knots[-1])
        self.s = np.concatenate([[0.0], np.cumsum(ds)])
        p_end = self.coefficients @ _DERIVATIVE.T  # p at x = -1 (first cell) and x = 1 (all)
        self.node_speed = np.append(p_end[:1] @ (-1.0) ** np.arange(_DEGREE + 1), p_end.sum(axis=1))
        self.node_speed = np.maximum(self.node_speed, 0.0)
        self.cells = len(c_lo)

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def time_at(self, s: Array) -> Array:
        """Times ``t`` where the arc length reaches ``s`` (clipped to ``[0, length]``).

        Non-decreasing in ``s``; ``s = 0`` gives the first knot and ``s = length`` the last,
        exactly. The arc length of a rest (a stretch of zero speed) maps to the rest's end.
        """
        s = np.asarray(s, dtype=np.float64)
        flat = np.clip(s.reshape(-1), 0.0, self.length)
        out = np.empty_like(flat)
        for a in range(0, len(flat), _CHUNK):
            out[a : a + _CHUNK] = self._solve(flat[a : a + _CHUNK])
        # Rounding can put two nearly equal arc lengths' times a few ulps out of order.
        if len(flat) > 1:
            if bool(np.all(flat[1:] >= flat[:-1])):
                np.maximum.accumulate(out, out=out)
            else:
                order = np.argsort(flat, kind="stable")
                out[order] = np.maximum.accumulate(out[order])
        out[flat <= 0.0] = self.t[0]
        out[flat >= self.length] = self.t[-1]
        return out.reshape(s.shape)

    def _solve(self, s: Array) -> Array:
        """``t`` with ``S(t) = s`` for one chunk: the cell by binary search, then Newton on
        that cell's polynomial ``Q``, kept inside a bracket by bisection. An arc length within
        rounding (8 ulps of the length) below a cell's start counts as that cell's: the arc
        of a rest then maps to the rest's end, whichever way the sums rounded."""
        near = 8.0 * np.finfo(np.float64).eps * self.length
        i = np.clip(np.searchsorted(self.s, s + near, side="right") - 1, 0, self.cells - 1)
        lo, hi = self.t[i], self.t[i + 1]
        half = 0.5 * (hi - lo)
        qc = self.coefficients[i]
        qend = qc.sum(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(half > 0, (s - self.s[i]) / half, 0.0)
        r = np.clip(r, 0.0, np.maximum(qend, 0.0))
        # First guess: the monotone cubic through the cell's ends, with the exact slopes.
        x = _hermite_inverse(r, qend, np.full_like(r, 2.0), self.node_speed[i], self.node_speed[i + 1]) - 1.0
        x = np.clip(x, -1.0, 1.0)
        moving = np.flatnonzero(qend > 0)
        _newton(qc[moving], r[moving], qend[moving], x, moving)
        t = np.clip(lo + half * (x + 1.0), lo, hi)
        return np.where(x >= 1.0, hi, t)


def _refine(
    lo: Array,
    hi: Array,
    ends: tuple[Array, Array] | None,
    fit: Callable[..., tuple[Array, Array, Array | None]],
    max_rounds: int,
    cap: int,
    split: Callable[[Array], Any] | None = None,
) -> tuple[Array, Array, Array, int]:
    """Halve the sorted, adjacent intervals ``[lo, hi]`` until ``fit`` accepts them all.

    ``fit(lo, hi, ends, round) -> (ok, kept, nodes)`` judges intervals of one round: ``ok``
    which to accept, ``kept (C, ...)`` what to keep of each, and ``nodes (C, n + 1, ...)``
    its values at the Lobatto nodes, whose ends and middle are the halves' ends (``ends``
    of the next round; ``None`` where ``fit`` takes no ends), or, with ``split``, what
    ``split(nodes[rejected])`` makes of them for the halves (interleaved as :func:`_halves`).
    Halving stops after ``max_rounds`` and before the intervals would number more than
    ``cap``; what is then still rejected is accepted too, and counted. Returns the accepted
    intervals sorted,
    ``lo``, ``hi`` and ``kept``, and that count.
    """
    parts: list[tuple[Array, Array, Array]] = []
    kept = 0
    unresolved = 0
    for round_ in range(max_rounds + 1):
        ok, keep, nodes = fit(lo, hi, ends, round_)
        bad = ~ok
        if round_ == max_rounds or kept + len(lo) + int(np.count_nonzero(bad)) > cap:
            unresolved = int(np.count_nonzero(bad))
            bad[:] = False
        parts.append((lo[~bad], hi[~bad], keep[~bad]))
        kept += len(parts[-1][0])
        if not bad.any():
            break
        lo, hi = _halves(lo[bad], hi[bad])
        if split is not None:
            ends = split(nodes[bad])
        elif nodes is not None:
            n = nodes.shape[1] - 1
            ends = _halves(nodes[bad, 0], nodes[bad, n], nodes[bad, n // 2])
    c_lo, c_hi, c_keep = (np.concatenate(p) for p in zip(*parts))
    del parts
    order = np.argsort(c_lo, kind="stable")
    return c_lo[order], c_hi[order], c_keep[order], unresolved


def _halves(lo: Array, hi: Array, mid: Array | None = None) -> tuple[Array, Array]:
    """Starts and ends of the halves of intervals ``[lo, hi]`` (or of values at their ends
    and middles ``mid``), interleaved so that sorted intervals give sorted halves."""
    mid = 0.5 * (lo + hi) if mid is None else mid
    shape = (-1, *lo.shape[1:])
    return np.stack([lo, mid], axis=1).reshape(shape), np.stack([mid, hi], axis=1).reshape(shape)


def _parts(knots: Array, per_segment: int) -> tuple[Array, Array]:
    """Starts and ends of ``per_segment`` equal parts of each knot segment, in order."""
    frac = np.arange(per_segment) / per_segment
    lo = (knots[:-1, None] + np.diff(knots)[:, None] * frac[None, :]).reshape(-1)
    return lo, np.append(lo[1:], knots[-1])


def _rebase(a: float, b: float) -> Array:
    """``(G + 1, G + 1)``: Chebyshev coefficients (degree ``_G_DEGREE``) on ``[-1, 1]`` -> those
    of the same polynomial on the part from fraction ``a`` to ``b`` of it, as the new
    ``[-1, 1]`` (exact: the polynomial is interpolated at as many points as it has terms)."""
    x = -1.0 + 2.0 * (a + (b - a) * 0.5 * (_lobatto(_G_DEGREE) + 1.0))
    T, _ = _chebyshev_basis(x, _G_DEGREE)
    return _values_to_coefficients(_G_DEGREE) @ T


def _split_series(coef: Array) -> Array:
    """The squared speed's series on the halves of cells, ``(2 C, G + 1)``, interleaved."""
    return np.stack([coef @ _G_HALVES[0].T, coef @ _G_HALVES[1].T], axis=1).reshape(-1, coef.shape[1])


def _speeds(speed: Callable[[Array], Array], t: Array) -> Array:
    """``speed`` at sorted times ``t``, a chunk at a time, clipped at zero."""
    out = np.empty(len(t))
    for a in range(0, len(t), _CHUNK):
        out[a : a + _CHUNK] = np.asarray(speed(t[a : a + _CHUNK]), dtype=np.float64).reshape(-1)
    return np.maximum(out, 0.0, out=out)


def _node_speeds(
    speed: Callable[[Array], Array], lo: Array, hi: Array, f_lo: Array, f_hi: Array, t0: float, t1: float
) -> Array:
    """Speeds ``(C, 2 DEGREE + 1)`` at every cell's Lobatto nodes ``_X``: the ends given, the
    inner nodes computed over sorted times in chunks (cells are sorted and disjoint)."""
    n = len(_X) - 1
    out = np.empty((len(lo), n + 1))
    out[:, 0], out[:, -1] = f_lo, f_hi
    step = max(1, _CHUNK // (n - 1))
    inner = _X[1:-1]
    for a in range(0, len(lo), step):
        cl, ch = lo[a : a + step], hi[a : a + step]
        t = np.clip(0.5 * (cl + ch)[:, None] + 0.5 * (ch - cl)[:, None] * inner[None, :], t0, t1)
        out[a : a + step, 1:-1] = np.asarray(speed(t.reshape(-1)), dtype=np.float64).reshape(t.shape)
    np.maximum(out, 0.0, out=out)
    return out


_Q_DEGREE = 6  # Chebyshev-Lobatto degree of the orientation on a piece
_G_DEGREE = 16  # of the squared speed: |P'|^2 has degree 10, over |P|^4, and |v|^2 degree 4


@dataclass(frozen=True)
class SegmentOrientations:
    """What a curve knows of its orientation on each knot segment without a general
    evaluation (a spherical Bezier: its keys, the first and last control arcs, and
    geodesic midpoints), for :class:`PathSpeed`'s orientation interpolant.

    ``keys (N, 4)``: the orientation at the knots; ``leave``, ``arrive (N - 1, 4)``: ``dq/dt``
    (1/s) where each segment leaves its first knot and reaches its second; ``inner
    (N - 1, 3, 4)``: the orientation a quarter, half and three quarters of the way through
    each segment (in time). All exact, up to rounding.
    """

    keys: Array
    leave: Array
    arrive: Array
    inner: Array


class PathSpeed:
    """A pose path's speed for arc-length tables: ``sigma = sqrt(g)``, where the squared
    speed ``g = |v|^2 + (L |omega|)^2`` (or one of its terms) is a piecewise polynomial.

    The speed itself has square-root dips wherever the motion nearly reverses, which take
    many cells to integrate; its square does not, and on each piece of the orientation's
    interpolant ``P`` (see :class:`_OrientationInterpolant`) it is a polynomial of degree
    10 (``4 |P'|^2``, up to ``P``'s normalisation) plus the quartic ``|v|^2`` of a cubic
    position segment. So ``g`` is interpolated at 17 Chebyshev-Lobatto points per piece,
    which costs no exact evaluation beyond the orientation interpolant's and the
    velocities at the nodes, and a speed is then a polynomial and a square root. The
    interpolant's top two coefficients measure what is not polynomial; a piece where they
    exceed ``rtol`` of its largest ``g`` is halved (at most ``max_splits`` times).

    ``orientation(t) -> (M, 4)`` and ``velocity(t) -> (M, 3)`` are the exact curves at
    times inside the knots. What the curves know per knot segment saves evaluating them:
    ``segments`` (:class:`SegmentOrientations`) gives the orientation interpolant its data
    on the knot segments, and ``velocity_polynomials (N - 1, 3, 3)`` the velocity (m/s) on
    each as monomial coefficients in the segment's parameter ``u`` in [0, 1] (constant,
    linear, quadratic term of each coordinate), used on pieces inside one segment.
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
        velocity_polynomials: Array | None = None,
    ) -> None:
        if mode not in MODES:
            raise CamsmoothError(f"unknown speed mode {mode!r}; choose one of {', '.join(MODES)}")
        knots = np.asarray(knots, dtype=np.float64)
        self._velocity = None if mode == "rotation" else velocity
        self._knots = knots
        self._velocity_polynomials = None if mode == "rotation" else velocity_polynomials
        self._weight = float(length_scale) ** 2 if mode == "both" else 1.0
        self._rotation = (None if mode == "position"
                          else _OrientationInterpolant(knots, orientation, segments=segments))
        breaks = knots if self._rotation is None else self._rotation.breaks
        lo, hi = breaks[:-1], breaks[1:]
        to_coef = _values_to_coefficients(_G_DEGREE)

        def fit(lo: Array, hi: Array, ends: None, round_: int) -> tuple[Array, Array, None]:
            g = self._squared_at_nodes(lo, hi, on_pieces=round_ == 0)
            coef = g @ to_coef.T
            tail = np.abs(coef[:, -2:]).max(axis=1)
            return tail <= rtol * np.abs(g).max(axis=1) + 64 * np.finfo(np.float64).tiny, coef, None

        c_lo, _, self.coefficients, _ = _refine(lo, hi, None, fit, max_splits, 16 * (len(knots) - 1) + 4096)
        self.breaks = np.append(c_lo, knots[-1])  # coefficients (P, 17)
        self._by_degree = np.ascontiguousarray(self.coefficients.T)
        self.scale = 2.0 / np.diff(self.breaks)
        self._rotation = None  # only needed to build the pieces

    def __len__(self) -> int:
        return len(self.scale)

    def __call__(self, t: Array) -> Array:
        """``sigma`` at times ``t`` (inside the knots): rad/s, m/s, or m/s for ``both``."""
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        out = np.empty(len(t))
        for a in range(0, len(t), _CHUNK):
            tc = t[a : a + _CHUNK]
            i = np.clip(np.searchsorted(self.breaks, tc, side="right") - 1, 0, len(self) - 1)
            x = np.clip((tc - self.breaks[i]) * self.scale[i] - 1.0, -1.0, 1.0)
            out[a : a + _CHUNK] = _clenshaw(np.take(self._by_degree, i, axis=1), x)
        return np.sqrt(np.maximum(out, 0.0, out=out), out=out)

    def at_nodes(self, lo: Array, hi: Array, x: Array, t0: float, t1: float) -> Array:
        """``sigma`` at the points ``x`` (in ``[-1, 1]``) of each interval ``[lo, hi]``,
        ``(C, len(x))``: the same values as calling this speed at those times (clipped to
        ``[t0, t1]``), but an interval inside one piece finds its piece once, and one that
        is a whole piece takes its values as one matrix product."""
        mid = 0.5 * (lo + hi)
        i = np.clip(np.searchsorted(self.breaks, mid, side="right") - 1, 0, len(self) - 1)
        b_lo, b_hi = self.breaks[i], self.breaks[i + 1]
        out = np.empty((len(lo), len(x)))
        whole = (lo == b_lo) & (hi == b_hi)
        if whole.any():
            T = np.cos(np.outer(np.arccos(np.clip(x, -1.0, 1.0)), np.arange(_G_DEGREE + 1)))
            out[whole] = self.coefficients[i[whole]] @ T.T
        part = ~whole & (lo >= b_lo) & (hi <= b_hi)
        if part.any():
            j = i[part]
            scale = self.scale[j]
            xs = (mid[part] - self.breaks[j]) * scale - 1.0
            xs = np.clip(xs[:, None] + (0.5 * (hi[part] - lo[part]) * scale)[:, None] * x[None, :], -1.0, 1.0)
            out[part] = _clenshaw(self._by_degree[:, j, None], xs)
        across = ~(whole | part)  # an interval over several pieces: time by time
        if across.any():
            c_lo, c_hi = lo[across, None], hi[across, None]
            t = np.clip(0.5 * (c_lo + c_hi) + 0.5 * (c_hi - c_lo) * x[None, :], t0, t1)
            sq = self(t.reshape(-1)).reshape(t.shape)
            out[across] = sq * sq
        return np.sqrt(np.maximum(out, 0.0, out=out), out=out)

    def _squared_at_nodes(self, lo: Array, hi: Array, on_pieces: bool) -> Array:
        """``g`` at the 17 Lobatto nodes of each ``[lo, hi]``, ``(C, 17)``. ``on_pieces``:
        the intervals are the orientation's pieces, whose nodes are fixed linear maps of
        the piece's coefficients (no search, no gather)."""
        x = _lobatto(_G_DEGREE)
        g = np.zeros((len(lo), _G_DEGREE + 1))
        step = max(1, _CHUNK // (_G_DEGREE + 1))
        for a in range(0, len(lo), step):
            cl, ch = lo[a : a + step, None], hi[a : a + step, None]
            t = 0.5 * (cl + ch) + 0.5 * (ch - cl) * x[None, :]
            t[:, 0], t[:, -1] = cl[:, 0], ch[:, 0]
            if self._velocity is not None and on_pieces and self._velocity_polynomials is not None:
                g[a : a + step] = self._speed_squared_on_pieces(t)
            elif self._velocity is not None:
                v = np.asarray(self._velocity(t.reshape(-1)), dtype=np.float64)
                g[a : a + step] = np.einsum("ij,ij->i", v, v).reshape(t.shape)
            if self._rotation is not None:
                rot = self._rotation
                w2 = rot.omega_squared_on_pieces(slice(a, a + step)) if on_pieces else rot.omega_squared(t)
                g[a : a + step] += self._weight * w2
        return g

    def _speed_squared_on_pieces(self, t: Array) -> Array:
        """``|v|^2`` at the times ``t (P, K)`` of pieces (each inside one knot segment), from
        the velocity's polynomial on the segment: one segment search per piece, not per time."""
        knots = self._knots
        seg = np.clip(np.searchsorted(knots, 0.5 * (t[:, 0] + t[:, -1]), side="right") - 1, 0, len(knots) - 2)
        u = np.clip((t - knots[seg, None]) / (knots[seg + 1] - knots[seg])[:, None], 0.0, 1.0)
        c = self._velocity_polynomials[seg]  # (P, 3, 3): constant, linear, quadratic term of v
        out = np.zeros(t.shape)
        for k in range(3):
            vk = c[:, 2, None, k] * u
            vk += c[:, 1, None, k]
            vk *= u
            vk += c[:, 0, None, k]
            out += vk * vk
        return out


class _OrientationInterpolant:
    """Piecewise Chebyshev interpolant ``P`` of the orientation, for its angular speed.

    Degree 6 on each knot segment. Given ``segments`` (:class:`SegmentOrientations`: the
    orientations at the knots and at a quarter, half and three quarters of each segment,
    and ``dq/dt`` at its ends, all known without a general evaluation), ``P`` is the
    Hermite interpolant of those 5 values and 2 derivatives (inner nodes
    ``_HERMITE_INNER``); without them, the Chebyshev-Lobatto interpolant of 7 values (5
    exact orientations inside; the pose sampler's polynomial table takes some 40 per
    segment with its checks). A segment passes when a cubic misses the orientations by at
    most ``rtol`` of its rotation (plus rounding): the Lobatto cubic on every other node, at
    the nodes between, or the Hermite cubic of the end data alone, at the inner nodes, with
    ``rtol`` times the ratio of the two checks' node polynomials (``_HERMITE_SLACK``, 4: the
    same bound on the fourth derivative). One that fails is halved, and its halves take the
    Lobatto form (their middles' derivatives are not known). Kept at degree 6 the
    interpolant is far closer, and ``|omega| = 2 |vec(P' P*)| / |P|^2`` agrees with the
    exact jets to about 5e-7 relative (tested at 1e-6; the 1e-4 of the arc-length cells
    needs far less). At most ``max_splits`` halvings and 16 pieces per segment plus 4096.
    """

    def __init__(
        self,
        knots: Array,
        orientation: Callable[[Array], Array],
        rtol: float = 1e-4,
        max_splits: int = 12,
        segments: SegmentOrientations | None = None,
    ) -> None:
        ends = _curve_values(orientation, knots) if segments is None else segments.keys
        inner = _lobatto(_Q_DEGREE)[1:-1]
        check = _nested_check(_Q_DEGREE)
        to_coef = _values_to_coefficients(_Q_DEGREE)
        tiny = 64 * np.finfo(np.float64).eps

        def lobatto(lo: Array, hi: Array, ends: tuple[Array, Array]) -> tuple[Array, Array, Array]:
            f = np.empty((len(lo), _Q_DEGREE + 1, 4))
            f[:, 0], f[:, -1] = ends
            f[:, 1:-1] = _orientations(orientation, lo, hi, inner)
            miss = np.abs(_along_nodes(check, f)).max(axis=(1, 2))
            turn = np.linalg.norm(np.diff(f, axis=1), axis=2).sum(axis=1)
            return miss <= rtol * turn + tiny, _along_nodes(to_coef, f), f

        def hermite(lo: Array, hi: Array, ends: tuple[Array, Array]) -> tuple[Array, Array, Array]:
            # values at -1, the inner nodes and 1, then the x-derivatives at -1 and 1
            half = (0.5 * (hi - lo))[:, None]
            f = np.empty((len(lo), len(_HERMITE_INNER) + 4, 4))
            f[:, 0], f[:, -3] = ends
            f[:, 1:-3] = segments.inner
            f[:, -2], f[:, -1] = segments.leave * half, segments.arrive * half
            miss = np.abs(_along_nodes(_HERMITE_CHECK, f)).max(axis=(1, 2))
            values = f[:, :-2]
            turn = np.linalg.norm(np.diff(values, axis=1), axis=2).sum(axis=1)
            return miss <= _HERMITE_SLACK * rtol * turn + tiny, _along_nodes(_HERMITE_TO_COEF, f), values

        def fit(lo: Array, hi: Array, ends: tuple[Array, Array], round_: int) -> tuple[Array, Array, Array]:
            return (hermite if segments is not None and round_ == 0 else lobatto)(lo, hi, ends)

        c_lo, _, self.coefficients, _ = _refine(
            knots[:-1], knots[1:], (ends[:-1], ends[1:]), fit, max_splits, 16 * (len(knots) - 1) + 4096
        )
        self.breaks = np.append(c_lo, knots[-1])  # coefficients (P, _Q_DEGREE + 1, 4)
        self.scale = 2.0 / np.diff(self.breaks)  # dx/dt

    def omega_squared_on_pieces(self, pieces: slice) -> Array:
        """``|omega|^2`` at the 17 ``_G_DEGREE`` Lobatto nodes of the pieces, ``(P, 17)``."""
        T, dT = _chebyshev_basis(_lobatto(_G_DEGREE), _Q_DEGREE)
        c = self.coefficients[pieces].transpose(2, 0, 1)  # (4, P, _Q_DEGREE + 1): components first
        P = c @ T.T  # (4, P, 17)
        D = (c @ dT.T) * self.scale[pieces, None]
        return _omega_squared(P.reshape(4, -1).T, D.reshape(4, -1).T).reshape(P.shape[1:])

    def omega_squared(self, t: Array) -> Array:
        """``|omega|^2`` (rad^2/s^2) at times ``t`` (any shape, inside the knots)."""
        flat = t.reshape(-1)
        i = np.clip(np.searchsorted(self.breaks, flat, side="right") - 1, 0, len(self.scale) - 1)
        x = np.clip((flat - self.breaks[i]) * self.scale[i] - 1.0, -1.0, 1.0)
        T, dT = _chebyshev_basis(x, _Q_DEGREE)
        c = np.take(self.coefficients, i, axis=0)  # (M, _Q_DEGREE + 1, 4): one gather serves P and P'
        P = np.einsum("mk,mkc->mc", T, c)
        D = np.einsum("mk,mkc->mc", dT, c) * self.scale[i][:, None]
        return _omega_squared(P, D).reshape(t.shape)



def _hermite_maps(n: int, inner: Array) -> tuple[Array, Array, float]:
    """For data ``[f(-1), f(inner...), f(1), f'(-1), f'(1)]`` (``K = len(inner) + 4`` rows):

    * ``to_coef (n + 1, K)``: the Chebyshev coefficients of the degree-``n`` Hermite
      interpolant (``n + 1 = K``);
    * ``check (len(inner), K)``: the miss of the cubic Hermite interpolant of the end data
      alone at each inner node;
    * ``slack``: how much larger that miss is than the miss of the Lobatto check (the cubic
      on every other degree-6 Lobatto node, at the nodes between) for the same fourth
      derivative: the ratio of the largest node polynomials at the checked points,
      ``(x^2 - 1)^2`` against ``prod (x - x_even)``.
    """
    x = np.concatenate([[-1.0], inner, [1.0]])
    ends = np.array([-1.0, 1.0])

    def conditions(degree: int, values: Array) -> Array:
        T, _ = _chebyshev_basis(values, degree)
        _, dT = _chebyshev_basis(ends, degree)
        return np.vstack([T, dT])

    K = len(x) + 2
    to_coef = np.linalg.inv(conditions(n, x))
    cubic = np.linalg.inv(conditions(3, ends))  # data [f(-1), f(1), f'(-1), f'(1)] -> coefficients
    T_inner, _ = _chebyshev_basis(inner, 3)
    check = np.zeros((len(inner), K))
    check[:, 1 : len(x) - 1] = np.eye(len(inner))
    check[:, [0, len(x) - 1, K - 2, K - 1]] -= T_inner @ cubic
    lob = _lobatto(_Q_DEGREE)
    lobatto_node = np.prod(lob[1::2, None] - lob[None, ::2], axis=1)
    slack = float(np.abs((inner**2 - 1.0) ** 2).max() / np.abs(lobatto_node).max())
    return to_coef, check, slack


def _orientations(orientation: Callable[[Array], Array], lo: Array, hi: Array, x: Array) -> Array:
    """``orientation`` at the points ``x`` (in ``(-1, 1)``) of each interval ``[lo, hi]``,
    ``(C, len(x), 4)``, a chunk of sorted times at a time."""
    out = np.empty((len(lo), len(x), 4))
    step = max(1, _CHUNK // len(x))
    for a in range(0, len(lo), step):
        cl, ch = lo[a : a + step, None], hi[a : a + step, None]
        t = 0.5 * (cl + ch) + 0.5 * (ch - cl) * x[None, :]
        out[a : a + step] = _curve_values(orientation, t.reshape(-1)).reshape(*t.shape, 4)
    return out

def _along_nodes(M: Array, f: Array) -> Array:
    """``M (K, J)`` applied to the node axis of ``f (P, J, C)``: ``(P, K, C)``, as one
    matrix product."""
    return np.tensordot(f, M, axes=([1], [1])).transpose(0, 2, 1)


def _omega_squared(P: Array, D: Array) -> Array:
    """``|omega|^2 = 4 |vec(D conj(P))|^2 / |P|^4`` for quaternions ``P`` (not unit) and
    their time derivatives ``D``, both ``(M, 4)`` (component-first layouts are fastest)."""
    w, x, y, z = P.T
    dw, dx, dy, dz = D.T
    n2 = w * w + x * x + y * y + z * z
    vx = w * dx - dw * x + (y * dz - z * dy)
    vy = w * dy - dw * y + (z * dx - x * dz)
    vz = w * dz - dw * z + (x * dy - y * dx)
    return 4.0 * (vx * vx + vy * vy + vz * vz) / (n2 * n2)


def _chebyshev_basis(x: Array, n: int) -> tuple[Array, Array]:
    """``T_k(x)`` and ``T_k'(x) = k U_{k-1}(x)`` for ``k = 0..n``, each ``(M, n + 1)``."""
    T = np.empty((n + 1, len(x)))
    U = np.empty((n + 1, len(x)))  # U[k] = U_{k-1}, U[0] unused
    T[0], T[1] = 1.0, x
    U[0], U[1] = 0.0, 1.0
    x2 = 2.0 * x
    if n >= 2:
        U[2] = x2
    for k in range(2, n + 1):
        np.multiply(x2, T[k - 1], out=T[k])
        T[k] -= T[k - 2]
        if k >= 3:
            np.multiply(x2, U[k - 1], out=U[k])
            U[k] -= U[k - 2]
    U *= np.arange(n + 1)[:, None]
    return T.T, U.T


def _curve_values(curve: Callable[[Array], Array], t: Array) -> Array:
    """``curve`` at times ``t``, a chunk at a time."""
    out = np.empty((len(t), 4))
    for a in range(0, len(t), _CHUNK):
        out[a : a + _CHUNK] = curve(t[a : a + _CHUNK])
    return out


def _clenshaw(c: Array, x: Array) -> Array:
    """Chebyshev series ``sum_k c[k, m] T_k(x[m])`` for each ``m`` (coefficients first, so
    that every step reads one contiguous row)."""
    b1 = np.zeros_like(x)
    b2 = np.zeros_like(x)
    x2 = 2.0 * x
    tmp = np.empty_like(x)
    for k in range(c.shape[0] - 1, 0, -1):
        np.multiply(x2, b1, out=tmp)
        tmp -= b2
        tmp += c[k]
        b1, b2, tmp = tmp, b1, b2
    return x * b1 - b2 + c[0]


def _newton(qc: Array, r: Array, qend: Array, x: Array, where: Array) -> None:
    """Solve ``Q(x) = r`` in ``[-1, 1]`` (``Q`` increasing from 0 to ``qend``) for the rows
    ``where`` of ``x``, in place, starting from ``x[where]``."""
    pc = qc @ _DERIVATIVE.T
    xa = x[where]
    lo = np.full_like(xa, -1.0)
    hi = np.full_like(xa, 1.0)
    active = np.arange(len(xa))
    tol = 64.0 * np.finfo(np.float64).eps
    for _ in range(_NEWTON_STEPS):
        if len(active) == 0:
            break
        xs = xa[active]
        g = _clenshaw(qc[active].T, xs) - r[active]
        d = _clenshaw(pc[active].T, xs)
        done = (np.abs(g) <= tol * qend[active]) | (hi[active] - lo[active] <= 4 * tol)
        above = g > 0
        lo[active] = np.where(above, lo[active], xs)
        hi[active] = np.where(above, xs, hi[active])
        with np.errstate(divide="ignore", invalid="ignore"):
            step = xs - g / d
        inside = (d > 0) & (step > lo[active]) & (step < hi[active])
        xa[active] = np.where(done, xs, np.where(inside, step, 0.5 * (lo[active] + hi[active])))
        active = active[~done]
    x[where] = xa


def _hermite_inverse(s: Array, ds: Array, dt: Array, v0: Array, v1: Array) -> Array:
    """Time into a cell at arc length ``s`` into it: the cubic Hermite ``t(s)`` with slopes
    ``dt/ds = 1/speed`` at both ends, limited (Fritsch-Carlson) to stay monotone; an end at
    rest (speed 0) takes the secant slope."""
    with np.errstate(divide="ignore", invalid="ignore"):
        secant = dt / ds
        m0 = np.where(v0 > 0, 1.0 / v0, np.inf)
        m1 = np.where(v1 > 0, 1.0 / v1, np.inf)
        m0 = np.where(np.isfinite(m0), np.minimum(m0, 3.0 * secant), secant)
        m1 = np.where(np.isfinite(m1), np.minimum(m1, 3.0 * secant), secant)
        x = np.where(ds > 0, s / ds, 0.0)
    x2, x3 = x * x, x * x * x
    out = (x3 - 2 * x2 + x) * ds * m0 + (-2 * x3 + 3 * x2) * dt + (x3 - x2) * ds * m1
    return np.where(ds > 0, out, 0.0)


def ease_profile(x: Array, ease: float) -> Array:
    """Fraction of the way ``E(x)`` at time fraction ``x`` in [0, 1] with eased ends.

    Speed is a smoothstep ramp over the first and last ``ease`` of the time, constant
    between: ``E(0) = 0``, ``E(1) = 1``, ``E'`` continuous, at rest at both ends.
    ``ease = 0`` is the identity.
    """
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    if ease <= 0:
        return x
    if not ease <= 0.5:
        raise CamsmoothError(f"ease must be at most 0.5 of the duration, got {ease}")
    v = 1.0 / (1.0 - ease)

    def ramp(y: Array) -> Array:  # integral of smoothstep from 0 to y, times ease
        return ease * (y**3 - 0.5 * y**4)

    head = v * ramp(np.minimum(x, ease) / ease)
    body = v * (0.5 * ease + (x - ease))
    tail = 1.0 - v * ramp(np.minimum(1.0 - x, ease) / ease)
    return np.where(x < ease, head, np.where(x > 1.0 - ease, tail, body))


# Inner nodes of the orientation's Hermite form: a quarter, half and three quarters of the way.
_HERMITE_INNER = np.array([-0.5, 0.0, 0.5])
_HERMITE_TO_COEF, _HERMITE_CHECK, _HERMITE_SLACK = _hermite_maps(_Q_DEGREE, _HERMITE_INNER)
# The squared speed's series at the arc-length nodes, and onto the halves of its interval.
_G_AT_X = _chebyshev_basis(_X, _G_DEGREE)[0]
_G_HALVES = (_rebase(0.0, 0.5), _rebase(0.5, 1.0))
