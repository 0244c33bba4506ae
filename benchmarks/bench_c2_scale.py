"""Time and peak memory of the C2 orientation curve's construction, up to a million keys,
against scipy's ``RotationSpline`` (also C2) on the same keys.

    .venv/bin/python benchmarks/bench_c2_scale.py [--sizes 10000 100000 1000000] [--end natural]

Keys: a random walk of the angular velocity (about 17 deg/s, turning slowly) sampled at
uneven steps of 20-50 ms, the same for both. Each (size, curve) is built in a fresh process
that reports its seconds and its peak resident memory (``ru_maxrss``) above what the keys and
imports hold; the table gives the ratio camsmooth / scipy of each.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time


def keys(n: int):
    import numpy as np

    from camsmooth.geometry import quaternion as qt

    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.02, 0.05, n))
    w = np.cumsum(rng.normal(scale=0.005, size=(n, 3)), axis=0) + np.array([0.3, 0.1, 0.0])
    steps = qt.exp(0.5 * w * np.diff(t, prepend=t[0])[:, None])
    # the running product of the steps, by doubling (log2 n vectorised products)
    q = steps.copy()
    shift = 1
    while shift < n:
        q[shift:] = qt.multiply(q[:-shift], q[shift:])
        shift *= 2
    return t, q


def child(n: int, curve: str, end: str) -> None:
    import resource

    t, q = keys(n)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    if curve == "camsmooth":
        from camsmooth.curves.c2 import C2SphericalBezier

        C2SphericalBezier(t, q, end)
    else:
        from scipy.spatial.transform import Rotation, RotationSpline

        RotationSpline(t, Rotation.from_quat(q[:, [1, 2, 3, 0]]))
    seconds = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"seconds": seconds, "mb": (peak - before) / 1024.0}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--end", default="natural", choices=("natural", "clamped"))
    ap.add_argument("--child", nargs=2, metavar=("N", "CURVE"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(int(args.child[0]), args.child[1], args.end)
        return
    print(f"| keys | camsmooth c2 s | scipy RotationSpline s | time ratio | camsmooth MB | scipy MB |"
          f" memory ratio |  (end {args.end})")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for n in args.sizes:
        got = {}
        for curve in ("camsmooth", "scipy"):
            out = subprocess.run([sys.executable, __file__, "--child", str(n), curve, "--end", args.end],
                                 capture_output=True, text=True, check=True)
            got[curve] = json.loads(out.stdout.strip().splitlines()[-1])
        c, s = got["camsmooth"], got["scipy"]
        print(f"| {n:,} | {c['seconds']:.2f} | {s['seconds']:.2f} | {c['seconds'] / s['seconds']:.2f} | "
              f"{c['mb']:.0f} | {s['mb']:.0f} | {c['mb'] / max(s['mb'], 1.0):.2f} |", flush=True)


if __name__ == "__main__":
    main()
