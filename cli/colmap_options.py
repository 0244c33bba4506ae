"""Command-line options of the COLMAP importer and the fly-through exporters, for ``fit``.

``cmd_fit`` calls, in this order::

    add_import_arguments(parser); add_export_arguments(parser)        # building the parser
    read_options = import_options(args)                                # -> camsmooth.read
    path, write_options = export_options(args, path, source_traj)      # after camsmooth.fit
    out = path.sample(...); camsmooth.write(out, output, format=..., **write_options)

The options only parse and check; the work is in the library (camsmooth.io.colmap,
camsmooth.io.nerfstudio, camsmooth.flythrough).
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from camsmooth.errors import CamsmoothError

if TYPE_CHECKING:
    from camsmooth.trajectory import Trajectory

from camsmooth.cli.common import positive_float, positive_int, vec3

__all__ = ["add_import_arguments", "import_options", "add_export_arguments", "export_options"]


def resolution(text: str) -> tuple[int, int]:
    """``'1920x1080'`` -> ``(1920, 1080)``, for argparse ``type=``."""
    try:
        w, h = (int(v) for v in text.lower().replace(",", "x").split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected WIDTHxHEIGHT, e.g. 1920x1080, got {text!r}") from None
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive WIDTHxHEIGHT, got {text!r}")
    return w, h


def fov_degrees(text: str) -> float:
    v = positive_float(text)
    if not v < 180:
        raise argparse.ArgumentTypeError(f"expected a field of view below 180 degrees, got {text!r}")
    return v


def add_import_arguments(parser: argparse.ArgumentParser) -> None:
    """Options for COLMAP (and transforms.json) input."""
    g = parser.add_argument_group("COLMAP input")
    g.add_argument("--order", choices=("name", "tour"), default=None,
                   help="image order: name (natural sort, default) or tour (a short path over "
                   "the views, for unordered photo collections)")
    g.add_argument("--time-from-name", action="store_true",
                   help="times in seconds from the last number in each image name "
                   "(e.g. 5.106.png)")
    g.add_argument("--input-fps", type=positive_float, default=None, metavar="F",
                   help="key times index / F seconds when the input has no times (default 30; KITTI: 10)")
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
    g.add_argument("--resolution", type=resolution, default=None, metavar="WxH",
                   help="render size in pixels (default: the input camera's)")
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
    args: argparse.Namespace, path: Any, source: Trajectory
) -> tuple[Any, dict[str, Any]]:
    """``(path, write_options)``: ``path`` wrapped so its samples are levelled and carry the
    render camera, and keyword options for ``camsmooth.write`` in the output's format."""
    from camsmooth.flythrough.shaping import Flythrough
    from camsmooth.io import guess_write_format

    fmt = args.format or guess_write_format(args.output)
    shaped = Flythrough(path, source=source, level=args.level_horizon, up=args.up,
                        fov=args.fov, resolution=args.resolution)
    if args.up is not None and not args.level_horizon:
        raise CamsmoothError("--up applies to --level-horizon")
    opts: dict[str, Any] = {}
    ns_files = {"--transforms": args.transforms,
                "--dataparser-transforms": args.dataparser_transforms, "--ns-config": args.ns_config}
    if fmt == "nerfstudio":
        opts["transforms"] = args.transforms
        opts["dataparser_transforms"] = args.dataparser_transforms
        if args.ns_config is not None:
            opts["ns_config"] = args.ns_config
        if source.metadata.get("format") == "colmap" and not any(ns_files.values()):
            import warnings

            warnings.warn("camera_path.json in the COLMAP model's own world: a trained nerfstudio "
                          "model lives in its dataparser's world, so give --ns-config "
                          "outputs/.../config.yml, or --dataparser-transforms "
                          "outputs/.../dataparser_transforms.json (with --transforms, its data's "
                          "transforms.json, for a model from an older nerfstudio), for ns-render "
                          "to place the cameras right", stacklevel=2)
        if args.nerfstudio_chain != "auto":
            opts["legacy"] = args.nerfstudio_chain == "legacy"
    else:
        wrong = [k for k, v in ns_files.items() if v is not None]
        if wrong:
            raise CamsmoothError(f"{', '.join(wrong)}: only for nerfstudio camera_path.json "
                                 "output")
    if fmt == "blender" and source.points is not None:
        opts["points"] = source.points  # the scene's points as a mesh beside the camera
    if fmt == "colmap":
        opts["text"] = bool(args.colmap_text)
        opts["force"] = bool(args.force)
        cloud = source.points
        if args.colmap_points == "source" and cloud is not None and len(cloud):
            opts["points"] = cloud.xyz
            opts["colors"] = cloud.rgb
    elif args.colmap_text:
        raise CamsmoothError("--colmap-text: only for COLMAP output")
    return shaped, opts
