"""Do no harm, measured: the evidence a chosen level must show before ``auto`` keeps it.

Real estimation errors are not white, and sparse sampling hides motion from any smoother,
so a level chosen by cross-validation is only a candidate. Per part it is kept when:

* **held-out prediction**: fitted without every fifth frame in turn, the smoothed part
  predicts the held-out frames better than plain interpolation of the raw frames around
  them: in total (at most ``HELD_OUT_MAX`` of interpolation's squared error) and frame by
  frame (a sign test on the paired errors, ``HELD_OUT_Z`` standard errors). Where the input is accurate for
  its sampling (bundle-adjusted keyframes, SfM, a 1 Hz track), interpolation wins or ties:
  there is nothing to gain and motion to lose;
* **discrepancy**: its residuals are no larger than the noise the neighbour test estimated
  (a fit that leaves more removes motion: Morozov's principle);
* **whiteness**: its residuals are not correlated from frame to frame the way removed
  motion is (lag-one autocorrelation, within runs between gaps);
* **motion**: its residuals do not grow with the motion (their rank correlation with the
  fitted path's bending).

A part that fails is held back: the path interpolates its kept frames.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from camsmooth.curves.hermite import HermiteCurve
from camsmooth.fitting.outliers import bends
from camsmooth.fitting.reports import NoHarmCheck
from camsmooth.fitting.smoothing.parts import PartModel
from camsmooth.fitting.smoothing.robust import DISCREPANCY, clipped
from camsmooth.fitting.smoothing.rotations import interpolate_at, residuals_to
from camsmooth.fitting.smoothing.screening import BridgedData
from camsmooth.fitting.smoothing.smoother import FOLDS, FitResult, Smoother

Array = NDArray[np.float64]

HELD_OUT_MAX = 0.75  # smoothing must predict held-out frames this much better than interpolation (squared)
HELD_OUT_Z = 2.0  # ... and at more frames than chance gives, by this many standard errors
WHITENESS_MAX = 0.5  # lag-one autocorrelation of residuals beyond which they are motion
NO_GAIN = "it predicts held-out frames no better than"  # the reason's words when nothing is gained
MOTION_MAX = 0.3  # rank correlation of residual size with the path's bending beyond which they are motion


def held_out_errors(sm: Smoother, model: PartModel, fit: FitResult, tau: float, data: BridgedData,
                    ) -> tuple[Array, Array]:
    """Squared held-out errors, per scored frame held out, of the fit at level ``tau`` and of
    plain interpolation of the frames left in (the folds of cross-validation)."""
    smooth = model.cross_validation(sm, fit, data.w, data.scored)(np.array([tau]))[float(tau)]
    interp = []
    n = len(sm.t)
    for fold in range(FOLDS):
        left_in = np.ones(n, bool)
        left_in[fold::FOLDS] = False
        left_in &= data.w >= 1.0  # interpolate the kept frames only
        held = np.flatnonzero(data.scored & (np.arange(n) % FOLDS == fold))
        if len(held) == 0:
            continue
        ins = np.flatnonzero(left_in)
        if len(ins) < 2:
            interp.append(np.full(len(held), np.inf))
            continue
        if model.name == "rotation":
            pred = interpolate_at(sm.t[ins], sm.q[ins], sm.t[held])
            e = residuals_to(pred, sm.q[held])
        else:
            e = HermiteCurve(sm.t[ins], sm.p[ins], "natural").evaluate(sm.t[held], clamp=True) - sm.p[held]
        interp.append(np.sum(e * e, axis=1))
    return smooth, np.concatenate(interp) if interp else np.zeros(0)


def lag_one_correlation(e: Array, scored: NDArray[np.bool_], breaks_after: NDArray[np.intp]) -> float:
    """Lag-one autocorrelation of residual vectors over consecutive scored frames, not across
    the gap steps ``breaks_after`` (frame ``i`` to ``i + 1``)."""
    pair = scored[:-1] & scored[1:]
    pair[np.asarray(breaks_after, dtype=np.intp)] = False
    den = float(np.sum(e[scored] * e[scored]))
    if den <= 0 or not pair.any():
        return 0.0
    return float(np.sum(e[:-1][pair] * e[1:][pair])) / den


def rank_correlation(x: Array, y: Array) -> float:
    """Spearman's rank correlation (0 when either is constant)."""
    if len(x) < 3:
        return 0.0
    rx, ry = np.argsort(np.argsort(x)).astype(float), np.argsort(np.argsort(y)).astype(float)
    rx -= rx.mean()
    ry -= ry.mean()
    den = float(np.sqrt(np.sum(rx * rx) * np.sum(ry * ry)))
    return float(np.sum(rx * ry)) / den if den > 0 else 0.0


def motion_reason(evidence: NoHarmCheck) -> str | None:
    """Why the residuals of a fit look like motion rather than noise, or ``None``."""
    if evidence.residual_noise_ratio > DISCREPANCY:
        return f"its residuals are {evidence.residual_noise_ratio:.2f} times the noise"
    if evidence.residual_autocorrelation > WHITENESS_MAX:
        rho = evidence.residual_autocorrelation
        return f"its residuals are correlated from frame to frame ({rho:.2f}), as removed motion is"
    if evidence.motion_correlation > MOTION_MAX:
        return f"its residuals grow with the motion (rank correlation {evidence.motion_correlation:.2f})"
    return None


#: The evidence when no level above 0 keeps the residuals within the noise.
NO_LEVEL = NoHarmCheck(passed=False, reason="no level above 0 keeps its residuals within the noise",
                       held_out_ratio=float("nan"), residual_noise_ratio=float("nan"),
                       residual_autocorrelation=float("nan"), motion_correlation=float("nan"))


def check(sm: Smoother, model: PartModel, fit: FitResult, uniform: FitResult, tau: float, data: BridgedData,
          sigma: float, gap_steps: NDArray[np.intp]) -> NoHarmCheck:
    """The no-harm evidence (module docstring) for ``fit`` of ``model`` at level ``tau``;
    ``uniform``: the fit at the uniform level (cross-validation is linearised there)."""
    scored = data.scored
    smooth_err, interp_err = held_out_errors(sm, model, uniform, tau, data)
    m = min(len(smooth_err), len(interp_err))
    d = smooth_err[:m] - interp_err[:m]
    total_i = float(interp_err[:m].sum())
    ratio = float(smooth_err[:m].sum()) / total_i if total_i > 0 else np.inf
    # a sign test on the paired errors: heavy tails (a frame next to an outlier) do not sway it
    wins = float(np.sum(d < 0)) - 0.5 * float(np.sum(d == 0))
    predicts = ratio <= HELD_OUT_MAX and m > 0 and (wins - 0.5 * m) > HELD_OUT_Z * 0.5 * np.sqrt(m)
    e = model.residuals(sm, fit)
    r = np.linalg.norm(clipped(e[scored], sigma), axis=1)
    noise_ratio = float(np.sqrt(np.mean(r * r) / 3.0)) / sigma if sigma > 0 else np.inf
    rho = lag_one_correlation(e, scored, gap_steps)
    bend = bends(model.steps(model.values(sm, fit)), len(e))
    motion = rank_correlation(np.linalg.norm(e, axis=1)[scored], bend[scored])
    reason = None if predicts else (f"{NO_GAIN} interpolating the input "
                                    f"({ratio:.2f} of interpolation's error)")
    evidence = NoHarmCheck(passed=False, reason=reason, held_out_ratio=ratio,
                           residual_noise_ratio=noise_ratio, residual_autocorrelation=rho,
                           motion_correlation=motion)
    reason = reason or motion_reason(evidence)
    return NoHarmCheck(passed=reason is None, reason=reason, held_out_ratio=ratio,
                       residual_noise_ratio=noise_ratio, residual_autocorrelation=rho,
                       motion_correlation=motion)


__all__ = ["HELD_OUT_MAX", "MOTION_MAX", "NO_GAIN", "NO_LEVEL", "WHITENESS_MAX", "check", "held_out_errors",
           "lag_one_correlation", "motion_reason", "rank_correlation"]
