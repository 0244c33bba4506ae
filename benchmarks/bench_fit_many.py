"""Many trajectories on one machine: ``fit_many`` with 1 and 2 worker processes.

    .venv/bin/python benchmarks/bench_fit_many.py [--trajectories 8] [--poses 3000]

A fleet of noisy car drives (tests/strategies.py: 35 deg/s turns, stops; 0.3 deg / 2 cm
noise) at 10 Hz, each fitted with ``smooth="auto"``. Prints the wall time for each worker
count and the speed-up over one worker, measured in the same run. The fits are independent,
so the speed-up is bounded by the cores and by the workers' start-up (about 0.3 s each).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from strategies import car_drive  # noqa: E402

import camsmooth as cs  # noqa: E402


def fleet(count: int, poses: int) -> list[cs.Trajectory]:
    out = []
    for i in range(count):
        times = np.arange(poses) * 0.1
        q, p = car_drive(times, seed=i, noise_deg=0.3, noise_m=0.02)
        out.append(cs.Trajectory(times, q, p))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trajectories", type=int, default=8)
    ap.add_argument("--poses", type=int, default=3000)
    args = ap.parse_args()
    # the fits' own warnings (residuals that look like motion on the sharpest turns) are not
    # what is measured here; PYTHONWARNINGS reaches the worker processes too
    os.environ["PYTHONWARNINGS"] = "ignore"
    warnings.simplefilter("ignore")
    trajectories = fleet(args.trajectories, args.poses)
    print(f"{args.trajectories} trajectories of {args.poses} poses, smooth='auto', "
          f"{len(os.sched_getaffinity(0))} cores")
    base = None
    for workers in (1, 2):
        t0 = time.perf_counter()
        paths = cs.fit_many(trajectories, workers=workers, smooth="auto")
        wall = time.perf_counter() - t0
        assert len(paths) == len(trajectories)
        base = base or wall
        print(f"  workers={workers}: {wall:6.2f} s   speed-up {base / wall:4.2f}x")


if __name__ == "__main__":
    main()
