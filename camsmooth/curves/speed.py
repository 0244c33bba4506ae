"""A pose path's speed, cheap to evaluate, for arc-length tables.

The path's speed ``sigma(t)`` is one of

* ``rotation``: ``|omega|`` (rad/s), the angular speed;
* ``position``: ``|v|`` (m/s);
* ``both``: ``sqrt(|v|^2 + (L |omega|)^2)`` with a length scale ``L`` (metres per radian).

:class:`PathSpeed` makes ``sigma`` cheap to evaluate, in O(keys) time and memory:
``sigma^2`` (no square-root dips, unlike ``sigma``; nearly a polynomial on a knot segment)
is interpolated per segment from an interpolant of the orientation (the Hermite
interpolant of what a spherical Bezier segment gives without trigonometry: keys, end
derivatives and geodesic midpoints, see :func:`segment_orientations`; else 5 exact
orientations per segment) and exact velocities (:func:`velocity_polynomials`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from camsmooth.curves.chebyshev import (
    chebyshev_basis,
    clenshaw,
    lobatto_nodes,
    nested_check,
    refine,
    values_to_coefficients,
)
from camsmooth.curves.hermite import HermiteCurve
from camsmooth.curves.sbezier import SphericalBezier
from camsmooth.errors import CamsmoothError
from camsmooth.geometry.quaternion import conjugate, log, multiply
from camsmooth.vocabulary import SPEED_MODES

Array = NDArray[np.float64]


CHUNK = 1 << 15  # speeds, and re-timed frames, are computed this many at a time
_SEGMENT_BLOCK = 4096  # key segments whose orientations are found at once (in cache)


_Q_DEGREE = 6  # Chebyshev-Lobatto degree of the orientation on a piece
G_DEGREE = 12  # of the squared speed: |P'|^2 has degree 10 (over |P|^4), |v|^2 degree 4; two more check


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
    position segment. So ``g`` is interpolated at 13 Chebyshev-Lobatto points per piece
    (degree 12: the polynomial's 10 and two terms that measure the rest),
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
        if mode not in SPEED_MODES:
            raise CamsmoothError(f"unknown speed mode {mode!r}; choose one of {', '.join(SPEED_MODES)}")
        knots = np.asarray(knots, dtype=np.float64)
        self._velocity = None if mode == "rotation" else velocity
        self._knots = knots
        self._velocity_polynomials = None if mode == "rotation" else velocity_polynomials
        self._weight = float(length_scale) ** 2 if mode == "both" else 1.0
        self._rotation = (None if mode == "position"
                          else _OrientationInterpolant(knots, orientation, segments=segments))
        breaks = knots if self._rotation is None else self._rotation.breaks
        lo, hi = breaks[:-1], breaks[1:]
        to_coef = values_to_coefficients(G_DEGREE)

        def fit(lo: Array, hi: Array, ends: None, round_: int) -> tuple[Array, Array, None]:
            g = self._squared_at_nodes(lo, hi, on_pieces=round_ == 0)
            coef = g @ to_coef.T
            tail = np.abs(coef[:, -2:]).max(axis=1)
            return tail <= rtol * np.abs(g).max(axis=1) + 64 * np.finfo(np.float64).tiny, coef, None

        c_lo, _, self.coefficients, _ = refine(lo, hi, None, fit, max_splits, 16 * (len(knots) - 1) + 4096)
        self.breaks = np.append(c_lo, knots[-1])  # coefficients (P, G_DEGREE + 1)
        self._by_degree = np.ascontiguousarray(self.coefficients.T)
        self.scale = 2.0 / np.diff(self.breaks)
        self._rotation = None  # only needed to build the pieces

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
            out[a : a + CHUNK] = clenshaw(np.take(self._by_degree, i, axis=1), x)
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
            T = np.cos(np.outer(np.arccos(np.clip(x, -1.0, 1.0)), np.arange(G_DEGREE + 1)))
            out[whole] = self.coefficients[i[whole]] @ T.T
        part = ~whole & (lo >= b_lo) & (hi <= b_hi)
        if part.any():
            j = i[part]
            scale = self.scale[j]
            xs = (mid[part] - self.breaks[j]) * scale - 1.0
            xs = np.clip(xs[:, None] + (0.5 * (hi[part] - lo[part]) * scale)[:, None] * x[None, :], -1.0, 1.0)
            out[part] = clenshaw(self._by_degree[:, j, None], xs)
        across = ~(whole | part)  # an interval over several pieces: time by time
        if across.any():
            c_lo, c_hi = lo[across, None], hi[across, None]
            t = np.clip(0.5 * (c_lo + c_hi) + 0.5 * (c_hi - c_lo) * x[None, :], t0, t1)
            sq = self(t.reshape(-1)).reshape(t.shape)
            out[across] = sq * sq
        return np.sqrt(np.maximum(out, 0.0, out=out), out=out)

    def _squared_at_nodes(self, lo: Array, hi: Array, on_pieces: bool) -> Array:
        """``g`` at the ``G_DEGREE + 1`` Lobatto nodes of each ``[lo, hi]``, ``(C, G_DEGREE + 1)``.
        ``on_pieces``: the intervals are the orientation's pieces, whose nodes are fixed linear maps of
        the piece's coefficients (no search, no gather)."""
        x = lobatto_nodes(G_DEGREE)
        g = np.zeros((len(lo), G_DEGREE + 1))
        step = max(1, CHUNK // (G_DEGREE + 1))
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
        inner = lobatto_nodes(_Q_DEGREE)[1:-1]
        check = nested_check(_Q_DEGREE)
        to_coef = values_to_coefficients(_Q_DEGREE)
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

        c_lo, _, self.coefficients, _ = refine(
            knots[:-1], knots[1:], (ends[:-1], ends[1:]), fit, max_splits, 16 * (len(knots) - 1) + 4096
        )
        self.breaks = np.append(c_lo, knots[-1])  # coefficients (P, _Q_DEGREE + 1, 4)
        self.scale = 2.0 / np.diff(self.breaks)  # dx/dt

    def omega_squared_on_pieces(self, pieces: slice) -> Array:
        """``|omega|^2`` at the ``G_DEGREE + 1`` Lobatto nodes of the pieces, ``(P, G_DEGREE + 1)``."""
        T, dT = chebyshev_basis(lobatto_nodes(G_DEGREE), _Q_DEGREE)
        c = self.coefficients[pieces].transpose(2, 0, 1)  # (4, P, _Q_DEGREE + 1): components first
        P = c @ T.T  # (4, P, G_DEGREE + 1)
        D = (c @ dT.T) * self.scale[pieces, None]
        return _omega_squared(P.reshape(4, -1).T, D.reshape(4, -1).T).reshape(P.shape[1:])

    def omega_squared(self, t: Array) -> Array:
        """``|omega|^2`` (rad^2/s^2) at times ``t`` (any shape, inside the knots)."""
        flat = t.reshape(-1)
        i = np.clip(np.searchsorted(self.breaks, flat, side="right") - 1, 0, len(self.scale) - 1)
        x = np.clip((flat - self.breaks[i]) * self.scale[i] - 1.0, -1.0, 1.0)
        T, dT = chebyshev_basis(x, _Q_DEGREE)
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


def _curve_values(curve: Callable[[Array], Array], t: Array) -> Array:
    """``curve`` at times ``t``, a chunk at a time."""
    out = np.empty((len(t), 4))
    for a in range(0, len(t), CHUNK):
        out[a : a + CHUNK] = curve(t[a : a + CHUNK])
    return out


# Inner nodes of the orientation's Hermite form: a quarter, half and three quarters of the way.
_HERMITE_INNER = np.array([-0.5, 0.0, 0.5])
_HERMITE_TO_COEF, _HERMITE_CHECK, _HERMITE_SLACK = _hermite_maps(_Q_DEGREE, _HERMITE_INNER)


def velocity_polynomials(curve: HermiteCurve) -> Array:
    """The velocity (m/s) on each segment of ``curve`` as monomial coefficients in the
    segment's parameter ``u`` in [0, 1], ``(N - 1, 3, 3)``: constant, linear, quadratic term."""
    c = np.asarray(curve.coefficients, dtype=np.float64)  # position: (N - 1, 4, 3) in u
    h = np.diff(np.asarray(curve.times, dtype=np.float64))[:, None, None]
    return c[:, 1:] * np.array([1.0, 2.0, 3.0])[None, :, None] / h


def segment_orientations(curve: SphericalBezier) -> SegmentOrientations | None:
    """What :class:`PathSpeed` needs of ``curve`` on each segment, without De Casteljau's
    trigonometry: the keys; ``dq/dt`` where a segment leaves its first key and reaches its
    second (the cubic starts along its first control arc at three times its rate,
    ``3 q_n log(q_n* a_n) / h_n``, and ends along ``b_n -> q_{n+1}``); and the segment at
    ``u = 1/4, 1/2, 3/4``, where every slerp of the construction is one or two geodesic
    midpoints ``(p + q) / |p + q|``. ``None`` where two control points are nearly opposite
    (a midpoint there would lose digits)."""
    keys, a, b = (np.asarray(x, dtype=np.float64) for x in (curve.keys, curve.a, curve.b))
    q0, q1 = keys[:-1], keys[1:]
    least = [1.0]

    def mid(p: Array, q: Array) -> Array:  # on component-first (4, m) copies: contiguous rows
        m = p + q
        n = np.sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2] + m[3] * m[3])
        least[0] = min(least[0], float(n.min()) if n.size else 1.0)
        m /= n
        return m

    rate = 3.0 / np.diff(np.asarray(curve.times, dtype=np.float64))[:, None]

    def along(p: Array, q: Array, at: Array, rate: Array) -> Array:  # at * (0, log(p* q)) * rate
        v = np.zeros((4, len(p))).T  # components as contiguous rows, as p, q and at: faster
        v[:, 1:] = log(multiply(conjugate(p), q)) * rate
        return multiply(at, v)

    n = len(a)
    inner, leave, arrive = np.empty((n, 3, 4)), np.empty((n, 4)), np.empty((n, 4))
    for s in range(0, n, _SEGMENT_BLOCK):  # a block's temporaries stay in cache
        e = min(s + _SEGMENT_BLOCK, n)
        k0, ka, kb, k1 = (np.ascontiguousarray(x[s:e].T) for x in (q0, a, b, q1))
        with np.errstate(divide="ignore", invalid="ignore"):  # opposite points: None below
            m0, m1, m2 = mid(k0, ka), mid(ka, kb), mid(kb, k1)
            half = mid(mid(m0, m1), mid(m1, m2))
            p01, p11, p21 = mid(k0, m0), mid(ka, m1), mid(kb, m2)  # u = 1/4
            p02, p12 = mid(p01, mid(p01, p11)), mid(p11, mid(p11, p21))
            quarter = mid(p02, mid(p02, p12))
            p01, p11, p21 = mid(m0, ka), mid(m1, kb), mid(m2, k1)  # u = 3/4
            p02, p12 = mid(mid(p01, p11), p11), mid(mid(p11, p21), p21)
            three = mid(mid(p02, p12), p12)
        inner[s:e] = np.stack([quarter.T, half.T, three.T], axis=1)
        # the (m, 4) views of the component-first copies: the same values, contiguous rows
        leave[s:e] = along(k0.T, ka.T, k0.T, rate[s:e])
        arrive[s:e] = along(kb.T, k1.T, k1.T, rate[s:e])
    if least[0] < 1e-3:
        return None
    return SegmentOrientations(keys, leave, arrive, inner)
