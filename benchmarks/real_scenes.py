"""Evaluation cases for the smoothing benchmarks: real runs, real ground truth, realistic synthetics.

Each case is a :class:`Case`: a name, the estimate to smooth, the truth to score it against
(``None`` when there is none) and whether the input is already accurate (then a smoother
should leave it where it is, and the truth is the input itself or its clean original).

* ``euroc_cases()``: the ten monocular VI-SLAM runs on EuRoC V1_02 with the Vicon ground
  truth (``shared/data/trajectories/euroc-v1_02-vislam``; score with SE(3) alignment);
* ``splatam_case()``: the splatam COLMAP model (accurate SfM, 50 frames);
* ``vicon_cases()``: the Vicon ground truth itself, at 200 Hz with 0.07 mm position noise,
  and subsampled to 20 Hz with one 12 s gap (both accurate);
* ``synthetic_cases()``: orbit and handheld at 30 Hz with 1 deg / 1 cm white noise, a car at
  10 Hz with SLAM-like errors, irregular keyframes of a car with two gaps and small noise,
  a sparse vehicle track (1.4 s steps, turns of up to 60 deg; accurate) and a sparse
  SfM-like orbit capture (67 poses at about 2 Hz; accurate).

``all_cases()`` gives them all in that order. The real data folder is
``<repo>/../shared/data``; when it is missing the EuRoC and Vicon cases are skipped with one
line on stdout saying so (the splatam model then comes from ``samples/colmap-splatam``).
"""

from __future__ import annotations

import functools
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"
EUROC = DATA / "trajectories" / "euroc-v1_02-vislam"
SPLATAM = (DATA / "colmap" / "splatam" / "sparse" / "0",
           REPO / "samples" / "colmap-splatam" / "sparse" / "0")

sys.path.insert(0, str(REPO / "tests"))
from strategies import car_drive, slam_errors  # noqa: E402  (the tests' realistic motion)
from strategies import sparse_vehicle as vehicle_track  # noqa: E402

import camsmooth as cs  # noqa: E402
import camsmooth.synth as synth  # noqa: E402
from camsmooth.geometry import quaternion as qt  # noqa: E402

__all__ = [
    "Case", "DATA", "EUROC", "all_cases", "euroc_cases", "splatam_case", "vicon_cases",
    "synthetic_cases", "noisy_scenes", "slam_car", "keyframes_with_gaps", "sparse_vehicle",
    "sparse_sfm", "groundtruth", "white_noise", "extent",
]


@dataclass(frozen=True, eq=False)
class Case:
    """One evaluation case. ``truth``: the poses to score against, at the estimate's times
    (``alignment="none"``) or associated by time (``"se3"``: evo's nearest association and
    SE(3) Umeyama alignment); ``None`` when there is none. ``accurate``: the input is already
    right and a smoother should not move it."""

    name: str
    estimate: cs.Trajectory
    truth: cs.Trajectory | None
    accurate: bool
    alignment: str = "none"


_SKIPPED: set[str] = set()


def _skip(what: str, why: str) -> None:
    """Say once (on stdout) why some cases are left out."""
    if why not in _SKIPPED:
        _SKIPPED.add(why)
        print(f"skipping {what}: {why}")


# -- noise ---------------------------------------------------------------------------------


def white_noise(traj: cs.Trajectory, rot_deg: float, pos_m: float, seed: int) -> cs.Trajectory:
    """``traj`` with white noise: a rotation of ``rot_deg`` per axis (std, degrees) in the
    camera frame, ``q * exp(0.5 * rotvec)``, and ``pos_m`` per axis (std, metres)."""
    rng = np.random.default_rng(seed)
    n = len(traj)
    q, p = traj.quaternions, traj.positions
    if rot_deg > 0:
        q = qt.multiply(q, qt.exp(0.5 * np.radians(rot_deg) * rng.normal(size=(n, 3))))
    if pos_m > 0:
        p = p + pos_m * rng.normal(size=(n, 3))
    return traj.replace(quaternions=q, positions=p)


def extent(positions: np.ndarray) -> float:
    """The size of a trajectory: the diagonal of its positions' bounding box (m)."""
    return float(np.linalg.norm(np.ptp(np.asarray(positions), axis=0)))


def _cut(traj: cs.Trajectory, spans: list[tuple[float, float]]) -> cs.Trajectory:
    """``traj`` without the poses in the half-open time spans ``[a, b)``."""
    keep = np.ones(len(traj), dtype=bool)
    for a, b in spans:
        keep &= ~((traj.times >= a) & (traj.times < b))
    return traj.select(np.flatnonzero(keep))


# -- real data -----------------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def groundtruth() -> cs.Trajectory | None:
    """The EuRoC V1_02 Vicon ground truth (200 Hz, 16.7k poses), or ``None`` if missing."""
    path = EUROC / "stamped_groundtruth.txt"
    return cs.read(path) if path.is_file() else None


def euroc_cases() -> list[Case]:
    """``euroc N`` for N = 0..9: the VI-SLAM keyframes (264-277 over 71 s, irregular, with
    gaps) against the Vicon ground truth, scored with SE(3) alignment."""
    gt = groundtruth()
    if gt is None:
        _skip("the EuRoC and Vicon cases", f"{EUROC} not found")
        return []
    cases = []
    for k in range(10):
        path = EUROC / f"stamped_ba_estimate{k}.txt"
        if path.is_file():
            cases.append(Case(f"euroc {k}", cs.read(path), gt, False, "se3"))
        else:
            _skip(f"euroc {k}", f"{path} not found")
    return cases


def splatam_case() -> list[Case]:
    """``splatam``: a real COLMAP model (50 frames, accurate SfM); the truth is the input."""
    for path in SPLATAM:
        if path.is_dir():
            traj = cs.read(path)
            return [Case("splatam sfm", traj, traj, True)]
    _skip("splatam", f"none of {', '.join(map(str, SPLATAM))} found")
    return []


def vicon_cases(seed: int = 0) -> list[Case]:
    """The Vicon ground truth as input: ``vicon 200 Hz + 0.07 mm`` (truth: the clean poses)
    and ``vicon 20 Hz, 12 s gap`` (every 10th pose, 30-42 s cut out; truth: the input)."""
    gt = groundtruth()
    if gt is None:
        _skip("the EuRoC and Vicon cases", f"{EUROC} not found")
        return []
    noisy = white_noise(gt, 0.0, 0.07e-3, seed)
    sub = _cut(gt.select(slice(None, None, 10)), [(30.0, 42.0)])
    return [Case("vicon 200 Hz + 0.07 mm", noisy, gt, True),
            Case("vicon 20 Hz, 12 s gap", sub, sub, True)]


# -- synthetic -----------------------------------------------------------------------------


def _car(hz: float, seconds: float, seed: int) -> cs.Trajectory:
    t = np.arange(int(round(seconds * hz))) / hz
    q, p = car_drive(t, seed)
    return cs.Trajectory(t, q, p)


def noisy_scenes(seed: int = 0) -> list[Case]:
    """(a) ``orbit`` and ``handheld`` at 30 Hz (600 frames) with 1 deg / 1 cm white noise."""
    cases = []
    for name in ("orbit", "handheld"):
        gt = synth.make_scene(name, fps=30.0, frames=600, seed=seed, n_points=10).trajectory
        cases.append(Case(f"{name} 30 Hz, 1 deg / 1 cm", white_noise(gt, 1.0, 0.01, seed + 1), gt, False))
    return cases


def slam_car(seed: int = 0) -> Case:
    """(b) a car at 10 Hz for 60 s with SLAM-like errors (noise, drift, two jumps)."""
    gt = _car(10.0, 60.0, seed)
    q, p = slam_errors(gt.times, gt.quaternions, gt.positions, seed)
    return Case("car 10 Hz, SLAM errors", gt.replace(quaternions=q, positions=p), gt, False)


def keyframes_with_gaps(seed: int = 0) -> Case:
    """(c) irregular keyframes: a 60 s car drive at 30 Hz, a random ~20 % of the frames kept
    (first and last always), gaps of 3 s (15-18 s) and 8 s (35-43 s) cut out, then
    0.05 deg / 2 mm white noise. The truth is the clean drive at the kept times."""
    rng = np.random.default_rng(seed)
    full = _car(30.0, 60.0, seed)
    keep = rng.random(len(full)) < 0.2
    keep[[0, -1]] = True
    gt = _cut(full.select(np.flatnonzero(keep)), [(15.0, 18.0), (35.0, 43.0)])
    return Case("keyframes 20 %, 3+8 s gaps", white_noise(gt, 0.05, 0.002, seed + 1), gt, False)


def sparse_vehicle(seed: int = 0, n: int = 60, step_s: float = 1.4) -> Case:
    """(d) a vehicle track sampled every ``step_s`` s (tests/strategies.py: turns of 15-60 deg
    between samples, 3-12 m/s); accurate (the truth is the input)."""
    traj = vehicle_track(seed, n, step_s)
    return Case("vehicle 1.4 s steps, <=60 deg turns", traj, traj, True)


def sparse_sfm(seed: int = 0, n: int = 67) -> Case:
    """(e) a sparse SfM-like capture: ``n`` poses of the ``orbit`` scene at about 2 Hz (every
    15th frame of 30 Hz, jittered by up to +-4 frames); accurate (the truth is the input)."""
    rng = np.random.default_rng(seed)
    idx = 15 * np.arange(n) + 5 + rng.integers(-4, 5, n)
    scene = synth.make_scene("orbit", fps=30.0, frames=int(idx[-1]) + 1, seed=seed, n_points=10)
    traj = scene.trajectory.select(idx)
    return Case(f"orbit sfm {n} poses ~2 Hz", traj, traj, True)


def synthetic_cases(seed: int = 0) -> list[Case]:
    """The synthetic cases (a)-(e), in that order."""
    return [*noisy_scenes(seed), slam_car(seed), keyframes_with_gaps(seed), sparse_vehicle(seed),
            sparse_sfm(seed)]


def all_cases(seed: int = 0) -> list[Case]:
    """EuRoC, splatam, Vicon, then the synthetic cases."""
    return [*euroc_cases(), *splatam_case(), *vicon_cases(seed), *synthetic_cases(seed)]
