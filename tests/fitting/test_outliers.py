"""The neighbour test's robust local prediction, against a plain per-frame reference.

The module predicts every frame at once, in chunks, component by component; here each frame
is predicted on its own with the rule written out directly (numpy's polynomial fits and a
loop over the triples), on regular and irregular times and on the shortest inputs.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import car_drive, slam_errors

from camsmooth.fitting import outliers


def reference_prediction(t: np.ndarray, x: np.ndarray, i: int) -> tuple[np.ndarray, float]:
    """Frame ``i`` predicted from its neighbours, as the module docstring states the rule."""
    n = len(t)
    window = min(6, n - 1)
    start = int(np.clip(i - window // 2, 0, max(n - window - 1, 0)))
    nb = [j for j in range(start, start + window + 1) if j != i]
    dt = float(np.median(np.diff(t)))
    u = (t[nb] - t[i]) / dt
    xv = x[nb]
    fits = []
    for triple in combinations(range(window), 3):
        others = [m for m in range(window) if m not in triple]
        coef = np.polyfit(u[list(triple)], xv[list(triple)], 2)  # exact through three points
        at = np.stack([np.polyval(coef[:, d], u) for d in range(x.shape[1])], axis=1)
        res = np.linalg.norm(at - xv, axis=1)
        res[list(triple)] = 0.0
        fits.append((min(res[others]) if others else 0.0, res))
    scores = np.array([s for s, _ in fits])
    best = int(np.flatnonzero(scores <= scores.min() * (1.0 + outliers.TIE))[0])
    score, res = fits[best]
    tol = 3.0 * max(score, 1e-12 * (1.0 + np.abs(xv).max()))
    w = (res <= tol).astype(float)
    A = np.stack([np.ones_like(u), u, u * u], axis=1)
    M = A.T @ (w[:, None] * A)
    M += 1e-12 * np.trace(M) * np.eye(3)
    Minv = np.linalg.inv(M)
    return (Minv @ A.T @ (w[:, None] * xv))[0], float(Minv[0, 0])


def check_against_reference(t: np.ndarray, x: np.ndarray) -> None:
    pred, gain = outliers.local_predictions(t, x)
    scale = 1.0 + np.abs(x).max()
    for i in range(len(t)):
        want, want_gain = reference_prediction(t, x, i)
        np.testing.assert_allclose(pred[i], want, rtol=0, atol=1e-9 * scale, err_msg=f"frame {i}")
        assert gain[i] == pytest.approx(want_gain, rel=1e-9), f"frame {i}"


@settings(max_examples=25, deadline=None)
@given(n=st.integers(4, 40), seed=st.integers(0, 2**32 - 1), irregular=st.booleans())
def test_predictions_equal_the_per_frame_rule(n, seed, irregular):
    rng = np.random.default_rng(seed)
    steps = rng.uniform(0.02, 0.08, n - 1) if irregular else np.full(n - 1, 0.05)
    t = np.r_[0.0, np.cumsum(steps)]
    x = np.cumsum(rng.normal(size=(n, 3)), axis=0)
    x[rng.random(n) < 0.1] += rng.normal(scale=20.0, size=3)  # outliers among the neighbours
    check_against_reference(t, x)


def test_a_car_with_slam_errors_equals_the_per_frame_rule():
    t = np.arange(200) / 10.0
    q, p = car_drive(t, 0)
    q, p = slam_errors(t, q, p, 0)
    check_against_reference(t, p - p.mean(axis=0))
    check_against_reference(t, q)


def test_quadratic_motion_is_predicted_exactly():
    """Up to the ridge (1e-12 of the normal matrix's trace) that keeps a degenerate
    neighbourhood solvable."""
    t = np.cumsum(np.r_[0.0, np.random.default_rng(3).uniform(0.5, 1.5, 59)])
    x = np.stack([1.0 + 2.0 * t - 0.3 * t * t, -t * t, np.full_like(t, 4.0)], axis=1)
    pred, _ = outliers.local_predictions(t, x)
    np.testing.assert_allclose(pred, x, rtol=0, atol=1e-7 * np.abs(x).max())


def test_rounding_does_not_pick_another_of_tied_triples():
    """On a regular grid the quadratics through two triples of the same four neighbours can
    miss the other frames by the same amount: a choice between them by rounding would move
    the prediction by centimetres when the input changes in its last digits."""
    t = np.arange(600) / 10.0
    q, p = car_drive(t, 0)
    q, p = slam_errors(t, q, p, 0)
    p = p - p.mean(axis=0)
    for x in (p, q):
        a, _ = outliers.local_predictions(t, x)
        b, _ = outliers.local_predictions(t, x * (1.0 + 1e-12))
        np.testing.assert_allclose(b, a * (1.0 + 1e-12), rtol=0, atol=1e-12 * (1.0 + np.abs(x).max()))
