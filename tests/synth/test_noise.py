"""Noise models: each one does what its documented unit says, labels what it did, and
leaves the rest alone. Rotations are checked with scipy, projections with OpenCV."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import camsmooth.synth as synth
from camsmooth.errors import CamsmoothError
from camsmooth.geometry.rotations import xyzw_from_quat
from camsmooth.synth.noise import NoiseModel, apply_noise
from camsmooth.trajectory import Trajectory


def _rot(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(xyzw_from_quat(q))


def _angle_deg(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    return np.degrees((_rot(qa).inv() * _rot(qb)).magnitude())


@pytest.fixture(scope="module")
def gt() -> Trajectory:
    return synth.make_scene("orbit", fps=100, duration=60, n_points=10).trajectory


def test_no_noise_is_identity(gt: Trajectory) -> None:
    n = apply_noise(gt, NoiseModel(), seed=1)
    # (Trajectory renormalises quaternions: equal to the last ulp)
    np.testing.assert_allclose(n.trajectory.quaternions, gt.quaternions, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(n.trajectory.positions, gt.positions)
    np.testing.assert_array_equal(n.trajectory.times, gt.times)
    assert n.summary() == {"frames": len(gt), "kept": len(gt), "dropped": 0, "outliers": 0,
                           "planar_flips": 0, "sign_flips": 0}


def test_rotation_noise_is_isotropic_degrees_per_axis(gt: Trajectory) -> None:
    n = apply_noise(gt, NoiseModel(rotation_deg=2.0), seed=2)
    # noise in the camera frame: R_noisy = R_gt exp(w)
    w = np.degrees((_rot(gt.quaternions).inv() * _rot(n.trajectory.quaternions)).as_rotvec())
    assert np.abs(w.mean(axis=0)).max() < 0.05
    np.testing.assert_allclose(w.std(axis=0), 2.0, rtol=0.03)
    c = np.corrcoef(w.T)
    assert np.abs(c - np.eye(3)).max() < 0.03
    np.testing.assert_array_equal(n.trajectory.positions, gt.positions)


def test_position_noise_metres_per_axis(gt: Trajectory) -> None:
    n = apply_noise(gt, NoiseModel(position_m=0.05), seed=3)
    d = n.trajectory.positions - gt.positions
    np.testing.assert_allclose(d.std(axis=0), 0.05, rtol=0.03)
    assert np.abs(d.mean(axis=0)).max() < 0.002
    assert np.max(_angle_deg(gt.quaternions, n.trajectory.quaternions)) < 1e-6


def test_outliers_have_exactly_the_given_size(gt: Trajectory) -> None:
    m = NoiseModel(outlier_fraction=0.1, outlier_rotation_deg=25.0, outlier_position_m=0.7)
    n = apply_noise(gt, m, seed=4)
    k = n.outliers
    assert k.sum() == round(0.1 * len(gt))
    ang = _angle_deg(gt.quaternions, n.trajectory.quaternions)
    dist = np.linalg.norm(n.trajectory.positions - gt.positions, axis=1)
    np.testing.assert_allclose(ang[k], 25.0, atol=1e-9)
    np.testing.assert_allclose(dist[k], 0.7, atol=1e-12)
    assert ang[~k].max() < 1e-6 and dist[~k].max() == 0


def test_sign_flips_keep_the_rotation(gt: Trajectory) -> None:
    n = apply_noise(gt, NoiseModel(sign_flip_fraction=0.3), seed=5)
    k = n.sign_flips
    assert k.sum() == round(0.3 * len(gt))
    np.testing.assert_allclose(n.trajectory.quaternions[k], -gt.quaternions[k], atol=1e-15)
    np.testing.assert_allclose(n.trajectory.quaternions[~k], gt.quaternions[~k], atol=1e-15)
    np.testing.assert_allclose(_rot(n.trajectory.quaternions).as_matrix(),
                               _rot(gt.quaternions).as_matrix(), atol=1e-12)


def test_planar_flips_keep_the_pivot_in_place() -> None:
    """A flipped camera still sees its target at the principal point (OpenCV projection), at
    the same distance, but is rotated by the flip angle: the planar-pose ambiguity."""
    cv2 = pytest.importorskip("cv2")
    s = synth.make_scene("orbit", fps=10, duration=20, n_points=10)
    m = NoiseModel(planar_flip_fraction=0.2, planar_flip_deg=35.0)
    n = apply_noise(s.trajectory, m, seed=6, pivots=s.targets)
    k = np.flatnonzero(n.planar_flips)
    assert len(k) == round(0.2 * len(s.trajectory))
    cam = s.trajectory.camera
    q_cw, t_cw = n.trajectory.cam_from_world()
    for i in k:
        rvec = _rot(q_cw[i]).as_rotvec()
        uv, _ = cv2.projectPoints(s.targets[i][None], rvec, t_cw[i], cam.K, None)
        np.testing.assert_allclose(uv.ravel(), [cam.cx, cam.cy], atol=1e-6)
    d0 = np.linalg.norm(s.targets - s.trajectory.positions, axis=1)
    d1 = np.linalg.norm(s.targets - n.trajectory.positions, axis=1)
    np.testing.assert_allclose(d1, d0, atol=1e-12)
    ang = _angle_deg(s.trajectory.quaternions, n.trajectory.quaternions)
    np.testing.assert_allclose(ang[k], 35.0, atol=1e-9)
    assert ang[~n.planar_flips].max() < 1e-6


def test_planar_flip_default_pivot_on_the_optical_axis(gt: Trajectory) -> None:
    m = NoiseModel(planar_flip_fraction=0.05, planar_flip_deg=20.0, flip_depth_m=3.0)
    n = apply_noise(gt, m, seed=7)
    k = n.planar_flips
    ahead = gt.positions + 3.0 * _rot(gt.quaternions).apply([0, 0, 1])
    ahead_new = n.trajectory.positions + 3.0 * _rot(n.trajectory.quaternions).apply([0, 0, 1])
    np.testing.assert_allclose(ahead_new[k], ahead[k], atol=1e-9)


def test_time_jitter_seconds_keeps_order(gt: Trajectory) -> None:
    n = apply_noise(gt, NoiseModel(time_jitter_s=0.001), seed=8)  # dt = 10 ms
    off = n.trajectory.times - gt.times
    assert np.all(np.diff(n.trajectory.times) > 0)
    np.testing.assert_allclose(off, n.time_offsets_s)
    np.testing.assert_allclose(off.std(), 0.001, rtol=0.05)
    big = apply_noise(gt, NoiseModel(time_jitter_s=1.0), seed=8)
    assert np.all(np.diff(big.trajectory.times) > 0)
    assert np.abs(big.time_offsets_s).max() <= 0.45 * 0.01 + 1e-12
    np.testing.assert_allclose(big.trajectory.quaternions, gt.quaternions, atol=1e-15)


def test_drops_and_gaps(gt: Trajectory) -> None:
    n = apply_noise(gt, NoiseModel(drop_fraction=0.2, gaps=3, gap_s=2.0), seed=9)
    kept = n.kept
    assert np.array_equal(np.flatnonzero(~n.dropped), kept)
    assert len(n.trajectory) == len(kept)
    np.testing.assert_array_equal(n.trajectory.times, gt.times[kept])
    assert n.dropped.sum() >= round(0.2 * len(gt))
    # three runs of about 2 s without frames
    dt = np.diff(n.trajectory.times)
    assert (dt > 1.9).sum() >= 1 and (dt > 1.0).sum() <= 3
    assert n.trajectory.names == tuple(gt.names[i] for i in kept)


def test_each_noise_draws_its_own_numbers(gt: Trajectory) -> None:
    """Turning one noise on does not change the random numbers of another."""
    a = apply_noise(gt, NoiseModel(position_m=0.1), seed=10)
    b = apply_noise(gt, NoiseModel(position_m=0.1, rotation_deg=3.0, sign_flip_fraction=0.5),
                    seed=10)
    np.testing.assert_array_equal(a.trajectory.positions, b.trajectory.positions)
    c = apply_noise(gt, NoiseModel(position_m=0.1), seed=11)
    assert not np.array_equal(a.trajectory.positions, c.trajectory.positions)


@pytest.mark.parametrize("bad", [dict(rotation_deg=-1), dict(outlier_fraction=1.5),
                                 dict(drop_fraction=1.0), dict(position_m=float("nan"))])
def test_bad_parameters(bad: dict) -> None:
    with pytest.raises(CamsmoothError):
        NoiseModel(**bad)


@settings(max_examples=30, deadline=None)
@given(
    rot=st.floats(0, 10), pos=st.floats(0, 1), out=st.floats(0, 0.5), sign=st.floats(0, 1),
    flip=st.floats(0, 0.5), jit=st.floats(0, 0.1), drop=st.floats(0, 0.9),
    gaps=st.integers(0, 3), seed=st.integers(0, 2**16),
)
def test_any_model_gives_a_valid_labelled_trajectory(rot, pos, out, sign, flip, jit, drop,
                                                     gaps, seed) -> None:  # noqa: ANN001
    s = synth.make_scene("handheld", fps=20, duration=5, n_points=10)
    m = NoiseModel(rotation_deg=rot, position_m=pos, outlier_fraction=out,
                   sign_flip_fraction=sign, planar_flip_fraction=flip, time_jitter_s=jit,
                   drop_fraction=drop, gaps=gaps, gap_s=0.5)
    try:
        n = apply_noise(s.trajectory, m, seed=seed, pivots=s.targets)
    except CamsmoothError as exc:  # only when every frame was dropped
        assert "dropped every frame" in str(exc)
        return
    t = n.trajectory
    assert np.all(np.diff(t.times) > 0)
    assert np.all(np.isfinite(t.quaternions)) and np.all(np.isfinite(t.positions))
    np.testing.assert_allclose(np.linalg.norm(t.quaternions, axis=1), 1.0, atol=1e-12)
    assert len(t) == len(n.kept) == (~n.dropped).sum()
    # sign flips are exactly where the noisy quaternion points away from a sign-free copy
    if rot == 0 and out == 0 and flip == 0:
        dots = np.sum(t.quaternions * s.trajectory.quaternions[n.kept], axis=1)
        np.testing.assert_array_equal(dots < 0, n.sign_flips[n.kept])
