"""Which frames disagree with their neighbours: a noise and outlier model real motion does not fool.

A smoothing fit's residuals mix noise with what the fit cannot follow (fast turns, stops,
the ends of the path), so a threshold on them rejects good frames exactly where the motion
is hardest. Here each frame is judged against its **neighbours alone**, before any fit:

* **Prediction.** Every frame is predicted by the quadratics through three of its
  neighbours (offsets up to 3 on each side, bracketing the frame where it can; one-sided,
  up to 4 away, at the ends), the median over those triples. A quadratic follows steady
  turns and accelerations; an outlier never predicts itself and spoils only the triples it
  is in. The Lagrange weights also give each prediction's noise gain ``g`` (the variance of
  the prediction over that of one frame), large for the extrapolations at the ends.
* **Noise.** ``sigma`` per axis from the median residual over ``sqrt(1 + g)`` (robust, and
  blind to the model errors that only a few frames have).
* **Motion floor.** Where the motion itself changes quickly (a turn starting, a stop), the
  prediction errs by about the local second difference of the data; its median over a few
  frames (which an isolated outlier does not move) is the floor below which a residual is
  motion, not an outlier.
* **Decision.** A frame is an outlier when its residual exceeds both ``TUKEY_C sigma
  sqrt(1 + g)`` and ``ROUGHNESS_FACTOR`` times the floor (times the same gain relative to
  an interior frame's, so that an end frame, predicted one-sidedly, is judged as leniently
  as its prediction is uncertain: ends are not outliers for being ends). Runs of more than ``MAX_RUN``
  consecutive "outliers" are kept: that is motion the neighbours cannot predict, and keeping
  frames beats inventing motion.

Rotations are judged on lifted unit quaternions (the residual is the rotation vector from
prediction to frame, radians), positions in metres. Cost O(N).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np
from numpy.typing import NDArray

from camsmooth.geometry import quaternion as qt

Array = NDArray[np.float64]

TUKEY_C = 5.0  # residual threshold in noise standard deviations per axis
ROUGHNESS_FACTOR = 2.0  # residuals below this many local second differences are motion
MAXWELL_MEDIAN = 1.5382  # median of |x| for x ~ N(0, I_3): turns a median norm into sigma
MAX_RUN = 4  # longer runs of disagreeing frames are real motion, kept
TIE = 1e-9  # triple scores this close (relative) are equal
_CHUNK = 1 << 12  # rows predicted at once: about 20 MB of temporaries, and cache-friendlier


@dataclass(frozen=True)
class NeighbourTest:
    """The verdict on every frame for one part (rotation or position)."""

    residual: Array  # (N,) distance of each frame from its neighbours' prediction
    threshold: Array  # (N,) residual above which the frame is an outlier
    sigma: float  # noise per axis (radians or metres)
    outlier: NDArray[np.bool_]  # (N,) after keeping long runs
    kept_runs: list[tuple[int, int]]  # [first, last] frames of disagreeing runs kept as motion

    @property
    def count(self) -> int:
        return int(self.outlier.sum())


_WINDOW = 6  # neighbours per frame
_TRIPLES = np.array(list(combinations(range(_WINDOW), 3)), dtype=np.intp)  # (20, 3)


def local_predictions(times: Array, x: Array) -> tuple[Array, Array]:
    """``(prediction (N, D), gain (N,))``: each row of ``x`` predicted from its six nearest
    neighbours (three on each side where it can) by a robust quadratic in time: the triple of
    neighbours whose quadratic passes closest to one of the other three (so two bad
    neighbours cannot outvote four good ones), then least squares over the neighbours that
    agree with it. ``gain`` is the prediction's
    noise variance over one frame's (from the least-squares weights)."""
    n = len(times)
    pred = np.empty_like(x)
    gain = np.empty(n)
    dt = max(float(np.median(np.diff(times))), 1e-300) if n > 1 else 1.0
    x_t = np.ascontiguousarray(x.T)  # components as rows: the work below is per component
    for a in range(0, n, _CHUNK):
        b = min(a + _CHUNK, n)
        pred[a:b], gain[a:b] = _predict_rows(times, x_t, np.arange(a, b), dt)
    return pred, gain


def _neighbours(rows: NDArray[np.intp], n: int, window: int = _WINDOW) -> NDArray[np.intp]:
    """The ``window`` nearest frames of each row other than itself (a window of
    ``window + 1`` kept inside the data, so the ends look one-sidedly further)."""
    start = np.clip(rows - window // 2, 0, max(n - window - 1, 0))
    win = start[:, None] + np.arange(window + 1)[None, :]  # (R, window + 1)
    return win[win != rows[:, None]].reshape(len(rows), window)


def _others(triples: NDArray[np.intp], window: int) -> NDArray[np.intp]:
    """Per triple of neighbour slots, the other slots, in order: ``(T, window - 3)``."""
    return np.array([[m for m in range(window) if m not in tri] for tri in triples.tolist()], dtype=np.intp)


_OTHERS = _others(_TRIPLES, _WINDOW)  # (20, 3): the neighbours outside each triple


def _predict_rows(times: Array, x_t: Array, rows: NDArray[np.intp], dt: float) -> tuple[Array, Array]:
    """:func:`local_predictions` of ``rows``; ``x_t (D, N)``: the values component-first,
    ``dt`` the median step (s). Every array below is ``(R, triples, neighbours)`` or smaller,
    one component at a time: small trailing axes are what make NumPy slow."""
    # six neighbours, or every other frame of a short trajectory (at least three: 4 poses)
    window = min(_WINDOW, len(times) - 1)
    triples = _TRIPLES if window == _WINDOW else np.array(list(combinations(range(window), 3)), dtype=np.intp)
    nb = _neighbours(rows, len(times), window)  # (R, window)
    u = (times[nb] - times[rows][:, None]) / dt  # neighbour times relative to the frame
    others = _OTHERS if window == _WINDOW else _others(triples, window)  # (T, window - 3)
    ut, uo = u[:, triples], u[:, others]  # (R, T, 3), (R, T, window - 3)
    # Every triple's quadratic at the other neighbours (at its own three it is exact), in
    # Lagrange form: basis j at neighbour m is prod_{k != j} (u_m - u_k) / (u_j - u_k).
    diff = [uo - ut[:, :, k, None] for k in range(3)]
    basis = []
    for j in range(3):
        k1, k2 = (k for k in range(3) if k != j)
        denom = (ut[:, :, j] - ut[:, :, k1]) * (ut[:, :, j] - ut[:, :, k2])
        basis.append(diff[k1] * diff[k2] / denom[..., None])
    res2 = np.zeros(diff[0].shape)
    xvs = [xd[nb] for xd in x_t]  # (R, window) per component
    for xv in xvs:
        at = xv[:, triples]  # (R, T, 3)
        fit = basis[0] * at[:, :, 0, None] + basis[1] * at[:, :, 1, None] + basis[2] * at[:, :, 2, None]
        fit -= xv[:, others]
        res2 += fit * fit
    res = np.sqrt(res2)  # (R, T, window - 3)
    # The triple's score: the smallest residual of the other neighbours, so that a quadratic
    # through good frames wins even with two bad frames among the six.
    score = res.min(axis=2) if window > 3 else res2.sum(axis=2)  # 4 poses: one triple, no others
    # Triples through four points on one quadratic tie (up to rounding): the first of those
    # within TIE of the best wins, so that rounding (the operations' order, a shifted
    # origin) never picks another.
    best = np.argmax(score <= score.min(axis=1, keepdims=True) * (1.0 + TIE), axis=1)
    picked = np.arange(len(rows))
    r_best = np.zeros((len(rows), window))  # the best triple's residuals, zero on itself
    r_best[picked[:, None], others[best]] = res[picked, best]
    s_best = score[picked, best]
    largest = np.max([np.abs(xv).max(axis=1) for xv in xvs], axis=0)
    tol = 3.0 * np.maximum(s_best, 1e-12 * (1.0 + largest))
    w = (r_best <= tol[:, None]).astype(np.float64)  # neighbours agreeing with the best quadratic
    A = np.stack([np.ones_like(u), u, u * u], axis=2)  # (R, window, 3)
    WA = w[:, :, None] * A
    M = np.matmul(np.swapaxes(WA, 1, 2), A)  # (R, 3, 3)
    M += 1e-12 * np.eye(3) * np.maximum(np.trace(M, axis1=1, axis2=2), 1e-300)[:, None, None]
    Minv = np.linalg.inv(M)
    # the constant term of the weighted least-squares quadratic: row 0 of Minv A^T W
    lever = np.einsum("rk,rmk->rm", Minv[:, 0, :], WA)  # (R, window)
    pred = np.stack([np.sum(lever * xv, axis=1) for xv in xvs], axis=1)
    return pred, Minv[:, 0, 0]


def rotation_residuals(times: Array, q: Array) -> tuple[Array, Array, Array]:
    """``(residual vectors (N, 3) rad, gain (N,), predictions (N, 4))`` for lifted unit
    quaternions ``q``: the rotation from each frame's prediction to the frame (its body
    frame), and the predictions themselves (unit quaternions)."""
    pred, gain = local_predictions(times, q)
    pred /= np.linalg.norm(pred, axis=1, keepdims=True)
    d = qt.multiply(qt.conjugate(pred), q)
    d = np.where(d[:, :1] < 0, -d, d)
    return 2.0 * qt.log(d), gain, pred


def position_residuals(times: Array, p: Array) -> tuple[Array, Array, Array]:
    """``(residual vectors (N, 3) m, gain (N,), predictions (N, 3))`` of positions."""
    pred, gain = local_predictions(times, p)
    return p - pred, gain, pred


def bends(steps: Array, n: int) -> Array:
    """Per frame: how much the motion bends there, the change between the increments
    before and after it (the local second difference; ends copy their neighbour)."""
    if n < 3:
        return np.zeros(n)
    bend = np.linalg.norm(np.diff(steps, axis=0), axis=1)  # centred on frames 1 .. n-2
    return np.concatenate([bend[:1], bend, bend[-1:]])


def motion_floor(bend: Array, half_width: int = 3) -> Array:
    """Per frame: the largest bend within ``half_width`` frames. Measured on the robust
    predictions (which no outlier moves), it says how much the motion itself bends near a
    frame; where a turn starts or a stop begins, the frames around show it."""
    from scipy.ndimage import maximum_filter1d

    return maximum_filter1d(bend, size=2 * half_width + 1, mode="nearest")


def neighbour_test(residual_vectors: Array, gain: Array, predicted_steps: Array,
                   weights: Array | None = None) -> NeighbourTest:
    """The verdict (see the module docstring); ``weights`` > 0 marks the frames to judge;
    ``predicted_steps``: the increments between consecutive predictions (for the floor)."""
    r = np.linalg.norm(residual_vectors, axis=1)
    amp = np.sqrt(1.0 + np.maximum(gain, 0.0))
    judged = np.ones(len(r), bool) if weights is None else weights > 0
    sigma = float(np.median((r / amp)[judged])) / MAXWELL_MEDIAN if judged.any() else 0.0
    floor = motion_floor(bends(predicted_steps, len(r)))
    end_like = np.maximum(1.0, amp / float(np.median(amp)))  # 1 inside, larger at the ends
    thr = np.maximum(TUKEY_C * sigma * amp, ROUGHNESS_FACTOR * floor * end_like)
    bad = (r > thr) & judged
    kept: list[tuple[int, int]] = []
    for s_, e in zip(*runs(bad)):
        if e - s_ > MAX_RUN:
            bad[s_:e] = False
            kept.append((int(s_), int(e - 1)))
    return NeighbourTest(r, thr, sigma, bad, kept)


def test_rotations(times: Array, q: Array, weights: Array | None = None) -> NeighbourTest:
    """The neighbour test on lifted unit quaternions."""
    e, g, pred = rotation_residuals(times, q)
    return neighbour_test(e, g, rotation_steps(pred), weights)


def test_positions(times: Array, p: Array, weights: Array | None = None) -> NeighbourTest:
    """The neighbour test on positions."""
    e, g, pred = position_residuals(times, p)
    return neighbour_test(e, g, np.diff(pred, axis=0), weights)


def runs(mask: NDArray[np.bool_]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """``(starts, ends)`` of the runs of ``True`` in ``mask`` (``ends`` exclusive)."""
    edges = np.flatnonzero(np.diff(np.r_[0, np.asarray(mask).astype(np.int8), 0]))
    return edges[::2], edges[1::2]


def rotation_steps(q: Array) -> Array:
    """Frame-to-frame rotation vectors ``2 log(q_i^* q_{i+1})`` (radians, body frame), ``(N-1, 3)``."""
    return 2.0 * qt.log(qt.multiply(qt.conjugate(q[:-1]), q[1:]))


def longest_run(mask: NDArray[np.bool_]) -> tuple[int, int] | None:
    """``(first, last)`` frame of the longest run of ``True``, or ``None``."""
    starts, ends = runs(mask)
    if len(starts) == 0:
        return None
    k = int(np.argmax(ends - starts))
    return int(starts[k]), int(ends[k] - 1)
