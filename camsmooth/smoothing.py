"""Smoothing noisy poses: a penalised, robust least-squares fit of the path's keys.

Interpolating noisy poses (the paper's method) reproduces the noise. Here the keys of the
path sit on a regular grid of knots (every few frames) and their values are chosen to fit
the data in the least-squares sense with a roughness penalty, robustly:

* **Positions**: the C1 Hermite curve with Bessel tangents is linear in its key values, so
  ``p(t_i) = sum_k B_ik P_k`` with a banded ``B`` (four keys per sample). The fit minimises
  ``sum_i w_i |p(t_i) - y_i|^2 + lam * sum_k hbar_k |D2 P_k|^2`` where ``D2`` is the second
  divided difference of the keys (an estimate of the acceleration, so the penalty is about
  ``lam integral |p''|^2 dt``). The normal equations are banded: O(N) work and memory.
* **Orientations**: the same problem on the rotation group, by Gauss-Newton in the tangent
  spaces of the current keys: corrections ``delta_k`` (rotation vectors, key body frames)
  fit the residual rotation vectors ``2 log(R(t_i)^-1 y_i)`` through the same ``B``, and the
  penalty acts on the keys' angular acceleration ``(v_k/h_k - v_{k-1}/h_{k-1})/hbar_k`` with
  ``v_k = 2 log(Q_k^-1 Q_{k+1})`` (a rotation increment is the same vector in the body frames
  at both of its ends, so the two increments can be subtracted). A few iterations converge.
* **Robustness**: iteratively reweighted with Tukey's biweight on the residual norm, the
  scale from the median residual; frames whose weight reaches zero are the rejected outliers
  (listed). Quaternion signs are lifted first. Frames missing for a while (gaps) simply have
  no data near some knots: the penalty bridges them with the smoothest motion (reported).

The smoothing level is a time scale ``tau`` in seconds: motions with periods shorter than
``tau`` are attenuated by more than half (the penalised fit's response is
``1/(1 + lam_c omega^4)`` with ``lam_c = (tau/2 pi)^4``). ``auto`` picks ``tau`` for
rotation and position separately by cross-validation: every fifth frame is held out in
turn, and the level that predicts held-out inliers best wins.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solveh_banded

from . import quaternion as qt
from .errors import CamsmoothError
from .hermite import HermiteCurve
from .lift import lift
from .path import PosePath
from .sbezier import SphericalBezier
from .trajectory import Camera, Trajectory

Array = NDArray[np.float64]

TUKEY_C = 5.0  # cut-off of the biweight, in robust standard deviations per axis
MAXWELL_MEDIAN = 1.5382  # median of |x| for x ~ N(0, I_3): turns a median norm into sigma
AUTO_GRID = 17  # levels tried by the cross-validation
FOLDS = 5


# -- the linear machinery -------------------------------------------------------------------


@dataclass(frozen=True)
class Basis:
    """``B`` of the Hermite-Bessel curve: sample ``i`` depends on keys ``cols[i, :]``."""

    cols: NDArray[np.intp]  # (N, 4) key indices (clipped; unused slots have value 0)
    vals: Array  # (N, 4)
    n_keys: int


def hermite_basis(knots: Array, times: Array, end: str) -> Basis:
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
        [HermiteCurve(knots, (colours == c).astype(float)[:, None], end).evaluate(times, clamp=True)[:, 0]
         for c in range(5)]
    )  # (5, N)
    cc = np.clip(cols, 0, k - 1)
    vals = per_colour[cc % 5, np.arange(len(times))[:, None]]
    vals = np.where(valid, vals, 0.0)
    return Basis(cc, vals, k)


def second_difference(knots: Array) -> tuple[NDArray[np.intp], Array, Array]:
    """Rows of the second divided difference: ``(cols (K-2, 3), coefficients, weights hbar)``."""
    h = np.diff(knots)
    hi, ho = h[:-1], h[1:]
    hbar = 0.5 * (hi + ho)
    coef = np.stack([1.0 / (hi * hbar), -(1.0 / hi + 1.0 / ho) / hbar, 1.0 / (ho * hbar)], axis=1)
    cols = np.arange(len(h) - 1)[:, None] + np.arange(3)[None, :]
    return cols, coef, hbar


def _accumulate_banded(ab: Array, cols: NDArray[np.intp], vals: Array, w: Array) -> None:
    """Add ``sum_rows w (vals_a vals_b)`` into upper banded storage ``ab`` at (cols_a, cols_b)."""
    u = ab.shape[0] - 1
    width = cols.shape[1]
    for a in range(width):
        for b in range(a, width):
            ca, cb = cols[:, a], cols[:, b]
            lo, hi = np.minimum(ca, cb), np.maximum(ca, cb)
            off = hi - lo
            contrib = w * vals[:, a] * vals[:, b]
            if a != b:
                # Clipped duplicate columns (at the ends) land on the diagonal twice.
                contrib = np.where(off == 0, 2.0 * contrib, contrib)
            for o in np.unique(off):
                sel = off == o
                ab[u - o] += np.bincount(hi[sel], weights=contrib[sel], minlength=ab.shape[1])


class PenalisedSystem:
    """Banded normal equations ``(B^T W B + lam P) x = B^T W y - lam c`` for one problem."""

    def __init__(self, basis: Basis, knots: Array) -> None:
        self.basis = basis
        self.dcols, self.dcoef, self.dweight = second_difference(knots)
        self.n = basis.n_keys
        pen = np.zeros((4, self.n))
        if self.n > 2:
            _accumulate_banded(pen, self.dcols, self.dcoef, self.dweight)
        self.penalty = pen

    def data_matrix(self, w: Array) -> Array:
        ab = np.zeros((4, self.n))
        _accumulate_banded(ab, self.basis.cols, self.basis.vals, w)
        return ab

    def rhs(self, w: Array, y: Array) -> Array:
        out = np.zeros((self.n, y.shape[1]))
        for a in range(4):
            for d in range(y.shape[1]):
                out[:, d] += np.bincount(self.basis.cols[:, a], weights=w * self.basis.vals[:, a] * y[:, d],
                                         minlength=self.n)
        return out

    def penalty_rhs(self, g: Array) -> Array:
        """``P``-side offset ``D^T H g`` for an offset ``g (K-2, d)`` of the differences."""
        out = np.zeros((self.n, g.shape[1]))
        for a in range(3):
            for d in range(g.shape[1]):
                out[:, d] += np.bincount(self.dcols[:, a], weights=self.dweight * self.dcoef[:, a] * g[:, d],
                                         minlength=self.n)
        return out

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

    def predict(self, x: Array) -> Array:
        return np.einsum("nk,nkd->nd", self.basis.vals, x[self.basis.cols])


def tukey_weights(r: Array, sigma: float) -> Array:
    """Tukey's biweight of residual norms ``r`` at scale ``sigma`` (zero beyond ``TUKEY_C sigma``)."""
    x = r / (TUKEY_C * max(sigma, 1e-300))
    return np.where(x < 1.0, (1.0 - x * x) ** 2, 0.0)


def robust_sigma(r: Array, w: Array | None = None) -> float:
    """Per-axis noise scale from residual norms (median over the currently kept frames)."""
    keep = r if w is None else r[w > 0]
    if len(keep) == 0:
        return 0.0
    return float(np.median(keep)) / MAXWELL_MEDIAN


def level_to_lambda(tau: float, rate: float) -> float:
    """Penalty weight for a smoothing time scale ``tau`` (s) at ``rate`` samples per second."""
    return rate * (tau / (2.0 * np.pi)) ** 4


# -- the two fits -----------------------------------------------------------------------------


def _rotation_residuals(curve: SphericalBezier, t: Array, y: Array) -> Array:
    """Rotation vectors ``2 log(R(t)^-1 y)`` (body frame of the curve), radians."""
    r = curve.evaluate(t, clamp=True)
    d = qt.multiply(qt.conjugate(r), y)
    d = np.where(d[:, :1] < 0, -d, d)
    return 2.0 * qt.log(d)


def _key_curvature(keys: Array, knots: Array) -> Array:
    """Angular-acceleration estimate ``(v_k/h_k - v_{k-1}/h_{k-1})/hbar_k`` at interior keys."""
    v = 2.0 * qt.log(qt.multiply(qt.conjugate(keys[:-1]), keys[1:]))
    h = np.diff(knots)[:, None]
    w = v / h
    hbar = 0.5 * (h[:-1] + h[1:])
    return (w[1:] - w[:-1]) / hbar


@dataclass
class FitResult:
    keys: Array
    weights: Array
    sigma: float
    tau: float
    cv: dict[float, float] | None = None


class Smoother:
    """Robust penalised fits of orientations and positions on one knot grid."""

    def __init__(self, times: Array, quaternions: Array, positions: Array, knots: Array, end: str) -> None:
        self.t = times
        self.q = quaternions
        self.p = positions
        self.knots = knots
        self.end = end
        self.rate = (len(times) - 1) / max(times[-1] - times[0], 1e-300)
        self.system = PenalisedSystem(hermite_basis(knots, times, end), knots)

    # positions ------------------------------------------------------------------------
    def fit_positions(self, tau: float, w0: Array, iterations: int = 6, robust: bool = True) -> FitResult:
        lam = level_to_lambda(tau, self.rate)
        w = w0.copy()
        keys = np.zeros((len(self.knots), 3))
        sigma = 0.0
        for _ in range(iterations):
            keys = self.system.solve(self.system.data_matrix(w), self.system.rhs(w, self.p), lam)
            r = np.linalg.norm(self.system.predict(keys) - self.p, axis=1)
            sigma = robust_sigma(r, w)
            if not robust:
                break
            w_new = tukey_weights(r, sigma)
            if np.allclose(w_new, w, atol=1e-6):
                w = w_new
                break
            w = w_new
        return FitResult(keys, w, sigma, tau)

    def cv_positions(self, taus: Array, w: Array) -> dict[float, float]:
        scores = {}
        data = [(fold, self._fold_weights(w, fold)) for fold in range(FOLDS)]
        for tau in taus:
            lam = level_to_lambda(tau, self.rate)
            err = 0.0
            for fold, wf in data:
                keys = self.system.solve(self.system.data_matrix(wf), self.system.rhs(wf, self.p), lam)
                held = (w > 0) & (wf == 0)
                r = self.system.predict(keys)[held] - self.p[held]
                err += float((w[held] * np.sum(r * r, axis=1)).sum())
            scores[float(tau)] = err
        return scores

    # orientations ---------------------------------------------------------------------
    def initial_keys(self, q_init: Array) -> Array:
        curve = SphericalBezier(self.t, q_init, "natural")
        keys, _ = lift(curve.evaluate(self.knots, clamp=True))
        return keys

    def _gn_step(self, keys: Array, w: Array, lam: float) -> tuple[Array, Array]:
        curve = SphericalBezier(self.knots, keys, self.end)
        e = _rotation_residuals(curve, self.t, self.q)
        g = _key_curvature(curve.keys, self.knots) if len(keys) > 2 else np.zeros((0, 3))
        rhs = self.system.rhs(w, e)
        if len(g):
            rhs -= lam * self.system.penalty_rhs(g)
        delta = self.system.solve(self.system.data_matrix(w), rhs, lam)
        return delta, e

    def fit_rotations(
        self, tau: float, keys0: Array, w0: Array, iterations: int = 8, robust: bool = True
    ) -> FitResult:
        lam = level_to_lambda(tau, self.rate)
        keys = keys0.copy()
        w = w0.copy()
        sigma = 0.0
        for it in range(iterations):
            delta, _ = self._gn_step(keys, w, lam)
            keys = qt.multiply(keys, qt.exp(0.5 * delta))
            curve = SphericalBezier(self.knots, keys, self.end)
            keys = curve.keys
            r = np.linalg.norm(_rotation_residuals(curve, self.t, self.q), axis=1)
            sigma = robust_sigma(r, w)
            w_new = tukey_weights(r, sigma)
            small = float(np.abs(delta).max()) < 1e-10
            if small and np.allclose(w_new, w, atol=1e-6):
                w = w_new
                break
            if not robust:
                if small:
                    break
                continue
            if it >= 2:  # let the chart settle before reweighting
                w = w_new
        return FitResult(keys, w, sigma, tau)

    def cv_rotations(self, taus: Array, keys: Array, w: Array) -> dict[float, float]:
        """Held-out error of one linearised step from ``keys`` (the chart of a good fit)."""
        curve = SphericalBezier(self.knots, keys, self.end)
        e = _rotation_residuals(curve, self.t, self.q)
        g = _key_curvature(curve.keys, self.knots) if len(keys) > 2 else np.zeros((0, 3))
        scores = {}
        data = [(fold, self._fold_weights(w, fold)) for fold in range(FOLDS)]
        for tau in taus:
            lam = level_to_lambda(tau, self.rate)
            err = 0.0
            for fold, wf in data:
                rhs = self.system.rhs(wf, e)
                if len(g):
                    rhs -= lam * self.system.penalty_rhs(g)
                delta = self.system.solve(self.system.data_matrix(wf), rhs, lam)
                held = (w > 0) & (wf == 0)
                r = self.system.predict(delta)[held] - e[held]
                err += float((w[held] * np.sum(r * r, axis=1)).sum())
            scores[float(tau)] = err
        return scores

    def _fold_weights(self, w: Array, fold: int) -> Array:
        wf = w.copy()
        wf[fold::FOLDS] = 0.0
        return wf


# -- helpers for the initial robust estimate ----------------------------------------------------


def _running_median(x: Array, width: int) -> Array:
    """Median over a centred window of ``width`` samples, per column (edges: shrinking window)."""
    from scipy.ndimage import median_filter

    return median_filter(x, size=(width, 1), mode="nearest")


def make_knots(times: Array, step: int) -> Array:
    """A regular knot grid of about ``step`` median frame intervals, ending on the last frame."""
    dt = float(np.median(np.diff(times)))
    span = times[-1] - times[0]
    count = max(int(np.ceil(span / (step * dt) - 1e-9)), 1)
    return np.linspace(times[0], times[-1], count + 1)


def _pick_tau(scores: dict[float, float]) -> float:
    taus = np.array(sorted(scores))
    vals = np.array([scores[t] for t in taus])
    return float(taus[int(np.argmin(vals))])


def _refine_grid(scores: dict[float, float]) -> np.ndarray:
    """Four more levels, log-spaced between the best level's neighbours on the grid."""
    taus = np.array(sorted(scores))
    i = int(np.argmin([scores[t] for t in taus]))
    lo, hi = taus[max(i - 1, 0)], taus[min(i + 1, len(taus) - 1)]
    fine = np.geomspace(lo, hi, 7)[1:-1]
    return fine[~np.isin(fine, taus)]


def smooth_fit(
    traj: Trajectory,
    *,
    level: float | str = "auto",
    keys: Any = "all",
    end: str = "natural",
    position: str = "bessel",
    camera: Camera | None = None,
    knot_step: int | None = None,
    rotation_level: float | None = None,
    position_level: float | None = None,
    tolerance: tuple[float, float] | None = None,
) -> PosePath:
    """An approximating :class:`PosePath` through noisy poses (see the module docstring).

    ``level``: smoothing time scale in seconds for both parts, or ``"auto"`` (per part, by
    cross-validation); ``rotation_level``/``position_level`` override it per part. Knots sit
    every ``knot_step`` frames (default 2; ``keys="every:K"`` sets it to K). With
    ``keys="auto"`` and ``tolerance=(deg, m)`` the result is then thinned to the fewest keys
    whose curve stays within the tolerance of the smoothed path.
    """
    from .fitting import select_keys  # noqa: F401  (keys syntax is shared with fit)

    if end == "closed":
        raise CamsmoothError("smoothing supports end='natural' or 'clamped', not 'closed'")
    if position != "bessel":
        raise CamsmoothError("smoothing fits Bessel-tangent positions; position='pchip' applies to interpolation")
    n = len(traj)
    if n < 4:
        raise CamsmoothError(f"smoothing needs at least 4 poses, got {n}")
    step = 2 if knot_step is None else int(knot_step)
    reduce_to_tolerance = False
    if isinstance(keys, str) and keys.startswith("every:"):
        try:
            step = int(keys.split(":", 1)[1])
        except ValueError:
            raise CamsmoothError(f"keys {keys!r}: expected every:K with an integer K") from None
    elif isinstance(keys, str) and keys == "auto":
        reduce_to_tolerance = True
        if tolerance is None:
            tolerance = (0.1, 0.005)
    elif not (isinstance(keys, str) and keys == "all"):
        raise CamsmoothError("with smoothing, keys must be 'all', 'every:K' or 'auto'")
    if step < 1:
        raise CamsmoothError("the knot step must be at least 1 frame")

    t = traj.times
    q, report = lift(traj.quaternions, t)
    p = traj.positions
    knots = make_knots(t, step)
    if len(knots) < 2:
        raise CamsmoothError("too few frames for the smoothing knots")
    sm = Smoother(t, q, p, knots, end)

    # Robust start: running medians knock out isolated outliers before any fit.
    width = 9
    q_med = qt.normalize(_running_median(q, width))
    p_med = _running_median(p, width)
    w0 = np.ones(n)
    r_rot = qt.angle(q_med, q)
    r_pos = np.linalg.norm(p_med - p, axis=1)
    w_rot0 = tukey_weights(r_rot, max(robust_sigma(r_rot), 1e-12) * 2.0)
    w_pos0 = tukey_weights(r_pos, max(robust_sigma(r_pos), 1e-15) * 2.0)
    if (w_rot0 > 0).sum() < 4 or (w_pos0 > 0).sum() < 4:
        raise CamsmoothError("almost every pose is an outlier: nothing consistent to smooth")

    duration = float(t[-1] - t[0])
    dt = float(np.median(np.diff(t)))
    taus = np.geomspace(2.0 * dt, max(min(duration, 20.0), 4.0 * dt), AUTO_GRID)
    auto_rot = rotation_level is None and level == "auto"
    auto_pos = position_level is None and level == "auto"
    fixed = None if level == "auto" else float(level)
    if fixed is not None and not (np.isfinite(fixed) and fixed >= 0):
        raise CamsmoothError(f"smoothing level must be >= 0 seconds or 'auto', got {level!r}")
    mid = float(np.sqrt(taus[0] * taus[-1])) if fixed is None else max(fixed, 1e-9)

    # Orientations: a first robust fit, then (auto) cross-validated level, then the final fit.
    keys0 = sm.initial_keys(q_med)
    first = sm.fit_rotations(rotation_level or (fixed if fixed else min(mid, 0.5)), keys0, w_rot0 * w0)
    rot_cv = None
    if auto_rot:
        rot_cv = sm.cv_rotations(taus, first.keys, first.weights)
        rot_cv.update(sm.cv_rotations(_refine_grid(rot_cv), first.keys, first.weights))
        tau_r = _pick_tau(rot_cv)
    else:
        tau_r = float(rotation_level if rotation_level is not None else fixed)
    rot = sm.fit_rotations(max(tau_r, 1e-9), first.keys, w_rot0 * w0)

    first_p = sm.fit_positions(position_level or (fixed if fixed else min(mid, 0.5)), w_pos0 * w0)
    pos_cv = None
    if auto_pos:
        pos_cv = sm.cv_positions(taus, first_p.weights)
        pos_cv.update(sm.cv_positions(_refine_grid(pos_cv), first_p.weights))
        tau_p = _pick_tau(pos_cv)
    else:
        tau_p = float(position_level if position_level is not None else fixed)
    pos = sm.fit_positions(max(tau_p, 1e-9), w_pos0 * w0)

    rejected = np.flatnonzero((rot.weights == 0) | (pos.weights == 0))
    info: dict[str, Any] = {
        "smooth": {
            "rotation_level_s": tau_r,
            "position_level_s": tau_p,
            "chosen_by": "cross-validation" if (auto_rot or auto_pos) else "given",
            "rotation_noise_deg": float(np.degrees(rot.sigma)),
            "position_noise_m": pos.sigma,
            "knots": len(knots),
            "knot_step_frames": step,
        },
        "rejected_frames": rejected.tolist(),
        "gaps": report.gaps.tolist(),
        "input_poses": n,
        "lift": {"flipped": len(report.flipped), "ambiguous": report.ambiguous.tolist(),
                 "gaps": report.gaps.tolist()},
    }
    orientation = SphericalBezier(knots, rot.keys, end)
    positions = HermiteCurve(knots, pos.keys, end)
    path = PosePath(orientation, positions, camera, info)
    if reduce_to_tolerance:
        from .keyframes import reduce_keys

        path = reduce_keys(path, tolerance[0], tolerance[1])
    path.info["keys"] = len(path.knots)
    return path
