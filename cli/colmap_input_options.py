"""Command-line options of the COLMAP importer, for ``fit``.

``cmd_fit`` calls ``add_import_arguments(parser)`` while building the parser and
``import_options(args)`` for the keyword options of ``camsmooth.read(args.input, ...)``. The
options only parse and check; the reader is in ``camsmooth.io.colmap``.
"""

from __future__ import annotations

import argparse
from typing import Any

from camsmooth.cli.common import add_input_fps, positive_float, positive_int
from camsmooth.errors import CamsmoothError

__all__ = ["add_import_arguments", "import_options"]


def add_import_arguments(parser: argparse.ArgumentParser) -> None:
    """Options for COLMAP (and transforms.json) input."""
    g = parser.add_argument_group("COLMAP input")
    g.add_argument("--order", choices=("name", "tour"), default=None,
                   help="image order: name (natural sort, default) or tour (a short path over "
                   "the views, for unordered photo collections)")
    g.add_argument("--time-from-name", action="store_true",
                   help="times in seconds from the last number in each image name "
                   "(e.g. 5.106.png)")
    add_input_fps(g, "COLMAP, transforms.json, ns-export cameras: default 30; KITTI: 10")
    g.add_argument("--camera", type=positive_int, default=None, metavar="ID",
                   help="import the images of this COLMAP camera id (default: each rig's "
                   "first sensor)")
    g.add_argument("--tour-angle-weight", type=positive_float, default=None, metavar="W",
                   help="with --order tour: weight of viewing angle against distance "
                   "(default 1: a radian counts as one typical view spacing)")


def import_options(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword options for ``camsmooth.read(args.input, ...)``; rejects COLMAP-only options
    for other inputs."""
    from camsmooth.io import guess_read_format

    fmt = getattr(args, "input_format", None) or guess_read_format(args.input)
    given = {
        "--order": args.order is not None,
        "--time-from-name": bool(args.time_from_name),
        "--camera": args.camera is not None,
        "--tour-angle-weight": args.tour_angle_weight is not None,
    }
    if fmt == "colmap":
        opts: dict[str, Any] = {"order": args.order or "name",
                                "time_from_name": bool(args.time_from_name)}
        if args.input_fps is not None:
            opts["fps"] = args.input_fps
        if args.camera is not None:
            opts["camera"] = args.camera
        if args.tour_angle_weight is not None:
            if opts["order"] != "tour":
                raise CamsmoothError("--tour-angle-weight applies to --order tour")
            opts["tour_angle_weight"] = args.tour_angle_weight
        return opts
    wrong = [k for k, v in given.items() if v]
    if fmt in ("transforms", "kitti", "ns-cameras"):
        if wrong:
            raise CamsmoothError(f"{', '.join(wrong)}: only for COLMAP input")
        if fmt == "kitti" and args.input_fps is not None and getattr(args, "times", None):
            raise CamsmoothError("--input-fps and --times: give one (KITTI times come from one)")
        return {} if args.input_fps is None else {"fps": args.input_fps}
    if args.input_fps is not None:
        raise CamsmoothError(f"--input-fps: only for input without times (COLMAP, transforms.json, "
                             "KITTI, ns-export cameras); "
                             f"{args.input} has its own times")
    if wrong:
        raise CamsmoothError(f"{', '.join(wrong)}: only for COLMAP input")
    return {}
