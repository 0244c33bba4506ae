"""`camsmooth report INPUT [--reference GT] [-o DIR]`: the report page for the user's own file."""

from __future__ import annotations

import argparse

from camsmooth.cli.common import (
    add_force,
    add_fps,
    add_help,
    add_no_progress,
    add_parser,
    add_quiet,
    add_size,
    claim_outputs,
    nonnegative_float,
    positive_int,
    progress,
)
from camsmooth.cli.input_options import add_bag_arguments, bag_options
from camsmooth.errors import CamsmoothError

EXAMPLES = """\
examples:
  camsmooth report noisy.tum -o report/
  camsmooth report estimate.tum --reference gt.tum -o report/ --no-video
  camsmooth report sparse/0 --points sparse/0 -o model-report/"""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_parser(
        sub, "report",
        help="smooth a trajectory and show it on one page: 3D view, plots, previews, errors",
        description="Read INPUT (any format camsmooth reads), smooth it (fit --smooth auto), "
        "evaluate it against --reference when given, and write DIR/index.html: an interactive "
        "3D view (raw, smoothed, reference and fly-through, camera frusta, a time slider), what "
        "the smoothing did in words, APE/RPE tables, position and orientation over time with the "
        "rejected frames marked, and preview renders. The page works offline. An existing DIR "
        "is replaced only if camsmooth wrote it (or with --force).",
        epilog=EXAMPLES,
    )
    g = p.add_argument_group("main options")
    add_help(g)
    g.add_argument("input", metavar="INPUT", help="the trajectory: TUM, EuRoC, KITTI, COLMAP, ...")
    g.add_argument("--reference", metavar="GT", help="ground truth to evaluate against (optional)")
    g.add_argument("-o", "--output", default="report-out", metavar="DIR", help="output folder")
    g.add_argument("--align", choices=("none", "se3", "sim3", "scale"), default="none",
                   help="Umeyama alignment onto the reference, as camsmooth eval --align (se3 for "
                   "SLAM against motion capture)")
    g.add_argument("--max-diff", type=nonnegative_float, default=0.01, metavar="S",
                   help="largest time difference (s) of a matched pose pair")
    g = p.add_argument_group("pictures")
    g.add_argument("--points", metavar="PLY|MODEL",
                   help="scene points to draw (default: the input's own, for a COLMAP model)")
    g.add_argument("--frustum-every", type=positive_int, default=None, metavar="K",
                   help="a camera frustum every K-th frame in the 3D view (default: about 40 in all)")
    add_size(g, "preview size", default=(960, 540))
    add_fps(g, "of the fly-through and the videos", default=30.0)
    g.add_argument("--no-video", action="store_true", help="render stills only (faster)")
    add_no_progress(g)
    g = p.add_argument_group("ROS bags")
    add_bag_arguments(g, "", "INPUT")
    add_bag_arguments(g, "ref_", "--reference")
    add_force(p)
    add_quiet(p)
    p.set_defaults(func=run)


def _silent(line: str) -> None:
    """``-q``: the steps' lines are not shown."""


def run(args: argparse.Namespace) -> int:
    from camsmooth.io import guess_read_format
    from camsmooth.report import build_report

    claim_outputs(args.force, ("-o",), **{"-o": args.output})
    read_options = bag_options(args, args.input, guess_read_format(args.input))
    if args.reference is not None:
        reference_options = bag_options(args, args.reference, guess_read_format(args.reference), "ref_")
    elif args.ref_topic is not None or args.ref_tf is not None:
        raise CamsmoothError("--ref-topic/--ref-tf: give --reference, the bag they read")
    else:
        reference_options = {}
    res = build_report(
        args.input, args.output, reference=args.reference, points=args.points, alignment=args.align,
        max_diff=args.max_diff, fps=args.fps, size=args.size, frustum_every=args.frustum_every,
        video=not args.no_video, progress=progress(args), force=args.force,
        say=_silent if args.quiet else print, read_options=read_options,
        reference_options=reference_options,
    )
    if args.quiet:
        return 0
    print()
    for line in res.summary:
        print(line)
    print(f"\ndone in {res.timings_s['total']:.1f} s; open {res.index_html} in a browser")
    return 0
