"""Smoothing accuracy against ground truth: camsmooth, the oracle, and four baselines.

On the synthetic scenes orbit, flythrough and handheld (30 Hz, 600 frames) with rotation
noise 1 deg, position noise 1 cm, 5 % outliers of 10 to 90 deg (and 0.5 m), random
quaternion sign flips; and on a real trajectory not generated here (the SplaTAM COLMAP
model in samples/, 50 frames at about 5 Hz, treated as truth) with the same noise.
Errors are RMSE against the truth at every observed frame; "raw" is the RMSE of the inlier
observations themselves, and ratios are to it. Jerk is the RMS angular jerk of the
estimate sampled at the frame times, over that of the raw observations (divided
differences, camsmooth.evaluation.smoothness). Also times the fit on 10,000 and 100,000 poses.

    .venv/bin/python benchmarks/bench_smoothing.py [--quick]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline, make_smoothing_spline, splev, splprep
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation, RotationSpline

sys.path.insert(0, str(Path(__file__).parent))
from oracle_smoothing import oracle_fit  # noqa: E402

import camsmooth as cs  # noqa: E402
from camsmooth import synth  # noqa: E402
from camsmooth.evaluation import smoothness  # noqa: E402
from camsmooth.geometry import quaternion as qt  # noqa: E402
from camsmooth.geometry import rotations as rt  # noqa: E402
from camsmooth.geometry.lift import lift  # noqa: E402
from camsmooth.synth import noise  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def noise_model(outlier_deg: float) -> noise.NoiseModel:
    return noise.NoiseModel(
        rotation_deg=1.0,
        position_m=0.01,
        outlier_fraction=0.05,
        outlier_rotation_deg=outlier_deg,
        outlier_position_m=0.5,
        sign_flip_fraction=0.5,
    )


def make_noisy(gt: cs.Trajectory, seed: int) -> tuple[cs.Trajectory, np.ndarray, cs.Trajectory]:
    """1 deg / 1 cm noise and sign flips (camsmooth.synth.noise), then 5 % outliers whose rotation
    error is uniform in 10 to 90 degrees (random axes) and position error 0.5 m."""
    base = noise.apply_noise(
        gt, noise.NoiseModel(rotation_deg=1.0, position_m=0.01, sign_flip_fraction=0.5), seed=seed
    )
    rng = np.random.default_rng(seed)
    n = len(gt)
    out = np.zeros(n, bool)
    out[rng.choice(n, size=int(round(0.05 * n)), replace=False)] = True
    q = base.trajectory.quaternions.copy()
    p = base.trajectory.positions.copy()
    k = int(out.sum())
    axes = noise.random_unit_vectors(rng, k)
    ang = np.radians(rng.uniform(10.0, 90.0, k))
    q[out] = qt.multiply(q[out], rt.quat_from_axis_angle(axes, ang))
    p[out] += 0.5 * noise.random_unit_vectors(rng, k)
    obs = cs.Trajectory(gt.times, q, p, cameras=gt.cameras)
    return obs, ~out, gt


def rmse_deg(q, ref):
    return float(np.degrees(np.sqrt(np.mean(qt.angle(q, ref) ** 2))))


def rmse_m(p, ref):
    return float(np.sqrt(np.mean(np.sum((p - ref) ** 2, axis=1))))


# -- baselines ---------------------------------------------------------------------------


def baseline_rotation_spline(obs):
    q, _ = lift(obs.quaternions)
    r = RotationSpline(obs.times, Rotation.from_quat(rt.xyzw_from_quat(q)))
    return rt.quat_from_xyzw(r(obs.times).as_quat()), CubicSpline(obs.times, obs.positions)(obs.times)


def baseline_gaussian(obs, sigma_frames):
    q, _ = lift(obs.quaternions)
    qs = qt.normalize(gaussian_filter1d(q, sigma_frames, axis=0, mode="nearest"))
    return qs, gaussian_filter1d(obs.positions, sigma_frames, axis=0, mode="nearest")


def baseline_smoothing_spline(obs):
    q, _ = lift(obs.quaternions)
    rv = 2.0 * qt.log(q)  # continuous along the lifted chain
    sp = make_smoothing_spline(obs.times, rv, axis=0)
    pp = make_smoothing_spline(obs.times, obs.positions, axis=0)
    return rt.quat_from_rotvec(sp(obs.times)), pp(obs.times)


def baseline_splprep(obs, depth=1.0):
    """NeRF-repo practice: splprep on positions and on look-at points, then look-at rotations."""
    R = obs.rotation_matrices()
    fwd, up = R[:, :, 2], -R[:, :, 1]
    look = obs.positions + depth * fwd
    m = len(obs)
    s = m * 0.01**2 * 3  # the expected residual of 1 cm noise
    tck_p, u = splprep(obs.positions.T, u=obs.times, s=s)
    tck_l, _ = splprep(look.T, u=obs.times, s=m * (0.01**2 + (depth * np.radians(1.0)) ** 2) * 3)
    p = np.array(splev(obs.times, tck_p)).T
    target = np.array(splev(obs.times, tck_l)).T
    z = target - p
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    up_s = gaussian_filter1d(up, 3, axis=0)
    x = np.cross(-up_s, z)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    Rs = np.stack([x, y, z], axis=2)
    return rt.quat_from_matrix(Rs), p


def best_gaussian(obs, gt):
    """The Gaussian filter with the width that is best against the truth (a generous baseline)."""
    best = None
    for s in [1, 2, 3, 5, 8, 12]:
        q, p = baseline_gaussian(obs, s)
        score = rmse_deg(q, gt.quaternions) + 100 * rmse_m(p, gt.positions)
        if best is None or score < best[0]:
            best = (score, q, p)
    return best[1], best[2]


def evaluate(name, obs, inlier, gt):
    raw_r = rmse_deg(obs.quaternions[inlier], gt.quaternions[inlier])
    raw_p = rmse_m(obs.positions[inlier], gt.positions[inlier])
    raw_j = smoothness(obs)["angular_jerk_rms_deg_s3"]
    rows = []

    def add(label, q, p, note=""):
        est = cs.Trajectory(obs.times, q, p)
        er, ep = rmse_deg(q, gt.quaternions), rmse_m(p, gt.positions)
        j = smoothness(est)["angular_jerk_rms_deg_s3"]
        rows.append((name, label, er, er / raw_r, ep, ep / raw_p, j / raw_j, note))

    t0 = time.perf_counter()
    path = cs.fit(obs, smooth="auto")
    dt = time.perf_counter() - t0
    est = path.sample(obs.times)
    sm = path.report.smoothing
    add(
        "camsmooth --smooth auto",
        est.quaternions,
        est.positions,
        f"{dt:.2f} s; levels {sm.rotation_level_s:.2g} s / {sm.position_level_s:.2g} s; "
        f"{len(sm.rejected_frames)} rejected ({(~inlier).sum()} true outliers)",
    )
    orc, oinfo = oracle_fit(obs, inlier, gt)
    add(
        "oracle (true outliers, knots by truth)",
        orc.quaternions,
        orc.positions,
        f"knot every {oinfo['rotation_knot_step']} / {oinfo['position_knot_step']} frames",
    )
    add("scipy RotationSpline through all raw", *baseline_rotation_spline(obs))
    add("Gaussian on lifted quaternions (best width)", *best_gaussian(obs, gt))
    add("scipy make_smoothing_spline on rotvecs", *baseline_smoothing_spline(obs))
    add("splprep positions + look-at points", *baseline_splprep(obs))
    return rows, raw_r, raw_p


def real_truth() -> cs.Trajectory:
    model = REPO / "samples" / "colmap-splatam" / "sparse" / "0"
    traj = cs.read(model, time_from_name=True)
    return cs.Trajectory(traj.times - traj.times[0], traj.quaternions, traj.positions)


def timing(n: int) -> float:
    sc = synth.make_scene("handheld", fps=30, frames=n, seed=3, n_points=10)
    obs, _, _ = make_noisy(sc.trajectory, seed=4)
    t0 = time.perf_counter()
    cs.fit(obs, smooth="auto")
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="skip the 100,000-pose timing")
    args = ap.parse_args()
    all_rows = []
    for i, scene in enumerate(["orbit", "flythrough", "handheld"]):
        gt = synth.make_scene(scene, fps=30, frames=600, seed=1 + i, n_points=10).trajectory
        obs, inlier, gt = make_noisy(gt, seed=10 + i)
        rows, raw_r, raw_p = evaluate(scene, obs, inlier, gt)
        all_rows += rows
        print(f"{scene}: raw inlier RMSE {raw_r:.3f} deg, {raw_p * 100:.3f} cm", file=sys.stderr)
    gt = real_truth()
    obs, inlier, gt = make_noisy(gt, seed=20)
    rows, raw_r, raw_p = evaluate("splatam (real, 50 frames)", obs, inlier, gt)
    all_rows += rows
    print("| data | method | rot RMSE deg | x raw | pos RMSE cm | x raw | jerk x raw | note |")
    print("|---|---|---:|---:|---:|---:|---:|---|")
    for name, label, er, rr, ep, rp, j, note in all_rows:
        print(f"| {name} | {label} | {er:.3f} | {rr:.2f} | {ep * 100:.3f} | {rp:.2f} | {j:.3g} | {note} |")
    t10 = timing(10_000)
    line = f"\nFit time: 10,000 poses {t10:.2f} s"
    if not args.quick:
        t100 = timing(100_000)
        line += f"; 100,000 poses {t100:.2f} s ({t100 / t10:.1f}x)"
    print(line)


if __name__ == "__main__":
    main()
