"""Command-line options of the fly-through: horizon, render camera, the output's world.

``cmd_fit`` calls, in this order::

    add_export_arguments(parser)                                    # building the parser
    shaping, write_options = export_options(args, path, source_traj)  # after camsmooth.fit
    out = shaping.shape(path.sample(...)); camsmooth.write(out, output, format=..., **write_options)

The options only parse and check; what they make is built by the library
(:class:`camsmooth.flythrough.Flythrough`, :func:`camsmooth.flythrough.write_options`).
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from camsmooth.cli.common import add_size, positive_float, vec3
from camsmooth.errors import CamsmoothError

if TYPE_CHECKING:
    from camsmooth.curves.path import PosePath
    from camsmooth.flythrough import Flythrough
    from camsmooth.trajectory import Trajectory

__all__ = ["add_export_arguments", "export_options"]


def fov_degrees(text: str) -> float:
    v = positive_float(text)
    if not v < 180:
        raise argparse.ArgumentTypeError(f"expected a field of view below 180 degrees, got {text!r}")
    return v


def add_export_arguments(parser: argparse.ArgumentParser) -> None:
    """Options for the fly-through: horizon, render camera, nerfstudio world, COLMAP output."""
    g = parser.add_argument_group("fly-through")
    g.add_argument("--level-horizon", action="store_true",
                   help="remove camera roll relative to the up direction")
    g.add_argument("--up", type=vec3, default=None, metavar="X,Y,Z",
                   help="world up direction for --level-horizon (default: estimated from the "
                   "input cameras)")
    g.add_argument("--fov", type=fov_degrees, default=None, metavar="DEG",
                   help="render camera vertical field of view in degrees (default: the input "
                   "camera's)")
    add_size(g, "render size", unless_given="the input camera's", old=("--resolution",))
    g = parser.add_argument_group("nerfstudio / COLMAP output")
    g.add_argument("--transforms", default=None, metavar="FILE",
                   help="the transforms.json the model was trained from (its applied_transform "
                   "is the first world change)")
    g.add_argument("--dataparser-transforms", default=None, metavar="FILE",
                   help="outputs/.../dataparser_transforms.json of the trained model (its "
                   "orientation, centring and scale)")
    g.add_argument("--ns-config", default=None, metavar="CONFIG",
                   help="outputs/.../config.yml of the trained model (as ns-render --load-config "
                   "takes it): its dataparser_transforms.json and its data's transforms.json, "
                   "instead of the two options above")
    g.add_argument("--nerfstudio-chain", choices=("auto", "modern", "legacy"), default="auto",
                   help="with both files: does the dataparser transform include the "
                   "applied_transform (modern: current nerfstudio) or not (legacy); default: "
                   "decided from the training cameras")
    g.add_argument("--colmap-text", action="store_true",
                   help="write the COLMAP model as text (.txt) instead of binary")
    g.add_argument("--colmap-points", choices=("source", "none"), default="source",
                   help="COLMAP output: keep the input model's 3D points (default) or none")


def export_options(
    args: argparse.Namespace, path: PosePath, source: Trajectory
) -> tuple[Flythrough, dict[str, Any]]:
    """``(shaping, write_options)``: the step that levels ``path``'s samples and gives them the
    render camera, and keyword options for ``camsmooth.write`` in the output's format."""
    from camsmooth.flythrough import ExportOptions, Flythrough, write_options
    from camsmooth.io import guess_write_format

    fmt = args.format or guess_write_format(args.output)
    shaping = Flythrough.for_path(path, source=source, level=args.level_horizon, up=args.up,
                                  fov=args.fov, resolution=args.size)
    if args.up is not None and not args.level_horizon:
        raise CamsmoothError("--up applies to --level-horizon")
    chain = args.nerfstudio_chain
    options = ExportOptions(
        transforms=args.transforms, dataparser_transforms=args.dataparser_transforms,
        ns_config=args.ns_config, legacy=None if chain == "auto" else chain == "legacy",
        colmap_text=bool(args.colmap_text), colmap_points=args.colmap_points == "source",
        force=bool(args.force),
    )
    return shaping, write_options(fmt, source, options)
