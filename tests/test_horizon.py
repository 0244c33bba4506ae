"""Level horizon: roll removed about the viewing direction, checked with scipy rotations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from camsmooth import CamsmoothError, Trajectory
from camsmooth.horizon import estimate_up, level_horizon, level_orientations, roll_angles
from camsmooth.io.colmap import read_colmap

UP = np.array([0.0, 0.0, 1.0])


def cameras(yaw, pitch, roll):
    """R_wc of OpenCV cameras in a z-up world, built by hand: forward from yaw/pitch,
    right = forward x up, down = forward x right, then roll about the camera's +z."""
    yaw, pitch, roll = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (yaw, pitch, roll))
    f = np.column_stack([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw),
                         np.sin(pitch)])
    right = np.cross(f, UP)
    right /= np.linalg.norm(right, axis=1, keepdims=True)
    down = np.cross(f, right)
    R = np.stack([right, down, f], axis=2)
    return R @ Rotation.from_euler("z", roll[:, None]).as_matrix()


def quats(R):
    return Rotation.from_matrix(R).as_quat()[:, [3, 0, 1, 2]]


def mats(q):
    return Rotation.from_quat(np.asarray(q)[:, [1, 2, 3, 0]]).as_matrix()


angles = st.lists(st.tuples(st.floats(-math.pi, math.pi), st.floats(-1.4, 1.4),
                            st.floats(-3.0, 3.0)), min_size=1, max_size=20)


@settings(max_examples=60, deadline=None)
@given(angles)
def test_roll_removed_exactly(abc):
    yaw, pitch, roll = np.array(abc).T
    q = quats(cameras(yaw, pitch, roll))
    np.testing.assert_allclose(roll_angles(q, UP), roll, atol=1e-9)
    level, undefined = level_orientations(q, UP)
    assert not undefined.any()
    np.testing.assert_allclose(mats(level), cameras(yaw, pitch, 0.0), atol=1e-9)
    assert (np.sum(level * q, axis=1) >= 0).all()  # hemisphere of the input kept


@settings(max_examples=40, deadline=None)
@given(angles, st.integers(0, 10**6))
def test_invariant_to_world_rotation(abc, seed):
    yaw, pitch, roll = np.array(abc).T
    R = cameras(yaw, pitch, roll)
    G = Rotation.random(random_state=seed).as_matrix()
    a, _ = level_orientations(quats(R), UP)
    b, _ = level_orientations(quats(G @ R), G @ UP)
    np.testing.assert_allclose(mats(b), G @ mats(a), atol=1e-9)


def test_viewing_direction_kept_and_x_horizontal():
    rng = np.random.default_rng(0)
    q = Rotation.random(200, random_state=1).as_quat()[:, [3, 0, 1, 2]]
    up = rng.normal(size=3)
    up /= np.linalg.norm(up)
    level, undefined = level_orientations(q, up)
    R0, R1 = mats(q), mats(level)
    ok = ~undefined
    np.testing.assert_allclose(R1[ok, :, 2], R0[ok, :, 2], atol=1e-12)
    np.testing.assert_allclose(R1[ok, :, 0] @ up, 0.0, atol=1e-12)
    assert (R1[ok, :, 1] @ up < 0).all()


def test_vertical_view_left_alone():
    R = np.array([[[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]]])  # looking straight down
    q = quats(R)
    level, undefined = level_orientations(q, UP)
    assert undefined.tolist() == [True]
    np.testing.assert_allclose(level, q)
    t = level_horizon(Trajectory([0.0], q, [[0.0, 0, 0]]), UP)
    assert t.metadata["level_horizon"]["undefined"] == 1


def test_estimated_up_and_trajectory():
    rng = np.random.default_rng(2)
    n = 100
    R = cameras(rng.uniform(-3, 3, n), rng.uniform(-0.3, 0.3, n), rng.normal(0, 0.05, n))
    true_up = Rotation.random(random_state=4).as_matrix()
    R = true_up @ R  # the world's up is now true_up @ z
    traj = Trajectory(np.arange(n), quats(R), rng.normal(size=(n, 3)))
    up = estimate_up(traj.quaternions)
    assert math.degrees(math.acos(np.clip(up @ true_up[:, 2], -1, 1))) < 2.0
    out = level_horizon(traj)
    info = out.metadata["level_horizon"]
    assert info["up_estimated"] and info["undefined"] == 0
    np.testing.assert_allclose(roll_angles(out.quaternions, info["up"]), 0.0, atol=1e-9)
    np.testing.assert_array_equal(out.positions, traj.positions)
    with pytest.raises(CamsmoothError, match="--up"):
        estimate_up(quats(cameras(np.zeros(8), np.zeros(8), np.linspace(0, 2 * np.pi, 8,
                                                                         endpoint=False))))
    with pytest.raises(CamsmoothError, match="non-zero"):
        level_horizon(traj, up=[0, 0, 0])


@pytest.mark.parametrize("pitch", [-0.6, -0.2, 0.3])
def test_estimated_up_not_biased_by_pitch(pitch):
    """Cameras circling an object, all pitched the same way: the mean of their up axes
    tilts towards the centre; their x axes stay horizontal."""
    rng = np.random.default_rng(5)
    yaw = np.linspace(0, np.pi, 40)  # half an orbit: the mean up would lean sideways
    R = cameras(yaw, np.full(40, pitch), rng.normal(0, 0.02, 40))
    G = Rotation.random(random_state=9).as_matrix()
    up = estimate_up(quats(G @ R))
    assert math.degrees(math.acos(np.clip(up @ (G @ UP), -1, 1))) < 1.5
    mean_up = -(G @ R)[:, :, 1].mean(axis=0)
    mean_up /= np.linalg.norm(mean_up)
    assert math.degrees(math.acos(np.clip(mean_up @ (G @ UP), -1, 1))) > 3 * abs(pitch)


def ns_vertical_up(R: np.ndarray) -> np.ndarray:
    """nerfstudio's orientation_method="vertical" up vector (camera_utils), transcribed to
    numpy. nerfstudio's poses are OpenGL (y up), so its "up" column is our -y. (It needs at
    least 3 cameras: with full_matrices=False, Vh has only 2 rows for 2 cameras.)"""
    up = np.mean(-R[:, :, 1], axis=0)
    up = up / np.linalg.norm(up)
    x_axis_matrix = R[:, :, 0]
    _, S, Vh = np.linalg.svd(x_axis_matrix, full_matrices=False)
    if S[1] > 0.17 * math.sqrt(R.shape[0]):
        up_vertical = Vh[2, :]
        up = up_vertical if np.dot(up_vertical, up) > 0 else -up_vertical
    else:
        up = up - Vh[0, :] * np.dot(up, Vh[0, :])
        up = up / np.linalg.norm(up)
    return up


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10**6), st.integers(3, 60), st.floats(0.0, 3.0), st.floats(0.0, 0.3))
def test_estimated_up_equals_nerfstudio_vertical(seed, n, yaw_spread, roll_noise):
    rng = np.random.default_rng(seed)
    R = cameras(rng.uniform(-yaw_spread, yaw_spread, n), rng.uniform(-0.8, 0.8, n),
                rng.normal(0, roll_noise, n))
    R = Rotation.random(random_state=seed).as_matrix() @ R
    x = R[:, :, 0]
    lam = np.linalg.eigvalsh(x.T @ x / n)
    assume(abs(lam[1] - 0.17**2) > 1e-6)  # not on the branch threshold itself
    np.testing.assert_allclose(estimate_up(quats(R)), ns_vertical_up(R), atol=1e-9)


def test_estimated_up_one_viewing_direction():
    R = cameras(np.zeros(10), np.zeros(10), np.random.default_rng(1).normal(0, 0.05, 10))
    up = estimate_up(quats(R))
    assert math.degrees(math.acos(np.clip(up @ UP, -1, 1))) < 3


def test_real_model_levelled(shared_data):
    traj = read_colmap(shared_data / "colmap/splatam/sparse/0", time_from_name=True)
    out = level_horizon(traj)
    info = out.metadata["level_horizon"]
    assert np.abs(roll_angles(out.quaternions, info["up"])).max() < 1e-9
    before = np.degrees(np.abs(roll_angles(traj.quaternions, info["up"]))).max()
    assert info["max_roll_removed_deg"] == pytest.approx(before)
    z0 = mats(traj.quaternions)[:, :, 2]
    z1 = mats(out.quaternions)[:, :, 2]
    np.testing.assert_allclose(z0, z1, atol=1e-12)
