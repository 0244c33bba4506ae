"""Association by timestamp: which pose of the estimate goes with which of the reference.

As evo's ``core/sync.py`` (Grupp, github.com/MichaelGrupp/evo), so the pairs are the ones evo
scores:

* ``nearest`` pairs each pose of the trajectory with fewer poses with the nearest pose of the
  other within ``max_diff`` seconds (evo's ``matching_time_indices``, including its
  tie-breaking); rows a reader dropped because they repeat a stamp count as evo counts them.
* ``interpolate`` evaluates the reference at the estimate's times by slerp (rotations) and
  linear interpolation (positions) between its bracketing poses (evo's
  ``SyncMethod.interpolation``).
* ``path`` evaluates the reference as a camsmooth spherical Bezier path
  (:func:`camsmooth.fit`).

With ``interpolate`` or ``path``, estimate poses outside the reference's time span or inside a
gap of the reference longer than ``max_gap`` seconds are left unmatched.

Times in seconds on the reference's clock (the estimate's is moved onto it through both exact
time origins); quaternions ``(w, x, y, z)``, positions in metres. Vectorised over poses.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.lift import lift
from camsmooth.summaries import summary_repr, summary_str
from camsmooth.timebase import TimeOrigin, format_seconds
from camsmooth.trajectory import RepeatedRows, Trajectory
from camsmooth.wording import count

__all__ = ["Matched", "associate", "AssociationMethod", "Duplicates"]

Array = NDArray[np.float64]
AssociationMethod = Literal["nearest", "interpolate", "path"]
Duplicates = Literal["all", "first"]


@dataclass(frozen=True, eq=False)
class Matched:
    """Pose pairs after association: row ``k`` of the estimate goes with row ``k`` of the
    reference. ``times`` are the estimate's times; ``est_index`` index the estimate and
    ``ref_index`` the reference (``None`` when the reference was interpolated)."""

    method: str
    times: Array
    est_quaternions: Array
    est_positions: Array
    ref_quaternions: Array
    ref_positions: Array
    est_index: NDArray[np.intp]
    ref_index: NDArray[np.intp] | None
    unmatched_estimate: int
    unmatched_reference: int | None
    params: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.times)

    def summary(self) -> str:
        """The pairs in one line: how many, by which association, and what was left."""
        unused = (f", {self.unmatched_reference} reference poses unused"
                  if self.unmatched_reference is not None else "")
        return (f"{len(self)} poses matched ({self.method}); {self.unmatched_estimate} estimate "
                f"poses unmatched{unused}")

    __repr__ = summary_repr
    __str__ = summary_str

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"method": self.method, "matched": len(self),
                             "unmatched_estimate": self.unmatched_estimate}
        if self.unmatched_reference is not None:
            d["unmatched_reference"] = self.unmatched_reference
        d.update(self.params)
        return d


def _nearest_indices(
    s1: Array, s2: Array, max_diff: float, absolute: tuple[Array, Array] | None = None
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """evo's ``matching_time_indices`` for sorted ``s2``, vectorised: for each ``s1`` the
    nearest ``s2`` within ``max_diff`` (ties to the earlier one).

    ``absolute``: the same stamps as absolute float64 seconds, as evo holds them. A stamp
    exactly halfway between two others in decimal (as written: TUM RGB-D's fr2/desk has one,
    1.650 ms either side) is a tie only on paper: evo's ``|s2 - s1|`` at Unix times rounds one
    side down, and that side is taken here too. Every other choice is made on the small
    times, exactly, so it does not depend on the clock's origin.
    """
    inside = (s1 >= s2[0] - max_diff) & (s1 <= s2[-1] + max_diff)
    idx = np.minimum(np.searchsorted(s2, s1, side="right"), len(s2) - 1)
    diff_ub = s2[idx] - s1
    diff_lb = np.where(idx > 0, s1 - s2[np.maximum(idx - 1, 0)], np.inf)
    up = (diff_ub <= max_diff) & (diff_ub < diff_lb)
    down_ok = diff_lb <= diff_ub
    if absolute is not None:
        ties = _evo_ties(idx, diff_ub, diff_lb, max_diff, *absolute)
        up[ties.index] = ties.up
        down_ok[ties.index] = ~ties.up
    down = ~up & (diff_lb <= max_diff) & down_ok
    ok = inside & (up | down)
    best = np.where(up, idx, idx - 1)
    return np.flatnonzero(ok), best[ok]


@dataclass(frozen=True)
class _Ties:
    """Stamps ``index`` of ``s1`` exactly halfway (as written) between two of ``s2``, and
    whether evo takes the later one (``up``)."""

    index: NDArray[np.intp]
    up: NDArray[np.bool_]


def _evo_ties(idx: NDArray[np.intp], diff_ub: Array, diff_lb: Array, max_diff: float,
              abs1: Array, abs2: Array) -> _Ties:
    """The decimal ties and evo's choice there, by its absolute float64 arithmetic (see
    :func:`_nearest_indices`). Only stamps within rounding of a tie are looked at closely."""
    from fractions import Fraction

    scale = max(float(np.abs(abs1).max()), float(np.abs(abs2).max()), 1.0)
    near = np.flatnonzero((idx > 0) & (np.abs(diff_ub - diff_lb) <= 16 * np.spacing(scale))
                          & (np.minimum(diff_ub, diff_lb) <= max_diff))
    index, up = [], []
    for k in near:
        below, here, above = (Fraction(repr(float(v))) for v in (abs2[idx[k] - 1], abs1[k], abs2[idx[k]]))
        if above - here == here - below:  # a tie as written
            index.append(k)
            # evo: argmin of |s2 - s1| over float64 Unix stamps, the first on an exact tie
            up.append(bool(abs(abs2[idx[k]] - abs1[k]) < abs(abs2[idx[k] - 1] - abs1[k])))
    return _Ties(np.array(index, dtype=np.intp), np.array(up, dtype=bool))


def distinct_count(x: NDArray[np.intp]) -> int:
    """How many distinct values ``x`` holds: by one pass where it is sorted (the pairs of a
    nearest association are), since ``np.unique``'s hashing grows faster than linearly at
    millions of values; ``np.unique`` otherwise."""
    if len(x) == 0:
        return 0
    steps = np.diff(x)
    if np.all(steps >= 0):
        return 1 + int(np.count_nonzero(steps))
    return len(np.unique(x))


def _check_overlap(est_t: Array, ref_t: Array, slack: float, origin: TimeOrigin) -> None:
    if est_t[0] > ref_t[-1] + slack or est_t[-1] < ref_t[0] - slack:
        def span(t: Array) -> str:
            a, b = (origin.absolute_seconds(t[[0, -1]]) if not origin.is_zero else t[[0, -1]])
            return f"[{format_seconds(a)}, {format_seconds(b)}] s"

        raise CamsmoothError(
            f"no time overlap: the estimate spans {span(est_t)} and the reference {span(ref_t)} "
            "(use `offset` for a clock offset)"
        )


def associate(
    estimate: Trajectory,
    reference: Trajectory,
    *,
    method: AssociationMethod = "nearest",
    max_diff: float = 0.01,
    offset: float = 0.0,
    max_gap: float | None = None,
    duplicates: Duplicates = "all",
) -> Matched:
    """Pair the poses of ``estimate`` with ``reference`` by time (see the module docstring).

    ``duplicates`` (nearest only): rows a reader dropped because they repeat a stamp exactly
    (``traj.repeated_rows``, see :mod:`camsmooth.io.stamps`). ``"all"`` counts every
    row of the files as evo does: a repeated row of the trajectory searched from is one more
    pair, beside its twin's; in the trajectory searched, a stamp at or after a repeated one
    takes its last row. ``"first"`` uses the first row of each stamp only.

    ``offset`` (seconds) is added to the estimate's times before matching (evo's
    ``--t_offset``). ``max_gap`` (seconds, interpolate/path only): reference intervals longer
    than this are gaps, not bridged; by default 5 times the median reference interval.
    Raises when the time ranges do not overlap or fewer than 3 pairs are found.

    Parameters
    ----------
    estimate, reference : Trajectory
        The poses to pair; each on its own clock (``time_origin``), compared exactly.
    method : {"nearest", "interpolate", "path"}, default "nearest"
        How a reference pose is found for each estimate pose (see the module docstring).
    max_diff : float, default 0.01
        Seconds; the largest time difference of a ``nearest`` pair (evo's ``--t_max_diff``).
    offset : float, default 0.0
        Seconds added to the estimate's times.
    max_gap : float, optional
        Seconds; reference intervals longer than this are not bridged (``interpolate`` and
        ``path``).
    duplicates : {"all", "first"}, default "all"
        How rows dropped for a repeated stamp count (``nearest``).

    Returns
    -------
    Matched
        The pairs, row ``k`` of the estimate's with row ``k`` of the reference's, at the
        estimate's times (seconds), with the indices of both and the unmatched counts.

    Raises
    ------
    CamsmoothError
        An empty trajectory; a negative ``max_diff``; an unknown ``method`` or
        ``duplicates``; time ranges that do not overlap; fewer than 3 pairs.

    Examples
    --------
    A reference at 10 Hz and an estimate stamped 2 ms late: every pose finds its twin.

    >>> import numpy as np
    >>> from camsmooth import Trajectory
    >>> from camsmooth.evaluation import associate
    >>> t = np.arange(10) * 0.1
    >>> ref = Trajectory(t, np.tile([1.0, 0, 0, 0], (10, 1)),
    ...                  np.stack([np.cos(t), np.sin(t), 0 * t], axis=1))
    >>> est = Trajectory(t + 0.002, ref.quaternions, ref.positions)
    >>> matched = associate(est, ref)
    >>> len(matched), matched.ref_index.tolist() == list(range(10))
    (10, True)

    Stamps halfway between the reference's are 50 ms from any reference pose; interpolating
    the reference gives the pose halfway (slerp, and the chord for positions):

    >>> halfway = Trajectory(t[:-1] + 0.05, ref.quaternions[:-1], ref.positions[:-1])
    >>> matched = associate(halfway, ref, method="interpolate")
    >>> bool(np.allclose(matched.ref_positions, 0.5 * (ref.positions[:-1] + ref.positions[1:])))
    True
    >>> associate(halfway, ref)
    Traceback (most recent call last):
    ...
    camsmooth.errors.CamsmoothError: only 0 poses associated by nearest (need at least 3); ...
    """
    if len(estimate) == 0 or len(reference) == 0:
        raise CamsmoothError("cannot evaluate an empty trajectory")
    if not (np.isfinite(max_diff) and max_diff >= 0):
        raise CamsmoothError(f"max_diff must be >= 0 seconds, got {max_diff}")
    # Both on the reference's clock: the origins' difference is taken exactly (Unix seconds
    # or nanoseconds), so only small numbers are added to the estimate's times.
    est_t = estimate.times + (estimate.time_origin.minus(reference.time_origin) + offset)
    ref_t = reference.times
    if method == "nearest":
        if duplicates not in ("all", "first"):
            raise CamsmoothError(f"duplicates must be 'all' or 'first', got {duplicates!r}")
        _check_overlap(est_t, ref_t, max_diff, reference.time_origin)
        est_rep = _repeats(estimate) if duplicates == "all" else None
        ref_rep = _repeats(reference) if duplicates == "all" else None
        # As evo: start from the trajectory with fewer poses, every row counted (the
        # estimate on a tie).
        est_short = (len(estimate) + len(est_rep or ())) <= (len(reference) + len(ref_rep or ()))
        # evo's stamps: absolute float64 seconds (its offset moves the estimate)
        est_abs = estimate.time_origin.absolute_seconds(estimate.times) + offset
        ref_abs = reference.time_origin.absolute_seconds(reference.times)
        if est_short:
            ie, ir = _nearest_indices(est_t, ref_t, max_diff, (est_abs, ref_abs))
        else:
            ir, ie = _nearest_indices(ref_t, est_t, max_diff, (ref_abs, est_abs))
        pairs = _Pairs(estimate.quaternions[ie], estimate.positions[ie],
                       reference.quaternions[ir], reference.positions[ir], ie, ir)
        extra = 0
        if est_rep is not None or ref_rep is not None:
            pairs, extra = pairs.with_repeats(est_short, est_rep, ref_rep, est_t, ref_t)
        m = Matched(
            "nearest", estimate.times[pairs.ie], pairs.eq, pairs.ep, pairs.rq, pairs.rp,
            pairs.ie, pairs.ir,
            unmatched_estimate=len(estimate) - distinct_count(ie),
            unmatched_reference=len(reference) - distinct_count(ir),
            params={"max_diff_s": float(max_diff), "offset_s": float(offset),
                    **({"repeated_stamp_pairs": extra} if extra else {})},
        )
    elif method in ("interpolate", "path"):
        _check_overlap(est_t, ref_t, 0.0, reference.time_origin)
        if len(reference) < 2:
            raise CamsmoothError("interpolating the reference needs at least 2 reference poses")
        dt = np.diff(ref_t)
        gap = float(5.0 * np.median(dt)) if max_gap is None else float(max_gap)
        j = np.clip(np.searchsorted(ref_t, est_t, side="right") - 1, 0, len(ref_t) - 2)
        inside = (est_t >= ref_t[0]) & (est_t <= ref_t[-1])
        exact = np.isin(est_t, ref_t)
        ok = inside & ((dt[j] <= gap) | exact)
        ie = np.flatnonzero(ok)
        te = est_t[ie]
        if method == "interpolate":
            qr, _ = lift(reference.quaternions)
            jj = j[ie]
            u = (te - ref_t[jj]) / dt[jj]
            rq = qt.slerp(qr[jj], qr[jj + 1], u)
            rq = rq / np.linalg.norm(rq, axis=1, keepdims=True)
            rp = reference.positions[jj] + u[:, None] * (
                reference.positions[jj + 1] - reference.positions[jj])
        else:
            from camsmooth.fitting.interpolate import fit  # the curve engine; imported only when asked for

            path = fit(reference)
            sampled = path.sample(te, clamp=True)
            rq, rp = sampled.quaternions, sampled.positions
        m = Matched(
            method, estimate.times[ie], estimate.quaternions[ie], estimate.positions[ie],
            rq, rp, ie, None,
            unmatched_estimate=len(estimate) - len(ie), unmatched_reference=None,
            params={"max_gap_s": gap, "offset_s": float(offset)},
        )
    else:
        raise CamsmoothError(f"unknown association {method!r} (nearest, interpolate, path)")
    if len(m) < 3:
        raise CamsmoothError(
            f"only {count(len(m), 'pose')} associated by {method} (need at least 3); check the time "
            f"ranges, `max_diff` ({max_diff} s) or `offset`"
        )
    return m


def _repeats(traj: Trajectory) -> RepeatedRows | None:
    rep = traj.repeated_rows
    return rep if rep is not None and rep.fits(traj.times) else None


@dataclass(frozen=True, eq=False)
class _Pairs:
    """Matched poses by row (estimate ``eq, ep``, reference ``rq, rp``) and their indices."""

    eq: Array
    ep: Array
    rq: Array
    rp: Array
    ie: NDArray[np.intp]
    ir: NDArray[np.intp]

    def with_repeats(self, est_short: bool, est_rep: RepeatedRows | None, ref_rep: RepeatedRows | None,
                     est_t: Array, ref_t: Array) -> tuple[_Pairs, int]:
        """The pairs evo forms when every row of the files counts (see :func:`associate`)."""
        eq, ep, rq, rp = self.eq.copy(), self.ep.copy(), self.rq.copy(), self.rp.copy()
        # The trajectory searched: evo's binary search lands on the last row of a repeated
        # stamp for every query at or after it (and on the first before it).
        long_rep, long_idx, long_t, query_t = ((ref_rep, self.ir, ref_t, est_t[self.ie]) if est_short
                                               else (est_rep, self.ie, est_t, ref_t[self.ir]))
        if long_rep is not None:
            last = {int(k): j for j, k in enumerate(long_rep.twins)}  # file order: the last wins
            lq, lp = (rq, rp) if est_short else (eq, ep)
            for k, j in last.items():
                hit = (long_idx == k) & (query_t >= long_t[k])
                lq[hit], lp[hit] = long_rep.quaternions[j], long_rep.positions[j]
        # The trajectory searched from: each repeated row is one more query, paired as its twin.
        short_rep, short_idx = (est_rep, self.ie) if est_short else (ref_rep, self.ir)
        if short_rep is None:
            return _Pairs(eq, ep, rq, rp, self.ie, self.ir), 0
        where = {int(k): i for i, k in enumerate(short_idx)}
        rows = [(where[int(k)], j) for j, k in enumerate(short_rep.twins) if int(k) in where]
        if not rows:
            return _Pairs(eq, ep, rq, rp, self.ie, self.ir), 0
        at = np.array([r[0] for r in rows])
        src = np.array([r[1] for r in rows])
        order = np.argsort(np.r_[np.arange(len(eq)), at + 0.5], kind="stable")  # after the twin
        sq, sp = short_rep.quaternions[src], short_rep.positions[src]
        if est_short:
            eq, ep = np.vstack([eq, sq]), np.vstack([ep, sp])
            rq, rp = np.vstack([rq, rq[at]]), np.vstack([rp, rp[at]])
        else:
            rq, rp = np.vstack([rq, sq]), np.vstack([rp, sp])
            eq, ep = np.vstack([eq, eq[at]]), np.vstack([ep, ep[at]])
        ie, ir = np.r_[self.ie, self.ie[at]], np.r_[self.ir, self.ir[at]]
        return _Pairs(eq[order], ep[order], rq[order], rp[order], ie[order], ir[order]), len(rows)
