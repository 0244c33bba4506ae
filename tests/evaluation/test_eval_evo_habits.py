"""evo's remaining habits in `camsmooth eval`: `-s` alone (scale correction only), `-r full`
(|E - I| of the SE(3) error) and the `--plot` trajectory map and statistics, each checked
against evo's own code (its API and the evo_ape / evo_rpe command line) on the same TUM files."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import camsmooth.synth as synth
from camsmooth import evaluation as ev
from camsmooth.geometry.rotations import quat_from_xyzw, xyzw_from_quat
from camsmooth.io import read_tum, write_tum
from camsmooth.synth.noise import NoiseModel, apply_noise

STATS = ("rmse", "mean", "median", "std", "min", "max")
# camsmooth's alignment -> evo's (align, correct_scale); "scale" is evo's -s without -a
EVO_ALIGN = {"none": (False, False), "se3": (True, False), "sim3": (True, True), "scale": (False, True)}


def _main(argv: list[str]) -> int:
    from camsmooth.cli.main import main

    return main(argv)


@pytest.fixture(scope="module")
def pair(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """Ground truth and a noisy estimate, scaled by 1.7, rotated and shifted, with outliers,
    dropped frames and jittered stamps, as TUM files."""
    d = tmp_path_factory.mktemp("evo_habits")
    s = synth.make_scene("handheld", fps=30, duration=8, n_points=10)
    m = NoiseModel(rotation_deg=1.0, position_m=0.03, outlier_fraction=0.03, drop_fraction=0.1,
                   sign_flip_fraction=0.3, time_jitter_s=0.002)
    n = apply_noise(s.trajectory, m, seed=7).trajectory
    g = Rotation.from_euler("xyz", [10, -20, 30], degrees=True)
    q = quat_from_xyzw((g * Rotation.from_quat(xyzw_from_quat(n.quaternions))).as_quat())
    p = 1.7 * g.apply(n.positions.copy()) + [1.0, -2.0, 0.5]
    write_tum(s.trajectory, d / "gt.tum")
    write_tum(n.replace(quaternions=q, positions=p), d / "est.tum")
    return d / "gt.tum", d / "est.tum"


@pytest.fixture(scope="module")
def evo_pair(pair: tuple[Path, Path]):
    """evo's reading and association (max diff 0.01 s) of the same files."""
    pytest.importorskip("evo")
    from evo.core import sync
    from evo.tools import file_interface

    gt, est = pair
    return sync.associate_trajectories(file_interface.read_tum_trajectory_file(str(gt)),
                                       file_interface.read_tum_trajectory_file(str(est)), max_diff=0.01)


def _evo_results(evo_pair, align: str, relation, *, delta: int = 1, all_pairs: bool = False):
    from evo import main_ape, main_rpe
    from evo.core import metrics

    ref_e, est_e = evo_pair
    a, s = EVO_ALIGN[align]
    kw = dict(align=a, correct_scale=s)
    ape = main_ape.ape(copy.deepcopy(ref_e), copy.deepcopy(est_e), relation, **kw)
    rpe = main_rpe.rpe(copy.deepcopy(ref_e), copy.deepcopy(est_e), relation, delta=delta,
                       delta_unit=metrics.Unit.frames, all_pairs=all_pairs, **kw)
    return ape, rpe


def _close(ours: float, theirs: float, what: object) -> None:
    assert ours == pytest.approx(theirs, rel=1e-9, abs=1e-15), what


# -- numbers against evo's API -------------------------------------------------------------


@pytest.mark.parametrize("align", ["scale", "none", "sim3"])
def test_scale_only_and_full_transformation_match_evo(pair, evo_pair, align: str) -> None:
    """`alignment="scale"` is evo's correct_scale without align, and the `full` block is evo's
    PoseRelation.full_transformation, for the APE and the RPE (consecutive and all pairs),
    with translation and rotation too, to 1e-9 relative."""
    from evo.core.metrics import PoseRelation as PR

    gt, est = pair
    for delta, all_pairs in ((1, False), (4, True)):
        ours = ev.evaluate(read_tum(est), read_tum(gt), alignment=align, delta=delta,
                           all_pairs=all_pairs).to_dict()
        for part, rel in (("full", PR.full_transformation), ("translation", PR.translation_part),
                          ("rotation", PR.rotation_angle_deg)):
            a, r = _evo_results(evo_pair, align, rel, delta=delta, all_pairs=all_pairs)
            assert ours["ape"][part]["count"] == len(a.np_arrays["error_array"])
            assert ours["rpe"][part]["count"] == len(r.np_arrays["error_array"])
            for k in STATS:
                _close(ours["ape"][part][k], a.stats[k], ("ape", part, k, delta))
                _close(ours["rpe"][part][k], r.stats[k], ("rpe", part, k, delta))
    if align == "scale":
        from evo.core.geometry import umeyama_alignment

        ref_e, est_e = evo_pair
        _, _, s = umeyama_alignment(est_e.positions_xyz.T, ref_e.positions_xyz.T, True)
        _close(ours["alignment"]["scale"], s, "scale")
        assert ours["alignment"]["rotation"] == np.eye(3).tolist()
        assert ours["alignment"]["translation_m"] == [0.0, 0.0, 0.0]


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31), st.floats(1e-6, 3.1), st.floats(0.0, 10.0))
def test_full_error_is_the_frobenius_norm_of_E_minus_I(seed: int, angle: float, dist: float) -> None:
    """The closed form against 4x4 matrices built with scipy: |inv(P) Q - I|_F."""
    rng = np.random.default_rng(seed)
    rp = Rotation.random(random_state=seed)
    axis = rng.normal(size=3)
    rq = rp * Rotation.from_rotvec(angle * axis / np.linalg.norm(axis))
    tp = rng.normal(size=3)
    d = rng.normal(size=3)
    tq = tp + dist * d / np.linalg.norm(d)
    P, Q = np.eye(4), np.eye(4)
    P[:3, :3], P[:3, 3] = rp.as_matrix(), tp
    Q[:3, :3], Q[:3, 3] = rq.as_matrix(), tq
    frob = np.linalg.norm(np.linalg.inv(P) @ Q - np.eye(4))
    assert ev.full_error(dist, (rp.inv() * rq).magnitude()) == pytest.approx(frob, rel=1e-9, abs=1e-12)


# -- the command line against evo's command line -------------------------------------------


def test_s_alone_and_r_full_give_evo_ape_and_evo_rpe_numbers(pair, tmp_path: Path, capsys) -> None:
    """`camsmooth eval tum GT EST -s -r full --delta 2 --delta_unit f` against the
    `evo_ape` / `evo_rpe` programs with the same arguments."""
    pytest.importorskip("evo")
    bindir = Path(sys.executable).parent
    if not (bindir / "evo_ape").exists():
        pytest.skip("evo's command-line tools are not installed beside this Python")
    gt, est = pair
    args = ["tum", str(gt), str(est), "-s", "-r", "full"]
    assert _main(["eval", *args, "--delta", "2", "--delta_unit", "f", "--json"]) == 0
    ours = json.loads(capsys.readouterr().out)
    assert ours["alignment"]["kind"] == "scale"
    env = {**os.environ, "HOME": str(tmp_path), "MPLBACKEND": "Agg"}  # evo writes ~/.evo
    for tool, block in (("evo_ape", "ape"), ("evo_rpe", "rpe")):
        z = tmp_path / f"{tool}.zip"
        cmd = [str(bindir / tool), *args, "--save_results", str(z), "--no_warnings"]
        if tool == "evo_rpe":
            cmd += ["--delta", "2", "--delta_unit", "f"]
        subprocess.run(cmd, check=True, env=env, capture_output=True, timeout=120)
        with zipfile.ZipFile(z) as f:
            theirs = json.loads(f.read("stats.json"))
        for k in STATS:
            _close(ours[block]["full"][k], theirs[k], (tool, k))
    # the table puts the relation asked for first, and names the scale-only alignment
    assert _main(["eval", *args]) == 0
    out = capsys.readouterr().out
    assert out.index("APE full") < out.index("APE translation") < out.index("APE rotation")
    assert out.index("RPE full") < out.index("RPE translation")
    assert "alignment: scale" in out


def test_s_conflicts_and_unsupported_relations_are_one_line(pair, capsys) -> None:
    gt, est = pair
    assert _main(["eval", str(gt), str(est), "-s", "--align", "se3"]) == 1
    err = capsys.readouterr().err.strip()
    assert "-s" in err and "--align" in err and "\n" not in err
    assert _main(["eval", str(gt), str(est), "-r", "point_distance"]) == 1
    err = capsys.readouterr().err.strip()
    assert "-r point_distance" in err and "full" in err and "\n" not in err


# -- plots ---------------------------------------------------------------------------------


def _png_size(path: Path) -> tuple[int, int]:
    """Width and height from the PNG header (IHDR), checking the signature."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR", path
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def test_plot_writes_the_map_and_the_statistics(pair, tmp_path: Path, capsys) -> None:
    gt, est = pair
    png = tmp_path / "eval.png"
    assert _main(["eval", "tum", str(gt), str(est), "-as", "-r", "angle_deg", "--plot", str(png),
                  "--plot_mode", "xy"]) == 0
    capsys.readouterr()
    for f in (png, tmp_path / "eval.map.png", tmp_path / "eval.stats.png"):
        w, h = _png_size(f)
        assert w > 600 and h > 400, f
        import matplotlib.image

        assert matplotlib.image.imread(f)[..., :3].std() > 0.05, f  # something was drawn
    # a file of the user's where the map would go: refused before any work, one line
    other = tmp_path / "other.png"
    (tmp_path / "other.map.png").write_bytes(b"mine")
    assert _main(["eval", str(gt), str(est), "--plot", str(other)]) == 1
    err = capsys.readouterr().err.strip()
    assert "other.map.png" in err and "\n" not in err
    assert not other.exists() and (tmp_path / "other.map.png").read_bytes() == b"mine"


@pytest.mark.parametrize("plot_mode, relation", [("xz", "trans_part"), ("xyz", "full")])
def test_map_colours_are_evo_s_ape_per_pose(pair, evo_pair, plot_mode: str, relation: str) -> None:
    """The map's colour data is evo's APE error array, pose by pose, and its points are evo's
    aligned estimate in the chosen plane (Sim(3), as `evo_ape -as`)."""
    from evo.core.metrics import PoseRelation as PR
    from matplotlib.collections import LineCollection, PathCollection

    from camsmooth.evaluation.plots import map_figure

    gt, est = pair
    report = ev.evaluate(read_tum(est), read_tum(gt), alignment="sim3")
    evo_rel = {"trans_part": PR.translation_part, "full": PR.full_transformation}[relation]
    a, _ = _evo_results(evo_pair, "sim3", evo_rel)
    theirs = a.np_arrays["error_array"]
    fig = map_figure(report, plot_mode=plot_mode, relation=relation)
    ax = fig.axes[0]
    (dots,) = [c for c in ax.collections if isinstance(c, PathCollection) and c.get_label() == "estimate"]
    np.testing.assert_allclose(np.asarray(dots.get_array()), theirs, rtol=1e-9, atol=1e-15)
    (lines,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    np.testing.assert_allclose(np.asarray(lines.get_array()), theirs[:-1], rtol=1e-9, atol=1e-15)
    assert dots.norm.vmin == pytest.approx(theirs.min()) and dots.norm.vmax == pytest.approx(theirs.max())
    evo_est = np.asarray(list(a.trajectories.values())[1].positions_xyz)  # evo's aligned estimate
    if plot_mode == "xz":
        np.testing.assert_allclose(np.asarray(dots.get_offsets()), evo_est[:, [0, 2]], rtol=0, atol=1e-9)
        assert ax.get_xlabel() == "$x$ (m)" and ax.get_ylabel() == "$z$ (m)"
    else:
        assert ax.name == "3d"
        np.testing.assert_allclose(np.column_stack(dots._offsets3d), evo_est, rtol=0, atol=1e-9)


def test_stats_bars_are_evo_s_statistics(pair, evo_pair) -> None:
    """Top row APE, bottom row RPE; the columns follow the relation asked for."""
    from evo.core.metrics import PoseRelation as PR

    from camsmooth.evaluation.plots import STATISTICS, stats_figure

    gt, est = pair
    report = ev.evaluate(read_tum(est), read_tum(gt), alignment="scale")
    fig = stats_figure(report, relation="angle_rad")
    axes = np.array(fig.axes).reshape(2, 2)
    for col, rel in enumerate((PR.rotation_angle_rad, PR.translation_part)):
        a, r = _evo_results(evo_pair, "scale", rel)
        for row, res, label in ((0, a, "APE"), (1, r, "RPE")):
            (bars,) = axes[row, col].containers
            assert bars.get_label() == label
            heights = [b.get_height() for b in bars]
            np.testing.assert_allclose(heights, [res.stats[k] for k in STATISTICS], rtol=1e-9)
    assert "rad" in axes[0, 0].get_title() and "(m)" in axes[0, 1].get_title()


def _tum_lines(stamps_us: np.ndarray, base: int, rng: np.random.Generator) -> str:
    """TUM rows at ``base`` + ``stamps_us`` microseconds, written with six decimals."""
    q = rng.normal(size=(len(stamps_us), 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    p = rng.normal(size=(len(stamps_us), 3))
    return "".join(f"{base + s // 10**6}.{s % 10**6:06d} {x:.4f} {y:.4f} {z:.4f} "
                   f"{b:.6f} {c:.6f} {d:.6f} {a:.6f}\n"
                   for s, (x, y, z), (a, b, c, d) in zip(stamps_us, p, q))


@pytest.mark.parametrize("seed", range(6))
def test_a_stamp_halfway_between_two_reference_stamps_takes_evo_s_neighbour(tmp_path: Path,
                                                                           seed: int) -> None:
    """As TUM RGB-D's fr2/desk: estimate stamps exactly halfway (as written) between two
    reference stamps, 1.650 ms either side, at Unix times. evo's float64 |s2 - s1| decides
    each such tie one way or the other; camsmooth takes the same neighbour, and so gives
    evo's RPE to the last digit."""
    pytest.importorskip("evo")
    from evo.core import metrics, sync
    from evo.tools import file_interface

    rng = np.random.default_rng(seed)
    base = 1311868164 + int(rng.integers(0, 10**6))
    ref_us = np.cumsum(rng.integers(30_000, 36_000, 60)) // 2 * 2  # even: a halfway stamp is whole
    ref_us[1::2] = ref_us[0::2] + 3300  # pairs 3.3 ms apart, 1.650 ms either side of the middle
    ref_us = np.sort(ref_us)
    est_us = (ref_us[0::2] + ref_us[1::2]) // 2  # every estimate stamp a tie as written
    (tmp_path / "ref.tum").write_text(_tum_lines(ref_us, base, rng))
    (tmp_path / "est.tum").write_text(_tum_lines(est_us, base, rng))
    ref = file_interface.read_tum_trajectory_file(str(tmp_path / "ref.tum"))
    est = file_interface.read_tum_trajectory_file(str(tmp_path / "est.tum"))
    ref_e, est_e = sync.associate_trajectories(ref, est, max_diff=0.01)
    ours = ev.associate(read_tum(tmp_path / "est.tum"), read_tum(tmp_path / "ref.tum"), max_diff=0.01)
    back = read_tum(tmp_path / "ref.tum")
    ours_ref = back.time_origin.absolute_seconds(back.times[ours.ref_index])
    np.testing.assert_array_equal(ours_ref, ref_e.timestamps)
    rpe = metrics.RPE(metrics.PoseRelation.rotation_angle_deg, delta=1, delta_unit=metrics.Unit.frames,
                      all_pairs=False)
    rpe.process_data((ref_e, est_e))
    got = ev.evaluate(read_tum(tmp_path / "est.tum"), read_tum(tmp_path / "ref.tum"), max_diff=0.01)
    evo_rmse = rpe.get_statistic(metrics.StatisticsType.rmse)
    assert got.to_dict()["rpe"]["rotation"]["rmse"] == pytest.approx(evo_rmse, rel=1e-12)


def test_ties_are_decided_both_ways_by_evo_s_rounding() -> None:
    """The cases above are not one-sided: among halfway stamps at Unix times, evo's float64
    differences take the earlier neighbour for some and the later for others."""
    from camsmooth.evaluation.association import _nearest_indices

    rng = np.random.default_rng(0)
    base = 1311868164.0
    lo = np.sort(rng.integers(0, 10**9, 400)) * 2  # microseconds, even
    ref_abs = np.sort(np.concatenate([base + lo / 1e6, base + (lo + 3300) / 1e6]))
    est_abs = base + (lo + 1650) / 1e6
    _, got = _nearest_indices(est_abs - base, ref_abs - base, 0.01, (est_abs, ref_abs))
    evo = np.array([int(np.argmin(np.abs(ref_abs - s))) for s in est_abs])
    np.testing.assert_array_equal(got, evo)
    later = ref_abs[got] > est_abs
    assert later.any() and (~later).any()
