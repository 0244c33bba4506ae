"""`camsmooth preview PATH -o preview.mp4|preview.png|scene.rrd`: an open3d render of a camera
path, or a rerun recording of it."""

from __future__ import annotations

import argparse
from pathlib import Path

from camsmooth.cli.common import (
    add_force,
    add_fps,
    add_help,
    add_no_progress,
    add_parser,
    add_quiet,
    add_size,
    add_workers,
    bounded_int,
    claim_outputs,
    finite_float,
    positive_float,
    progress,
    vec3,
)
from camsmooth.cli.input_options import add_bag_arguments, read_trajectory
from camsmooth.errors import CamsmoothError
from camsmooth.wording import count

VIEW_HELP = (
    "orbit: a camera circling the scene while a marker rides the path; top: from above; "
    "follow: through the path's own cameras (the fly-through; needs points); "
    "fixed: from --eye towards --target"
)


EXAMPLES = """\
examples:
  camsmooth preview smooth.tum -o orbit.mp4 --raw noisy.tum --points scene/points.ply
  camsmooth preview smooth.tum -o top.png --view top --reference gt.tum
  camsmooth preview smooth.tum -o sheet.png --view follow --sheet 4x3"""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_parser(
        sub, "preview",
        help="render a camera path with open3d (MP4 video or PNG)",
        description="Render a camera path offscreen with open3d: the path as a thick tube with "
        "camera frustums, the reference and raw input in their own colours, the scene points, "
        "a legend. MP4 (H.264, plays in browsers) or PNG (one still, or a contact sheet).",
        epilog=EXAMPLES,
    )
    g = p.add_argument_group("main options")
    add_help(g)
    g.add_argument("path", metavar="PATH",
                   help="the camera path: TUM file, camsmooth JSON or COLMAP model folder")
    g.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="preview.mp4 (video), preview.png (still / contact sheet) or scene.rrd "
                   "(a rerun recording to scrub through in rerun's viewer; the 'rerun' extra)")
    g.add_argument("--view", choices=("orbit", "top", "follow", "fixed"), default="orbit",
                   help=VIEW_HELP)
    g.add_argument("--reference", metavar="GT", help="reference (ground-truth) trajectory, drawn green")
    g.add_argument("--raw", metavar="RAW", help="raw input poses, drawn blue")
    g.add_argument("--points", metavar="POINTS",
                   help="scene points: a .ply file or a COLMAP model folder (default: PATH's "
                   "own points when PATH is a COLMAP model)")
    add_size(g, "output size", unless_given="1280x720; follow: the path's camera")
    g.add_argument("--frames", type=bounded_int(100_000, "frames"), metavar="N",
                   help="frames to render (default: orbit/top/fixed 120, follow every pose)")
    add_fps(g, "of the video", default=30.0)
    g.add_argument("--time", type=finite_float, metavar="SEC",
                   help="for a PNG still: seconds after the path's start (default: the middle)")
    add_force(g)
    add_quiet(g)
    g = p.add_argument_group("the view")
    g.add_argument("--eye", type=vec3, metavar="X,Y,Z",
                   help="camera position for --view fixed, world metres (needed there)")
    g.add_argument("--target", type=vec3, metavar="X,Y,Z",
                   help="point looked at for --view fixed, world metres (default: the scene centre)")
    g.add_argument("--up", type=vec3, metavar="X,Y,Z",
                   help="world up direction (default: guessed from the cameras' image-up)")
    g.add_argument("--elevation", type=finite_float, default=30.0, metavar="DEG",
                   help="orbit height above the horizon in degrees (default 30)")
    g = p.add_argument_group("what is drawn")
    g.add_argument("--keys", metavar="KEYS", help="key poses: drawn as darker frustums")
    g.add_argument("--sheet", metavar="COLSxROWS",
                   help="PNG contact sheet of COLS x ROWS frames spread over the path (default: one "
                   "still)")
    g.add_argument("--color-by", choices=("speed",),
                   help="colour the path tube by speed (default: one colour)")
    g.add_argument("--frustum-every", type=int, metavar="K",
                   help="a frustum every K-th pose (default: about 24 in all; 0: none)")
    g.add_argument("--point-size", type=positive_float, default=2.0, metavar="PX",
                   help="point size in pixels (default 2)")
    g.add_argument("--title", help="text at the top right of every frame (default: the view; "
                   "'' for none)")
    g.add_argument("--allow-outside", action="store_true",
                   help="for a .rrd: also read input images whose names in the file point outside "
                   "the dataset folder (absolute or with '..'; refused by default)")
    g = p.add_argument_group("ROS bags")
    add_bag_arguments(g, "", "PATH")
    add_bag_arguments(g, "ref_", "--reference")
    g = p.add_argument_group("performance")
    add_workers(g, "render", "1 below 4 cores or 60 frames, where a second process was measured "
                "not to help; else one per two cores, at most 4")
    add_no_progress(g)
    p.set_defaults(func=run)


def _read(path: str | None, args: argparse.Namespace | None = None, prefix: str | None = None):  # noqa: ANN202
    """``path`` read; with ``args``, with the bag flags of ``prefix`` (``""``: --topic/--tf of
    PATH, ``"ref_"``: --ref-topic/--ref-tf of --reference)."""
    if path is None:
        return None
    if args is not None:
        return read_trajectory(args, path, prefix)
    from camsmooth.io import read

    return read(path)


def run(args: argparse.Namespace) -> int:
    from camsmooth.preview import preview

    claim_outputs(args.force, **{"-o": args.output})
    traj = _read(args.path, args, "")
    if args.frustum_every is not None and args.frustum_every < 0:
        raise CamsmoothError(f"--frustum-every must be 0 or more, got {args.frustum_every}")
    if args.view != "fixed" and args.eye is not None:
        raise CamsmoothError("--eye is for --view fixed")
    points = args.points
    if points is None and Path(args.path).is_dir():
        points = traj.points if traj.points is not None else args.path
    if args.output.lower().endswith(".rrd"):  # a rerun recording instead of a render
        from camsmooth.preview import record

        recorded = record(traj, args.output, reference=_read(args.reference, args, "ref_"),
                          raw=_read(args.raw), keys=_read(args.keys), points=points, up=args.up,
                          frustum_every=args.frustum_every, point_size=args.point_size,
                          allow_outside=args.allow_outside)
        if not args.quiet:
            print(recorded.summary())
        return 0
    w, h = args.size if args.size else (None, None)
    result = preview(
        traj,
        args.output,
        reference=_read(args.reference, args, "ref_"),
        raw=_read(args.raw),
        keys=_read(args.keys),
        points=points,
        view=args.view,
        frames=args.frames,
        fps=args.fps,
        width=w,
        height=h,
        eye=args.eye,
        target=args.target,
        up=args.up,
        elevation_deg=args.elevation,
        color_by=args.color_by,
        frustum_every=args.frustum_every,
        sheet=args.sheet,
        at_time=args.time,
        workers=args.workers,
        point_size=args.point_size,
        title=args.title,
        progress=progress(args),
    )
    if args.quiet:
        return 0
    print(
        f"wrote {result.path} ({count(result.frames, 'frame')}, "
        f"{result.width}x{result.height}, {result.seconds:.1f} s, {count(result.workers, 'process')})"
    )
    return 0
