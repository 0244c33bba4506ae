"""Keyframe reduction: the fewest keys whose interpolating path stays near a smooth path.

Greedy refinement over candidate key times (the smooth path's own knots): start with the
two end keys, interpolate, measure the deviation from the smooth path on a dense grid, and
in every span that strays beyond the tolerance insert the candidate nearest to its worst
point. Each round is vectorised; the number of rounds grows with the logarithm of the key
count. The result is not a proven minimum (that is a hard combinatorial problem) but stays
within the tolerance everywhere on the grid and is typically close to the fewest keys.
"""

from __future__ import annotations

import numpy as np

from camsmooth.curves.hermite import HermiteCurve
from camsmooth.curves.kinds import curve_name, orientation_curve
from camsmooth.curves.path import PosePath
from camsmooth.errors import CamsmoothError
from camsmooth.fitting.reports import KeyframeReport
from camsmooth.geometry import quaternion as qt

CHECKS_PER_SPAN = 8


def reduce_keys(path: PosePath, tol_deg: float, tol_m: float) -> PosePath:
    """A path with few keys, within ``tol_deg`` degrees and ``tol_m`` metres of ``path``.

    Its report is ``path``'s with a :class:`KeyframeReport` added (none when ``path`` has
    no report). The reduced path is built with ``path``'s own curve (``bezier`` or ``c2``) and
    position tangents."""
    if not (tol_deg > 0 and tol_m > 0):
        raise CamsmoothError(f"tolerance must be positive, got {tol_deg} deg, {tol_m} m")
    cand = np.asarray(path.orientation_curve.times)  # the curves' local clock
    end = path.orientation_curve.end
    curve, tangents = curve_name(path.orientation_curve), path.position_curve.kind
    grid = np.concatenate(
        [np.linspace(a, b, CHECKS_PER_SPAN, endpoint=False) for a, b in zip(cand[:-1], cand[1:])]
        + [cand[-1:]]
    )
    ref_q = path.orientation_curve.evaluate(grid)
    ref_p = path.position_curve.evaluate(grid)
    cand_q = path.orientation_curve.keys
    cand_p = path.position_curve.keys
    tol_rad = np.radians(tol_deg)
    chosen = np.array([0, len(cand) - 1])
    for _ in range(len(cand)):
        kt = cand[chosen]
        rot = orientation_curve(kt, cand_q[chosen], end, curve)
        pos = HermiteCurve(kt, cand_p[chosen], end, tangents)
        err = np.maximum(
            qt.angle(rot.evaluate(grid, clamp=True), ref_q) / tol_rad,
            np.linalg.norm(pos.evaluate(grid, clamp=True) - ref_p, axis=1) / tol_m,
        )
        span = np.clip(np.searchsorted(kt, grid, side="right") - 1, 0, len(kt) - 2)
        worst = np.full(len(kt) - 1, -1.0)
        np.maximum.at(worst, span, err)
        bad = np.flatnonzero(worst > 1.0)
        if len(bad) == 0:
            break
        # For each bad span, the grid point of largest error, then the nearest candidate.
        order = np.lexsort((-err, span))
        first_of_span = order[np.searchsorted(span[order], bad)]
        at = grid[first_of_span]
        new = np.clip(np.searchsorted(cand, at), 1, len(cand) - 1)
        new = np.where(np.abs(cand[new - 1] - at) < np.abs(cand[new] - at), new - 1, new)
        # Stay strictly inside the span (its end keys are already chosen).
        lo, hi = chosen[bad], chosen[bad + 1]
        new = np.clip(new, lo + 1, hi - 1)
        ok = hi - lo > 1
        if not ok.any():
            break
        chosen = np.unique(np.concatenate([chosen, new[ok]]))
    kt = cand[chosen]
    found = KeyframeReport(keys=len(chosen), candidates=len(cand), tolerance_deg=tol_deg, tolerance_m=tol_m)
    reduced = path.with_curves(orientation_curve(kt, cand_q[chosen], end, curve),
                               HermiteCurve(kt, cand_p[chosen], end, tangents))
    return reduced if path.report is None else reduced.with_report(path.report.with_keyframes(found))
