"""The oracle smoother: the best least-squares spline fit that honest data allows.

It knows what no real smoother can: the true outlier labels (outliers get weight 0) and the
ground truth, by which it picks the knot spacing (unpenalised least squares, a knot every
k frames, k searched over a range) separately for rotation and position. The smoothing
targets are stated relative to it.

    from oracle_smoothing import oracle_fit
"""

from __future__ import annotations

import numpy as np

from camsmooth.curves.hermite import HermiteCurve
from camsmooth.curves.sbezier import SphericalBezier
from camsmooth.fitting.smoothing import Smoother, make_knots
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.lift import lift
from camsmooth.trajectory import Trajectory

STEPS = (2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30, 40, 50, 60, 80)


def oracle_fit(obs: Trajectory, inlier: np.ndarray, truth: Trajectory) -> tuple[Trajectory, dict]:
    """Estimates at ``obs.times`` from the best knot spacing for each part (chosen by ``truth``).

    ``inlier``: boolean per observation; ``truth``: ground truth at the same times.
    """
    q, _ = lift(obs.quaternions, obs.times)
    w = inlier.astype(float)
    best_r = best_p = None
    for step in STEPS:
        knots = make_knots(obs.times, step)
        if len(knots) < 3 or len(knots) * 2 > inlier.sum():
            continue
        sm = Smoother(obs.times, q, obs.positions, knots, "natural")
        keys0 = sm.initial_keys(q)  # start from the data itself; outliers are weighted out
        rot = sm.fit_rotations(1e-6, keys0, w, iterations=10, robust=False)
        est_q = SphericalBezier(knots, rot.keys).evaluate(obs.times, clamp=True)
        err_r = float(np.sqrt(np.mean(qt.angle(est_q, truth.quaternions) ** 2)))
        pos = sm.fit_positions(1e-6, w, robust=False)
        est_p = HermiteCurve(knots, pos.keys).evaluate(obs.times, clamp=True)
        err_p = float(np.sqrt(np.mean(np.sum((est_p - truth.positions) ** 2, axis=1))))
        if best_r is None or err_r < best_r[0]:
            best_r = (err_r, step, est_q)
        if best_p is None or err_p < best_p[0]:
            best_p = (err_p, step, est_p)
    est = Trajectory(obs.times, best_r[2], best_p[2])
    return est, {"rotation_knot_step": best_r[1], "position_knot_step": best_p[1]}
