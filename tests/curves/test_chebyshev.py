"""The interval numerics shared by the speed and arc-length tables."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from camsmooth.curves.chebyshev import merge_columns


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
