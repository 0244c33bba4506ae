"""Time and peak memory of the main stages from 1e3 to 1e6 poses, one fresh process each.

    .venv/bin/python benchmarks/bench_scale.py [--sizes 1000 10000 100000 1000000] [--quick]

Input: a noisy car drive at 100 Hz (tests/strategies.py: 35 deg/s turns, stops; 0.3 deg and
2 cm white noise). Stages, each in its own process so that peak RSS is the stage's own
(it includes the Python interpreter, numpy and the input, about 100 MB):

* ``fit``: ``cs.fit(traj)`` (interpolating every pose) and ``path.sample(traj.times)``;
* ``smooth 0.5``: ``cs.fit(traj, smooth=0.5)`` and sampling at the input's times;
* ``smooth auto``: ``cs.fit(traj, smooth="auto")`` (cross-validated level) and sampling;
* ``constant speed``: the interpolating fit sampled at 3 samples per pose with
  ``constant_speed="both"``, against plain sampling of as many frames (the ratio).

Prints one markdown table: wall seconds, peak RSS in MB and microseconds per pose.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

CHILD = r"""
import json, resource, sys, time
sys.path.insert(0, {tests!r})
import numpy as np
from strategies import car_drive
import camsmooth as cs

n, stage = {n}, {stage!r}


def drive(n):
    times = np.arange(n) * 0.01
    q, p = car_drive(times, seed=1, noise_deg=0.3, noise_m=0.02)
    return cs.Trajectory(times, q, p)


# imports and first calls out of the timing (Python may be compiling modules as it goes)
small = drive(50)
warm = cs.fit(small, smooth=0.5 if "smooth" in stage else None)
warm.sample(small.times, constant_speed="both" if stage == "constant speed" else None)
traj = drive(n)
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = time.perf_counter()
if stage == "fit":
    out = cs.fit(traj).sample(traj.times)
elif stage == "smooth 0.5":
    out = cs.fit(traj, smooth=0.5).sample(traj.times)
elif stage == "smooth auto":
    out = cs.fit(traj, smooth="auto").sample(traj.times)
elif stage == "plain 3x":
    path = cs.fit(traj)
    t0 = time.perf_counter()
    out = path.sample(n=3 * n)
elif stage == "constant speed":
    path = cs.fit(traj)
    t0 = time.perf_counter()
    out = path.sample(n=3 * n, constant_speed="both")
wall = time.perf_counter() - t0
print(json.dumps({{"wall": wall, "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                   "input_mb": base / 1024, "frames": len(out)}}))
"""


def run(n: int, stage: str) -> dict:
    code = CHILD.format(tests=str(HERE.parent / "tests"), n=n, stage=stage)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if done.returncode != 0:
        return {"error": done.stderr.strip().splitlines()[-1] if done.stderr.strip() else "failed"}
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000, 100_000, 1_000_000])
    ap.add_argument("--auto-max", type=int, default=100_000, help="largest size for smooth auto")
    ap.add_argument("--speed-max", type=int, default=100_000, help="largest size for constant speed")
    args = ap.parse_args()
    print("| poses | stage | wall s | us/pose | peak RSS MB |")
    print("|---:|---|---:|---:|---:|")
    for n in args.sizes:
        stages = ["fit", "smooth 0.5"]
        if n <= args.auto_max:
            stages.append("smooth auto")
        if n <= args.speed_max:
            stages += ["plain 3x", "constant speed"]
        plain = None
        for stage in stages:
            r = run(n, stage)
            if "error" in r:
                print(f"| {n:,} | {stage} | {r['error']} | | |")
                continue
            extra = ""
            if stage == "plain 3x":
                plain = r["wall"]
            if stage == "constant speed" and plain:
                extra = f" ({r['wall'] / plain:.1f}x plain)"
            print(f"| {n:,} | {stage} | {r['wall']:.2f}{extra} | {1e6 * r['wall'] / n:.0f} | "
                  f"{r['peak_mb']:.0f} |", flush=True)


if __name__ == "__main__":
    main()
