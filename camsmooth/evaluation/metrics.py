"""Errors of an estimated trajectory against a reference, and smoothness of a motion.

Definitions follow evo (Grupp, github.com/MichaelGrupp/evo) so the numbers can be compared:

* **association** by timestamp: ``nearest`` pairs each pose of the trajectory with fewer
  poses with the nearest pose of the other within ``max_diff`` seconds (evo's
  ``matching_time_indices``, including its tie-breaking); ``interpolate`` evaluates the
  reference at the estimate's times by slerp (rotations) and linear interpolation
  (positions) between its bracketing poses (evo's ``SyncMethod.interpolation``), and
  ``path`` evaluates it as a camsmooth spherical Bezier path (:func:`camsmooth.fit`). With
  either of the latter, estimate poses outside the reference's time span or inside a gap of
  the reference longer than ``max_gap`` seconds are left unmatched.
* **alignment** (Umeyama 1991, on positions): ``none``, ``se3`` (rotation and translation)
  or ``sim3`` (with scale); the estimate is mapped as ``p' = s R p + t``, ``R' = R R_est``.
  ``scale`` corrects the scale only, as evo's ``correct_scale`` without ``align``: ``s`` is
  the Sim(3) Umeyama scale, applied as ``p' = s p`` (no rotation, no translation).
* **APE**: translation ``|p_est - p_ref|`` (metres), rotation the angle of
  ``R_est^T R_ref`` (degrees in reports), and evo's ``full_transformation``: the Frobenius
  norm ``|E - I|`` of the SE(3) error ``E = P_est^-1 P_ref``, which is
  ``sqrt(|t_E|^2 + 8 sin^2(theta / 2))`` with ``theta`` the rotation error (no unit: metres
  and the rotation part mixed, as evo).
* **RPE** over ``delta`` frames (evo: consecutive pairs ``(0, d), (d, 2d), ...`` or all pairs
  ``(i, i + d)``) or seconds (pairs whose time step is within ``rel_tol`` of ``delta``):
  ``E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j)`` with ``Q`` the reference and ``P`` the estimate;
  translation ``|t_E|``, rotation the angle of ``R_E``, full ``|E - I|`` as for the APE.
* **smoothness** of sampled poses, by divided differences in time: angular velocity (world
  frame) from consecutive relative rotations, then acceleration and jerk; the same for
  positions. For a fitted path, :func:`path_smoothness` uses its analytic derivatives.

Everything is vectorised over poses. Radians and seconds in the arrays; reports (the ``to_dict``
output) state their units in every key: degrees, metres, seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt
from camsmooth.geometry.lift import lift
from camsmooth.timebase import TimeOrigin, format_seconds
from camsmooth.trajectory import REPEATED_ROWS_KEY, RepeatedRows, Trajectory

__all__ = [
    "Matched",
    "Alignment",
    "Stats",
    "Report",
    "associate",
    "umeyama",
    "align",
    "ape",
    "rpe",
    "rpe_pairs",
    "stats",
    "rotation_angle",
    "full_error",
    "POSE_RELATIONS",
    "motion_profile",
    "MotionProfile",
    "smoothness",
    "path_smoothness",
    "key_hit_error",
    "key_hit_error_samples",
    "evaluate",
]

Array = NDArray[np.float64]
AssociationMethod = Literal["nearest", "interpolate", "path"]
AlignKind = Literal["none", "se3", "sim3", "scale"]
PoseRelation = Literal["trans_part", "angle_deg", "angle_rad", "full"]
#: evo's names of the pose relations camsmooth reports (``trans_part`` metres, ``angle_deg``
#: degrees, ``angle_rad`` radians, ``full`` the unit-less ``|E - I|``)
POSE_RELATIONS: tuple[str, ...] = ("trans_part", "angle_deg", "angle_rad", "full")
Duplicates = Literal["all", "first"]


# -- association ---------------------------------------------------------------------------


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

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"method": self.method, "matched": len(self),
                             "unmatched_estimate": self.unmatched_estimate}
        if self.unmatched_reference is not None:
            d["unmatched_reference"] = self.unmatched_reference
        d.update(self.params)
        return d


def _nearest_indices(
    s1: Array, s2: Array, max_diff: float
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """evo's ``matching_time_indices`` for sorted ``s2``, vectorised: for each ``s1`` the
    nearest ``s2`` within ``max_diff`` (ties to the earlier one)."""
    inside = (s1 >= s2[0] - max_diff) & (s1 <= s2[-1] + max_diff)
    idx = np.minimum(np.searchsorted(s2, s1, side="right"), len(s2) - 1)
    diff_ub = s2[idx] - s1
    diff_lb = np.where(idx > 0, s1 - s2[np.maximum(idx - 1, 0)], np.inf)
    up = (diff_ub <= max_diff) & (diff_ub < diff_lb)
    down = ~up & (diff_lb <= max_diff) & (diff_lb <= diff_ub)
    ok = inside & (up | down)
    best = np.where(up, idx, idx - 1)
    return np.flatnonzero(ok), best[ok]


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
    (``metadata["repeated_rows"]``, see :mod:`camsmooth.io.stamps`). ``"all"`` counts every
    row of the files as evo does: a repeated row of the trajectory searched from is one more
    pair, beside its twin's; in the trajectory searched, a stamp at or after a repeated one
    takes its last row. ``"first"`` uses the first row of each stamp only.

    ``offset`` (seconds) is added to the estimate's times before matching (evo's
    ``--t_offset``). ``max_gap`` (seconds, interpolate/path only): reference intervals longer
    than this are gaps, not bridged; by default 5 times the median reference interval.
    Raises when the time ranges do not overlap or fewer than 3 pairs are found.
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
        if est_short:
            ie, ir = _nearest_indices(est_t, ref_t, max_diff)
        else:
            ir, ie = _nearest_indices(ref_t, est_t, max_diff)
        pairs = _Pairs(estimate.quaternions[ie], estimate.positions[ie],
                       reference.quaternions[ir], reference.positions[ir], ie, ir)
        extra = 0
        if est_rep is not None or ref_rep is not None:
            pairs, extra = pairs.with_repeats(est_short, est_rep, ref_rep, est_t, ref_t)
        m = Matched(
            "nearest", estimate.times[pairs.ie], pairs.eq, pairs.ep, pairs.rq, pairs.rp,
            pairs.ie, pairs.ir,
            unmatched_estimate=len(estimate) - len(np.unique(ie)),
            unmatched_reference=len(reference) - len(np.unique(ir)),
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
            f"only {len(m)} poses associated by {method} (need at least 3); check the time "
            f"ranges, `max_diff` ({max_diff} s) or `offset`"
        )
    return m


def _repeats(traj: Trajectory) -> RepeatedRows | None:
    rep = traj.metadata.get(REPEATED_ROWS_KEY)
    return rep if isinstance(rep, RepeatedRows) and rep.fits(traj.times) else None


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


# -- alignment -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Alignment:
    """``p' = scale * rotation @ p + translation``; orientations ``R' = rotation @ R``.

    ``kind`` ``scale`` (scale correction only) has the identity rotation, zero translation
    and the Sim(3) Umeyama scale."""

    kind: str
    rotation: Array
    translation: Array
    scale: float

    @classmethod
    def identity(cls) -> Alignment:
        return cls("none", np.eye(3), np.zeros(3), 1.0)

    def apply(self, quaternions: ArrayLike, positions: ArrayLike) -> tuple[Array, Array]:
        qa = rt.quat_from_matrix(self.rotation)
        q = qt.multiply(qa, np.asarray(quaternions, float))
        p = self.scale * np.asarray(positions, float) @ self.rotation.T + self.translation
        return q, p

    def apply_to(self, traj: Trajectory) -> Trajectory:
        q, p = self.apply(traj.quaternions, traj.positions)
        return traj.replace(quaternions=q, positions=p)

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "rotation": self.rotation.tolist(),
            "rotation_angle_deg": float(np.degrees(rotation_angle(rt.quat_from_matrix(self.rotation),
                                                                  qt.IDENTITY))),
            "translation_m": self.translation.tolist(),
            "scale": float(self.scale),
        }


def umeyama(x: ArrayLike, y: ArrayLike, *, with_scale: bool = False) -> tuple[Array, Array, float]:
    """Least-squares ``(R, t, s)`` minimising ``sum |y_i - (s R x_i + t)|^2`` (Umeyama 1991).

    ``x``, ``y``: ``(N, 3)`` corresponding points. ``s = 1`` unless ``with_scale``. Raises
    when the points are degenerate (all on one line or one point), as evo does.
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if x.shape != y.shape or x.ndim != 2:
        raise CamsmoothError(f"umeyama: point sets of shapes {x.shape} and {y.shape}")
    n, m = x.shape
    mx, my = x.mean(axis=0), y.mean(axis=0)
    xc, yc = x - mx, y - my
    sigma_x = float(np.einsum("ij,ij->", xc, xc)) / n
    cov = yc.T @ xc / n
    u, d, vt = np.linalg.svd(cov)
    if np.count_nonzero(d > np.finfo(d.dtype).eps) < m - 1:
        raise CamsmoothError(
            "cannot align: the matched positions are degenerate (one point or on a line); "
            "use `alignment` none"
        )
    s = np.ones(m)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[-1] = -1.0
    r = (u * s) @ vt
    c = float((d * s).sum() / sigma_x) if with_scale else 1.0
    t = my - c * r @ mx
    return r, t, c


def align(matched: Matched, kind: AlignKind = "none") -> Alignment:
    """The transform that maps the matched estimate onto the reference (``kind``)."""
    if kind == "none":
        return Alignment.identity()
    if kind not in ("se3", "sim3", "scale"):
        raise CamsmoothError(f"unknown alignment {kind!r} (none, se3, sim3, scale)")
    r, t, s = umeyama(matched.est_positions, matched.ref_positions, with_scale=kind != "se3")
    if not s > 0:
        raise CamsmoothError("cannot align: the Sim(3) scale came out as zero")
    if kind == "scale":  # as evo's correct_scale without align: p' = s p, nothing else
        return Alignment(kind, np.eye(3), np.zeros(3), s)
    return Alignment(kind, r, t, s)


# -- errors --------------------------------------------------------------------------------


def rotation_angle(p: ArrayLike, q: ArrayLike) -> Array:
    """The angle (radians, in ``[0, pi]``) of the rotation taking ``p`` to ``q``, sign-blind.

    :func:`camsmooth.geometry.quaternion.angle` on float64 NumPy arrays (any input is read
    as one), accurate for tiny angles.
    """
    return qt.angle(np.asarray(p, float), np.asarray(q, float))


def full_error(translation: ArrayLike, rotation: ArrayLike) -> Array:
    """evo's ``full_transformation`` error ``|E - I|`` (Frobenius norm of the 4x4 SE(3) error
    matrix) from its translation norm ``|t_E|`` (metres) and rotation angle (radians):
    ``|R - I|^2 = 2 (3 - trace R) = 8 sin^2(theta / 2)``, so
    ``|E - I| = sqrt(|t_E|^2 + 8 sin^2(theta / 2))``. Unit-less, as evo reports it."""
    t = np.asarray(translation, float)
    h = np.sin(0.5 * np.asarray(rotation, float))
    return np.sqrt(t * t + 8.0 * h * h)


@dataclass(frozen=True)
class Stats:
    """Summary of an error array (in its own unit)."""

    rmse: float
    mean: float
    median: float
    std: float
    min: float
    max: float
    count: int

    def to_dict(self) -> dict[str, float | int]:
        return dict(self.__dict__)


def stats(errors: ArrayLike) -> Stats:
    """RMSE, mean, median, standard deviation, min, max and count of ``errors``."""
    e = np.asarray(errors, float)
    if e.size == 0:
        raise CamsmoothError("no errors to summarise (empty)")
    return Stats(float(np.sqrt(np.mean(e * e))), float(np.mean(e)), float(np.median(e)),
                 float(np.std(e)), float(np.min(e)), float(np.max(e)), int(e.size))


def ape(est_q: Array, est_p: Array, ref_q: Array, ref_p: Array) -> tuple[Array, Array]:
    """Absolute pose errors per pose: ``(translation m, rotation rad)``."""
    return np.linalg.norm(est_p - ref_p, axis=1), rotation_angle(est_q, ref_q)


def _chain(nxt: NDArray[np.intp], start: int = 0) -> NDArray[np.intp]:
    """``start, nxt[start], nxt[nxt[start]], ...`` until the sentinel ``len(nxt)``, by
    pointer doubling (``O(n log n)`` vectorised, no per-step Python loop)."""
    n = len(nxt)
    jump = np.append(nxt, n)  # the sentinel maps to itself
    k = np.arange(n + 1)
    x = np.full(n + 1, start)
    bit = 0
    while (1 << bit) <= n:
        sel = ((k >> bit) & 1).astype(bool)
        x[sel] = jump[x[sel]]
        jump = jump[jump]
        bit += 1
    return x[x < n]


def rpe_pairs(
    times: Array, delta: float, unit: Literal["frames", "seconds"] = "frames", *,
    all_pairs: bool = False, rel_tol: float = 0.1,
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Index pairs ``(i, j)`` for the RPE (see the module docstring)."""
    n = len(times)
    if unit == "frames":
        if delta < 1 or int(delta) != delta:
            raise CamsmoothError(f"RPE delta in frames must be a positive integer, got {delta}")
        d = int(delta)
        if all_pairs:
            i = np.arange(max(n - d, 0))
            return i, i + d
        ids = np.arange(0, n, d)
        return ids[:-1], ids[1:]
    if unit != "seconds":
        raise CamsmoothError(f"RPE delta unit must be frames or seconds, got {unit!r}")
    if not delta > 0:
        raise CamsmoothError(f"RPE delta in seconds must be positive, got {delta}")
    target = times + delta
    hi = np.clip(np.searchsorted(times, target), 1, n - 1)
    lo = hi - 1
    j = np.where(np.abs(times[lo] - target) <= np.abs(times[hi] - target), lo, hi)
    j = np.maximum(j, np.arange(n) + 1)  # always move forward
    beyond = target > times[-1] + rel_tol * delta
    good = (np.abs(times[np.minimum(j, n - 1)] - target) <= rel_tol * delta) & (j < n) & ~beyond
    if all_pairs:
        i = np.flatnonzero(good)
        return i, j[i]
    nxt = np.where(beyond | (j >= n), n, j)
    chain = _chain(nxt.astype(np.intp))
    chain = chain[good[chain]]
    return chain, j[chain]


def rpe(matched_q: tuple[Array, Array], matched_p: tuple[Array, Array],
        i: NDArray[np.intp], j: NDArray[np.intp]) -> tuple[Array, Array]:
    """Relative pose errors ``(translation m, rotation rad)`` for pairs ``(i, j)``.

    ``matched_q = (est_q, ref_q)``, ``matched_p = (est_p, ref_p)``.
    """
    (pq, qq), (pp, qp) = matched_q, matched_p
    # Relative motions in the frame of pose i: R_i^T R_j and R_i^T (p_j - p_i).
    q_rel_ref = qt.multiply(qt.conjugate(qq[i]), qq[j])
    q_rel_est = qt.multiply(qt.conjugate(pq[i]), pq[j])
    t_rel_ref = qt.rotate(qt.conjugate(qq[i]), qp[j] - qp[i])
    t_rel_est = qt.rotate(qt.conjugate(pq[i]), pp[j] - pp[i])
    # E = Q_rel^-1 P_rel: |t_E| = |R_Q^T (t_P - t_Q)| = |t_P - t_Q|.
    return np.linalg.norm(t_rel_est - t_rel_ref, axis=1), rotation_angle(q_rel_ref, q_rel_est)


# -- smoothness ----------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class MotionProfile:
    """Divided-difference derivatives of sampled poses (radians, metres, seconds).

    Angular velocity (world frame) and velocity sit at the midpoints ``t_mid`` of consecutive
    samples; accelerations at the interior samples ``t_acc``; jerks at ``t_jerk``.
    """

    t_mid: Array
    angular_velocity: Array
    velocity: Array
    t_acc: Array
    angular_acceleration: Array
    acceleration: Array
    t_jerk: Array
    angular_jerk: Array
    jerk: Array
    step_angle: Array

    @property
    def angular_speed(self) -> Array:
        return np.linalg.norm(self.angular_velocity, axis=1)

    @property
    def speed(self) -> Array:
        return np.linalg.norm(self.velocity, axis=1)


def motion_profile(times: ArrayLike, quaternions: ArrayLike, positions: ArrayLike) -> MotionProfile:
    """Angular and linear velocity, acceleration and jerk of samples by divided differences.

    ``omega_k = rotvec(q_{k+1} q_k^-1) / (t_{k+1} - t_k)`` (the world-frame rotation of the
    step, shortest way, so quaternion sign flips do not count as motion); each next
    derivative divides the difference of the previous one by the distance between the times
    it sits at. Needs at least 4 samples for jerk (fewer give empty arrays).
    """
    t = np.asarray(times, float)
    q = np.asarray(quaternions, float)
    p = np.asarray(positions, float)
    dt = np.diff(t)
    step = rt.rotvec_from_quat(qt.multiply(q[1:], qt.conjugate(q[:-1])))
    w = step / dt[:, None]
    v = np.diff(p, axis=0) / dt[:, None]
    tm = 0.5 * (t[1:] + t[:-1])
    dtm = np.diff(tm)[:, None]
    a_w, a = np.diff(w, axis=0) / dtm, np.diff(v, axis=0) / dtm
    ta = t[1:-1]
    dta = np.diff(ta)[:, None]
    j_w, j = np.diff(a_w, axis=0) / dta, np.diff(a, axis=0) / dta
    tj = 0.5 * (ta[1:] + ta[:-1])
    return MotionProfile(tm, w, v, ta, a_w, a, tj, j_w, j, np.linalg.norm(step, axis=1))


def _rms(a: Array) -> float:
    return float(np.sqrt(np.mean(np.sum(a * a, axis=-1)))) if len(a) else float("nan")


def _peak(a: Array) -> float:
    return float(np.max(np.linalg.norm(a, axis=-1))) if len(a) else float("nan")


def _smooth_dict(w: Array, a_w: Array, j_w: Array, v: Array, a: Array, j: Array,
                 path_deg: float, n: int) -> dict[str, float | int]:
    deg = np.degrees
    return {
        "samples": n,
        "angular_speed_rms_deg_s": deg(_rms(w)),
        "angular_speed_peak_deg_s": deg(_peak(w)),
        "angular_acceleration_rms_deg_s2": deg(_rms(a_w)),
        "angular_jerk_rms_deg_s3": deg(_rms(j_w)),
        "speed_rms_m_s": _rms(v),
        "speed_peak_m_s": _peak(v),
        "acceleration_rms_m_s2": _rms(a),
        "jerk_rms_m_s3": _rms(j),
        "rotation_path_length_deg": float(path_deg),
    }


def smoothness(traj: Trajectory) -> dict[str, float | int]:
    """Smoothness of sampled poses (see :func:`motion_profile`), as a report in degrees,
    metres and seconds: RMS angular speed, acceleration and jerk, peak angular speed, RMS
    speed, acceleration and jerk of positions, and the path length in SO(3) (sum of the
    step angles)."""
    if len(traj) < 4:
        raise CamsmoothError(f"smoothness needs at least 4 poses, got {len(traj)}")
    m = motion_profile(traj.times, traj.quaternions, traj.positions)
    return _smooth_dict(m.angular_velocity, m.angular_acceleration, m.angular_jerk, m.velocity,
                        m.acceleration, m.jerk, float(np.degrees(m.step_angle.sum())), len(traj))


def path_smoothness(path: Any, *, samples: int = 2001) -> dict[str, float | int]:
    """:func:`smoothness` of a fitted path from its analytic derivatives on ``samples``
    evenly spaced times over ``[t_start, t_end]`` (a :class:`camsmooth.PosePath`)."""
    t = np.linspace(path.t_start, path.t_end, samples)
    q = path.orientation(t)
    step = rotation_angle(q[1:], q[:-1])
    return _smooth_dict(path.angular_velocity(t), path.angular_acceleration(t),
                        path.angular_jerk(t), path.velocity(t), path.acceleration(t),
                        path.jerk(t), float(np.degrees(step.sum())), samples)


def key_hit_error(path: Any, keys: Trajectory) -> dict[str, float]:
    """How far an interpolating ``path`` is from its ``keys`` at the keys' times: max and RMS
    of the rotation angle (degrees) and the position distance (metres). The keys' times are
    moved onto the path's clock through both time origins."""
    origin = getattr(path, "time_origin", keys.time_origin)
    t = keys.times + keys.time_origin.minus(origin)
    rot = np.degrees(rotation_angle(path.orientation(t), keys.quaternions))
    pos = np.linalg.norm(path.position(t) - keys.positions, axis=1)
    return {"rotation_max_deg": float(rot.max()),
            "rotation_rms_deg": float(np.sqrt(np.mean(rot**2))),
            "position_max_m": float(pos.max()),
            "position_rms_m": float(np.sqrt(np.mean(pos**2)))}


def key_hit_error_samples(samples: Trajectory, keys: Trajectory) -> dict[str, float | int]:
    """:func:`key_hit_error` for a path given as samples: the samples are interpolated
    (slerp, linear) at the keys' times; keys outside the samples' span are not counted."""
    m = associate(keys, samples, method="interpolate", max_gap=np.inf)
    tr, rot = ape(m.est_quaternions, m.est_positions, m.ref_quaternions, m.ref_positions)
    rot = np.degrees(rot)
    return {"keys": len(m), "keys_outside": m.unmatched_estimate,
            "rotation_max_deg": float(rot.max()),
            "rotation_rms_deg": float(np.sqrt(np.mean(rot**2))),
            "position_max_m": float(tr.max()),
            "position_rms_m": float(np.sqrt(np.mean(tr**2)))}


# -- the whole evaluation ------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Report:
    """Everything :func:`evaluate` found; :meth:`to_dict` is the ``--json`` output.

    The per-pose arrays (``ape_translation`` m, ``ape_rotation`` rad at ``matched.times``;
    ``rpe_translation``, ``rpe_rotation`` at ``rpe_times``, the time of each pair's first pose)
    feed the plots.
    """

    matched: Matched
    alignment: Alignment
    ape_translation: Array
    ape_rotation: Array
    rpe_translation: Array
    rpe_rotation: Array
    rpe_times: Array
    rpe_params: dict[str, Any]
    estimate_aligned: tuple[Array, Array]
    smoothness: dict[str, dict[str, float | int]]
    sources: dict[str, str] = field(default_factory=dict)
    key_hit: dict[str, float | int] | None = None

    @property
    def ape_full(self) -> Array:
        """Per-pose APE ``|E - I|`` (evo's ``full_transformation``, unit-less)."""
        return full_error(self.ape_translation, self.ape_rotation)

    @property
    def rpe_full(self) -> Array:
        """Per-pair RPE ``|E - I|`` (evo's ``full_transformation``, unit-less)."""
        return full_error(self.rpe_translation, self.rpe_rotation)

    def errors(self, which: Literal["ape", "rpe"], relation: str = "trans_part") -> tuple[Array, str]:
        """``(per-pose values, unit)`` of the APE or RPE for one of :data:`POSE_RELATIONS`:
        ``trans_part`` (m), ``angle_deg`` (deg), ``angle_rad`` (rad), ``full`` (``none``)."""
        if which not in ("ape", "rpe"):
            raise CamsmoothError(f"errors: 'ape' or 'rpe', got {which!r}")
        tr, rot = ((self.ape_translation, self.ape_rotation) if which == "ape"
                   else (self.rpe_translation, self.rpe_rotation))
        if relation == "trans_part":
            return tr, "m"
        if relation == "angle_deg":
            return np.degrees(rot), "deg"
        if relation == "angle_rad":
            return rot, "rad"
        if relation == "full":
            return full_error(tr, rot), "none"
        raise CamsmoothError(f"unknown pose relation {relation!r} ({', '.join(POSE_RELATIONS)})")

    def to_dict(self) -> dict[str, Any]:
        def pair(tr: Array, rot: Array) -> dict[str, Any]:
            return {"translation": {"unit": "m", **stats(tr).to_dict()},
                    "rotation": {"unit": "deg", **stats(np.degrees(rot)).to_dict()},
                    "full": {"unit": "none", **stats(full_error(tr, rot)).to_dict()}}

        return {
            **({"sources": self.sources} if self.sources else {}),
            "matched": len(self.matched),
            "association": self.matched.to_dict(),
            "alignment": self.alignment.to_dict(),
            "ape": pair(self.ape_translation, self.ape_rotation),
            "rpe": {**self.rpe_params, **pair(self.rpe_translation, self.rpe_rotation)},
            "smoothness": self.smoothness,
            **({"key_hit": self.key_hit} if self.key_hit is not None else {}),
        }


def evaluate(
    estimate: Trajectory,
    reference: Trajectory,
    *,
    association: AssociationMethod = "nearest",
    max_diff: float = 0.01,
    offset: float = 0.0,
    max_gap: float | None = None,
    alignment: AlignKind = "none",
    delta: float = 1,
    delta_unit: Literal["frames", "seconds"] = "frames",
    all_pairs: bool = False,
    with_smoothness: bool = True,
    keys: Trajectory | None = None,
    duplicates: Duplicates = "all",
) -> Report:
    """Associate, align, then APE, RPE and smoothness of ``estimate`` against ``reference``.

    Smoothness is measured on the estimate's matched poses and on the reference at the same
    times (so both are sampled alike). ``keys``: the keys an interpolating estimate was
    fitted to; their key-hit error (:func:`key_hit_error_samples`, on the estimate as given,
    before alignment) is added to the report.
    """
    m = associate(estimate, reference, method=association, max_diff=max_diff, offset=offset,
                  max_gap=max_gap, duplicates=duplicates)
    al = align(m, alignment)
    eq, ep = al.apply(m.est_quaternions, m.est_positions)
    at, ar = ape(eq, ep, m.ref_quaternions, m.ref_positions)
    i, j = rpe_pairs(m.times, delta, delta_unit, all_pairs=all_pairs)
    if len(i) == 0:
        raise CamsmoothError(
            f"RPE: no pose pairs {delta} {delta_unit} apart among {len(m)} matched poses; "
            "use a smaller `delta`"
        )
    rt_, rr = rpe((eq, m.ref_quaternions), (ep, m.ref_positions), i, j)
    smooth: dict[str, dict[str, float | int]] = {}
    if with_smoothness and len(m) >= 4:
        smooth["estimate"] = _smooth_arrays(m.times, eq, ep)
        # the reference at the matched times (nearest matches may repeat a reference pose)
        smooth["reference"] = _smooth_arrays(m.times, m.ref_quaternions, m.ref_positions)
    hits = key_hit_error_samples(estimate, keys) if keys is not None else None
    return Report(m, al, at, ar, rt_, rr, m.times[i],
                  {"delta": delta, "delta_unit": delta_unit,
                   "pairs": "all" if all_pairs else "consecutive", "count": int(len(i))},
                  (eq, ep), smooth,
                  {k: str(v) for k, v in (("estimate", estimate.metadata.get("source")),
                                          ("reference", reference.metadata.get("source")))
                   if v is not None}, hits)


def _smooth_arrays(t: Array, q: Array, p: Array) -> dict[str, float | int]:
    t, first = np.unique(t, return_index=True)  # nearest matching may repeat a pose
    q, p = q[first], p[first]
    if len(t) < 4:
        return {}
    mp = motion_profile(t, q, p)
    return _smooth_dict(mp.angular_velocity, mp.angular_acceleration, mp.angular_jerk,
                        mp.velocity, mp.acceleration, mp.jerk,
                        float(np.degrees(mp.step_angle.sum())), len(t))
