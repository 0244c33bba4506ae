"""Preview rendering throughput: 1280x720 frames, 100,000 points, 200 frustums.

Prints a markdown table (frames per second; ratio against the bare open3d loop measured in
the same run). Rows:

* bare open3d: the legacy ``Visualizer`` alone, same geometry, camera set per frame,
  float buffer captured and converted to uint8 (the floor camsmooth builds on);
* camsmooth frames, 1 and 2 processes: :func:`camsmooth.preview.frames.render_frames`
  (camera from the view planner, legend and caption drawn on every frame);
* camsmooth to MP4, 1 and 2 processes: the whole :func:`camsmooth.preview.preview` call,
  scene building and H.264 encoding included.

Usage: ``.venv/bin/python benchmarks/bench_preview.py [--frames 120] [--repeat 3]``

The multi-process rows run first: workers are forked only while the parent has not rendered
(later rows spawn theirs, a second or so of start-up included in their time).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from camsmooth import Camera, Trajectory  # noqa: E402
from camsmooth.geometry import rotations as rt  # noqa: E402
from camsmooth.preview import Points, preview  # noqa: E402
from camsmooth.preview.api import plan_view  # noqa: E402
from camsmooth.preview.frames import render_frames  # noqa: E402
from camsmooth.preview.overlay import Overlay  # noqa: E402
from camsmooth.preview.renderer import _o3d_mesh, import_open3d  # noqa: E402
from camsmooth.preview.scene import build_scene  # noqa: E402
from camsmooth.preview.views import view_matrices  # noqa: E402

W, H = 1280, 720


def scene_inputs(n_points: int = 100_000, n_poses: int = 200):
    rng = np.random.default_rng(0)
    a = np.linspace(0, 2 * np.pi, n_poses, endpoint=False)
    eye = np.stack([4 * np.cos(a), 4 * np.sin(a), 1.5 + 0.3 * np.sin(3 * a)], axis=1)
    m = view_matrices(eye, np.zeros(3), [0, 0, 1])
    traj = Trajectory(np.arange(n_poses) / 30.0, rt.quat_from_matrix(m[:, :3, :3]), eye,
                      cameras=Camera.from_fov(W, H, 50.0))
    xyz = rng.uniform([-5, -5, -0.5], [5, 5, 2.5], size=(n_points, 3))
    pts = Points(xyz, rng.uniform(0, 1, size=(n_points, 3)))
    return traj, pts


def bare_open3d(layout, plan) -> float:
    o3d = import_open3d()
    vis = o3d.visualization.Visualizer()
    vis.create_window(width=W, height=H, visible=False)
    for mesh in layout.scene.meshes:
        vis.add_geometry(_o3d_mesh(o3d, mesh))
    for p in layout.scene.points:
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.array(p.xyz)))
        pc.colors = o3d.utility.Vector3dVector(np.array(p.rgb))
        vis.add_geometry(pc)
    params = o3d.camera.PinholeCameraParameters()
    f = plan.camera.fy
    params.intrinsic = o3d.camera.PinholeCameraIntrinsic(W, H, f, f, W / 2 - 0.5, H / 2 - 0.5)
    ctr = vis.get_view_control()
    t = time.perf_counter()
    for m in plan.poses:
        ext = np.eye(4)
        ext[:3, :3] = m[:3, :3].T
        ext[:3, 3] = -m[:3, :3].T @ m[:3, 3]
        params.extrinsic = ext
        ctr.convert_from_pinhole_camera_parameters(params)
        vis.poll_events()  # the usual open3d loop (as in its examples)
        vis.update_renderer()
        buf = np.asarray(vis.capture_screen_float_buffer(do_render=True))
        _ = (buf * 255 + 0.5).astype(np.uint8)
    dt = time.perf_counter() - t
    vis.destroy_window()
    return len(plan.poses) / dt


def camsmooth_frames(layout, plan, overlay, workers: int) -> float:
    t = time.perf_counter()
    n = sum(1 for _ in render_frames(layout.scene, plan, overlay, workers=workers))
    return n / (time.perf_counter() - t)


def camsmooth_mp4(traj, pts, frames: int, workers: int) -> float:
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        r = preview(traj, Path(d) / "b.mp4", points=pts, frames=frames, width=W, height=H,
                    frustum_every=1, workers=workers, progress=False)
        return r.frames / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--repeat", type=int, default=1, help="best of this many runs per row")
    args = ap.parse_args()
    traj, pts = scene_inputs()
    layout = build_scene(traj, points=pts, frustum_every=1, marker=True)
    plan, times = plan_view(layout, traj, "orbit", args.frames, width=W, height=H)
    overlay = Overlay(layout.entries, None, "bench", tuple(f"t = {t:.2f} s" for t in times))
    # multi-process runs first: workers are forked only while this process has not rendered
    # (camsmooth.preview.frames), as in a `camsmooth preview` run
    def best(fn, *a):  # noqa: ANN001, ANN202 - best of --repeat: the machine is shared
        return max(fn(*a) for _ in range(args.repeat))

    two = best(camsmooth_frames, layout, plan, overlay, 2)
    two_mp4 = best(camsmooth_mp4, traj, pts, args.frames, 2)
    one = best(camsmooth_frames, layout, plan, overlay, 1)
    one_mp4 = best(camsmooth_mp4, traj, pts, args.frames, 1)
    bare = best(bare_open3d, layout, plan)
    rows = [
        ("bare open3d Visualizer loop (peer)", bare),
        ("camsmooth frames, 1 process", one),
        ("camsmooth frames, 2 processes", two),
        ("camsmooth preview to MP4, 1 process", one_mp4),
        ("camsmooth preview to MP4, 2 processes", two_mp4),
    ]
    base = bare
    print(f"\n{W}x{H}, {len(pts.xyz):,} points, {len(traj)} frustums, {args.frames} frames, "
          f"{os.cpu_count()} CPU cores\n")
    print("| pipeline | frames/s | vs bare open3d |")
    print("|---|---:|---:|")
    for name, fps in rows:
        print(f"| {name} | {fps:.1f} | {fps / base:.2f}x |")


if __name__ == "__main__":
    main()
