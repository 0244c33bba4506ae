"""Smoothing on motion that looks real: accurate input comes back as it was, SLAM-like
estimates are never made worse, small levels never invent motion, warnings say what happened.

The motions: the synthetic scenes, a car (straights at up to 12 m/s, turns of up to
35 deg/s, stops; ``strategies.car_drive``) and SLAM-like errors (small white noise, slow drift,
relocalisation jumps; ``strategies.slam_errors``).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import car_drive, slam_errors

import camsmooth as cs
import camsmooth.synth as synth
from camsmooth.evaluation import evaluate
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry.lift import lift


def _rms(a) -> float:
    return float(np.sqrt(np.mean(np.asarray(a) ** 2)))


def _motion_scale(traj: cs.Trajectory) -> tuple[float, float]:
    """RMS angle from the mean orientation (rad) and RMS distance from the mean position (m)."""
    q, _ = lift(traj.quaternions)
    m = q.mean(axis=0)
    m /= np.linalg.norm(m)
    centred = traj.positions - traj.positions.mean(axis=0)
    return _rms(qt.angle(q, m)), float(np.sqrt(np.mean(np.sum(centred**2, axis=1))))


def _car(hz: float, seconds: float = 60.0, seed: int = 4) -> cs.Trajectory:
    t = np.arange(int(seconds * hz)) / hz
    q, p = car_drive(t, seed)
    return cs.Trajectory(t, q, p)


# The synthetic scenes at 30 Hz; handheld at 100 Hz: at 30 Hz its 4.3 and 7.1 Hz hand shake
# (4 to 7 samples a period) cannot be told from noise by its neighbours, and is smoothed.
ACCURATE = [("orbit", 30.0), ("flythrough", 30.0), ("turntable", 30.0), ("gimbal", 30.0),
            ("handheld", 100.0), ("car", 10.0)]


@pytest.mark.parametrize("scene, hz", ACCURATE)
def test_accurate_input_comes_back_as_it_was(scene, hz):
    """Noise-free input through smooth='auto': at most 1 % of frames rejected (ends
    included) and every pose within 1e-3 of the motion's scale of where it was."""
    if scene == "car":
        traj = _car(hz)
    else:
        traj = synth.make_scene(scene, fps=hz, frames=int(10 * hz) + 1, n_points=10).trajectory
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing to warn about either
        path = cs.fit(traj, smooth="auto")
    assert len(path.report.smoothing.rejected_frames) <= 0.01 * len(traj)
    out = path.sample(traj.times)
    rot_scale, pos_scale = _motion_scale(traj)
    assert float(qt.angle(out.quaternions, traj.quaternions).max()) <= 1e-3 * rot_scale
    assert float(np.linalg.norm(out.positions - traj.positions, axis=1).max()) <= 1e-3 * pos_scale


def test_the_synth_orbit_ground_truth_through_the_command(tmp_path, capsys):
    """The reported case: `synth orbit`, then `fit gt.tum --smooth auto`: no frame rejected,
    the ends where they were."""
    from camsmooth.cli.main import main

    assert main(["synth", "orbit", "-o", str(tmp_path / "s"), "--no-colmap"]) == 0
    capsys.readouterr()
    out = tmp_path / "clean.tum"
    assert main(["fit", str(tmp_path / "s" / "gt.tum"), "-o", str(out), "--smooth", "auto"]) == 0
    err = capsys.readouterr().err
    assert "outliers:" not in err and "warning" not in err
    gt, back = cs.read(tmp_path / "s" / "gt.tum"), cs.read(out)
    assert float(np.linalg.norm(back.positions[[0, -1]] - gt.positions[[0, -1]], axis=1).max()) < 1e-3


SLAM = [("car 10 Hz", seed) for seed in range(3)] + [("car 30 Hz", seed) for seed in range(2)] + \
       [("handheld 30 Hz", seed) for seed in range(3)]


@pytest.mark.parametrize("kind, seed", SLAM)
def test_slam_like_estimates_are_never_made_worse(kind, seed):
    """Frame-to-frame RPE (rotation and translation) never above the raw estimate's (a part
    held back gives the input back, to rounding); APE, which the drift dominates and no
    smoother can remove, not above it by more than 0.1 %."""
    if kind.startswith("car"):
        gt = _car(10.0 if "10" in kind else 30.0, seed=seed)
        qe, pe = slam_errors(gt.times, gt.quaternions, gt.positions, seed)
    else:
        gt = synth.make_scene("handheld", fps=30.0, frames=600, seed=seed, n_points=10).trajectory
        qe, pe = slam_errors(gt.times, gt.quaternions, gt.positions, seed, rot_deg=0.2, pos_m=0.003)
    est = cs.Trajectory(gt.times, qe, pe)
    smooth = cs.fit(est, smooth="auto").sample(est.times)
    raw, fit = evaluate(est, gt, with_smoothness=False), evaluate(smooth, gt, with_smoothness=False)
    assert _rms(fit.rpe_rotation) <= (1 + 1e-9) * _rms(raw.rpe_rotation)
    assert _rms(fit.rpe_translation) <= (1 + 1e-9) * _rms(raw.rpe_translation)
    assert _rms(fit.ape_rotation) <= 1.001 * _rms(raw.ape_rotation)
    assert _rms(fit.ape_translation) <= 1.001 * _rms(raw.ape_translation)


def _local_motion(q: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per frame: the larger of the steps to its two neighbours (rad, m)."""
    sr = qt.angle(q[1:], q[:-1])
    sp = np.linalg.norm(np.diff(p, axis=0), axis=1)
    return np.maximum(np.r_[sr, sr[-1]], np.r_[sr[0], sr]), np.maximum(np.r_[sp, sp[-1]], np.r_[sp[0], sp])


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), level=st.sampled_from([0.0, 1e-3, 0.02, 0.05]),
       kind=st.sampled_from(["car", "handheld"]), bursts=st.integers(0, 3))
def test_small_levels_never_leave_a_stretch_free(seed, level, kind, bursts):
    """Level 0 interpolates the kept frames and small levels stay near them: no output pose
    is farther from its input than twice the local motion between neighbouring inputs,
    unless the frame is listed as an outlier with its residual (bursts of consecutive bad
    frames included: they are bridged by the curve through their neighbours)."""
    rng = np.random.default_rng(seed)
    if kind == "car":
        gt = _car(10.0, seconds=30.0, seed=seed)
    else:
        gt = synth.make_scene("handheld", fps=30.0, frames=300, seed=seed, n_points=10).trajectory
    q, p = slam_errors(gt.times, gt.quaternions, gt.positions, seed)
    for _ in range(bursts):  # a few consecutive frames far off, as tracking loss gives
        s0 = int(rng.integers(5, len(q) - 8))
        k = int(rng.integers(1, 4))
        q[s0:s0 + k] = qt.multiply(q[s0:s0 + k], qt.exp(0.5 * np.radians(40) * rng.normal(size=(k, 3))))
        p[s0:s0 + k] += 3.0 * rng.normal(size=(k, 3))
    est = cs.Trajectory(gt.times, q, p)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        path = cs.fit(est, smooth=level)
    out = path.sample(est.times)
    qi, _ = lift(est.quaternions)
    loc_r, loc_p = _local_motion(qi, est.positions)
    listed = np.zeros(len(est), bool)
    listed[path.report.smoothing.rejected_frames] = True
    assert len(path.report.smoothing.rejected_rotation_deg) == listed.sum()
    tol = 1e-9 * (1.0 + np.abs(est.positions).max())
    far = ((qt.angle(out.quaternions, qi) > 2.0 * loc_r + 1e-9)
           | (np.linalg.norm(out.positions - est.positions, axis=1) > 2.0 * loc_p + tol))
    assert not (far & ~listed).any(), np.flatnonzero(far & ~listed)


def test_level_zero_interpolates_the_kept_frames():
    gt = _car(10.0, seconds=20.0)
    q, p = slam_errors(gt.times, gt.quaternions, gt.positions, 1)
    q[50] = qt.multiply(q[50], qt.exp([0.0, 0.4, 0.0]))  # one 46 deg outlier
    est = cs.Trajectory(gt.times, q, p)
    path = cs.fit(est, smooth=0)
    assert path.report.smoothing.rejected_frames.tolist() == [50]
    keep = np.ones(len(est), bool)
    keep[50] = False
    out = path.sample(est.times)
    assert float(qt.angle(out.quaternions[keep], est.quaternions[keep]).max()) < 1e-6
    assert float(np.abs(out.positions[keep] - est.positions[keep]).max()) < 1e-6


def test_many_rejections_and_cut_motion_are_said():
    gt = _car(30.0, seconds=20.0)
    q, p = gt.quaternions.copy(), gt.positions.copy()
    rng = np.random.default_rng(0)
    bad = rng.choice(len(q), 40, replace=False)  # 6.7 % of the frames
    q[bad] = qt.multiply(q[bad], qt.exp(0.5 * np.radians(60) * rng.normal(size=(40, 3))))
    with pytest.warns(UserWarning, match=r"smoothing rejected \d+ of 600 frames .* longest run is frames"):
        cs.fit(cs.Trajectory(gt.times, q, p), smooth="auto")
    # a level far too large for a car's turns: the residuals look like motion, and it says so
    with pytest.warns(UserWarning, match="level 5 s cuts real motion"):
        cs.fit(gt, smooth=5.0)
