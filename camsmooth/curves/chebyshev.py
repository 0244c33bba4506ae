"""Chebyshev-Lobatto interpolation on intervals, and adaptive halving of intervals.

The numerics that the speed (:mod:`camsmooth.curves.speed`) and arc-length
(:mod:`camsmooth.curves.arclength`) tables share: the Lobatto nodes of ``[-1, 1]``, the map
from values at them to Chebyshev coefficients, the nested check (the interpolant on every
other node, missed at the nodes between), the basis with its derivative, Clenshaw's sum,
and :func:`refine`, which halves sorted intervals until a fit accepts them (bounded in
rounds and in intervals, so time and memory stay O(intervals)). Everything works on the
reference interval ``[-1, 1]``; callers map their times onto it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def lobatto_nodes(n: int) -> Array:
    """``n + 1`` Chebyshev-Lobatto points in ``[-1, 1]``, ascending, ends included."""
    x = -np.cos(np.pi * np.arange(n + 1) / n)
    x[0], x[-1] = -1.0, 1.0
    if n % 2 == 0:
        x[n // 2] = 0.0
    return x


def values_to_coefficients(n: int) -> Array:
    """``(n + 1, n + 1)`` matrix: values at :func:`lobatto_nodes` points -> Chebyshev coefficients
    of the interpolant (the discrete cosine transform, written out)."""
    x = lobatto_nodes(n)
    T = np.cos(np.outer(np.arange(n + 1), np.arccos(x)))  # T[k, j] = T_k(x_j)
    w = np.full(n + 1, 2.0 / n)
    w[[0, -1]] /= 2.0
    A = T * w[None, :]
    A[[0, -1]] /= 2.0
    return A


def nested_check(n: int) -> Array:
    """``(n/2, n + 1)``: values at the :func:`lobatto_nodes` nodes -> the miss of the degree-``n/2``
    interpolant on the even nodes at each odd node."""
    x = lobatto_nodes(n)
    T_odd = np.cos(np.outer(np.arange(n // 2 + 1), np.arccos(x[1::2])))
    check = np.zeros((n // 2, n + 1))
    check[:, 1::2] = np.eye(n // 2)
    check[:, ::2] -= T_odd.T @ values_to_coefficients(n // 2)
    return check


def chebyshev_basis(x: Array, n: int) -> tuple[Array, Array]:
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


def clenshaw(c: Array, x: Array) -> Array:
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


def clenshaw_with_derivative(c: Array, x: Array) -> tuple[Array, Array]:
    """:func:`clenshaw` (the same values) and the series' derivative ``d/dx`` at ``x``, in one
    pass: differentiating the recurrence ``b_k = c_k + 2 x b_(k+1) - b_(k+2)`` gives
    ``b'_k = 2 b_(k+1) + 2 x b'_(k+1) - b'_(k+2)``, and ``f' = b_1 + x b'_1 - b'_2``."""
    b1, b2, d1, d2 = (np.zeros_like(x) for _ in range(4))
    x2 = 2.0 * x
    tb, td = np.empty_like(x), np.empty_like(x)
    for k in range(c.shape[0] - 1, 0, -1):
        np.multiply(x2, d1, out=td)
        td -= d2
        td += 2.0 * b1
        np.multiply(x2, b1, out=tb)
        tb -= b2
        tb += c[k]
        b1, b2, tb = tb, b1, b2
        d1, d2, td = td, d1, d2
    return x * b1 - b2 + c[0], b1 + x * d1 - d2


def refine(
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
    ``split(nodes[rejected])`` makes of them for the halves (interleaved as :func:`halves`).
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
        lo, hi = halves(lo[bad], hi[bad])
        if split is not None:
            ends = split(nodes[bad])
        elif nodes is not None:
            n = nodes.shape[1] - 1
            ends = halves(nodes[bad, 0], nodes[bad, n], nodes[bad, n // 2])
    c_lo, c_hi, c_keep = (np.concatenate(p) for p in zip(*parts))
    del parts
    order = np.argsort(c_lo, kind="stable")
    return c_lo[order], c_hi[order], c_keep[order], unresolved


def halves(lo: Array, hi: Array, mid: Array | None = None) -> tuple[Array, Array]:
    """Starts and ends of the halves of intervals ``[lo, hi]`` (or of values at their ends
    and middles ``mid``), interleaved so that sorted intervals give sorted halves."""
    mid = 0.5 * (lo + hi) if mid is None else mid
    shape = (-1, *lo.shape[1:])
    return np.stack([lo, mid], axis=1).reshape(shape), np.stack([mid, hi], axis=1).reshape(shape)


def equal_parts(knots: Array, per_segment: int) -> tuple[Array, Array]:
    """Starts and ends of ``per_segment`` equal parts of each knot segment, in order."""
    frac = np.arange(per_segment) / per_segment
    lo = (knots[:-1, None] + np.diff(knots)[:, None] * frac[None, :]).reshape(-1)
    return lo, np.append(lo[1:], knots[-1])


def merge_columns(
    buffer: Array, lo: Array, keep: Array, lo_b: Array, cols_b: Array
) -> tuple[Array, Array]:
    """Sorted, disjoint intervals with starts ``lo (n,)`` and a column of numbers each in
    ``buffer[:, :n]``, of which those where ``keep`` stay and the others are replaced by the
    intervals ``lo_b`` (sorted; at least one in each interval replaced) with their columns
    ``cols_b (K, len(lo_b))``: the starts and the columns, all in order (C-contiguous).

    The columns are merged inside ``buffer`` where it has room for them (its columns past
    ``n`` unused: memory that was never touched costs nothing until written), else into a
    new array. Linear: each interval's place is its rank among its own set plus the number
    of the other set's before it (no sort). In place, every kept column moves right (each
    interval replaced before it left at least one new one), so moving them from the back,
    a chunk at a time, never writes over a column still to be moved; the leading run of
    kept columns before the first replaced one does not move at all.
    """
    kept = np.flatnonzero(keep)
    lo_a = lo[kept]
    at_a = np.arange(len(kept)) + np.searchsorted(lo_b, lo_a)
    at_b = np.arange(len(lo_b)) + np.searchsorted(lo_a, lo_b)
    total = len(kept) + len(lo_b)
    merged_lo = np.empty(total)
    merged_lo[at_a], merged_lo[at_b] = lo_a, lo_b
    if total > buffer.shape[1]:
        cols = np.empty((buffer.shape[0], total))
        cols[:, at_a] = buffer[:, kept]
        cols[:, at_b] = cols_b
        return merged_lo, cols
    moved = np.flatnonzero(at_a != kept)
    first = int(moved[0]) if len(moved) else len(kept)
    for e in range(len(kept), first, -_MERGE_CHUNK):
        s = max(first, e - _MERGE_CHUNK)
        buffer[:, at_a[s:e]] = buffer[:, kept[s:e]]  # the right side is gathered first
    buffer[:, at_b] = cols_b
    return merged_lo, leading_columns(buffer, total)


def leading_columns(buffer: Array, n: int) -> Array:
    """The first ``n`` columns of the C-contiguous ``buffer (K, capacity)`` as a C-contiguous
    ``(K, n)`` array in the buffer's own memory (its rows moved together, in place; the
    buffer is used up). Tables keep their columns contiguous: NumPy gathers (``np.take``)
    from a strided array by copying all of it first, at every call."""
    rows, capacity = buffer.shape
    flat = buffer.reshape(-1)  # a view: the buffer is contiguous
    if n < capacity:
        for k in range(1, rows):  # each row moves left, onto rows already moved
            for a in range(0, n, _ROW_CHUNK):  # (NumPy buffers a part that overlaps its source)
                e = min(n, a + _ROW_CHUNK)
                flat[k * n + a : k * n + e] = flat[k * capacity + a : k * capacity + e]
    return flat[: rows * n].reshape(rows, n)


_MERGE_CHUNK = 1024  # kept columns moved at once by merge_columns (a chunk's copy stays in cache)
_ROW_CHUNK = 1 << 16  # numbers moved at once by leading_columns
