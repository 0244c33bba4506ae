"""The rotation fit on the group: spherical Bezier curves on fixed knots evaluated at fixed
samples, the roughness of the keys, and Gauss-Newton in the keys' tangent spaces.

Keys are wxyz world_from_cam quaternions; residuals and steps rotation vectors in radians
(body frame); knots in seconds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from camsmooth.curves.sbezier import BLOCK, control_points_blocked, evaluate_located, locate_segments
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.lift import hemisphere_signs
from camsmooth.vocabulary import EndCondition

Array = NDArray[np.float64]


def rows_first(x: Array) -> Array:
    """The same ``(m, 4)`` values with each component a contiguous row (a view of a
    ``(4, m)`` copy): the quaternion functions slice components, which is then fast."""
    return np.ascontiguousarray(x.T).T


def residuals_to(r: Array, y: Array) -> Array:
    """Rotation vectors ``2 log(r^-1 y)`` from rotations ``r`` to ``y`` (``(N, 4)`` each),
    radians, on the short arc: ``qt.log(qt.multiply(qt.conjugate(r), y))`` with the sign of
    ``w`` made positive, in blocks (the temporaries of a block stay in cache)."""
    out = np.empty((len(r), 3))
    for s in range(0, len(r), BLOCK):
        conj = rows_first(r[s : s + BLOCK])
        conj[:, 1:] *= -1.0
        d = rows_first(qt.multiply(conj, rows_first(y[s : s + BLOCK])))
        d *= np.where(d[:, :1] < 0, -1.0, 1.0)
        out[s : s + BLOCK] = 2.0 * qt.log(d)
    return out


@dataclass(frozen=True, eq=False)
class KeyedCurve:
    """A spherical Bezier on a :class:`FrameCurve`'s knots: lifted unit ``keys (K, 4)`` and
    the inner control points ``a``, ``b`` (``(K-1, 4)``, as :func:`control_points`), or
    ``None`` when every sample is at a knot (the curve's values there are its keys)."""

    keys: Array
    a: Array | None
    b: Array | None


class FrameCurve:
    """Spherical Bezier curves on fixed knots, evaluated at fixed sample times.

    A Gauss-Newton fit evaluates a new curve at the same samples in every step. What does
    not change is found once: each sample's segment and local parameter. A curve is then
    its keys and control points (:meth:`curve`, the values :class:`SphericalBezier` would
    hold) and its samples come block by block (:func:`evaluate_located`): the same values
    as ``SphericalBezier(knots, keys, end).evaluate(times, clamp=True)``, at a cost per
    sample that does not grow with the number of samples.

    A sample at a knot (``u`` 0, or 1 on the last segment, clamped ends included) takes the
    key itself: a Bezier passes through its keys, and with a knot on every frame (the
    smoother's default) the control points are then never needed during a fit.
    """

    def __init__(self, knots: Array, times: Array, end: EndCondition,
                 breaks: NDArray[np.intp] | None = None) -> None:
        self.knots = knots
        self.end = end
        self.breaks = breaks
        self.seg, self.u, _ = locate_segments(knots, times, clamp=True)
        at_start, at_end = self.u == 0.0, self.u == 1.0
        self.knot = self.seg + at_end  # the knot of a sample at one (meaningless elsewhere)
        self.between = np.flatnonzero(~(at_start | at_end))  # the samples between knots

    def curve(self, keys: Array) -> KeyedCurve:
        """Normalised and hemisphere-lifted ``keys`` (as :class:`SphericalBezier` does) and
        their control points (``None`` when no sample lies between knots)."""
        q = qt.normalize(rows_first(np.asarray(keys, dtype=np.float64)))  # same values, faster
        q *= hemisphere_signs(q)[:, None]  # the signs of lift(), without its report
        if len(self.between) == 0:
            return KeyedCurve(q, None, None)
        a, b = control_points_blocked(self.knots, q, self.end, block=BLOCK, breaks=self.breaks)
        return KeyedCurve(q, a, b)

    def evaluate(self, c: KeyedCurve) -> Array:
        """Orientations ``(N, 4)`` at the samples."""
        if len(self.between) == 0:
            return c.keys[self.knot]
        if c.a is None or c.b is None:
            raise ValueError("this curve was built without control points")
        if len(self.between) == len(self.u):
            return evaluate_located(c.keys, c.a, c.b, self.seg, self.u, block=BLOCK)
        out = c.keys[self.knot]
        out[self.between] = evaluate_located(c.keys, c.a, c.b, self.seg[self.between], self.u[self.between],
                                             block=BLOCK)
        return out


def interpolate_at(times: Array, quaternions: Array, at: Array) -> Array:
    """``SphericalBezier(times, quaternions, "natural").evaluate(at, clamp=True)``, with the
    control points and the evaluation in blocks (flat cost per sample)."""
    on = FrameCurve(times, at, "natural")
    return on.evaluate(on.curve(quaternions))


def key_roughness(keys: Any, knots: Array, order: int) -> Any:
    """The ``order``-th divided difference of the keys on the rotation group, from the
    angular-velocity samples ``w_k = 2 log(Q_k^-1 Q_{k+1}) / h_k`` (then divided differences
    as :func:`~camsmooth.fitting.smoothing.banded.difference_operator`, so that this is the
    nonlinear form of the same rows). Increments are subtracted as vectors: exact for the
    neighbouring pair (a rotation increment is the same vector in the body frames at both of
    its ends), first-order otherwise, which is all a penalty needs. ``keys``: NumPy or torch."""
    t = np.asarray(knots, dtype=np.float64)
    if not qt.is_tensor(keys):
        keys = rows_first(np.asarray(keys, dtype=np.float64))  # the same values, faster
    w = 2.0 * qt.log(qt.multiply(qt.conjugate(keys[:-1]), keys[1:]))
    for k in range(1, order + 1):  # slicing, not np.diff: the same code serves torch tensors
        span = (t[k:] - t[:-k])[:, None] / k
        span = keys.new_tensor(span) if qt.is_tensor(keys) else span
        w = w / span if k == 1 else (w[1:] - w[:-1]) / span
    return w


class TangentSolver(Protocol):
    """The linear algebra of one rotation fit, as :func:`gauss_newton_rotations` uses it.

    Two implementations: :class:`BandedTangentSolver` (NumPy, banded normal equations) and
    the dense torch one of :mod:`camsmooth.fitting.torch_backend`. Arrays are the backend's
    (NumPy arrays or tensors); keys are wxyz world_from_cam quaternions, residuals and steps
    rotation vectors in radians, ``knots`` a uniform grid in seconds."""

    knots: Array  # (K,) s, NumPy on both backends
    order: int  # the penalised difference's order

    def curve(self, keys: Any) -> Any:
        """The curve through ``keys (K, 4)``; its ``keys`` attribute holds them normalised and
        hemisphere-lifted (the chart the step is taken in)."""
        ...

    def residuals(self, curve: Any) -> tuple[Any, Any]:
        """``(e (N, 3), r (N, 4))``: ``2 log(R(t)^-1 y)`` at the samples, and ``R(t)``."""
        ...

    def set_weights(self, w: Any) -> None:
        """Per-sample weights ``w (N,)`` for the following :meth:`solve` calls."""
        ...

    def solve(self, e: Any, g: Any | None, lam: float) -> Any:
        """The step ``delta (K, 3)`` of ``(B^T W B + lam P) delta = B^T W e - lam D^T H g``
        (no offset for ``g=None``)."""
        ...


Reweight = Callable[[Array, Array], tuple[Array, bool]]


@dataclass(frozen=True, eq=False)
class GaussNewtonResult:
    """The last step's curve, its residuals ``e (N, 3)`` and orientations ``r (N, 4)`` at the
    samples, and the weights ``w (N,)`` it was fitted with."""

    curve: Any
    e: Any
    r: Any
    w: Any


def gauss_newton_rotations(
    solver: TangentSolver,
    keys0: Any,
    w0: Any,
    lam: float,
    *,
    iterations: int,
    tol_rad: float,
    reweight: Reweight | None = None,
) -> GaussNewtonResult:
    """Gauss-Newton in the key tangent spaces: each step fits the residual rotation vectors
    with corrections ``delta_k`` (key body frames, rad) under the penalty on
    :func:`key_roughness`, and moves the keys by ``exp(delta / 2)``.

    Stops when the largest correction is below ``tol_rad`` (and, with ``reweight``, the
    weights have settled) or after ``iterations`` steps. ``reweight(e, w) -> (w_new,
    settled)`` runs from the second step on (the chart settles first); the weights are
    handed to the solver again only when the loop goes on."""
    penalised = len(solver.knots) > solver.order
    curve = solver.curve(keys0)
    e, r = solver.residuals(curve)
    w = w0
    solver.set_weights(w)
    for it in range(iterations):
        g = key_roughness(curve.keys, solver.knots, solver.order) if penalised else None
        delta = solver.solve(e, g, lam)
        curve = solver.curve(qt.multiply(curve.keys, qt.exp(0.5 * delta)))
        e, r = solver.residuals(curve)
        converged = float(abs(delta).max()) < tol_rad
        if reweight is not None and it >= 1:
            w_new, settled = reweight(e, w)
            converged = converged and settled
            w = w_new
            if not converged:
                solver.set_weights(w)
        if converged:
            break
    return GaussNewtonResult(curve, e, r, w)
