"""Cost per pose and peak memory of the smoothing fit, from 1,000 to 1,000,000 poses.

    .venv/bin/python benchmarks/bench_smoothing_scale.py [--sizes 1000 10000 100000]
        [--levels 0.5 auto] [--baseline OLD_SMOOTHING_PY] [--repeat 1] [--stages]

Input: the ``handheld`` scene at 30 Hz with the errors of ``bench_smoothing.py`` (1 deg and
1 cm of noise, 5 % outliers of 10-90 deg and 0.5 m, random quaternion sign flips). Every
(size, level, implementation) runs in a fresh process: the input is built first (not
timed), then ``camsmooth.fit(traj, smooth=level)`` is timed (the best of ``--repeat``), and
the process reports its peak resident memory (``ru_maxrss``) and its resident memory just
before the fit (what the input and the imports hold).

``--baseline`` names another copy of ``camsmooth/fitting/smoothing.py`` (for example the file before
a change, copied aside): it replaces ``camsmooth.fitting.smoothing`` in its processes, so both are
timed on the same input in the same run, and the table gives the speed-up and the largest
difference between the two fits' keys (rotation in rad, position in m).

A whole fit's cost per pose also follows the data: how many Gauss-Newton steps, rejection
rounds and refits it takes, and the neighbour test of :mod:`camsmooth.fitting.outliers`. ``--stages``
adds the cost per pose of the fit's own stages at each size, on the same input: one
Gauss-Newton step of the rotation fit (the mean of 4, robust, level 0.5 s) and one level of
the rotation and position cross-validation (the mean of 4 levels, 5 folds each).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def child(n: int, level: str, baseline: str | None, repeat: int, out: str) -> None:
    """One measurement, in this (fresh) process; prints one JSON line."""
    import importlib.util
    import resource
    import warnings

    if baseline:  # before anything imports the real one
        spec = importlib.util.spec_from_file_location("camsmooth.fitting.smoothing", baseline)
        module = importlib.util.module_from_spec(spec)
        sys.modules["camsmooth.fitting.smoothing"] = module
        spec.loader.exec_module(module)
    if level == "stages":
        print(json.dumps(stages(n, repeat)))
        return
    sys.path.insert(0, str(HERE))
    from bench_smoothing import make_noisy

    import camsmooth as cs
    import camsmooth.synth as synth

    scene = synth.make_scene("handheld", fps=30, frames=n, seed=3, n_points=10)
    obs, _, _ = make_noisy(scene.trajectory, seed=4)
    smooth = level if level == "auto" else float(level)
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    best = np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the rejection report: expected, 5 % outliers
        for _ in range(repeat):
            t0 = time.perf_counter()
            path = cs.fit(obs, smooth=smooth)
            best = min(best, time.perf_counter() - t0)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    np.savez(out, q=path.orientation_curve.keys, p=path.position_curve.keys)
    print(json.dumps({"seconds": best, "peak_mb": peak / 1024.0, "before_mb": rss_before / 1024.0}))


def stages(n: int, repeat: int) -> dict:
    """Seconds per Gauss-Newton step and per cross-validation level, in this process (the
    ``camsmooth.fitting.smoothing`` that :func:`child` installed)."""
    sys.path.insert(0, str(HERE))
    from bench_smoothing import make_noisy

    import camsmooth.synth as synth
    from camsmooth.fitting.smoothing import Smoother, make_knots
    from camsmooth.geometry.lift import lift

    scene = synth.make_scene("handheld", fps=30, frames=n, seed=3, n_points=10)
    obs, _, _ = make_noisy(scene.trajectory, seed=4)
    q, _ = lift(obs.quaternions)
    sm = Smoother(obs.times, q, obs.positions, make_knots(obs.times, 2), "natural")
    keys0, w = sm.initial_keys(q), np.ones(n)
    taus = np.geomspace(0.1, 5.0, 4)
    step = level = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fit = sm.fit_rotations(0.5, keys0, w, iterations=4, robust=True, tol_rad=0.0)
        t1 = time.perf_counter()
        sm.cv_rotations(taus, fit.keys, w)
        sm.cv_positions(taus, w)
        t2 = time.perf_counter()
        step, level = min(step, (t1 - t0) / 4), min(level, (t2 - t1) / len(taus))
    return {"step": step, "level": level}


def measure(n: int, level: str, baseline: str | None, repeat: int, out: str) -> dict:
    cmd = [sys.executable, __file__, "--child", str(n), level, "--repeat", str(repeat), "--out", out]
    if baseline:
        cmd += ["--baseline", baseline]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"child {n} {level} failed:\n{r.stderr}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def key_difference(a: str, b: str) -> tuple[float, float]:
    """Largest rotation (rad) and position (m) difference between two fits' keys."""
    from camsmooth.geometry import quaternion as qt

    x, y = np.load(a), np.load(b)
    if x["q"].shape != y["q"].shape:
        return np.inf, np.inf
    return float(qt.angle(x["q"], y["q"]).max()), float(np.abs(x["p"] - y["p"]).max())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000, 100_000])
    ap.add_argument("--levels", nargs="*", default=["0.5", "auto"], help="none: --stages only")
    ap.add_argument("--baseline", help="another camsmooth/fitting/smoothing.py to compare against")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--stages", action="store_true", help="also time one Gauss-Newton step and one CV level")
    ap.add_argument("--child", nargs=2, metavar=("N", "LEVEL"), help=argparse.SUPPRESS)
    ap.add_argument("--out", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(int(args.child[0]), args.child[1], args.baseline, args.repeat, args.out)
        return
    impls = [("this", None)] + ([("baseline", str(Path(args.baseline).resolve()))] if args.baseline else [])
    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for level in args.levels:
            for n in args.sizes:
                got = {}
                for name, path in impls:
                    out = f"{tmp}/{name}-{n}-{level}.npz"
                    got[name] = (measure(n, level, path, args.repeat, out), out)
                    print(f"{n} {level} {name}: {got[name][0]}", file=sys.stderr)
                rows.append((n, level, got))
        if rows:
            print_fits(rows, args.baseline is not None)
    if args.stages:
        print_stages(args.sizes, impls, max(args.repeat, 2))


def print_fits(rows: list, baseline: bool) -> None:
    print("| poses | level | fit s | us / pose | peak RSS MB | RSS before fit MB |"
          + (" baseline s | speed-up | key diff rad / m |" if baseline else ""))
    print("|---:|---|---:|---:|---:|---:|" + ("---:|---:|---|" if baseline else ""))
    for n, level, got in rows:
        m = got["this"][0]
        line = (f"| {n:,} | {level} | {m['seconds']:.2f} | {1e6 * m['seconds'] / n:.0f} | "
                f"{m['peak_mb']:.0f} | {m['before_mb']:.0f} |")
        if baseline:
            b = got["baseline"][0]
            dr, dp = key_difference(got["this"][1], got["baseline"][1])
            line += f" {b['seconds']:.2f} | {b['seconds'] / m['seconds']:.2f}x | {dr:.1e} / {dp:.1e} |"
        print(line)
    for level in dict.fromkeys(lv for _, lv, _ in rows):
        per = {n: got["this"][0]["seconds"] / n for n, lv, got in rows if lv == level}
        ref = min((n for n in per if n >= 10_000), default=min(per))
        top = max(per)
        print(f"\nlevel {level}: cost per pose at {top:,} poses / at {ref:,}: {per[top] / per[ref]:.2f}")


def print_stages(sizes: list[int], impls: list[tuple[str, str | None]], repeat: int) -> None:
    baseline = len(impls) > 1
    print("\n| poses | GN step us / pose | CV level us / pose |"
          + (" baseline step | baseline level | speed-up step / level |" if baseline else ""))
    print("|---:|---:|---:|" + ("---:|---:|---|" if baseline else ""))
    for n in sizes:
        got = {name: measure(n, "stages", path, repeat, "") for name, path in impls}
        m = got["this"]
        line = f"| {n:,} | {1e6 * m['step'] / n:.2f} | {1e6 * m['level'] / n:.2f} |"
        if baseline:
            b = got["baseline"]
            line += (f" {1e6 * b['step'] / n:.2f} | {1e6 * b['level'] / n:.2f} | "
                     f"{b['step'] / m['step']:.2f}x / {b['level'] / m['level']:.2f}x |")
        print(line)


if __name__ == "__main__":
    main()
