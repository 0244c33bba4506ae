"""One-shot sampling against scipy: fit + sample once, as a user calls it, against
``RotationSpline`` built and evaluated once, in alternating fresh processes.

    .venv/bin/python benchmarks/bench_first_call.py [--cases 200:100000 2000:1000000] [--pairs 3]

Input: random-walk keys (5 to 40 degree steps, half of the quaternion signs flipped) on
uneven times, zero positions, and sorted sample times across them. camsmooth: ``cs.fit(traj)``
and one ``path.sample(times)`` (a :class:`~camsmooth.Trajectory` out: orientations and
positions; the fast table is built only when the samples per key segment pay for it).
scipy: ``RotationSpline(times, Rotation.from_quat(...))`` and one evaluation, ``as_quat()``.
Each process first runs its own call on 10 keys and 100 samples, so that imports and module
loading stay out of the timing; what is timed is the first call at the full size. The table
gives seconds (min / median / max over the pairs) and the ratio camsmooth / scipy per pair.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

from spread import spread  # benchmarks/spread.py

CHILD = r"""
import json, sys, time
import numpy as np
which, keys, samples = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])

def data(k, m, seed=0):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.5, 1.5, k))
    axis = rng.normal(size=(k, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    step = np.radians(rng.uniform(5, 40, k))[:, None] * axis
    from scipy.spatial.transform import Rotation
    q = Rotation.from_rotvec(step).as_quat()  # xyzw, one step each
    r = Rotation.identity()
    out = np.empty((k, 4))
    for i in range(k):  # the walk (not timed)
        r = r * Rotation.from_quat(q[i])
        out[i] = r.as_quat()
    out[rng.random(k) < 0.5] *= -1
    times = np.sort(rng.uniform(t[0], t[-1], m))
    return t, out, times

def run(t, q_xyzw, times):
    if which == "camsmooth":
        import camsmooth as cs
        traj = cs.Trajectory(t, q_xyzw[:, [3, 0, 1, 2]], np.zeros((len(t), 3)))
        return cs.fit(traj).sample(times).quaternions
    from scipy.spatial.transform import Rotation, RotationSpline
    return RotationSpline(t, Rotation.from_quat(q_xyzw))(times).as_quat()

run(*data(10, 100, seed=1))  # imports and first calls at a tiny size
t, q, times = data(keys, samples)
t0 = time.perf_counter()
run(t, q, times)
print(json.dumps({"seconds": time.perf_counter() - t0}))
"""


def measure(which: str, keys: int, samples: int) -> float:
    done = subprocess.run([sys.executable, "-c", CHILD, which, str(keys), str(samples)],
                          capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"{which} {keys}:{samples} failed:\n{done.stderr}")
    return float(json.loads(done.stdout.strip().splitlines()[-1])["seconds"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["200:100000", "2000:1000000"], help="KEYS:SAMPLES")
    ap.add_argument("--pairs", type=int, default=3)
    args = ap.parse_args()
    print("| keys | samples | camsmooth fit + sample s | scipy RotationSpline s | camsmooth / scipy |")
    print("|---:|---:|---:|---:|---:|")
    for case in args.cases:
        keys, samples = (int(x) for x in case.split(":"))
        ours, theirs = [], []
        for k in range(args.pairs):  # alternate who goes first
            order = ("camsmooth", "scipy") if k % 2 == 0 else ("scipy", "camsmooth")
            got = {which: measure(which, keys, samples) for which in order}
            ours.append(got["camsmooth"])
            theirs.append(got["scipy"])
        ratios = [a / b for a, b in zip(ours, theirs)]
        print(f"| {keys:,} | {samples:,} | {spread(ours, '.3f')} | {spread(theirs, '.3f')} | "
              f"{spread(ratios, '.2f')}x |", flush=True)


if __name__ == "__main__":
    main()
