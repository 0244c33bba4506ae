"""Pose errors of matched poses: APE, RPE, evo's ``full_transformation`` and the key-hit error.

Definitions as evo's ``core/metrics.py`` (Grupp, github.com/MichaelGrupp/evo), so the numbers
can be compared:

* **APE**: translation ``|p_est - p_ref|`` (metres), rotation the angle of ``R_est^T R_ref``
  (radians here, degrees in reports), and evo's ``full_transformation``: the Frobenius norm
  ``|E - I|`` of the SE(3) error ``E = P_est^-1 P_ref``, which is
  ``sqrt(|t_E|^2 + 8 sin^2(theta / 2))`` with ``theta`` the rotation error (no unit: metres
  and the rotation part mixed, as evo).
* **RPE** over ``delta`` frames (evo: consecutive pairs ``(0, d), (d, 2d), ...`` or all pairs
  ``(i, i + d)``), metres travelled or degrees / radians turned (evo's ``m``, ``d``, ``r``:
  :mod:`camsmooth.evaluation.pairs`), or seconds (camsmooth's own: pairs whose time step is
  within ``rel_tol`` of ``delta``):
  ``E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j)`` with ``Q`` the reference and ``P`` the estimate;
  translation ``|t_E|``, rotation the angle of ``R_E``, full ``|E - I|`` as for the APE.
* **key-hit error**: how far an interpolating path is from the keys it was fitted to
  (degrees and metres, as a report).

Not to be confused with :mod:`camsmooth.errors` (the package's exceptions). Radians, metres and
seconds in the arrays; quaternions ``(w, x, y, z)``. Vectorised over poses.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError
from camsmooth.evaluation.association import associate
from camsmooth.evaluation.pairs import pairs_by_angle, pairs_by_path
from camsmooth.geometry import quaternion as qt
from camsmooth.trajectory import Trajectory
from camsmooth.vocabulary import DELTA_UNITS, DeltaUnit

__all__ = ["rotation_angle", "full_error", "ape", "rpe_pairs", "rpe",
           "key_hit_error", "key_hit_error_samples"]

Array = NDArray[np.float64]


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
    times: Array, delta: float, unit: DeltaUnit = "frames", *,
    all_pairs: bool = False, rel_tol: float = 0.1,
    quaternions: Array | None = None, positions: Array | None = None,
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Index pairs ``(i, j)`` for the RPE (see the module docstring).

    ``unit``: one of :data:`camsmooth.vocabulary.DELTA_UNITS`. ``meters`` needs the poses'
    ``positions``, ``degrees`` and ``radians`` their ``quaternions`` (evo: the aligned
    estimate's); ``rel_tol``: the tolerance of all pairs, relative to ``delta`` (evo's
    ``rel_delta_tol``).
    """
    n = len(times)
    if unit not in DELTA_UNITS:
        raise CamsmoothError(f"RPE delta unit must be one of {', '.join(DELTA_UNITS)}, got {unit!r}")
    if unit in ("meters", "degrees", "radians"):
        poses = positions if unit == "meters" else quaternions
        if poses is None or len(poses) != n:
            need = "positions" if unit == "meters" else "quaternions"
            raise CamsmoothError(f"RPE delta in {unit}: give the {len(times)} poses' {need}")
        if unit == "meters":
            return pairs_by_path(poses, delta, delta * rel_tol, all_pairs)
        return pairs_by_angle(poses, delta, delta * rel_tol, unit == "degrees", all_pairs)
    if unit == "frames":
        if delta < 1 or int(delta) != delta:
            raise CamsmoothError(f"RPE delta in frames must be a positive integer, got {delta}")
        d = int(delta)
        if all_pairs:
            i = np.arange(max(n - d, 0))
            return i, i + d
        ids = np.arange(0, n, d)
        return ids[:-1], ids[1:]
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

