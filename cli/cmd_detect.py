"""`camsmooth detect INPUT -o poses.tum`: camera poses from AprilTag images or video.

Parses options and calls :func:`camsmooth.apriltag.pipeline.detect_trajectory`; writes the
trajectory (format from the extension or ``--format``) and a diagnostics side file.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from camsmooth.cli.common import (
    add_force,
    add_help,
    add_input_fps,
    add_no_progress,
    add_parser,
    add_quiet,
    add_workers,
    claim_outputs,
    nonnegative_float,
    positive_float,
    progress,
)
from camsmooth.errors import CamsmoothError
from camsmooth.lazy import optional_import
from camsmooth.wording import count

EXAMPLES = """\
examples:
  camsmooth detect frames/ --intrinsics camera.yaml --tag-id 0 --tag-size 0.165 -o poses.tum
  camsmooth detect match.mp4 --intrinsics photonvision.json --layout 2024-crescendo.json -o poses.tum
  camsmooth detect 'photos/*.jpg' --intrinsics calib.json --layout field.json --family 16h5 -o poses.json"""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_parser(
        sub, "detect",
        help="camera poses from AprilTag images or video",
        description="Detect AprilTags in images (a folder or glob) or a video and write the "
        "camera trajectory (world_from_cam). One tag (--tag-id: the world is that tag's frame: "
        "x right, y up, z out of the face) or a layout (--layout: WPILib field JSON, camsmooth "
        "layout JSON or an OpenCV grid board JSON). Single-tag flips are settled by a shortest "
        "path over time. Frames without a pose are gaps, listed in the diagnostics file.",
        epilog=EXAMPLES,
    )
    g = p.add_argument_group("main options")
    add_help(g)
    g.add_argument("input", metavar="INPUT", help="image folder, glob pattern (quoted) or video file")
    g.add_argument("-o", "--output", required=True, metavar="OUTPUT",
                   help="poses file (.tum, .json, ...; world_from_cam)")
    g.add_argument("--intrinsics", required=True, metavar="FILE",
                   help="camera calibration: OpenCV YAML/XML/JSON (camera_matrix or K, "
                   "distortion_coefficients or D, image_width/image_height), PhotonVision "
                   "calibration JSON (cameraIntrinsics, distCoeffs, resolution), a camsmooth camera "
                   "JSON, or COLMAP cameras.txt / cameras.bin (or a model folder holding one)")
    mode = g.add_mutually_exclusive_group(required=True)
    mode.add_argument("--tag-id", type=_tag_id, metavar="ID|auto",
                      help="single-tag mode: poses relative to this tag; auto: the tag seen in the "
                      "most frames (said on stderr)")
    mode.add_argument("--layout", metavar="FILE",
                      help="layout file: tag id -> pose (see docs/apriltag.md)")
    g.add_argument("--tag-size", type=float, default=None, metavar="M",
                   help="tag edge (the black square) in metres; needed for --tag-id and WPILib "
                   "layouts (other layouts carry their sizes)")
    g.add_argument("--family", default="36h11",
                   help="tag family: 16h5, 25h9, 36h10 or 36h11 (default; a layout's own family "
                   "wins over it)")
    g.add_argument("--format", default=None,
                   help="output format: tum, euroc, kitti, json, ... (default: from OUTPUT's extension)")
    add_input_fps(g, "default 30; a video given it is timed so instead of by its own timestamps",
                  old=("--fps",))
    g.add_argument("--time-from-name", action="store_true",
                   help="image times from the last number in each file name (seconds; "
                   ">= 16 digits: nanoseconds)")
    add_force(g)
    add_quiet(g)
    g = p.add_argument_group("detection")
    g.add_argument("--detector", choices=("opencv", "pupil"), default="opencv",
                   help="opencv aruco (default) or pupil-apriltags (optional extra)")
    g.add_argument("--refine", choices=("edges", "subpix", "apriltag", "none"), default="edges",
                   help="corner refinement: edges (default: lines fitted to the tag edges after "
                   "OpenCV's subpix; the most accurate), subpix (OpenCV's alone; corners sit "
                   "slightly inside the tag), apriltag (OpenCV's AprilTag refinement; slower), none")
    g.add_argument("--decimate", type=positive_float, default=1.0, metavar="K",
                   help="quad detection decimation (>= 1; 2 is faster on large frames; default 1: none)")
    g.add_argument("--reject-px", type=positive_float, default=4.0, metavar="PX",
                   help="layout mode: a tag whose RMS reprojection error under the joint pose "
                   "exceeds this many pixels is rejected (default 4)")
    g = p.add_argument_group("single-tag flips")
    g.add_argument("--disambiguation", choices=("path", "frame"), default="path",
                   help="single-tag flips: shortest path over time (default) or per-frame "
                   "lowest reprojection error")
    g.add_argument("--rotation-rate", type=positive_float, default=60.0, metavar="DEG/S",
                   help="expected camera rotation rate for the path cost, degrees per second "
                   "(default 60)")
    g.add_argument("--speed", type=positive_float, default=1.0, metavar="M/S",
                   help="expected camera speed for the path cost, metres per second (default 1)")
    g.add_argument("--sigma-px", type=nonnegative_float, default=None, metavar="PX",
                   help="corner noise for the path cost, pixels (default: estimated from the "
                   "reprojection errors)")
    g = p.add_argument_group("intrinsics")
    g.add_argument("--refine-intrinsics", choices=("none", "focal", "pinhole", "radial"),
                   default="none",
                   help="refine the intrinsics from the sequence itself before solving the poses "
                   "(a planar tag seen from several orientations determines them): focal (fx, "
                   "fy), pinhole (fx, fy, cx, cy) or radial (pinhole plus k1, k2). Used only "
                   "when the views constrain them to 1 percent; the summary says which "
                   "(default: none, the given intrinsics)")
    g.add_argument("--intrinsics-out", default=None, metavar="FILE",
                   help="write the intrinsics the poses were solved with (refined or given) "
                   "as OpenCV YAML")
    g = p.add_argument_group("output details and performance")
    g.add_argument("--diagnostics", default=None, metavar="FILE",
                   help="per-frame diagnostics JSON (default: OUTPUT with .diagnostics.json)")
    add_workers(g, "detection", "one per core")
    g.add_argument("--executor", default=None, metavar="SPEC",
                   help="where detection runs: process (default: local processes) or "
                   "dask://HOST:PORT (a dask.distributed scheduler)")
    add_no_progress(g)
    p.set_defaults(func=run)


def _tag_id(text: str) -> int | str:
    """A tag id (an integer >= 0) or ``auto``, for argparse."""
    if text == "auto":
        return text
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a tag id or 'auto', got {text!r}") from None
    if not 0 <= v <= 65535:  # camsmooth.apriltag.layouts.MAX_TAG_ID (not imported: --help stays light)
        raise argparse.ArgumentTypeError(f"a tag id is 0 to 65535, got {text[:40]!r}")
    return v


def _size_of_first_image(source) -> tuple[int, int] | None:  # noqa: ANN001
    cv2 = optional_import("cv2", "AprilTag detection")
    import numpy as np

    for frame in source:
        if isinstance(frame.data, bytes):
            img = cv2.imdecode(np.frombuffer(frame.data, np.uint8), cv2.IMREAD_GRAYSCALE)
        else:
            img = frame.data
        if img is not None:
            return int(img.shape[1]), int(img.shape[0])
    return None


def _calibration_line(record: dict, given) -> str:  # noqa: ANN001
    """The summary's ``intrinsics`` record as one line for the terminal."""
    if not record["accepted"]:
        return f"kept the given intrinsics: {record['reason']}"
    r = record["refined"]
    moved = ", ".join(f"{k} {getattr(given, k):.2f} -> {r[k]:.2f}" for k in ("fx", "fy", "cx", "cy")
                      if r[k] != getattr(given, k))
    return (f"intrinsics refined from {count(record['views'], 'view')}: {moved}; reprojection "
            f"{record['rms_before_px']:.3f} -> {record['rms_after_px']:.3f} px")


def run(args: argparse.Namespace) -> int:
    from camsmooth.apriltag import layouts
    from camsmooth.apriltag.detect import TagDetector
    from camsmooth.apriltag.intrinsics import read_intrinsics, write_intrinsics
    from camsmooth.apriltag.pipeline import detect_trajectory
    from camsmooth.apriltag.sources import open_source
    from camsmooth.io import guess_write_format, write
    from camsmooth.io.atomic import write_text
    from camsmooth.parallel import executor_from_spec

    if args.tag_size is not None and not (args.tag_size > 0 and math.isfinite(args.tag_size)):
        raise CamsmoothError(f"--tag-size must be a positive length in metres, got {args.tag_size}")
    fmt = args.format or guess_write_format(args.output)
    diag = Path(args.diagnostics) if args.diagnostics else \
        Path(args.output).with_name(Path(args.output).stem + ".diagnostics.json")
    claim_outputs(args.force, **{"-o": args.output, "--diagnostics": diag,
                                 "--intrinsics-out": args.intrinsics_out})
    detector = TagDetector(family=args.family, backend=args.detector, refine=args.refine,
                           decimate=args.decimate)
    if args.layout:
        layout = layouts.read_layout(args.layout, args.tag_size)
        if layout.family and layout.family != detector.family and args.family == "36h11":
            detector = TagDetector(family=layout.family, backend=args.detector,
                                   refine=args.refine, decimate=args.decimate)
    else:
        if args.tag_size is None:
            raise CamsmoothError("--tag-id needs --tag-size (the tag's edge in metres)")
        # with auto, the id is a placeholder: detection picks the tag seen most
        layout = layouts.Layout.single(0 if args.tag_id == "auto" else args.tag_id, args.tag_size,
                                       detector.family)
    source = open_source(args.input, fps=args.input_fps, time_from_name=args.time_from_name)
    try:
        camera = read_intrinsics(args.intrinsics)
    except CamsmoothError as exc:
        if "no image size" not in str(exc):
            raise
        size = _size_of_first_image(source)
        if size is None:
            raise CamsmoothError(f"{args.input}: no readable image") from None
        camera = read_intrinsics(args.intrinsics, image_size=size)
    workers = None if args.workers == "auto" else args.workers  # None: one per core
    with executor_from_spec(args.executor, workers) as ex:
        result = detect_trajectory(
            source, camera, layout, detector=detector, executor=ex,
            workers=workers if ex is None else None, progress=progress(args),
            total=len(source) or None, disambiguation=args.disambiguation,
            rotation_rate=math.radians(args.rotation_rate), speed=args.speed,
            sigma_px=args.sigma_px or None, reject_px=args.reject_px,
            refine_intrinsics=args.refine_intrinsics, single_tag=args.tag_id == "auto")
    s = result.summary
    if "tag_id" in s:
        layout = layouts.Layout.single(s["tag_id"], args.tag_size, detector.family)
    # what is said on stderr comes after every output is written: a write that fails is the
    # only line then, never after a line that reads as success
    said = []
    if "tag_id" in s:
        said.append(f"--tag-id auto: tag {s['tag_id']}, the one seen in the most frames")
    header = (f"camsmooth detect {args.input}: {s['posed']} of {count(s['frames'], 'frame')} posed, "
              f"{count(s['gaps'], 'gap')}; layout {layout.name}; world_from_cam")
    if fmt == "tum":
        write(result.trajectory, args.output, format=fmt, header=header)
    else:
        write(result.trajectory, args.output, format=fmt)
    if "intrinsics" in s:
        said.append(_calibration_line(s["intrinsics"], camera))
    if args.intrinsics_out:
        write_intrinsics(result.trajectory.cameras[0], args.intrinsics_out)
    frames = ",\n  ".join(json.dumps(f, separators=(",", ":")) for f in result.frames)
    write_text(diag, '{"summary": ' + json.dumps(s) + ',\n "frames": [\n  ' + frames + "\n ]}\n")
    if args.quiet:
        return 0
    for line in said:
        print(line, file=sys.stderr)
    print(f"{s['posed']} of {count(s['frames'], 'frame')} posed, {count(s['gaps'], 'gap')}"
          f"{' (' + str(s['unreadable']) + ' unreadable)' if s['unreadable'] else ''}; "
          f"median reprojection {s['median_reprojection_px']:.3f} px; "
          f"{count(s['changed_by_path'], 'flip')} settled by the path; "
          f"{s['rejected_tags']} tag observations rejected -> {args.output} (diagnostics: {diag})",
          file=sys.stderr)
    if args.tag_id is not None:
        # a single tag measures its position in the camera well, the camera centre less so
        import shlex

        out = Path(args.output)
        smooth_out = out.with_name(f"{out.stem}.smooth{out.suffix or '.tum'}")
        print(f"to smooth: camsmooth fit {shlex.quote(str(out))} -o {shlex.quote(str(smooth_out))} "
              "--smooth auto --smooth-frame camera", file=sys.stderr)
    return 0
