"""Smoothing on real runs and realistic synthetics: does ``fit(smooth="auto")`` help, and does it
leave accurate input alone?

    .venv/bin/python benchmarks/bench_real_smoothing.py [--sweep] [--cases S] [--level X]

Cases (benchmarks/real_scenes.py): the ten EuRoC V1_02 VI-SLAM runs against the Vicon ground
truth, the splatam COLMAP model, the Vicon ground truth itself (200 Hz with 0.07 mm noise;
20 Hz with a 12 s gap), and synthetics (orbit and handheld with 1 deg / 1 cm noise, a car at
10 Hz with SLAM-like errors, irregular keyframes with gaps, a sparse vehicle track, a sparse
SfM-like capture). The real data comes from ``<repo>/../shared/data``; without it those
cases are skipped.

Each estimate is fitted (``--level X``: a fixed level instead of ``auto``) and sampled at its
own times. Raw and smoothed are scored against the truth with
``camsmooth.evaluation.evaluate``: EuRoC with evo's nearest association and SE(3)
alignment, the rest with no alignment (truth at the same times). The table gives RMS APE and
frame-to-frame RPE, raw -> fit (fit / raw); for accurate input the largest move of the
smoothed samples from the input (deg; m and % of the input's extent, the diagonal of its
positions' bounding box); Python warnings raised by the fit; fit time. Then each fit's first
summary line and, over the EuRoC runs, the worst APE and RPE-rotation ratios, the median
RPE-translation ratio and an oracle bound for it: the RPE translation left when the positions
are replaced by the ground truth's (the aligned estimate's rotations kept), over the raw one,
the best any position smoother could do.

``--sweep``: on the irregular keyframes with gaps and on EuRoC run 0, the largest per-frame
move of the sampled path from the input for levels 0 ... 1 and auto (level 0 should not move
the input at all). ``--cases S`` keeps the cases whose name contains S (case-insensitive).
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import real_scenes  # noqa: E402  (the cases; puts tests/ on sys.path too)

import camsmooth as cs  # noqa: E402
from camsmooth.evaluation import evaluate, rpe  # noqa: E402
from camsmooth.geometry import quaternion as qt  # noqa: E402

SWEEP_LEVELS: list[float | str] = [0.0, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, "auto"]
SWEEP_CASES = ("keyframes", "euroc 0")
KEYS = ("ape_t", "ape_r", "rpe_t", "rpe_r")
# raw errors below this (cm or deg) count as none: a ratio to rounding error means nothing
ZERO = 1e-9


def rms(a: np.ndarray) -> float:
    a = np.asarray(a, dtype=np.float64)
    return float(np.sqrt(np.mean(a * a))) if a.size else float("nan")


def fitted(traj: cs.Trajectory, level: float | str) -> tuple[cs.PosePath, cs.Trajectory, int, float]:
    """``(path, the path sampled at traj's times, warnings raised by the fit, fit seconds)``.

    The samples are put back on ``traj`` (its times, origin and metadata) so that they are
    associated with a reference exactly as the input is."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t0 = time.perf_counter()
        path = cs.fit(traj, smooth=level)
        spent = time.perf_counter() - t0
    s = path.sample(traj.times)
    return path, traj.replace(quaternions=s.quaternions, positions=s.positions), len(caught), spent


def moves(a: cs.Trajectory, b: cs.Trajectory) -> tuple[float, float]:
    """Largest per-frame rotation (deg) and position (m) difference of two trajectories."""
    return (float(np.degrees(qt.angle(a.quaternions, b.quaternions).max())),
            float(np.linalg.norm(a.positions - b.positions, axis=1).max()))


def summary_line(path: cs.PosePath) -> str:
    """The first line of the smoothing report's summary, if this version has one."""
    smoothing = getattr(getattr(path, "report", None), "smoothing", None)
    lines = getattr(smoothing, "summary_lines", None)
    if not callable(lines):
        return "(no smoothing summary)"
    got = lines()
    return got[0] if got else "(empty smoothing summary)"


def score(est: cs.Trajectory, truth: cs.Trajectory, alignment: str):
    return evaluate(est, truth, alignment=alignment, with_smoothness=False)


def metrics(report) -> dict[str, float]:
    """RMS APE and RPE: translation in cm, rotation in degrees."""
    return {"ape_t": 100 * rms(report.ape_translation), "ape_r": rms(np.degrees(report.ape_rotation)),
            "rpe_t": 100 * rms(report.rpe_translation), "rpe_r": rms(np.degrees(report.rpe_rotation))}


def oracle_rpe_t(report) -> float:
    """RMS RPE translation (cm) of the aligned estimate's rotations with the ground truth's
    associated positions: what is left when the positions are perfect."""
    m = report.matched
    i = np.arange(len(m) - 1)
    t_err, _ = rpe((report.estimate_aligned[0], m.ref_quaternions), (m.ref_positions, m.ref_positions),
                   i, i + 1)
    return 100 * rms(t_err)


def ratio_cell(raw: float, fit: float, digits: str = ".3g") -> str:
    if not np.isfinite(raw):
        return "-"
    if raw < ZERO:
        return f"0 → {fit:{digits}}"
    return f"{raw:{digits}} → {fit:{digits}} ({fit / raw:.2f}x)"


def run_cases(cases: list[real_scenes.Case], level: float | str) -> None:
    rows, notes, euroc = [], [], []
    for case in cases:
        est = case.estimate
        path, smooth, n_warn, spent = fitted(est, level)
        raw_m = fit_m = None
        if case.truth is not None:
            r_raw = score(est, case.truth, case.alignment)
            raw_m, fit_m = metrics(r_raw), metrics(score(smooth, case.truth, case.alignment))
            if case.name.startswith("euroc"):
                euroc.append((case.name, raw_m, fit_m, oracle_rpe_t(r_raw)))
        moved = "-"
        if case.accurate:
            rot, pos = moves(smooth, est)
            size = real_scenes.extent(est.positions)
            moved = f"{rot:.3g} deg, {pos:.3g} m ({100 * pos / size:.2g} %)" if size > 0 else \
                f"{rot:.3g} deg, {pos:.3g} m"
        cells = [ratio_cell(raw_m[k], fit_m[k]) if raw_m else "-" for k in KEYS]
        rows.append(f"| {case.name} ({len(est)}) | " + " | ".join(cells)
                    + f" | {moved} | {n_warn} | {spent:.2f} |")
        notes.append(f"- {case.name}: {summary_line(path)}")

    print("| case (poses) | APE t cm raw → fit (ratio) | APE r deg | RPE t cm | RPE r deg | "
          "moved (accurate only) | warnings | fit s |")
    print("|---|---|---|---|---|---|---:|---:|")
    print("\n".join(rows))
    print("\nFit summaries:")
    print("\n".join(notes))
    if euroc:
        ratio = {k: np.array([f[k] / r[k] for _, r, f, _ in euroc]) for k in KEYS}
        oracle = np.array([o / r["rpe_t"] for _, r, _, o in euroc])

        def worst(k: str) -> str:
            return euroc[int(np.argmax(ratio[k]))][0]

        print(f"\nEuRoC, {len(euroc)} runs (fit / raw):")
        print(f"- max APE translation ratio {ratio['ape_t'].max():.3f} ({worst('ape_t')}); "
              f"max APE rotation ratio {ratio['ape_r'].max():.3f} ({worst('ape_r')})")
        print(f"- max RPE rotation ratio {ratio['rpe_r'].max():.3f} ({worst('rpe_r')})")
        print(f"- median RPE translation ratio {np.median(ratio['rpe_t']):.3f} "
              f"(range {ratio['rpe_t'].min():.3f}-{ratio['rpe_t'].max():.3f})")
        print(f"- oracle bound for RPE translation (ground-truth positions, estimate's rotations): "
              f"median {np.median(oracle):.3f}, range {oracle.min():.3f}-{oracle.max():.3f}")


def run_sweep(cases: list[real_scenes.Case]) -> None:
    print("| case | level | max rotation move deg | max position move m | warnings | fit s |")
    print("|---|---|---:|---:|---:|---:|")
    zero = []
    for case in cases:
        for level in SWEEP_LEVELS:
            _, smooth, n_warn, spent = fitted(case.estimate, level)
            rot, pos = moves(smooth, case.estimate)
            if level == 0:
                zero.append(f"- {case.name}: level 0 deviates from the input by at most {rot:.3g} deg "
                            f"and {pos:.3g} m (should be ~0)")
            print(f"| {case.name} | {level} | {rot:.4g} | {pos:.4g} | {n_warn} | {spent:.2f} |", flush=True)
    print()
    print("\n".join(zero))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="", help="keep the cases whose name contains this (any case)")
    ap.add_argument("--level", type=float, default=None, help="a fixed smoothing level (s) instead of auto")
    ap.add_argument("--sweep", action="store_true", help="largest moves per level on two cases")
    ap.add_argument("--seed", type=int, default=0, help="seed of the synthetic cases")
    a = ap.parse_args()
    cases = real_scenes.all_cases(a.seed)
    if a.sweep:
        cases = [c for c in cases if any(c.name.startswith(s) for s in SWEEP_CASES)]
    key = a.cases.lower()
    cases = [c for c in cases if key in c.name.lower()]
    if not cases:
        sys.exit(f"no case matches {a.cases!r}")
    level: float | str = "auto" if a.level is None else a.level
    print(f"camsmooth from {Path(cs.__file__).parent}; "
          + ("sweep" if a.sweep else f"smooth={level}") + f"; {len(cases)} cases\n")
    if a.sweep:
        run_sweep(cases)
    else:
        run_cases(cases, level)


if __name__ == "__main__":
    main()
