"""The orientation per knot segment as a polynomial, for the angular speed of
:mod:`camsmooth.curves.speed`: the degree-6 interpolant ``P`` of a spherical Bezier segment
(from :class:`~camsmooth.curves.segment_data.SegmentOrientations`' Hermite data, or from
exact orientations at Lobatto nodes), its check, and ``|omega|^2 = 4 |vec(P' P*)|^2 / |P|^4``
at the squared speed's ``G_DEGREE + 1`` Lobatto nodes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from camsmooth.curves.chebyshev import (
    chebyshev_basis,
    lobatto_nodes,
    nested_check,
    refine,
    values_to_coefficients,
)
from camsmooth.geometry.quaternion import dot_rows

Array = NDArray[np.float64]


CHUNK = 1 << 15  # speeds, and re-timed frames, are computed this many at a time
_Q_DEGREE = 6  # Chebyshev-Lobatto degree of the orientation on a piece
G_DEGREE = 12  # of the squared speed: |P'|^2 has degree 10 (over |P|^4), |v|^2 degree 4; two more check
_Q_RTOL = 4e-4  # the orientation interpolant's check, of its rotation (see OrientationInterpolant)
_TINY = 64 * np.finfo(np.float64).eps


def hermite_omega_squared(nodes: Array, h: Array, weight: float = 1.0) -> tuple[Array, Array]:
    """On knot segments (or parts of them) of durations ``h (m,)``, from their nodes
    ``(7, 4, m)`` (:class:`~camsmooth.curves.segment_data.SegmentOrientations`; contiguous;
    used up): ``weight |omega|^2`` (rad^2/s^2 times the weight) of the orientation's degree-6
    Hermite interpolant at the ``G_DEGREE + 1`` Lobatto nodes, ``(G_DEGREE + 1, m)``, and
    whether each interpolant passes its check (see :class:`OrientationInterpolant`)."""
    m = len(h)
    f = nodes
    f[5:] *= 0.5 * h  # the derivatives become x-derivatives (dx/dt = 2 / h)
    out = _HERMITE_AT_G @ f.reshape(7, -1)  # values, x-derivatives at the nodes; the check's misses
    n = G_DEGREE + 1
    P, D = out[:n].reshape(n, 4, m), out[n : 2 * n].reshape(n, 4, m)
    miss = np.abs(out[2 * n :]).reshape(-1, m).max(axis=0)
    d = np.diff(f[:5], axis=0)
    d *= d
    turn = np.sqrt(d.sum(axis=1)).sum(axis=0)
    fits = miss <= _HERMITE_SLACK * _Q_RTOL * turn + _TINY
    # of the x-derivatives: times (dx/dt)^2
    return _omega_squared(P.swapaxes(0, 1), D.swapaxes(0, 1), weight * (2.0 / h) ** 2), fits


class OrientationInterpolant:
    """Piecewise Chebyshev interpolant ``P`` of the orientation on the sorted, disjoint
    intervals ``[lo, hi]`` (knot segments), for its angular speed.

    Degree 6 on each interval. Given ``hermite`` (the nodes of
    :class:`~camsmooth.curves.segment_data.SegmentOrientations` on these intervals,
    ``(7, 4, C)``: the orientations at the ends and at a quarter, half and
    three quarters of each, and ``dq/dt`` at its ends, all known without a general
    evaluation), ``P`` is the Hermite interpolant of those 5 values and 2 derivatives
    (inner nodes ``_HERMITE_INNER``); without them, the Chebyshev-Lobatto interpolant of 7
    values (5 exact orientations inside; the pose sampler's polynomial table takes some 40
    per segment with its checks). An interval passes when a cubic misses the orientations
    by at most ``rtol`` of its rotation (plus rounding): the Lobatto cubic on every other
    node, at the nodes between, or the Hermite cubic of the end data alone, at the inner
    nodes, with ``rtol`` times the ratio of the two checks' node polynomials
    (``_HERMITE_SLACK``, 4: the same bound on the fourth derivative). One that fails is
    halved, and its halves take the Lobatto form (their middles' derivatives are not
    known). Kept at degree 6 the interpolant is far closer: with the cubic within
    ``rtol = 4e-4`` of the rotation, ``|omega| = 2 |vec(P' P*)| / |P|^2`` agrees with the
    exact jets to about 1.5e-6 relative on dense paths (tested at 3e-6) and to 2.5e-5 of a
    segment's peak on VI-SLAM keyframes 8 deg apart, where the arc-length cells ask 1e-4.
    (At 1e-4 a third of the segments of a car drive at 100 Hz with 0.3 deg of white noise
    failed the check and were halved, while the degree-6 interpolant was within 1.5e-6 on
    all of them.) At most ``max_splits`` halvings and 16 pieces per
    interval plus 4096.

    Attributes: the pieces' ``lo``, ``hi`` and ``coefficients (P, _Q_DEGREE + 1, 4)``.
    """

    def __init__(
        self,
        lo: Array,
        hi: Array,
        orientation: Callable[[Array], Array],
        rtol: float = _Q_RTOL,
        max_splits: int = 12,
        hermite: Array | None = None,
    ) -> None:
        if hermite is not None:
            ends = (hermite[0].T, hermite[4].T)
        else:
            at = np.union1d(lo, hi)  # each knot once
            values = _curve_values(orientation, at)
            ends = (values[np.searchsorted(at, lo)], values[np.searchsorted(at, hi)])
        inner, check, to_coef = _Q_NODES[1:-1], _Q_CHECK, _Q_TO_COEF

        def lobatto(lo: Array, hi: Array, ends: tuple[Array, Array]) -> tuple[Array, Array, Array]:
            f = np.empty((len(lo), _Q_DEGREE + 1, 4))
            f[:, 0], f[:, -1] = ends
            f[:, 1:-1] = _orientations(orientation, lo, hi, inner)
            miss = np.abs(_along_nodes(check, f)).max(axis=(1, 2))
            turn = np.linalg.norm(np.diff(f, axis=1), axis=2).sum(axis=1)
            return miss <= rtol * turn + _TINY, _along_nodes(to_coef, f), f

        def from_hermite(lo: Array, hi: Array, ends: tuple[Array, Array]) -> tuple[Array, Array, Array]:
            # values at -1, the inner nodes and 1, then the x-derivatives at -1 and 1
            f = hermite.transpose(2, 0, 1).copy()  # (C, 7, 4)
            f[:, 5:] *= (0.5 * (hi - lo))[:, None, None]
            miss = np.abs(_along_nodes(_HERMITE_CHECK, f)).max(axis=(1, 2))
            values = f[:, :5]
            turn = np.linalg.norm(np.diff(values, axis=1), axis=2).sum(axis=1)
            return miss <= _HERMITE_SLACK * rtol * turn + _TINY, _along_nodes(_HERMITE_TO_COEF, f), values

        def fit(lo: Array, hi: Array, ends: tuple[Array, Array], round_: int) -> tuple[Array, Array, Array]:
            return (from_hermite if hermite is not None and round_ == 0 else lobatto)(lo, hi, ends)

        self.lo, self.hi, self.coefficients, _ = refine(lo, hi, ends, fit, max_splits, 16 * len(lo) + 4096)
        self.scale = 2.0 / (self.hi - self.lo)  # dx/dt

    def omega_squared_on_pieces(self, pieces: slice) -> Array:
        """``|omega|^2`` at the ``G_DEGREE + 1`` Lobatto nodes of the pieces, ``(P, G_DEGREE + 1)``."""
        T, dT = _Q_BASIS_AT_G
        c = self.coefficients[pieces].transpose(2, 0, 1)  # (4, P, _Q_DEGREE + 1): components first
        P = c @ T.T  # (4, P, G_DEGREE + 1)
        D = (c @ dT.T) * self.scale[pieces, None]
        return _omega_squared(P.reshape(4, -1), D.reshape(4, -1)).reshape(P.shape[1:])

    def omega_squared(self, t: Array) -> Array:
        """``|omega|^2`` (rad^2/s^2) at times ``t`` (any shape, inside the pieces)."""
        flat = t.reshape(-1)
        i = np.clip(np.searchsorted(self.lo, flat, side="right") - 1, 0, len(self.lo) - 1)
        x = np.clip((flat - self.lo[i]) * self.scale[i] - 1.0, -1.0, 1.0)
        T, dT = chebyshev_basis(x, _Q_DEGREE)
        c = np.take(self.coefficients, i, axis=0)  # (M, _Q_DEGREE + 1, 4): one gather serves P and P'
        P = np.einsum("mk,mkc->mc", T, c)
        D = np.einsum("mk,mkc->mc", dT, c) * self.scale[i][:, None]
        return _omega_squared(P.T, D.T).reshape(t.shape)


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
        T, _ = chebyshev_basis(values, degree)
        _, dT = chebyshev_basis(ends, degree)
        return np.vstack([T, dT])

    K = len(x) + 2
    to_coef = np.linalg.inv(conditions(n, x))
    cubic = np.linalg.inv(conditions(3, ends))  # data [f(-1), f(1), f'(-1), f'(1)] -> coefficients
    T_inner, _ = chebyshev_basis(inner, 3)
    check = np.zeros((len(inner), K))
    check[:, 1 : len(x) - 1] = np.eye(len(inner))
    check[:, [0, len(x) - 1, K - 2, K - 1]] -= T_inner @ cubic
    lob = lobatto_nodes(_Q_DEGREE)
    lobatto_node = np.prod(lob[1::2, None] - lob[None, ::2], axis=1)
    slack = float(np.abs((inner**2 - 1.0) ** 2).max() / np.abs(lobatto_node).max())
    return to_coef, check, slack


def _orientations(orientation: Callable[[Array], Array], lo: Array, hi: Array, x: Array) -> Array:
    """``orientation`` at the points ``x`` (in ``(-1, 1)``) of each interval ``[lo, hi]``,
    ``(C, len(x), 4)``, a chunk of sorted times at a time."""
    out = np.empty((len(lo), len(x), 4))
    step = max(1, CHUNK // len(x))
    for a in range(0, len(lo), step):
        cl, ch = lo[a : a + step, None], hi[a : a + step, None]
        t = 0.5 * (cl + ch) + 0.5 * (ch - cl) * x[None, :]
        out[a : a + step] = _curve_values(orientation, t.reshape(-1)).reshape(*t.shape, 4)
    return out


def _along_nodes(M: Array, f: Array) -> Array:
    """``M (K, J)`` applied to the node axis of ``f (P, J, C)``: ``(P, K, C)``, as one
    matrix product."""
    return np.tensordot(f, M, axes=([1], [1])).transpose(0, 2, 1)


def _omega_squared(P: Array, D: Array, factor: float | Array = 1.0) -> Array:
    """``|omega|^2 = 4 |vec(D conj(P))|^2 / |P|^4`` for quaternions ``P`` (not unit) and
    their time derivatives ``D``, each given by its four components ``(w, x, y, z)`` along
    the first axis (any shape after it), times ``factor`` (broadcast). ``|vec(D conj(P))|^2
    = |D|^2 |P|^2 - (P . D)^2`` (the scalar part of ``D conj(P)`` is ``P . D``), which loses
    nothing here: ``P`` is nearly unit, so ``P . D`` (half the rate of change of ``|P|^2``)
    is nearly zero."""
    n2, d2, pd = dot_rows(P, P), dot_rows(D, D), dot_rows(P, D)
    d2 *= n2
    pd *= pd
    d2 -= pd
    n2 *= n2
    d2 /= n2
    d2 *= 4.0 * np.asarray(factor)
    return d2


def _curve_values(curve: Callable[[Array], Array], t: Array) -> Array:
    """``curve`` at times ``t``, a chunk at a time."""
    out = np.empty((len(t), 4))
    for a in range(0, len(t), CHUNK):
        out[a : a + CHUNK] = curve(t[a : a + CHUNK])
    return out


# Inner nodes of the orientation's Hermite form: a quarter, half and three quarters of the way.
_HERMITE_INNER = np.array([-0.5, 0.0, 0.5])
_HERMITE_TO_COEF, _HERMITE_CHECK, _HERMITE_SLACK = _hermite_maps(_Q_DEGREE, _HERMITE_INNER)
# Fixed maps of the orientation interpolant's degree, made once.
_G_NODES = lobatto_nodes(G_DEGREE)
_Q_NODES = lobatto_nodes(_Q_DEGREE)
_Q_CHECK = nested_check(_Q_DEGREE)
_Q_TO_COEF = values_to_coefficients(_Q_DEGREE)
_Q_BASIS_AT_G = chebyshev_basis(_G_NODES, _Q_DEGREE)  # T and T' of the orientation's degree at g's nodes


def _hermite_at_g_nodes() -> Array:
    """``(2 (G_DEGREE + 1) + 3, 7)``: Hermite data -> the interpolant's values and x-derivatives at
    the squared speed's Lobatto nodes, and the check's misses at the inner nodes (one product)."""
    T, dT = _Q_BASIS_AT_G
    return np.vstack([T @ _HERMITE_TO_COEF, dT @ _HERMITE_TO_COEF, _HERMITE_CHECK])


_HERMITE_AT_G = _hermite_at_g_nodes()
