"""Constant-speed re-timing: the paper's open question of arc-length parameterisation.

:class:`ArcLengthTable` gives the arc length ``S(t)`` of a speed ``sigma`` (one of the
modes of :mod:`camsmooth.curves.speed`) and its inverse, in O(keys) time and memory. It
replaces ``sigma`` on cells of the knot segments by Chebyshev interpolants ``p`` (degree
16, at Chebyshev-Lobatto points) and integrates them exactly, so the arc length ``S(t)`` is
a polynomial on each cell and re-timing solves ``S(t) = s`` there (safeguarded Newton). The
re-timed speed is then ``sigma / p``: a relative error of the interpolant is that relative
error of the re-timed speed, and nothing else is. So that is what is refined for: the speed
is computed at the 33 Lobatto points of degree 32, the degree-16 interpolant on the even
ones (the one kept) is compared with the speed at the odd ones between (measured, not
assumed), and a cell is halved while it misses by more than ``rtol`` (1e-4, ten times
inside the promised 0.1 percent). Only failing cells are evaluated again, speeds are
computed over sorted times in chunks of 32768 (on a :class:`~camsmooth.curves.speed.PathSpeed`'s
pieces, from its squared speed's series rebased onto each cell: a matrix product and a
square root), and a cell keeps 18 numbers. A knot segment of a noisy 300 Hz path needs one
to two cells.

An optional ease (:func:`ease_profile`, a fraction of the duration at each end) turns the
constant speed into a smooth trapezoid: speed ramps up with a smoothstep, holds, and ramps
down to rest. How an output clock runs along a path (duration, ease, this table) is
:mod:`camsmooth.curves.retiming`.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
from numpy.polynomial import chebyshev as cheb
from numpy.typing import NDArray

from camsmooth.curves.chebyshev import (
    chebyshev_basis,
    clenshaw_with_derivative,
    equal_parts,
    halves,
    leading_columns,
    lobatto_nodes,
    merge_columns,
    nested_check,
    refine,
    values_to_coefficients,
)
from camsmooth.curves.segment_data import BLOCK
from camsmooth.curves.speed import CHUNK, G_DEGREE, PathSpeed
from camsmooth.errors import CamsmoothError

Array = NDArray[np.float64]


_DEGREE = 16  # Chebyshev-Lobatto degree of the speed on a cell (even: the check nests in it)


# A cell whose miss, over its duration, is worth less than rtol * _FLOOR of the whole arc
# length passes without meeting rtol relative: rests and rounding noise have no relative
# accuracy to meet, and a frame of more than _FLOOR of the length (under a billion frames)
# still gets its arc within about rtol.
_FLOOR = 1e-9
# A Newton step ``d`` below this (of the cell's x in [-1, 1]) leaves Q within about
# |Q''| d^2 / 2 of its target. Q'' = p' is at most 16^2 max p (Markov), and a non-negative p
# of degree 16 peaks at most some 150 times its mean, so that is under 2e-6 of the cell's
# arc length whatever the speed does (on the noisy drive it moves a frame by 1e-8 of its
# step), far inside the cells' 1e-4: no need to evaluate once more to see it.
_NEWTON_SETTLE = 1e-5
_SOLVE_CHUNK = 4096  # frames re-timed at once: each chunk's gathered series (about 600 kB) are reused
_NEWTON_STEPS = 100  # bisection halves the bracket when Newton would leave it: 60 reach eps


def _operators(m: int, n: int) -> tuple[Array, Array]:
    """Linear maps used on every cell, for the kept degree ``n``:

    * ``check (m/2, m + 1)``: values at the degree-``m`` nodes -> the miss of the
      degree-``m/2`` interpolant on the even nodes at each odd node;
    * ``integral (n + 2, n + 1)``: values -> Chebyshev coefficients of ``Q(x) = int_-1^x p``.
    """
    check = nested_check(m)
    integral = cheb.chebint(values_to_coefficients(n), lbnd=-1.0, axis=0)
    return check, integral


# The speed is computed at the Lobatto points of degree 2 * _DEGREE: the even ones are the
# kept interpolant's nodes, the odd ones (between them) check it.
_CHECK, _INTEGRAL = _operators(2 * _DEGREE, _DEGREE)
_X = lobatto_nodes(2 * _DEGREE)
# Where Newton's first guess is found: Q at these points of a cell.
_GUESS_X = np.linspace(-1.0, 1.0, 9)
_AT_GUESS = np.vstack(chebyshev_basis(_GUESS_X, _DEGREE + 1))  # Q's series -> Q, then Q', there
_GUESS_STEP = _GUESS_X[1] - _GUESS_X[0]
# The integral from the values at all the nodes (zero on the odd ones): one contiguous product.
_INTEGRAL_ON_X = np.zeros((_DEGREE + 2, 2 * _DEGREE + 1))
_INTEGRAL_ON_X[:, ::2] = _INTEGRAL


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
    ``cells`` (C), ``coefficients (C, 18)``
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
        if isinstance(speed, PathSpeed) and np.isin(knots, speed.breaks).all() and (
            speed.breaks[0] == knots[0] and speed.breaks[-1] == knots[-1]
        ):
            # Cells are parts of the speed's pieces, each with the Chebyshev series of the
            # squared speed rebased onto it: the speeds at the nodes are one matrix product
            # and a square root, and a halved cell's halves get theirs by two more.
            series = speed.by_degree
            if per_segment > 1:
                parts = [_rebase(k / per_segment, (k + 1) / per_segment) @ series for k in range(per_segment)]
                series = np.stack(parts, axis=2).reshape(G_DEGREE + 1, -1)
            lo, hi = equal_parts(speed.breaks, per_segment)
            c_lo, self._q, self.unresolved = _on_series(lo, hi, series, rtol, max_rounds, max(cap, len(lo)))
        else:
            lo, hi = equal_parts(knots, per_segment)
            cap = max(cap, len(lo))
            bounds = _speeds(speed, np.append(lo, knots[-1]))

            floor = [0.0]

            def fit(lo: Array, hi: Array, ends: tuple[Array, Array], round_: int) -> tuple[Array, ...]:
                f = _node_speeds(speed, lo, hi, *ends, knots[0], knots[-1])
                q, met, worst = _measure(f.T, hi - lo, rtol)
                if round_ == 0:  # a tiny fraction of the whole length, from the first pass
                    floor[0] = _floor(lo, hi, q, rtol)
                return met | (worst <= floor[0]) | _unsplittable(lo, hi), q.T, f

            c_lo, _, q, self.unresolved = refine(lo, hi, (bounds[:-1], bounds[1:]), fit, max_rounds, cap)
            self._q = np.ascontiguousarray(q.T)
        if self.unresolved:
            warnings.warn(
                f"constant speed: {self.unresolved} of {len(c_lo)} arc-length cells are coarser than "
                f"rtol={rtol:g} (at the {cap}-cell or {max_rounds}-halving limit)",
                stacklevel=3,
            )
        self.t = np.append(c_lo, knots[-1])
        self._q_end = self._q.sum(axis=0)  # Q(1): the sum of the series
        ds = np.maximum(0.5 * np.diff(self.t) * self._q_end, 0.0)
        self.s = np.concatenate([[0.0], np.cumsum(ds)])
        self.cells = len(c_lo)
        # where Newton's first guesses come from: Q and Q' at _GUESS_X on every cell, made
        # by the first call of time_at
        self._guess: Array | None = None  # (2 len(_GUESS_X), C): Q's rows, then Q''s

    @property
    def coefficients(self) -> Array:
        """``(C, 18)``: the Chebyshev series of ``Q`` on each cell (a view; stored one row per degree)."""
        return self._q.T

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
        # Newton's guesses come from Q and Q' at a few points of each frame's cell, worked
        # out for every cell at once: one matrix product over all of them, so that a
        # frame's answer never depends on what else is asked with it (a product's rounding
        # depends on its shape)
        if self._guess is None:
            self._guess = _AT_GUESS @ self._q
        for a in range(0, len(flat), _SOLVE_CHUNK):
            out[a : a + _SOLVE_CHUNK] = self._solve(flat[a : a + _SOLVE_CHUNK])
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
        qend = self._q_end[i]
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(half > 0, (s - self.s[i]) / half, 0.0)
        r = np.clip(r, 0.0, np.maximum(qend, 0.0))
        # First guess: Q and Q' at a few points across the cell (see time_at), the
        # part of the cell that holds r, and the root of the cubic Hermite interpolant there
        # (two Newton steps on it from the secant): within about 1e-7 of the cell, so that
        # one step of Newton on Q settles it.
        cells = np.take(self._q, i, axis=1)  # Q's series for each frame, one row per degree
        guess = np.take(self._guess, i, axis=1)
        grid, slope = guess[: len(_GUESS_X)], guess[len(_GUESS_X) :]  # each (len(_GUESS_X), M)
        k = np.minimum(np.count_nonzero(grid[1:-1] <= r, axis=0), len(_GUESS_X) - 2)[None, :]
        a, b = np.take_along_axis(grid, k, axis=0)[0], np.take_along_axis(grid, k + 1, axis=0)[0]
        da = np.take_along_axis(slope, k, axis=0)[0] * _GUESS_STEP
        db = np.take_along_axis(slope, k + 1, axis=0)[0] * _GUESS_STEP
        k = k[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.clip(np.where(b > a, (r - a) / (b - a), 0.0), 0.0, 1.0)
        x = _GUESS_X[k] + _GUESS_STEP * _hermite_root(a, b, da, db, r, u)
        moving = np.flatnonzero(qend > 0)
        _newton(cells if len(moving) == len(i) else cells[:, moving], r[moving], qend[moving], x, moving)
        t = np.clip(lo + half * (x + 1.0), lo, hi)
        return np.where(x >= 1.0, hi, t)


def _measure(f: Array, h: Array, rtol: float) -> tuple[Array, Array, Array]:
    """For speeds ``f (2 _DEGREE + 1, C)`` at the nodes ``_X`` of cells of durations ``h``
    (one row per node): the kept ``Q``'s series ``(_DEGREE + 2, C)`` (from the even nodes),
    whether the kept interpolant meets the speed within ``rtol`` at every odd node, and its
    worst miss there times ``h`` (what the miss is worth in arc length)."""
    q = _INTEGRAL_ON_X @ f
    miss = np.abs(_CHECK @ f)
    met = (miss <= rtol * f[1::2]).all(axis=0)
    return q, met, miss.max(axis=0) * h


def _floor(lo: Array, hi: Array, q: Array, rtol: float) -> float:
    """The arc length below which a cell's miss does not count: ``rtol * _FLOOR`` of the whole
    length (the first pass's cells ``[lo, hi]`` with ``Q``'s series ``q``, by degree)."""
    return rtol * _FLOOR * float(np.sum(0.5 * (hi - lo) * q.sum(axis=0)))  # Q(1) is the sum


def _unsplittable(lo: Array, hi: Array) -> Array:
    """Cells whose halves would not be representable (a few ulps wide): never halved."""
    return hi - lo <= 64 * np.finfo(np.float64).eps * np.maximum(np.abs(lo), np.abs(hi))


def _on_series(
    lo: Array, hi: Array, series: Array, rtol: float, max_rounds: int, cap: int
) -> tuple[Array, Array, int]:
    """Cells on the squared speed's series ``(G_DEGREE + 1, C)`` (by degree) on ``[lo, hi]``:
    the accepted cells' starts, ``Q``'s series by degree, and how many were left unresolved.

    The first pass, over every cell, goes in blocks with one row per node (each step one
    matrix product or one pass over rows); the cells it rejects (few) are halved by
    :func:`refine` on their series, then merged back in order."""
    n = len(lo)
    h = hi - lo
    room = np.empty((_DEGREE + 2, 2 * n))  # room to merge the refined cells into (see merge_columns)
    q = room[:, :n]
    met = np.empty(n, dtype=bool)
    worst = np.empty(n)
    for s in range(0, n, BLOCK):
        e = min(s + BLOCK, n)
        f = _G_AT_X @ series[:, s:e]
        np.sqrt(np.maximum(f, 0.0, out=f), out=f)
        q[:, s:e], met[s:e], worst[s:e] = _measure(f, h[s:e], rtol)
    floor = _floor(lo, hi, q, rtol)
    ok = met | (worst <= floor) | _unsplittable(lo, hi)
    bad = np.flatnonzero(~ok)
    if len(bad) == 0 or max_rounds == 0 or n + len(bad) > cap:
        return lo, leading_columns(room, n), len(bad)

    def fit(lo: Array, hi: Array, coef: Array, round_: int) -> tuple[Array, Array, Array]:
        f = _G_AT_X @ coef.T
        np.sqrt(np.maximum(f, 0.0, out=f), out=f)
        q, met, worst = _measure(f, hi - lo, rtol)
        return met | (worst <= floor) | _unsplittable(lo, hi), q.T, coef

    h_lo, h_hi = halves(lo[bad], hi[bad])
    r_lo, _, r_q, unresolved = refine(h_lo, h_hi, _split_series(series[:, bad].T), fit, max_rounds - 1,
                                      cap - (n - len(bad)), split=_split_series)
    c_lo, q = merge_columns(room, lo, ok, r_lo, r_q.T)
    return c_lo, q, unresolved


def _rebase(a: float, b: float) -> Array:
    """``(G + 1, G + 1)``: Chebyshev coefficients (degree ``G_DEGREE``) on ``[-1, 1]`` -> those
    of the same polynomial on the part from fraction ``a`` to ``b`` of it, as the new
    ``[-1, 1]`` (exact: the polynomial is interpolated at as many points as it has terms)."""
    x = -1.0 + 2.0 * (a + (b - a) * 0.5 * (lobatto_nodes(G_DEGREE) + 1.0))
    T, _ = chebyshev_basis(x, G_DEGREE)
    return values_to_coefficients(G_DEGREE) @ T


def _split_series(coef: Array) -> Array:
    """The squared speed's series on the halves of cells, ``(2 C, G + 1)``, interleaved."""
    return np.stack([coef @ _G_HALVES[0].T, coef @ _G_HALVES[1].T], axis=1).reshape(-1, coef.shape[1])


def _speeds(speed: Callable[[Array], Array], t: Array) -> Array:
    """``speed`` at sorted times ``t``, a chunk at a time, clipped at zero."""
    out = np.empty(len(t))
    for a in range(0, len(t), CHUNK):
        out[a : a + CHUNK] = np.asarray(speed(t[a : a + CHUNK]), dtype=np.float64).reshape(-1)
    return np.maximum(out, 0.0, out=out)


def _node_speeds(
    speed: Callable[[Array], Array], lo: Array, hi: Array, f_lo: Array, f_hi: Array, t0: float, t1: float
) -> Array:
    """Speeds ``(C, 2 DEGREE + 1)`` at every cell's Lobatto nodes ``_X``: the ends given, the
    inner nodes computed over sorted times in chunks (cells are sorted and disjoint)."""
    n = len(_X) - 1
    out = np.empty((len(lo), n + 1))
    out[:, 0], out[:, -1] = f_lo, f_hi
    step = max(1, CHUNK // (n - 1))
    inner = _X[1:-1]
    for a in range(0, len(lo), step):
        cl, ch = lo[a : a + step], hi[a : a + step]
        t = np.clip(0.5 * (cl + ch)[:, None] + 0.5 * (ch - cl)[:, None] * inner[None, :], t0, t1)
        out[a : a + step, 1:-1] = np.asarray(speed(t.reshape(-1)), dtype=np.float64).reshape(t.shape)
    np.maximum(out, 0.0, out=out)
    return out


def _hermite_root(a: Array, b: Array, da: Array, db: Array, r: Array, u: Array) -> Array:
    """Where the cubic with values ``a``, ``b`` and slopes ``da``, ``db`` at ``u = 0, 1`` reaches
    ``r``: two Newton steps from ``u``, kept in ``[0, 1]`` (a guess; the caller's Newton on
    the exact ``Q`` decides)."""
    for _ in range(2):
        u2 = u * u
        u3 = u2 * u
        h = a + (b - a) * (3.0 * u2 - 2.0 * u3) + da * (u3 - 2.0 * u2 + u) + db * (u3 - u2)
        dh = (b - a) * (6.0 * (u - u2)) + da * (3.0 * u2 - 4.0 * u + 1.0) + db * (3.0 * u2 - 2.0 * u)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(dh > 0, (h - r) / dh, 0.0)
        u = np.clip(u - step, 0.0, 1.0)
    return u


def _newton(qt: Array, r: Array, qend: Array, x: Array, where: Array) -> None:
    """Solve ``Q(x) = r`` in ``[-1, 1]`` (``Q`` increasing from 0 to ``qend``, its series
    ``qt`` one row per degree, one column per solve) for the entries ``where`` of ``x``, in
    place, starting from ``x[where]``."""
    xa = x[where]
    lo = np.full_like(xa, -1.0)
    hi = np.full_like(xa, 1.0)
    # the first step over every column as it is (the guess settles nearly all of them);
    # the columns still moving are gathered for the steps after
    xa, finished = _newton_step(qt, xa, r, qend, lo, hi)
    active = np.flatnonzero(~finished)
    for _ in range(_NEWTON_STEPS - 1):
        if len(active) == 0:
            break
        lo_a, hi_a = lo[active], hi[active]
        xs, finished = _newton_step(qt[:, active], xa[active], r[active], qend[active], lo_a, hi_a)
        xa[active], lo[active], hi[active] = xs, lo_a, hi_a
        active = active[~finished]
    x[where] = xa


def _newton_step(qt: Array, x: Array, r: Array, qend: Array, lo: Array, hi: Array) -> tuple[Array, Array]:
    """One step of Newton on ``Q(x) = r`` for each column, kept inside its bracket ``[lo, hi]``
    (narrowed in place) by bisection: the new ``x``, and which columns are finished (solved
    to rounding, or settled: after a step this small the error, which squares with each
    step, is negligible)."""
    tol = 64.0 * np.finfo(np.float64).eps
    g, d = clenshaw_with_derivative(qt, x)
    g -= r
    done = (np.abs(g) <= tol * qend) | (hi - lo <= 4 * tol)
    above = g > 0
    np.copyto(lo, x, where=~above)
    np.copyto(hi, x, where=above)
    with np.errstate(divide="ignore", invalid="ignore"):
        step = x - g / d
    inside = (d > 0) & (step > lo) & (step < hi)
    new = np.where(done, x, np.where(inside, step, 0.5 * (lo + hi)))
    return new, done | (inside & (np.abs(step - x) <= _NEWTON_SETTLE))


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


# The squared speed's series at the arc-length nodes, and onto the halves of its interval.
_G_AT_X = chebyshev_basis(_X, G_DEGREE)[0]
_G_HALVES = (_rebase(0.0, 0.5), _rebase(0.5, 1.0))
