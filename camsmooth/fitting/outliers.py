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
_CHUNK = 1 << 12  # rows predicted at once: about 75 MB of temporaries, and cache-friendlier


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
    for a in range(0, n, _CHUNK):
        b = min(a + _CHUNK, n)
        pred[a:b], gain[a:b] = _predict_rows(times, x, np.arange(a, b))
    return pred, gain


def _neighbours(rows: NDArray[np.intp], n: int, window: int = _WINDOW) -> NDArray[np.intp]:
    """The ``window`` nearest frames of each row other than itself (a window of
    ``window + 1`` kept inside the data, so the ends look one-sidedly further)."""
    start = np.clip(rows - window // 2, 0, max(n - window - 1, 0))
    win = start[:, None] + np.arange(window + 1)[None, :]  # (R, window + 1)
    return win[win != rows[:, None]].reshape(len(rows), window)


def _predict_rows(times: Array, x: Array, rows: NDArray[np.intp]) -> tuple[Array, Array]:
    # six neighbours, or every other frame of a short trajectory (at least three: 4 poses)
    window = min(_WINDOW, len(times) - 1)
    triples = _TRIPLES if window == _WINDOW else np.array(list(combinations(range(window), 3)), dtype=np.intp)
    nb = _neighbours(rows, len(times), window)  # (R, window)
    dt = max(float(np.median(np.diff(times))), 1e-300) if len(times) > 1 else 1.0
    u = (times[nb] - times[rows][:, None]) / dt  # neighbour times relative to the frame
    xv = x[nb]  # (R, 6, D)
    # Every triple's quadratic, evaluated at all six neighbours (Lagrange form).
    ut = u[:, triples]  # (R, 20, 3)
    L = np.ones(ut.shape + (window,))  # (R, 20, 3, 6): basis j of the triple at neighbour m
    for j in range(3):
        for k in range(3):
            if k != j:
                L[:, :, j, :] *= (u[:, None, :] - ut[:, :, k, None]) / (ut[:, :, j] - ut[:, :, k])[..., None]
    fit = np.matmul(np.swapaxes(L, 2, 3), xv[:, triples])  # (R, 20, 6, D)
    res = np.linalg.norm(fit - xv[:, None], axis=3)  # (R, 20, 6), zero on the triple itself
    # The triple's score: the smallest residual of the other three neighbours, so that a
    # quadratic through good frames wins even with two bad frames among the six.
    score = np.sort(res, axis=2)[:, :, min(3, window - 1)]
    best = np.argmin(score, axis=1)
    r_best = res[np.arange(len(rows)), best]  # (R, 6)
    s_best = score[np.arange(len(rows)), best]
    tol = 3.0 * np.maximum(s_best, 1e-12 * (1.0 + np.abs(xv).max(axis=(1, 2))))
    w = (r_best <= tol[:, None]).astype(np.float64)  # neighbours agreeing with the best quadratic
    A = np.stack([np.ones_like(u), u, u * u], axis=2)  # (R, 6, 3)
    WA = w[:, :, None] * A
    M = np.matmul(np.swapaxes(WA, 1, 2), A)  # (R, 3, 3)
    M += 1e-12 * np.eye(3) * np.maximum(np.trace(M, axis1=1, axis2=2), 1e-300)[:, None, None]
    Minv = np.linalg.inv(M)
    coef = np.matmul(Minv, np.matmul(np.swapaxes(WA, 1, 2), xv))  # (R, 3, D)
    return coef[:, 0, :], Minv[:, 0, 0]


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
