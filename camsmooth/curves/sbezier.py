"""Spherical Bezier orientation curves (Shoemake 1985, section 4).

Each segment between keys ``q_n`` and ``q_{n+1}`` is a cubic Bezier curve on S^3 with the
inner control points ``a_n`` and ``b_{n+1}``, evaluated by De Casteljau's construction with
slerp in place of linear interpolation (paper 4.3). The control points follow paper 4.2 and
4.4, generalised to uneven key times:

Paper (keys one time unit apart)::

    a_n = Bisect(Double(q_{n-1}, q_n), q_{n+1}),  b_n = Double(a_n, q_n),
    both then truncated to a third of their arc from q_n.

In the tangent space at ``q_n`` (``v_in = log(q_{n-1}* q_n)``, ``v_out = log(q_n* q_{n+1})``):
``Double(q_{n-1}, q_n) = q_n exp(v_in)``, so ``a_n = q_n m^(1/3)`` and ``b_n = q_n m^(-1/3)``
with ``m = normalize(exp(v_in) + exp(v_out))``.

Time-aware construction (ours), for key times ``t_n`` and steps ``h_n = t_{n+1} - t_n``:
the incoming and outgoing arcs are rescaled to a common step ``hbar = (h_{n-1} + h_n)/2``
and averaged with Bessel's weights (the derivative of the parabola through three keys)::

    m   = normalize(w_in exp(v_in hbar/h_{n-1}) + w_out exp(v_out hbar/h_n)),
          w_in = h_n/(h_{n-1}+h_n), w_out = h_{n-1}/(h_{n-1}+h_n)
    a_n = q_n exp( log(m) h_n/hbar / 3),   b_n = q_n exp(-log(m) h_{n-1}/hbar / 3)

For even steps ``hbar/h = 1`` and the weights are 1/2, so this *is* the paper's construction.
Since ``dq/dt`` leaves ``q_n`` as ``q_n log(m)/hbar`` on both sides, the angular velocity is
continuous in seconds at every key, whatever the steps.

End conditions (the paper is silent on the first and last keys):

* ``natural`` (default): zero second derivative of the control polygon at the ends,
  ``a_0 = Slerp(q_0, b_1; 1/2)`` (the spherical form of ``P1 = (P0 + P2)/2``);
  two keys give constant-speed slerp.
* ``clamped``: at rest at the ends, ``a_0 = q_0`` and ``b_N = q_N`` (zero angular velocity).
* ``closed``: a loop; the last key must be the first rotation again, and the join gets the
  same time-aware tangent as an interior key, so the loop is C1 there too.

Evaluation is written against the array API (:func:`camsmooth.geometry.quaternion.namespace`):
the same code runs on NumPy and torch, and NumPy input never loads array_api_compat.
Derivatives (angular velocity, acceleration, jerk) are exact, through :mod:`camsmooth.curves.jets`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.curves import jets
from camsmooth.curves.gaps import bridge_orientations
from camsmooth.errors import CamsmoothError
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.lift import LiftReport, hemisphere_signs, lift
from camsmooth.geometry.quaternion import QuatArray, QuatLike
from camsmooth.timebase import format_seconds
from camsmooth.vocabulary import END_CONDITIONS

CLOSED_TOL_RAD = 1e-6  # how close the last key must be to the first for a closed curve


WRAP_ARC = np.pi / 2  # half-angle of a stretched arc beyond which exp() wraps: averaged linearly there


def tangent_control_points(q_prev: QuatArray, q_mid: QuatArray, q_next: QuatArray, h_in: QuatArray,
                           h_out: QuatArray) -> tuple[QuatArray, QuatArray]:
    """The control points ``(a_n, b_n)`` around keys ``q_mid`` (time-aware Shoemake).

    ``h_in``, ``h_out``: the time steps before and after each key (seconds).
    """
    xp = qt.namespace(q_mid, h_in)
    v_in = qt.log(qt.multiply(qt.conjugate(q_prev), q_mid))
    v_out = qt.log(qt.multiply(qt.conjugate(q_mid), q_next))
    span = h_in + h_out
    hbar = span / 2.0
    w_in = (h_out / span)[..., None]
    w_out = (h_in / span)[..., None]
    s_in, s_out = (hbar / h_in)[..., None], (hbar / h_out)[..., None]
    m = w_in * qt.exp(v_in * s_in) + w_out * qt.exp(v_out * s_out)
    L = qt.log(m / xp.sqrt(xp.sum(m * m, axis=-1, keepdims=True)))
    # Next to a step many times longer than its neighbour the stretched arc can pass a half
    # turn, and exp() wraps it: there the average is taken in the tangent space instead
    # (the same to second order in the arcs, and defined however long the step). Arcs that
    # are not stretched (even steps: the paper's construction) never take this branch.
    far = ((xp.sqrt(xp.sum(v_in * v_in, axis=-1, keepdims=True)) * s_in > WRAP_ARC) & (s_in > 1.0)) | (
        (xp.sqrt(xp.sum(v_out * v_out, axis=-1, keepdims=True)) * s_out > WRAP_ARC) & (s_out > 1.0))
    linear = w_in * v_in * s_in + w_out * v_out * s_out
    # ... at most a half turn, as log(m) is, so that the control points' arcs never wrap
    size = xp.sqrt(xp.sum(linear * linear, axis=-1, keepdims=True))
    linear = linear * xp.minimum(1.0, WRAP_ARC / xp.maximum(size, 1e-300))
    L = xp.where(far, linear, L)
    a = qt.multiply(q_mid, qt.exp(L * (h_out / hbar)[..., None] / 3.0))
    b = qt.multiply(q_mid, qt.exp(-L * (h_in / hbar)[..., None] / 3.0))
    return a, b


def control_points(times: QuatArray, keys: QuatArray, end: str = "natural",
                   breaks: ArrayLike | None = None) -> tuple[QuatArray, QuatArray]:
    """Inner control points of every segment: ``A[n] = a_n``, ``B[n] = b_{n+1}``.

    ``keys`` must already be lifted (consecutive dot products >= 0). Shapes: ``times (N,)``,
    ``keys (N, 4)``; returns two ``(N-1, 4)`` arrays. ``breaks``: segments that are gaps,
    bridged on the geodesic (:mod:`camsmooth.curves.gaps`; NumPy only).
    """
    a, b = _control_points(times, keys, end)
    if breaks is not None and len(breaks):
        bridge_orientations(np.asarray(times), keys, a, b, np.asarray(breaks, dtype=np.intp))
    return a, b


def _control_points(times: QuatArray, keys: QuatArray, end: str) -> tuple[QuatArray, QuatArray]:
    xp = qt.namespace(times, keys)
    if end not in END_CONDITIONS:
        raise CamsmoothError(f"unknown end condition {end!r}; choose one of {', '.join(END_CONDITIONS)}")
    n = keys.shape[0]
    h = times[1:] - times[:-1]
    if n == 2:
        if end == "clamped":
            return keys[:1], keys[1:]
        if end == "closed":
            raise CamsmoothError("a closed curve needs at least 3 keys (the last equal to the first)")
        third = xp.asarray([1.0 / 3.0], dtype=keys.dtype)
        return qt.slerp(keys[:1], keys[1:], third), qt.slerp(keys[:1], keys[1:], 2.0 * third)
    a_mid, b_mid = tangent_control_points(keys[:-2], keys[1:-1], keys[2:], h[:-1], h[1:])
    if end == "closed":
        s = xp.where(qt.dot(keys[-1], keys[0]) < 0, -1.0, 1.0)
        a_j, b_j = tangent_control_points(keys[-2:-1], keys[-1:], s * keys[1:2], h[-1:], h[:1])
        a0, b_last = s * a_j, b_j
    elif end == "clamped":
        a0, b_last = keys[:1], keys[-1:]
    else:  # natural: a_0 = Slerp(q_0, b_1; 1/2), b_N = Slerp(q_N, a_{N-1}; 1/2)
        half = xp.asarray([0.5], dtype=keys.dtype)
        a0 = qt.slerp(keys[:1], b_mid[:1], half)
        b_last = qt.slerp(keys[-1:], a_mid[-1:], half)
    return xp.concat([a0, a_mid], axis=0), xp.concat([b_mid, b_last], axis=0)


def de_casteljau(q0: QuatArray, a: QuatArray, b: QuatArray, q1: QuatArray, u: QuatArray) -> QuatArray:
    """One spherical Bezier segment at local parameters ``u`` in [0, 1] (paper 4.3)."""
    p01 = qt.slerp(q0, a, u)
    p11 = qt.slerp(a, b, u)
    p21 = qt.slerp(b, q1, u)
    p02 = qt.slerp(p01, p11, u)
    p12 = qt.slerp(p11, p21, u)
    return qt.slerp(p02, p12, u)


def de_casteljau_rows(q0: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64],
                      q1: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`de_casteljau` on component-first rows ``(4, m)`` (NumPy), ``(4, m)``: the same
    values, by :func:`~camsmooth.geometry.quaternion.slerp_rows` (by :func:`de_casteljau`
    where a slerp meets exactly opposite points)."""
    q = _de_casteljau_rows(q0, a, b, q1, u)
    return de_casteljau(q0.T, a.T, b.T, q1.T, u).T if q is None else q


def _de_casteljau_rows(q0: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64],
                       q1: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """:func:`de_casteljau_rows`, or ``None`` where a slerp meets exactly opposite points."""
    p01 = qt.slerp_rows(q0, a, u)
    p11 = qt.slerp_rows(a, b, u)
    p21 = qt.slerp_rows(b, q1, u)
    if p01 is None or p11 is None or p21 is None:
        return None
    p02 = qt.slerp_rows(p01, p11, u)
    p12 = qt.slerp_rows(p11, p21, u)
    return None if p02 is None or p12 is None else qt.slerp_rows(p02, p12, u)


def de_casteljau_jet(q0: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64],
                     q1: NDArray[np.float64], u: NDArray[np.float64], order: int) -> jets.Jet:
    """Taylor coefficients in ``u`` (``(order+1, N, 4)``) of a segment at ``u``."""
    c = [jets.constant(x, order) for x in (q0, a, b, q1)]
    uj = jets.variable(u, order)
    p01 = jets.slerp_jet(c[0], c[1], uj)
    p11 = jets.slerp_jet(c[1], c[2], uj)
    p21 = jets.slerp_jet(c[2], c[3], uj)
    p02 = jets.slerp_jet(p01, p11, uj)
    p12 = jets.slerp_jet(p11, p21, uj)
    return jets.slerp_jet(p02, p12, uj)


class KnotCurve:
    """What every curve on knots shares: ``times`` (the knots, seconds) and ``keys``."""

    times: QuatArray
    keys: QuatArray

    def __len__(self) -> int:
        return int(self.keys.shape[0])

    @property
    def t_start(self) -> float:
        return float(self.times[0])

    @property
    def t_end(self) -> float:
        return float(self.times[-1])


class SphericalBezier(KnotCurve):
    """A C1 orientation curve through unit-quaternion keys at given times.

    ``times (N,)`` seconds, strictly increasing; ``quaternions (N, 4)`` wxyz, any signs (they
    are lifted onto one hemisphere chain first; see :attr:`lift_report`). Evaluating returns
    unit quaternions on the lifted chain.
    """

    def __init__(self, times: QuatLike, quaternions: QuatLike, end: str = "natural",
                 breaks: ArrayLike | None = None) -> None:
        t = qt.asarray(times)
        q = qt.asquat(quaternions)
        xp = qt.namespace(t)
        n = q.shape[0]
        if n < 2:
            raise CamsmoothError(f"an orientation curve needs at least 2 keys, got {n}")
        if t.shape[0] != n:
            raise CamsmoothError(f"{t.shape[0]} key times for {n} key rotations")
        if not bool(xp.all(t[1:] > t[:-1])):
            raise CamsmoothError("key times must increase strictly")
        q = qt.normalize(q)
        if qt.is_tensor(q):
            lifted, report = q * hemisphere_signs(q)[:, None], None  # the tensor path: no report
        else:
            lifted, report = lift(q, t)
        if end == "closed" and float(qt.angle(lifted[0], lifted[-1])) > CLOSED_TOL_RAD:
            raise CamsmoothError(
                "end='closed' needs the last key to repeat the first rotation "
                f"(they differ by {np.degrees(float(qt.angle(lifted[0], lifted[-1]))):.3g} deg)"
            )
        self.times = t
        self.keys = lifted
        self.end = end
        self.lift_report: LiftReport | None = report
        self.breaks = np.zeros(0, np.intp) if breaks is None else np.asarray(breaks, dtype=np.intp)
        self.a, self.b = control_points(t, lifted, end, self.breaks)

    def locate(self, t: QuatLike, clamp: bool = False) -> tuple[QuatArray, QuatArray]:
        """Segment indices and local parameters ``u`` in [0, 1] of times ``t``."""
        idx, u, _ = locate_segments(self.times, t, clamp)
        return idx, u

    def evaluate(self, t: QuatLike, clamp: bool = False) -> QuatArray:
        """Exact orientations ``(M, 4)`` at times ``t``, by De Casteljau with slerp."""
        xp = qt.namespace(self.times)
        idx, u = self.locate(t, clamp)
        return de_casteljau(
            xp.take(self.keys, idx, axis=0),
            xp.take(self.a, idx, axis=0),
            xp.take(self.b, idx, axis=0),
            xp.take(self.keys, idx + 1, axis=0),
            u,
        )

    __call__ = evaluate

    def time_jet(self, t: ArrayLike, order: int, clamp: bool = False) -> NDArray[np.float64]:
        """Taylor coefficients in *time* (``q^(k)(t)/k!``), shape ``(order+1, M, 4)``. NumPy."""
        idx, u = self.locate(t, clamp)
        idx = np.asarray(idx)
        u = np.asarray(u)
        jet = de_casteljau_jet(self.keys[idx], self.a[idx], self.b[idx], self.keys[idx + 1], u, order)
        h = (self.times[idx + 1] - self.times[idx])[None, :, None]
        return jet / h ** np.arange(order + 1)[:, None, None]

    def _omega_jet(self, t: ArrayLike, order: int, clamp: bool) -> NDArray[np.float64]:
        q = self.time_jet(t, order + 1, clamp)
        w = 2.0 * jets.quat_mul(jets.derivative(q), qt.conjugate(q)[: order + 1])
        return w[..., 1:]

    def angular_velocity(self, t: ArrayLike, clamp: bool = False) -> NDArray[np.float64]:
        """World-frame angular velocity ``omega`` (rad/s), ``dR/dt = [omega]x R``; exact."""
        return self._omega_jet(t, 0, clamp)[0]

    def angular_acceleration(self, t: ArrayLike, clamp: bool = False) -> NDArray[np.float64]:
        """``d omega / dt`` in rad/s^2 (world frame); exact."""
        return self._omega_jet(t, 1, clamp)[1]

    def angular_jerk(self, t: ArrayLike, clamp: bool = False) -> NDArray[np.float64]:
        """``d^2 omega / dt^2`` in rad/s^3 (world frame); exact."""
        return 2.0 * self._omega_jet(t, 2, clamp)[2]


def locate_segments(knots: QuatArray, t: QuatLike,
                    clamp: bool = False) -> tuple[QuatArray, QuatArray, QuatArray]:
    """For times ``t``: segment indices, local parameters ``u`` in [0, 1] and segment lengths.

    Shared by every curve on knots. Times outside ``[knots[0], knots[-1]]`` are an error
    unless ``clamp`` (then they hold the end values).
    """
    xp = qt.namespace(knots)
    t = _as_times(t, knots)
    check_range(t, float(knots[0]), float(knots[-1]), clamp)
    idx = xp.clip(xp.searchsorted(knots, t, side="right") - 1, 0, knots.shape[0] - 2)
    t0 = xp.take(knots, idx)
    h = xp.take(knots, idx + 1) - t0
    return idx, xp.clip((t - t0) / h, 0.0, 1.0), h


def _as_times(t: QuatLike, like: QuatArray) -> QuatArray:
    """Times ``t`` as a flat array of the knots' kind: float64 NumPy, or a tensor of their dtype."""
    if qt.is_tensor(like):
        xp = qt.namespace(like)
        return xp.reshape(xp.asarray(t, dtype=like.dtype, device=like.device), (-1,))
    return np.asarray(t, dtype=np.float64).reshape(-1)


def check_range(t: QuatArray, t_start: float, t_end: float, clamp: bool) -> None:
    """Raise a clear error for times outside ``[t_start, t_end]`` unless clamping."""
    if clamp or t.shape[0] == 0:
        return
    span = t_end - t_start
    tol = 1e-9 * max(span, 1.0)
    lo, hi = float(t.min()), float(t.max())
    if lo < t_start - tol or hi > t_end + tol:
        bad = lo if lo < t_start - tol else hi
        raise CamsmoothError(
            f"time {format_seconds(bad)} s is outside the path [{format_seconds(t_start)}, "
            f"{format_seconds(t_end)}] s (pass clamp=True to hold the end poses)"
        )


BLOCK = 16384  # keys or samples per block below: one block's temporaries stay in cache
ROWS_BLOCK = 4096  # samples per block of De Casteljau on component rows (measured best)


def control_points_blocked(times: NDArray[np.float64], keys: NDArray[np.float64], end: str = "natural",
                           block: int = BLOCK, breaks: ArrayLike | None = None,
                           ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`control_points` (NumPy), computed ``block`` keys at a time.

    Each block sees one more key on either side, so its interior control points are those
    of the whole curve, and the first and last blocks hold the real ends: the values are the
    same as :func:`control_points`, but the temporaries of a block stay in cache, so the
    cost per key does not grow with the number of keys. NumPy only. A closed curve couples
    its two ends and is computed in one piece.
    """
    n = keys.shape[0]
    if end == "closed":
        return control_points(times, keys, end, breaks)
    a_out = np.empty((n - 1, 4))
    b_out = np.empty((n - 1, 4))
    for s in range(0, n - 1, block):
        e = min(s + block, n - 1)  # segments s .. e-1
        lo, hi = max(s - 1, 0), min(e + 1, n - 1)  # the keys a block needs, inclusive
        # components as contiguous rows (an (m, 4) view of a (4, m) copy): faster slices
        a, b = control_points(times[lo : hi + 1], np.ascontiguousarray(keys[lo : hi + 1].T).T, end)
        # local segment j is global lo + j: drop the block's own (false) end conditions
        a_out[s:e] = a[s - lo : e - lo]
        b_out[s:e] = b[s - lo : e - lo]
    if breaks is not None and len(breaks):
        bridge_orientations(times, keys, a_out, b_out, np.asarray(breaks, dtype=np.intp))
    return a_out, b_out


class LocatedEvaluator:
    """De Casteljau at samples whose segments and local parameters are known, on
    component-first copies of a curve's ``keys (K, 4)`` and control points ``a``, ``b``
    (``(K-1, 4)``, from :func:`control_points`), made once.

    Making it is O(keys) (the copies); each call is then O(samples), evaluated ``block``
    samples at a time with each quaternion component a contiguous row: the slerps
    (:func:`~camsmooth.geometry.quaternion.slerp_rows`) then work on rows that stay in
    cache, about twice as fast as :meth:`SphericalBezier.evaluate` on ``(M, 4)`` rows, and
    flat in cost per sample. Calls give the values of :meth:`SphericalBezier.evaluate`
    (the same operations in the same order). NumPy only.
    """

    def __init__(self, keys: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> None:
        copies = (np.ascontiguousarray(np.asarray(x, dtype=np.float64).T) for x in (keys, a, b))
        self.kt, self.at, self.bt = copies

    def __call__(self, idx: NDArray[np.intp], u: NDArray[np.float64], out: NDArray[np.float64] | None = None,
                 block: int = ROWS_BLOCK) -> NDArray[np.float64]:
        """Orientations ``(M, 4)`` at segments ``idx`` and parameters ``u`` (from
        :func:`locate_segments`), into ``out`` when given."""
        out = np.empty((len(idx), 4)) if out is None else out
        kt, at, bt = self.kt, self.at, self.bt
        for s in range(0, len(idx), block):
            i = idx[s : s + block]
            rows = (np.take(kt, i, axis=1), np.take(at, i, axis=1), np.take(bt, i, axis=1),
                    np.take(kt, i + 1, axis=1))
            out[s : s + block] = de_casteljau_rows(*rows, u[s : s + block]).T
        return out


def evaluate_located(keys: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64],
                     idx: NDArray[np.intp], u: NDArray[np.float64], block: int = ROWS_BLOCK,
                     ) -> NDArray[np.float64]:
    """De Casteljau at samples whose segments ``idx`` and local parameters ``u`` are known
    (from :func:`locate_segments`): ``LocatedEvaluator(keys, a, b)(idx, u)``, the values of
    :meth:`SphericalBezier.evaluate`. Its copies cost O(keys): a caller evaluating few
    samples of a long curve many times keeps one :class:`LocatedEvaluator` instead."""
    return LocatedEvaluator(keys, a, b)(idx, u, block=block)
