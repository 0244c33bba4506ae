"""The interval numerics shared by the speed and arc-length tables."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import chebyshev as cheb

from camsmooth.curves.chebyshev import clenshaw, clenshaw_with_derivative, merge_columns


@settings(max_examples=200, deadline=None)
@given(st.lists(st.booleans(), min_size=1, max_size=60), st.integers(1, 3), st.floats(-1e9, 1e9))
def test_merge_columns_puts_two_interval_sets_in_order(side, rows, origin):
    # Starts of adjacent intervals, dealt at random to a and b; each keeps a column of numbers.
    lo = origin + np.cumsum(np.r_[0.0, np.random.default_rng(len(side)).uniform(0.5, 2.0, len(side) - 1)])
    cols = np.arange(rows * len(lo), dtype=float).reshape(rows, len(lo))
    in_b = np.array(side)
    got_lo, got_cols = merge_columns(lo[~in_b], cols[:, ~in_b], lo[in_b], cols[:, in_b])
    np.testing.assert_array_equal(got_lo, lo)
    np.testing.assert_array_equal(got_cols, cols)


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 20), st.integers(0, 2**32 - 1))
def test_clenshaw_with_its_derivative_matches_numpy(degree, seed):
    rng = np.random.default_rng(seed)
    c = rng.normal(size=(degree + 1, 7))
    x = rng.uniform(-1.0, 1.0, 7)
    f, df = clenshaw_with_derivative(c, x)
    np.testing.assert_array_equal(f, clenshaw(c, x))
    for m in range(7):
        assert f[m] == pytest.approx(cheb.chebval(x[m], c[:, m]), rel=1e-12, abs=1e-12)
        assert df[m] == pytest.approx(cheb.chebval(x[m], cheb.chebder(c[:, m])), rel=1e-11, abs=1e-11)
