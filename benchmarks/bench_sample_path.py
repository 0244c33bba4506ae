"""How far the public sampling path is from its bounds.

Same keys and times as ``bench_curves.py`` (200 random-walk keys, 1,000,000 sorted sample
times over the whole range). Each row is the best of a few repeats, in samples per second
(a sample is one pose: quaternion and position):

* ``path.sample(times)``, ``path.sample(n=...)``: the public path, a Trajectory out;
* the polynomial table alone, into new arrays and into preallocated ones;
* a tight C loop (Horner, the same table, the same clamping and normalisation), compiled
  with ``cc -O3`` into a temporary folder and called through ctypes (skipped without a
  compiler);
* the memory-write bound: new output arrays filled with a constant, and a memcpy of the
  same bytes into new arrays;
* scipy's RotationSpline (orientation only), the reference of ``bench_curves.py``.

``--memory 1e4,1e5,1e6`` instead measures ``fit`` on that many poses (a 30 fps smooth
motion with noise) and sampling the path at the poses' own times, each size in a fresh
process: wall time and peak resident memory (``ru_maxrss``), also per pose above what the
poses themselves took. It uses only the public API, so it also runs against an older
checkout (``PYTHONPATH=old/checkout``).

    .venv/bin/python benchmarks/bench_sample_path.py [--samples 1000000] [--repeats 5]
    .venv/bin/python benchmarks/bench_sample_path.py --memory 1e4,1e5,1e6
"""

from __future__ import annotations

import argparse
import ctypes
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from strategies import random_walk  # noqa: E402  (the keys of bench_curves.py)

import camsmooth as cs  # noqa: E402
from camsmooth.curves.polyfast import PiecewisePolynomial  # noqa: E402
from camsmooth.geometry import quaternion as qt  # noqa: E402
from camsmooth.geometry import rotations as rt  # noqa: E402

C_SOURCE = r"""
#include <math.h>
/* One pose per sample from a piecewise polynomial table: times sorted (the piece index only
   moves forward, with a backward step for safety), clamped to the breaks; coefficients
   (P, D1, C) row-major; the first NQ components are normalised into q, the rest go to p. */
void sample_table(const double *t, long m, const double *breaks, const double *mid,
                  const double *scale, const double *coef, long P, double *q, double *p) {
    long i = 0;
    const double lo = breaks[0], hi = breaks[P];
    for (long k = 0; k < m; k++) {
        double x = t[k];
        x = x < lo ? lo : (x > hi ? hi : x);
        while (i < P - 1 && x >= breaks[i + 1]) i++;
        while (i > 0 && x < breaks[i]) i--;
        const double s = (x - mid[i]) * scale[i];
        const double *c = coef + i * D1 * C;
        double v[C];
        for (int j = 0; j < C; j++) v[j] = c[(D1 - 1) * C + j];
        for (int d = D1 - 2; d >= 0; d--)
            for (int j = 0; j < C; j++) v[j] = v[j] * s + c[d * C + j];
        double n2 = 0.0;
        for (int j = 0; j < NQ; j++) n2 += v[j] * v[j];
        const double inv = 1.0 / sqrt(n2);
        for (int j = 0; j < NQ; j++) q[k * NQ + j] = v[j] * inv;
        for (int j = NQ; j < C; j++) p[k * (C - NQ) + j - NQ] = v[j];
    }
}
"""


MEMORY_RUN = r"""
import resource, sys, time
import numpy as np
import camsmooth as cs
n = int(float(sys.argv[1]))
rng = np.random.default_rng(0)
t = np.arange(n) / 30.0
rv = np.c_[0.3 * np.sin(0.05 * t), 0.2 * np.cos(0.07 * t), 0.5 * np.sin(0.01 * t)]
rv += 0.002 * rng.normal(size=(n, 3))
ang = np.linalg.norm(rv, axis=1, keepdims=True)
q = np.c_[np.cos(ang / 2), np.sinc(ang / (2 * np.pi)) / 2 * rv]  # wxyz from rotation vectors
p = np.c_[np.cos(0.01 * t), np.sin(0.01 * t), 0.01 * t] + 0.001 * rng.normal(size=(n, 3))
traj = cs.Trajectory(t, q, p)
del rv, ang, q, p
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = time.perf_counter()
path = cs.fit(traj)
t1 = time.perf_counter()
out = path.sample(traj.times)
t2 = time.perf_counter()
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
assert len(out) == n
print(n, t1 - t0, t2 - t1, before * 1024, peak * 1024)
"""


def memory_table(sizes: list[str]) -> None:
    """``fit`` + ``sample`` at the poses' times, one fresh process per size."""
    import camsmooth

    print(f"camsmooth from {Path(camsmooth.__file__).parent}\n")
    print("| poses | fit s | sample s | peak RSS MB | B/pose above the poses |")
    print("|---:|---:|---:|---:|---:|")
    for size in sizes:
        # From this folder, so that ``camsmooth`` is the installed one or PYTHONPATH's.
        done = subprocess.run([sys.executable, "-c", MEMORY_RUN, size], capture_output=True, text=True,
                              cwd=Path(__file__).resolve().parent)
        if done.returncode != 0:
            tail = (done.stderr.strip().splitlines() or ["?"])[-1]
            print(f"| {float(size):.0e} | failed: {tail} | | | |")
            continue
        n, fit_s, sample_s, before, peak = (float(v) for v in done.stdout.split())
        print(f"| {n:.0e} | {fit_s:.2f} | {sample_s:.2f} | {peak / 2**20:.0f} | {(peak - before) / n:.0f} |")


def best_rate(fn: Callable[[], object], n: int, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return n / best


def compile_c(table: PiecewisePolynomial, folder: Path) -> Callable[[np.ndarray], tuple] | None:
    """The C loop for this table's shape, or ``None`` without a working compiler."""
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        return None
    src, lib = folder / "sample_table.c", folder / "sample_table.so"
    src.write_text(C_SOURCE)
    defines = [f"-DD1={table.degree + 1}", f"-DC={table.components}", "-DNQ=4"]
    for flags in (["-O3", "-march=native"], ["-O3"]):
        done = subprocess.run([cc, *flags, "-shared", "-fPIC", *defines, str(src), "-o", str(lib), "-lm"],
                              capture_output=True)
        if done.returncode == 0:
            break
    else:
        return None
    fn = ctypes.CDLL(str(lib)).sample_table
    dp = ctypes.POINTER(ctypes.c_double)
    fn.argtypes = [dp, ctypes.c_long, dp, dp, dp, dp, ctypes.c_long, dp, dp]
    fn.restype = None
    coef = np.ascontiguousarray(table.coefficients)
    keep = (table.breaks, table.mid, table.scale, coef)

    def run(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q, p = np.empty((len(t), 4)), np.empty((len(t), 3))
        fn(t.ctypes.data_as(dp), len(t), *(a.ctypes.data_as(dp) for a in keep), len(table),
           q.ctypes.data_as(dp), p.ctypes.data_as(dp))
        return q, p

    return run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--memory", metavar="N,N,...", help="measure fit + sample memory at these pose counts")
    args = ap.parse_args()
    if args.memory:
        memory_table(args.memory.split(","))
        return
    keys = random_walk()
    m, reps = args.samples, args.repeats
    t = np.linspace(keys.times[0], keys.times[-1], m)
    path = cs.fit(keys)
    table = path.fast_table()
    q_out, p_out = np.empty((m, 4)), np.empty((m, 3))
    rows: list[tuple[str, float, str]] = []

    def add(name: str, fn: Callable[[], object], note: str = "", n: int = m) -> None:
        rows.append((name, best_rate(fn, n, reps), note))

    sub = t[:: max(1, m // 20_000)]
    err = float(qt.angle(path.sample(sub).quaternions, path.orientation(sub)).max())
    add("path.sample(times)", lambda: path.sample(t), f"public; max {err:.1e} rad from exact De Casteljau")
    add("path.sample(n=...)", lambda: path.sample(n=m), "public, times generated")
    add("table -> new (M, 7) array", lambda: table(t), f"{len(table)} pieces, degree {table.degree}")
    add("table -> preallocated q, p", lambda: table.evaluate_into(t, q_out, p_out, clamp=True),
        "what path.sample runs")
    with tempfile.TemporaryDirectory() as tmp:
        c_loop = compile_c(table, Path(tmp))
        if c_loop is None:
            rows.append(("C loop (Horner), same table", float("nan"), "no C compiler: skipped"))
        else:
            cq, cp = c_loop(t)
            diff = max(float(np.abs(cq - table(t)[:, :4]).max()), float(np.abs(cp - table(t)[:, 4:]).max()))
            add("C loop (Horner), same table", lambda: c_loop(t), f"cc -O3, new q, p; differs by {diff:.1e}")
    add("write bound: np.empty + fill", lambda: (np.empty((m, 4)).fill(1.0), np.empty((m, 3)).fill(1.0)),
        f"{m * 56 / 1e6:.0f} MB of new output")
    add("write bound: memcpy into new arrays", lambda: (q_out.copy(), p_out.copy()), "the same bytes")

    from scipy.spatial.transform import Rotation, RotationSpline

    spline = RotationSpline(keys.times, Rotation.from_quat(rt.xyzw_from_quat(path.keys.quaternions)))
    rate_spline = best_rate(lambda: spline(t), m, min(reps, 3))
    rows.append(("scipy RotationSpline", rate_spline, "orientation only"))
    public = rows[0][1]
    print(f"# Sampling throughput ({platform.processor() or platform.machine()}, {len(keys)} keys, "
          f"{m:,} sorted samples, best of {reps})\n")
    print("| method | samples/s | x RotationSpline | / path.sample(times) | note |")
    print("|---|---:|---:|---:|---|")
    for name, rate, note in rows:
        print(f"| {name} | {rate / 1e6:.3g} M | {rate / rate_spline:.3g} | {rate / public:.3g} | {note} |")


if __name__ == "__main__":
    main()
