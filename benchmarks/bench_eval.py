"""camsmooth eval vs evo on the same TUM files: association, Sim(3) alignment, APE and RPE.

    .venv/bin/python benchmarks/bench_eval.py [--poses 100000] [--repeat 3]

Writes a ground truth (``handheld`` scene at 100 Hz) and a noisy, jittered, similarity-
transformed estimate with dropped frames as TUM files, then times, side by side in this run:

* evo: ``file_interface.read_tum_trajectory_file`` x2, ``sync.associate_trajectories``,
  ``main_ape.ape`` (translation and rotation, ``align=True, correct_scale=True``) and
  ``main_rpe.rpe`` (translation and rotation, delta 1 frame), as ``evo_ape``/``evo_rpe`` do;
* camsmooth: ``read_tum`` x2 and one :func:`camsmooth.evaluation.evaluate` (which also
  computes the smoothness of both) with ``alignment="sim3"``.

Prints a markdown table (best of ``--repeat`` runs for camsmooth, one run for evo) and the
largest difference between the two tools' statistics.

``--cli`` times instead what a user runs, each command in its own process, start-up included:
``evo_ape tum GT EST -a -s`` and ``evo_rpe tum GT EST -a -s`` (translation, as evo's defaults;
one relation each) against one ``camsmooth eval EST --reference GT --align sim3 -q`` (which
reports translation, rotation and smoothness at once). The API comparison above has evo
computing rotation too, so its ratio is lower than what a user sees on the command line.
"""

from __future__ import annotations

import argparse
import copy
import logging
import tempfile
import time
from pathlib import Path

import camsmooth.synth as synth
from camsmooth import evaluation as ev
from camsmooth.io import read_tum, write_tum
from camsmooth.synth.noise import NoiseModel, apply_noise


def make_files(folder: Path, poses: int) -> tuple[Path, Path]:
    s = synth.make_scene("handheld", fps=100.0, frames=poses, n_points=10)
    m = NoiseModel(rotation_deg=0.5, position_m=0.02, outlier_fraction=0.01,
                   time_jitter_s=0.001, drop_fraction=0.02)
    n = apply_noise(s.trajectory, m, seed=1).trajectory
    # a similarity transform, so that Sim(3) alignment has work to do
    from camsmooth.geometry import quaternion as qt
    from camsmooth.geometry import rotations as rt

    g = rt.quat_from_axis_angle([1.0, 2.0, 3.0], 0.4)
    est = n.replace(quaternions=qt.multiply(g, n.quaternions),
                    positions=1.3 * qt.rotate(g, n.positions) + [2.0, -1.0, 0.5])
    gt, es = folder / "gt.tum", folder / "est.tum"
    write_tum(s.trajectory, gt)
    write_tum(est, es)
    return gt, es


def run_evo(gt: Path, es: Path) -> tuple[dict[str, float], dict[str, float], dict]:
    from evo import main_ape, main_rpe
    from evo.core import metrics, sync
    from evo.tools import file_interface

    logging.getLogger("evo").setLevel(logging.ERROR)
    times: dict[str, float] = {}
    t0 = time.perf_counter()
    ref = file_interface.read_tum_trajectory_file(str(gt))
    est = file_interface.read_tum_trajectory_file(str(es))
    t1 = time.perf_counter()
    ref, est = sync.associate_trajectories(ref, est, max_diff=0.01)
    PR = metrics.PoseRelation
    out = {}
    for part, rel in (("translation", PR.translation_part), ("rotation", PR.rotation_angle_deg)):
        a = main_ape.ape(copy.deepcopy(ref), copy.deepcopy(est), rel, align=True,
                         correct_scale=True)
        r = main_rpe.rpe(copy.deepcopy(ref), copy.deepcopy(est), rel, delta=1,
                         delta_unit=metrics.Unit.frames, align=True, correct_scale=True)
        out[part] = (a.stats, r.stats)
    t2 = time.perf_counter()
    times["read"] = t1 - t0
    times["evaluate"] = t2 - t1
    return times, out, {"matched": est.num_poses}


def run_ours(gt: Path, es: Path) -> tuple[dict[str, float], dict]:
    t0 = time.perf_counter()
    ref = read_tum(gt)
    est = read_tum(es)
    t1 = time.perf_counter()
    rep = ev.evaluate(est, ref, alignment="sim3").to_dict()
    t2 = time.perf_counter()
    return {"read": t1 - t0, "evaluate": t2 - t1}, rep


def run_cli(gt: Path, es: Path, repeat: int) -> None:
    """The command lines as a user runs them: best of ``repeat`` wall times each."""
    import shutil
    import subprocess
    import sys

    bin_dir = Path(sys.executable).parent
    evo_ape, evo_rpe = (shutil.which(n, path=str(bin_dir)) or n for n in ("evo_ape", "evo_rpe"))
    commands = {
        "evo_ape tum GT EST -a -s": [evo_ape, "tum", str(gt), str(es), "-a", "-s"],
        "evo_rpe tum GT EST -a -s": [evo_rpe, "tum", str(gt), str(es), "-a", "-s"],
        "camsmooth eval EST --reference GT --align sim3": [sys.executable, "-m", "camsmooth", "eval", str(es),
                                                           "--reference", str(gt), "--align", "sim3", "-q"],
    }
    best = {}
    for label, cmd in commands.items():
        runs = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            runs.append(time.perf_counter() - t0)
        best[label] = min(runs)
    print("| command (a fresh process each) | wall s |")
    print("|---|---:|")
    for label, seconds in best.items():
        print(f"| `{label}` | {seconds:.2f} |")
    evo = best["evo_ape tum GT EST -a -s"] + best["evo_rpe tum GT EST -a -s"]
    ours = best["camsmooth eval EST --reference GT --align sim3"]
    print(f"| **evo_ape + evo_rpe vs camsmooth eval** | **{ours / evo:.3f}x** |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cli", action="store_true", help="time the command lines instead of the APIs")
    args = ap.parse_args()
    if args.cli:
        with tempfile.TemporaryDirectory() as d:
            gt, es = make_files(Path(d), args.poses)
            print(f"{args.poses} reference poses\n")
            run_cli(gt, es, args.repeat)
        return
    with tempfile.TemporaryDirectory() as d:
        gt, es = make_files(Path(d), args.poses)
        ours = [run_ours(gt, es) for _ in range(args.repeat)]
        best = {k: min(o[0][k] for o in ours) for k in ("read", "evaluate")}
        rep = ours[0][1]
        evo_t, evo_s, evo_info = run_evo(gt, es)
    diff = 0.0
    for part in ("translation", "rotation"):
        for block, stats in (("ape", evo_s[part][0]), ("rpe", evo_s[part][1])):
            for k in ("rmse", "mean", "median", "max"):
                diff = max(diff, abs(rep[block][part][k] - stats[k]))
    print(f"{args.poses} reference poses, {rep['matched']} matched "
          f"(evo: {evo_info['matched']}); largest statistic difference {diff:.2e}\n")
    print("| step | evo (s) | camsmooth (s) | camsmooth / evo |")
    print("|---|---:|---:|---:|")
    for k, label in (("read", "read both TUM files"),
                     ("evaluate", "associate + Sim(3) + APE + RPE")):
        print(f"| {label} | {evo_t[k]:.3f} | {best[k]:.3f} | {best[k] / evo_t[k]:.3f} |")
    te, to = sum(evo_t.values()), sum(best.values())
    print(f"| **total** | **{te:.3f}** | **{to:.3f}** | **{to / te:.3f}** |")


if __name__ == "__main__":
    main()
