"""Conversions agree with scipy.spatial.transform to 1e-12, in every Euler sequence."""

import itertools
import warnings

import numpy as np
import pytest
from hypothesis import given
from scipy.spatial.transform import Rotation
from strategies import unit_quaternions

from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt

SEQUENCES = ["".join(a) for a in itertools.product("xyz", repeat=3) if a[0] != a[1] and a[1] != a[2]]
SEQUENCES += [s.upper() for s in SEQUENCES]


def same_rotation(a, b, atol=1e-12):
    d = np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1))
    assert d.max() <= atol, d.max()


def test_twelve_sequences_each_way():
    assert len(SEQUENCES) == 24  # 12 axis sequences, intrinsic and extrinsic


@given(unit_quaternions(20))
def test_matrix_roundtrip_vs_scipy(q):
    ref = Rotation.from_quat(rt.xyzw_from_quat(q)).as_matrix()
    np.testing.assert_allclose(rt.matrix_from_quat(q), ref, atol=1e-12)
    same_rotation(rt.quat_from_matrix(ref), q)


def test_matrix_to_quat_near_half_turns():
    # Rotations by ~180 degrees: w ~ 0, where Appendix I.2's w-branch divides by ~0.
    rng = np.random.default_rng(4)
    axes = rng.normal(size=(500, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    ang = np.pi - rng.uniform(0, 1e-6, 500)
    R = Rotation.from_rotvec(axes * ang[:, None])
    same_rotation(rt.quat_from_matrix(R.as_matrix()), rt.quat_from_xyzw(R.as_quat()), atol=1e-12)


def test_noisy_matrices_are_reorthonormalised_to_the_nearest_rotation():
    rng = np.random.default_rng(5)
    R = Rotation.random(50, random_state=6).as_matrix()
    noisy = R + rng.normal(scale=1e-3, size=R.shape)
    q = rt.quat_from_matrix(noisy)
    got = rt.matrix_from_quat(q)
    # The nearest rotation in Frobenius norm is the polar factor U V^T.
    u, _, vt = np.linalg.svd(noisy)
    np.testing.assert_allclose(got, u @ vt, atol=1e-12)
    # And it is closer to the noisy input than scipy's (Markley) projection, or as close.
    sp = Rotation.from_matrix(noisy).as_matrix()
    assert (np.linalg.norm(got - noisy, axis=(1, 2)) <= np.linalg.norm(sp - noisy, axis=(1, 2)) + 1e-12).all()


def test_reflection_is_projected_to_a_rotation():
    m = np.diag([1.0, 1.0, -1.0])
    q = rt.quat_from_matrix(m)
    assert np.linalg.det(rt.matrix_from_quat(q)) == pytest.approx(1.0)


@given(unit_quaternions(20))
def test_rotvec_and_axis_angle_vs_scipy(q):
    r = Rotation.from_quat(rt.xyzw_from_quat(q))
    np.testing.assert_allclose(rt.rotvec_from_quat(q), r.as_rotvec(), atol=1e-12)
    same_rotation(rt.quat_from_rotvec(r.as_rotvec()), q)
    axis, angle = rt.axis_angle_from_quat(q)
    same_rotation(rt.quat_from_axis_angle(axis, angle), q)


@pytest.mark.parametrize("seq", SEQUENCES)
def test_euler_vs_scipy(seq):
    r = Rotation.random(400, random_state=7)
    q = rt.quat_from_xyzw(r.as_quat())
    np.testing.assert_allclose(rt.euler_from_quat(seq, q), r.as_euler(seq), atol=1e-12)
    angles = r.as_euler(seq)
    same_rotation(
        rt.quat_from_euler(seq, angles), rt.quat_from_xyzw(Rotation.from_euler(seq, angles).as_quat())
    )


@pytest.mark.parametrize("seq", SEQUENCES)
def test_euler_at_gimbal_lock_matches_scipy(seq):
    proper = seq[0].lower() == seq[2].lower()
    mids = [0.0, np.pi] if proper else [np.pi / 2, -np.pi / 2]
    angles = np.array([[0.4, m, -0.3] for m in mids])
    r = Rotation.from_euler(seq, angles)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = r.as_euler(seq)
    got = rt.euler_from_quat(seq, rt.quat_from_xyzw(r.as_quat()))
    np.testing.assert_allclose(got, ref, atol=1e-12)
    same_rotation(rt.quat_from_euler(seq, got), rt.quat_from_xyzw(r.as_quat()))


def test_paper_roll_pitch_yaw_is_intrinsic_zyx():
    # Appendix I.3: q = q_yaw q_pitch q_roll, with its component formulas.
    yaw, pitch, roll = 0.7, -0.4, 1.1
    c = np.cos(np.array([roll, pitch, yaw]) / 2)
    s = np.sin(np.array([roll, pitch, yaw]) / 2)
    paper = np.array(
        [
            c[0] * c[1] * c[2] + s[0] * s[1] * s[2],
            s[0] * c[1] * c[2] - c[0] * s[1] * s[2],
            c[0] * s[1] * c[2] + s[0] * c[1] * s[2],
            c[0] * c[1] * s[2] - s[0] * s[1] * c[2],
        ]
    )
    np.testing.assert_allclose(rt.quat_from_euler("ZYX", [yaw, pitch, roll]), paper, atol=1e-15)


def test_paper_matrix_is_the_transpose_of_ours():
    # Section 2.3 prints the row-vector matrix: M[0,1] = 2xy + 2wz; ours has 2xy - 2wz.
    q = qt.normalize(np.array([0.8, 0.1, -0.3, 0.5]))
    w, x, y, z = q
    paper = np.array(
        [
            [1 - 2 * y * y - 2 * z * z, 2 * x * y + 2 * w * z, 2 * x * z - 2 * w * y],
            [2 * x * y - 2 * w * z, 1 - 2 * x * x - 2 * z * z, 2 * y * z + 2 * w * x],
            [2 * x * z + 2 * w * y, 2 * y * z - 2 * w * x, 1 - 2 * x * x - 2 * y * y],
        ]
    )
    np.testing.assert_allclose(rt.matrix_from_quat(q), paper.T, atol=1e-15)


def test_bad_euler_sequences():
    for bad in ["xxy", "xYz", "abc", "xy"]:
        with pytest.raises(ValueError):
            rt.quat_from_euler(bad, [0.0, 0.0, 0.0])
