"""The spherical Bezier curve against the paper's stated properties, a literal transcription
of its section 4, and the `splines` package fed the same control points."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import key_sequences

from camsmooth.curves.sbezier import SphericalBezier, de_casteljau_jet
from camsmooth.errors import CamsmoothError
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt

ENDS = ["natural", "clamped"]


def close(a, b, atol):
    """Same rotations (sign-blind)."""
    assert float(np.max(qt.angle(a, b))) <= atol


# -- the paper, transcribed literally (section 4), scalar loops, slow on purpose -------------


def paper_slerp(p, q, u):
    cos_t = float(np.dot(p, q))
    theta = np.arccos(np.clip(cos_t, -1.0, 1.0))
    if theta < 1e-12:
        return p.copy()
    return (np.sin((1 - u) * theta) * p + np.sin(u * theta) * q) / np.sin(theta)


def paper_double(p, q):
    return 2 * np.dot(p, q) * q - p


def paper_bisect(p, q):
    s = p + q
    return s / np.linalg.norm(s)


def paper_inner_points(q):
    """a_n and b_n for interior keys, truncated to a third of their arcs (4.2, 4.4)."""
    a, b = {}, {}
    for n in range(1, len(q) - 1):
        an = paper_bisect(paper_double(q[n - 1], q[n]), q[n + 1])
        bn = paper_double(an, q[n])
        a[n] = paper_slerp(q[n], an, 1 / 3)
        b[n] = paper_slerp(q[n], bn, 1 / 3)
    return a, b


def paper_curve(q0, a, b, q1, u):
    p = [q0, a, b, q1]
    for _ in range(3):
        p = [paper_slerp(p[i], p[i + 1], u) for i in range(len(p) - 1)]
    return p[0]


@settings(max_examples=40, deadline=None)
@given(key_sequences(min_keys=4, max_keys=8, even=True, max_step_deg=100.0))
def test_even_keys_reduce_exactly_to_the_paper(keys):
    times, q = keys
    curve = SphericalBezier(times, q)
    lq = curve.keys
    a, b = paper_inner_points(lq)
    for n in range(1, len(lq) - 1):
        np.testing.assert_allclose(curve.a[n], a[n], atol=1e-13)
        np.testing.assert_allclose(curve.b[n - 1], b[n], atol=1e-13)
    # Interior segments: the curve itself.
    for n in range(1, len(lq) - 2):
        for u in [0.1, 0.37, 0.5, 0.8]:
            t = times[n] + u * (times[n + 1] - times[n])
            want = paper_curve(lq[n], a[n], b[n + 1], lq[n + 1], u)
            np.testing.assert_allclose(curve(np.array([t]))[0], want, atol=1e-12)


# -- the paper's stated properties ----------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(key_sequences(min_keys=2, max_keys=8, max_step_deg=150.0), st.sampled_from(ENDS))
def test_passes_through_every_key(keys, end):
    times, q = keys
    curve = SphericalBezier(times, q, end)
    close(curve(times), q, 1e-14)


def left_and_right_omega(curve, n):
    """World angular velocity at key n from segment n-1 (u=1) and from segment n (u=0)."""
    out = []
    for seg, u in ((n - 1, 1.0), (n, 0.0)):
        jet = de_casteljau_jet(
            curve.keys[seg : seg + 1],
            curve.a[seg : seg + 1],
            curve.b[seg : seg + 1],
            curve.keys[seg + 1 : seg + 2],
            np.array([u]),
            1,
        )
        h = curve.times[seg + 1] - curve.times[seg]
        dq = jet[1] / h
        out.append(2.0 * qt.multiply(dq, qt.conjugate(jet[0]))[0, 1:])
    return out


@settings(max_examples=60, deadline=None)
@given(key_sequences(min_keys=3, max_keys=8, max_step_deg=150.0), st.sampled_from(ENDS))
def test_angular_velocity_is_continuous_in_seconds_at_uneven_keys(keys, end):
    times, q = keys
    curve = SphericalBezier(times, q, end)
    for n in range(1, len(times) - 1):
        wl, wr = left_and_right_omega(curve, n)
        np.testing.assert_allclose(wl, wr, atol=1e-10 * (1 + np.abs(wl).max()))


def test_uneven_keys_are_not_c1_with_the_paper_construction_used_naively():
    # The reason for the time-aware construction: the paper's (unit-step) control points on
    # uneven times give a velocity jump at the keys. Our curve has none (test above).
    times = np.array([0.0, 1.0, 1.2, 3.0])
    q = rt.quat_from_rotvec(np.array([[0, 0, 0], [0.5, 0, 0], [0.6, 0.3, 0], [0.9, 0.5, 0.2]]))
    curve = SphericalBezier(times, q)
    lq = curve.keys
    a, b = paper_inner_points(lq)
    naive = SphericalBezier(times, q)
    naive.a = np.stack([curve.a[0], a[1], a[2]])
    naive.b = np.stack([b[1], b[2], curve.b[2]])
    wl, wr = left_and_right_omega(naive, 1)
    assert np.abs(wl - wr).max() > 0.1


@settings(max_examples=40, deadline=None)
@given(key_sequences(min_keys=3, max_keys=8, max_step_deg=150.0), st.sampled_from(ENDS))
def test_tangent_to_the_control_arcs_at_the_joins(keys, end):
    times, q = keys
    curve = SphericalBezier(times, q, end)
    for n in range(len(times) - 1):
        sl = slice(n, n + 1)
        j0 = de_casteljau_jet(
            curve.keys[sl], curve.a[sl], curve.b[sl], curve.keys[n + 1 : n + 2], np.array([0.0]), 1
        )
        j1 = de_casteljau_jet(
            curve.keys[sl], curve.a[sl], curve.b[sl], curve.keys[n + 1 : n + 2], np.array([1.0]), 1
        )
        # Leaving q_n along the arc to a_n, three times its length (4.4); arriving from b_{n+1}.
        want0 = 3.0 * qt.multiply(
            curve.keys[n], np.r_[0.0, qt.log(qt.multiply(qt.conjugate(curve.keys[n]), curve.a[n]))]
        )
        want1 = 3.0 * qt.multiply(
            curve.keys[n + 1], np.r_[0.0, qt.log(qt.multiply(qt.conjugate(curve.b[n]), curve.keys[n + 1]))]
        )
        np.testing.assert_allclose(j0[1][0], want0, atol=1e-12)
        np.testing.assert_allclose(j1[1][0], want1, atol=1e-12)


@pytest.mark.parametrize("h", [1.0, 1 / 30, 2.5])
def test_even_keys_on_one_great_arc_rotate_at_constant_speed_about_that_axis(h):
    axis = np.array([0.2, -0.6, 0.77])
    axis /= np.linalg.norm(axis)
    step = np.radians(23.0)
    n = 9
    q0 = qt.normalize(np.array([0.3, 0.5, -0.1, 0.8]))
    keys = qt.multiply(rt.quat_from_axis_angle(np.tile(axis, (n, 1)), step * np.arange(n)), q0)
    times = h * np.arange(n)
    curve = SphericalBezier(times, keys)  # natural ends keep it constant all the way
    t = np.linspace(times[0], times[-1], 2001)
    w = curve.angular_velocity(t)
    np.testing.assert_allclose(w, np.tile(axis * step / h, (len(t), 1)), rtol=0, atol=1e-12 * step / h)


@settings(max_examples=30, deadline=None)
@given(st.integers(3, 8), st.integers(0, 2**31 - 1))
def test_keys_on_one_arc_follow_the_product_formula_of_section_5_2(n, seed):
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angles = np.cumsum(rng.uniform(-1.5, 1.5, n))
    keys = rt.quat_from_axis_angle(np.tile(axis, (n, 1)), angles)
    times = np.cumsum(rng.uniform(0.3, 2.0, n))
    curve = SphericalBezier(times, keys)
    for seg in range(n - 1):
        for u in [0.0, 0.2, 0.5, 0.77, 1.0]:
            w = np.array([(1 - u) ** 3, 3 * (1 - u) ** 2 * u, 3 * (1 - u) * u**2, u**3])
            pts = np.stack([curve.keys[seg], curve.a[seg], curve.b[seg], curve.keys[seg + 1]])
            # All on the great circle cos(phi) + sin(phi) n: commuting factors, so the product
            # of powers is exp of the weighted sum of the (unwrapped, signed) half-angles.
            phi = np.unwrap(np.arctan2(pts[:, 1:] @ axis, pts[:, 0]))
            want = qt.exp((w @ phi) * axis)
            t = times[seg] + u * (times[seg + 1] - times[seg])
            close(curve(np.array([t])), want[None], 1e-12)


@settings(max_examples=40, deadline=None)
@given(
    key_sequences(min_keys=2, max_keys=7, max_step_deg=150.0),
    st.sampled_from(ENDS),
    st.integers(0, 2**31 - 1),
)
def test_motion_does_not_depend_on_the_coordinate_axes(keys, end, seed):
    times, q = keys
    g = qt.normalize(np.random.default_rng(seed).normal(size=4))
    t = np.linspace(times[0], times[-1], 50)
    base = SphericalBezier(times, q, end)(t)
    world = SphericalBezier(times, qt.multiply(g, q), end)(t)  # rotate the world by G
    body = SphericalBezier(times, qt.multiply(q, g), end)(t)  # re-axis the camera by G
    close(world, qt.multiply(g, base), 1e-12)
    close(body, qt.multiply(base, g), 1e-12)


# -- cross-checks with the splines package ----------------------------------------------------


def test_matches_splines_de_casteljau_on_the_same_control_points():
    splines_q = pytest.importorskip("splines.quaternion", reason="splines not installed (dev extra)")
    rng = np.random.default_rng(11)
    times = np.cumsum(rng.uniform(0.3, 2.0, 7))
    q = rt.quat_from_rotvec(np.cumsum(rng.normal(scale=0.5, size=(7, 3)), axis=0))
    curve = SphericalBezier(times, q)

    def uq(x):
        return splines_q.UnitQuaternion.from_unit_xyzw(rt.xyzw_from_quat(x))

    segments = [
        [uq(curve.keys[i]), uq(curve.a[i]), uq(curve.b[i]), uq(curve.keys[i + 1])]
        for i in range(len(times) - 1)
    ]
    ref = splines_q.DeCasteljau(segments, grid=list(times))
    t = np.linspace(times[0], times[-1], 301)
    want = rt.quat_from_xyzw(np.array([r.xyzw for r in ref.evaluate(t)]))
    close(curve(t), want, 1e-12)
    # splines' angular velocity, 2 n log(p1 p0^-1)/dt from the last De Casteljau level, is the
    # exact derivative only at the segment ends (inside it is off by up to ~1e-3 rad/s here,
    # see the central-difference test below): compare there.
    mids = 0.5 * (times[1:] + times[:-1])
    ends = np.sort(np.r_[times[1:-1] + 1e-12, times[1:-1] - 1e-12])
    w_ref = np.array(ref.evaluate(ends, 1))
    np.testing.assert_allclose(curve.angular_velocity(ends), w_ref, atol=1e-9)
    h = 1e-6
    fd = rt.rotvec_from_quat(qt.multiply(curve(mids + h), qt.conjugate(curve(mids - h)))) / (2 * h)
    ours = np.abs(curve.angular_velocity(mids) - fd).max()
    theirs = np.abs(np.array(ref.evaluate(mids, 1)) - fd).max()
    assert ours < 1e-7 < theirs


def test_exact_derivatives_agree_with_central_differences():
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.uniform(0.3, 2.0, 6))
    q = rt.quat_from_rotvec(np.cumsum(rng.normal(scale=0.6, size=(6, 3)), axis=0))
    curve = SphericalBezier(times, q, "clamped")
    t = np.linspace(times[0] + 1e-3, times[-1] - 1e-3, 40)
    t = t[np.min(np.abs(t[:, None] - times[None]), axis=1) > 1e-3]  # away from the knots
    h = 1e-5
    fd_w = rt.rotvec_from_quat(qt.multiply(curve(t + h), qt.conjugate(curve(t - h)))) / (2 * h)
    np.testing.assert_allclose(curve.angular_velocity(t), fd_w, atol=1e-7)
    fd_a = (curve.angular_velocity(t + h) - curve.angular_velocity(t - h)) / (2 * h)
    np.testing.assert_allclose(curve.angular_acceleration(t), fd_a, atol=1e-6)
    fd_j = (curve.angular_acceleration(t + h) - curve.angular_acceleration(t - h)) / (2 * h)
    np.testing.assert_allclose(curve.angular_jerk(t), fd_j, atol=1e-5 * (1 + np.abs(fd_j).max()))


# -- end conditions -------------------------------------------------------------------------


def test_clamped_ends_are_at_rest_and_natural_ends_are_not_accelerating_on_an_arc():
    rng = np.random.default_rng(2)
    times = np.cumsum(rng.uniform(0.5, 1.5, 6))
    q = rt.quat_from_rotvec(np.cumsum(rng.normal(scale=0.4, size=(6, 3)), axis=0))
    clamped = SphericalBezier(times, q, "clamped")
    np.testing.assert_allclose(clamped.angular_velocity(times[[0, -1]]), 0.0, atol=1e-14)
    two = SphericalBezier(times[:2], q[:2], "natural")  # two keys: plain slerp, constant speed
    w = two.angular_velocity(np.linspace(times[0], times[1], 11))
    np.testing.assert_allclose(w, np.tile(w[0], (11, 1)), atol=1e-12)


def test_closed_curve_is_c1_across_the_join():
    n = 7
    ang = np.linspace(0, 2 * np.pi, n)
    q = rt.quat_from_rotvec(np.c_[0.3 * np.sin(ang), 0.2 * np.cos(2 * ang), ang])
    q[-1] = q[0]
    times = np.cumsum(np.r_[0.0, np.random.default_rng(1).uniform(0.5, 1.5, n - 1)])
    curve = SphericalBezier(times, q, "closed")
    w0 = curve.angular_velocity(times[:1])
    wn = curve.angular_velocity(times[-1:])
    np.testing.assert_allclose(w0, wn, atol=1e-12)
    close(curve(times), q, 1e-14)


def test_closed_needs_the_loop_to_close():
    q = rt.quat_from_rotvec(np.array([[0, 0, 0], [0.5, 0, 0], [1.0, 0, 0]]))
    with pytest.raises(CamsmoothError, match="repeat the first"):
        SphericalBezier([0.0, 1.0, 2.0], q, "closed")


# -- bad input ------------------------------------------------------------------------------


def test_bad_input():
    q = rt.quat_from_rotvec(np.array([[0, 0, 0], [0.5, 0, 0], [1.0, 0, 0]]))
    with pytest.raises(CamsmoothError, match="at least 2 keys"):
        SphericalBezier([0.0], q[:1])
    with pytest.raises(CamsmoothError, match="increase"):
        SphericalBezier([0.0, 1.0, 1.0], q)
    with pytest.raises(CamsmoothError, match="end condition"):
        SphericalBezier([0.0, 1.0, 2.0], q, "free")
    with pytest.raises(ValueError):
        SphericalBezier([0.0, 1.0, 2.0], np.zeros((3, 4)))
    curve = SphericalBezier([0.0, 1.0, 2.0], q)
    with pytest.raises(CamsmoothError, match="outside the path"):
        curve(np.array([2.5]))
    close(curve(np.array([5.0]), clamp=True), q[-1:], 1e-14)


def test_antipodal_consecutive_keys_are_the_same_rotation_and_hold_still():
    q = rt.quat_from_rotvec(np.array([[0, 0, 0], [0.5, 0, 0], [0.5, 0, 0], [1.0, 0, 0]]))
    q[2] *= -1
    curve = SphericalBezier([0.0, 1.0, 2.0, 3.0], q)
    t = np.linspace(1.0, 2.0, 21)
    assert float(np.max(qt.angle(curve(t), q[1:2]))) < 0.05  # no spin through 360 degrees
    close(curve(np.array([1.0, 2.0])), q[1:3], 1e-14)


def test_torch_backend_gives_the_same_curve_and_gradients():
    torch = pytest.importorskip("torch", reason="torch not installed (extra 'torch')")
    rng = np.random.default_rng(8)
    times = np.cumsum(rng.uniform(0.3, 2.0, 6))
    q = rt.quat_from_rotvec(np.cumsum(rng.normal(scale=0.5, size=(6, 3)), axis=0))
    t = np.linspace(times[0], times[-1], 40)
    ref = SphericalBezier(times, q)(t)
    qt_ = torch.tensor(q, requires_grad=True)
    got = SphericalBezier(torch.tensor(times), qt_)(torch.tensor(t))
    np.testing.assert_allclose(got.detach().numpy(), ref, atol=1e-12)
    got.sum().backward()
    assert qt_.grad is not None and torch.isfinite(qt_.grad).all()
