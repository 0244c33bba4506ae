"""Choosing a level: cross-validation, the discrepancy principle, and local relaxation."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.fitting.outliers import bends
from camsmooth.fitting.reports import RelaxReport
from camsmooth.fitting.smoothing.parts import PartModel
from camsmooth.fitting.smoothing.robust import DISCREPANCY, clipped
from camsmooth.fitting.smoothing.screening import BridgedData
from camsmooth.fitting.smoothing.smoother import FitResult, Smoother

Array = NDArray[np.float64]


SE_RULE = 0.25  # standard errors of held-out error a smaller level may cost


def pick_tau(scores: dict[float, Array]) -> float:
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


def refine_grid(scores: dict[float, Array]) -> np.ndarray:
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


def as_level(level: float | str, name: str = "smoothing level") -> float:
    """A level in seconds, checked: finite and at least 0."""
    try:
        v = float(level)
    except (TypeError, ValueError, OverflowError):
        raise CamsmoothError(f"{name} must be >= 0 seconds or 'auto', got {level!r}") from None
    if not (np.isfinite(v) and v >= 0):
        raise CamsmoothError(f"{name} must be >= 0 seconds or 'auto', got {level!r}")
    return v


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


def relaxed_fit(sm: Smoother, model: PartModel, tau: float, data: BridgedData, keys0: Array | None,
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
    steps_in = model.steps(model.data(sm))  # the input's motion
    try:
        for rounds in range(1, RELAX_ROUNDS + 1):
            sm.system.set_row_weights(factor)
            if rounds == 1 and uniform is not None:  # the uniform fit is already at hand
                fit = uniform
            else:
                fit = model.fit(sm, tau, data.w, keys0 if fit is None else fit.keys)
            e = model.residuals(sm, fit)
            s_in, s_fit = steps_in, model.steps(model.values(sm, fit))
            z = _windowed_significance(sm.t, clipped(e, sigma), data.scored, sigma, width)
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


def level_by_discrepancy(sm: Smoother, model: PartModel, tau: float, data: BridgedData, keys0: Array | None,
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
        fit = model.fit(sm, cand, data.w, keys)
        keys = fit.keys
        r = np.linalg.norm(clipped(model.residuals(sm, fit)[data.scored], sigma), axis=1)
        if float(np.sqrt(np.mean(r * r) / 3.0)) <= DISCREPANCY * sigma:  # per-axis RMS
            return cand, fit
    return 0.0, fit


JERK_FACTOR = 2.0  # a fit bending more than this many times the input (plus noise) adds jerk


def added_jerk(s_in: Array, s_fit: Array, sigma: float) -> NDArray[np.bool_]:
    """Per sample: whether the fit bends (its local second difference) more than
    ``JERK_FACTOR`` times the input did, beyond the noise and a thousandth of the motion."""
    n = len(s_in) + 1
    b_in, b_fit = bends(s_in, n), bends(s_fit, n)
    floor = 4.0 * sigma + 1e-3 * float(np.sqrt(np.mean(np.sum(s_in * s_in, axis=1)))) if len(s_in) else 0.0
    return b_fit > JERK_FACTOR * b_in + floor
