"""Smoothing that never hurts a real trajectory: real VI-SLAM keyframes, accurate SfM, gaps,
small levels, 4-6 poses, far-away coordinates, and white noise that must still be smoothed.

Real data comes from ``../shared/data`` (skipped with the reason where it is absent) and
from ``samples/``; realistic motion from ``tests/strategies.py``.
"""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import car_drive, slam_errors

import camsmooth as cs
from camsmooth.curves.gaps import gap_segments, monotone_controls
from camsmooth.curves.hermite import HermiteCurve
from camsmooth.curves.sbezier import SphericalBezier
from camsmooth.evaluation import evaluate
from camsmooth.geometry import quaternion as qt

REPO = Path(__file__).resolve().parents[2]
EUROC = REPO.parent / "shared" / "data" / "trajectories" / "euroc-v1_02-vislam"
SPLATAM = REPO / "samples" / "colmap-splatam" / "sparse" / "0"


def _rms(a) -> float:
    return float(np.sqrt(np.mean(np.asarray(a) ** 2)))


def _moves(path: cs.PosePath, traj: cs.Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Per frame: how far the path at the input's times is from the input (deg, m)."""
    s = path.sample(traj.times)
    return (np.degrees(qt.angle(s.quaternions, traj.quaternions)),
            np.linalg.norm(s.positions - traj.positions, axis=1))


def _keyframes_with_gaps(seed: int = 3) -> tuple[cs.Trajectory, cs.Trajectory]:
    """(estimate, truth): a car drive's frames kept at random (a fifth of 30 Hz: irregular
    keyframes), two gaps of 3 and 8 s cut out, 0.05 deg / 2 mm white noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(60 * 30) / 30.0
    keep = (rng.random(len(t)) < 0.2) & ~((t > 15) & (t < 18)) & ~((t > 35) & (t < 43))
    keep[[0, -1]] = True
    t = t[keep]
    q, p = car_drive(t, seed)
    truth = cs.Trajectory(t, q, p)
    noisy = qt.multiply(q, qt.exp(0.5 * np.radians(0.05) * rng.normal(size=(len(t), 3))))
    return cs.Trajectory(t, noisy, p + 0.002 * rng.normal(size=(len(t), 3))), truth


def _orbslam_keyframes(tmp_path: Path) -> Path:
    """A KeyFrameTrajectory.txt as ORB-SLAM writes it for a TUM RGB-D sequence: Unix-second
    stamps with six decimals, 'tx ty tz qx qy qz qw' with 7 significant digits, irregular
    keyframes with gaps (tracking lost), the estimate accurate for its sampling."""
    rng = np.random.default_rng(7)
    t = 1305031102.175304 + np.cumsum(rng.uniform(0.1, 0.6, 157))
    t[80:] += 6.0  # tracking lost for six seconds
    q, p = car_drive(t, 2)
    lines = [f"{s:.6f} {x:.7f} {y:.7f} {z:.7f} {qq[1]:.7f} {qq[2]:.7f} {qq[3]:.7f} {qq[0]:.7f}"
             for s, (x, y, z), qq in zip(t, p, q)]
    f = tmp_path / "KeyFrameTrajectory.txt"
    f.write_text("\n".join(lines) + "\n")
    return f


# -- real data --------------------------------------------------------------------------------


def _euroc(run: int) -> tuple[cs.Trajectory, cs.Trajectory]:
    if not EUROC.is_dir():
        pytest.skip(f"no real VI-SLAM runs: {EUROC} is absent (shared/data is not beside the repository)")
    return cs.read(EUROC / f"stamped_ba_estimate{run}.txt"), cs.read(EUROC / "stamped_groundtruth.txt")


@pytest.mark.parametrize("run", [0, 4, 8])
def test_real_vislam_keyframes_are_never_made_worse(run):
    """EuRoC V1_02, real bundle-adjusted keyframes against Vicon (evo's nearest association,
    SE(3) alignment): APE and RPE (1 frame) of the auto-smoothed path at the keyframes are at
    most those of the raw estimate, nothing warns, and the report says what was held back."""
    est, gt = _euroc(run)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        path = cs.fit(est, smooth="auto")
    fitted = path.sample(est.times).replace(time_origin=est.time_origin)
    raw = evaluate(est.replace(times=est.times), gt, alignment="se3", with_smoothness=False)
    fit = evaluate(fitted.replace(times=est.times), gt, alignment="se3", with_smoothness=False)
    for a, b in ((raw.ape_translation, fit.ape_translation), (raw.ape_rotation, fit.ape_rotation),
                 (raw.rpe_translation, fit.rpe_translation), (raw.rpe_rotation, fit.rpe_rotation)):
        assert _rms(b) <= 1.005 * _rms(a)
    lines = path.report.summary_lines()
    assert any(line.startswith("held back") for line in lines), lines


def test_real_sfm_capture_moves_less_than_half_a_degree():
    """The SplaTAM COLMAP model (accurate SfM at 5 Hz): auto moves no frame more than 0.5 deg
    or 0.5 % of the path's extent."""
    traj = cs.read(SPLATAM)
    path = cs.fit(traj, smooth="auto")
    deg, m = _moves(path, traj)
    extent = float(np.linalg.norm(traj.positions.max(axis=0) - traj.positions.min(axis=0)))
    assert deg.max() <= 0.5 and m.max() <= 0.005 * extent, (deg.max(), m.max() / extent)


def test_orbslam_keyframe_file_comes_back_within_its_rounding(tmp_path):
    """An ORB-SLAM KeyFrameTrajectory.txt (accurate keyframes, irregular, a 6 s gap) through the
    command line with --smooth auto: exit 0, one line saying auto held back, no other
    warning, and the written poses are the input's."""
    src = _orbslam_keyframes(tmp_path)
    out = tmp_path / "smooth.tum"
    done = subprocess.run(
        [sys.executable, "-m", "camsmooth", "fit", str(src), "-o", str(out), "--smooth", "auto"],
        capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr and "warning" not in done.stderr, done.stderr
    assert "held back" in done.stdout + done.stderr
    raw, smooth = cs.read(src), cs.read(out)
    assert np.degrees(qt.angle(raw.quaternions, smooth.quaternions)).max() < 1e-4
    assert np.abs(raw.positions - smooth.positions).max() < 1e-6


# -- synthetic motion that looks real ---------------------------------------------------------


@pytest.mark.parametrize("seed", range(3))
def test_a_sparse_accurate_vehicle_track_comes_back_as_it_was(seed):
    """Sampled every 1.4 s with turns of up to 60 deg between samples and no noise: predicting
    a left-out sample is hard for interpolation too, so a smoother can look better at held-out
    frames while it moves the samples themselves by metres. Auto holds both parts back."""
    from strategies import sparse_vehicle

    track = sparse_vehicle(seed)
    path = cs.fit(track, smooth="auto")
    back = path.sample(track.times)
    assert float(np.abs(back.positions - track.positions).max()) < 1e-6
    assert float(np.degrees(qt.angle(back.quaternions, track.quaternions)).max()) < 1e-6
    sm = path.report.smoothing
    assert sm.rotation_held_back and sm.position_held_back


def test_white_noise_is_still_smoothed():
    """Noisy 30 Hz frames of the handheld scene (1 deg, 1 cm): auto smooths both parts (no
    holding back) and more than halves the error against the truth."""
    from camsmooth.synth import scenes

    truth = scenes.make_scene("handheld", fps=30.0, frames=300, seed=1, n_points=10).trajectory
    rng = np.random.default_rng(1)
    q = qt.multiply(truth.quaternions, qt.exp(0.5 * np.radians(1.0) * rng.normal(size=(300, 3))))
    noisy = truth.replace(quaternions=q, positions=truth.positions + 0.01 * rng.normal(size=(300, 3)))
    path = cs.fit(noisy, smooth="auto")
    rep = path.report.smoothing
    assert not rep.rotation_held_back and not rep.position_held_back
    s = path.sample(truth.times)
    assert _rms(qt.angle(s.quaternions, truth.quaternions)) < 0.5 * _rms(qt.angle(q, truth.quaternions))
    assert _rms(s.positions - truth.positions) < 0.5 * _rms(noisy.positions - truth.positions)


def test_slam_estimate_with_drift_and_jumps_is_not_made_worse():
    """A car at 10 Hz with SLAM-like errors (white noise, drift, relocalisation jumps): APE and
    RPE of the auto path at most the raw estimate's."""
    t = np.arange(600) / 10.0
    q, p = car_drive(t, 5)
    qe, pe = slam_errors(t, q, p, 5)
    truth, est = cs.Trajectory(t, q, p), cs.Trajectory(t, qe, pe)
    fitted = cs.fit(est, smooth="auto").sample(t)
    raw, fit = evaluate(est, truth), evaluate(fitted, truth)
    for a, b in ((raw.ape_translation, fit.ape_translation), (raw.ape_rotation, fit.ape_rotation),
                 (raw.rpe_translation, fit.rpe_translation), (raw.rpe_rotation, fit.rpe_rotation)):
        assert _rms(b) <= 1.005 * _rms(a)


def test_level_sweep_on_keyframes_with_gaps_is_continuous():
    """Irregular keyframes with two gaps: level 0 reproduces every frame (1e-9 rad); every
    level up to auto moves no frame more than auto's largest move plus 1 deg (no flips), and
    moves grow with the level."""
    est, _ = _keyframes_with_gaps()
    auto_deg, _ = _moves(cs.fit(est, smooth="auto"), est)
    zero = cs.fit(est, smooth=0)
    deg0, m0 = _moves(zero, est)
    assert np.radians(deg0.max()) <= 1e-9 and m0.max() <= 1e-9
    largest = []
    for level in (0.02, 0.05, 0.1, 0.2, 0.5):
        deg, _ = _moves(cs.fit(est, smooth=level), est)
        assert deg.max() <= auto_deg.max() + 1.0, (level, deg.max())
        largest.append(deg.max())
    assert all(b >= 0.8 * a for a, b in zip(largest, largest[1:])), largest


def test_a_long_gap_splits_the_fit_and_the_path_stays_between_its_ends():
    """200 Hz frames with a 12 s gap at a 200 deg/s yaw: at small levels no frame flips, and
    inside the gap the path stays on the geodesic and the chord between the gap's ends."""
    t = np.r_[np.arange(400) * 0.005, 14.0 + np.arange(400) * 0.005]
    yaw = np.radians(200.0) * np.r_[t[:400], t[400:] - 12.0]
    q = np.c_[np.cos(yaw / 2), 0 * t, 0 * t, np.sin(yaw / 2)]
    p = np.c_[np.cos(yaw), np.sin(yaw), 0 * t]
    traj = cs.Trajectory(t, q, p)
    for level in (0, 0.05, 0.1):
        path = cs.fit(traj, smooth=level)
        deg, _ = _moves(path, traj)
        assert deg.max() < 1.0, (level, deg.max())
        assert path.report.smoothing.split_at.tolist() == [400]
    inside = np.linspace(t[399], t[400], 2001)
    s = path.sample(inside)
    ends = float(qt.angle(q[399], q[400]))
    along = qt.angle(s.quaternions, q[399]) + qt.angle(s.quaternions, q[400])
    assert np.abs(along - ends).max() < 1e-6
    chord = np.linalg.norm(p[400] - p[399])
    off = np.linalg.norm(s.positions - p[399], axis=1) + np.linalg.norm(s.positions - p[400], axis=1)
    assert np.abs(off - chord).max() < 1e-6


@pytest.mark.parametrize("n", [4, 5, 6])
def test_four_to_six_poses_smooth(n):
    t = np.arange(n) * 0.2
    q = np.c_[np.cos(0.1 * t), np.zeros(n), np.zeros(n), np.sin(0.1 * t)]
    path = cs.fit(cs.Trajectory(t, q, np.c_[t, t * t, 0 * t]), smooth="auto")
    assert len(path.sample(t)) == n


def test_three_poses_is_one_clear_error():
    t = np.arange(3.0)
    with pytest.raises(cs.CamsmoothError, match="at least 4 poses"):
        cs.fit(cs.Trajectory(t, np.tile([1.0, 0, 0, 0], (3, 1)), np.zeros((3, 3))), smooth="auto")


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**16), level=st.sampled_from(["auto", 0.3]))
def test_shifting_times_and_positions_changes_nothing(seed, level):
    """The same track at Unix time and 5e6 m away (UTM) smooths to the same path within
    1e-6 m and 1e-9 rad."""
    rng = np.random.default_rng(seed)
    t = np.sort(rng.choice(30 * 64, 150, replace=False)) / 64.0  # exact at 1.3e9 s too
    q, p = car_drive(t, seed % 7, noise_deg=0.3, noise_m=0.02)
    near = cs.fit(cs.Trajectory(t, q, p), smooth=level).sample(t)
    shift = np.array([5e6, -4e6, 120.0])
    far = cs.fit(cs.Trajectory(t + 1.3e9, q, p + shift), smooth=level).sample(t + 1.3e9)
    assert np.abs(far.positions - shift - near.positions).max() < 1e-6
    assert np.abs(qt.angle(far.quaternions, near.quaternions)).max() < 1e-9


# -- the bridge across a gap ------------------------------------------------------------------


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), gap=st.floats(0.5, 50.0))
def test_gap_bridges_stay_on_the_arc_and_never_turn_back(seed, gap):
    """Keys with one long gap: inside it the orientation runs monotonically along the geodesic
    between the gap's ends and the position along the chord; the keys are still hit."""
    rng = np.random.default_rng(seed)
    t = np.r_[np.arange(6) * 0.1, 0.5 + gap + np.arange(6) * 0.1]
    q = qt.normalize(np.array([1.0, 0, 0, 0]) + 0.3 * np.cumsum(rng.normal(size=(12, 4)), axis=0))
    p = np.cumsum(rng.normal(size=(12, 3)), axis=0)
    breaks = gap_segments(t)
    assert breaks.tolist() == [5]
    rot, pos = SphericalBezier(t, q, "natural", breaks), HermiteCurve(t, p, "natural", breaks=breaks)
    assert np.abs(qt.angle(rot.evaluate(t), q)).max() < 1e-12
    assert np.abs(pos.evaluate(t) - p).max() < 1e-12
    inside = np.linspace(t[5], t[6], 501)
    r = rot.evaluate(inside)
    q0, q1 = rot.keys[5], rot.keys[6]
    from_start = qt.angle(r, q0)
    assert np.abs(from_start + qt.angle(r, q1) - qt.angle(q0, q1)).max() < 1e-9
    assert np.all(np.diff(from_start) >= -1e-12)
    x = pos.evaluate(inside)
    d = np.linalg.norm(x - p[5], axis=1)
    assert np.abs(d + np.linalg.norm(x - p[6], axis=1) - np.linalg.norm(p[6] - p[5])).max() < 1e-9
    assert np.all(np.diff(d) >= -1e-12)


@given(st.floats(-5, 5), st.floats(-5, 5))
def test_monotone_controls_are_ordered(v0, v1):
    s1, s2 = monotone_controls(np.array([v0]), np.array([v1]))
    assert 0.0 <= s1[0] <= s2[0] <= 1.0
