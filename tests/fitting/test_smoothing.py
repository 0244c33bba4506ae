"""Smoothing: accuracy against truth, robustness, the linear algebra, and bad input."""

import numpy as np
import pytest

import camsmooth as cs
from camsmooth.curves.hermite import HermiteCurve
from camsmooth.fitting.smoothing import PenalisedSystem, difference_operator, hermite_basis, level_to_lambda
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt


def truth(n=300, fps=30.0, seed=0):
    """A smooth synthetic flight: a curved route, looking ahead, with gentle roll."""
    t = np.arange(n) / fps
    s = 0.8 * t
    pos = np.c_[3 * np.sin(0.3 * s), 2 * np.cos(0.2 * s), 1.5 + 0.2 * np.sin(0.5 * s)]
    rv = np.c_[0.2 * np.sin(0.7 * t), 0.1 * np.cos(0.4 * t), 0.6 * t]
    return cs.Trajectory(t, rt.quat_from_rotvec(rv), pos)


def noisy(gt, seed=1, outliers=0.05):
    rng = np.random.default_rng(seed)
    n = len(gt)
    noise = rt.quat_from_rotvec(rng.normal(scale=np.radians(1.0), size=(n, 3)))
    q = qt.multiply(gt.quaternions, noise)
    p = gt.positions + rng.normal(scale=0.01, size=(n, 3))
    out = np.zeros(n, bool)
    out[rng.choice(n, int(outliers * n), replace=False)] = True
    k = out.sum()
    ax = rng.normal(size=(k, 3))
    q[out] = qt.multiply(q[out], rt.quat_from_axis_angle(ax, np.radians(rng.uniform(10, 90, k))))
    p[out] += 0.5 * ax / np.linalg.norm(ax, axis=1, keepdims=True)
    q[rng.random(n) < 0.5] *= -1  # sign flips
    return cs.Trajectory(gt.times, q, p), out


def rms(a):
    return float(np.sqrt(np.mean(np.asarray(a) ** 2)))


def test_auto_smoothing_halves_the_error_and_finds_the_outliers():
    gt = truth()
    obs, out = noisy(gt)
    path = cs.fit(obs, smooth="auto")
    est = path.sample(obs.times)
    raw_r = rms(qt.angle(obs.quaternions, gt.quaternions)[~out])
    raw_p = rms(np.linalg.norm(obs.positions - gt.positions, axis=1)[~out])
    assert rms(qt.angle(est.quaternions, gt.quaternions)) < 0.5 * raw_r
    assert rms(np.linalg.norm(est.positions - gt.positions, axis=1)) < 0.5 * raw_p
    rejected = np.zeros(len(obs), bool)
    rejected[path.report.smoothing.rejected_frames] = True
    assert (rejected & out).sum() >= 0.9 * out.sum()  # found them
    assert (rejected & ~out).sum() <= 0.02 * len(obs)  # and little else
    sm = path.report.smoothing
    assert sm.chosen_by == "cross-validation"
    assert 0.7 < sm.rotation_noise_deg < 1.4  # 1 degree per axis was added
    assert 0.007 < sm.position_noise_m < 0.014


def test_sign_flips_do_not_change_the_result():
    gt = truth(150)
    obs, _ = noisy(gt, outliers=0.0)
    flipped = obs.replace(
        quaternions=obs.quaternions * np.where(np.arange(len(obs)) % 3 == 0, -1.0, 1.0)[:, None]
    )
    a = cs.fit(obs, smooth=0.5).sample(obs.times)
    b = cs.fit(flipped, smooth=0.5).sample(obs.times)
    assert float(qt.angle(a.quaternions, b.quaternions).max()) < 1e-9
    np.testing.assert_allclose(a.positions, b.positions, atol=1e-12)


def test_level_is_the_period_of_half_response():
    # Positions: a sinusoid of period tau comes out at about half its amplitude.
    fps, tau = 60.0, 1.0
    t = np.arange(1200) / fps
    y = np.c_[np.sin(2 * np.pi * t / tau), np.zeros_like(t), np.zeros_like(t)]
    q = np.tile(qt.IDENTITY, (len(t), 1))
    path = cs.fit(cs.Trajectory(t, q, y), smooth=tau)
    mid = slice(300, 900)
    amp = np.abs(path.sample(t).positions[mid, 0]).max()
    assert 0.4 < amp < 0.6
    # A slow motion (period 8 tau) passes almost unchanged.
    y2 = y.copy()
    y2[:, 0] = np.sin(2 * np.pi * t / (8 * tau))
    path2 = cs.fit(cs.Trajectory(t, q, y2), smooth=tau)
    assert np.abs(path2.sample(t).positions[mid, 0] - y2[mid, 0]).max() < 0.01


def test_basis_reproduces_the_hermite_curve():
    knots = np.linspace(0.0, 5.0, 11)
    t = np.sort(np.random.default_rng(0).uniform(0, 5, 400))
    P = np.random.default_rng(1).normal(size=(11, 3))
    for end in ("natural", "clamped"):
        basis = hermite_basis(knots, t, end)
        got = np.einsum("nk,nkd->nd", basis.vals, P[basis.cols])
        np.testing.assert_allclose(got, HermiteCurve(knots, P, end).evaluate(t), atol=1e-12)


def test_banded_solve_equals_the_dense_normal_equations():
    rng = np.random.default_rng(2)
    knots = np.linspace(0.0, 3.0, 9)
    t = np.sort(rng.uniform(0, 3, 60))
    y = rng.normal(size=(60, 3))
    w = rng.uniform(0.2, 1.0, 60)
    basis = hermite_basis(knots, t, "natural")
    system = PenalisedSystem(basis, knots, 3)
    lam = level_to_lambda(0.7, 20.0)
    got = system.solve(system.data_matrix(w), system.rhs(w, y), lam)
    B = np.zeros((60, 9))
    for j in range(4):
        np.add.at(B, (np.arange(60), basis.cols[:, j]), basis.vals[:, j])
    cols, coef, hw = difference_operator(knots, 3)
    D = np.zeros((len(cols), 9))
    for j in range(4):
        D[np.arange(len(cols)), cols[:, j]] = coef[:, j]
    A = B.T @ (w[:, None] * B) + lam * D.T @ (hw[:, None] * D)
    want = np.linalg.solve(A, B.T @ (w[:, None] * y))
    np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-10)


def test_gaps_are_bridged_and_reported():
    gt = truth(300)
    obs, _ = noisy(gt, outliers=0.0)
    keep = np.r_[0:100, 160:300]  # a 2 s hole
    path = cs.fit(obs.select(keep), smooth="auto")
    assert path.report.smoothing.gaps.tolist() == [100]
    inside = np.linspace(obs.times[100], obs.times[159], 50)
    err = np.linalg.norm(path.position(inside) - gt.positions[np.searchsorted(gt.times, inside)], axis=1)
    assert err.max() < 0.2  # the smooth route is bridged, not invented wildly
    assert np.isfinite(path.angular_velocity(inside)).all()


def test_constant_trajectory_stays_put():
    t = np.arange(50) / 10.0
    traj = cs.Trajectory(t, np.tile(qt.IDENTITY, (50, 1)), np.tile([1.0, 2.0, 3.0], (50, 1)))
    path = cs.fit(traj, smooth="auto")
    s = path.sample(n=20)
    np.testing.assert_allclose(s.positions, np.tile([1.0, 2.0, 3.0], (20, 1)), atol=1e-9)
    assert float(qt.angle(s.quaternions, qt.IDENTITY).max()) < 1e-9


def test_keys_every_k_and_auto_keyframes():
    gt = truth(300)
    obs, _ = noisy(gt, outliers=0.0)
    path = cs.fit(obs, smooth=0.5, keys="every:10")
    assert len(path.knots) == 31
    dense = cs.fit(obs, smooth=0.5)
    few = cs.fit(obs, smooth=0.5, keys="auto", tolerance=(0.2, 0.005))
    # (the dense fit keeps the noise the level does not remove; its wiggle sets the count)
    assert len(few.knots) < 0.4 * len(dense.knots)
    t = np.linspace(obs.times[0], obs.times[-1], 3001)
    assert np.degrees(float(qt.angle(few.orientation(t), dense.orientation(t)).max())) <= 0.2 + 1e-9
    assert np.abs(few.position(t) - dense.position(t)).max() <= 0.005 + 1e-9
    kf = few.report.keyframes
    assert dense.report.keyframes is None and path.report.smoothing.knot_step_frames == 10
    assert (kf.keys, kf.candidates, kf.tolerance_deg) == (len(few.knots), len(dense.knots), 0.2)
    assert few.report.keys == len(few.knots) and dense.report.keys == len(dense.knots)
    assert few.report.summary().splitlines()[-1] == (
        f"keyframes: {len(few.knots)} of {len(dense.knots)} keys keep the path within 0.2 deg and 0.005 m"
    )


def test_smoothing_report_lists_the_rejected_frames_read_only_and_as_json():
    import json

    gt = truth()
    obs, out = noisy(gt)
    rep = cs.fit(obs, smooth="auto").report
    sm = rep.smoothing
    assert rep.input_poses == len(obs) and sm.knots == rep.keys
    rejected = sm.rejected_frames
    assert len(rejected) >= 0.9 * out.sum() and np.all(np.diff(rejected) > 0)
    with pytest.raises(ValueError):
        rejected[0] = 1  # the report's arrays cannot be changed
    lines = rep.summary().splitlines()
    assert lines[1].startswith("smoothing (cross-validation): rotation level ")
    assert lines[2] == (f"outliers: {len(rejected)} frames rejected (indices "
                        + ", ".join(str(i) for i in rejected[:10]) + ", ...)")
    d = json.loads(json.dumps(rep.to_dict()))
    assert d["smoothing"]["rejected_frames"] == rejected.tolist()
    assert len(d["smoothing"]["rejected_residuals"]["rotation_deg"]) == len(rejected)
    assert d["smoothing"]["chosen_by"] == "cross-validation" and d["keyframes"] is None


def test_bad_input():
    gt = truth(30)
    with pytest.raises(cs.CamsmoothError, match="at least 4 poses"):
        cs.fit(gt.select([0, 1, 2]), smooth="auto")
    with pytest.raises(cs.CamsmoothError, match="closed"):
        cs.fit(gt, smooth="auto", end="closed")
    with pytest.raises(cs.CamsmoothError, match="level"):
        cs.fit(gt, smooth=-1.0)
    # Every pose an outlier (random rotations): a clear message, not a fit of noise.
    rng = np.random.default_rng(3)
    junk = cs.Trajectory(gt.times, qt.normalize(rng.normal(size=(30, 4))), rng.normal(size=(30, 3)) * 100)
    with pytest.raises(cs.CamsmoothError, match="consistent motion"):
        cs.fit(junk, smooth="auto")


def test_planar_flip_alternatives_are_resolved():
    gt = truth(300)
    obs, _ = noisy(gt, outliers=0.0)
    rng = np.random.default_rng(7)
    # The other planar solution: tilted by 30 degrees and displaced 20 cm, every frame.
    tilt = rt.quat_from_axis_angle(np.array([1.0, 0.0, 0.0]), np.radians(30.0))
    alt_q = qt.multiply(obs.quaternions, tilt)
    alt_p = obs.positions + np.array([0.2, 0.0, 0.0])
    flip = rng.random(len(obs)) < 0.15  # a detector's per-frame choice is wrong here
    primary = cs.Trajectory(
        obs.times,
        np.where(flip[:, None], alt_q, obs.quaternions),
        np.where(flip[:, None], alt_p, obs.positions),
    )
    other = cs.Trajectory(
        obs.times,
        np.where(flip[:, None], obs.quaternions, alt_q),
        np.where(flip[:, None], obs.positions, alt_p),
    )
    path = cs.fit(primary, smooth="auto", alternatives=other)
    chosen = np.zeros(len(obs), bool)
    chosen[path.report.smoothing.alternatives_chosen] = True
    assert (chosen == flip).mean() > 0.98
    clean = cs.fit(obs, smooth="auto").sample(obs.times)
    est = path.sample(obs.times)
    assert rms(qt.angle(est.quaternions, gt.quaternions)) < 1.2 * rms(
        qt.angle(clean.quaternions, gt.quaternions)
    )


def test_camera_frame_positions_remove_rotation_noise_from_tag_relative_centres():
    # A camera 1.5 m from a tag at the origin, looking at it. A single-tag pose measures the
    # tag's position in the camera (t) well and the rotation less well; the centre
    # c = -R^T t then inherits the rotation error times the distance.
    n = 300
    t = np.arange(n) / 30.0
    ang = 0.4 * np.sin(0.5 * t)
    c_true = np.c_[1.5 * np.sin(ang), 0.2 * np.sin(0.3 * t), -1.5 * np.cos(ang)]
    z = -c_true / np.linalg.norm(c_true, axis=1, keepdims=True)  # optical axis towards the tag
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    R_wc = np.stack([x, np.cross(z, x), z], axis=2)
    q_true = rt.quat_from_matrix(R_wc)
    gt = cs.Trajectory(t, q_true, c_true)
    rng = np.random.default_rng(5)
    q_obs = qt.multiply(q_true, rt.quat_from_rotvec(rng.normal(scale=np.radians(0.5), size=(n, 3))))
    t_cw = -qt.rotate(qt.conjugate(q_true), c_true) + rng.normal(scale=0.0005, size=(n, 3))
    obs = cs.Trajectory(t, q_obs, -qt.rotate(q_obs, t_cw))  # centres from the noisy rotation
    err = {}
    for frame in ("world", "camera"):
        est = cs.fit(obs, smooth="auto", position_frame=frame).sample(t)
        err[frame] = rms(np.linalg.norm(est.positions - gt.positions, axis=1))
    raw = rms(np.linalg.norm(obs.positions - gt.positions, axis=1))
    # Both are limited by the smoothed rotation times the distance; the camera frame is at
    # least as good here (on rendered tags it is clearly better: benchmarks/bench_tag_accuracy.py).
    assert err["camera"] <= err["world"] and err["camera"] < 0.35 * raw
    with pytest.raises(cs.CamsmoothError, match="position_frame"):
        cs.fit(obs, smooth="auto", position_frame="tag")
