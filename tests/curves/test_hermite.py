"""Position curves: interpolation, C1, end conditions, PCHIP against scipy."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

from camsmooth.curves.hermite import HermiteCurve
from camsmooth.errors import CamsmoothError


@st.composite
def samples(draw, min_n=2):
    n = draw(st.integers(min_n, 10))
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    return np.cumsum(rng.uniform(0.1, 3.0, n)), rng.normal(size=(n, 3)) * 5


@settings(max_examples=50)
@given(samples(), st.sampled_from(["natural", "clamped"]), st.sampled_from(["bessel", "pchip"]))
def test_interpolates_and_is_c1(data, end, kind):
    t, p = data
    c = HermiteCurve(t, p, end, kind)
    np.testing.assert_allclose(c(t), p, atol=1e-12)
    # Velocity at each interior key from the left segment (u = 1) and the right one (u = 0).
    k = c.coefficients
    h = np.diff(t)[:, None]
    left = (k[:-1, 1] + 2 * k[:-1, 2] + 3 * k[:-1, 3]) / h[:-1]
    right = k[1:, 1] / h[1:]
    if len(t) > 2:
        np.testing.assert_allclose(left, right, atol=1e-9 * (1 + np.abs(right).max()))


@settings(max_examples=50)
@given(samples(min_n=3))
def test_pchip_matches_scipy(data):
    t, p = data
    x = np.linspace(t[0], t[-1], 333)
    ref = PchipInterpolator(t, p)
    c = HermiteCurve(t, p, "natural", "pchip")
    scale = 1 + np.abs(p).max()
    np.testing.assert_allclose(c(x), ref(x), atol=1e-12 * scale)
    np.testing.assert_allclose(c.velocity(x), ref(x, 1), atol=1e-10 * scale)


@settings(max_examples=50)
@given(samples(min_n=3))
def test_bessel_tangents_match_the_three_point_parabola(data):
    t, p = data
    c = HermiteCurve(t, p)
    # Interior tangent = slope of the parabola through the three neighbouring keys.
    for i in range(1, len(t) - 1):
        coef = np.polyfit(t[i - 1 : i + 2] - t[i], p[i - 1 : i + 2], 2)
        np.testing.assert_allclose(c.tangents[i], coef[1], rtol=1e-7, atol=1e-7)
    x = np.linspace(t[0], t[-1], 100)
    ref = CubicHermiteSpline(t, p, c.tangents)
    np.testing.assert_allclose(c(x), ref(x), atol=1e-10)
    np.testing.assert_allclose(c.acceleration(x), ref(x, 2), atol=1e-8)
    np.testing.assert_allclose(c.jerk(x), ref(x, 3), atol=1e-7)


def test_end_conditions():
    t = np.array([0.0, 1.0, 2.5, 3.0])
    p = np.array([[0, 0, 0], [1, 2, 0], [2, 0, 1], [4, 1, 1.0]])
    nat = HermiteCurve(t, p, "natural")
    np.testing.assert_allclose(nat.acceleration(t[[0, -1]]), 0.0, atol=1e-12)
    cl = HermiteCurve(t, p, "clamped")
    np.testing.assert_allclose(cl.velocity(t[[0, -1]]), 0.0, atol=1e-14)
    loop = np.vstack([p[:3], p[:1]])
    c = HermiteCurve(t, loop, "closed")
    np.testing.assert_allclose(c.velocity(t[:1]), c.velocity(t[-1:]), atol=1e-12)


def test_pchip_does_not_overshoot_between_close_keys():
    t = np.array([0.0, 1.0, 1.05, 2.0, 3.0])
    p = np.c_[[0.0, 1.0, 1.0, 0.0, 0.0], np.zeros(5), np.zeros(5)]
    x = np.linspace(0, 3, 3001)
    assert HermiteCurve(t, p, tangents="pchip")(x)[:, 0].max() <= 1.0 + 1e-12
    assert HermiteCurve(t, p)(x)[:, 0].max() > 1.0  # Bessel does overshoot here


def test_bad_input():
    with pytest.raises(CamsmoothError, match="at least 2"):
        HermiteCurve([0.0], [[0.0, 0, 0]])
    with pytest.raises(CamsmoothError, match="tangents"):
        HermiteCurve([0.0, 1.0], np.zeros((2, 3)), tangents="cubic")
    with pytest.raises(CamsmoothError, match="repeat the first"):
        HermiteCurve([0.0, 1.0, 2.0], [[0.0, 0, 0], [1, 0, 0], [2, 0, 0]], "closed")
