"""Cost per pose and peak memory of the smoothing fit, from 1,000 to 1,000,000 poses.

    .venv/bin/python benchmarks/bench_smoothing_scale.py [--sizes 1000 10000 100000]
        [--levels 0.5 auto] [--baseline TREE] [--pairs 1] [--stages]

Input: the ``handheld`` scene at 30 Hz with the errors of ``bench_smoothing.py`` (1 deg and
1 cm of noise, 5 % outliers of 10-90 deg and 0.5 m, random quaternion sign flips), built
once per size by this checkout and saved, so that every process fits the same poses. Every
(size, level, implementation) runs in a fresh process: it loads the input (not timed),
times ``camsmooth.fit(traj, smooth=level)`` and reports its peak resident memory
(``ru_maxrss``) and its resident memory just before the fit (what the input and the
imports hold).

``--baseline`` names another source tree of camsmooth (a folder holding ``camsmooth/``,
for example ``git worktree add /tmp/base 11b1d4b``): its processes import camsmooth from
there (``PYTHONPATH``), so both are timed on the same input in the same run. ``--pairs K``
runs K pairs, alternating which goes first, and the table gives each one's min / median /
max seconds, the ratio this / baseline per pair (min / median / max) and the largest
difference between the two fits' keys (rotation in rad, position in m; none when the two
put their keys on different knots).

A whole fit's cost per pose also follows the data: how many Gauss-Newton steps, rejection
rounds and refits it takes, and the neighbour test of :mod:`camsmooth.fitting.outliers`. ``--stages``
adds the cost per pose of the fit's own stages at each size, on the same input (this
checkout only): one Gauss-Newton step of the rotation fit (the mean of 4, robust, level
0.5 s) and one level of the rotation and position cross-validation (the mean of 4 levels,
5 folds each).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from spread import spread  # benchmarks/spread.py

HERE = Path(__file__).resolve().parent


def make_input(n: int, out: str) -> None:
    """The noisy handheld scene of ``n`` poses, saved as ``t``, ``q``, ``p``."""
    sys.path.insert(0, str(HERE))
    from bench_smoothing import make_noisy

    import camsmooth.synth as synth

    scene = synth.make_scene("handheld", fps=30, frames=n, seed=3, n_points=10)
    obs, _, _ = make_noisy(scene.trajectory, seed=4)
    np.savez(out, t=obs.times, q=obs.quaternions, p=obs.positions)


def child(level: str, repeat: int, source: str, out: str) -> None:
    """One measurement, in this (fresh) process; prints one JSON line."""
    import resource
    import warnings

    import camsmooth as cs

    data = np.load(source)
    traj = cs.Trajectory(data["t"], data["q"], data["p"])
    smooth = level if level == "auto" else float(level)
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    best = np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the rejection report: expected, 5 % outliers
        for _ in range(repeat):
            t0 = time.perf_counter()
            path = cs.fit(traj, smooth=smooth)
            best = min(best, time.perf_counter() - t0)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    np.savez(out, q=path.orientation_curve.keys, p=path.position_curve.keys)
    print(json.dumps({"seconds": best, "peak_mb": peak / 1024.0, "before_mb": rss_before / 1024.0,
                      "camsmooth": str(Path(cs.__file__).parent)}))


def stages(n: int, repeat: int) -> dict:
    """Seconds per Gauss-Newton step and per cross-validation level, in this process, with a
    knot on every frame (the default)."""
    sys.path.insert(0, str(HERE))
    from bench_smoothing import make_noisy

    import camsmooth.synth as synth
    from camsmooth.fitting.smoothing import Smoother
    from camsmooth.geometry.lift import lift

    scene = synth.make_scene("handheld", fps=30, frames=n, seed=3, n_points=10)
    obs, _, _ = make_noisy(scene.trajectory, seed=4)
    q, _ = lift(obs.quaternions)
    sm = Smoother(obs.times, q, obs.positions, obs.times, "natural")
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


def measure(args: list[str], tree: str | None) -> dict:
    """Run this script's child with ``args`` in a fresh process, camsmooth from ``tree``."""
    env = dict(os.environ)
    if tree:
        env["PYTHONPATH"] = os.pathsep.join([tree] + [x for x in [env.get("PYTHONPATH")] if x])
    r = subprocess.run([sys.executable, __file__, *args], capture_output=True, text=True, env=env)
    if r.returncode != 0:
        raise SystemExit(f"child {args} failed:\n{r.stderr}")
    got = json.loads(r.stdout.strip().splitlines()[-1])
    if tree and not got.get("camsmooth", "").startswith(str(Path(tree).resolve())):
        raise SystemExit(f"the baseline process imported camsmooth from {got.get('camsmooth')}, not {tree}")
    return got


def key_difference(a: str, b: str) -> tuple[float, float] | None:
    """Largest rotation (rad) and position (m) difference between two fits' keys (``None``
    when they have different numbers of keys)."""
    from camsmooth.geometry import quaternion as qt

    x, y = np.load(a), np.load(b)
    if x["q"].shape != y["q"].shape:
        return None
    return float(qt.angle(x["q"], y["q"]).max()), float(np.abs(x["p"] - y["p"]).max())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000, 100_000])
    ap.add_argument("--levels", nargs="*", default=["0.5", "auto"], help="none: --stages only")
    ap.add_argument("--baseline", help="another camsmooth source tree (a folder holding camsmooth/)")
    ap.add_argument("--pairs", type=int, default=1, help="alternating runs of each implementation")
    ap.add_argument("--repeat", type=int, default=1, help="fits per process (the best counts)")
    ap.add_argument("--stages", action="store_true", help="also time one Gauss-Newton step and one CV level")
    ap.add_argument("--child", nargs=2, metavar=("LEVEL", "INPUT"), help=argparse.SUPPRESS)
    ap.add_argument("--stages-child", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--make-input", nargs=2, metavar=("N", "OUT"), help=argparse.SUPPRESS)
    ap.add_argument("--out", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child[0], args.repeat, args.child[1], args.out)
        return
    if args.make_input:
        make_input(int(args.make_input[0]), args.make_input[1])
        return
    if args.stages_child:
        print(json.dumps(stages(args.stages_child, args.repeat)))
        return
    if args.baseline and not (Path(args.baseline) / "camsmooth" / "__init__.py").is_file():
        raise SystemExit(f"--baseline {args.baseline}: no camsmooth/__init__.py there")
    impls = [("this", None)] + ([("baseline", str(Path(args.baseline).resolve()))] if args.baseline else [])
    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for n in args.sizes:
            source = f"{tmp}/input-{n}.npz"
            # in a process of its own: a child inherits its parent's peak memory at fork
            subprocess.run([sys.executable, __file__, "--make-input", str(n), source], check=True)
            for level in args.levels:
                got = run_pairs(impls, n, level, source, args.pairs, args.repeat, tmp)
                last = {name: runs[-1]["keys"] for name, runs in got.items()}
                diff = key_difference(last["this"], last["baseline"]) if args.baseline else None
                rows.append((n, level, got, diff))
        if rows:
            print_fits(rows, args.baseline is not None)
    if args.stages:
        print_stages(args.sizes, max(args.repeat, 2))


def run_pairs(impls: list[tuple[str, str | None]], n: int, level: str, source: str, pairs: int,
              repeat: int, tmp: str) -> dict[str, list[dict]]:
    """``pairs`` measurements of each implementation, alternating which goes first."""
    got: dict[str, list[dict]] = {name: [] for name, _ in impls}
    for k in range(pairs):
        for name, tree in impls if k % 2 == 0 else impls[::-1]:
            out = f"{tmp}/{name}-{n}-{level}.npz"
            m = measure(["--child", level, source, "--repeat", str(repeat), "--out", out], tree)
            m["keys"] = out
            got[name].append(m)
            print(f"{n} {level} {name}: {m['seconds']:.2f} s, {m['peak_mb']:.0f} MB", file=sys.stderr)
    return got


def print_fits(rows: list, baseline: bool) -> None:
    print("| poses | level | fit s | us / pose | peak RSS MB | RSS before fit MB |"
          + (" baseline s | baseline peak MB | this / baseline | key diff rad / m |" if baseline else ""))
    print("|---:|---|---:|---:|---:|---:|" + ("---:|---:|---:|---|" if baseline else ""))
    for n, level, got, diff in rows:
        this = got["this"]
        secs = [m["seconds"] for m in this]
        line = (f"| {n:,} | {level} | {spread(secs)} | {1e6 * statistics.median(secs) / n:.0f} | "
                f"{max(m['peak_mb'] for m in this):.0f} | {this[0]['before_mb']:.0f} |")
        if baseline:
            base = got["baseline"]
            ratios = [a["seconds"] / b["seconds"] for a, b in zip(this, base)]
            keys = "different knots" if diff is None else f"{diff[0]:.1e} / {diff[1]:.1e}"
            line += (f" {spread([m['seconds'] for m in base])} | {max(m['peak_mb'] for m in base):.0f} | "
                     f"{spread(ratios)}x | {keys} |")
        print(line)
    for level in dict.fromkeys(lv for _, lv, _, _ in rows):
        per = {n: statistics.median(m["seconds"] for m in got["this"]) / n
               for n, lv, got, _ in rows if lv == level}
        ref = min((n for n in per if n >= 10_000), default=min(per))
        top = max(per)
        print(f"\nlevel {level}: cost per pose at {top:,} poses / at {ref:,}: {per[top] / per[ref]:.2f}")


def print_stages(sizes: list[int], repeat: int) -> None:
    print("\n| poses | GN step us / pose | CV level us / pose |")
    print("|---:|---:|---:|")
    for n in sizes:
        m = measure(["--stages-child", str(n), "--repeat", str(repeat)], None)
        print(f"| {n:,} | {1e6 * m['step'] / n:.2f} | {1e6 * m['level'] / n:.2f} |")


if __name__ == "__main__":
    main()
