"""Absolute time bases: Unix seconds and integer nanoseconds, kept exactly, never computed on.

The property the whole pipeline owes its users: shifting a file's stamps by any origin (Unix
seconds, nanoseconds since 1970) changes no output pose and gives the shifted stamps back.
"""

from __future__ import annotations

import json
import warnings
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import car_drive

import camsmooth as cs
from camsmooth.cli.main import main
from camsmooth.curves.polyfast import ToleranceNotReached, fit_pieces
from camsmooth.geometry import quaternion as qt
from camsmooth.io import read_tum, write_tum
from camsmooth.timebase import TimeOrigin, format_seconds, rebase_nanoseconds, rebase_seconds

NS = 1_000_000_000
# The origins of the issue: none, a large relative clock, Unix seconds (TUM, evo), nanoseconds (EuRoC).
ORIGINS = [("s", 0), ("s", 1e6), ("s", 1.3e9), ("s", 1.7e9), ("ns", 1_400_000_000_000_000_000)]


# -- TimeOrigin ---------------------------------------------------------------------------


@settings(max_examples=200)
@given(n0=st.integers(10**17, 2 * 10**18), steps=st.lists(st.integers(1, 10**10), min_size=1, max_size=30))
def test_nanosecond_stamps_round_trip_exactly(n0, steps):
    ns = np.array([n0, *(n0 + np.cumsum(steps))], dtype=np.int64)
    times, origin = rebase_nanoseconds(ns)
    assert times[0] == 0.0 and origin.nanoseconds == n0
    np.testing.assert_array_equal(origin.absolute_nanoseconds(times), ns)
    # the decimal text is the exact stamp
    assert [Fraction(s) for s in origin.format_seconds(times)] == [Fraction(int(v), NS) for v in ns]


@settings(max_examples=200)
@given(s0=st.floats(1e8, 2e9), steps=st.lists(st.floats(1e-4, 100.0), min_size=1, max_size=30))
def test_second_stamps_round_trip_bit_for_bit(s0, steps):
    s = np.concatenate([[s0], s0 + np.cumsum(steps)])
    s = s[np.concatenate([[True], np.diff(s) > 0])]
    times, origin = rebase_seconds(s)
    assert times[0] == 0.0
    np.testing.assert_array_equal(origin.absolute_seconds(times), s)  # Sterbenz: exact
    assert [float(v) for v in origin.format_seconds(times)] == s.tolist()


def test_origin_difference_is_exact_across_units():
    a = TimeOrigin(nanoseconds=1_311_868_164_363_000_123)
    b = TimeOrigin(seconds=1311868164.25)
    assert a.minus(b) == pytest.approx(0.113000123, abs=1e-15)
    assert TimeOrigin.from_dict(a.to_dict()) == a and TimeOrigin.from_dict(b.to_dict()) == b
    with pytest.raises(cs.CamsmoothError, match="nanoseconds must be an integer"):
        TimeOrigin.from_dict({"nanoseconds": "12"})


def test_a_float_origin_is_the_decimal_the_file_printed():
    # 1305031102.1753 is the binary float 1305031102.17529988...: the file meant the decimal
    o = TimeOrigin(seconds=1305031102.1753)
    assert o.absolute_nanoseconds([0.0, 0.5]).tolist() == [1305031102175300000, 1305031102675300000]
    assert o.minus(TimeOrigin(nanoseconds=1305031102175300000)) == 0.0


def test_messages_print_times_as_numbers():
    assert format_seconds(np.float64(1311868229.576)) == "1311868229.576"
    assert format_seconds(0.5) == "0.5"
    assert "np.float64" not in repr(cs.Trajectory([1e9, 1e9 + 1], [[1, 0, 0, 0]] * 2, [[0, 0, 0]] * 2))


# -- TUM files as real tools write them ---------------------------------------------------


def _tum_lines(stamps, q, p):
    return [f"{s} " + " ".join(repr(float(v)) for v in (*x, *w[1:], w[0])) for s, x, w in zip(stamps, p, q)]


def test_unix_time_tum_keeps_its_stamps_to_the_printed_digit(tmp_path):
    stamps = ["1305031102.175304", "1305031102.211214", "1305031102.243211", "1305031102.2753"]
    q = qt.normalize(np.random.default_rng(1).normal(size=(4, 4)))
    src = tmp_path / "groundtruth.txt"
    src.write_text("# ground truth trajectory\n" + "\n".join(_tum_lines(stamps, q, np.zeros((4, 3)))) + "\n")
    traj = read_tum(src)
    assert traj.times[0] == 0.0 and traj.time_origin.seconds == 1305031102.175304
    assert traj.times[-1] == pytest.approx(0.0999961, abs=1e-6)
    out = tmp_path / "out.tum"
    write_tum(traj, out)
    written = [ln.split()[0] for ln in out.read_text().splitlines() if not ln.startswith("#")]
    assert written == stamps


def test_duplicate_stamps_keep_the_first_and_say_so(tmp_path):
    q = np.tile([1.0, 0, 0, 0], (5, 1))
    p = np.arange(15.0).reshape(5, 3)
    stamps = ["1311868164.3630", "1311868164.3930", "1311868164.3930", "1311868164.4230", "1311868164.4230"]
    f = tmp_path / "desk.txt"
    f.write_text("\n".join(_tum_lines(stamps, q, p)) + "\n")
    with pytest.warns(UserWarning, match=r"desk.txt:3: duplicate timestamp 1311868164.393, the same as "
                                         r"line 2: kept the first \(2 rows in all\)"):
        traj = read_tum(f)
    assert len(traj) == 3
    np.testing.assert_array_equal(traj.positions, p[[0, 1, 3]])  # the first of each stamp
    with pytest.raises(cs.InputError, match=r"desk.txt:3: duplicate timestamp .* line 2"):
        read_tum(f, strict=True)


def test_unordered_stamps_are_sorted_with_one_warning(tmp_path):
    q = np.tile([1.0, 0, 0, 0], (4, 1))
    p = np.arange(12.0).reshape(4, 3)
    f = tmp_path / "merged.tum"
    f.write_text("\n".join(_tum_lines(["10.0", "12.0", "11.0", "13.0"], q, p)) + "\n")
    with pytest.warns(UserWarning, match=r"merged.tum:3: timestamp 11.0 goes back from 12.0; sorted"):
        traj = read_tum(f)
    np.testing.assert_array_equal(traj.positions, p[[0, 2, 1, 3]])
    with pytest.raises(cs.InputError, match=r"merged.tum:3: timestamp 11.0 is before"):
        read_tum(f, strict=True)


def test_rounded_quaternions_are_normalised_silently_and_bad_ones_warned_once(tmp_path):
    f = tmp_path / "4dec.tum"
    f.write_text("".join(f"{i} 0 0 0 0.7071 0.0000 0.0000 0.7071\n" for i in range(50)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        traj = read_tum(f)  # norm 0.99999: a rounded unit quaternion, not a mistake
    assert np.allclose(np.linalg.norm(traj.quaternions, axis=1), 1.0)
    f.write_text("".join(f"{i} 0 0 0 0 0 0 1.01\n" for i in range(50)))
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        read_tum(f)
    assert len(w) == 1
    assert "4dec.tum:1: quaternion norm 1.01, normalised (and 49 more lines)" in str(w[0].message)


# -- the pipeline is blind to the origin (the property) -----------------------------


def _drive(seed: int, n: int = 90):
    """Irregular stamps on a 1/512 s grid (exact at any of ORIGINS), about 10 Hz, with gaps."""
    rng = np.random.default_rng(seed)
    ticks = np.cumsum(rng.integers(40, 64, n))  # 78 to 125 ms apart
    ticks[n // 2:] += 400  # a dropped-frame gap of 0.8 s
    t = (ticks - ticks[0]) / 512.0
    q, p = car_drive(t, seed, noise_deg=0.3, noise_m=0.02)
    return t, q, p


def _write_input(folder: Path, origin, t, q, p) -> Path:
    unit, value = origin
    if unit == "ns":
        f = folder / "data.csv"
        ns = value + np.rint(t * NS).astype(np.int64)
        rows = [f"{s}," + ",".join(repr(float(v)) for v in (*x, *w)) for s, x, w in zip(ns, p, q)]
        f.write_text("#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],"
                     "q_RS_z []\n" + "\n".join(rows) + "\n")
        return f
    f = folder / "traj.tum"
    stamps = [repr(value + float(v)) for v in t]
    assert all(float(s) - value == v for s, v in zip(stamps, t))  # exact at this origin
    f.write_text("\n".join(_tum_lines(stamps, q, p)) + "\n")
    return f


FIT_VARIANTS = {
    "interpolate": [],
    "smooth auto": ["--smooth", "auto"],
    "constant speed": ["--constant-speed", "both", "--frames", "120"],
    "keys auto": ["--smooth", "auto", "--keys", "auto"],
}


@pytest.mark.parametrize("variant", list(FIT_VARIANTS))
@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 10_000), which=st.sampled_from(ORIGINS[1:]))
def test_fit_is_blind_to_the_time_origin(tmp_path_factory, variant, seed, which):
    t, q, p = _drive(seed)
    outs = {}
    for origin in (("s", 0.0), which):
        d = tmp_path_factory.mktemp("o")
        src = _write_input(d, origin, t, q, p)
        out = d / ("out.csv" if origin[0] == "ns" else "out.tum")
        assert main(["fit", str(src), "-o", str(out), "-q", *FIT_VARIANTS[variant]]) == 0
        outs[origin] = cs.read(out)
    base, shifted = outs[("s", 0.0)], outs[which]
    assert len(base) == len(shifted)
    # new sample times are written as absolute float64 stamps: exact to one ulp of the stamp
    ulp = float(np.spacing(which[1] * (1e-9 if which[0] == "ns" else 1.0)))
    np.testing.assert_allclose(shifted.times, base.times, rtol=0, atol=max(ulp, 1e-12))
    assert float(qt.angle(shifted.quaternions, base.quaternions).max()) <= 1e-9
    assert float(np.abs(shifted.positions - base.positions).max()) <= 1e-9
    if not FIT_VARIANTS[variant] or variant.startswith("smooth"):  # sampled at the input's own stamps
        if which[0] == "ns":
            stamps = shifted.time_origin.absolute_nanoseconds(shifted.times)
            np.testing.assert_array_equal(stamps, which[1] + np.rint(t * NS).astype(np.int64))
        else:
            np.testing.assert_array_equal(shifted.absolute_times(), which[1] + t)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 10_000), which=st.sampled_from(ORIGINS[1:]))
def test_eval_is_blind_to_the_time_origin(tmp_path_factory, seed, which, capsys):
    t, q, p = _drive(seed)
    t_gt, q_gt, p_gt = t, *car_drive(t, seed)
    reports = []
    for origin in (("s", 0.0), which):
        d = tmp_path_factory.mktemp("e")
        (d / "est").mkdir()
        (d / "ref").mkdir()
        est = _write_input(d / "est", origin, t, q, p)
        ref = _write_input(d / "ref", origin, t_gt, q_gt, p_gt)
        capsys.readouterr()
        assert main(["eval", str(est), "-r", str(ref), "--json"]) == 0
        r = json.loads(capsys.readouterr().out)
        reports.append(r)
    a, b = reports
    assert a["association"]["matched"] == b["association"]["matched"] == len(t)
    for block in ("ape", "rpe"):
        for part in ("translation", "rotation"):
            for k in ("rmse", "mean", "max"):
                assert b[block][part][k] == pytest.approx(a[block][part][k], rel=1e-9, abs=1e-12)


def test_a_hand_built_unix_time_trajectory_fits_as_well_as_one_from_zero():
    t = np.arange(300) / 32.0  # exact at 1.3e9 too, so both trajectories have the same knots
    q, p = car_drive(t, 3)
    near = cs.fit(cs.Trajectory(t, q, p)).sample(n=1000, constant_speed="both")
    far_path = cs.fit(cs.Trajectory(1.3e9 + t, q, p))
    far = far_path.sample(n=1000, constant_speed="both")
    assert far_path.t_start == 1.3e9 and far_path.knots[-1] == 1.3e9 + t[-1]
    assert float(qt.angle(far.quaternions, near.quaternions).max()) < 1e-9
    assert float(np.abs(far.positions - near.positions).max()) < 1e-9
    # evaluation at the user's own (absolute) times works too
    assert float(qt.angle(far_path.orientation(1.3e9 + t[:5]), q[:5]).max()) < 1e-6


# -- the fast sampler is bounded on its own --------------------------------------------------


def test_the_fast_table_gives_up_cleanly_and_the_path_samples_exactly():
    knots = np.linspace(1.3e9, 1.3e9 + 1.0, 40)  # absolute knots: every node quantised to 0.24 us

    def wiggle(t):
        return np.c_[np.sin(1e3 * (t - 1.3e9))]

    with pytest.raises(ToleranceNotReached, match="did not reach"):
        fit_pieces(knots, wiggle, tol=1e-14, max_pieces=2000)
    traj = cs.Trajectory(np.arange(50) / 30.0, qt.normalize(np.random.default_rng(0).normal(size=(50, 4))),
                         np.zeros((50, 3)))
    path = cs.fit(traj)
    with pytest.warns(UserWarning, match="evaluating the curve exactly instead"):
        table = path.fast_table(tol_rad=1e-30)
    assert table is None
    fast, exact = path.sample(n=200), path.sample(n=200, exact=True)
    np.testing.assert_array_equal(fast.quaternions, exact.quaternions)
