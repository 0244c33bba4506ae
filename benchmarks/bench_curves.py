"""Orientation-curve throughput: camsmooth against scipy, numpy-quaternion and splines.

Same data for all: 200 random-walk keys (5 to 40 degree steps, half sign-flipped), 10 keys
per second, and 1,000,000 sorted sample times over the whole range (splines and camsmooth's
exact De Casteljau on fewer samples, scaled). Each timing is the best of a few repeats.
Prints a markdown table: samples per second and the ratio to scipy's RotationSpline.

    .venv/bin/python benchmarks/bench_curves.py [--samples 1000000]
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from strategies import random_walk  # noqa: E402  (the tests' keys)

import camsmooth as cs  # noqa: E402
from camsmooth.geometry import quaternion as qt  # noqa: E402
from camsmooth.geometry import rotations as rt  # noqa: E402


def best_rate(fn, n_samples: int, repeats: int = 3) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return n_samples / best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=1_000_000)
    args = ap.parse_args()
    keys = random_walk()
    t = np.linspace(keys.times[0], keys.times[-1], args.samples)
    rows: list[tuple[str, float, str]] = []

    t0 = time.perf_counter()
    path = cs.fit(keys)
    path.fast_table()
    setup = time.perf_counter() - t0
    fast = path.fast_table()
    rows.append(
        (
            "camsmooth fast (orientation + position)",
            best_rate(lambda: fast(t), len(t)),
            f"table {setup * 1e3:.0f} ms, {len(fast)} pieces, checked error "
            f"{path.fast_table_error:.1e} rad",
        )
    )
    sub = t[:: max(1, len(t) // 200_000)]
    exact = path.orientation(sub)
    err = float(qt.angle(fast(sub)[:, :4], exact).max())
    rows.append(
        (
            "camsmooth exact De Casteljau",
            best_rate(lambda: path.orientation(sub), len(sub), 2),
            f"fast vs exact max {err:.1e} rad on {len(sub)} samples",
        )
    )

    from scipy.spatial.transform import Rotation, RotationSpline, Slerp

    lifted = path.keys.quaternions
    rot = Rotation.from_quat(rt.xyzw_from_quat(lifted))
    spline = RotationSpline(keys.times, rot)
    slerp = Slerp(keys.times, rot)
    rate_spline = best_rate(lambda: spline(t), len(t))
    rows.append(("scipy RotationSpline", rate_spline, "C2 cubic in rotation vectors"))
    rows.append(("scipy Slerp (piecewise, not smooth)", best_rate(lambda: slerp(t), len(t)), ""))

    try:
        import quaternion as npq

        R = npq.as_quat_array(lifted)
        rows.append(("numpy-quaternion squad", best_rate(lambda: npq.squad(R, keys.times, t), len(t)), ""))
    except ImportError:
        rows.append(("numpy-quaternion squad", float("nan"), "not installed"))

    try:
        import splines.quaternion as sq

        def uq(x):
            return sq.UnitQuaternion.from_unit_xyzw(rt.xyzw_from_quat(x))

        oc = path.orientation_curve
        segs = [[uq(oc.keys[i]), uq(oc.a[i]), uq(oc.b[i]), uq(oc.keys[i + 1])] for i in range(len(keys) - 1)]
        ref = sq.DeCasteljau(segs, grid=list(keys.times))
        few = t[:: max(1, len(t) // 5000)]
        rows.append(
            (
                "splines DeCasteljau (same control points)",
                best_rate(lambda: ref.evaluate(few), len(few), 1),
                f"on {len(few)} samples",
            )
        )
    except ImportError:
        rows.append(("splines DeCasteljau", float("nan"), "not installed"))

    print(
        f"# Orientation curve throughput ({platform.processor() or platform.machine()}, "
        f"{len(keys)} keys, {len(t):,} samples)\n"
    )
    print("| method | samples/s | x RotationSpline | note |")
    print("|---|---:|---:|---|")
    for name, rate, note in rows:
        print(f"| {name} | {rate / 1e6:.3g} M | {rate / rate_spline:.3g} | {note} |")


if __name__ == "__main__":
    main()
