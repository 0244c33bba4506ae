"""RPE pose pairs by motion, as evo picks them: metres travelled or the angle turned.

evo's ``core/filters.py`` (Grupp, github.com/MichaelGrupp/evo), reproduced step for step so
that the same poses give the same pairs:

* **metres** (``filter_pairs_by_path``): consecutive pairs start at pose 0 and add a pose
  whenever the path travelled since the last one (a running float sum of the step lengths,
  reset to 0 there) reaches ``delta``; with ``all_pairs``, each pose ``i`` pairs with the
  later pose whose travelled distance from it is nearest ``delta`` (the first on a tie),
  kept when within ``tol`` of it.
* **angle** (``filter_pairs_by_angle``): consecutive pairs add a pose whenever the angle
  turned since the last one (the sum of the consecutive relative rotation angles) reaches
  ``delta``; with ``all_pairs``, every later pose ``j`` whose rotation relative to pose ``i``
  is within ``tol`` of ``delta`` (the direct angle, not the one turned along the path). That
  search is quadratic in the poses, as evo's is.

evo takes the poses of the estimate after alignment (``metrics.RPE`` without
``pairs_from_reference``), so a Sim(3) scale changes the metre pairs; :func:`evaluate
<camsmooth.evaluation.report.evaluate>` passes those. Positions in metres, quaternions
``(w, x, y, z)``, angles in radians (``degrees=True``: ``delta`` and ``tol`` in degrees).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.geometry import quaternion as qt

__all__ = ["pairs_by_path", "pairs_by_angle", "delta_words"]

Pairs = tuple[NDArray[np.intp], NDArray[np.intp]]


def _consecutive(ids: list[int]) -> Pairs:
    a = np.array(ids, dtype=np.intp)
    return a[:-1], a[1:]


def pairs_by_path(positions: NDArray[np.float64], delta: float, tol: float = 0.0,
                  all_pairs: bool = False) -> Pairs:
    """Index pairs ``(i, j)`` about ``delta`` metres of travel apart (see the module docstring;
    ``tol`` in metres, all pairs only)."""
    p = np.asarray(positions, dtype=np.float64)
    if not delta > 0:
        raise CamsmoothError(f"RPE delta in metres must be positive, got {delta}")
    if not all_pairs:
        # evo's running sum, in its order: a cumulative sum would round differently and move
        # a pair where the travelled path meets delta within a few ulps.
        ids, run = [0], 0.0
        for k, step in enumerate(np.linalg.norm(p[1:] - p[:-1], axis=1).tolist(), start=1):
            run += step
            if run >= delta:
                ids.append(k)
                run = 0.0
        return _consecutive(ids)
    # evo's accumulated_distances, the same numpy operations
    d = np.concatenate((np.array([0]), np.cumsum(np.linalg.norm(p[:-1] - p[1:], axis=1))))
    n = len(d)
    i = np.arange(n - 1)

    def g(j: NDArray[np.intp]) -> NDArray[np.float64]:  # evo's distances_from_here - delta
        return (d[np.minimum(j, n - 1)] - d[i]) - delta

    # g rises with j (rounding is monotone), so evo's argmin of |g| is either the first j with
    # g >= 0 or the first j holding the last negative value (argmin takes the first of equals).
    up = _first(i + 1, np.full(n - 1, n), lambda j: g(j) >= 0)
    below = up - 1
    has_down = below > i
    g_below = g(np.maximum(below, 0))
    down = _first(i + 1, np.maximum(below, i + 1), lambda j: g(j) >= g_below)
    e_up = np.where(up < n, np.abs(g(up)), np.inf)
    e_down = np.where(has_down, np.abs(g(down)), np.inf)
    j = np.where(e_down <= e_up, down, up)
    keep = np.minimum(e_down, e_up) <= tol
    return i[keep].astype(np.intp), j[keep].astype(np.intp)


def _first(lo: NDArray[np.intp], hi: NDArray[np.intp], pred) -> NDArray[np.intp]:  # noqa: ANN001
    """Per row, the first index in ``[lo, hi)`` where the monotone ``pred`` holds (``hi`` where
    it never does): bisection, every row at once."""
    lo, hi = lo.copy(), hi.copy()
    while np.any(lo < hi):
        go = lo < hi
        mid = (lo + hi) // 2
        yes = go & pred(mid)
        hi = np.where(yes, mid, hi)
        lo = np.where(go & ~yes, mid + 1, lo)
    return lo


def pairs_by_angle(quaternions: NDArray[np.float64], delta: float, tol: float = 0.0,
                   degrees: bool = False, all_pairs: bool = False) -> Pairs:
    """Index pairs ``(i, j)`` about ``delta`` of rotation apart (see the module docstring)."""
    q = np.asarray(quaternions, dtype=np.float64)
    top = 180.0 if degrees else np.pi
    if not 0 < delta <= top:
        unit = "degrees" if degrees else "radians"
        raise CamsmoothError(f"RPE delta in {unit} must be in (0, {top:g}], got {delta}")
    if degrees:
        delta, tol = float(np.deg2rad(delta)), float(np.deg2rad(tol))
    if not all_pairs:
        ids, run = [0], 0.0
        for k, step in enumerate(qt.angle(q[:-1], q[1:]).tolist(), start=1):
            run += step
            if run >= delta:
                ids.append(k)
                run = 0.0
        return _consecutive(ids)
    lower, upper = delta - tol, delta + tol
    out_i, out_j = [], []
    for k in range(len(q) - 1):  # quadratic, as evo's search
        a = qt.angle(np.broadcast_to(q[k], (len(q) - k - 1, 4)), q[k + 1:])
        j = np.flatnonzero((lower <= a) & (a <= upper)) + k + 1
        out_i.append(np.full(len(j), k, dtype=np.intp))
        out_j.append(j.astype(np.intp))
    if not out_i:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    return np.concatenate(out_i), np.concatenate(out_j)


DELTA_WORDS = {"frames": "frames", "seconds": "s", "meters": "m travelled",
               "degrees": "deg turned", "radians": "rad turned"}


def delta_words(delta: float, unit: str) -> str:
    """An RPE delta in words, for messages and tables: ``100 m travelled``, ``1 frame``."""
    if unit == "frames":
        return f"{delta:g} frame{'' if delta == 1 else 's'}"
    return f"{delta:g} {DELTA_WORDS.get(unit, unit)}"
