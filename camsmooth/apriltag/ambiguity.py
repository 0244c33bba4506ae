"""Planar-pose ambiguity: choose one IPPE candidate per frame by a shortest path over time.

A small or distant tag has two poses that explain its corners almost equally well (the
"flip": the tag tilted one way or the other about the viewing ray). Picking the lower
reprojection error per frame flips often. Here every frame keeps its (one or two)
candidates and the sequence that minimises

    sum_f  U_f(k_f)  +  sum_f  P_f(k_f, k_{f+1})

is found exactly by dynamic programming (Viterbi), where

* ``U_f(k) = n_res * rms_f(k)^2 / (2 sigma_px^2)``: the Gaussian negative log-likelihood of the
  candidate's reprojection residuals (``n_res = 8`` for one tag's corners);
* ``P_f(i, j) = min(cap, 0.5 (angle(R_i, R_j) / (rate * dt))^2 + 0.5 (|c_i - c_j| /
  (speed * dt))^2)``: a motion cost between consecutive frames (``dt`` in seconds, so gaps
  weigh less), truncated at ``cap`` so one bad frame cannot drag its neighbours.

The margin of a frame is how much more the best sequence through its other candidate costs
(min-marginals from a forward and a backward pass); 0 where it had a single candidate.

Poses are world_from_cam rotation matrices and centres; ``rate`` in rad/s, ``speed`` in m/s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["PathChoice", "choose_path", "choose_per_frame", "rotation_angle"]


def rotation_angle(Ra: NDArray[np.float64], Rb: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angle (radians) of ``Ra^T Rb`` for broadcastable stacks of rotation matrices."""
    tr = np.einsum("...ji,...ji->...", Ra, Rb)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


@dataclass(frozen=True)
class PathChoice:
    """``chosen (N,)`` candidate index per frame, ``margin (N,)`` (cost units), ``cost``."""

    chosen: NDArray[np.intp]
    margin: NDArray[np.float64]
    cost: float


def _pad(cands_R: Sequence[NDArray], cands_c: Sequence[NDArray], rms: Sequence[NDArray]):
    n = len(cands_R)
    R = np.tile(np.eye(3), (n, 2, 1, 1))
    c = np.zeros((n, 2, 3))
    e = np.full((n, 2), np.inf)
    for f in range(n):  # packing only; no math per frame
        k = min(len(cands_R[f]), 2)
        R[f, :k], c[f, :k], e[f, :k] = cands_R[f][:k], cands_c[f][:k], rms[f][:k]
    return R, c, e


def choose_per_frame(rms: Sequence[NDArray]) -> NDArray[np.intp]:
    """The per-frame choice: the lower reprojection error (the baseline)."""
    return np.array([int(np.argmin(r)) for r in rms], dtype=np.intp)


def choose_path(times: NDArray[np.float64], cands_R: Sequence[NDArray],
                cands_c: Sequence[NDArray], rms: Sequence[NDArray], *,
                sigma_px: float | None = None, rate: float = 1.0, speed: float = 1.0,
                n_res: int = 8, cap: float = 200.0) -> PathChoice:
    """The minimum-cost candidate sequence (module docstring). Every frame needs >= 1 candidate.

    ``sigma_px``: corner noise in pixels; default: the median best RMS error, at least 0.05.
    """
    times = np.asarray(times, dtype=np.float64)
    n = len(times)
    if n == 0:
        return PathChoice(np.zeros(0, np.intp), np.zeros(0), 0.0)
    R, c, e = _pad(cands_R, cands_c, rms)
    if not np.isfinite(e.min(axis=1)).all():
        raise ValueError("every frame needs at least one candidate")
    if sigma_px is None:
        sigma_px = max(float(np.median(e.min(axis=1))), 0.05)
    unary = n_res * e**2 / (2.0 * sigma_px**2)  # inf for missing candidates
    if n == 1:
        k = int(np.argmin(unary[0]))
        m = float(unary[0, 1 - k] - unary[0, k]) if np.isfinite(unary[0]).all() else 0.0
        return PathChoice(np.array([k]), np.array([m]), float(unary[0, k]))
    dt = np.maximum(np.diff(times), 1e-9)[:, None, None]
    ang = rotation_angle(R[:-1, :, None], R[1:, None, :])  # (N-1, 2, 2)
    dist = np.linalg.norm(c[:-1, :, None] - c[1:, None, :], axis=-1)
    # measurement noise also moves consecutive poses: add the typical smallest step
    s_ang = float(np.median(ang.reshape(n - 1, -1).min(axis=1)))
    s_pos = float(np.median(dist.reshape(n - 1, -1).min(axis=1)))
    sig_ang = np.sqrt((rate * dt) ** 2 + s_ang**2)
    sig_pos = np.sqrt((speed * dt) ** 2 + s_pos**2)
    pair = 0.5 * (ang / sig_ang) ** 2 + 0.5 * (dist / sig_pos) ** 2
    pair = np.minimum(pair, cap)
    # forward: F[f, k] = best cost of frames 0..f ending in k (includes unary f)
    F = np.empty((n, 2))
    back = np.zeros((n, 2), np.intp)
    F[0] = unary[0]
    for f in range(1, n):  # the DP recursion is sequential; 2x2 work per frame
        tot = F[f - 1][:, None] + pair[f - 1]
        back[f] = np.argmin(tot, axis=0)
        F[f] = tot[back[f], [0, 1]] + unary[f]
    # backward: B[f, k] = best cost of frames f+1.. given k at f (excludes unary f)
    B = np.zeros((n, 2))
    for f in range(n - 2, -1, -1):
        B[f] = np.min(pair[f] + (unary[f + 1] + B[f + 1])[None, :], axis=1)
    chosen = np.empty(n, np.intp)
    chosen[-1] = int(np.argmin(F[-1]))
    for f in range(n - 1, 0, -1):
        chosen[f - 1] = back[f, chosen[f]]
    marg = F + B
    with np.errstate(invalid="ignore"):
        other = marg[np.arange(n), 1 - chosen] - marg[np.arange(n), chosen]
    margin = np.where(np.isfinite(other), other, 0.0)
    return PathChoice(chosen, np.maximum(margin, 0.0), float(F[-1, chosen[-1]]))
