"""Smoothing noisy poses: a penalised, robust least-squares fit of the path's keys.

Interpolating noisy poses (the paper's method) reproduces the noise. Here the keys of the
path sit on a regular grid of knots (every few frames) and their values are chosen to fit
the data in the least-squares sense with a roughness penalty, robustly:

* **Positions**: the C1 Hermite curve with Bessel tangents is linear in its key values, so
  ``p(t_i) = sum_k B_ik P_k`` with a banded ``B`` (four keys per sample). The fit minimises
  ``sum_i w_i |p(t_i) - y_i|^2 + lam * sum_k h |D3 P_k|^2`` where ``D3`` is the third
  divided difference of the keys (a jerk estimate: the penalty is about ``lam`` times the
  integral of the squared third derivative). Penalising jerk rather than acceleration
  leaves steady turns alone (a circle at constant speed has acceleration but little jerk),
  so the fit is not pulled inwards on fast turns. The normal equations are banded: O(N)
  work and memory.
* **Orientations**: the same problem on the rotation group, by Gauss-Newton in the tangent
  spaces of the current keys: corrections ``delta_k`` (rotation vectors, key body frames)
  fit the residual rotation vectors ``2 log(R(t_i)^-1 y_i)`` through the same ``B``, and the
  penalty acts on the second differences of the keys' angular velocities
  ``w_k = 2 log(Q_k^-1 Q_{k+1}) / h``. A few iterations converge.
* **Robustness**: outliers are found before any fit, each frame against its neighbours
  (:mod:`camsmooth.fitting.outliers`), then as spikes against a pilot fit; rejected frames and time
  gaps are bridged by the curve through the kept frames, at a small weight, so no stretch is
  ever free (listed and reported). Quaternion signs are lifted first. The design, and why
  the fit's own residuals are not used to reject frames: ``docs/design.md``.

The smoothing level is a time scale ``tau`` in seconds: motions with periods shorter than
``tau`` are attenuated by more than half (the penalised fit's response is
``1/(1 + lam_c omega^6)`` with ``lam_c = (tau/2 pi)^6``). ``auto`` picks ``tau`` for
rotation and position separately by cross-validation (every fifth frame held out in turn;
the smallest level within a quarter standard error of the best), lowers it while the
residuals exceed the noise (the discrepancy principle), and relaxes the penalty locally
where the residuals still look like motion or the fit bends more than the input did.

Cost: linear in the number of samples, in time and memory, at a flat cost per sample. The
knots and sample times of a fit do not change between its Gauss-Newton steps, reweightings,
folds and levels, so what depends only on them is found once: the scatter pattern of the
banded normal equations (:class:`BandScatter`) and each sample's segment on the curve
(:class:`FrameCurve`). Curves are evaluated block by block on contiguous components, so the
temporaries stay in cache whatever the length; the latest rotation fit's curve at the samples
is kept (:class:`SampleFrames`) for the checks that follow it; a fold predicts its held-out
samples only. The sums run in the order of the straightforward assembly: same results.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from math import comb
from typing import Any, Protocol, cast

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solveh_banded

from camsmooth.curves.hermite import HermiteCurve
from camsmooth.curves.kinds import DEFAULT_TANGENTS, orientation_curve
from camsmooth.curves.path import PosePath
from camsmooth.curves.sbezier import (
    BLOCK,
    control_points_blocked,
    evaluate_located,
    locate_segments,
)
from camsmooth.errors import CamsmoothError
from camsmooth.fitting.options import (
    FRAME_CHOICES,
    Curve,
    EndCondition,
    Part,
    PositionTangents,
    SmoothEnd,
    SmoothFrame,
)
from camsmooth.fitting.outliers import (
    MAXWELL_MEDIAN,
    TUKEY_C,
    NeighbourTest,
    bends,
    rotation_steps,
    test_positions,
    test_rotations,
)
from camsmooth.fitting.reports import FitReport, HarmCheck, RelaxReport, SmoothingReport, frozen_array
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.lift import lift
from camsmooth.trajectory import Camera, Trajectory

Array = NDArray[np.float64]

AUTO_GRID = 17  # levels tried by the cross-validation
FOLDS = 5


# -- the linear machinery -------------------------------------------------------------------


@dataclass(frozen=True)
class Basis:
    """``B`` of the Hermite-Bessel curve: sample ``i`` depends on keys ``cols[i, :]``."""

    cols: NDArray[np.intp]  # (N, 4) key indices (clipped; unused slots have value 0)
    vals: Array  # (N, 4)
    n_keys: int


def hermite_basis(knots: Array, times: Array, end: EndCondition) -> Basis:
    """The banded basis of :class:`HermiteCurve` (Bessel tangents) on ``knots`` at ``times``.

    The curve is linear in its keys and a sample only sees four of them, so five curves with
    every fifth key set to one (no two of a colour share a sample) give all of ``B``.
    """
    k = len(knots)
    seg = np.clip(np.searchsorted(knots, times, side="right") - 1, 0, k - 2)
    cols = seg[:, None] + np.arange(-1, 3)[None, :]
    valid = (cols >= 0) & (cols < k)
    colours = np.arange(k) % 5
    per_colour = np.stack(
        [
            HermiteCurve(knots, (colours == c).astype(float)[:, None], end).evaluate(times, clamp=True)[:, 0]
            for c in range(5)
        ]
    )  # (5, N)
    cc = np.clip(cols, 0, k - 1)
    vals = per_colour[cc % 5, np.arange(len(times))[:, None]]
    vals = np.where(valid, vals, 0.0)
    return Basis(cc, vals, k)


def difference_operator(knots: Array, order: int) -> tuple[NDArray[np.intp], Array, Array]:
    """Rows of the ``order``-th divided difference on regular knots:
    ``(cols (K-order, order+1), coefficients, weights h)``, so ``sum_rows w |D x|^2``
    approximates ``integral |x^(order)|^2 dt``."""
    h = float(knots[1] - knots[0])
    binom = np.array([(-1.0) ** (order - j) * comb(order, j) for j in range(order + 1)])
    rows = len(knots) - order
    cols = np.arange(rows)[:, None] + np.arange(order + 1)[None, :]
    coef = np.tile(binom / h**order, (rows, 1))
    return cols, coef, np.full(rows, h)


class BandScatter:
    """``sum_rows w (vals_a vals_b)`` into upper banded storage at ``(cols_a, cols_b)``,
    with the scatter found once.

    Rows ``r`` touch the matrix entries ``(cols[r, a], cols[r, b])``; that pattern does not
    change between the Gauss-Newton steps, reweightings and folds of a fit, only the
    weights do. In a banded basis nearly every row has ``cols[r, b] - cols[r, a] = b - a``,
    so the product of columns ``a, b`` lands on super-diagonal ``b - a`` in column
    ``cols[r, b]``: one ``bincount`` per column pair, with nothing stored. The few other rows
    (columns clipped at the ends) have their places stored here. Each entry sums its rows
    in row order and the pairs in order, as a per-pair, per-offset ``bincount`` would.
    """

    def __init__(self, cols: NDArray[np.intp], n: int, u: int = 3) -> None:
        self.shape = (u + 1, n)
        self.cols_t = np.ascontiguousarray(cols.T)  # (width, rows), each column contiguous
        width = cols.shape[1]
        # per column pair (a, b): rows off the regular diagonal, their flat places in the
        # band, and whether each counts twice (coinciding columns: both cross products)
        self.pairs: list[tuple[int, int, NDArray[np.intp], NDArray[np.intp], Array]] = []
        for a in range(width):
            for b in range(a, width):
                ca, cb = self.cols_t[a], self.cols_t[b]
                hi = np.maximum(ca, cb)
                off = hi - np.minimum(ca, cb)
                if off.size and int(off.max()) > u:
                    raise ValueError(f"columns {int(off.max())} apart do not fit {u} super-diagonals")
                if b - a > u:
                    raise ValueError(f"columns {a} and {b} of a row cannot both fit {u} super-diagonals")
                odd = np.flatnonzero(cb - ca != b - a)
                factor = np.where((off[odd] == 0) & (a != b), 2.0, 1.0)
                self.pairs.append((a, b, odd, (u - off[odd]) * n + hi[odd], factor))

    def assemble(self, vals_t: Array, w: Array) -> Array:
        """``sum_rows w vals_a vals_b`` in upper banded storage; ``vals_t``: the values
        column-first, ``(width, rows)``."""
        u, n = self.shape[0] - 1, self.shape[1]
        ab = np.zeros(self.shape)
        for a, b, odd, flat, factor in self.pairs:
            contrib = w * vals_t[a] * vals_t[b]
            if len(odd):
                # entries of their own (no regular row shares them): added on their own
                ab += np.bincount(flat, weights=factor * contrib[odd], minlength=ab.size).reshape(self.shape)
                contrib[odd] = 0.0
            ab[u - (b - a)] += np.bincount(self.cols_t[b], weights=contrib, minlength=n)
        return ab


def _bincount_columns(cols_t: NDArray[np.intp], weights: Array, y: Array, n: int) -> Array:
    """``out[k, d] = sum_{r, a: cols[r, a] = k} weights[a, r] y[r, d]``, ``cols_t (width, rows)``."""
    out = np.zeros((n, y.shape[1]))
    y_t = np.ascontiguousarray(y.T)
    for a in range(cols_t.shape[0]):
        for d in range(y.shape[1]):
            out[:, d] += np.bincount(cols_t[a], weights=weights[a] * y_t[d], minlength=n)
    return out


class PenalisedSystem:
    """Banded normal equations ``(B^T W B + lam P) x = B^T W y - lam c`` for one problem.

    The sparsity pattern is fixed by the basis and the knots, so its scatter is found once
    (:class:`BandScatter`) and every assembly is linear in the number of samples."""

    def __init__(self, basis: Basis, knots: Array, order: int) -> None:
        self.order = order
        self.n = basis.n_keys
        # Column-first copies (each column contiguous); the basis keeps views of them, so the
        # values are held once.
        self._cols_t = np.ascontiguousarray(basis.cols.T)
        self._vals_t = np.ascontiguousarray(basis.vals.T)
        self.basis = Basis(self._cols_t.T, self._vals_t.T, basis.n_keys)
        self._data = BandScatter(self.basis.cols, self.n)
        pen = np.zeros((4, self.n))
        self.row_weights = np.ones(max(self.n - order, 0))
        if self.n > order:
            dcols, dcoef, self.dweight = difference_operator(knots, order)
            self._dcols_t = np.ascontiguousarray(dcols.T)
            self._dcoef_t = np.ascontiguousarray(dcoef.T)
            self.dcols, self.dcoef = self._dcols_t.T, self._dcoef_t.T
            self._penalty = BandScatter(self.dcols, self.n)
            pen = self._penalty.assemble(self._dcoef_t, self.dweight)
        self.penalty = pen
        self._uniform_penalty = pen

    def set_row_weights(self, f: Array | None) -> None:
        """Scale the penalty row by row (``None``: back to uniform): a level that varies
        along the path. Row ``r`` is the jerk of knots ``r .. r + order``."""
        if f is None or self.n <= self.order:
            self.row_weights = np.ones(max(self.n - self.order, 0))
            self.penalty = self._uniform_penalty
            return
        self.row_weights = np.asarray(f, dtype=np.float64)
        self.penalty = self._penalty.assemble(self._dcoef_t, self.dweight * self.row_weights)

    def data_matrix(self, w: Array) -> Array:
        """``B^T W B`` in upper banded storage ``(4, K)``; ``w``: per-sample weights."""
        return self._data.assemble(self._vals_t, w)

    def rhs(self, w: Array, y: Array) -> Array:
        """``B^T W y``, ``(K, d)``."""
        return _bincount_columns(self._cols_t, [w * v for v in self._vals_t], y, self.n)

    def penalty_rhs(self, g: Array) -> Array:
        """``P``-side offset ``D^T H g`` for an offset ``g (K-2, d)`` of the differences."""
        hw = self.dweight * self.row_weights
        return _bincount_columns(self._dcols_t, [hw * c for c in self._dcoef_t], g, self.n)

    def solve(self, data_ab: Array, rhs: Array, lam: float) -> Array:
        ab = data_ab + lam * self.penalty
        ridge = 1e-12 * max(float(ab[-1].max()), 1e-300)
        ab[-1] += ridge
        try:
            return solveh_banded(ab, rhs, lower=False, check_finite=False)
        except np.linalg.LinAlgError:
            raise CamsmoothError(
                "the smoothing problem is singular: too few usable poses for the keys"
            ) from None

    def rows(self, rows: NDArray[np.intp]) -> Basis:
        """The basis at the samples ``rows`` only (what a held-out fold is scored on)."""
        return Basis(self.basis.cols[rows], self.basis.vals[rows], self.n)

    def predict(self, x: Array, at: Basis | None = None) -> Array:
        """``B x`` at every sample, or at the samples of ``at`` (from :meth:`rows`), in blocks
        so that the ``(rows, 4, d)`` gather stays small."""
        vals, cols = (self.basis.vals, self.basis.cols) if at is None else (at.vals, at.cols)
        out = np.empty((len(vals),) + x.shape[1:])
        for s in range(0, len(vals), BLOCK):
            out[s : s + BLOCK] = np.einsum("nk,nkd->nd", vals[s : s + BLOCK], x[cols[s : s + BLOCK]])
        return out


INCONSISTENT_DEG = 15.0  # residual noise per axis beyond which there is no motion to smooth
MAX_REJECT = 0.2  # never reject more than about this fraction: beyond it, the model is off


def tukey_weights(r: Array, sigma: float) -> Array:
    """Tukey's biweight of residual norms ``r`` at scale ``sigma``: zero beyond
    ``TUKEY_C sigma``, or beyond 1.5 times the 80th percentile of ``r`` if that is larger
    (when a fifth of the frames look like outliers, the motion, not the frames, is what
    the fit misses: sparse, jerky real data)."""
    cut = max(TUKEY_C * sigma, 1.5 * float(np.quantile(r, 1.0 - MAX_REJECT)) if len(r) else 0.0, 1e-300)
    x = r / cut
    return np.where(x < 1.0, (1.0 - x * x) ** 2, 0.0)


def robust_sigma(r: Array, w: Array | None = None) -> float:
    """Per-axis noise scale from residual norms (median over the currently kept frames)."""
    keep = r if w is None else r[w > 0]
    if len(keep) == 0:
        return 0.0
    return float(np.median(keep)) / MAXWELL_MEDIAN


def level_to_lambda(tau: float, rate: float, order: int = 3) -> float:
    """Penalty weight for a smoothing time scale ``tau`` (s) at ``rate`` samples per second:
    the fit's response ``1/(1 + lam_c omega^(2 order))`` is one half at period ``tau``."""
    return rate * (tau / (2.0 * np.pi)) ** (2 * order)


# -- the two fits -----------------------------------------------------------------------------


def _rows_first(x: Array) -> Array:
    """The same ``(m, 4)`` values with each component a contiguous row (a view of a
    ``(4, m)`` copy): the quaternion functions slice components, which is then fast."""
    return np.ascontiguousarray(x.T).T


def _residuals_to(r: Array, y: Array) -> Array:
    """Rotation vectors ``2 log(r^-1 y)`` from rotations ``r`` to ``y`` (``(N, 4)`` each),
    radians, on the short arc: ``qt.log(qt.multiply(qt.conjugate(r), y))`` with the sign of
    ``w`` made positive, in blocks (the temporaries of a block stay in cache)."""
    out = np.empty((len(r), 3))
    for s in range(0, len(r), BLOCK):
        conj = _rows_first(r[s : s + BLOCK])
        conj[:, 1:] *= -1.0
        d = _rows_first(qt.multiply(conj, _rows_first(y[s : s + BLOCK])))
        d *= np.where(d[:, :1] < 0, -1.0, 1.0)
        out[s : s + BLOCK] = 2.0 * qt.log(d)
    return out


@dataclass(frozen=True, eq=False)
class KeyedCurve:
    """A spherical Bezier on a :class:`FrameCurve`'s knots: lifted unit ``keys (K, 4)`` and
    the inner control points ``a``, ``b`` (``(K-1, 4)``, as :func:`control_points`)."""

    keys: Array
    a: Array
    b: Array


class FrameCurve:
    """Spherical Bezier curves on fixed knots, evaluated at fixed sample times.

    A Gauss-Newton fit evaluates a new curve at the same samples in every step. What does
    not change is found once: each sample's segment and local parameter. A curve is then
    its keys and control points (:meth:`curve`, the values :class:`SphericalBezier` would
    hold) and its samples come block by block (:func:`evaluate_located`): the same values
    as ``SphericalBezier(knots, keys, end).evaluate(times, clamp=True)``, at a cost per
    sample that does not grow with the number of samples.
    """

    def __init__(self, knots: Array, times: Array, end: EndCondition) -> None:
        self.knots = knots
        self.end = end
        self.seg, self.u, _ = locate_segments(knots, times, clamp=True)

    def curve(self, keys: Array) -> KeyedCurve:
        """Normalised and hemisphere-lifted ``keys`` (as :class:`SphericalBezier` does) and
        their control points."""
        q = qt.normalize(np.asarray(keys, dtype=np.float64))
        # the signs of lift(): a cumulative product of the step signs (no report needed)
        step = np.where(np.einsum("ij,ij->i", q[1:], q[:-1]) < 0, -1.0, 1.0)
        q = q * np.concatenate([[1.0], np.cumprod(step)])[:, None]
        a, b = control_points_blocked(self.knots, q, self.end, block=BLOCK)
        return KeyedCurve(q, a, b)

    def evaluate(self, c: KeyedCurve) -> Array:
        """Orientations ``(N, 4)`` at the samples."""
        return evaluate_located(c.keys, c.a, c.b, self.seg, self.u, block=BLOCK)


def _interpolate_at(times: Array, quaternions: Array, at: Array) -> Array:
    """``SphericalBezier(times, quaternions, "natural").evaluate(at, clamp=True)``, with the
    control points and the evaluation in blocks (flat cost per sample)."""
    on = FrameCurve(times, at, "natural")
    return on.evaluate(on.curve(quaternions))


def key_roughness(keys: Any, knots: Array, order: int) -> Any:
    """The ``order``-th divided difference of the keys on the rotation group, from the
    angular-velocity samples ``w_k = 2 log(Q_k^-1 Q_{k+1}) / h`` (differenced ``order - 1``
    times). Increments are subtracted as vectors: exact for the neighbouring pair (a rotation
    increment is the same vector in the body frames at both of its ends), first-order
    otherwise, which is all a penalty needs."""
    h = float(knots[1] - knots[0])
    w = 2.0 * qt.log(qt.multiply(qt.conjugate(keys[:-1]), keys[1:])) / h
    for _ in range(order - 1):  # slicing, not np.diff: the same code serves torch tensors
        w = (w[1:] - w[:-1]) / h
    return w


_key_roughness = key_roughness  # the former private name, still imported by tests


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


def tukey_reweight(e: Array, w: Array) -> tuple[Array, bool]:
    """Tukey weights of the residual norms at their robust scale, and whether they equal ``w``."""
    r = np.linalg.norm(e, axis=1)
    w_new = tukey_weights(r, robust_sigma(r))
    return w_new, bool(np.allclose(w_new, w, atol=1e-6))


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


@dataclass
class FitResult:
    keys: Array
    weights: Array
    sigma: float
    tau: float
    cv: dict[float, float] | None = None


@dataclass(frozen=True, eq=False)
class SampleFrames:
    """A rotation fit's curve at the samples it was fitted to: residual rotation vectors
    ``e (N, 3)`` (rad) and orientations ``r (N, 4)``, so that the checks after a fit do not
    evaluate the curve again. Valid for that ``fit`` and observations ``y`` (the same
    objects)."""

    fit: FitResult
    y: Array
    e: Array
    r: Array


@dataclass(frozen=True, eq=False)
class Fold:
    """One cross-validation fold: its banded matrix ``ab`` and right-hand side ``rhs`` (the
    held-out samples at weight zero), and the held-out samples: their basis rows, values
    ``y`` and weights ``w``."""

    ab: Array
    rhs: Array
    held: Basis
    y: Array
    w: Array

    def error(self, predicted: Array) -> Array:
        """Weighted squared errors of predictions at the held-out samples."""
        r = predicted - self.y
        return self.w * np.sum(r * r, axis=1)


@dataclass(frozen=True, eq=False)
class CrossValidation:
    """Held-out errors of one part's fit at any levels, the folds built once.

    Calling it with levels ``taus`` (s) gives, per level, the weighted squared errors at
    the held-out samples, one per held-out frame (folds in order). ``pen_rhs``: the
    penalty's offset per unit of ``lam`` (a linearised rotation step), ``None`` for none.
    """

    system: PenalisedSystem
    folds: list[Fold]
    pen_rhs: Array | None
    rate: float
    order: int

    def __call__(self, taus: Array) -> dict[float, Array]:
        solve, predict, pen = self.system.solve, self.system.predict, self.pen_rhs
        scores = {}
        for tau in taus:
            lam = level_to_lambda(tau, self.rate, self.order)
            scores[float(tau)] = np.concatenate([
                f.error(predict(solve(f.ab, f.rhs if pen is None else f.rhs - lam * pen, lam), f.held))
                for f in self.folds
            ])
        return scores


class Smoother:
    """Robust penalised fits of orientations and positions on one knot grid."""

    def __init__(
        self, times: Array, quaternions: Array, positions: Array, knots: Array, end: SmoothEnd, order: int = 3
    ) -> None:
        self.t = times
        self.q = quaternions
        self.p = positions
        self.q0, self.p0 = quaternions, positions  # the primary candidates, kept when swapping
        self.knots = knots
        self.end = end
        self.rate = (len(times) - 1) / max(times[-1] - times[0], 1e-300)
        self.order = order
        self.system = PenalisedSystem(hermite_basis(knots, times, end), knots, order)
        self.frames = FrameCurve(knots, times, end)
        self._last: SampleFrames | None = None  # the latest rotation fit at the samples

    # positions ------------------------------------------------------------------------
    def fit_positions(self, tau: float, w0: Array, iterations: int = 10, robust: bool = True) -> FitResult:
        """Linear penalised least squares, reweighted (Tukey) until the weights settle."""
        lam = level_to_lambda(tau, self.rate, self.order)
        w = w0.copy()
        keys = np.zeros((len(self.knots), 3))
        sigma = 0.0
        for _ in range(iterations):
            keys = self.system.solve(self.system.data_matrix(w), self.system.rhs(w, self.p), lam)
            r = np.linalg.norm(self.system.predict(keys) - self.p, axis=1)
            sigma = robust_sigma(r)
            if not robust:
                break
            w_new = tukey_weights(r, sigma)
            if np.allclose(w_new, w, atol=1e-6):
                w = w_new
                break
            w = w_new
        return FitResult(keys, w, sigma, tau)

    def cv_positions(self, taus: Array, w: Array,
                     scored: NDArray[np.bool_] | None = None) -> dict[float, Array]:
        """Held-out squared errors of each level, one per held-out frame (folds in order).
        ``scored``: the frames whose held-out error counts (default: those with weight)."""
        return self.position_cross_validation(w, scored)(taus)

    def position_cross_validation(self, w: Array, scored: NDArray[np.bool_] | None = None) -> CrossValidation:
        """The cross-validation of the position fit with weights ``w`` (see :meth:`cv_positions`)."""
        return CrossValidation(self.system, self._folds(w, scored, self.p), None, self.rate, self.order)

    def _folds(self, w: Array, scored: NDArray[np.bool_] | None, y: Array) -> list[Fold]:
        """The ``FOLDS`` folds of fitting ``y`` (every fifth sample held out in turn)."""
        scored = w > 0 if scored is None else scored
        folds = []
        for fold in range(FOLDS):
            wf = self._fold_weights(w, fold)
            held = np.flatnonzero(scored & (wf == 0))
            folds.append(Fold(self.system.data_matrix(wf), self.system.rhs(wf, y), self.system.rows(held),
                              y[held], w[held]))
        return folds

    # orientations ---------------------------------------------------------------------
    def initial_keys(self, q_init: Array) -> Array:
        """Keys on the knots from the natural curve through ``q_init`` at the samples."""
        keys, _ = lift(_interpolate_at(self.t, q_init, self.knots))
        return keys

    def rotation_residuals(self, c: KeyedCurve) -> tuple[Array, Array]:
        """``(residual rotation vectors (N, 3) rad, orientations (N, 4))`` of curve ``c`` at
        the samples: ``2 log(R(t)^-1 y)`` (body frame of the curve)."""
        r = self.frames.evaluate(c)
        return _residuals_to(r, self.q), r

    def rotation_frames(self, fit: FitResult) -> tuple[Array, Array]:
        """``(residuals, orientations)`` at the samples of a rotation fit's curve: kept from
        the latest rotation fit on these samples and observations (what the checks after a
        fit ask for; one fit's worth, so that memory stays one copy), else evaluated."""
        last = self._last
        if last is not None and last.fit is fit and last.y is self.q:
            return last.e, last.r
        return self.rotation_residuals(self.frames.curve(fit.keys))

    def fit_rotations(
        self,
        tau: float,
        keys0: Array,
        w0: Array,
        iterations: int = 12,
        robust: bool = True,
        tol_rad: float = 1e-8,
    ) -> FitResult:
        """Gauss-Newton in the key tangent spaces, reweighting (Tukey) from the second step.

        Each step costs one evaluation of the curve at the samples, one assembly of the
        right-hand side and one banded solve, all linear in the samples; the matrix is
        assembled again only when the weights change."""
        lam = level_to_lambda(tau, self.rate, self.order)
        gn = gauss_newton_rotations(
            BandedTangentSolver(self), keys0, w0.copy(), lam,
            iterations=iterations, tol_rad=tol_rad, reweight=tukey_reweight if robust else None,
        )
        fit = FitResult(gn.curve.keys, gn.w, robust_sigma(np.linalg.norm(gn.e, axis=1)), tau)
        self._last = SampleFrames(fit, self.q, gn.e, gn.r)
        return fit

    def cv_rotations(self, taus: Array, keys: Array, w: Array,
                     scored: NDArray[np.bool_] | None = None) -> dict[float, Array]:
        """Held-out squared errors of one linearised step from ``keys`` (the chart of a good
        fit), one per held-out frame, as :meth:`cv_positions`."""
        return self.rotation_cross_validation(keys, w, scored)(taus)

    def rotation_cross_validation(self, keys: Array, w: Array,
                                  scored: NDArray[np.bool_] | None = None) -> CrossValidation:
        """The cross-validation of one linearised rotation step from ``keys`` (see
        :meth:`cv_rotations`): the residuals, the penalty's offset and the folds, once."""
        curve = self.frames.curve(keys)
        e, _ = self.rotation_residuals(curve)
        g = key_roughness(curve.keys, self.knots, self.order) if len(keys) > self.order else np.zeros((0, 3))
        pen_rhs = self.system.penalty_rhs(g) if len(g) else np.zeros((len(keys), 3))
        return CrossValidation(self.system, self._folds(w, scored, e), pen_rhs, self.rate, self.order)

    def _fold_weights(self, w: Array, fold: int) -> Array:
        wf = w.copy()
        wf[fold::FOLDS] = 0.0
        return wf


class BandedTangentSolver:
    """:class:`TangentSolver` on a :class:`Smoother`'s banded normal equations: the matrix is
    assembled when the weights are set, each step adds the penalty's offset to ``B^T W e``
    and solves the band (linear in the samples)."""

    def __init__(self, smoother: Smoother) -> None:
        self.smoother = smoother
        self.system = smoother.system
        self.knots = smoother.knots
        self.order = smoother.order
        self._w: Array = np.ones(len(smoother.t))
        self._data_ab: Array | None = None

    def curve(self, keys: Array) -> KeyedCurve:
        return self.smoother.frames.curve(keys)

    def residuals(self, curve: KeyedCurve) -> tuple[Array, Array]:
        return self.smoother.rotation_residuals(curve)

    def set_weights(self, w: Array) -> None:
        self._w = w
        self._data_ab = self.system.data_matrix(w)

    def solve(self, e: Array, g: Array | None, lam: float) -> Array:
        if self._data_ab is None:
            self.set_weights(self._w)
        rhs = self.system.rhs(self._w, e)
        if g is not None:
            rhs -= lam * self.system.penalty_rhs(g)
        return self.system.solve(cast(Array, self._data_ab), rhs, lam)


# -- helpers for the initial robust estimate ----------------------------------------------------


def _running_median(x: Array, width: int) -> Array:
    """Median over a centred window of ``width`` samples, per column (edges: shrinking window)."""
    from scipy.ndimage import median_filter

    return median_filter(x, size=(width, 1), mode="nearest")


def _check_alternatives(alt: Trajectory, traj: Trajectory) -> tuple[Array, Array]:
    if len(alt) != len(traj) or not np.array_equal(alt.times, traj.times):
        raise CamsmoothError("alternatives must have one pose per frame, at the same times")
    q, _ = lift(traj.quaternions)
    aq = alt.quaternions * np.where(np.einsum("ij,ij->i", alt.quaternions, q) < 0, -1.0, 1.0)[:, None]
    return aq, alt.positions


def _prefer_alternative(sm: Smoother, rot: FitResult, pos: FitResult, alt_q: Array, alt_p: Array) -> NDArray:
    """Frames whose alternative candidate fits the current smooth path better (in noise units)."""
    _, r = sm.rotation_frames(rot)
    p = sm.system.predict(pos.keys)
    sr, sp = max(rot.sigma, 1e-12), max(pos.sigma, 1e-12)
    cost_a = (qt.angle(r, alt_q) / sr) ** 2 + (np.linalg.norm(p - alt_p, axis=1) / sp) ** 2
    return cost_a < _cost_primary(sm, r, p, sr, sp)


def _cost_primary(sm: Smoother, r: Array, p: Array, sr: float, sp: float) -> Array:
    return (qt.angle(r, sm.q0) / sr) ** 2 + (np.linalg.norm(p - sm.p0, axis=1) / sp) ** 2


def make_knots(times: Array, step: int) -> Array:
    """A regular knot grid of about ``step`` median frame intervals, ending on the last frame."""
    dt = float(np.median(np.diff(times)))
    span = times[-1] - times[0]
    count = max(int(np.ceil(span / (step * dt) - 1e-9)), 1)
    return np.linspace(times[0], times[-1], count + 1)


SE_RULE = 0.25  # standard errors of held-out error a smaller level may cost


def _pick_tau(scores: dict[float, Array]) -> float:
    """The smallest level whose held-out error is not significantly above the best one's.

    The held-out error is nearly flat around its minimum (noise dominates it), and of levels
    that predict equally well the smaller one changes the motion least. "Not significantly"
    is a paired standard-error rule: the mean per-frame difference from the best level
    within ``SE_RULE`` standard errors of that mean."""
    taus = np.array(sorted(scores))
    totals = np.array([float(scores[t].sum()) for t in taus])
    best = int(np.argmin(totals))
    ref = scores[taus[best]]
    pick = best
    for i in range(best - 1, -1, -1):
        d = scores[taus[i]] - ref
        if len(d) < 2 or d.mean() > SE_RULE * d.std(ddof=1) / np.sqrt(len(d)):
            break
        pick = i
    return float(taus[pick])


def _refine_grid(scores: dict[float, Array]) -> np.ndarray:
    """Four more levels, log-spaced between the best level's neighbours on the grid."""
    taus = np.array(sorted(scores))
    i = int(np.argmin([float(scores[t].sum()) for t in taus]))
    lo, hi = taus[max(i - 1, 0)], taus[min(i + 1, len(taus) - 1)]
    fine = np.geomspace(lo, hi, 7)[1:-1]
    return fine[~np.isin(fine, taus)]


SMALL_LEVEL = 3.0  # levels below this many frame intervals get a knot at every frame
BRIDGE_WEIGHT = 0.1  # weight of the bridge values standing in for rejected frames
GAP_WEIGHT = 1e-4  # weight of those inside time gaps: only where nothing else constrains the fit
GAP_FRAMES = 3.0  # a time step longer than this many median steps is a gap to bridge
RELAX_Z = 5.0  # windowed mean residual, in standard errors, beyond which the fit misses motion
RELAX_RMS = 2.2  # windowed residual RMS, in noise sigmas per axis, beyond which it misses motion
RELAX_ROUNDS = 6


def _as_level(level: float | str) -> float:
    try:
        v = float(level)
    except (TypeError, ValueError):
        raise CamsmoothError(f"smoothing level must be >= 0 seconds or 'auto', got {level!r}") from None
    if not (np.isfinite(v) and v >= 0):
        raise CamsmoothError(f"smoothing level must be >= 0 seconds or 'auto', got {level!r}")
    return v


@dataclass(frozen=True, eq=False)
class BridgedData:
    """The samples a fit sees: the frames (rejected ones replaced by the curve through the
    kept ones) and bridge samples inside time gaps; ``w`` their weights, ``scored`` the kept
    real frames (the only ones cross-validation and checks count)."""

    t: Array
    q: Array
    p: Array
    w: Array
    scored: NDArray[np.bool_]
    real: NDArray[np.intp]  # index of each input frame in the arrays


def _bridged_data(t: Array, q: Array, p: Array, outlier: NDArray[np.bool_], dt: float) -> BridgedData:
    kept = np.flatnonzero(~outlier)
    steps = np.diff(t)  # gaps between frames (rejected frames get bridge values themselves)
    gap_at = np.flatnonzero(steps > GAP_FRAMES * dt)
    fill = [t[g] + dt * np.arange(1, int(np.floor(steps[g] / dt - 0.5)) + 1) for g in gap_at]
    fill_t = np.concatenate(fill) if fill else np.zeros(0)
    if not outlier.any() and len(fill_t) == 0:
        return BridgedData(t, q, p, np.ones(len(t)), np.ones(len(t), bool), np.arange(len(t)))
    pos = HermiteCurve(t[kept], p[kept], "natural")
    q, p = q.copy(), p.copy()
    all_t = np.concatenate([t, fill_t])
    # the curve through the kept frames at the rejected frames and in the gaps, in one go
    bridged = _interpolate_at(t[kept], q[kept], np.concatenate([t[outlier], fill_t]))
    n_bad = int(outlier.sum())
    if n_bad:
        q[outlier] = bridged[:n_bad]
        p[outlier] = pos.evaluate(t[outlier], clamp=True)
    order = np.argsort(all_t, kind="stable")
    real = np.argsort(order)[: len(t)]
    all_q = np.concatenate([q, bridged[n_bad:]])[order]
    all_q, _ = lift(all_q)
    all_p = np.concatenate([p, pos.evaluate(fill_t, clamp=True)])[order]
    w = np.full(len(all_t), GAP_WEIGHT)
    w[real[outlier]] = BRIDGE_WEIGHT
    w[real[~outlier]] = 1.0
    scored = np.zeros(len(all_t), bool)
    scored[real[~outlier]] = True
    return BridgedData(all_t[order], all_q, all_p, w, scored, real)


def _windowed_significance(t: Array, e: Array, scored: NDArray[np.bool_], sigma: float,
                           width: int) -> Array:
    """Per sample: how far the residual vectors of the ``width`` scored frames around it are
    from noise, as a ratio to the point of significance (above 1: the fit misses motion).

    Two tests: the norm of their mean, in standard errors, against ``RELAX_Z`` (a fit that
    cuts a turn leaves residuals that agree), and their RMS per axis, in noise sigmas,
    against ``RELAX_RMS`` (a fit that misses a short event leaves residuals that alternate
    but are large)."""
    idx = np.flatnonzero(scored)
    if len(idx) == 0 or sigma <= 0:
        return np.zeros(len(t))
    c = np.concatenate([np.zeros((1, 3)), np.cumsum(e[idx], axis=0)])
    c2 = np.concatenate([[0.0], np.cumsum(np.einsum("ij,ij->i", e[idx], e[idx]))])
    half = max(width // 2, 2)
    j = np.searchsorted(idx, np.arange(len(t)))
    lo, hi = np.clip(j - half, 0, len(idx)), np.clip(j + half, 0, len(idx))
    cnt = np.maximum(hi - lo, 1)
    mean = (c[hi] - c[lo]) / cnt[:, None]
    z_mean = np.linalg.norm(mean, axis=1) * np.sqrt(cnt) / max(sigma, 1e-300)
    rms = np.sqrt((c2[hi] - c2[lo]) / (3.0 * cnt)) / max(sigma, 1e-300)
    return np.maximum(z_mean / RELAX_Z, rms / RELAX_RMS)


def _rows_of(knots: Array, t: Array, z: Array, order: int) -> Array:
    """The largest ``z`` of the samples under each penalty row (knots ``r .. r + order``)."""
    rows = len(knots) - order
    lo = np.searchsorted(t, knots[:rows], side="left")
    hi = np.searchsorted(t, knots[order:], side="right")
    out = np.zeros(rows)
    ok = hi > lo
    if ok.any():
        zz = np.r_[z, 0.0]
        red = np.maximum.reduceat(zz, np.minimum(lo, len(z)))[: rows]
        out[ok] = red[ok]
    return out


def _relaxed_fit(sm: Smoother, part: Part, tau: float, data: BridgedData, keys0: Array | None,
                 sigma: float, relax: bool = True,
                 uniform: FitResult | None = None) -> tuple[FitResult, RelaxReport]:
    """Fit one part at level ``tau``, then relax the penalty wherever the residuals look like
    motion rather than noise (their windowed mean is significant), and refit: a level that
    follows the local motion, so fast turns are kept and still stretches stay clean."""
    from scipy.ndimage import minimum_filter1d

    rows = max(len(sm.knots) - sm.order, 0)
    factor = np.ones(rows)
    width = max(5, int(round(tau * sm.rate)))
    fit = None
    rounds = 0
    z = np.zeros(len(data.t))
    last = np.inf
    steps_in = rotation_steps(sm.q) if part == "rotation" else np.diff(sm.p, axis=0)  # the input's motion
    try:
        for rounds in range(1, RELAX_ROUNDS + 1):
            sm.system.set_row_weights(factor)
            if part == "rotation":
                start = keys0 if fit is None else fit.keys
                if rounds == 1 and uniform is not None:  # the uniform fit is already at hand
                    fit = uniform
                else:
                    fit = sm.fit_rotations(max(tau, 1e-9), start, data.w, robust=False)
                e, r = sm.rotation_frames(fit)
                s_in, s_fit = steps_in, rotation_steps(r)
            else:
                if rounds == 1 and uniform is not None:
                    fit = uniform
                else:
                    fit = sm.fit_positions(max(tau, 1e-9), data.w, robust=False)
                y = sm.system.predict(fit.keys)
                e = y - sm.p
                s_in, s_fit = steps_in, np.diff(y, axis=0)
            z = _windowed_significance(sm.t, _clipped(e, sigma), data.scored, sigma, width)
            # where the fit bends more than the input did, it adds jerk: relax there too
            jerk = added_jerk(s_in, s_fit, sigma) & data.scored
            z = np.where(jerk, np.maximum(z, 2.0), z)
            zr = _rows_of(sm.knots, sm.t, z, sm.order)
            worst = float(zr.max()) if rows else 0.0
            # done when nothing is significant, or when relaxing stops helping (what is left
            # is then noise that happens to look significant in one of many windows)
            if (not relax or rows == 0 or tau == 0 or worst <= 1.0 or rounds == RELAX_ROUNDS
                    or (worst > 0.9 * last and not jerk.any())):
                break
            last = worst
            shrink = np.minimum(1.0, np.maximum(zr, 1e-300) ** -3.0)
            factor = np.maximum(factor * minimum_filter1d(shrink, size=5, mode="nearest"), 1e-8)
    finally:
        sm.system.set_row_weights(None)
    assert fit is not None
    fit.sigma = sigma
    relaxed = factor < 1.0
    report = RelaxReport(rounds=rounds, fraction=float(relaxed.mean()) if rows else 0.0,
                         min_factor=float(factor.min()) if rows else 1.0,
                         max_significance=float(z[data.scored].max()) if data.scored.any() else 0.0)
    return fit, report


DISCREPANCY = 1.5  # a fit whose residuals exceed this many noise sigmas cuts real motion


CLIP_SIGMAS = 3.0 * np.sqrt(3.0)  # residual norms are clipped here for the level checks


def _clipped(e: Array, sigma: float) -> Array:
    """Residual vectors with norms clipped at ``CLIP_SIGMAS sigma``: one frame the neighbour
    test let through cannot swing a level check; many frames off the same way still do."""
    if not sigma > 0:  # accurate input: nothing to clip against
        return e
    r = np.linalg.norm(e, axis=1, keepdims=True)
    cap = CLIP_SIGMAS * sigma
    return e * np.minimum(1.0, cap / np.maximum(r, 1e-300))


def _part_residuals(sm: Smoother, part: Part, fit: FitResult) -> Array:
    if part == "rotation":
        return sm.rotation_frames(fit)[0]
    return sm.system.predict(fit.keys) - sm.p


def _fit_part(sm: Smoother, part: Part, tau: float, w: Array, keys0: Array | None) -> FitResult:
    if part == "rotation":
        return sm.fit_rotations(max(tau, 1e-9), keys0, w, robust=False)
    return sm.fit_positions(max(tau, 1e-9), w, robust=False)


def _level_by_discrepancy(sm: Smoother, part: Part, tau: float, data: BridgedData, keys0: Array | None,
                          sigma: float, dt: float) -> tuple[float, FitResult]:
    """The largest level, at most ``tau``, whose residuals are no larger than the noise
    (Morozov's discrepancy principle, with the noise from the neighbour test).

    Cross-validation predicts left-out frames, and on accurate data a smoother curve
    predicts a missing frame better than one that follows every frame; but such a fit
    leaves residuals far above the noise, that is, it changes real motion. Lowering the level
    until the residuals are noise keeps accurate input as it is and noisy input as
    cross-validation smooths it."""
    candidates = [tau]
    while candidates[-1] > 2.0 * dt:
        candidates.append(candidates[-1] / 1.6)
    candidates.append(0.0)
    keys = keys0
    for cand in candidates:
        fit = _fit_part(sm, part, cand, data.w, keys)
        keys = fit.keys if part == "rotation" else None
        r = np.linalg.norm(_clipped(_part_residuals(sm, part, fit)[data.scored], sigma), axis=1)
        if float(np.sqrt(np.mean(r * r) / 3.0)) <= DISCREPANCY * sigma:  # per-axis RMS
            return cand, fit
    return 0.0, fit


SPIKE = 3.0  # a missed outlier stands this many times above its neighbours' residuals


def _reject_missed(sm: Smoother, data: BridgedData, rot: FitResult, pos: FitResult,
                   tests: tuple[NeighbourTest, NeighbourTest], outlier: NDArray[np.bool_],
                   frames: tuple[Array, Array, Array, float], levels: tuple[float, float],
                   ) -> tuple[NDArray[np.bool_], BridgedData, Smoother, FitResult, FitResult]:
    """Reject :func:`_missed_outliers` and refit, the worst spikes first (each refit lets
    the next one stand out), up to three times."""
    t, q, p, dt = frames
    for _ in range(3):
        missed = _missed_outliers(sm, rot, pos, data, tests) & ~outlier
        if not missed.any():
            break
        outlier = outlier | missed
        data = _bridged_data(t, q, p, outlier, dt)
        sm = Smoother(data.t, data.q, data.p, sm.knots, sm.end)
        rot = _fit_part(sm, "rotation", levels[0], data.w, rot.keys)
        pos = _fit_part(sm, "position", levels[1], data.w, None)
    return outlier, data, sm, rot, pos


def _missed_outliers(sm: Smoother, rot: FitResult, pos: FitResult, data: BridgedData,
                     tests: tuple[NeighbourTest, NeighbourTest]) -> NDArray[np.bool_]:
    """Input frames the fit misses by more than noise and more than the fit's own bending
    there, as a spike above their neighbours' residuals: what a cluster of outliers hides
    from the neighbour test (their neighbours' predictions bend with them, the smooth fit
    does not). A fit that cuts real motion leaves a smooth run of residuals, no spike."""
    from scipy.ndimage import median_filter

    from camsmooth.fitting.outliers import ROUGHNESS_FACTOR, motion_floor

    bad = np.zeros(len(data.real), bool)
    for part, fit, test in (("rotation", rot, tests[0]), ("position", pos, tests[1])):
        e = np.linalg.norm(_part_residuals(sm, part, fit)[data.real], axis=1)
        if part == "rotation":
            steps = rotation_steps(sm.rotation_frames(fit)[1][data.real])
        else:
            steps = np.diff(sm.system.predict(fit.keys)[data.real], axis=0)
        floor = motion_floor(bends(steps, len(e)))
        thr = np.maximum(TUKEY_C * test.sigma * np.sqrt(3.0), ROUGHNESS_FACTOR * floor)
        around = median_filter(e, footprint=np.r_[np.ones(3), 0.0, np.ones(3)].astype(bool), mode="nearest")
        bad |= (e > thr) & (e > SPIKE * around)
    return bad


def _choose_alternatives(traj: Trajectory, alternatives: Trajectory, t: Array, q: Array, p: Array,
                         outlier: NDArray[np.bool_], knots: Array, end: SmoothEnd, in_camera: bool,
                         tau_r: float, tau_p: float) -> tuple[Array, Array, NDArray[np.bool_]]:
    """Each frame's candidate (its pose or its alternative) that agrees with a smooth fit."""
    alt_q, alt_p = _check_alternatives(alternatives, traj)
    if in_camera:
        alt_p = -qt.rotate(qt.conjugate(alt_q), alt_p)
    sm = Smoother(t, q, p, knots, end)
    w = (~outlier).astype(np.float64)
    first = sm.fit_rotations(max(tau_r, 1e-9), sm.initial_keys(qt.normalize(_running_median(q, 5))), w)
    first_p = sm.fit_positions(max(tau_p, 1e-9), w)
    swapped = np.zeros(len(t), bool)
    for _ in range(3):  # choose each frame's candidate against the current fit, refit
        pick = _prefer_alternative(sm, first, first_p, alt_q, alt_p)
        if np.array_equal(pick, swapped):
            break
        swapped = pick
        sm.q = np.where(swapped[:, None], alt_q, q)
        sm.p = np.where(swapped[:, None], alt_p, p)
        first = sm.fit_rotations(max(tau_r, 1e-9), first.keys, np.maximum(first.weights, swapped))
        first_p = sm.fit_positions(max(tau_p, 1e-9), np.maximum(first_p.weights, swapped))
    return sm.q, sm.p, swapped


REPORT_FRACTION = 0.03  # more rejected frames than this is said out loud
JERK_FACTOR = 2.0  # a fit bending more than this many times the input (plus noise) adds jerk
HARM_SIGNIFICANCE = 1.5  # residuals this far past the point of significance are said to be motion


def added_jerk(s_in: Array, s_fit: Array, sigma: float) -> NDArray[np.bool_]:
    """Per sample: whether the fit bends (its local second difference) more than
    ``JERK_FACTOR`` times the input did, beyond the noise and a thousandth of the motion."""
    n = len(s_in) + 1
    return _bends_more(bends(s_in, n), bends(s_fit, n), s_in, sigma)


def _bends_more(b_in: Array, b_fit: Array, s_in: Array, sigma: float) -> NDArray[np.bool_]:
    floor = 4.0 * sigma + 1e-3 * float(np.sqrt(np.mean(np.sum(s_in * s_in, axis=1)))) if len(s_in) else 0.0
    return b_fit > JERK_FACTOR * b_in + floor


def _check_harm(t: Array, q_in: Array, p_in: Array, q_fit: Array, p_fit: Array, kept: NDArray[np.bool_],
                noise: tuple[float, float], relax: tuple[RelaxReport, RelaxReport],
                levels: tuple[float, float]) -> tuple[HarmCheck, HarmCheck]:
    """Do no harm, measured: compare the fit's frame-to-frame motion with the input's.

    Warns (once each) where the fit bends more than the input did (it adds jerk where the
    input was smooth) and where its residuals still look like motion rather than noise
    (it smooths away real motion). Returns what it found, rotation then position.
    """
    import warnings

    out = []
    parts = (("rotation", rotation_steps(q_in), rotation_steps(q_fit), noise[0], "deg", np.degrees(1.0)),
             ("position", np.diff(p_in, axis=0), np.diff(p_fit, axis=0), noise[1], "m", 1.0))
    for (name, s_in, s_fit, sigma, unit, k), rep, tau in zip(parts, relax, levels):
        b_in, b_fit = bends(s_in, len(t)), bends(s_fit, len(t))
        added = kept & _bends_more(b_in, b_fit, s_in, sigma)
        frames = np.flatnonzero(added)
        if len(frames):
            warnings.warn(
                f"smoothing adds {name} jerk where the input was smooth at {len(frames)} frames "
                f"(first at frame {int(frames[0])}, t = {t[frames[0]]:.3f} s: it bends "
                f"{b_fit[frames[0]] * k:.3g} {unit} per frame, the input {b_in[frames[0]] * k:.3g})",
                stacklevel=4,
            )
        motion = rep.max_significance > HARM_SIGNIFICANCE
        out.append(HarmCheck(frozen_array(frames[:50], np.intp), bool(motion)))
        if motion and tau > 0:
            warnings.warn(
                f"the {name} residuals look like motion, not noise (level {tau:.3g} s, "
                f"{rep.max_significance:.2g} times what noise gives): the fit may cut real "
                "motion there; a smaller `smooth` keeps it",
                stacklevel=4,
            )
    return out[0], out[1]


def _report_rejections(outlier: NDArray[np.bool_], t: Array, kept_runs: list[tuple[int, int]]) -> None:
    import warnings

    from camsmooth.fitting.outliers import longest_run

    n_bad = int(outlier.sum())
    if n_bad > REPORT_FRACTION * len(t):
        run = longest_run(outlier)
        assert run is not None
        warnings.warn(
            f"smoothing rejected {n_bad} of {len(t)} frames ({100 * n_bad / len(t):.1f} %); the longest run "
            f"is frames {run[0]}-{run[1]} (t = {t[run[0]]:.3f} .. {t[run[1]]:.3f} s); rejected frames are "
            "bridged by the curve through their neighbours",
            stacklevel=4,
        )
    for a, b in kept_runs[:1]:
        warnings.warn(
            f"frames {a}-{b} (t = {t[a]:.3f} .. {t[b]:.3f} s) disagree with their neighbours but form a run "
            f"of {b - a + 1}: kept as real motion, not rejected",
            stacklevel=4,
        )


# -- smooth_fit: options, screening, the robust start, levels, final fits, report ------------


START_LEVEL = 0.5  # level (s) of the pilot fits when the level is to be chosen
DEFAULT_TOLERANCE = (0.1, 0.005)  # keys="auto" without a tolerance: degrees, metres


@dataclass(frozen=True)
class SmoothOptions:
    """The options of :func:`smooth_fit`, checked.

    ``fixed``: the level (s) of both parts, ``None`` for ``"auto"``; ``rotation_level`` and
    ``position_level`` override it per part. Knots every ``knot_step`` frames;
    ``knot_step_fixed`` when the caller chose it (``knot_step`` or ``keys="every:K"``), else
    small levels move the knots to every frame. ``tolerance`` (deg, m): thin the keys to
    it (``keys="auto"``), else ``None``.
    """

    end: SmoothEnd
    fixed: float | None
    rotation_level: float | None
    position_level: float | None
    knot_step: int
    knot_step_fixed: bool
    tolerance: tuple[float, float] | None
    position_frame: SmoothFrame

    @classmethod
    def parse(cls, *, level: float | str, keys: Any, end: str, position: str, knot_step: int | None,
              rotation_level: float | None, position_level: float | None,
              tolerance: tuple[float, float] | None, position_frame: str) -> SmoothOptions:
        if end == "closed":
            raise CamsmoothError("smoothing supports end='natural' or 'clamped', not 'closed'")
        if position not in ("bessel", "spline"):
            raise CamsmoothError(
                f"smoothing fits Bessel-tangent positions; position={position!r} applies to interpolation"
            )
        step = 2 if knot_step is None else int(knot_step)
        every = False
        if isinstance(keys, str) and keys.startswith("every:"):
            every = True
            try:
                step = int(keys.split(":", 1)[1])
            except ValueError:
                raise CamsmoothError(f"keys {keys!r}: expected every:K with an integer K") from None
        elif isinstance(keys, str) and keys == "auto":
            tolerance = DEFAULT_TOLERANCE if tolerance is None else tolerance
        elif not (isinstance(keys, str) and keys == "all"):
            raise CamsmoothError("with smoothing, keys must be 'all', 'every:K' or 'auto'")
        if step < 1:
            raise CamsmoothError("the knot step must be at least 1 frame")
        if position_frame not in FRAME_CHOICES:
            raise CamsmoothError(f"position_frame must be 'world' or 'camera', got {position_frame!r}")
        return cls(
            end=cast(SmoothEnd, end),
            fixed=None if level == "auto" else _as_level(level),
            rotation_level=rotation_level,
            position_level=position_level,
            knot_step=step,
            knot_step_fixed=knot_step is not None or every,
            tolerance=tolerance if isinstance(keys, str) and keys == "auto" else None,
            position_frame=cast(SmoothFrame, position_frame),
        )

    def given(self, part: Part) -> float | None:
        """The level (s) the caller gave ``part``; ``None``: chosen by cross-validation."""
        own = self.rotation_level if part == "rotation" else self.position_level
        return own if own is not None else self.fixed

    def auto(self, part: Part) -> bool:
        return self.given(part) is None

    def start(self, part: Part) -> float:
        """The level (s) of ``part``'s pilot fit: the given one, else ``START_LEVEL``."""
        given = self.given(part)
        return START_LEVEL if given is None else given

    def alternatives_level(self, part: Part) -> float:
        """The level (s) alternatives are chosen at (a given level of 0 counts as none)."""
        own = self.rotation_level if part == "rotation" else self.position_level
        return own or self.fixed or START_LEVEL


@dataclass(frozen=True, eq=False)
class Screening:
    """The input frames as the fits see them, with the neighbour tests' verdicts: lifted
    quaternions ``q``, positions ``p`` (in the smoothed frame), each frame's chosen candidate
    (``swapped``: the alternative), ``outlier`` frames, and the tests themselves."""

    t: Array
    q: Array
    p: Array
    dt: float
    rot_test: NeighbourTest
    pos_test: NeighbourTest
    outlier: NDArray[np.bool_]
    swapped: NDArray[np.bool_]

    @property
    def tests(self) -> tuple[NeighbourTest, NeighbourTest]:
        return self.rot_test, self.pos_test

    @property
    def frames(self) -> tuple[Array, Array, Array, float]:
        return self.t, self.q, self.p, self.dt


@dataclass(frozen=True, eq=False)
class FitState:
    """Where the robust loop stands: the outliers so far, the data they leave (bridged), the
    smoother on those data, and its latest rotation and position fits."""

    outlier: NDArray[np.bool_]
    data: BridgedData
    sm: Smoother
    rot: FitResult
    pos: FitResult


@dataclass(frozen=True, eq=False)
class FinalFit:
    """The chosen levels (s) and the relaxed final fits, with how far they were relaxed."""

    state: FitState
    tau_r: float
    tau_p: float
    rot_relax: RelaxReport
    pos_relax: RelaxReport


def _screen(traj: Trajectory, alternatives: Trajectory | None, t: Array, q: Array, p: Array,
            opts: SmoothOptions) -> Screening:
    """Outliers: each frame against its neighbours alone (:mod:`camsmooth.fitting.outliers`),
    before any fit, so that fast turns, stops and the ends are not mistaken for bad frames;
    with ``alternatives``, each frame's candidate first."""
    dt = float(np.median(np.diff(t)))
    rot_test, pos_test = test_rotations(t, q), test_positions(t, p)
    outlier = rot_test.outlier | pos_test.outlier
    swapped = np.zeros(len(t), bool)
    if alternatives is not None:
        knots = make_knots(t, opts.knot_step)
        q, p, swapped = _choose_alternatives(traj, alternatives, t, q, p, outlier, knots,
                                             opts.end, opts.position_frame == "camera",
                                             opts.alternatives_level("rotation"),
                                             opts.alternatives_level("position"))
        rot_test, pos_test = test_rotations(t, q), test_positions(t, p)
        outlier = rot_test.outlier | pos_test.outlier
    if (~outlier).sum() < 4:
        raise CamsmoothError("almost every pose is an outlier: nothing consistent to smooth")
    return Screening(t, q, p, dt, rot_test, pos_test, outlier, swapped)


def _smoother(data: BridgedData, screen: Screening, step: int, end: SmoothEnd) -> Smoother:
    """The smoother of ``data`` on knots every ``step`` frames of the input."""
    knots = make_knots(screen.t, step)
    if len(knots) < 2:
        raise CamsmoothError("too few frames for the smoothing knots")
    return Smoother(data.t, data.q, data.p, knots, end)


def _robust_start(screen: Screening, opts: SmoothOptions) -> FitState:
    """Bridge the rejected frames and time gaps (the curve through the kept frames, at a
    small weight, so no stretch of the fit is ever free), fit pilots at the start levels,
    and reject the outliers a cluster hid from the neighbour test before they can sway
    the choice of level."""
    data = _bridged_data(screen.t, screen.q, screen.p, screen.outlier, screen.dt)
    sm = _smoother(data, screen, opts.knot_step, opts.end)
    keys0 = sm.initial_keys(qt.normalize(_running_median(data.q, 5)))
    tau_r0, tau_p0 = opts.start("rotation"), opts.start("position")
    first = sm.fit_rotations(max(tau_r0, 1e-9), keys0, data.w, robust=False)
    pilot_p = _fit_part(sm, "position", tau_p0, data.w, None)
    state = FitState(*_reject_missed(sm, data, first, pilot_p, screen.tests, screen.outlier, screen.frames,
                                     (tau_r0, tau_p0)))
    if np.degrees(screen.rot_test.sigma) > INCONSISTENT_DEG:
        raise CamsmoothError(
            f"the poses do not form a consistent motion: even their neighbours leave rotation residuals "
            f"of {np.degrees(screen.rot_test.sigma):.0f} deg per axis (median); is every pose an outlier?"
        )
    return state


def _cross_validated_level(score: CrossValidation, taus: Array) -> float:
    """The level :func:`_pick_tau` picks from ``taus`` and a finer grid around their best."""
    scores = score(taus)
    scores.update(score(_refine_grid(scores)))
    return _pick_tau(scores)


def _select_levels(state: FitState, screen: Screening,
                   opts: SmoothOptions) -> tuple[FitState, float, float, int]:
    """The levels (s) of rotation and position: cross-validated on the kept frames, then
    lowered while the residuals exceed the noise (or as given). Small levels get a knot at
    every frame, so that level 0 interpolates them and small levels approach that. Returns
    the state with uniform fits at those levels, the levels and the knot step."""
    sm, data, t, dt = state.sm, state.data, screen.t, screen.dt
    sigma_r, sigma_p = screen.rot_test.sigma, screen.pos_test.sigma
    taus = np.geomspace(2.0 * dt, max(min(float(t[-1] - t[0]), 20.0), 4.0 * dt), AUTO_GRID)
    given_r, given_p = opts.given("rotation"), opts.given("position")
    if given_r is None:
        tau_r = _cross_validated_level(sm.rotation_cross_validation(state.rot.keys, data.w, data.scored),
                                       taus)
    else:
        tau_r = float(given_r)
    if given_p is None:
        tau_p = _cross_validated_level(sm.position_cross_validation(data.w, data.scored), taus)
    else:
        tau_p = float(given_p)
    rot0 = pos0 = None
    if given_r is None:
        tau_r, rot0 = _level_by_discrepancy(sm, "rotation", tau_r, data, state.rot.keys, sigma_r, dt)
    if given_p is None:
        tau_p, pos0 = _level_by_discrepancy(sm, "position", tau_p, data, None, sigma_p, dt)
    step, first = opts.knot_step, state.rot
    if step > 1 and not opts.knot_step_fixed and min(tau_r, tau_p) < SMALL_LEVEL * dt:
        step = 1
        sm = _smoother(data, screen, step, opts.end)
        first = sm.fit_rotations(max(tau_r, 1e-9), sm.initial_keys(data.q), data.w, robust=False)
        rot0 = pos0 = None
    # the fits at the uniform level (those of the level choice where they exist)
    rot0 = rot0 if rot0 is not None else _fit_part(sm, "rotation", tau_r, data.w, first.keys)
    pos0 = pos0 if pos0 is not None else _fit_part(sm, "position", tau_p, data.w, None)
    return FitState(state.outlier, data, sm, rot0, pos0), tau_r, tau_p, step


def _final_fits(state: FitState, screen: Screening, opts: SmoothOptions, tau_r: float,
                tau_p: float) -> FinalFit:
    """Frames the uniform fits miss by far more than noise and more than the fit bends
    there are outliers a cluster hid: rejected. Then the final fits, the penalty relaxed
    where the residuals look like motion, not noise (a level the user gives is kept as
    given: relaxing is part of choosing it)."""
    before = state.sm
    state = FitState(*_reject_missed(state.sm, state.data, state.rot, state.pos, screen.tests, state.outlier,
                                     screen.frames, (tau_r, tau_p)))
    same = state.sm is before  # the uniform fits are still fits of these data
    sm, data = state.sm, state.data
    rot, rot_relax = _relaxed_fit(sm, "rotation", tau_r, data, state.rot.keys, screen.rot_test.sigma,
                                  opts.auto("rotation"), state.rot if same else None)
    pos, pos_relax = _relaxed_fit(sm, "position", tau_p, data, None, screen.pos_test.sigma,
                                  opts.auto("position"), state.pos if same else None)
    if int(state.outlier.sum()) > len(screen.t) - 4:
        raise CamsmoothError("almost every pose is an outlier: nothing consistent to smooth")
    return FinalFit(FitState(state.outlier, data, sm, rot, pos), tau_r, tau_p, rot_relax, pos_relax)


def _smoothing_report(final: FinalFit, screen: Screening, opts: SmoothOptions, step: int, gaps: Array,
                      kept_runs: list[tuple[int, int]],
                      checks: tuple[HarmCheck, HarmCheck]) -> SmoothingReport:
    """The report of a finished smoothing fit (indices are input frames)."""
    rejected = np.flatnonzero(final.state.outlier)
    rot_test, pos_test = screen.tests
    return SmoothingReport(
        rotation_level_s=final.tau_r,
        position_level_s=final.tau_p,
        chosen_by="cross-validation" if (opts.auto("rotation") or opts.auto("position")) else "given",
        rotation_noise_deg=float(np.degrees(rot_test.sigma)),
        position_noise_m=pos_test.sigma,
        position_frame=opts.position_frame,
        knots=len(final.state.sm.knots),
        knot_step_frames=step,
        rejected_frames=frozen_array(rejected, np.intp),
        rejected_rotation_deg=frozen_array(np.degrees(rot_test.residual[rejected]).round(4), np.float64),
        rejected_position_m=frozen_array(pos_test.residual[rejected].round(6), np.float64),
        kept_runs=tuple((int(a), int(b)) for a, b in kept_runs),
        alternatives_chosen=frozen_array(np.flatnonzero(screen.swapped), np.intp),
        gaps=frozen_array(gaps, np.intp),
        rotation_relaxed=final.rot_relax,
        position_relaxed=final.pos_relax,
        rotation_check=checks[0],
        position_check=checks[1],
    )


def smooth_fit(
    traj: Trajectory,
    *,
    level: float | str = "auto",
    keys: Any = "all",
    end: EndCondition = "natural",
    position: PositionTangents | None = None,
    camera: Camera | None = None,
    curve: Curve = "bezier",
    knot_step: int | None = None,
    rotation_level: float | None = None,
    position_level: float | None = None,
    tolerance: tuple[float, float] | None = None,
    alternatives: Trajectory | None = None,
    position_frame: SmoothFrame = "world",
) -> PosePath:
    """An approximating :class:`PosePath` through noisy poses (see the module docstring).

    ``level``: smoothing time scale in seconds for both parts, or ``"auto"`` (per part, by
    cross-validation); ``rotation_level``/``position_level`` override it per part. Knots sit
    every ``knot_step`` frames (default 2; ``keys="every:K"`` sets it to K). With
    ``keys="auto"`` and ``tolerance=(deg, m)`` the result is then thinned to the fewest keys
    whose curve stays within the tolerance of the smoothed path.

    ``alternatives``: a second candidate pose per frame (same times), as a single AprilTag's
    two planar (IPPE) solutions give; each frame then uses whichever candidate agrees with
    the smooth fit (listed in ``path.report.smoothing.alternatives_chosen``).

    ``position_frame``: ``"world"`` smooths the camera centres; ``"camera"`` smooths the
    translation in the camera frame (``t = -R_cw c``, COLMAP's) and rebuilds the centres from
    the smoothed rotation. For poses measured relative to one tag or object at the world
    origin (a single AprilTag), the centre's error is mostly the rotation's error times the
    distance, while ``t`` is measured well: there "camera" removes the rotation noise from
    the centres too.

    ``curve``: the path through the smoothed keys, ``bezier`` (Shoemake's) or ``c2``; the keys
    are fitted on Shoemake's basis either way (with knots every few frames the two curves
    through the same smooth keys differ far below the noise), and ``c2`` gives spline
    positions (``position`` ``spline``) unless ``position="bessel"``.

    The path's :class:`~camsmooth.fitting.reports.FitReport` says what was done.
    """
    position = DEFAULT_TANGENTS[curve] if position is None else position
    opts = SmoothOptions.parse(level=level, keys=keys, end=end, position=position, knot_step=knot_step,
                               rotation_level=rotation_level, position_level=position_level,
                               tolerance=tolerance, position_frame=position_frame)
    n = len(traj)
    if n < 4:
        raise CamsmoothError(f"smoothing needs at least 4 poses, got {n}")
    t = traj.times
    q, lifted = lift(traj.quaternions, t)
    in_camera = opts.position_frame == "camera"
    p = -qt.rotate(qt.conjugate(q), traj.positions) if in_camera else traj.positions

    screen = _screen(traj, alternatives, t, q, p, opts)
    state, tau_r, tau_p, step = _select_levels(_robust_start(screen, opts), screen, opts)
    final = _final_fits(state, screen, opts, tau_r, tau_p)

    sm, data, rot, pos = final.state.sm, final.state.data, final.state.rot, final.state.pos
    kept_runs = sorted(set(screen.rot_test.kept_runs) | set(screen.pos_test.kept_runs))
    _report_rejections(final.state.outlier, t, kept_runs)
    # the data's samples at the input frames are the input times: the fit's curve is there
    fitted_p = HermiteCurve(sm.knots, pos.keys, opts.end).evaluate(t, clamp=True)
    checks = _check_harm(t, screen.q, screen.p, sm.rotation_frames(rot)[1][data.real], fitted_p,
                         ~final.state.outlier, (screen.rot_test.sigma, screen.pos_test.sigma),
                         (final.rot_relax, final.pos_relax), (tau_r, tau_p))
    # The keys are fitted on Shoemake's basis; with curve='c2' the path through them is the
    # C2 curve (on keys this dense and smooth the two differ far below the noise).
    orientation = orientation_curve(sm.knots, rot.keys, opts.end, curve)
    centres = -qt.rotate(orientation.keys, pos.keys) if in_camera else pos.keys
    report = FitReport(lift=lifted, input_poses=n, keys=len(sm.knots),
                       smoothing=_smoothing_report(final, screen, opts, step, lifted.gaps, kept_runs, checks))
    positions = HermiteCurve(sm.knots, centres, opts.end, position)
    path = PosePath(orientation, positions, camera, report)
    if opts.tolerance is not None:
        from camsmooth.fitting.keyframes import reduce_keys

        path = reduce_keys(path, opts.tolerance[0], opts.tolerance[1])
    return path
