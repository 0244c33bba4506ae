"""Constant-speed re-timing against plain sampling: time, peak memory, accuracy.

    .venv/bin/python benchmarks/bench_constant_speed.py [--keys 2000 20000] [--modes both]
        [--baseline OLD_arclength.py] [--input FILE ...]

The path: a car drive (tests/strategies.py: straights, turns, stops) at 300 Hz with
SLAM-like errors, fitted without smoothing, so that the speed is noisy and dips often. Each
row runs in a fresh process: ``fit`` then ``sample`` at the input's own times (what
``camsmooth fit`` does), plain or with ``constant_speed``; same path, same number of frames.
Each process first fits and samples a 50-pose drive the same way, so that imports and first
calls (module compilation, where Python writes no bytecode) stay out of the timing. Plain and
constant-speed processes alternate, ``--pairs`` of each per row. Reported: wall seconds of fit
+ sample (min / median / max), the process's peak resident memory (``ru_maxrss``, which
includes the interpreter and the input), and for constant speed the ratios to plain in the
same pair and the largest deviation of the re-timed speed from
constant over all frames (arc per frame by adaptive Gauss-Legendre quadrature of the speed
between frames, split at knots, against the arc the frame should cover).

``--baseline`` runs the constant-speed rows with ``ArcLengthTable`` from another
``arclength.py`` (the version before this one, say) on ``PosePath.speed``, to compare.
``--input`` adds rows for real trajectory files (any format ``camsmooth.read`` takes; the
README uses the EuRoC V1_02 VI-SLAM keyframes of ``../shared/data``), fitted and sampled
the same way; a file that is missing is said and skipped.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from spread import spread  # benchmarks/spread.py

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from arc_reference import frame_arcs  # noqa: E402  (tests/arc_reference.py, the tests' reference)

HZ = 300.0


def noisy_drive(keys: int, seed: int = 0):
    """A :class:`camsmooth.Trajectory` of ``keys`` poses at 300 Hz: a car drive with SLAM-like
    noise, drift and jumps (the tests' realistic motion)."""
    from strategies import car_drive, slam_errors

    import camsmooth as cs

    t = np.arange(keys) / HZ
    q, p = car_drive(t, seed)
    q, p = slam_errors(t, q, p, seed)
    return cs.Trajectory(t, q, p)


def use_baseline(filename: str) -> None:
    """Make ``PosePath.arc_length`` build ``ArcLengthTable`` from ``filename`` on the speeds
    of ``PosePath.speed`` (from the polynomial table), as the version before ``PathSpeed``."""
    import camsmooth.curves.path as cs_path

    spec = importlib.util.spec_from_file_location("camsmooth._baseline_arclength", filename)
    module = importlib.util.module_from_spec(spec)
    module.__package__ = "camsmooth"
    spec.loader.exec_module(module)

    def arc_length(self, mode="both", length_scale=None):
        key = (mode, -1.0 if length_scale is None else float(length_scale))
        if key not in self._arc:
            self._arc[key] = module.ArcLengthTable(np.asarray(self.orientation_curve.times),
                                                   lambda t: self._speed_local(t, mode, length_scale))
        return self._arc[key]

    cs_path.PosePath.arc_length = arc_length


def child(keys: int | str, mode: str | None, baseline: str | None) -> dict:
    """One measurement, in this (fresh) process, on ``keys`` poses of the drive or on the
    trajectory file ``keys``."""
    import warnings

    import camsmooth as cs

    if baseline and mode:
        use_baseline(baseline)
    traj = noisy_drive(keys) if isinstance(keys, int) else cs.read(keys)
    with warnings.catch_warnings():  # imports and first calls out of the timing, as in a warm session
        warnings.simplefilter("ignore")
        small = noisy_drive(50)
        cs.fit(small).sample(small.times, constant_speed=mode)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        path = cs.fit(traj)
        out = path.sample(traj.times, constant_speed=mode)
    wall = time.perf_counter() - t0
    row = {
        "wall_s": wall,
        "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "input_mb": rss0 / 1024,
        "frames": len(out),
    }
    if mode:
        table = path.arc_length(mode)
        local = traj.times - path.clock_offset
        frac = (local - local[0]) / (local[-1] - local[0])
        t = table.time_at(frac * table.length)
        np.testing.assert_allclose(out.positions, path.position(path._clock(t)), atol=1e-9)
        knots = np.asarray(path.orientation_curve.times)
        arcs = frame_arcs(lambda u: path._speed_local(u, mode, None), knots, t)
        row["speed_error"] = float(np.abs(arcs / (np.diff(frac) * table.length) - 1).max())
        row["cells_per_key"] = getattr(table, "cells", float("nan")) / len(traj)
    return row


def run_child(keys: int | str, mode: str | None, baseline: str | None, timeout: float) -> dict:
    cmd = [sys.executable, __file__, "--child", str(keys), mode or "plain"]
    if baseline:
        cmd += ["--baseline", baseline]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return {"failed": f"over {timeout:.0f} s"}
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["?"])[-1]
        return {"failed": last[:60]}
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keys", type=int, nargs="*", default=[2000, 20000])
    ap.add_argument("--modes", nargs="+", default=["rotation", "position", "both"])
    ap.add_argument("--pairs", type=int, default=3, help="alternating (plain, constant speed) runs per row")
    ap.add_argument("--baseline", help="arclength.py whose ArcLengthTable the constant-speed rows use")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per row")
    ap.add_argument("--input", nargs="+", default=[], help="real trajectory files to add rows for")
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        mode = None if a.child[1] == "plain" else a.child[1]
        which = int(a.child[0]) if a.child[0].isdigit() else a.child[0]
        print(json.dumps(child(which, mode, a.baseline)))
        return
    table = "this checkout" if not a.baseline else f"ArcLengthTable from {a.baseline}"
    print(f"noisy car drive at {HZ:g} Hz, fit + sample at the input's times; constant speed: {table}; "
          f"{a.pairs} alternating pairs per row (min / median / max)\n")
    print("| keys | sampling | wall s | plain wall s | time / plain | peak RSS MB | peak / plain | "
          "cells per key | max speed error |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|---:|")
    for name in a.input:
        if not Path(name).is_file():
            print(f"(skipped {name}: no such file)", flush=True)
    inputs = [*a.keys, *(str(Path(n).resolve()) for n in a.input if Path(n).is_file())]
    for keys in inputs:
        label = keys if isinstance(keys, int) else Path(keys).name
        for mode in a.modes:
            runs: list[tuple[dict, dict]] = []
            for k in range(a.pairs):  # alternate who goes first, so load hits both alike
                if k % 2 == 0:
                    plain = run_child(keys, None, None, a.timeout)
                    r = run_child(keys, mode, a.baseline, a.timeout)
                else:
                    r = run_child(keys, mode, a.baseline, a.timeout)
                    plain = run_child(keys, None, None, a.timeout)
                if "failed" in r or "failed" in plain:
                    break
                runs.append((plain, r))
            if len(runs) < a.pairs:
                why = r.get("failed") or plain.get("failed")
                print(f"| {label} | {mode} | failed: {why} | | | | | | |", flush=True)
                continue
            walls = [r["wall_s"] for _, r in runs]
            plains = [p["wall_s"] for p, _ in runs]
            ratios = [r["wall_s"] / p["wall_s"] for p, r in runs]
            peak = max(r["peak_mb"] for _, r in runs)
            plain_peak = max(p["peak_mb"] for p, _ in runs)
            last = runs[-1][1]
            print(f"| {label} | {mode} | {spread(walls, '.3f')} | {spread(plains, '.3f')} | "
                  f"{spread(ratios)} | {peak:.0f} (input {last['input_mb']:.0f}) | {peak / plain_peak:.2f} | "
                  f"{last['cells_per_key']:.2f} | {last['speed_error']:.1e} |", flush=True)


if __name__ == "__main__":
    main()
