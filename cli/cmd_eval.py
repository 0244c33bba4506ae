"""`camsmooth eval ESTIMATE --reference GT`: APE, RPE and smoothness against a reference."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from camsmooth.cli.common import (
    add_force,
    add_help,
    add_parser,
    add_quiet,
    claim_outputs,
    nonnegative_float,
    positive_float,
)
from camsmooth.cli.input_options import add_bag_arguments, read_trajectory
from camsmooth.vocabulary import DELTA_UNITS, PLOT_MODES, POSE_RELATIONS
from camsmooth.wording import count

# evo_rpe's letters for the delta units, beside the library's words
DELTA_LETTERS = {"f": "frames", "m": "meters", "d": "degrees", "r": "radians", "s": "seconds"}
DELTA_UNIT_WORDS = (*DELTA_LETTERS, *DELTA_UNITS)


def register(sub: argparse._SubParsersAction) -> None:
    p = add_parser(
        sub, "eval",
        help="errors of an estimate against a reference (APE, RPE, smoothness)",
        description="Associate ESTIMATE with the reference by time, optionally align it "
        "(Umeyama SE(3)/Sim(3), or the scale only), and report absolute and relative pose "
        "errors (translation in metres, rotation in degrees, and evo's full |E - I|; the same "
        "definitions as evo_ape/evo_rpe) and "
        "smoothness (angular speed, acceleration, jerk). Inputs: TUM, EuRoC csv, KITTI poses, "
        "ROS bags, camsmooth JSON or a COLMAP model, told apart by content; absolute stamps "
        "(Unix seconds, nanoseconds) are matched exactly across formats. Two trajectories of one "
        "ROS bag as evo takes them: camsmooth eval bag BAG REF_TOPIC EST_TOPIC (bag2 for ROS 2; "
        "camsmooth reads either by content), topics or evo's tf ids /tf:PARENT.CHILD.",
        epilog="examples:\n"
        "  camsmooth eval groundtruth.txt estimate.txt -a\n"
        "  camsmooth eval bag ROS_example.bag groundtruth S-PTAM -a\n"
        "  camsmooth eval bag2 run/ /tf:map.base_link /orb/pose -as -d 100 -u m\n"
        "  camsmooth eval est.bag --topic /orb/pose --reference gt.bag --ref-tf world:vicon",
    )
    g = p.add_argument_group("main options")
    add_help(g)
    g.add_argument("paths", nargs="+", metavar="PATH",
                   help="ESTIMATE with --reference GT; or, as evo_ape/evo_rpe take them, "
                   "[tum|euroc|kitti|bag] GT ESTIMATE (reference first), or bag|bag2 BAG "
                   "REF_TOPIC EST_TOPIC (topics or tf ids of one bag)")
    g.add_argument("--reference", metavar="GT",
                   help="the ground truth (a pose file or COLMAP model; or give it with -r, or as "
                   "the first of two PATHs)")
    g.add_argument("-r", dest="r_value", metavar="GT|RELATION",
                   help="ground truth (as --reference), or evo's pose relation: trans_part (the "
                   "default relation), angle_deg (angle_rad) or full (|E - I| of the SE(3) error, "
                   "unit-less) picks the statistic printed first and the error the --plot map is "
                   "coloured by; camsmooth always reports translation and rotation, and full in --json")
    g.add_argument("--align", choices=("none", "se3", "sim3", "scale"), default="none",
                   help="Umeyama alignment of the estimate onto the reference; scale: the "
                   "Sim(3) scale only, p' = s p (evo's -s without -a)")
    g.add_argument("--associate", choices=("nearest", "interpolate", "path"), default="nearest",
                   help="nearest: nearest reference pose within --max-diff (as evo); "
                   "interpolate: slerp/linear between reference poses at the estimate's times; "
                   "path: the reference fitted as a camsmooth path")
    g.add_argument("--json", action="store_true", help="print the report as JSON (instead of tables)")
    g.add_argument("-o", "--output", metavar="REPORT.json", help="also write the JSON report")
    g.add_argument("--plot", metavar="FILE.png",
                   help="plot the errors and the angular speed over time (FILE.png), evo's "
                   "trajectory map coloured by the APE (FILE.map.png) and the APE/RPE "
                   "statistics (FILE.stats.png)")
    add_force(g)
    add_quiet(g, shows_progress=False, has_json=True)
    g = p.add_argument_group("association")
    g.add_argument("--max-diff", "--t_max_diff", type=nonnegative_float, default=0.01, metavar="S",
                   help="seconds: largest time difference for nearest association")
    g.add_argument("--max-gap", type=positive_float, default=None, metavar="S",
                   help="seconds: reference gaps longer than this are not interpolated (default: 5 "
                   "times the median reference interval)")
    g.add_argument("--offset", "--t_offset", type=float, default=0.0, metavar="S",
                   help="seconds added to the estimate's timestamps before association")
    g.add_argument("--duplicates", choices=("all", "first"), default="all",
                   help="rows that repeat a stamp exactly: all counts every row of the files, as "
                   "evo does (nearest association); first uses the first row of each stamp only")
    g.add_argument("--strict", action="store_true",
                   help="refuse duplicate or unordered timestamps (default: sort unordered rows "
                   "and use repeated ones as --duplicates says, with a warning, as evo reads such "
                   "files)")
    g = p.add_argument_group("ROS bags")
    add_bag_arguments(g, "", "ESTIMATE")
    add_bag_arguments(g, "ref_", "reference")
    g = p.add_argument_group("relative pose error (RPE)")
    g.add_argument("-d", "--delta", type=positive_float, default=1.0, metavar="D",
                   help="RPE pose distance, in --delta-unit (default 1)")
    g.add_argument("-u", "--delta-unit", "--delta_unit", choices=DELTA_UNIT_WORDS, default="f",
                   metavar="{f,m,d,r,s}",
                   help="unit of --delta, as evo_rpe's: f frames (the default), m metres travelled "
                   "(KITTI's per 100 m: -d 100 -u m), d degrees or r radians turned (pairs picked "
                   "on the aligned estimate, as evo); and camsmooth's own s, seconds (evo has none). "
                   "The words frames, meters, degrees, radians, seconds are taken too")
    g.add_argument("-t", "--delta-tol", "--delta_tol", type=nonnegative_float, default=0.1, metavar="TOL",
                   help="with --all-pairs (and -u s), how far a pair may be from --delta, as a "
                   "fraction of it (default 0.1, evo's)")
    g.add_argument("--all-pairs", "--all_pairs", action="store_true",
                   help="RPE over all pairs (i, i+delta) instead of consecutive ones")
    g = p.add_argument_group("evo's spellings")
    g.add_argument("-a", "--align_origin_umeyama", dest="evo_align", action="store_true",
                   help="as evo: align SE(3) (-as: Sim(3), with scale); --align se3")
    g.add_argument("-s", "--correct_scale", dest="evo_scale", action="store_true",
                   help="as evo: with -a correct the scale too (Sim(3)); alone, correct "
                   "the scale only (--align scale)")
    g = p.add_argument_group("more")
    g.add_argument("--keys", metavar="KEYS",
                   help="the keys ESTIMATE was interpolated through: report how far it misses "
                   "them (key-hit error; ESTIMATE interpolated at the key times)")
    g.add_argument("--plot-mode", "--plot_mode", choices=PLOT_MODES, default="xyz",
                   help="the plane of the --plot map (first axis horizontal), or xyz in 3D "
                   "(evo's default)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from camsmooth.errors import CamsmoothError
    from camsmooth.evaluation import evaluate
    from camsmooth.io.stamps import KEPT_FIRST

    _evo_habits(args)
    if args.delta_unit == "frames" and args.delta != int(args.delta):
        raise CamsmoothError(f"--delta in frames must be a whole number, got {args.delta:g}")
    plots: dict[str, Any] = {}
    if args.plot:
        from camsmooth.evaluation.plots import check_plot_path, evaluation_plot_paths

        check_plot_path(args.plot)  # before any work
        plots = evaluation_plot_paths(args.plot)
    claim_outputs(args.force, **{"-o": args.output, "--plot": plots.get("errors"),
                                 "--plot (map)": plots.get("map"),
                                 "--plot (statistics)": plots.get("stats")})
    held = _HeldRepeats()
    try:
        est = held.read(read_trajectory, args, args.estimate, "", strict=args.strict)
        ref = held.read(read_trajectory, args, args.reference, "ref_", strict=args.strict)
        # the keys are interpolated (one row a stamp): their reader's own warning is right
        keys = read_trajectory(args, args.keys, None, strict=args.strict) if args.keys else None
        report = evaluate(est, ref, association=args.associate, max_diff=args.max_diff,
                          offset=args.offset, max_gap=args.max_gap, alignment=args.align,
                          delta=int(args.delta) if args.delta_unit == "frames" else args.delta,
                          delta_unit=args.delta_unit, all_pairs=args.all_pairs,
                          delta_tol=args.delta_tol, keys=keys, duplicates=args.duplicates)
    except BaseException:
        held.say(KEPT_FIRST)
        raise
    held.say(_repeats_used(args))
    d = report.to_dict()
    d["sources"] = {"estimate": str(args.estimate), "reference": str(args.reference)}
    if args.output or args.json:
        d = _finite_report(d)
    if args.output:
        from camsmooth.io.atomic import write_text

        write_text(args.output, json.dumps(d, indent=2, allow_nan=False) + "\n")
    if args.plot:
        from camsmooth.evaluation.plots import plot_evaluation, plot_map, plot_stats

        plot_evaluation(report, plots["errors"])
        plot_map(report, plots["map"], plot_mode=args.plot_mode, relation=args.relation)
        plot_stats(report, plots["stats"], relation=args.relation)
    if args.json:
        print(json.dumps(d, indent=2, allow_nan=False))
    elif not args.quiet:
        _print_table(d, args.relation)
    return 0


def _finite_report(d: dict[str, Any]) -> dict[str, Any]:
    """The report with NaN and infinities as ``null``, said once: Python's ``json`` would
    write them as ``NaN`` / ``Infinity``, which no JSON reader takes."""
    import warnings

    from camsmooth.io.text import finite_json

    d, keys = finite_json(d)
    if keys:
        more = f" and {len(keys) - 1} more" if len(keys) > 1 else ""
        warnings.warn(f"{keys[0]}{more} of the report are not finite numbers (float64 overflowed "
                      "computing them: stamps or coordinates of extreme size); written as null", stacklevel=2)
    return d


READ_FORMAT_WORDS = ("tum", "euroc", "kitti", "bag")
BAG_WORDS = ("bag", "bag2")  # evo's subcommands for ROS 1 and ROS 2 bags: BAG REF_TOPIC EST_TOPIC


class _HeldRepeats:
    """The inputs' duplicate-stamp warnings, held until the evaluation has used the rows, so
    that they say what was used (every row, as evo, or the first of each stamp); every other
    warning of a reader passes on at once."""

    def __init__(self) -> None:
        self.found: list[Any] = []

    def read(self, fn: Any, *args: Any, **kwargs: Any) -> Any:
        import warnings

        from camsmooth.io.stamps import RepeatedStampWarning

        caught: list[warnings.WarningMessage] = []
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                return fn(*args, **kwargs)
        finally:
            for w in caught:
                if isinstance(w.message, RepeatedStampWarning):
                    self.found.append(w.message.found)
                else:  # through the filters again (-q silences them)
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)

    def say(self, used: str) -> None:
        import warnings

        from camsmooth.io.stamps import RepeatedStampWarning

        for found in self.found:
            warnings.warn(RepeatedStampWarning(found, used), stacklevel=2)
        self.found.clear()


def _repeats_used(args: argparse.Namespace) -> str:
    """What the evaluation did with the rows that repeat a stamp, for their warning."""
    if args.associate != "nearest":
        return f"used the first (--associate {args.associate} takes one pose a stamp)"
    if args.duplicates == "all":
        return "counted every row, as evo does (--duplicates first uses the first only)"
    return "used the first (--duplicates first)"


def _evo_habits(args: argparse.Namespace) -> None:
    """Read evo's spellings into camsmooth's options: the reference-first positional form,
    ``-r`` as the pose relation, ``-a``/``-as``, ``f``/``s`` delta units."""
    from camsmooth.errors import CamsmoothError

    paths = list(args.paths)
    if paths[0] in BAG_WORDS and len(paths) == 4:
        # evo's `evo_ape bag BAG REF_TOPIC EST_TOPIC`: both trajectories from one bag
        for flag, value in (("--topic", args.topic), ("--ref-topic", args.ref_topic),
                            ("--tf", args.tf), ("--ref-tf", args.ref_tf), ("--reference", args.reference)):
            if value is not None:
                raise CamsmoothError(f"{paths[0]} BAG REF_TOPIC EST_TOPIC names both trajectories; "
                                     f"{flag} is for ESTIMATE --reference GT")
        args.ref_topic, args.topic = paths[2], paths[3]
        paths = [paths[1], paths[1]]
    elif paths[0] in BAG_WORDS and len(paths) == 2:
        raise CamsmoothError(f"{paths[0]} BAG REF_TOPIC EST_TOPIC, as evo takes them: give both topics")
    elif paths[0] in READ_FORMAT_WORDS + BAG_WORDS and len(paths) == 3:
        paths = paths[1:]  # the format word: camsmooth tells formats by content
    args.relation = "trans_part"
    reference = args.reference
    if args.r_value is not None:
        if args.r_value in POSE_RELATIONS:
            args.relation = args.r_value
        elif args.r_value in ("rot_part", "point_distance"):
            raise CamsmoothError(f"-r {args.r_value}: camsmooth reports translation (trans_part), "
                                 "rotation (angle_deg, angle_rad) and full errors; choose one of those")
        elif reference is not None:
            raise CamsmoothError("-r and --reference both name a reference: give one")
        else:
            reference = args.r_value
    if reference is None:
        if len(paths) != 2:
            raise CamsmoothError("give the reference: ESTIMATE --reference GT, or GT ESTIMATE as evo "
                                 "takes them")
        reference, estimate = paths
    elif len(paths) == 1:
        estimate = paths[0]
    else:
        raise CamsmoothError(f"with --reference, give one ESTIMATE, got {len(paths)} paths")
    args.reference, args.estimate = reference, estimate
    if args.evo_align or args.evo_scale:
        if args.align != "none":
            flag = "-a" if args.evo_align else "-s"
            raise CamsmoothError(f"--align and {flag} both align: give one")
        # as evo: -a SE(3), -as Sim(3), -s alone the Sim(3) scale only
        args.align = ("sim3" if args.evo_scale else "se3") if args.evo_align else "scale"
    args.delta_unit = DELTA_LETTERS.get(args.delta_unit, args.delta_unit)


def _fmt(v: Any) -> str:
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float) and not math.isfinite(v):
        return "-"
    return f"{v:.6g}"


def _print_table(d: dict[str, Any], relation: str = "trans_part") -> None:
    import sys

    from rich.console import Console
    from rich.table import Table

    # a pipe or a file gets the whole table, not rich's 80-column default
    console = Console(width=None if sys.stdout.isatty() else 120)
    a = d["association"]
    al = d["alignment"]
    lines = [
        f"estimate {d['sources']['estimate']}  vs  reference {d['sources']['reference']}",
        f"association: {a['method']}"
        + (f" (max diff {a['max_diff_s']:g} s)" if "max_diff_s" in a else
           f" (reference evaluated at the estimate's times, max gap {a['max_gap_s']:.3g} s)")
        + f"; matched {a['matched']}, unmatched estimate poses {a['unmatched_estimate']}"
        + (f", unused reference poses {a['unmatched_reference']}"
           if "unmatched_reference" in a else ""),
        f"alignment: {al['kind']}"
        + ("" if al["kind"] == "none" else
           f" (scale {al['scale']:.6g} only)" if al["kind"] == "scale" else
           f" (rotation {al['rotation_angle_deg']:.4g} deg, translation "
           f"[{', '.join(f'{v:.4g}' for v in al['translation_m'])}] m, scale {al['scale']:.6g})"),
    ]
    for line in lines:
        console.print(line, highlight=False, markup=False)
    r = d["rpe"]
    from camsmooth.evaluation.pairs import delta_words

    console.print(f"RPE over {delta_words(r['delta'], r['delta_unit'])}, {r['pairs']} pairs "
                  "(std and min in --json)", highlight=False, markup=False)
    cols = ("rmse", "mean", "median", "max", "count")
    t = Table()
    for col in ("error", "unit", *cols):
        t.add_column(col, justify="left" if col in ("error", "unit") else "right", no_wrap=True)
    # evo's -r picks the relation: the rotation rows first for angle_deg / angle_rad, and
    # the full |E - I| rows (otherwise in --json only) first for full
    parts = {"angle_deg": ("rotation", "translation"), "angle_rad": ("rotation", "translation"),
             "full": ("full", "translation", "rotation")}.get(relation, ("translation", "rotation"))
    for name, block in (("APE", d["ape"]), ("RPE", r)):
        for part in parts:
            s = block[part]
            unit, scale = ("-" if s["unit"] == "none" else s["unit"]), 1.0
            if part == "rotation" and relation == "angle_rad":
                unit, scale = "rad", math.pi / 180.0
            t.add_row(f"{name} {part}", unit,
                      *(_fmt(s[k] * scale if k != "count" else s[k]) for k in cols))
    console.print(t)
    if d.get("key_hit"):
        k = d["key_hit"]
        console.print(f"key-hit error over {count(k['keys'], 'key')} ({k['keys_outside']} outside): "
                      f"rotation max {k['rotation_max_deg']:.4g} deg, RMS "
                      f"{k['rotation_rms_deg']:.4g} deg; position max {k['position_max_m']:.4g} m, "
                      f"RMS {k['position_rms_m']:.4g} m", highlight=False, markup=False)
    if d.get("smoothness"):
        s = Table(title="smoothness (divided differences at the matched times)")
        keys = list(next(iter(d["smoothness"].values())))
        s.add_column("quantity")
        for name in d["smoothness"]:
            s.add_column(name, justify="right")
        for k in keys:
            s.add_row(k, *(_fmt(v[k]) for v in d["smoothness"].values()))
        console.print(s)
