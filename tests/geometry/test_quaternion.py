"""Quaternion algebra: identities, and agreement with scipy's rotations."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation
from strategies import unit_quaternions

from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt


def scipy_rot(q):
    return Rotation.from_quat(rt.xyzw_from_quat(q))


@given(unit_quaternions(5), unit_quaternions(5), unit_quaternions(5))
def test_product_associative_and_matches_scipy_composition(p, q, r):
    a = qt.multiply(qt.multiply(p, q), r)
    b = qt.multiply(p, qt.multiply(q, r))
    np.testing.assert_allclose(a, b, atol=1e-14)
    # As rotations, p q applies q first (scipy: p * q).
    ref = (scipy_rot(p) * scipy_rot(q)).as_matrix()
    np.testing.assert_allclose(rt.matrix_from_quat(qt.multiply(p, q)), ref, atol=1e-14)


@given(unit_quaternions(6))
def test_inverse_conjugate_norm(q):
    one = qt.multiply(q, qt.inverse(q))
    np.testing.assert_allclose(one, np.tile(qt.IDENTITY, (len(q), 1)), atol=1e-15)
    np.testing.assert_allclose(qt.inverse(q), qt.conjugate(q), atol=1e-15)
    np.testing.assert_allclose(qt.norm(qt.normalize(3.0 * q)), 1.0, atol=1e-15)


def test_hamilton_units():
    i, j, k = np.eye(4)[1], np.eye(4)[2], np.eye(4)[3]
    np.testing.assert_array_equal(qt.multiply(i, j), k)
    np.testing.assert_array_equal(qt.multiply(j, k), i)
    np.testing.assert_array_equal(qt.multiply(qt.multiply(i, j), k), -qt.IDENTITY)


@given(unit_quaternions(6), st.lists(st.floats(-1, 1), min_size=18, max_size=18))
def test_rotate_matches_scipy(q, v):
    v = np.array(v).reshape(6, 3)
    np.testing.assert_allclose(qt.rotate(q, v), scipy_rot(q).apply(v), atol=1e-14)


@given(unit_quaternions(8))
def test_exp_log_roundtrip(q):
    q = qt.canonical(q)
    np.testing.assert_allclose(qt.exp(qt.log(q)), q, atol=1e-14)


def test_log_tiny_angles_keep_relative_accuracy():
    for a in [1e-3, 1e-8, 1e-14, 1e-200]:
        q = np.array([np.cos(a / 2), np.sin(a / 2), 0.0, 0.0])
        assert qt.log(q)[0] == pytest.approx(a / 2, rel=1e-15)
        assert qt.angle(q, qt.IDENTITY) == pytest.approx(a, rel=1e-15)


@given(unit_quaternions(6), st.floats(-2.0, 2.0))
def test_power_is_repeated_slerp(q, t):
    q = qt.canonical(q)
    p = qt.power(q, np.full(len(q), t))
    ref = scipy_rot(q).as_rotvec() * t
    # compared as rotations: a half-turn's rotation vector is +-pi about its axis, either way
    want = rt.quat_from_xyzw(Rotation.from_rotvec(ref).as_quat())
    np.testing.assert_allclose(qt.angle(p, want), 0.0, atol=1e-12)


@given(unit_quaternions(6), unit_quaternions(6))
def test_angle_matches_scipy_and_is_sign_blind(p, q):
    ref = (scipy_rot(p).inv() * scipy_rot(q)).magnitude()
    np.testing.assert_allclose(qt.angle(p, q), ref, atol=1e-12)
    np.testing.assert_allclose(qt.angle(p, -q), ref, atol=1e-12)


@settings(max_examples=50)
@given(unit_quaternions(4), unit_quaternions(4), st.floats(0.0, 1.0))
def test_slerp_matches_scipy_slerp(p, q, u):
    q = np.where((qt.dot(p, q) < 0)[:, None], -q, q)
    from scipy.spatial.transform import Slerp

    for i in range(len(p)):
        if qt.dot(p[i], q[i]) < 1e-6:
            continue  # a relative half-turn: either way round is as short; no reference
        s = Slerp([0.0, 1.0], scipy_rot(np.stack([p[i], q[i]])))
        ref = s([u]).as_matrix()[0]
        np.testing.assert_allclose(rt.matrix_from_quat(qt.slerp(p[i], q[i], u)), ref, atol=1e-12)


def test_slerp_nearly_equal_inputs_are_exact_to_the_ulp():
    # Two keys 1e-9 rad apart: the straight formula sin(u t)/sin(t) loses ~7 digits here.
    axis = np.array([0.3, -0.5, 0.81])
    axis /= np.linalg.norm(axis)
    p = rt.quat_from_axis_angle(axis, 0.7)
    eps = 1e-9
    q = qt.multiply(p, rt.quat_from_axis_angle(axis, eps))
    for u in [0.0, 0.25, 0.5, 0.9, 1.0]:
        got = qt.slerp(p, q, u)
        want = rt.quat_from_axis_angle(axis, 0.7 + u * eps)
        assert qt.angle(got, want) < 3e-16
        assert abs(qt.norm(got) - 1.0) < 3e-16


def test_slerp_nearly_opposite_inputs_stay_on_the_arc():
    axis = np.array([0.0, 0.6, 0.8])
    p = qt.IDENTITY
    for gap in [1e-3, 1e-6, 1e-9]:
        # q is a rotation of 2*pi - gap: nearly -p on S^3.
        q = rt.quat_from_axis_angle(axis, 2 * np.pi - gap)
        got = qt.slerp(p, q, 0.5)
        want = rt.quat_from_axis_angle(axis, np.pi - gap / 2)
        assert abs(qt.norm(got) - 1.0) < 1e-12
        assert qt.angle(got, want) < 1e-15 / gap + 1e-12  # as good as the arc is defined


def test_slerp_exactly_antipodal_is_a_half_turn_path():
    p = qt.normalize(np.array([0.3, 0.2, -0.5, 0.7]))
    mid = qt.slerp(p, -p, 0.5)
    assert abs(qt.norm(mid) - 1.0) < 1e-15
    assert qt.angle(mid, p) == pytest.approx(np.pi, abs=1e-12)
    np.testing.assert_allclose(qt.slerp(p, -p, 1.0), -p, atol=1e-15)


@settings(max_examples=50)
@given(unit_quaternions(9), unit_quaternions(9), st.lists(st.floats(0.0, 1.0), min_size=9, max_size=9))
def test_slerp_on_component_rows_gives_the_same_values(p, q, u):
    # Nearly equal and nearly opposite pairs too; exactly opposite ones are left to slerp.
    q = np.where((qt.dot(p, q) < 0)[:, None], -q, q)
    q[0] = p[0]
    q[1] = qt.normalize(p[1] + 1e-9)
    q[2] = qt.normalize(-p[2] + np.array([1e-7, -2e-7, 3e-7, 0.0]))
    u = np.array(u)
    opposite = bool(np.any(np.all(p + q == 0, axis=1)))  # (rounding can make q[2] exactly -p[2])
    rows = qt.slerp_rows(np.ascontiguousarray(p.T), np.ascontiguousarray(q.T), u)
    assert (rows is None) == opposite
    if rows is not None:
        np.testing.assert_array_equal(rows.T, qt.slerp(p, q, u))
    q[3] = -p[3]
    assert qt.slerp_rows(np.ascontiguousarray(p.T), np.ascontiguousarray(q.T), u) is None


@given(unit_quaternions(7), unit_quaternions(7))
def test_angle_on_component_rows_gives_the_same_values(p, q):
    q[0], q[1] = -p[0], qt.normalize(p[1] + 1e-9)  # the same rotation, and a tiny angle
    np.testing.assert_array_equal(qt.angle_rows(np.ascontiguousarray(p.T), np.ascontiguousarray(q.T)),
                                  qt.angle(p, q))


def test_bad_inputs_raise():
    with pytest.raises(ValueError):
        qt.normalize(np.zeros(4))
    with pytest.raises(ValueError):
        qt.normalize(np.array([np.nan, 0, 0, 1.0]))
    with pytest.raises(ValueError):
        qt.multiply(np.zeros(3), np.zeros(4))


def test_same_code_runs_on_torch():
    torch = pytest.importorskip("torch", reason="torch not installed (extra 'torch')")
    rng = np.random.default_rng(0)
    p = qt.normalize(rng.normal(size=(7, 4)))
    q = qt.normalize(rng.normal(size=(7, 4)))
    u = rng.uniform(size=7)
    got = qt.slerp(torch.tensor(p), torch.tensor(q), torch.tensor(u)).numpy()
    np.testing.assert_allclose(got, qt.slerp(p, q, u), atol=1e-15)
