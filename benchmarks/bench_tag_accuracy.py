"""Per-frame AprilTag pose accuracy on rendered 720p sequences, before and after smoothing.

    .venv/bin/python benchmarks/bench_tag_accuracy.py [--frames 150] [--seeds 2]

The issue's targets: a 10 cm tag at 0.5-2 m, 1280x720: median rotation error <= 0.3 deg and
translation error <= 1 % of the distance per frame; after ``camsmooth.fit(traj,
smooth="auto")`` at most half of each (also shown with ``position_frame="camera"``, which
smooths the tag's position in the camera frame: what a single tag measures well).
Renders ``--seeds`` sequences of the ``tags`` scene at 30 frames/s (blur 0.5 px, noise 2
grey levels), detects them with each corner refinement, fits, samples the fit at the frame
times and compares with the ground truth. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import camsmooth  # noqa: E402
from camsmooth.apriltag.ambiguity import rotation_angle  # noqa: E402
from camsmooth.apriltag.detect import TagDetector  # noqa: E402
from camsmooth.apriltag.pipeline import detect_trajectory  # noqa: E402
from camsmooth.apriltag.sources import Frame  # noqa: E402
from camsmooth.synth.tag_images import render_sequence  # noqa: E402
from camsmooth.synth.tags import TAG_CAMERA, tag_trajectory, wall_layout  # noqa: E402


def errors(est, gt, idx):  # noqa: ANN001
    rot = np.degrees(rotation_angle(gt.rotation_matrices()[idx], est.rotation_matrices()))
    d = np.linalg.norm(gt.positions[idx], axis=1)
    return rot, 100 * np.linalg.norm(gt.positions[idx] - est.positions, axis=1) / d


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--seeds", type=int, default=2)
    a = ap.parse_args()
    lay = wall_layout()
    rows: dict[str, list[np.ndarray]] = {}
    for seed in range(a.seeds):
        gt = tag_trajectory(a.frames, 30.0, seed=seed)
        frames = [
            Frame(i, f"{i}", float(t), img)
            for i, (t, (img, _)) in enumerate(
                zip(gt.times, render_sequence(gt, TAG_CAMERA, lay, seed=seed), strict=True)
            )
        ]
        for refine in ("edges", "subpix", "apriltag"):
            res = detect_trajectory(
                frames, TAG_CAMERA, lay, detector=TagDetector(refine=refine), workers=1, progress=False
            )
            est = res.trajectory
            idx = [int(n) for n in est.names]
            r0, t0 = errors(est, gt, idx)
            after = []
            for frame in ("world", "camera"):
                try:
                    smooth = camsmooth.fit(est, smooth="auto", position_frame=frame).sample(times=est.times)
                    after.append(errors(smooth, gt, idx))
                except Exception as exc:  # noqa: BLE001 - report, do not hide
                    print(f"fit(smooth='auto') failed: {exc}", file=sys.stderr)
                    after.append((np.full_like(r0, np.nan), np.full_like(t0, np.nan)))
            (r1, t1), (r2, t2) = after
            for key, v in ((f"{refine} rot", (r0, r1, r2)), (f"{refine} trans", (t0, t1, t2))):
                rows.setdefault(key, [np.array([])] * 3)
                rows[key] = [np.concatenate([a, b]) for a, b in zip(rows[key], v, strict=True)]
    print(f"{a.seeds} rendered sequences x {a.frames} frames, 1280x720, 10 cm tag at 0.5-2 m\n")
    print(
        "| refinement | error | median per frame | after fit(smooth='auto') | after / before | "
        "with position_frame='camera' | after / before | target |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---|")
    for key, (before, after, after_cam) in rows.items():
        refine, kind = key.split()
        unit = "deg" if kind == "rot" else "% of distance"
        target = "<= 0.3 deg, then <= half" if kind == "rot" else "<= 1 %, then <= half"
        b, f, g = np.median(before), np.median(after), np.median(after_cam)
        print(
            f"| {refine} | {kind} ({unit}) | {b:.4f} | {f:.4f} | {f / b:.2f} | {g:.4f} | {g / b:.2f} "
            f"| {target} |"
        )


if __name__ == "__main__":
    main()
