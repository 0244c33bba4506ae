"""Throughput of `camsmooth detect` on 720p frames against a bare OpenCV loop.

    .venv/bin/python benchmarks/bench_detect.py [--frames 60] [--repeat 3]

Renders ``--frames`` 1280x720 PNGs of the ``tags`` scene (a 10 cm tag36h11 at 0.5-2 m) into
a temporary folder, then times, interleaved ``--repeat`` times (best time kept, the machine
is shared):

* bare: ``cv2.imread`` + ``ArucoDetector.detectMarkers`` (SUBPIX) + ``cv2.solvePnP``
  (IPPE_SQUARE) per frame, in one process: the peer;
* camsmooth with ``refine=subpix`` and 1 worker: the same work plus our bookkeeping (both
  IPPE candidates, LM polish, layout handling, path disambiguation, trajectory): overhead;
* camsmooth default (``refine=edges``), 1 worker, and 2 workers: warm (a started pool of 2
  processes passed in as the executor: steady-state throughput) and cold (as one CLI run
  does: this process works beside a pool of 1 process started inside the timed call, which
  joins after about 0.3-0.5 s of start-up and imports).

Prints a markdown table: frames/s and ratios against the bare loop and 1 worker.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from camsmooth.apriltag.detect import TagDetector, single_threaded_opencv  # noqa: E402
from camsmooth.apriltag.layouts import TAG_CORNERS  # noqa: E402
from camsmooth.apriltag.pipeline import detect_trajectory  # noqa: E402
from camsmooth.apriltag.sources import ImageSource  # noqa: E402
from camsmooth.synth.tag_images import render_sequence  # noqa: E402
from camsmooth.synth.tags import TAG_CAMERA, tag_trajectory, wall_layout  # noqa: E402


def bare_loop(paths: list[Path], K: np.ndarray, size: float) -> int:
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    det = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11), params)
    obj = TAG_CORNERS * (size / 2)
    posed = 0
    for p in paths:
        img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        corners, ids, _ = det.detectMarkers(img)
        if ids is None:
            continue
        for c in corners:
            ok, _, _ = cv2.solvePnP(obj, c.reshape(4, 1, 2), K, None,
                                    flags=cv2.SOLVEPNP_IPPE_SQUARE)
            posed += int(ok)
    return posed


def ours(folder: Path, refine: str, workers: int, executor=None) -> int:  # noqa: ANN001
    res = detect_trajectory(ImageSource(folder), TAG_CAMERA, wall_layout(),
                            detector=TagDetector(refine=refine), workers=workers,
                            executor=executor, progress=False)
    return len(res.trajectory)


def _warm(_: int) -> int:
    import camsmooth.apriltag.pipeline  # noqa: F401

    time.sleep(0.05)  # long enough that every process takes some
    return os.getpid()


def warm_pool(n: int) -> ProcessPoolExecutor:
    """A started pool (process start and imports excluded from the timing)."""
    ex = ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("spawn"),
                             initializer=single_threaded_opencv)
    while len(set(ex.map(_warm, range(8 * n)))) < n:
        pass
    return ex


def _spin(n: int) -> float:
    t = time.perf_counter()
    s = 0
    for i in range(n):
        s += i
    return time.perf_counter() - t


def parallel_capacity(pool: ProcessPoolExecutor) -> float:
    """How many cores two busy processes get right now (2.0 on an idle 2-core machine)."""
    t0 = time.perf_counter()
    _spin(4_000_000)
    one = time.perf_counter() - t0
    t0 = time.perf_counter()
    list(pool.map(_spin, [4_000_000, 4_000_000]))
    return 2.0 * one / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    cv2.setNumThreads(1)  # one core per process everywhere: a fair 1-vs-2 comparison
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        gt = tag_trajectory(a.frames, 30.0, seed=0)
        for i, (img, _) in enumerate(render_sequence(gt, TAG_CAMERA, wall_layout())):
            cv2.imwrite(str(folder / f"frame_{i:06d}.png"), img)
        paths = sorted(folder.glob("*.png"))
        pool = warm_pool(2)
        cases = {
            "bare cv2 loop (subpix + IPPE)": lambda: bare_loop(paths, TAG_CAMERA.K, 0.10),
            "camsmooth, refine=subpix, 1 worker": lambda: ours(folder, "subpix", 1),
            "camsmooth, refine=edges (default), 1 worker": lambda: ours(folder, "edges", 1),
            "camsmooth, refine=edges (default), 2 workers (warm pool)":
                lambda: ours(folder, "edges", 2, pool),
            "camsmooth, refine=edges (default), 2 workers (cold, as the CLI: caller + 1 started process)":
                lambda: ours(folder, "edges", 2),
        }
        best = {k: np.inf for k in cases}
        capacity = []
        for _ in range(a.repeat):
            capacity.append(parallel_capacity(pool))
            for name, fn in cases.items():
                t0 = time.perf_counter()
                n = fn()
                best[name] = min(best[name], time.perf_counter() - t0)
                assert n == a.frames, (name, n)
        pool.shutdown()
    bare = best["bare cv2 loop (subpix + IPPE)"]
    one = best["camsmooth, refine=edges (default), 1 worker"]
    print(f"{a.frames} frames 1280x720, best of {a.repeat}, {os.cpu_count()} CPUs; parallel "
          f"capacity measured between runs (2 busy processes vs 1): "
          f"{', '.join(f'{c:.2f}' for c in capacity)} cores\n")
    print("| case | s | frames/s | time vs bare loop | speed vs 1 worker |")
    print("|---|---:|---:|---:|---:|")
    for name, t in best.items():
        vs1 = f"{one / t:.2f}x" if "edges" in name else ""
        print(f"| {name} | {t:.3f} | {a.frames / t:.1f} | {t / bare:.2f} | {vs1} |")


if __name__ == "__main__":
    main()
