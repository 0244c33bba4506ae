"""RPE deltas in evo's units: frames, metres travelled, degrees and radians turned (-d/-u).

Checked against evo's ``metrics.RPE`` (through ``main_rpe.rpe``, which aligns first as
evo_rpe does) on the same TUM files, consecutive and all pairs, SE(3) and Sim(3): the pairs are
evo's exactly (``filters.filter_pairs_by_path`` / ``filter_pairs_by_angle``), so the counts
are equal and the statistics agree to rounding.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

pytest.importorskip("evo", reason="evo (the test extra) is not installed")

from camsmooth.cli.main import main  # noqa: E402
from camsmooth.evaluation.pairs import pairs_by_angle, pairs_by_path  # noqa: E402

N = 300


def _tum(path: Path, t, p, q_xyzw) -> Path:
    path.write_text("".join(f"{t[i]:.6f} " + " ".join(f"{v:.17g}" for v in (*p[i], *q_xyzw[i])) + "\n"
                            for i in range(len(t))))
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A ground truth with a stop (frames 100..119 at rest) and a scaled, noisy estimate."""
    d = tmp_path_factory.mktemp("rpe_units")
    rng = np.random.default_rng(11)
    t = 1_600_000_000.0 + np.arange(N) / 20.0
    s = np.arange(N) / 20.0
    s[100:120] = s[100]
    s[120:] -= s[120] - s[100]
    p = np.c_[2 * np.cos(0.4 * s), 2 * np.sin(0.5 * s), 0.1 * s]
    r = Rotation.from_rotvec(np.c_[0.2 * np.sin(s), 0.3 * s, 0.1 * np.cos(s)])
    g = Rotation.from_euler("xyz", [5, -10, 20], degrees=True)
    pe = 1.4 * g.apply(p + rng.normal(scale=0.01, size=p.shape)) + [1, 2, 3]
    re = g * r * Rotation.from_rotvec(rng.normal(scale=0.005, size=(N, 3)))
    return _tum(d / "gt.tum", t, p, r.as_quat()), _tum(d / "est.tum", t, pe, re.as_quat())


def _evo_rpe(files, delta, unit, all_pairs, scale):
    from evo import main_rpe
    from evo.core import sync
    from evo.core.metrics import PoseRelation, Unit
    from evo.tools import file_interface

    gt, est = files
    ref, e = sync.associate_trajectories(file_interface.read_tum_trajectory_file(str(gt)),
                                         file_interface.read_tum_trajectory_file(str(est)), max_diff=0.01)
    out = {}
    for rel in (PoseRelation.translation_part, PoseRelation.rotation_angle_deg):
        res = main_rpe.rpe(copy.deepcopy(ref), copy.deepcopy(e), rel, delta=delta,
                           delta_unit=getattr(Unit, unit), all_pairs=all_pairs, align=True,
                           correct_scale=scale)
        out[rel] = res.stats
    return out[PoseRelation.translation_part], out[PoseRelation.rotation_angle_deg]


@pytest.mark.parametrize("letter,unit,delta", [("m", "meters", 1.5), ("d", "degrees", 20.0),
                                               ("r", "radians", 0.35), ("f", "frames", 7)])
@pytest.mark.parametrize("all_pairs", [False, True])
@pytest.mark.parametrize("align", ["-a", "-as"])
def test_rpe_in_evo_s_units_gives_evo_s_numbers(files, capsys, letter, unit, delta, all_pairs, align):
    gt, est = files
    argv = ["eval", str(gt), str(est), align, "-d", str(delta), "-u", letter, "--json"]
    assert main(argv + (["--all_pairs"] if all_pairs else [])) == 0
    r = json.loads(capsys.readouterr().out)["rpe"]
    tr, rot = _evo_rpe(files, delta, unit, all_pairs, align == "-as")
    assert r["delta_unit"] == unit
    assert r["count"] == _evo_pair_count(files, delta, unit, all_pairs, align == "-as")
    for k in ("rmse", "mean", "median", "max", "min"):
        assert r["translation"][k] == pytest.approx(tr[k], rel=1e-9, abs=1e-12), k
        assert r["rotation"][k] == pytest.approx(rot[k], rel=1e-7, abs=1e-9), k


def _evo_pair_count(files, delta, unit, all_pairs, scale) -> int:
    from evo.core import metrics, sync
    from evo.core.metrics import Unit
    from evo.tools import file_interface

    gt, est = files
    ref, e = sync.associate_trajectories(file_interface.read_tum_trajectory_file(str(gt)),
                                         file_interface.read_tum_trajectory_file(str(est)), max_diff=0.01)
    e.align(ref, correct_scale=scale)
    return len(metrics.id_pairs_from_delta(e.poses_se3, delta, getattr(Unit, unit), 0.1, all_pairs))


def test_pairs_are_evo_s_at_exact_distances_and_stops():
    """Steps of exactly 0.25 m with stops: the running sums meet delta exactly, and evo's
    argmin takes the first of equal distances; the pairs must be evo's, index for index. (The
    angles turned are not multiples of delta: evo takes them from rotation matrices, camsmooth
    from quaternions, and the two can round apart where a sum meets delta exactly.)"""
    from evo.core import filters, trajectory

    steps = np.array([0.25] * 10 + [0.0] * 5 + [0.25] * 10 + [0.5, 0.0, 0.0, 0.125] * 5)
    p = np.c_[np.cumsum(np.r_[0, steps]), np.zeros(len(steps) + 1), np.zeros(len(steps) + 1)]
    rv = np.c_[np.zeros(len(p)), np.zeros(len(p)), np.radians(np.cumsum(np.r_[0, steps * 37.3]))]
    q = Rotation.from_rotvec(rv).as_quat()
    poses = trajectory.PosePath3D(p, q[:, [3, 0, 1, 2]]).poses_se3
    for all_pairs in (False, True):
        for delta in (0.25, 0.5, 1.0, 1.3):
            want = filters.filter_pairs_by_path(poses, delta, 0.1 * delta, all_pairs)
            i, j = pairs_by_path(p, delta, 0.1 * delta, all_pairs)
            assert list(zip(i.tolist(), j.tolist())) == want, (all_pairs, delta)
        for delta in (10.0, 35.0):
            want = filters.filter_pairs_by_angle(poses, delta, 0.1 * delta, True, all_pairs)
            i, j = pairs_by_angle(q[:, [3, 0, 1, 2]], delta, 0.1 * delta, True, all_pairs)
            assert list(zip(i.tolist(), j.tolist())) == want, (all_pairs, delta)


def test_help_says_what_evo_takes_and_mistakes_are_one_line(files, capsys):
    gt, est = files
    with pytest.raises(SystemExit):
        main(["eval", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "-d D, --delta D" in text and "-u {f,m,d,r,s}, --delta-unit {f,m,d,r,s}" in text
    assert ("f frames (the default), m metres travelled (KITTI's per 100 m: -d 100 -u m), d degrees or "
            "r radians turned") in text
    for argv, expected in ((["-d", "200", "-u", "d"], "RPE delta in degrees must be in (0, 180], got 200.0"),
                           (["-d", "1000", "-u", "m"], "RPE: no pose pairs 1000 m travelled apart among 300"),
                           (["-d", "1.5", "-u", "f"], "--delta in frames must be a whole number, got 1.5")):
        assert main(["eval", str(gt), str(est), *argv]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and expected in err[0], err
    assert main(["eval", str(gt), str(est), "-d", "2", "-u", "m"]) == 0
    assert "RPE over 2 m travelled, consecutive pairs" in capsys.readouterr().out
