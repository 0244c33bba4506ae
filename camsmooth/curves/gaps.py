"""Long gaps in time: where a curve stops being one curve and bridges between its ends.

A step between two keys much longer than its neighbours' is a **gap**: nothing was observed
inside it. A C1 curve through the keys on both sides carries each side's velocity across the
gap for as long as the gap lasts, and swings far past both ends (a 1 deg/frame turn held over
a 12 s gap at 200 Hz is several full turns). So at a gap the curve is split:

* each **run** of keys between gaps is a curve of its own, with natural ends at the gap
  (its end tangent is the one-sided one of its own keys);
* the **bridge** across the gap runs on the shortest arc between the two end keys (the
  geodesic for orientations, the chord for positions), monotonically: its parameter along
  the arc is the cubic Bernstein polynomial with control values ``(0, s1, s2, 1)``,
  ``0 <= s1 <= s2 <= 1``, so it never leaves the arc and never turns back. ``s1`` and ``s2``
  match the components of the end velocities along the arc (``s = v h / (3 L)`` for arc
  length ``L`` and gap ``h``), clipped to that range: the bridge leaves and arrives with the
  speed the runs had along the arc, as far as that keeps it between its ends.

Across a bridge the velocity is continuous in its component along the arc and drops the
rest: the path is C0 there, C1 everywhere else. ``gaps="bridge"`` in :func:`camsmooth.fit`
keeps one C1 curve across gaps instead.

A step is a gap when it is longer than ``GAP_FACTOR`` times the median step.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from camsmooth.geometry import quaternion as qt

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]

GAP_FACTOR = 4.0  # a step this many times the median step is a gap


def gap_segments(times: Array, factor: float = GAP_FACTOR, min_gap: float | None = None) -> IntArray:
    """Indices ``i`` of the steps ``times[i] -> times[i + 1]`` that are gaps: longer than
    ``factor`` times the median step, or than ``min_gap`` seconds when that is given."""
    t = np.asarray(times, dtype=np.float64)
    if len(t) < 3:
        return np.zeros(0, np.intp)
    h = np.diff(t)
    limit = factor * float(np.median(h)) if min_gap is None else float(min_gap)
    return np.flatnonzero(h > limit).astype(np.intp)


def runs_between(n: int, breaks: IntArray) -> list[tuple[int, int]]:
    """``[first, last]`` key index of each run of ``n`` keys split at the gap segments ``breaks``."""
    starts = np.r_[0, np.asarray(breaks, dtype=np.intp) + 1]
    ends = np.r_[np.asarray(breaks, dtype=np.intp), n - 1]
    return [(int(a), int(b)) for a, b in zip(starts, ends)]


def monotone_controls(v0: Array, v1: Array) -> tuple[Array, Array]:
    """Bernstein control values ``(s1, s2)`` of a bridge from end speeds along the arc, in units
    of the arc per unit of the local parameter divided by 3 (``v h / (3 L)``): clipped so that
    ``0 <= s1 <= s2 <= 1`` (a monotone parameter)."""
    s1 = np.clip(v0, 0.0, 1.0)
    s2 = 1.0 - np.clip(v1, 0.0, 1.0)
    mid = 0.5 * (s1 + s2)
    cross = s1 > s2
    return np.where(cross, mid, s1), np.where(cross, mid, s2)


def bridge_orientations(times: Array, keys: Array, a: Array, b: Array, breaks: IntArray,
                        natural_runs: bool = True) -> None:
    """Rewrite, in place, the control points of a spherical Bezier split at ``breaks``.

    ``a[n]``, ``b[n]``: the inner control points of segment ``n`` (as
    :func:`camsmooth.curves.sbezier.control_points`). With ``natural_runs`` the run ends at the
    gaps first get natural end conditions (``b_N = Slerp(q_N, a_{N-1}; 1/2)``, as the path's own
    ends), then each gap segment becomes a monotone geodesic bridge (module docstring).
    """
    breaks = np.asarray(breaks, dtype=np.intp)
    if len(breaks) == 0:
        return
    n = len(keys)
    is_gap = np.zeros(n - 1, bool)
    is_gap[breaks] = True
    before = breaks - 1  # the run segment arriving at the gap's first key, if any
    after = breaks + 1  # the run segment leaving the gap's last key, if any
    has_before = (before >= 0) & ~is_gap[np.clip(before, 0, n - 2)]
    has_after = (after <= n - 2) & ~is_gap[np.clip(after, 0, n - 2)]
    if natural_runs:
        _naturalise_run_ends(keys, a, b, is_gap, before[has_before], after[has_after])
    q0, q1 = keys[breaks], keys[breaks + 1]
    c = qt.log(qt.multiply(qt.conjugate(q0), q1))  # half the arc, body frame (the same at both ends)
    half = np.linalg.norm(c, axis=1)
    unit = c / np.maximum(half, 1e-300)[:, None]
    h = np.diff(times)
    v0 = np.full(len(breaks), 1.0 / 3.0)
    v1 = np.full(len(breaks), 1.0 / 3.0)
    ok = half > 1e-15
    i = np.flatnonzero(has_before & ok)
    if len(i):
        s = before[i]  # velocity at q0 from the segment before: 3 log(b* q0) / h_s
        out = qt.log(qt.multiply(qt.conjugate(b[s]), q0[i]))
        v0[i] = np.einsum("ij,ij->i", out, unit[i]) * h[breaks[i]] / (h[s] * half[i])
    i = np.flatnonzero(has_after & ok)
    if len(i):
        s = after[i]  # velocity at q1 from the segment after: 3 log(q1* a) / h_s
        out = qt.log(qt.multiply(qt.conjugate(q1[i]), a[s]))
        v1[i] = np.einsum("ij,ij->i", out, unit[i]) * h[breaks[i]] / (h[s] * half[i])
    s1, s2 = monotone_controls(v0, v1)
    a[breaks] = qt.slerp(q0, q1, s1)
    b[breaks] = qt.slerp(q0, q1, s2)


def _naturalise_run_ends(keys: Array, a: Array, b: Array, is_gap: NDArray[np.bool_],
                         arriving: IntArray, leaving: IntArray) -> None:
    """Natural end conditions where runs meet a gap: the segment ``arriving`` at a gap gets
    ``b = Slerp(q_end, a; 1/2)``, the one ``leaving`` it ``a = Slerp(q_start, b; 1/2)``, and a run
    of one segment (both ends at gaps or path ends) becomes a slerp, its controls at thirds."""
    n = len(keys)
    for seg in np.unique(np.r_[arriving, leaving]):
        lo_end = seg == 0 or is_gap[seg - 1]
        hi_end = seg == n - 2 or is_gap[seg + 1]
        if lo_end and hi_end:  # a run of two keys: a slerp
            a[seg] = qt.slerp(keys[seg], keys[seg + 1], 1.0 / 3.0)
            b[seg] = qt.slerp(keys[seg], keys[seg + 1], 2.0 / 3.0)
    arriving = np.array([s for s in arriving if not (s == 0 or is_gap[s - 1])], dtype=np.intp)
    leaving = np.array([s for s in leaving if not (s == n - 2 or is_gap[s + 1])], dtype=np.intp)
    if len(arriving):
        b[arriving] = qt.slerp(keys[arriving + 1], a[arriving], 0.5)
    if len(leaving):
        a[leaving] = qt.slerp(keys[leaving], b[leaving], 0.5)


def bridge_positions(times: Array, keys: Array, tangents_out: Array, tangents_in: Array,
                     breaks: IntArray) -> Array:
    """Monomial coefficients ``(len(breaks), 4, 3)`` of the position bridges at ``breaks``:
    ``p(u) = p0 + d B(u)`` on the chord ``d`` with the monotone Bernstein ``B`` of
    :func:`monotone_controls`; ``tangents_out`` / ``tangents_in``: the runs' velocities (m/s)
    leaving the gap's first key and arriving at its last."""
    p0, p1 = keys[breaks], keys[breaks + 1]
    d = p1 - p0
    length = np.linalg.norm(d, axis=1)
    unit = d / np.maximum(length, 1e-300)[:, None]
    h = (times[breaks + 1] - times[breaks])
    scale = np.where(length > 0, h / (3.0 * np.maximum(length, 1e-300)), 0.0)
    s1, s2 = monotone_controls(np.einsum("ij,ij->i", tangents_out, unit) * scale,
                               np.einsum("ij,ij->i", tangents_in, unit) * scale)
    s1, s2 = s1[:, None], s2[:, None]
    return np.stack([p0, 3.0 * s1 * d, (3.0 * s2 - 6.0 * s1) * d, (3.0 * s1 - 3.0 * s2 + 1.0) * d], axis=1)


__all__ = ["GAP_FACTOR", "bridge_orientations", "bridge_positions", "gap_segments", "monotone_controls",
           "runs_between"]
