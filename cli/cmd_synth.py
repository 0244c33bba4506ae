"""`camsmooth synth SCENE -o DIR`: synthetic ground truth and noisy observations."""

from __future__ import annotations

import argparse
import json

from camsmooth.cli.common import (
    FORCE_HELP,
    add_fps,
    add_help,
    add_no_progress,
    add_parser,
    add_quiet,
    add_size,
    add_size_sides,
    bounded_int,
    claim_outputs,
    nonnegative_float,
    nonnegative_int,
    positive_float,
    positive_int,
    progress,
    size_of,
)
from camsmooth.errors import CamsmoothError
from camsmooth.vocabulary import SCENE_NAMES
from camsmooth.wording import count

NOISE_FLAGS = (
    # flag, NoiseModel field, default, help (unit first)
    ("--rot-noise", "rotation_deg", 0.0,
     "degrees: isotropic rotation noise, standard deviation per axis of the rotation vector"),
    ("--pos-noise", "position_m", 0.0, "metres: position noise, standard deviation per axis"),
    ("--outliers", "outlier_fraction", 0.0, "fraction 0-1 of frames made outliers"),
    ("--outlier-rot", "outlier_rotation_deg", 20.0,
     "degrees: rotation added to each outlier, about a random axis"),
    ("--outlier-pos", "outlier_position_m", 0.5,
     "metres: displacement added to each outlier, in a random direction"),
    ("--planar-flips", "planar_flip_fraction", 0.0,
     "fraction 0-1 of frames with a planar-pose (single AprilTag IPPE) flip"),
    ("--planar-flip-angle", "planar_flip_deg", 30.0,
     "degrees: how far a planar flip swings the camera about the point it looks at"),
    ("--sign-flips", "sign_flip_fraction", 0.0,
     "fraction 0-1 of frames whose quaternion is negated (same rotation)"),
    ("--time-jitter", "time_jitter_s", 0.0,
     "seconds: timestamp noise, standard deviation (clipped to keep the order)"),
    ("--drop", "drop_fraction", 0.0, "fraction 0-1 of frames dropped at random"),
    ("--gap-length", "gap_s", 1.0, "seconds: length of each gap (see --gaps)"),
)


def fraction(text: str) -> float:
    """A number in [0, 1], for argparse ``type=``."""
    v = nonnegative_float(text)
    if v > 1:
        raise argparse.ArgumentTypeError(f"expected a fraction in [0, 1], got {text!r}")
    return v


# the noise flags shown among the main options; the others go to the noise group
MAIN_NOISE = ("--rot-noise", "--pos-noise")


EXAMPLES = """\
examples:
  camsmooth synth handheld -o scene/ --duration 10 --fps 30
  camsmooth synth orbit -o orbit/ --pos-noise 0.01 --outliers 0.05 --seed 3
  camsmooth synth tags -o tags/ --images --frames 60"""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_parser(
        sub, "synth",
        help="synthetic scene: ground truth, noisy poses, points, COLMAP model",
        description="Write a synthetic scene into DIR: gt.tum (ground truth), noisy.tum "
        "(observations after the noise flags), points.ply (coloured geometry), scene.json "
        "(every parameter) and a COLMAP model sparse/0 (noisy poses, tracks of the points "
        "each camera sees). Deterministic in --seed.",
        epilog=EXAMPLES,
    )
    g = p.add_argument_group("main options")
    add_help(g)
    g.add_argument("scene", metavar="SCENE", help=f"one of: {', '.join(SCENE_NAMES)}")
    g.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="output folder (replaced when everything in it is camsmooth's, unchanged)")
    length = g.add_mutually_exclusive_group()
    length.add_argument("--frames", type=bounded_int(10_000_000, "frames"), metavar="N",
                        help="number of frames (default: --duration times --fps)")
    length.add_argument("--duration", type=positive_float, metavar="S",
                        help="length in seconds (default 10 when --frames is not given)")
    add_fps(g, "of the scene", default=30.0)
    g.add_argument("--seed", type=nonnegative_int, default=0, metavar="N",
                   help="random seed (scene and noise)")
    noise = {flag: (field, default, text) for flag, field, default, text in NOISE_FLAGS}
    for flag in MAIN_NOISE:
        _noise_flag(g, flag, *noise[flag])
    g.add_argument("--images", action="store_true",
                   help="also render AprilTag images of the ground truth into DIR/images")
    g.add_argument("--no-colmap", action="store_true", help="skip the COLMAP model sparse/0")
    g.add_argument("--force", action="store_true", help=FORCE_HELP.replace("OUTPUT", "DIR"))
    add_quiet(g, has_json=True)
    c = p.add_argument_group("camera")
    add_size(c, "image size", default=(1280, 720))
    add_size_sides(c)  # the old --width PX, --height PX
    c.add_argument("--fov", type=positive_float, default=60.0, metavar="DEG",
                   help="vertical field of view in degrees (below 180)")
    c.add_argument("--points", type=bounded_int(10_000_000, "points"), default=20000, metavar="N",
                   help="number of scene points")
    n = p.add_argument_group("noise (applied to noisy.tum and the COLMAP poses)")
    for flag, (field, default, text) in noise.items():
        if flag not in MAIN_NOISE:
            _noise_flag(n, flag, field, default, text)
    n.add_argument("--gaps", type=int, default=0, metavar="N", help="number of gaps (dropped runs)")
    n.add_argument("--noise-seed", type=nonnegative_int, default=None, metavar="N",
                   help="seed of the noise (default: --seed)")
    o = p.add_argument_group("the COLMAP model")
    o.add_argument("--max-observations", type=positive_int, default=800, metavar="N",
                   help="at most this many observed points per COLMAP image")
    o.add_argument("--pixel-noise", type=nonnegative_float, default=0.0, metavar="PX",
                   help="pixels: noise of the COLMAP observations, standard deviation per axis")
    o = p.add_argument_group("tag images (with --images)")
    o.add_argument("--layout", metavar="FILE",
                   help="tag layout file (default: one 10 cm tag36h11, id 0, at the origin)")
    o.add_argument("--blur", type=nonnegative_float, default=0.5, metavar="PX",
                   help="pixels: Gaussian blur of the renders")
    o.add_argument("--image-noise", type=nonnegative_float, default=2.0, metavar="GREY",
                   help="grey levels (0-255): noise of the renders, standard deviation")
    o = p.add_argument_group("output details")
    o.add_argument("--json", action="store_true",
                   help="print scene.json to stdout (instead of the one-line summary)")
    add_no_progress(o)
    p.set_defaults(func=run)


def _noise_flag(group: argparse._ArgumentGroup, flag: str, field: str, default: float, text: str) -> None:
    """One of :data:`NOISE_FLAGS` in ``group``."""
    kind = fraction if field.endswith("fraction") else nonnegative_float
    unit = "fraction" if field.endswith("fraction") else field.rsplit("_", 1)[1]
    metavar = {"fraction": "FRAC", "deg": "DEG", "m": "M", "s": "S"}[unit]
    group.add_argument(flag, type=kind, default=default, metavar=metavar, help=text)


def run(args: argparse.Namespace) -> int:
    from camsmooth.synth.folder import write_scene_dir
    from camsmooth.synth.noise import NoiseModel, apply_noise
    from camsmooth.synth.scenes import make_scene
    from camsmooth.trajectory import Camera

    claim_outputs(args.force, ("-o",), **{"-o": args.output})  # before any work
    if (args.layout or args.blur != 0.5 or args.image_noise != 2.0) and not args.images:
        raise CamsmoothError("--layout, --blur and --image-noise need --images")
    if args.gaps < 0:
        raise CamsmoothError(f"--gaps must be >= 0, got {args.gaps}")
    if not args.fov < 180:
        raise CamsmoothError(f"--fov must be below 180 degrees, got {args.fov}")
    camera = Camera.from_fov(*size_of(args), args.fov)
    scene = make_scene(args.scene, fps=args.fps, frames=args.frames, duration=args.duration,
                       seed=args.seed, camera=camera, n_points=args.points)
    model = NoiseModel(gaps=args.gaps, **{field: getattr(args, flag.lstrip("-").replace("-", "_"))
                                          for flag, field, _, _ in NOISE_FLAGS})
    noise_seed = args.seed if args.noise_seed is None else args.noise_seed
    noisy = apply_noise(scene.trajectory, model, seed=noise_seed, pivots=scene.targets)
    images = None
    if args.images:
        images = {"layout_path": args.layout, "blur_px": args.blur, "noise_std": args.image_noise,
                  "progress": progress(args)}
    info = write_scene_dir(args.output, scene, noisy, colmap=not args.no_colmap,
                           max_observations=args.max_observations,
                           pixel_noise_px=args.pixel_noise, images=images, force=args.force,
                           progress=progress(args))
    if args.json:
        print(json.dumps(info, indent=2))
    elif not args.quiet:
        c = info["counts"]
        print(f"{args.output}: {scene.name}, {count(c['frames'], 'frame')} at {args.fps:g} fps "
              f"({c['kept']} observed, {c['dropped']} dropped, {count(c['outliers'], 'outlier')}, "
              f"{count(c['planar_flips'], 'planar flip')}, {count(c['sign_flips'], 'sign flip')}); "
              f"files: {', '.join(info['files'])}")
    return 0
