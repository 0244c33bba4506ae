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

SIGMA_FROM_RMS = 1.7  # corner sigma from the median best RMS: 4 corners, 2 residual dof
#: the motion costs add measurement noise: this many times the median smallest step
#: (first order) and second difference (second order); tuned on benchmarks/bench_flips.py
#: seeds 0-4 (principled Gaussian values would be 1 and 1.7), checked on seeds 5-9
NOISE_SCALE_1 = 2.0
NOISE_SCALE_2 = 3.0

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
                n_res: int = 8, cap: float = 200.0, order: int = 2) -> PathChoice:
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
        sigma_px = max(SIGMA_FROM_RMS * float(np.median(e.min(axis=1))), 0.02)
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
    sig_ang = np.sqrt((rate * dt) ** 2 + (NOISE_SCALE_1 * s_ang) ** 2)
    sig_pos = np.sqrt((speed * dt) ** 2 + (NOISE_SCALE_1 * s_pos) ** 2)
    pair = 0.5 * (ang / sig_ang) ** 2 + 0.5 * (dist / sig_pos) ** 2
    pair = np.minimum(pair, cap)
    if order == 1 or n == 2:
        chosen, marg = _chain(unary, pair)
    else:
        chosen, marg = _chain2(unary, pair, _triple(times, R, c, cap))
    best = marg[np.arange(n), chosen]
    with np.errstate(invalid="ignore"):
        other = marg[np.arange(n), 1 - chosen] - best
    margin = np.where(np.isfinite(other), other, 0.0)
    return PathChoice(chosen, np.maximum(margin, 0.0), float(best[0]))


def _viterbi(init: NDArray, trans: NDArray, unary: NDArray) -> tuple[NDArray, NDArray]:
    """Exact min-sum on a chain: states S, ``init (S,)``, ``trans (T-1, S, S)``, ``unary (T, S)``
    (``init`` already includes ``unary[0]``). Returns the best states and min-marginals."""
    T, S = unary.shape
    F = np.empty((T, S))
    back = np.zeros((T, S), np.intp)
    F[0] = init
    for f in range(1, T):  # the DP recursion is sequential; S x S work per step
        tot = F[f - 1][:, None] + trans[f - 1]
        back[f] = np.argmin(tot, axis=0)
        F[f] = tot[back[f], np.arange(S)] + unary[f]
    B = np.zeros((T, S))
    for f in range(T - 2, -1, -1):
        B[f] = np.min(trans[f] + (unary[f + 1] + B[f + 1])[None, :], axis=1)
    states = np.empty(T, np.intp)
    states[-1] = int(np.argmin(F[-1]))
    for f in range(T - 1, 0, -1):
        states[f - 1] = back[f, states[f]]
    return states, F + B


def _chain(unary: NDArray, pair: NDArray) -> tuple[NDArray, NDArray]:
    """First order: states are the candidates of each frame."""
    return _viterbi(unary[0], pair, unary)


def _chain2(unary: NDArray, pair: NDArray, triple: NDArray) -> tuple[NDArray, NDArray]:
    """Second order: states are candidate pairs (k_{f-1}, k_f), s = 2 k_{f-1} + k_f."""
    n = len(unary)
    i, j = np.divmod(np.arange(4), 2)  # state s = (i, j)
    u2 = unary[1:][:, j]  # (n-1, 4): unary of the state's newer frame
    init = unary[0][i] + unary[1][j] + pair[0][i, j]
    # from state (a, b) at step f to (b', c) at step f+1: needs b == b'
    a, b = i[:, None], j[:, None]
    b2, c2 = i[None, :], j[None, :]
    ok = b == b2
    trans = pair[1:][:, b, c2] + triple[:, a, b, c2]  # (n-2, 4, 4)
    trans = np.where(ok[None], trans, np.inf)
    states, marg2 = _viterbi(init, trans, u2)
    chosen = np.empty(n, np.intp)
    chosen[0] = i[states[0]]
    chosen[1:] = j[states]
    # min-marginal of frame f candidate k: over the pair states that contain it
    marg = np.empty((n, 2))
    for k in (0, 1):
        marg[0, k] = marg2[0][i == k].min()
        marg[1:, k] = marg2[:, j == k].min(axis=1)
    return chosen, marg


def _triple(times: NDArray, R: NDArray, c: NDArray, cap: float) -> NDArray:
    """Constant-velocity cost ``(N-2, 2, 2, 2)`` of candidates (i, j, k) at frames f, f+1, f+2."""
    from scipy.spatial.transform import Rotation

    n = len(times)
    dt = np.maximum(np.diff(times), 1e-9)
    ratio = (dt[1:] / dt[:-1])[:, None, None, None]
    Ri, Rj, Rk = R[:-2, :, None, None], R[1:-1, None, :, None], R[2:, None, None, :]
    rel = np.swapaxes(Ri, -1, -2) @ Rj  # body-frame step i -> j
    shape = (n - 2, 2, 2, 1)
    w = Rotation.from_matrix(np.broadcast_to(rel, shape + (3, 3)).reshape(-1, 3, 3)).as_rotvec()
    step = Rotation.from_rotvec(w * np.broadcast_to(ratio, shape).reshape(-1, 1)).as_matrix()
    pred = np.broadcast_to(Rj, shape + (3, 3)) @ step.reshape(shape + (3, 3))
    ang = rotation_angle(pred, Rk)  # (n-2, 2, 2, 2)
    ci, cj, ck = c[:-2, :, None, None], c[1:-1, None, :, None], c[2:, None, None, :]
    dist = np.linalg.norm(ck - (cj + (cj - ci) * ratio[..., None]), axis=-1)
    s_ang = max(float(np.median(ang.reshape(n - 2, -1).min(axis=1))), 1e-6)
    s_pos = max(float(np.median(dist.reshape(n - 2, -1).min(axis=1))), 1e-9)
    a, d = ang / (NOISE_SCALE_2 * s_ang), dist / (NOISE_SCALE_2 * s_pos)
    return np.minimum(0.5 * a**2 + 0.5 * d**2, cap)

