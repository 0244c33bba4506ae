"""`camsmooth synth SCENE -o DIR`: synthetic ground truth and noisy observations."""

from __future__ import annotations

import argparse
import json
import sys

from camsmooth.cli.common import bounded_int, nonnegative_float, positive_float, positive_int
from camsmooth.errors import CamsmoothError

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


# The scenes of camsmooth.synth.SCENES with its plugins loaded, named here so that --help
# needs no numpy (a test keeps the two the same).
SCENE_NAMES = ("flythrough", "gimbal", "handheld", "orbit", "tags", "turntable")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "synth",
        help="synthetic scene: ground truth, noisy poses, points, COLMAP model",
        description="Write a synthetic scene into DIR: gt.tum (ground truth), noisy.tum "
        "(observations after the noise flags), points.ply (coloured geometry), scene.json "
        "(every parameter) and a COLMAP model sparse/0 (noisy poses, tracks of the points "
        "each camera sees). Deterministic in --seed.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("scene", metavar="SCENE",
                   help=f"one of: {', '.join(SCENE_NAMES)}")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    g = p.add_argument_group("rate and length")
    g.add_argument("--fps", type=positive_float, default=30.0, help="frames per second")
    length = g.add_mutually_exclusive_group()
    length.add_argument("--frames", type=bounded_int(10_000_000, "frames"), help="number of frames")
    length.add_argument("--duration", type=positive_float,
                        help="seconds (default 10 when --frames is not given)")
    g.add_argument("--seed", type=int, default=0, help="random seed (scene and noise)")
    c = p.add_argument_group("camera")
    c.add_argument("--width", type=positive_int, default=1280, help="image width, pixels")
    c.add_argument("--height", type=positive_int, default=720, help="image height, pixels")
    c.add_argument("--fov", type=positive_float, default=60.0,
                   help="vertical field of view, degrees")
    c.add_argument("--points", type=bounded_int(10_000_000, "points"), default=20000,
                   help="number of scene points")
    n = p.add_argument_group("noise (applied to noisy.tum and the COLMAP poses)")
    for flag, field, default, text in NOISE_FLAGS:
        kind = fraction if field.endswith("fraction") else nonnegative_float
        n.add_argument(flag, type=kind, default=default, help=text)
    n.add_argument("--gaps", type=int, default=0, help="number of gaps (dropped runs)")
    n.add_argument("--noise-seed", type=int, default=None,
                   help="seed of the noise (default: --seed)")
    o = p.add_argument_group("outputs")
    o.add_argument("--no-colmap", action="store_true", help="skip the COLMAP model")
    o.add_argument("--max-observations", type=positive_int, default=800,
                   help="at most this many observed points per COLMAP image")
    o.add_argument("--pixel-noise", type=nonnegative_float, default=0.0,
                   help="pixels: noise of the COLMAP observations, standard deviation per axis")
    o.add_argument("--images", action="store_true",
                   help="also render AprilTag images of the ground truth into DIR/images")
    o.add_argument("--layout", metavar="FILE", help="tag layout for --images")
    o.add_argument("--blur", type=nonnegative_float, default=0.5,
                   help="pixels: Gaussian blur of the --images renders")
    o.add_argument("--image-noise", type=nonnegative_float, default=2.0,
                   help="grey levels (0-255): noise of the --images renders, std")
    o.add_argument("--force", action="store_true",
                   help="replace DIR even when it is a non-empty folder without scene.json")
    o.add_argument("--json", action="store_true", help="print scene.json to stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from camsmooth.synth.folder import write_scene_dir
    from camsmooth.synth.noise import NoiseModel, apply_noise
    from camsmooth.synth.scenes import make_scene
    from camsmooth.trajectory import Camera

    if (args.layout or args.blur != 0.5 or args.image_noise != 2.0) and not args.images:
        raise CamsmoothError("--layout, --blur and --image-noise need --images")
    if args.gaps < 0:
        raise CamsmoothError(f"--gaps must be >= 0, got {args.gaps}")
    if not args.fov < 180:
        raise CamsmoothError(f"--fov must be below 180 degrees, got {args.fov}")
    camera = Camera.from_fov(args.width, args.height, args.fov)
    scene = make_scene(args.scene, fps=args.fps, frames=args.frames, duration=args.duration,
                       seed=args.seed, camera=camera, n_points=args.points)
    model = NoiseModel(gaps=args.gaps, **{field: getattr(args, flag.lstrip("-").replace("-", "_"))
                                          for flag, field, _, _ in NOISE_FLAGS})
    noise_seed = args.seed if args.noise_seed is None else args.noise_seed
    noisy = apply_noise(scene.trajectory, model, seed=noise_seed, pivots=scene.targets)
    images = None
    if args.images:
        images = {"layout_path": args.layout, "blur_px": args.blur, "noise_std": args.image_noise}
    info = write_scene_dir(args.output, scene, noisy, colmap=not args.no_colmap,
                           max_observations=args.max_observations,
                           pixel_noise_px=args.pixel_noise, images=images, force=args.force,
                           progress=sys.stderr.isatty() and len(scene.trajectory) > 2000)
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        c = info["counts"]
        print(f"{args.output}: {scene.name}, {c['frames']} frames at {args.fps:g} fps "
              f"({c['kept']} observed, {c['dropped']} dropped, {c['outliers']} outliers, "
              f"{c['planar_flips']} planar flips, {c['sign_flips']} sign flips); "
              f"files: {', '.join(info['files'])}")
    return 0
