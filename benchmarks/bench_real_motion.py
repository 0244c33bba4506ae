"""Smoothing on motion that looks real: does ``--smooth auto`` ever make an estimate worse?

    .venv/bin/python benchmarks/bench_real_motion.py [--seeds 3]

Motions (tests/strategies.py): a car at 10 and 30 Hz (straights at up to 12 m/s, turns of
up to 35 deg/s, stops) and the ``handheld`` scene at 30 Hz, each with SLAM-like errors
(white noise 0.1-0.2 deg / 3-5 mm, a slow random-walk drift, two relocalisation jumps of
0.5-2 deg and 5-20 cm), and the same motions with no error at all. For each, the raw
estimate and ``fit(smooth="auto")`` sampled at its frames are scored against the truth:
APE (absolute, no alignment) and frame-to-frame RPE, rotation and translation, as RMS over
all frames and seeds. Ratios below 1 mean smoothing helped. Also: frames rejected, and for
error-free input the largest deviation from the input (it should be nothing).
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from strategies import car_drive, slam_errors  # noqa: E402  (the tests' realistic motion)

import camsmooth as cs  # noqa: E402
import camsmooth.synth as synth  # noqa: E402
from camsmooth.evaluation import evaluate  # noqa: E402
from camsmooth.geometry import quaternion as qt  # noqa: E402


def truth(kind: str, seed: int) -> cs.Trajectory:
    if kind.startswith("car"):
        hz = 10.0 if "10" in kind else 30.0
        t = np.arange(int(60 * hz)) / hz
        q, p = car_drive(t, seed)
        return cs.Trajectory(t, q, p)
    return synth.make_scene("handheld", fps=30.0, frames=600, seed=seed, n_points=10).trajectory


def estimate(kind: str, gt: cs.Trajectory, seed: int, errors: bool) -> cs.Trajectory:
    if not errors:
        return gt
    extra = {} if kind.startswith("car") else {"rot_deg": 0.2, "pos_m": 0.003}
    q, p = slam_errors(gt.times, gt.quaternions, gt.positions, seed, **extra)
    return cs.Trajectory(gt.times, q, p)


def rms(parts: list[np.ndarray]) -> float:
    a = np.concatenate(parts)
    return float(np.sqrt(np.mean(a * a)))


def cell(col: list[list[np.ndarray]]) -> str:
    raw, fit = rms(col[0]), rms(col[1])
    return f"{raw:.3g} / {fit:.3g} ({fit / raw:.2f}x)" if raw > 0 else f"0 / {fit:.2g}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    a = ap.parse_args()
    print(f"{a.seeds} seeds each; RMS over all frames; camsmooth from {Path(cs.__file__).parent}\n")
    print("| motion | errors | APE rot deg raw / fit | APE pos cm raw / fit | RPE rot deg raw / fit | "
          "RPE pos cm raw / fit | rejected | fit s |")
    print("|---|---|---|---|---|---|---:|---:|")
    for kind in ("car 10 Hz", "car 30 Hz", "handheld 30 Hz"):
        for errors in (True, False):
            cols: dict[str, list[list[np.ndarray]]] = {k: [[], []] for k in ("ar", "ap", "rr", "rp")}
            rejected, frames, spent, dev = 0, 0, 0.0, 0.0
            for seed in range(a.seeds):
                gt = truth(kind, seed)
                est = estimate(kind, gt, seed, errors)
                t0 = time.perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    path = cs.fit(est, smooth="auto")
                smooth = path.sample(est.times)
                spent += time.perf_counter() - t0
                rejected += len(path.report.smoothing.rejected_frames)
                frames += len(est)
                dev = max(dev, float(np.degrees(qt.angle(smooth.quaternions, est.quaternions).max())))
                for i, traj in enumerate((est, smooth)):
                    r = evaluate(traj, gt, with_smoothness=False)
                    cols["ar"][i].append(np.degrees(r.ape_rotation))
                    cols["ap"][i].append(100 * r.ape_translation)
                    cols["rr"][i].append(np.degrees(r.rpe_rotation))
                    cols["rp"][i].append(100 * r.rpe_translation)

            label = "SLAM-like" if errors else f"none (largest change {dev:.2g} deg)"
            c = [cell(cols[k]) for k in ("ar", "ap", "rr", "rp")]
            print(f"| {kind} | {label} | {c[0]} | {c[1]} | {c[2]} | {c[3]} | "
                  f"{rejected} of {frames} | {spent / a.seeds:.2f} |")


if __name__ == "__main__":
    main()
