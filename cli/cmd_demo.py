"""`camsmooth demo [-o DIR]`: the whole chain on a synthetic scene, shown in DIR/index.html."""

from __future__ import annotations

import argparse

from camsmooth.cli.common import (
    add_fps,
    add_help,
    add_no_progress,
    add_parser,
    add_quiet,
    add_size,
    nonnegative_int,
    positive_float,
    positive_int,
    progress,
)

EXAMPLES = """\
examples:
  camsmooth demo -o demo/
  camsmooth demo --scene handheld --seed 2 -o handheld-demo/ --size 1280x720"""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_parser(
        sub, "demo",
        help="synthesise, smooth, evaluate, render and plot a scene; writes DIR/index.html",
        description="The whole product in one command: synthesise a scene with ground truth "
        "and noisy observations, fit and smooth it, evaluate it, render an orbit preview and a "
        "follow-cam fly-through, plot motion and errors, and write DIR/index.html showing it "
        "all. An existing DIR is replaced only if an earlier demo wrote it.",
        epilog=EXAMPLES,
    )
    add_help(p)
    p.add_argument("-o", "--output", default="demo-out", metavar="DIR",
                   help="output folder (default demo-out)")
    p.add_argument("--scene", default="orbit", metavar="SCENE",
                   help="synthetic scene: orbit, flythrough, handheld, turntable, gimbal "
                   "(default orbit)")
    p.add_argument("--seed", type=nonnegative_int, default=0, metavar="N", help="random seed (default 0)")
    p.add_argument("--duration", type=positive_float, default=8.0, metavar="SEC",
                   help="length of the motion in seconds (default 8)")
    add_fps(p, "of the scene and the videos", default=30.0)
    add_size(p, "video size", default=(960, 540))
    p.add_argument("--orbit-frames", type=positive_int, default=150, metavar="N",
                   help="frames of the orbit video (default 150)")
    p.add_argument("--scene-points", type=positive_int, default=30000, metavar="N",
                   help="points in the synthetic scene (default 30000)")
    add_no_progress(p)
    add_quiet(p)
    p.set_defaults(func=run)


def _silent(line: str) -> None:
    """``-q``: the steps' lines are not shown."""


def run(args: argparse.Namespace) -> int:
    from camsmooth.demo import run_demo

    res = run_demo(
        args.output, scene=args.scene, seed=args.seed, duration_s=args.duration, fps=args.fps,
        size=args.size, orbit_frames=args.orbit_frames, n_points=args.scene_points,
        progress=progress(args), say=_silent if args.quiet else print,
    )
    if args.quiet:
        return 0
    print()
    print(f"{'':<20}{'APE transl. RMSE':>18}{'APE rot. RMSE':>15}{'ang. jerk RMS':>16}")
    def num(v: float | None, fmt: str, unit: str, width: int) -> str:
        return f"{format(v, fmt)} {unit}".rjust(width) if v is not None else "–".rjust(width)

    for r in res.rows:
        print(f"{r.trajectory:<20}{num(r.ape_translation_rmse_m, '.4f', 'm', 18)}"
              f"{num(r.ape_rotation_rmse_deg, '.3f', 'deg', 15)}"
              f"{num(r.angular_jerk_rms_deg_s3, '.0f', 'deg/s³', 16)}")
    print(f"\ndone in {res.timings_s['total']:.1f} s; results in {res.out_dir}/")
    print(f"open {res.index_html} in a browser (videos: orbit.mp4, follow.mp4; plots: "
          f"motion.png, errors.png)")
    return 0
