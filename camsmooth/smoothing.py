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
* **Robustness**: starting weights come from how far each frame is from what its
  neighbours predict; then iteratively reweighted with Tukey's biweight on the residual
  norm, the scale from the median residual; frames whose weight reaches zero are the
  rejected outliers (listed). Quaternion signs are lifted first. Frames missing for a while
  (gaps) simply have no data near some knots: the penalty bridges them with the smoothest
  motion (reported).

The smoothing level is a time scale ``tau`` in seconds: motions with periods shorter than
``tau`` are attenuated by more than half (the penalised fit's response is
``1/(1 + lam_c omega^6)`` with ``lam_c = (tau/2 pi)^6``). ``auto`` picks ``tau`` for
rotation and position separately by cross-validation: every fifth frame is held out in
turn, and the level that predicts held-out inliers best wins.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb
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

    def __init__(self, basis: Basis, knots: Array, order: int) -> None:
        self.basis = basis
        self.order = order
        self.n = basis.n_keys
        pen = np.zeros((4, self.n))
        if self.n > order:
            self.dcols, self.dcoef, self.dweight = difference_operator(knots, order)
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
                out[:, d] += np.bincount(
                    self.basis.cols[:, a], weights=w * self.basis.vals[:, a] * y[:, d], minlength=self.n
                )
        return out

    def penalty_rhs(self, g: Array) -> Array:
        """``P``-side offset ``D^T H g`` for an offset ``g (K-2, d)`` of the differences."""
        out = np.zeros((self.n, g.shape[1]))
        for a in range(self.order + 1):
            for d in range(g.shape[1]):
                out[:, d] += np.bincount(
                    self.dcols[:, a], weights=self.dweight * self.dcoef[:, a] * g[:, d], minlength=self.n
                )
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


def _rotation_residuals(curve: SphericalBezier, t: Array, y: Array) -> Array:
    """Rotation vectors ``2 log(R(t)^-1 y)`` (body frame of the curve), radians."""
    r = curve.evaluate(t, clamp=True)
    d = qt.multiply(qt.conjugate(r), y)
    d = np.where(d[:, :1] < 0, -d, d)
    return 2.0 * qt.log(d)


def _key_roughness(keys: Array, knots: Array, order: int) -> Array:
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


@dataclass
class FitResult:
    keys: Array
    weights: Array
    sigma: float
    tau: float
    cv: dict[float, float] | None = None


class Smoother:
    """Robust penalised fits of orientations and positions on one knot grid."""

    def __init__(
        self, times: Array, quaternions: Array, positions: Array, knots: Array, end: str, order: int = 3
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

    def cv_positions(self, taus: Array, w: Array) -> dict[float, float]:
        """Held-out error of each level; each fold's banded matrices are built once."""
        folds = []
        for fold in range(FOLDS):
            wf = self._fold_weights(w, fold)
            held = (w > 0) & (wf == 0)
            folds.append((self.system.data_matrix(wf), self.system.rhs(wf, self.p), held))
        scores = {}
        for tau in taus:
            lam = level_to_lambda(tau, self.rate, self.order)
            err = 0.0
            for ab, rhs, held in folds:
                keys = self.system.solve(ab, rhs, lam)
                r = self.system.predict(keys)[held] - self.p[held]
                err += float((w[held] * np.sum(r * r, axis=1)).sum())
            scores[float(tau)] = err
        return scores

    # orientations ---------------------------------------------------------------------
    def initial_keys(self, q_init: Array) -> Array:
        curve = SphericalBezier(self.t, q_init, "natural")
        keys, _ = lift(curve.evaluate(self.knots, clamp=True))
        return keys

    def fit_rotations(
        self,
        tau: float,
        keys0: Array,
        w0: Array,
        iterations: int = 12,
        robust: bool = True,
        tol_rad: float = 1e-8,
    ) -> FitResult:
        """Gauss-Newton in the key tangent spaces, reweighting (Tukey) from the second step."""
        lam = level_to_lambda(tau, self.rate, self.order)
        curve = SphericalBezier(self.knots, keys0, self.end)
        e = _rotation_residuals(curve, self.t, self.q)
        w = w0.copy()
        for it in range(iterations):
            rhs = self.system.rhs(w, e)
            if len(self.knots) > self.order:
                rhs -= lam * self.system.penalty_rhs(_key_roughness(curve.keys, self.knots, self.order))
            delta = self.system.solve(self.system.data_matrix(w), rhs, lam)
            curve = SphericalBezier(self.knots, qt.multiply(curve.keys, qt.exp(0.5 * delta)), self.end)
            e = _rotation_residuals(curve, self.t, self.q)
            converged = float(np.abs(delta).max()) < tol_rad
            if robust and it >= 1:  # let the chart settle before reweighting
                r = np.linalg.norm(e, axis=1)
                w_new = tukey_weights(r, robust_sigma(r))
                converged = converged and np.allclose(w_new, w, atol=1e-6)
                w = w_new
            if converged:
                break
        r = np.linalg.norm(e, axis=1)
        return FitResult(curve.keys, w, robust_sigma(r), tau)

    def cv_rotations(self, taus: Array, keys: Array, w: Array) -> dict[float, float]:
        """Held-out error of one linearised step from ``keys`` (the chart of a good fit)."""
        curve = SphericalBezier(self.knots, keys, self.end)
        e = _rotation_residuals(curve, self.t, self.q)
        g = _key_roughness(curve.keys, self.knots, self.order) if len(keys) > self.order else np.zeros((0, 3))
        pen_rhs = self.system.penalty_rhs(g) if len(g) else np.zeros((len(keys), 3))
        folds = []
        for fold in range(FOLDS):
            wf = self._fold_weights(w, fold)
            held = (w > 0) & (wf == 0)
            folds.append((self.system.data_matrix(wf), self.system.rhs(wf, e), held))
        scores = {}
        for tau in taus:
            lam = level_to_lambda(tau, self.rate, self.order)
            err = 0.0
            for ab, rhs, held in folds:
                delta = self.system.solve(ab, rhs - lam * pen_rhs, lam)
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


_PAIRS = ((-1, 1), (-2, 2), (-2, -1), (1, 2), (-2, 1), (-1, 2))


def neighbour_prediction(times: Array, x: Array) -> Array:
    """Each frame predicted from its neighbours alone: the component-wise median of the
    six straight lines through two of the frames at offsets -2, -1, +1, +2.

    An outlier never predicts itself and spoils at most half of its neighbours'
    predictions, and a straight line follows steady motion, unlike a running median (which
    lags behind fast turns and would flag them as outliers).
    """
    n = len(times)
    idx = np.arange(n)
    preds = []
    for a, b in _PAIRS:
        ia, ib = np.clip(idx + a, 0, n - 1), np.clip(idx + b, 0, n - 1)
        ta, tb = times[ia], times[ib]
        same = ia == ib
        lam = np.where(same, 0.0, (times - ta) / np.where(same, 1.0, tb - ta))
        preds.append(x[ia] + lam[:, None] * (x[ib] - x[ia]))
    return np.median(np.stack(preds), axis=0)


def _check_alternatives(alt: Trajectory, traj: Trajectory) -> tuple[Array, Array]:
    if len(alt) != len(traj) or not np.array_equal(alt.times, traj.times):
        raise CamsmoothError("alternatives must have one pose per frame, at the same times")
    q, _ = lift(traj.quaternions)
    aq = alt.quaternions * np.where(np.einsum("ij,ij->i", alt.quaternions, q) < 0, -1.0, 1.0)[:, None]
    return aq, alt.positions


def _prefer_alternative(sm: Smoother, rot: FitResult, pos: FitResult, alt_q: Array, alt_p: Array) -> NDArray:
    """Frames whose alternative candidate fits the current smooth path better (in noise units)."""
    curve = SphericalBezier(sm.knots, rot.keys, sm.end)
    r = curve.evaluate(sm.t, clamp=True)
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
    alternatives: Trajectory | None = None,
    position_frame: str = "world",
) -> PosePath:
    """An approximating :class:`PosePath` through noisy poses (see the module docstring).

    ``level``: smoothing time scale in seconds for both parts, or ``"auto"`` (per part, by
    cross-validation); ``rotation_level``/``position_level`` override it per part. Knots sit
    every ``knot_step`` frames (default 2; ``keys="every:K"`` sets it to K). With
    ``keys="auto"`` and ``tolerance=(deg, m)`` the result is then thinned to the fewest keys
    whose curve stays within the tolerance of the smoothed path.

    ``alternatives``: a second candidate pose per frame (same times), as a single AprilTag's
    two planar (IPPE) solutions give; each frame then uses whichever candidate agrees with
    the smooth fit (listed in ``info["alternatives_chosen"]``).

    ``position_frame``: ``"world"`` smooths the camera centres; ``"camera"`` smooths the
    translation in the camera frame (``t = -R_cw c``, COLMAP's) and rebuilds the centres from
    the smoothed rotation. For poses measured relative to one tag or object at the world
    origin (a single AprilTag), the centre's error is mostly the rotation's error times the
    distance, while ``t`` is measured well: there "camera" removes the rotation noise from
    the centres too.
    """

    if end == "closed":
        raise CamsmoothError("smoothing supports end='natural' or 'clamped', not 'closed'")
    if position != "bessel":
        raise CamsmoothError(
            "smoothing fits Bessel-tangent positions; position='pchip' applies to interpolation"
        )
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
    if position_frame not in ("world", "camera"):
        raise CamsmoothError(f"position_frame must be 'world' or 'camera', got {position_frame!r}")
    in_camera = position_frame == "camera"
    p = -qt.rotate(qt.conjugate(q), traj.positions) if in_camera else traj.positions
    knots = make_knots(t, step)
    if len(knots) < 2:
        raise CamsmoothError("too few frames for the smoothing knots")
    sm = Smoother(t, q, p, knots, end)

    # Robust start: frames far from what their neighbours predict get low starting weights;
    # a running median gives the first chart for the rotations.
    q_med = qt.normalize(_running_median(q, 5))
    r_rot = qt.angle(qt.normalize(neighbour_prediction(t, q)), q)
    r_pos = np.linalg.norm(neighbour_prediction(t, p) - p, axis=1)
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

    # First robust fits at a moderate level; then (auto) cross-validated levels; final fits.
    keys0 = sm.initial_keys(q_med)
    start_tau = 0.5
    tau_r0 = rotation_level or (fixed if fixed else start_tau)
    tau_p0 = position_level or (fixed if fixed else start_tau)
    first = sm.fit_rotations(tau_r0, keys0, w_rot0)
    first_p = sm.fit_positions(tau_p0, w_pos0)
    if np.degrees(first.sigma) > INCONSISTENT_DEG:
        raise CamsmoothError(
            f"the poses do not form a consistent motion: even a smooth fit leaves rotation residuals "
            f"of {np.degrees(first.sigma):.0f} deg per axis (median); is every pose an outlier?"
        )
    swapped = np.zeros(n, bool)
    if alternatives is not None:
        alt_q, alt_p = _check_alternatives(alternatives, traj)
        if in_camera:
            alt_p = -qt.rotate(qt.conjugate(alt_q), alt_p)
        for _ in range(3):  # choose each frame's candidate against the current fit, refit
            pick = _prefer_alternative(sm, first, first_p, alt_q, alt_p)
            if np.array_equal(pick, swapped):
                break
            swapped = pick
            sm.q = np.where(swapped[:, None], alt_q, q)
            sm.p = np.where(swapped[:, None], alt_p, p)
            first = sm.fit_rotations(tau_r0, first.keys, np.maximum(first.weights, swapped))
            first_p = sm.fit_positions(tau_p0, np.maximum(first_p.weights, swapped))
    rot_cv = None
    if auto_rot:
        rot_cv = sm.cv_rotations(taus, first.keys, first.weights)
        rot_cv.update(sm.cv_rotations(_refine_grid(rot_cv), first.keys, first.weights))
        tau_r = _pick_tau(rot_cv)
    else:
        tau_r = float(rotation_level if rotation_level is not None else fixed)
    rot = sm.fit_rotations(max(tau_r, 1e-9), first.keys, first.weights)
    pos_cv = None
    if auto_pos:
        pos_cv = sm.cv_positions(taus, first_p.weights)
        pos_cv.update(sm.cv_positions(_refine_grid(pos_cv), first_p.weights))
        tau_p = _pick_tau(pos_cv)
    else:
        tau_p = float(position_level if position_level is not None else fixed)
    pos = sm.fit_positions(max(tau_p, 1e-9), first_p.weights)
    if (rot.weights > 0).sum() < 4 or (pos.weights > 0).sum() < 4:
        raise CamsmoothError("almost every pose is an outlier: nothing consistent to smooth")

    rejected = np.flatnonzero((rot.weights == 0) | (pos.weights == 0))
    info: dict[str, Any] = {
        "smooth": {
            "rotation_level_s": tau_r,
            "position_level_s": tau_p,
            "chosen_by": "cross-validation" if (auto_rot or auto_pos) else "given",
            "rotation_noise_deg": float(np.degrees(rot.sigma)),
            "position_noise_m": pos.sigma,
            "position_frame": position_frame,
            "knots": len(knots),
            "knot_step_frames": step,
        },
        "rejected_frames": rejected.tolist(),
        "alternatives_chosen": np.flatnonzero(swapped).tolist(),
        "gaps": report.gaps.tolist(),
        "input_poses": n,
        "lift": {
            "flipped": len(report.flipped),
            "ambiguous": report.ambiguous.tolist(),
            "gaps": report.gaps.tolist(),
        },
    }
    orientation = SphericalBezier(knots, rot.keys, end)
    centres = -qt.rotate(orientation.keys, pos.keys) if in_camera else pos.keys
    positions = HermiteCurve(knots, centres, end)
    path = PosePath(orientation, positions, camera, info)
    if reduce_to_tolerance:
        from .keyframes import reduce_keys

        path = reduce_keys(path, tolerance[0], tolerance[1])
    path.info["keys"] = len(path.knots)
    return path
