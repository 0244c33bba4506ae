"""Hemisphere lift (paper 3.4) on sign-scrambled input."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from strategies import key_sequences

from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.lift import lift


@given(key_sequences(min_keys=2, max_keys=30, max_step_deg=170.0), st.integers(0, 2**31 - 1))
def test_lift_restores_a_chain_from_scrambled_signs(keys, seed):
    _, q = keys
    lifted, report = lift(q)
    # Consecutive keys on the same side; each is +-input; first sign kept.
    assert (np.einsum("ij,ij->i", lifted[1:], lifted[:-1]) >= 0).all()
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", lifted, q)), 1.0, atol=1e-12)
    np.testing.assert_array_equal(lifted[0], q[0])
    # Scrambling the input signs again changes nothing but the report.
    signs = np.random.default_rng(seed).choice([-1.0, 1.0], size=(len(q), 1))
    signs[0] = 1.0
    again, _ = lift(q * signs)
    np.testing.assert_allclose(again, lifted, atol=0)
    np.testing.assert_array_equal(
        np.flatnonzero(np.sign(np.einsum("ij,ij->i", lifted, q)) < 0), report.flipped
    )


def test_lift_reports_ambiguous_steps_and_gaps():
    a = np.radians([0, 10, 185, 190, 200])  # the third step is 175 deg: ambiguous
    q = np.c_[np.cos(a / 2), np.sin(a / 2), np.zeros(5), np.zeros(5)]
    t = np.array([0.0, 1.0, 2.0, 3.0, 20.0])
    _, report = lift(q, t)
    np.testing.assert_array_equal(report.ambiguous, [2])
    np.testing.assert_array_equal(report.gaps, [4])
    assert "ambiguous" in report.summary() and "gap" in report.summary()
    np.testing.assert_allclose(report.step_deg, [10, 175, 5, 10], atol=1e-9)


def test_lift_of_antipodal_consecutive_keys_picks_the_identical_rotation():
    q = qt.normalize(np.array([[0.9, 0.1, 0.2, 0.3], [-0.9, -0.1, -0.2, -0.3]]))
    lifted, report = lift(q)
    np.testing.assert_allclose(lifted[1], lifted[0])
    assert list(report.flipped) == [1]
