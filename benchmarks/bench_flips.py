"""Planar-flip disambiguation: flipped frames, per-frame choice vs shortest path.

    .venv/bin/python benchmarks/bench_flips.py [--seeds 10] [--frames 300] [--rendered 150]

Sequences of the ``tags`` motion (:mod:`camsmooth.synth.tags`) at 30 frames/s with a
small or distant tag, 1280x720, f = 1000 px. A frame counts as *flipped* when the chosen IPPE
candidate is more than 1 degree further from the true rotation than the other candidate.

* corner noise: exact projections plus Gaussian corner noise (``--seeds`` sequences of
  ``--frames`` frames per regime);
* rendered: images rendered by :mod:`camsmooth.synth.tag_images` (blur 0.5 px, noise 2
  grey levels) and detected (default detector), ``--rendered`` frames, 2 seeds.

Prints a markdown table: flipped frames per method and the reduction (target >= 90 %).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from camsmooth.apriltag.ambiguity import choose_path, choose_per_frame, rotation_angle  # noqa: E402
from camsmooth.apriltag.detect import TagDetector  # noqa: E402
from camsmooth.apriltag.pose import layout_candidates, project  # noqa: E402
from camsmooth.synth.tag_images import render_sequence  # noqa: E402
from camsmooth.synth.tags import TAG_CAMERA, tag_trajectory, wall_layout  # noqa: E402

CAM = TAG_CAMERA


def flipped(Rs, chosen, truth) -> int:  # noqa: ANN001
    err = np.array([rotation_angle(Rs[f][k], truth[f]) for f, k in enumerate(chosen)])
    other = np.array([rotation_angle(Rs[f][1 - k] if len(Rs[f]) > 1 else Rs[f][k], truth[f])
                      for f, k in enumerate(chosen)])
    return int(np.sum(np.degrees(other) + 1.0 < np.degrees(err)))


def run_sequence(seed: int, n: int, near: float, far: float, size: float,
                 noise: float | None, tags: int = 1) -> tuple[int, int, int, float]:
    """(per-frame flips, path flips, frames posed, path time in ms)."""
    lay = wall_layout(size, ids=tuple(range(tags)), spacing=1.5 * size)
    tr = tag_trajectory(n, 30.0, seed=seed, near=near, far=far)
    M = tr.matrices()
    if noise is not None:
        rng = np.random.default_rng(1000 + seed)
        R_cw = np.swapaxes(M[:, :3, :3], 1, 2)
        t_cw = -np.einsum("nij,nj->ni", R_cw, M[:, :3, 3])
        uv = project(CAM.K, R_cw, t_cw, lay.corners())
        obs = [(lay.ids, uv[f] + rng.normal(0, noise, uv[f].shape)) for f in range(n)]
    else:
        det = TagDetector()
        obs = [det.detect(img) for img, _ in render_sequence(tr, CAM, lay, seed=seed)]
    keep, cands = [], []
    for f, (ids, corners) in enumerate(obs):
        c = layout_candidates(ids, corners, lay, CAM)
        if len(c.rms):
            keep.append(f)
            cands.append(c)
    Rs, cs, es = [c.R_wc for c in cands], [c.c for c in cands], [c.rms for c in cands]
    truth = M[keep, :3, :3]
    t0 = time.perf_counter()
    path = choose_path(tr.times[keep], Rs, cs, es).chosen
    ms = 1000 * (time.perf_counter() - t0)
    return flipped(Rs, choose_per_frame(es), truth), flipped(Rs, path, truth), len(keep), ms


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--rendered", type=int, default=150)
    a = ap.parse_args()
    regimes = [  # (label, near, far, size, corner noise px or None for rendered, tags)
        ("10 cm tag at 2-4 m, corner noise 0.2 px", 2.0, 4.0, 0.10, 0.2, 1),
        ("5 cm tag at 1.5-3 m, corner noise 0.1 px", 1.5, 3.0, 0.05, 0.1, 1),
        ("5 cm tag at 2-4 m, corner noise 0.2 px", 2.0, 4.0, 0.05, 0.2, 1),
        ("10 cm tag at 0.5-2 m, corner noise 0.2 px", 0.5, 2.0, 0.10, 0.2, 1),
        ("layout of two 4 cm tags 6 cm apart at 3-5 m, corner noise 0.2 px", 3.0, 5.0, 0.04,
         0.2, 2),
        ("5 cm tag at 1.5-3 m, rendered + detected", 1.5, 3.0, 0.05, None, 1),
        ("5 cm tag at 2-4 m, rendered + detected", 2.0, 4.0, 0.05, None, 1),
    ]
    print(f"1280x720, f=1000 px, 30 frames/s; corner-noise rows: {a.seeds} sequences x "
          f"{a.frames} frames; rendered rows: 2 sequences x {a.rendered} frames\n")
    print("| regime | frames | flipped, per-frame choice | flipped, shortest path | "
          "reduction | path time per 1000 frames |")
    print("|---|---:|---:|---:|---:|---:|")
    for label, near, far, size, noise, tags in regimes:
        seeds = range(a.seeds) if noise is not None else range(2)
        n = a.frames if noise is not None else a.rendered
        pf = pa = frames = 0
        ms = 0.0
        for s in seeds:
            x, y, k, t = run_sequence(s, n, near, far, size, noise, tags)
            pf, pa, frames, ms = pf + x, pa + y, frames + k, ms + t
        red = f"{100 * (1 - pa / pf):.1f} %" if pf else "n/a (no flips)"
        print(f"| {label} | {frames} | {pf} | {pa} | {red} | {1000 * ms / frames:.1f} ms |")


if __name__ == "__main__":
    main()
