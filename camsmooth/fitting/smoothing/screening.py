"""Which frames the fits see: outliers against their neighbours, bridges for rejected
frames, the alternatives of ambiguous poses, and spikes a cluster hid."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from camsmooth.curves.hermite import HermiteCurve
from camsmooth.errors import CamsmoothError
from camsmooth.fitting.outliers import TUKEY_C, NeighbourTest, bends
from camsmooth.fitting.smoothing.parts import POSITION, ROTATION
from camsmooth.fitting.smoothing.robust import running_median
from camsmooth.fitting.smoothing.rotations import interpolate_at
from camsmooth.fitting.smoothing.smoother import FitResult, Smoother
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.lift import lift
from camsmooth.trajectory import Trajectory
from camsmooth.vocabulary import SmoothEnd

Array = NDArray[np.float64]


BRIDGE_WEIGHT = 0.1  # weight of the bridge values standing in for rejected frames
REPORT_FRACTION = 0.03  # more rejected frames than this is said out loud


@dataclass(frozen=True, eq=False)
class BridgedData:
    """The samples a fit sees: the frames, rejected ones replaced by the curve through the
    kept ones; ``w`` their weights, ``scored`` the kept frames (the only ones
    cross-validation and checks count), ``real`` each input frame's sample."""

    t: Array
    q: Array
    p: Array
    w: Array
    scored: NDArray[np.bool_]
    real: NDArray[np.intp]  # index of each input frame in the arrays


def bridged_data(t: Array, q: Array, p: Array, outlier: NDArray[np.bool_]) -> BridgedData:
    """The frames with the rejected ones replaced by the curve through the kept ones, at
    :data:`BRIDGE_WEIGHT` (so that no stretch of the fit is ever free)."""
    n = len(t)
    w = np.ones(n)
    if not outlier.any():
        return BridgedData(t, q, p, w, np.ones(n, bool), np.arange(n))
    kept = np.flatnonzero(~outlier)
    q, p = q.copy(), p.copy()
    q[outlier] = interpolate_at(t[kept], q[kept], t[outlier])
    p[outlier] = HermiteCurve(t[kept], p[kept], "natural").evaluate(t[outlier], clamp=True)
    q, _ = lift(q)
    w[outlier] = BRIDGE_WEIGHT
    return BridgedData(t, q, p, w, ~outlier, np.arange(n))


SPIKE = 3.0  # a missed outlier stands this many times above its neighbours' residuals


def reject_missed(sm: Smoother, data: BridgedData, rot: FitResult, pos: FitResult,
                   tests: tuple[NeighbourTest, NeighbourTest], outlier: NDArray[np.bool_],
                   frames: tuple[Array, Array, Array, float], levels: tuple[float, float],
                   ) -> tuple[NDArray[np.bool_], BridgedData, Smoother, FitResult, FitResult]:
    """Reject :func:`missed_outliers` and refit, the worst spikes first (each refit lets
    the next one stand out), up to three times."""
    t, q, p, dt = frames
    for _ in range(3):
        missed = missed_outliers(sm, rot, pos, data, tests) & ~outlier
        if not missed.any():
            break
        outlier = outlier | missed
        data = bridged_data(t, q, p, outlier)
        sm = sm.with_data(data.q, data.p)  # the same frames: only rejected ones' values change
        rot = ROTATION.fit(sm, levels[0], data.w, rot.keys)
        pos = POSITION.fit(sm, levels[1], data.w)
    return outlier, data, sm, rot, pos


def missed_outliers(sm: Smoother, rot: FitResult, pos: FitResult, data: BridgedData,
                     tests: tuple[NeighbourTest, NeighbourTest]) -> NDArray[np.bool_]:
    """Input frames the fit misses by more than noise and more than the fit's own bending
    there, as a spike above their neighbours' residuals: what a cluster of outliers hides
    from the neighbour test (their neighbours' predictions bend with them, the smooth fit
    does not). A fit that cuts real motion leaves a smooth run of residuals, no spike."""
    from scipy.ndimage import median_filter

    from camsmooth.fitting.outliers import ROUGHNESS_FACTOR, motion_floor

    bad = np.zeros(len(data.real), bool)
    for model, fit, test in ((ROTATION, rot, tests[0]), (POSITION, pos, tests[1])):
        e = np.linalg.norm(model.residuals(sm, fit)[data.real], axis=1)
        steps = model.steps(model.values(sm, fit)[data.real])
        floor = motion_floor(bends(steps, len(e)))
        thr = np.maximum(TUKEY_C * test.sigma * np.sqrt(3.0), ROUGHNESS_FACTOR * floor)
        around = median_filter(e, footprint=np.r_[np.ones(3), 0.0, np.ones(3)].astype(bool), mode="nearest")
        bad |= (e > thr) & (e > SPIKE * around)
    return bad


def choose_alternatives(traj: Trajectory, alternatives: Trajectory, t: Array, q: Array, p: Array,
                         outlier: NDArray[np.bool_], knots: Array, end: SmoothEnd, in_camera: bool,
                        tau_r: float, tau_p: float, breaks: NDArray[np.intp] | None = None,
                        centre: Array | None = None) -> tuple[Array, Array, NDArray[np.bool_]]:
    """Each frame's candidate (its pose or its alternative) that agrees with a smooth fit;
    ``centre``: what was subtracted from the positions ``p`` (and is from the alternatives')."""
    alt_q, alt_p = _check_alternatives(alternatives, traj)
    if in_camera:
        alt_p = -qt.rotate(qt.conjugate(alt_q), alt_p)
    if centre is not None:
        alt_p = alt_p - centre
    sm = Smoother(t, q, p, knots, end, breaks=breaks)
    w = (~outlier).astype(np.float64)
    first = sm.fit_rotations(max(tau_r, 1e-9), sm.initial_keys(qt.normalize(running_median(q, 5))), w)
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


def report_rejections(outlier: NDArray[np.bool_], t: Array) -> None:
    """Warn when more than :data:`REPORT_FRACTION` of the frames were rejected."""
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
