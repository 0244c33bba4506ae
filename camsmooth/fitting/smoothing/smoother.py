"""One part's penalised fit on one knot grid, and its cross-validation.

:class:`Smoother` holds the samples (times, lifted quaternions, positions) and the banded
system; it fits positions (linear, reweighted) and rotations (Gauss-Newton), and builds the
held-out folds of :class:`CrossValidation`. The smoothing level is a time scale ``tau`` in
seconds: motions with periods shorter than ``tau`` are attenuated by more than half.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray

from camsmooth.fitting.smoothing.banded import Basis, PenalisedSystem, hermite_basis
from camsmooth.fitting.smoothing.robust import robust_sigma, tukey_reweight, tukey_weights
from camsmooth.fitting.smoothing.rotations import (
    FrameCurve,
    KeyedCurve,
    gauss_newton_rotations,
    interpolate_at,
    key_roughness,
    residuals_to,
)
from camsmooth.geometry.lift import lift
from camsmooth.vocabulary import SmoothEnd

Array = NDArray[np.float64]


AUTO_GRID = 17  # levels tried by the cross-validation
FOLDS = 5


def level_to_lambda(tau: float, rate: float, order: int = 3) -> float:
    """Penalty weight for a smoothing time scale ``tau`` (s) at ``rate`` samples per second:
    the fit's response ``1/(1 + lam_c omega^(2 order))`` is one half at period ``tau``."""
    return rate * (tau / (2.0 * np.pi)) ** (2 * order)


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
        self, times: Array, quaternions: Array, positions: Array, knots: Array, end: SmoothEnd,
        order: int = 3,
        breaks: NDArray[np.intp] | None = None,
    ) -> None:
        self.t = times
        self.q = quaternions
        self.p = positions
        self.q0, self.p0 = quaternions, positions  # the primary candidates, kept when swapping
        self.knots = knots
        self.end = end
        # samples per second where there are samples (the steps inside gaps do not dilute it)
        steps = np.diff(times)
        inside = np.zeros(len(steps), bool)
        if breaks is not None and len(breaks):
            b = np.asarray(breaks, dtype=np.intp)
            mid = 0.5 * (times[1:] + times[:-1])
            seg = np.clip(np.searchsorted(knots, mid, side="right") - 1, 0, len(knots) - 2)
            inside = np.isin(seg, b)
        kept = steps[~inside]
        self.rate = len(kept) / max(float(kept.sum()), 1e-300) if len(kept) else 1.0
        self.order = order
        self.breaks = np.zeros(0, np.intp) if breaks is None else np.asarray(breaks, dtype=np.intp)
        basis = hermite_basis(knots, times, end, self.breaks)
        self.system = PenalisedSystem(basis, knots, order, self.breaks)
        self.frames = FrameCurve(knots, times, end, self.breaks)
        self._last: SampleFrames | None = None  # the latest rotation fit at the samples

    def with_data(self, quaternions: Array, positions: Array) -> Smoother:
        """A smoother of other values at the same samples: it shares this one's knots, basis
        and banded system (they depend on the times alone), so that refitting after a
        rejection neither rebuilds them nor holds them twice."""
        other = copy.copy(self)
        other.q, other.p = quaternions, positions
        other.q0, other.p0 = quaternions, positions
        other._last = None
        return other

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
        keys, _ = lift(interpolate_at(self.t, q_init, self.knots))
        return keys

    def rotation_residuals(self, c: KeyedCurve) -> tuple[Array, Array]:
        """``(residual rotation vectors (N, 3) rad, orientations (N, 4))`` of curve ``c`` at
        the samples: ``2 log(R(t)^-1 y)`` (body frame of the curve)."""
        r = self.frames.evaluate(c)
        return residuals_to(r, self.q), r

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


def frame_knots(times: Array, step: int, gaps: NDArray[np.intp]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Knots on the frames' own times: every ``step``-th frame of each run between the gap
    steps ``gaps`` (frame ``i`` to ``i + 1``), both ends of every run included. Returns the
    frames that are knots and the knot segments that are gaps."""
    n = len(times)
    starts = np.r_[0, np.asarray(gaps, dtype=np.intp) + 1]
    ends = np.r_[np.asarray(gaps, dtype=np.intp), n - 1]
    picks = [np.unique(np.r_[np.arange(a, b + 1, step), b]) for a, b in zip(starts, ends)]
    idx = np.concatenate(picks).astype(np.intp)
    # a gap's first frame ends its run; the knot segment starting at it is the gap
    breaks = np.searchsorted(idx, np.asarray(gaps, dtype=np.intp)).astype(np.intp)
    return idx, breaks


def make_knots(times: Array, step: int) -> Array:
    """A regular knot grid of about ``step`` median frame intervals, ending on the last frame."""
    dt = float(np.median(np.diff(times)))
    span = times[-1] - times[0]
    count = max(int(np.ceil(span / (step * dt) - 1e-9)), 1)
    return np.linspace(times[0], times[-1], count + 1)
