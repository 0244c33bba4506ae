"""``camsmooth fit`` on a Unix-time TUM ground truth against the same file started at 0.

    .venv/bin/python benchmarks/bench_time_base.py [--poses 3000] [--repeat 3]

Real ground truths (TUM RGB-D, evo outputs, anything from ROS) carry absolute Unix seconds
(about 1.3e9 s, where float64 resolves 0.24 us). camsmooth keeps the first stamp as the
trajectory's time origin and computes on times from zero, so the absolute file must cost
what the shifted one costs and give the same poses. This writes a 100 Hz car drive (turns of
up to 35 deg/s, stops) twice, with stamps from 1305031102.1753 s and from 0, runs the
command as a user would (a fresh process each time: wall time, peak resident memory) for
plain interpolation, ``--smooth auto`` and ``--constant-speed both``, and prints a markdown
table with the largest pose difference between the two outputs.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from strategies import car_drive  # noqa: E402  (the tests' realistic motion)

import camsmooth as cs  # noqa: E402
from camsmooth.geometry import quaternion as qt  # noqa: E402

UNIX_T0 = 1305031102.1753
RUN = ("import resource, sys; from camsmooth.cli.main import main; rc = main(sys.argv[1:]); "
       "print('maxrss_kb', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr); "
       "sys.exit(rc)")
VARIANTS = {"fit": [], "fit --smooth auto": ["--smooth", "auto"],
            "fit --constant-speed both --frames 9000": ["--constant-speed", "both", "--frames", "9000"]}


def write_tum(path: Path, stamps: list[str], q: np.ndarray, p: np.ndarray) -> None:
    rows = (f"{s} " + " ".join(repr(float(v)) for v in (*x, *w[1:], w[0])) for s, x, w in zip(stamps, p, q))
    path.write_text("# timestamp tx ty tz qx qy qz qw\n" + "\n".join(rows) + "\n")


def run(args: list[str]) -> tuple[float, float]:
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", RUN, *args], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"camsmooth {' '.join(args)} failed:\n{r.stderr}")
    kb = next(int(line.split()[1]) for line in r.stderr.splitlines() if line.startswith("maxrss_kb"))
    return wall, kb / 1024.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=3000)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    # 100 Hz stamps on a 1/1024 s grid so both files hold the same relative times exactly
    ticks = np.cumsum(np.random.default_rng(0).integers(9, 12, a.poses))
    t = (ticks - ticks[0]) / 1024.0
    q, p = car_drive(t, seed=7, noise_deg=0.2, noise_m=0.005)
    print(f"{a.poses} poses, {t[-1]:.1f} s at about 100 Hz; best of {a.repeat} runs, a fresh process each\n")
    print("| command | stamps | wall s | peak MB | max pose difference |")
    print("|---|---|---:|---:|---|")
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        files = {"from 0": d / "shifted.tum", "Unix (1.3e9 s)": d / "unix.tum"}
        write_tum(files["from 0"], [repr(float(v)) for v in t], q, p)
        write_tum(files["Unix (1.3e9 s)"], [repr(UNIX_T0 + float(v)) for v in t], q, p)
        for name, extra in VARIANTS.items():
            outs = {}
            for label, src in files.items():
                out = d / f"out-{label[:4]}.tum"
                best = min((run(["fit", str(src), "-o", str(out), "-q", *extra]) for _ in range(a.repeat)),
                           key=lambda r: r[0])
                outs[label] = cs.read(out)
                diff = ""
                if len(outs) == 2:
                    x, y = outs.values()
                    rot = float(qt.angle(x.quaternions, y.quaternions).max())
                    pos = float(np.abs(x.positions - y.positions).max())
                    diff = f"{rot:.1e} rad, {pos:.1e} m"
                print(f"| `{name}` | {label} | {best[0]:.2f} | {best[1]:.0f} | {diff} |")


if __name__ == "__main__":
    main()
