"""``camsmooth fit INPUT -o OUTPUT``: fit a smooth path to poses and sample it."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

import camsmooth
from camsmooth.cli.common import (
    add_force,
    add_fps,
    add_help,
    add_no_progress,
    add_parser,
    add_quiet,
    add_workers,
    claim_outputs,
    nonnegative_float,
    positive_float,
    positive_int,
    progress,
)
from camsmooth.cli.input_options import add_input_arguments, input_format, input_options
from camsmooth.errors import CamsmoothError
from camsmooth.io.formats import BATCH_SUFFIXES, FORMATS
from camsmooth.vocabulary import CURVES, END_CONDITIONS, GAP_MODES, SMOOTH_FRAMES, SPEED_MODES, TANGENTS
from camsmooth.wording import count

if TYPE_CHECKING:
    from camsmooth.curves.retiming import Retiming
    from camsmooth.flythrough import Flythrough

MAX_LEVEL_S = 1e6  # a smoothing time scale beyond eleven days smooths nothing more

# --constant-speed MODE in the summary's words ("constant both speed" read as a typo)
SPEED_WORDS = {"rotation": "constant rotation speed", "position": "constant position speed",
               "both": "constant speed (rotation and position)"}

# --workers auto: one process below this many inputs. A spawned worker takes about a second
# to start (numpy, scipy); a smoothing fit of a few hundred poses takes less.
AUTO_BATCH_MIN = 8

# One rule for which frames are written, the same in every format (said in --help).
FRAMES_RULE = """\
Frames, the same in every format: --fps F puts one at 0, 1/F, 2/F, ... up to and including
the end (--duration, or the path's last time); --frames N spreads N from start to end, both
included. So --duration 10 --fps 30 is 301 frames, the path's first and last pose among them;
camera_path.json plays them at 30 fps (frame i at i/30 s, 10.03 s). A closed path (--end
closed) ends on its first pose again: camera_path.json, a loop, leaves that frame out (300)."""

DESCRIPTION = """\
Fit a smooth camera path to the poses in INPUT and write it, sampled, to OUTPUT.

INPUT: a TUM file (timestamp tx ty tz qx qy qz qw), a EuRoC csv, KITTI poses, a ROS bag,
camsmooth JSON, a nerfstudio camera_path.json or ns-export camera list, or a COLMAP model
(its folder or a file in it); chosen by content, or by --input-format. Absolute stamps
(Unix seconds, nanoseconds) are kept exactly and written back as they came.

OUTPUT: --format tum|euroc|kitti|json|nerfstudio|transforms|colmap|blender, or read from the
name: .tum/.txt TUM; .csv EuRoC; a .json whose name holds camera_path: nerfstudio's camera path
for ns-render; transforms.json: nerfstudio/instant-ngp transforms; .py: a Blender script
(blender --python it: a keyframed camera, and the scene points);
any other .json: camsmooth JSON; no extension: a COLMAP model folder. KITTI needs --format.

Many trajectories at once: INPUT a quoted glob ('runs/*.tum') or a folder of trajectory
files (one that is not a COLMAP model); OUTPUT is then a folder with one file per input,
named after it, in --format (default tum); --workers / --executor spread the fits.

Without --smooth the path passes through every key (Shoemake's spherical Bezier for the
orientation, C1 cubics for the positions, both aware of uneven key times; --curve c2 makes
both C2, with continuous angular acceleration). Without --frames,
--fps or --duration the path is sampled at the input's own times.

""" + FRAMES_RULE

EXAMPLES = """\
examples:
  camsmooth fit poses.tum -o smooth.tum --frames 900 --constant-speed
  camsmooth fit poses.tum -o loop.json --end closed --fps 30
  camsmooth fit noisy.tum -o clean.tum --smooth auto
  camsmooth fit mav0/state_groundtruth_estimate0/data.csv -o smooth.csv --fps 200
  camsmooth fit poses/00.txt --times sequences/00/times.txt -o smooth.txt --format kitti
  camsmooth fit run.bag --topic /orb_slam/pose -o run.tum
  camsmooth fit 'fleet/*.tum' -o smoothed/ --smooth auto --workers 4"""

def register(sub: argparse._SubParsersAction) -> None:
    p = add_parser(sub, "fit", help="fit a smooth path to poses and sample it",
                   description=DESCRIPTION, epilog=EXAMPLES)
    g = p.add_argument_group("main options")
    add_help(g)
    g.add_argument("input", metavar="INPUT",
                   help="poses: TUM, EuRoC csv, KITTI, ROS bag, JSON, nerfstudio, or a COLMAP model "
                   "(its folder or a file in it); a quoted glob or a folder of files for many at once")
    g.add_argument("-o", "--output", required=True, metavar="OUTPUT",
                   help="where to write the sampled path (a folder for many inputs)")
    g.add_argument("--format", choices=FORMATS,
                   help="output format (default: from OUTPUT's extension, see above; many inputs: tum)")
    when = g.add_mutually_exclusive_group()
    when.add_argument("--frames", type=positive_int, metavar="N",
                      help="N frames evenly from the first to the last key time, both included "
                      "(default: one frame per input pose, at its time)")
    add_fps(when, "of the output: a frame every 1/F seconds (default: the input's own times)")
    g.add_argument("--duration", type=positive_float, metavar="S",
                   help="seconds: the output clock runs from 0 to S over the whole path, with --fps "
                   "or --frames (default: the input's own clock)")
    g.add_argument("--smooth", metavar="LEVEL|auto",
                   help="approximate noisy poses instead of interpolating them: LEVEL is a time scale "
                   "in seconds (the path ignores wiggles shorter than it; 0 to 1e6), auto picks it "
                   "from the data's noise (default: no smoothing, the path passes through every key)")
    g.add_argument("--end", choices=END_CONDITIONS, default="natural",
                   help="end condition: natural (zero acceleration; default), clamped (at rest), "
                   "closed (a loop back to the first pose)")
    g.add_argument("--constant-speed", nargs="?", const="both", choices=SPEED_MODES,
                   help="re-time the frames to constant speed along the path: of the rotation, the "
                   "position, or both weighed by --length-scale (default: off; given alone: both)")
    add_force(g)
    add_quiet(g)

    g = p.add_argument_group("sampling")
    g.add_argument("--length-scale", type=positive_float, metavar="M",
                   help="metres per radian weighing rotation against translation for --constant-speed "
                   "both (default: the path's translation length over its rotation length)")
    g.add_argument("--ease", type=nonnegative_float, default=0.0, metavar="FRAC",
                   help="ease in and out: fraction of the duration spent speeding up / slowing down "
                   "at each end (0 to 0.5; default 0: none)")
    g.add_argument("--exact", action="store_true",
                   help="evaluate De Casteljau exactly instead of the fast table (default: the "
                   "table, within 1e-10 rad)")

    g = p.add_argument_group("the curve")
    g.add_argument("--curve", choices=CURVES, default="bezier",
                   help="bezier: Shoemake's spherical Bezier (C1: angular acceleration jumps at the "
                   "keys; default); c2: continuous angular acceleration, with cubic-spline positions")
    g.add_argument("--position-tangents", choices=TANGENTS,
                   help="bessel (smooth; the default with --curve bezier), pchip (no overshoot between "
                   "close keys, per axis) or spline (C2; the default with --curve c2)")
    g.add_argument("--keys", default="all", metavar="all|every:K|auto",
                   help="which poses are keys: all (default), every K-th, or auto (with --smooth: "
                   "the fewest keys within --tolerance)")
    g.add_argument("--gaps", choices=GAP_MODES, default="split",
                   help="at a step longer than 4 median steps: split (cross on the shortest arc between "
                   "the gap's ends, never past them; with --smooth each side is smoothed on its own; "
                   "default) or bridge (one smooth curve and one fit across)")
    g.add_argument("--smooth-frame", choices=SMOOTH_FRAMES, default="world",
                   help="with --smooth: smooth the camera centres (world, default) or the translation "
                   "in the camera frame, t = -R c (camera: best for poses relative to one tag at the "
                   "origin, such as single-tag 'camsmooth detect' output)")
    g.add_argument("--tolerance", metavar="DEG,M",
                   help="with --keys auto: how far the curve may stray from the smoothed data, in "
                   "degrees and metres (default: 0.1,0.005)")
    add_input_arguments(p)
    _add_extension_options(p)
    g = p.add_argument_group("many trajectories (INPUT a glob or a folder)")
    add_workers(g, "fitting", f"one below {AUTO_BATCH_MIN} inputs, else one per core")
    g.add_argument("--executor", default=None, metavar="SPEC",
                   help="where the fits run: process (default: local processes) or dask://HOST:PORT "
                   "(a dask.distributed scheduler)")
    add_no_progress(g)
    p.set_defaults(func=run)


def _add_extension_options(p: argparse.ArgumentParser) -> None:
    """Options of the COLMAP importer and the fly-through exporters."""
    from camsmooth.cli import colmap_input_options, flythrough_options

    colmap_input_options.add_import_arguments(p)
    flythrough_options.add_export_arguments(p)


def _parse_smooth(text: str | None) -> float | str | None:
    if text is None:
        return None
    if text == "auto":
        return "auto"
    try:
        v = float(text)
    except ValueError:
        raise CamsmoothError(f"--smooth: expected a level >= 0 or 'auto', got {text!r}") from None
    if not v >= 0:
        raise CamsmoothError(f"--smooth: expected a level >= 0, got {text!r}")
    if not v <= MAX_LEVEL_S:
        raise CamsmoothError(f"--smooth: a level is a time scale in seconds, at most {MAX_LEVEL_S:g}; "
                             f"got {text!r}")
    return v


def _parse_tolerance(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        deg, m = (float(v) for v in text.split(","))
    except ValueError:
        raise CamsmoothError(f"--tolerance: expected DEG,M (for example 0.5,0.01), got {text!r}") from None
    if not (deg > 0 and m > 0):
        raise CamsmoothError(f"--tolerance: both parts must be positive, got {text!r}")
    return deg, m


def run(args: argparse.Namespace) -> int:
    fit_options = _fit_options(args)
    if args.duration is not None and args.frames is None and args.fps is None:
        raise CamsmoothError("--duration needs --fps or --frames to say how many frames to write")
    batch = camsmooth.io.batch_inputs(args.input)
    if batch is not None:
        return _run_batch(args, batch, fit_options)
    if args.workers != "auto" or args.executor is not None:
        raise CamsmoothError("--workers and --executor are for many trajectories (INPUT a glob or a folder)")
    fmt = args.format or camsmooth.io.guess_write_format(args.output)
    claim_outputs(args.force, ("-o",) if fmt == "colmap" else (), **{"-o": args.output})  # before the work
    from camsmooth.cli import flythrough_options

    traj = camsmooth.read(args.input, format=input_format(args), **_read_options(args))
    _say_output_format(traj, fmt, args)
    path = camsmooth.fit(traj, **fit_options)
    shaping, export_options = flythrough_options.export_options(args, path, traj)
    if fmt == "nerfstudio":
        out, extra = _camera_path_frames(path, shaping, traj, args)
        export_options.update(extra)
    else:
        out = _sample(path, traj, args, shaping)
    camsmooth.write(out, args.output, format=fmt, **export_options)
    if not args.quiet:
        print(_summary(traj, path, out, args), file=sys.stderr)
    return 0


def _say_output_format(traj: camsmooth.Trajectory, fmt: str, args: argparse.Namespace) -> None:
    """One warning when the output's name turns KITTI poses into another format: a ``.txt``
    is TUM by its name, and KITTI input written there would change format without a word."""
    if args.format is None and traj.metadata.get("format") == "kitti" and fmt != "kitti":
        import warnings

        warnings.warn(f"{args.output} is written as {fmt.upper()} (its name says so); give --format kitti "
                      "to keep KITTI poses", stacklevel=2)


def _read_options(args: argparse.Namespace, source: object = None) -> dict:
    """The reader's keyword arguments for INPUT, or for the batch input ``source``."""
    from camsmooth.cli import colmap_input_options

    if source is not None:
        args = argparse.Namespace(**{**vars(args), "input": str(source)})
    options = colmap_input_options.import_options(args)
    options.update(input_options(args))
    return options


def _fit_options(args: argparse.Namespace) -> dict:
    """The keyword arguments of ``camsmooth.fit`` that the options ask for."""
    smooth = _parse_smooth(args.smooth)
    tolerance = _parse_tolerance(args.tolerance)
    options: dict = {"keys": args.keys, "end": args.end, "position": args.position_tangents, "smooth": smooth,
                     "curve": args.curve, "gaps": args.gaps}
    if args.smooth_frame != "world":
        if smooth is None:
            raise CamsmoothError("--smooth-frame applies with --smooth")
        options["position_frame"] = args.smooth_frame
    if tolerance is not None:
        if args.keys != "auto":
            raise CamsmoothError("--tolerance applies to --keys auto")
        options["tolerance"] = (tolerance[0], tolerance[1])
    return options


def _sample(path: camsmooth.PosePath, traj: camsmooth.Trajectory, args: argparse.Namespace,
            shaping: Flythrough | None = None) -> camsmooth.Trajectory:
    # Without --frames/--fps/--duration: the input's own times (not the path's keys, which
    # smoothing and keyframe reduction choose for themselves).
    own_times = args.frames is None and args.fps is None and args.duration is None
    out = path.sample(traj.times if own_times else None, n=args.frames, fps=args.fps,
                      duration=args.duration, **_retiming(args))
    if shaping is not None:
        out = shaping.shape(out)
    if own_times and args.constant_speed is None and not args.ease and traj.names is not None:
        # one frame per input image, at its time: keep what names it (transforms.json
        # file paths, COLMAP image ids)
        out = out.replace(names=traj.names, image_ids=traj.image_ids)
    return out


def _retiming(args: argparse.Namespace) -> dict:
    """``PosePath.sample``'s options for how the frames move along the path."""
    return {"constant_speed": args.constant_speed, "length_scale": args.length_scale,
            "ease": args.ease, "exact": args.exact}


def _timing(path: camsmooth.PosePath, args: argparse.Namespace, duration: float | None) -> Retiming:
    """How the frames' clock runs along ``path`` (``_retiming``'s options, on ``duration``)."""
    return path.retiming(duration=duration, constant_speed=args.constant_speed,
                         length_scale=args.length_scale, ease=args.ease)


def _camera_path_frames(path: camsmooth.PosePath, shaping: Flythrough, traj: camsmooth.Trajectory,  # noqa: ANN202
                        args: argparse.Namespace):
    """The frames of a nerfstudio camera path and the writer's ``fps`` / ``is_cycle``.

    The frames are the ones every format gets (:data:`FRAMES_RULE`): ``--duration 10 --fps
    30`` is 301 frames, at 0, 1/30, ..., 10 s. ns-render plays frame ``i`` at ``i / fps``
    (``seconds = N / fps``), so with ``fps`` one over the frames' step (``--fps``, else the
    writer's median step) each frame is on screen at its own time, the last (the path's
    end) for one step. A closed path (``--end closed``) is a loop whose end is its first pose
    again: the frame there is left out (one lap, 300 frames, the first pose not repeated)
    and the file says ``is_cycle``, as nerfstudio's viewer writes loops. The path's keys go
    with them, timed as the frames pass them, for the viewer's keyframes."""
    frames = _sample(path, traj, args, shaping)
    closed = args.end == "closed"
    end = float(args.duration if args.duration is not None else path.t_end)
    if closed and len(frames) > 1 and abs(float(frames.times[-1]) - end) <= 1e-9 * max(1.0, abs(end)):
        frames = frames.select(list(range(len(frames) - 1)))
    keys = shaping.keys(path, _timing(path, args, args.duration))
    return frames, {"fps": args.fps, "is_cycle": closed, "keyframes": keys}


def _run_batch(args: argparse.Namespace, inputs: list, fit_options: dict) -> int:
    """Fit every input on its own (in parallel), write one file each into the folder OUTPUT."""
    from pathlib import Path

    from camsmooth.io.atomic import atomic_dir
    from camsmooth.parallel import default_workers, executor_from_spec

    fmt = args.format or "tum"
    if fmt not in BATCH_SUFFIXES:
        raise CamsmoothError(f"--format {fmt}: many trajectories are written as one of "
                             f"{', '.join(BATCH_SUFFIXES)}")
    names: dict[str, Path] = {}
    for source in inputs:
        name = source.stem + BATCH_SUFFIXES[fmt]
        if name in names:
            raise CamsmoothError(f"{names[name]} and {source} would both be written as {name}: "
                                 "rename one, or fit them apart")
        names[name] = source
    claim_outputs(args.force, ("-o",), **{"-o": args.output})
    # all read first: a bad file is one line before any work
    trajectories = [camsmooth.read(f, format=args.input_format, **_read_options(args, f)) for f in inputs]
    workers = args.workers
    if workers == "auto":
        workers = 1 if len(inputs) < AUTO_BATCH_MIN else min(default_workers(), len(inputs))
    with executor_from_spec(args.executor, workers) as executor:
        paths = camsmooth.fit_many(trajectories, executor=executor, workers=workers,
                                   progress=progress(args), **fit_options)
    with atomic_dir(args.output, force=args.force) as tmp:
        for name, traj, path in zip(names, trajectories, paths):
            out = _sample(path, traj, args)
            camsmooth.write(out, tmp / name, format=fmt)
            if not args.quiet:
                sm = path.report.smoothing if path.report is not None else None
                how = f", smoothing level {sm.rotation_level_s:.3g} s" if sm is not None else ""
                print(f"{names[name]}: {count(len(traj), 'pose')} -> {count(len(out), 'frame')}{how}",
                      file=sys.stderr)
    if not args.quiet:
        print(f"wrote {count(len(inputs), 'trajectory')} into {args.output}", file=sys.stderr)
    return 0


def _summary(
    traj: camsmooth.Trajectory, path: camsmooth.PosePath, out: camsmooth.Trajectory, args: argparse.Namespace
) -> str:
    """What was read, fitted and written, for the terminal."""
    from camsmooth.timebase import describe_span

    lines = [f"read {count(len(traj), 'pose')} from {args.input} "
             f"({describe_span(traj.times[0], traj.times[-1], traj.time_origin)})"]
    # COLMAP inputs: what was imported, what was skipped and why (a JSON file written from a
    # COLMAP read carries the same report, but that is not what this run read)
    imported = traj.import_report
    if imported is not None and input_format(args) == "colmap":
        lines.append(imported.summary())
    if path.report is not None:  # lift, smoothing, keyframes
        lines += path.report.summary_lines()
    lines.append(
        f"path: {count(len(path.knots), 'key')}, end={args.end}, "
        f"{describe_span(path.t_start, path.t_end, path.time_origin)}"
    )
    how = f", {SPEED_WORDS[args.constant_speed]}" if args.constant_speed else ""
    lines.append(f"wrote {count(len(out), 'frame')}{how} to {args.output}")
    return "\n".join(lines)
