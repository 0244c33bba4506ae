"""The interval numerics shared by the speed and arc-length tables."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import chebyshev as cheb

from camsmooth.curves import chebyshev
from camsmooth.curves.chebyshev import clenshaw, clenshaw_with_derivative, leading_columns, merge_columns


@settings(max_examples=300, deadline=None)
@given(st.lists(st.integers(0, 3), min_size=1, max_size=60), st.integers(1, 3), st.floats(-1e9, 1e9),
       st.sampled_from(["none", "exact", "ample"]), st.sampled_from([1, 2, 1024]))
def test_merge_columns_puts_replaced_intervals_in_order(pieces, rows, origin, room, chunk):
    # Adjacent intervals; each 0 in `pieces` stays, each k > 0 is replaced by k parts of it
    # (b). Every interval and part keeps a column of numbers; merged, they must be in order,
    # however many columns are moved at once in place.
    n = len(pieces)
    lo = origin + np.cumsum(np.r_[0.0, np.random.default_rng(n).uniform(0.5, 2.0, n)])
    keep = np.array(pieces) == 0
    lo_b = np.concatenate([lo[i] + (lo[i + 1] - lo[i]) * np.arange(k) / k for i, k in enumerate(pieces)])
    expected_lo = np.sort(np.concatenate([lo[:-1][keep], lo_b]))
    expected = np.arange(rows * len(expected_lo), dtype=float).reshape(rows, -1)
    is_b = np.isin(expected_lo, lo_b)
    extra = {"none": 0, "exact": len(expected_lo) - n, "ample": 3 * n}[room]
    buffer = np.full((rows, n + max(extra, 0)), np.nan)
    buffer[:, :n][:, keep] = expected[:, ~is_b]
    saved, chebyshev._MERGE_CHUNK = chebyshev._MERGE_CHUNK, chunk
    try:
        got_lo, got = merge_columns(buffer, lo[:-1], keep, lo_b, expected[:, is_b])
    finally:
        chebyshev._MERGE_CHUNK = saved
    np.testing.assert_array_equal(got_lo, expected_lo)
    np.testing.assert_array_equal(got, expected)
    assert np.shares_memory(got, buffer) == (buffer.shape[1] >= len(expected_lo))  # in place where it fits
    assert got.flags.c_contiguous


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 5), st.integers(0, 40), st.integers(0, 40), st.sampled_from([1, 3, 1 << 16]))
def test_leading_columns_are_the_first_columns_contiguous_in_place(rows, n, spare, chunk):
    buffer = np.arange(rows * (n + spare), dtype=float).reshape(rows, n + spare)
    expected = buffer[:, :n].copy()
    saved, chebyshev._ROW_CHUNK = chebyshev._ROW_CHUNK, chunk
    try:
        got = leading_columns(buffer, n)
    finally:
        chebyshev._ROW_CHUNK = saved
    np.testing.assert_array_equal(got, expected)
    assert got.flags.c_contiguous and (n == 0 or np.shares_memory(got, buffer))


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
