"""COLMAP import cost: ``camsmooth.read`` against pycolmap's own ``Reconstruction(path)``.

The model is written straight into COLMAP's binary layout (little endian, rigs.bin and
frames.bin included) with numpy, so that a large one takes seconds to build: by default
2,000 images, 900,000 points each seen by 6 images (5.4 M observations) and, per image,
half as many again 2D points without a 3D point (8.1 M 2D points, about 280 MB on disk), one
OPENCV camera. pycolmap reads it back once to check the counts and a few poses.

Each reader then runs in a fresh Python process (both processes import camsmooth, numpy and
pycolmap first, so that the difference is the reading alone), alternating, a few times:

* pycolmap: ``pycolmap.Reconstruction(path)`` (everything, as pycolmap users read a model);
* camsmooth: ``camsmooth.read(path)``: poses, names, cameras and the 3D points (xyz, rgb),
  with every binary file's structure and pose values checked.

The child reports the wall time of the call and its peak resident memory
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``) before and after it. Prints a markdown table:
median time, the median peak RSS of the process and the median growth of the peak during the
call, each with its ratio to pycolmap measured in the same run.

    .venv/bin/python benchmarks/bench_colmap_import.py [--images 2000] [--points 900000]
        [--track 6] [--unmatched 0.5] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

# numpy, pycolmap and camsmooth are imported where used: this process starts the measured
# ones, and Linux carries its peak RSS over into them (ru_maxrss survives exec).


_NO_POINT = 2**64 - 1  # COLMAP's "no 3D point" id of a 2D point
_OPENCV, _CAMERA_SENSOR = 4, 0  # COLMAP's camera model id and sensor type enums


def _observations(n_images: int, n_points: int, track: int, rng: np.random.Generator):
    """``(image, point)`` pairs, every point seen by ``track`` distinct images."""
    import numpy as np

    start = rng.integers(0, n_images, size=n_points)
    step = rng.integers(1, max(n_images // track, 2), size=n_points)  # distinct: step*track < N
    img = (start[:, None] + step[:, None] * np.arange(track)) % n_images
    return img.reshape(-1), np.repeat(np.arange(n_points), track)


def write_model(folder: Path, n_images: int, n_points: int, track: int, unmatched: float,
                seed: int = 0) -> tuple[dict[int, object], int]:
    """Write the binary model; returns a few poses (``image id -> (qvec wxyz, tvec)``) and
    the number of 2D points."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    u64 = np.array([0], "<u8")

    cams = np.array([(1, _OPENCV, 1920, 1080, (1500.0, 1500.0, 960.0, 540.0, 0.01, -0.02, 1e-3,
                                                1e-3))],
                    dtype=[("id", "<i4"), ("model", "<i4"), ("w", "<u8"), ("h", "<u8"),
                           ("params", "<f8", 8)])
    (folder / "cameras.bin").write_bytes(np.array([1], "<u8").tobytes() + cams.tobytes())
    rig = np.array([(1, 1, _CAMERA_SENSOR, 1)], dtype="<u4,<u4,<i4,<u4")
    (folder / "rigs.bin").write_bytes(np.array([1], "<u8").tobytes() + rig.tobytes())

    quats = Rotation.random(n_images, random_state=seed).as_quat()[:, [3, 0, 1, 2]]  # wxyz
    centres = rng.normal(size=(n_images, 3)) * 10
    R = Rotation.from_quat(quats[:, [1, 2, 3, 0]]).as_matrix()
    tvecs = -np.einsum("nij,nj->ni", R, centres)
    ids = np.arange(1, n_images + 1)
    frames = np.zeros(n_images, dtype=[("id", "<u4"), ("rig", "<u4"), ("q", "<f8", 4),
                                       ("t", "<f8", 3), ("n", "<u4"), ("type", "<i4"),
                                       ("sensor", "<u4"), ("data", "<u8")])
    frames["id"], frames["rig"], frames["q"], frames["t"] = ids, 1, quats, tvecs
    frames["n"], frames["type"], frames["sensor"], frames["data"] = 1, _CAMERA_SENSOR, 1, ids
    u64[0] = n_images
    (folder / "frames.bin").write_bytes(u64.tobytes() + frames.tobytes())

    img, pt = _observations(n_images, n_points, track, rng)
    order = np.argsort(img, kind="stable")
    bounds = np.searchsorted(img[order], np.arange(n_images + 1))
    p2d_index = np.empty(len(img), dtype=np.uint32)
    p2d = np.dtype([("xy", "<f8", 2), ("id", "<u8")])
    head = np.dtype([("id", "<u4"), ("q", "<f8", 4), ("t", "<f8", 3), ("cam", "<u4")])
    n_2d = 0
    with open(folder / "images.bin", "wb") as fh:
        u64[0] = n_images
        fh.write(u64.tobytes())
        for i in range(n_images):
            sel = order[bounds[i]:bounds[i + 1]]
            extra = int(round(unmatched * len(sel)))
            rec = np.zeros(len(sel) + extra, dtype=p2d)
            n_2d += len(rec)
            rec["xy"] = rng.uniform(0, 1000, size=(len(rec), 2))
            rec["id"][:len(sel)] = pt[sel] + 1
            rec["id"][len(sel):] = _NO_POINT
            perm = rng.permutation(len(rec))  # matched and unmatched keypoints interleaved
            rec = rec[perm]
            p2d_index[sel] = np.argsort(perm)[:len(sel)]
            h = np.array([(i + 1, quats[i], tvecs[i], 1)], dtype=head)
            u64[0] = len(rec)
            fh.write(h.tobytes() + f"frame_{i:06d}.jpg".encode() + b"\0" + u64.tobytes()
                     + rec.tobytes())

    # points3D: records sorted by id, as COLMAP writes them; the tracks are in point order
    by_point = np.argsort(pt, kind="stable")
    pts = np.zeros(n_points, dtype=[("id", "<u8"), ("xyz", "<f8", 3), ("rgb", "u1", 3),
                                    ("err", "<f8"), ("n", "<u8"),
                                    ("track", [("img", "<u4"), ("p2d", "<u4")], track)])
    pts["id"] = np.arange(1, n_points + 1)
    pts["xyz"] = rng.normal(size=(n_points, 3)) * 5
    pts["rgb"] = rng.integers(0, 256, size=(n_points, 3))
    pts["err"], pts["n"] = 0.5, track
    pts["track"]["img"] = (img[by_point] + 1).reshape(n_points, track)
    pts["track"]["p2d"] = p2d_index[by_point].reshape(n_points, track)
    u64[0] = n_points
    (folder / "points3D.bin").write_bytes(u64.tobytes() + pts.tobytes())
    return {int(k): (quats[k - 1], tvecs[k - 1]) for k in (1, n_images // 2, n_images)}, n_2d


_CHILD = """
import json, resource, sys, time
import numpy, pycolmap, camsmooth, camsmooth.io.colmap
which, path = sys.argv[1], sys.argv[2]
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = time.perf_counter()
got = pycolmap.Reconstruction(path) if which == "pycolmap" else camsmooth.read(path)
t1 = time.perf_counter()
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"s": t1 - t0, "peak_mb": peak / 1024, "growth_mb": (peak - base) / 1024}))
"""


def run_child(which: str, path: Path) -> dict[str, float]:
    out = subprocess.run([sys.executable, "-c", _CHILD, which, str(path)], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def check_model(path: Path, poses: dict[int, object], n_images: int, n_points: int) -> None:
    """pycolmap reads the model whole, and camsmooth's poses and points are pycolmap's."""
    import numpy as np
    import pycolmap

    import camsmooth

    rec = pycolmap.Reconstruction(str(path))
    assert rec.num_reg_images() == n_images and rec.num_points3D() == n_points
    traj = camsmooth.read(path)
    assert len(traj) == n_images and len(traj.points) == n_points
    for image_id, (q, t) in poses.items():
        pose = rec.images[image_id].cam_from_world()
        np.testing.assert_allclose(pose.rotation.quat, np.asarray(q)[[1, 2, 3, 0]], atol=1e-12)
        np.testing.assert_allclose(pose.translation, t, atol=1e-12)
        k = traj.image_ids.index(image_id)
        np.testing.assert_allclose(traj.positions[k], rec.images[image_id].projection_center(),
                                   atol=1e-9)
    cloud = traj.points
    for k in (0, n_points // 2, n_points - 1):
        p = rec.points3D[int(cloud.ids[k])]
        assert (cloud.xyz[k] == p.xyz).all() and (cloud.rgb[k] == p.color).all()


def build(args: argparse.Namespace) -> None:
    """The ``--build FOLDER`` child: write and check the model, print its counts as JSON."""
    path = Path(args.build)
    t0 = time.perf_counter()
    poses, n_2d = write_model(path, args.images, args.points, args.track, args.unmatched)
    seconds = time.perf_counter() - t0
    check_model(path, poses, args.images, args.points)  # also warms the file cache
    size = sum(f.stat().st_size for f in path.iterdir()) / 1e6
    print(json.dumps({"n_2d": n_2d, "mb": size, "s": seconds}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--images", type=int, default=2_000)
    ap.add_argument("--points", type=int, default=900_000)
    ap.add_argument("--track", type=int, default=6)
    ap.add_argument("--unmatched", type=float, default=0.5,
                    help="2D points without a 3D point, per observation (default 0.5)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--build", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.build:
        return build(args)
    readers = ("pycolmap", "camsmooth")
    with tempfile.TemporaryDirectory() as tmp:
        # built in a child too, so that this process stays small (see the imports)
        out = subprocess.run([sys.executable, __file__, "--build", tmp, "--images", str(args.images),
                              "--points", str(args.points), "--track", str(args.track),
                              "--unmatched", str(args.unmatched)],
                             check=True, capture_output=True, text=True).stdout
        model = json.loads(out.strip().splitlines()[-1])
        runs: dict[str, list[dict[str, float]]] = {r: [] for r in readers}
        for _ in range(args.repeats):  # alternate, so load on the machine hits both alike
            for r in readers:
                runs[r].append(run_child(r, Path(tmp)))
    print(f"COLMAP binary import: {args.images:,} images, {args.points:,} points, "
          f"{args.points * args.track:,} observations, {model['n_2d']:,} 2D points "
          f"({model['mb']:.0f} MB; written in {model['s']:.1f} s)")
    print(f"pycolmap {_version('pycolmap')}, numpy {_version('numpy')}, Python "
          f"{platform.python_version()}, {platform.machine()}; {args.repeats} alternating runs, "
          "one process each\n")
    print("| reader | time (s) | / pycolmap | peak RSS (MB) | / pycolmap | peak growth (MB) "
          "| / pycolmap |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    med = {r: {k: statistics.median(x[k] for x in runs[r]) for k in ("s", "peak_mb", "growth_mb")}
           for r in readers}
    base = {k: max(v, 1e-9) for k, v in med["pycolmap"].items()}
    for r in readers:
        m = med[r]
        print(f"| {r} | {m['s']:.2f} | {m['s'] / base['s']:.2f}x | {m['peak_mb']:.0f} | "
              f"{m['peak_mb'] / base['peak_mb']:.2f}x | {m['growth_mb']:.0f} | "
              f"{m['growth_mb'] / base['growth_mb']:.2f}x |")


def _version(package: str) -> str:
    from importlib.metadata import version

    return version(package)


if __name__ == "__main__":
    main()
