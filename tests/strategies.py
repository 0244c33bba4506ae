"""Hypothesis strategies shared by the tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

finite = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)


@st.composite
def unit_quaternions(draw: st.DrawFn, n: int | None = None) -> np.ndarray:
    """Unit quaternions ``(n, 4)``, well away from zero norm before normalising."""
    count = n if n is not None else draw(st.integers(1, 8))
    q = draw(arrays(np.float64, (count, 4), elements=finite))
    norms = np.linalg.norm(q, axis=1)
    q = np.where(norms[:, None] < 1e-3, np.array([1.0, 0.0, 0.0, 0.0]), q)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


@st.composite
def key_sequences(
    draw: st.DrawFn, min_keys: int = 3, max_keys: int = 8, even: bool = False, max_step_deg: float = 120.0
):
    """``(times, quaternions)``: a random walk of rotations with steps below ``max_step_deg``."""
    n = draw(st.integers(min_keys, max_keys))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    ang = np.radians(rng.uniform(1.0, max_step_deg, n))
    steps = np.c_[np.cos(ang / 2), np.sin(ang / 2)[:, None] * axes]
    from camsmooth import quaternion as qt

    q = [qt.normalize(rng.normal(size=4))]
    for s in steps[1:]:
        q.append(qt.multiply(q[-1], s))
    q = np.array(q) * rng.choice([-1.0, 1.0], size=(n, 1))  # scramble signs
    if even:
        times = np.arange(n, dtype=np.float64) * draw(st.sampled_from([0.5, 1.0, 1 / 30]))
    else:
        times = np.cumsum(rng.uniform(0.2, 3.0, n))
    return times, q
