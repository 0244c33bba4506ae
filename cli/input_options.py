"""Command-line options that say how to read an input trajectory, for every format.

``add_input_arguments(parser)`` while building the parser; ``input_options(args)`` gives the
keyword options for ``camsmooth.read(args.input, format=..., **options)`` beside the
COLMAP importer's own (``colmap_input_options.import_options``). The options only parse and
check; the readers are in ``camsmooth.io``.
"""

from __future__ import annotations

import argparse
from typing import Any

from camsmooth.errors import CamsmoothError
from camsmooth.io.formats import READ_FORMATS, TIMED_FORMATS

__all__ = ["add_input_arguments", "input_format", "input_options"]


def add_input_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("input")
    g.add_argument("--input-format", choices=READ_FORMATS, default=None,
                   help="how to read INPUT (default: from its content and extension: EuRoC csv "
                   "by its header, KITTI by 12 numbers a line, a COLMAP file means its model folder)")
    g.add_argument("--strict", action="store_true",
                   help="refuse duplicate or unordered timestamps (default: keep the first of "
                   "a repeated stamp, sort unordered lines, and say so)")
    g.add_argument("--times", default=None, metavar="FILE",
                   help="KITTI input: the sequence's times.txt (seconds, one a line; default: "
                   "index / --input-fps, 10 Hz)")
    g.add_argument("--topic", default=None, metavar="TOPIC",
                   help="ROS bag input: the PoseStamped / Odometry topic, or /tf with --tf "
                   "(default: the only pose topic; several are listed)")
    g.add_argument("--tf", default=None, metavar="PARENT:CHILD",
                   help="ROS bag input: the pose of frame CHILD in frame PARENT from the tf tree "
                   "(e.g. map:camera)")


def input_format(args: argparse.Namespace) -> str:
    from camsmooth.io import guess_read_format

    return args.input_format or guess_read_format(args.input)


def input_options(args: argparse.Namespace) -> dict[str, Any]:
    """Reader options from the generic input flags; rejects flags the format does not take."""
    fmt = input_format(args)
    opts: dict[str, Any] = {}
    if args.strict:
        if fmt not in TIMED_FORMATS:
            raise CamsmoothError(f"--strict: only for timed input ({', '.join(TIMED_FORMATS)}); "
                                 f"{args.input} is {fmt}")
        opts["strict"] = True
    if args.times is not None:
        if fmt != "kitti":
            raise CamsmoothError(f"--times: only for KITTI poses; {args.input} is {fmt}")
        opts["times"] = args.times
    if args.topic is not None or args.tf is not None:
        if fmt != "bag":
            raise CamsmoothError(f"--topic/--tf: only for ROS bags; {args.input} is {fmt}")
        if args.topic is not None:
            opts["topic"] = args.topic
        if args.tf is not None:
            parent, sep, child = args.tf.partition(":")
            if not sep or not parent or not child:
                raise CamsmoothError(f"--tf: expected PARENT:CHILD (e.g. map:camera), got {args.tf!r}")
            opts["parent_frame"], opts["child_frame"] = parent, child
            opts.setdefault("topic", "/tf")
    return opts
