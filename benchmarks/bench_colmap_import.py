"""COLMAP import cost: camsmooth.read_colmap against pycolmap's own Reconstruction(path).

The model (10,000 images, 200,000 points, every point seen by 4 random images: 800,000
observations; one OPENCV camera; rigs.bin/frames.bin layout) is built with pycolmap alone
and written in binary to a temporary folder. Then, alternating, best and median of a few
repeats of

* pycolmap: ``pycolmap.Reconstruction(path)`` (everything, as pycolmap users read a model);
* camsmooth: ``read_colmap(path)``: poses, names, cameras and the 3D points (xyz, rgb), with
  every binary file's structure checked;
* camsmooth without points: ``read_colmap(path, points=False)``.

Prints a markdown table with the ratio to pycolmap.

    .venv/bin/python benchmarks/bench_colmap_import.py [--images 10000] [--points 200000]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pycolmap
from scipy.spatial.transform import Rotation

from camsmooth.io.colmap import read_colmap


def build_model(n_images: int, n_points: int, track: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    rec = pycolmap.Reconstruction()
    rec.add_camera_with_trivial_rig(pycolmap.Camera(
        camera_id=1, model="OPENCV", width=1920, height=1080,
        params=[1500.0, 1500.0, 960.0, 540.0, 0.01, -0.02, 0.001, 0.001]))
    seen_by = np.stack([rng.choice(n_images, size=track, replace=False)
                        for _ in range(n_points)])  # (M, track) image indices
    flat_img = seen_by.reshape(-1)
    order = np.argsort(flat_img, kind="stable")
    bounds = np.searchsorted(flat_img[order], np.arange(n_images + 1))
    quats = Rotation.random(n_images, random_state=seed).as_quat()
    centres = rng.normal(size=(n_images, 3)) * 10
    point2d_index = np.empty(len(flat_img), dtype=np.int64)
    for i in range(n_images):
        sel = order[bounds[i]:bounds[i + 1]]
        point2d_index[sel] = np.arange(len(sel))
        im = pycolmap.Image(name=f"frame_{i:06d}.jpg",
                            keypoints=rng.uniform(0, 1000, size=(len(sel), 2)),
                            camera_id=1, image_id=i + 1)
        R = Rotation.from_quat(quats[i]).as_matrix()
        pose = pycolmap.Rigid3d(pycolmap.Rotation3d(quats[i]), -R @ centres[i])
        rec.add_image_with_trivial_frame(im, pose)
    xyz = rng.normal(size=(n_points, 3)) * 5
    rgb = rng.integers(0, 256, size=(n_points, 3)).astype(np.uint8)
    img_l = (flat_img + 1).tolist()
    idx_l = point2d_index.tolist()
    for j in range(n_points):
        els = [pycolmap.TrackElement(img_l[k], idx_l[k]) for k in range(j * track, (j + 1) * track)]
        rec.add_point3D(xyz[j], pycolmap.Track(els), rgb[j])
    return rec


def timed(fn, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--images", type=int, default=10_000)
    ap.add_argument("--points", type=int, default=200_000)
    ap.add_argument("--track", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp)
        t0 = time.perf_counter()
        rec = build_model(args.images, args.points, args.track)
        rec.write(str(path))
        build = time.perf_counter() - t0
        size = sum(f.stat().st_size for f in path.iterdir()) / 1e6
        del rec
        # warm the file cache and check both read the same thing
        traj = read_colmap(path)
        peer = pycolmap.Reconstruction(str(path))
        assert len(traj) == peer.num_reg_images() and len(traj.metadata["points"]) == \
            peer.num_points3D()
        del peer
        runs = {"pycolmap": [], "camsmooth": [], "camsmooth, points=False": []}
        for _ in range(args.repeats):  # alternate, so load on the machine hits all alike
            runs["pycolmap"] += timed(lambda: pycolmap.Reconstruction(str(path)), 1)
            runs["camsmooth"] += timed(lambda: read_colmap(path), 1)
            runs["camsmooth, points=False"] += timed(lambda: read_colmap(path, points=False), 1)
    base = statistics.median(runs["pycolmap"])
    print(f"COLMAP binary import: {args.images:,} images, {args.points:,} points, "
          f"{args.points * args.track:,} observations ({size:.0f} MB; built with pycolmap in "
          f"{build:.1f} s)")
    print(f"pycolmap {pycolmap.__version__}, Python {platform.python_version()}, "
          f"{platform.machine()}, {args.repeats} alternating repeats\n")
    print("| reader | median (s) | best (s) | median / pycolmap |")
    print("|---|---:|---:|---:|")
    for name, ts in runs.items():
        med = statistics.median(ts)
        print(f"| {name} | {med:.3f} | {min(ts):.3f} | {med / base:.2f}x |")


if __name__ == "__main__":
    main()
