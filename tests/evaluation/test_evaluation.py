"""Evaluation: association, Umeyama, APE/RPE against evo (to 1e-6 on the same TUM files),
interpolation against evo and scipy, smoothness against closed forms, bad input."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

import camsmooth.synth as synth
from camsmooth import evaluation as ev
from camsmooth.errors import CamsmoothError
from camsmooth.evaluation.association import _nearest_indices, distinct_count
from camsmooth.evaluation.errors import _chain
from camsmooth.geometry.rotations import quat_from_xyzw, xyzw_from_quat
from camsmooth.io import read_tum, write_tum
from camsmooth.synth.noise import NoiseModel, apply_noise
from camsmooth.trajectory import Trajectory


def _rot(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(xyzw_from_quat(q))


@pytest.fixture(scope="module")
def pair(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A ground truth and a noisy, scaled, rotated, shifted estimate with outliers, sign
    flips, dropped frames and jittered stamps, as TUM files."""
    d = tmp_path_factory.mktemp("eval")
    s = synth.make_scene("handheld", fps=30, duration=12, n_points=10)
    m = NoiseModel(rotation_deg=1.0, position_m=0.03, outlier_fraction=0.03, drop_fraction=0.1,
                   sign_flip_fraction=0.3, time_jitter_s=0.002, gaps=1)
    n = apply_noise(s.trajectory, m, seed=3).trajectory
    g = Rotation.from_euler("xyz", [10, -20, 30], degrees=True)
    q = quat_from_xyzw((g * _rot(n.quaternions)).as_quat())
    p = 1.7 * g.apply(n.positions.copy()) + [1.0, -2.0, 0.5]
    est = n.replace(quaternions=q, positions=p)
    write_tum(s.trajectory, d / "gt.tum")
    write_tum(est, d / "est.tum")
    return d / "gt.tum", d / "est.tum"


# -- evo cross-check -----------------------------------------------------------------------


@pytest.mark.parametrize("align", ["none", "se3", "sim3"])
def test_ape_rpe_match_evo(pair: tuple[Path, Path], align: str) -> None:
    pytest.importorskip("evo")
    from evo import main_ape, main_rpe
    from evo.core import metrics, sync
    from evo.tools import file_interface

    gt, est = pair
    ref_e = file_interface.read_tum_trajectory_file(str(gt))
    est_e = file_interface.read_tum_trajectory_file(str(est))
    ref_e, est_e = sync.associate_trajectories(ref_e, est_e, max_diff=0.01)
    kw = dict(align=align != "none", correct_scale=align == "sim3")
    PR = metrics.PoseRelation
    for delta, all_pairs in ((1, False), (5, False), (3, True)):
        ours = ev.evaluate(read_tum(est), read_tum(gt), alignment=align, delta=delta,
                           all_pairs=all_pairs).to_dict()
        assert ours["matched"] == est_e.num_poses
        for part, rel in (("translation", PR.translation_part),
                          ("rotation", PR.rotation_angle_deg)):
            a = main_ape.ape(copy.deepcopy(ref_e), copy.deepcopy(est_e), rel, **kw).stats
            r = main_rpe.rpe(copy.deepcopy(ref_e), copy.deepcopy(est_e), rel, delta=delta,
                             delta_unit=metrics.Unit.frames, all_pairs=all_pairs, **kw).stats
            for key in ("rmse", "mean", "median", "std", "min", "max"):
                assert ours["ape"][part][key] == pytest.approx(a[key], abs=1e-6), (part, key)
                assert ours["rpe"][part][key] == pytest.approx(r[key], abs=1e-6), (part, key)


@pytest.mark.parametrize("align", ["se3", "sim3", "scale"])
def test_alignment_applied_to_the_whole_estimate_is_evo_s(pair: tuple[Path, Path], tmp_path: Path,
                                                         align: str) -> None:
    """``Alignment.apply_to`` maps every pose of the estimate, matched or not, as evo maps its
    trajectory: the transform found on evo's associated copies (``PosePath3D.align``), then
    evo's ``scale`` and ``transform`` on the whole, unassociated estimate. The reference is cut
    to its middle, so that a third of the estimate has no partner."""
    pytest.importorskip("evo")
    from evo.core import lie_algebra as lie
    from evo.core import sync
    from evo.tools import file_interface

    full = read_tum(pair[0])
    middle = (full.times > 3.0) & (full.times < 9.0)
    gt, est = tmp_path / "middle.tum", pair[1]
    write_tum(full.replace(times=full.times[middle], quaternions=full.quaternions[middle],
                           positions=full.positions[middle]), gt)
    ref_e, est_e = sync.associate_trajectories(file_interface.read_tum_trajectory_file(str(gt)),
                                               file_interface.read_tum_trajectory_file(str(est)),
                                               max_diff=0.01)
    r, t, s = est_e.align(ref_e, correct_scale=align != "se3", correct_only_scale=align == "scale")
    whole = file_interface.read_tum_trajectory_file(str(est))
    if align != "se3":
        whole.scale(s)
    if align != "scale":
        whole.transform(lie.se3(r, t))

    estimate = read_tum(est)
    report = ev.evaluate(estimate, read_tum(gt), alignment=align)
    aligned = report.alignment.apply_to(estimate)
    assert len(aligned) > len(report.matched)  # the unmatched poses are mapped too
    np.testing.assert_allclose(aligned.positions, whole.positions_xyz, rtol=0, atol=1e-9)
    assert ev.rotation_angle(aligned.quaternions, whole.orientations_quat_wxyz).max() < 1e-9
    np.testing.assert_array_equal(aligned.times, estimate.times)
    assert aligned.time_origin == estimate.time_origin
    # the matched rows are the report's aligned estimate (the Trajectory renormalises its
    # quaternions: an ulp)
    eq, ep = report.estimate_aligned
    np.testing.assert_array_equal(aligned.positions[report.matched.est_index], ep)
    np.testing.assert_allclose(aligned.quaternions[report.matched.est_index], eq, rtol=0, atol=1e-15)


def test_umeyama_matches_evo_and_recovers_a_known_transform() -> None:
    pytest.importorskip("evo")
    from evo.core.geometry import umeyama_alignment

    rng = np.random.default_rng(0)
    x = rng.normal(size=(200, 3))
    R = Rotation.random(random_state=1).as_matrix()
    y = 2.5 * x @ R.T + [1, 2, 3] + rng.normal(0, 0.01, (200, 3))
    for scale in (False, True):
        r1, t1, s1 = ev.umeyama(x, y, with_scale=scale)
        r2, t2, s2 = umeyama_alignment(x.T, y.T, scale)
        np.testing.assert_allclose(r1, r2, atol=1e-12)
        np.testing.assert_allclose(t1, t2, atol=1e-12)
        assert s1 == pytest.approx(s2, abs=1e-12)
    r, t, s = ev.umeyama(x, 2.5 * x @ R.T + [1, 2, 3], with_scale=True)
    np.testing.assert_allclose(r, R, atol=1e-12)
    np.testing.assert_allclose(t, [1, 2, 3], atol=1e-12)
    assert s == pytest.approx(2.5, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31), st.floats(0.1, 10), st.booleans())
def test_umeyama_exact_for_any_similarity(seed: int, scale: float, reflect_points: bool) -> None:
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(20, 3)) * rng.uniform(0.1, 5, 3)
    if reflect_points:
        x[:, 2] *= -1
    R = Rotation.random(random_state=seed).as_matrix()
    t = rng.normal(size=3) * 10
    r1, t1, s1 = ev.umeyama(x, scale * x @ R.T + t, with_scale=True)
    np.testing.assert_allclose(r1, R, atol=1e-8)
    np.testing.assert_allclose(t1, t, atol=1e-7 * (1 + np.abs(t).max()))
    assert s1 == pytest.approx(scale, rel=1e-9)


def test_umeyama_degenerate() -> None:
    x = np.column_stack([np.linspace(0, 1, 10), np.zeros(10), np.zeros(10)])
    with pytest.raises(CamsmoothError, match="degenerate"):
        ev.umeyama(x, x + 1)


def _evo_matching(s1: np.ndarray, s2: np.ndarray, max_diff: float) -> tuple[list, list]:
    """evo's sorted-stamps loop, transcribed as a plain loop (the reference behaviour)."""
    pytest.importorskip("evo")
    from evo.core.sync import matching_time_indices

    return matching_time_indices(s1, s2, max_diff)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31), st.integers(3, 60), st.integers(3, 60), st.floats(0.0, 0.3))
def test_nearest_association_matches_evo(seed: int, n1: int, n2: int, max_diff: float) -> None:
    rng = np.random.default_rng(seed)
    s1 = np.cumsum(rng.uniform(0.01, 0.2, n1))
    s2 = np.cumsum(rng.uniform(0.01, 0.2, n2)) + rng.uniform(-0.5, 0.5)
    if rng.random() < 0.4:  # stamps on interleaved grids: ties (up to rounding)
        s1 = np.cumsum(rng.integers(1, 4, n1)) * 0.1
        s2 = np.cumsum(rng.integers(1, 4, n2)) * 0.1 + 0.05
    i1, i2 = _nearest_indices(s1, s2, max_diff)
    e1, e2 = _evo_matching(s1, s2, max_diff)
    np.testing.assert_array_equal(i1, e1)
    np.testing.assert_array_equal(i2, e2)


def test_interpolate_matches_evo_and_scipy() -> None:
    s = synth.make_scene("gimbal", fps=10, duration=6, n_points=10)
    ref = s.trajectory
    t = np.sort(np.random.default_rng(0).uniform(0, 6, 80))
    est = Trajectory(t, np.tile([1.0, 0, 0, 0], (80, 1)), np.zeros((80, 3)))
    m = ev.associate(est, ref, method="interpolate")
    assert len(m) == 80 and m.unmatched_estimate == 0
    sl = Slerp(ref.times, _rot(ref.quaternions))(t)
    np.testing.assert_allclose(_rot(m.ref_quaternions).as_matrix(), sl.as_matrix(), atol=1e-12)
    pytest.importorskip("evo")
    from evo.core.trajectory import PoseTrajectory3D

    e = PoseTrajectory3D(ref.positions, ref.quaternions, ref.times).interpolate(t)
    np.testing.assert_allclose(m.ref_positions, e.positions_xyz, atol=1e-12)
    ang = ev.rotation_angle(m.ref_quaternions, e.orientations_quat_wxyz)
    assert ang.max() < 1e-7


def test_reference_gaps_are_counted_not_bridged() -> None:
    t = np.arange(100) / 10.0
    q = np.tile([1.0, 0, 0, 0], (100, 1))
    p = np.column_stack([t, 0 * t, 0 * t])
    full = Trajectory(t, q, p)
    gap = full.select(np.r_[0:40, 60:100])  # 2 s without reference poses
    est = Trajectory(t + 0.03, q, p)
    m = ev.associate(est, gap, method="interpolate")
    inside = (est.times > gap.times[39]) & (est.times < gap.times[40])
    assert m.unmatched_estimate == inside.sum() + 1  # plus the last one, beyond the end
    n = ev.associate(est, gap, method="nearest", max_diff=0.04)
    assert n.unmatched_estimate == 20 and n.unmatched_reference == 0
    assert ev.evaluate(est, gap, association="interpolate").to_dict()["association"][
        "unmatched_estimate"] == m.unmatched_estimate


def test_bad_input() -> None:
    t = np.arange(10.0)
    q = np.tile([1.0, 0, 0, 0], (10, 1))
    p = np.column_stack([t, t**2, 0 * t])
    a = Trajectory(t, q, p)
    b = Trajectory(t + 100, q, p)
    with pytest.raises(CamsmoothError, match="no time overlap"):
        ev.evaluate(a, b)
    with pytest.raises(CamsmoothError, match="no time overlap"):
        ev.evaluate(a, b, association="interpolate")
    c = Trajectory(t + 8, q, p)  # overlaps by 2 poses only
    with pytest.raises(CamsmoothError, match="only 2 poses associated"):
        ev.evaluate(a, c)
    with pytest.raises(CamsmoothError, match="unknown alignment"):
        ev.evaluate(a, a, alignment="sim4")  # type: ignore[arg-type]


# -- RPE pairs -----------------------------------------------------------------------------


def test_rpe_seconds_equal_frames_on_a_regular_clock(pair: tuple[Path, Path]) -> None:
    gt = read_tum(pair[0])
    est = apply_noise(gt, NoiseModel(rotation_deg=1, position_m=0.02), seed=1).trajectory
    for all_pairs in (False, True):
        f = ev.evaluate(est, gt, delta=6, all_pairs=all_pairs).to_dict()["rpe"]
        s = ev.evaluate(est, gt, delta=0.2, delta_unit="seconds",
                        all_pairs=all_pairs).to_dict()["rpe"]
        assert f["count"] == s["count"]
        for part in ("translation", "rotation"):
            assert f[part]["rmse"] == pytest.approx(s[part]["rmse"], rel=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.integers(1, 6), min_size=1, max_size=80), st.integers(0, 5))
def test_chain_follows_pointers(steps: list[int], start_extra: int) -> None:
    n = len(steps)
    nxt = np.minimum(np.arange(n) + np.array(steps), n)
    got = _chain(nxt.astype(np.intp))
    want, i = [], 0
    while i < n:
        want.append(i)
        i = nxt[i]
    np.testing.assert_array_equal(got, want)


def _pairs_by_loop(t: np.ndarray, delta: float, all_pairs: bool, tol: float = 0.1
                   ) -> list[tuple[int, int]]:
    """The RPE pairs in seconds as the docstring defines them, one pose at a time."""
    def partner(i: int) -> tuple[int | None, bool]:
        if i + 1 >= len(t):
            return None, False
        target = t[i] + delta
        if target > t[-1] + tol * delta:
            return None, False
        d = np.abs(t[i + 1:] - target)
        j = i + 1 + int(np.argmin(d))
        return j, bool(d[j - i - 1] <= tol * delta)

    out = []
    if all_pairs:
        for i in range(len(t)):
            j, ok = partner(i)
            if ok:
                out.append((i, j))
        return out
    i = 0
    while True:
        j, ok = partner(i)
        if j is None:
            return out
        if ok:
            out.append((i, j))
        i = j


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**31), st.integers(2, 60), st.floats(0.05, 3.0), st.booleans())
def test_rpe_pairs_in_seconds_match_the_definition(seed: int, n: int, delta: float,
                                                   all_pairs: bool) -> None:
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.02, 0.5, n))
    i, j = ev.rpe_pairs(t, delta, "seconds", all_pairs=all_pairs)
    assert list(zip(i.tolist(), j.tolist(), strict=True)) == _pairs_by_loop(t, delta, all_pairs)


def test_rpe_seconds_skip_pairs_across_gaps() -> None:
    t = np.r_[np.arange(0, 5, 0.1), np.arange(7, 10, 0.1)]
    i, j = ev.rpe_pairs(t, 1.0, "seconds")
    dt = t[j] - t[i]
    assert np.all(np.abs(dt - 1.0) <= 0.1 + 1e-9)
    assert np.all(np.diff(i) > 0)
    assert not np.any((t[i] < 5) & (t[j] > 6))


# -- smoothness ----------------------------------------------------------------------------


def test_motion_profile_closed_forms() -> None:
    """Rotation about a world axis by theta = a t^2 (left-multiplied onto any start): the
    world angular velocity is 2 a t about that axis, acceleration 2 a, jerk 0; a cubic
    position c t^3 has jerk 6 c. Divided differences are exact for these on a regular grid."""
    t = np.linspace(0, 2, 41)
    a, axis = 0.3, np.array([1.0, 2.0, 2.0]) / 3.0
    q0 = Rotation.from_euler("xyz", [0.3, -1.0, 2.0])
    R = Rotation.from_rotvec(np.outer(a * t**2, axis)) * q0
    q = quat_from_xyzw(R.as_quat())
    c = np.array([0.5, -1.0, 2.0])
    p = np.outer(t**3, c)
    m = ev.motion_profile(t, q, p)
    np.testing.assert_allclose(m.angular_velocity, np.outer(2 * a * m.t_mid, axis), atol=1e-10)
    np.testing.assert_allclose(m.angular_acceleration, np.tile(2 * a * axis, (39, 1)), atol=1e-8)
    np.testing.assert_allclose(m.angular_jerk, 0, atol=1e-5)
    np.testing.assert_allclose(m.jerk, np.tile(6 * c, (38, 1)), atol=1e-8)
    # sign flips of the samples do not change anything
    q2 = q * np.where(np.arange(41) % 3 == 0, -1, 1)[:, None]
    m2 = ev.motion_profile(t, q2, p)
    np.testing.assert_allclose(m2.angular_velocity, m.angular_velocity, atol=1e-12)
    sm = ev.smoothness(Trajectory(t, q, p))
    assert sm["angular_acceleration_rms_deg_s2"] == pytest.approx(np.degrees(2 * a), rel=1e-8)
    assert sm["rotation_path_length_deg"] == pytest.approx(np.degrees(a * 4), rel=1e-9)
    assert sm["jerk_rms_m_s3"] == pytest.approx(6 * np.linalg.norm(c), rel=1e-9)


def test_path_smoothness_and_key_hits() -> None:
    camsmooth = pytest.importorskip("camsmooth")
    if not hasattr(camsmooth, "fit"):
        pytest.skip("camsmooth.fit not available yet")
    s = synth.make_scene("orbit", fps=5, duration=10, n_points=10)
    path = camsmooth.fit(s.trajectory)
    hits = ev.key_hit_error(path, s.trajectory)
    assert hits["rotation_max_deg"] < 1e-6 and hits["position_max_m"] < 1e-9
    dense = path.sample(np.linspace(path.t_start, path.t_end, 4001))
    a = ev.path_smoothness(path, samples=4001)
    b = ev.smoothness(dense)
    for k in ("angular_speed_rms_deg_s", "angular_acceleration_rms_deg_s2", "speed_rms_m_s",
              "rotation_path_length_deg"):
        assert a[k] == pytest.approx(b[k], rel=0.02), k


def test_report_keys_and_units(pair: tuple[Path, Path]) -> None:
    d = ev.evaluate(read_tum(pair[1]), read_tum(pair[0]), alignment="sim3").to_dict()
    assert d["matched"] > 3
    for block in ("ape", "rpe"):
        assert d[block]["translation"]["unit"] == "m"
        assert d[block]["rotation"]["unit"] == "deg"
        for k in ("rmse", "mean", "median", "max", "count"):
            assert k in d[block]["translation"] and k in d[block]["rotation"]
    # the estimate was scaled by 1.7 and rotated by the test: Sim(3) finds it back
    assert d["alignment"]["scale"] == pytest.approx(1 / 1.7, rel=0.02)
    g = Rotation.from_euler("xyz", [10, -20, 30], degrees=True)
    assert d["alignment"]["rotation_angle_deg"] == pytest.approx(np.degrees(g.magnitude()),
                                                                 abs=1.0)


def test_cli_numbers_match_the_evo_command_line(pair: tuple[Path, Path], tmp_path: Path,
                                                capsys: pytest.CaptureFixture) -> None:
    """`camsmooth eval --json` against `evo_ape` / `evo_rpe` themselves (Sim(3), delta 2)."""
    import json
    import os
    import subprocess
    import sys
    import zipfile

    pytest.importorskip("evo")
    bindir = Path(sys.executable).parent
    if not (bindir / "evo_ape").exists():
        pytest.skip("evo's command-line tools are not installed beside this Python")
    from camsmooth.cli.main import main

    gt, est = pair
    assert main(["eval", str(est), "-r", str(gt), "--align", "sim3", "--delta", "2",
                 "--json"]) == 0
    ours = json.loads(capsys.readouterr().out)
    env = {**os.environ, "HOME": str(tmp_path), "MPLBACKEND": "Agg"}  # evo writes ~/.evo
    for tool, block in (("evo_ape", "ape"), ("evo_rpe", "rpe")):
        for rel, part in (("trans_part", "translation"), ("angle_deg", "rotation")):
            z = tmp_path / f"{tool}-{rel}.zip"
            cmd = [str(bindir / tool), "tum", str(gt), str(est), "-as", "-r", rel,
                   "--save_results", str(z), "--no_warnings"]
            if tool == "evo_rpe":
                cmd += ["--delta", "2", "--delta_unit", "f"]
            subprocess.run(cmd, check=True, env=env, capture_output=True, timeout=120)
            with zipfile.ZipFile(z) as f:
                stats = json.loads(f.read("stats.json"))
            for k in ("rmse", "mean", "median", "std", "min", "max"):
                assert ours[block][part][k] == pytest.approx(stats[k], abs=1e-6), (tool, rel, k)


@pytest.mark.parametrize("evo_args, align", [
    (["tum", "{gt}", "{est}", "-as"], "sim3"),
    (["{gt}", "{est}", "-a", "--t_max_diff", "0.01", "--delta", "2", "--delta_unit", "f"], "se3"),
    (["{est}", "-r", "{gt}"], "none"),
])
def test_evo_spellings_on_the_command_line_give_evo_numbers(pair, capsys, evo_args, align):
    """`camsmooth eval` takes evo_ape's habits (reference first, -a / -as, --t_max_diff,
    --delta_unit f) and its numbers are evo's own for the same options."""
    pytest.importorskip("evo")
    from evo import main_ape, main_rpe
    from evo.core import metrics, sync
    from evo.tools import file_interface

    from camsmooth.cli.main import main

    gt, est = pair
    delta = 2 if "--delta" in evo_args else 1
    argv = [a.format(gt=gt, est=est) for a in evo_args]
    assert main(["eval", *argv, "--json"]) == 0
    ours = json.loads(capsys.readouterr().out)
    ref_e, est_e = sync.associate_trajectories(file_interface.read_tum_trajectory_file(str(gt)),
                                               file_interface.read_tum_trajectory_file(str(est)),
                                               max_diff=0.01)
    kw = dict(align=align != "none", correct_scale=align == "sim3")
    PR = metrics.PoseRelation
    for part, rel in (("translation", PR.translation_part), ("rotation", PR.rotation_angle_deg)):
        a = main_ape.ape(copy.deepcopy(ref_e), copy.deepcopy(est_e), rel, **kw).stats
        r = main_rpe.rpe(copy.deepcopy(ref_e), copy.deepcopy(est_e), rel, delta=delta,
                         delta_unit=metrics.Unit.frames, **kw).stats
        assert ours["ape"][part]["rmse"] == pytest.approx(a["rmse"], abs=1e-6)
        assert ours["rpe"][part]["rmse"] == pytest.approx(r["rmse"], abs=1e-6)


def test_evo_pose_relation_orders_the_table_and_unknown_ones_are_one_line(pair, capsys):
    from camsmooth.cli.main import main

    gt, est = pair
    assert main(["eval", str(gt), str(est), "-r", "angle_deg"]) == 0
    out = capsys.readouterr().out
    assert out.index("APE rotation") < out.index("APE translation")
    assert main(["eval", str(gt), str(est), "-r", "rot_part"]) == 1
    err = capsys.readouterr().err.strip()
    assert "-r rot_part" in err and "\n" not in err


@given(st.lists(st.integers(-5, 40), max_size=60), st.booleans())
def test_distinct_count_is_the_number_of_unique_values(values, sort):
    """The one-pass count on sorted pairs (and np.unique's otherwise) is the count of distinct
    values, for sorted and unsorted index arrays alike."""
    x = np.array(sorted(values) if sort else values, dtype=np.intp)
    assert distinct_count(x) == len(set(values))
