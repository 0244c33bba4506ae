"""EuRoC csv and KITTI poses: reading files built as the datasets publish them, exact round
trips (integer nanoseconds), evo's readers and evo's APE on the same files, bad input."""

from __future__ import annotations

import copy
import json
import re
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import unit_quaternions

from camsmooth import evaluation as ev
from camsmooth.errors import CamsmoothError, InputError
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt
from camsmooth.io.euroc import is_euroc_header, read_euroc, write_euroc
from camsmooth.io.kitti import looks_like_kitti, read_kitti, write_kitti
from camsmooth.io.tum import read_tum
from camsmooth.timebase import TimeOrigin
from camsmooth.trajectory import Trajectory

NS0 = 1403636579763555584  # the first ground-truth stamp of EuRoC MH_01_easy

STATE_HEADER = (
    "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
    "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
    "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
    "b_a_RS_S_z [m s^-2]"
)
VICON_HEADER = (
    "#timestamp [ns], p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []"
)


def _motion(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A smooth flight: ``(quaternions wxyz, positions m)`` at times ``t`` (s)."""
    p = np.c_[2.0 * np.cos(0.5 * t), 1.5 * np.sin(0.7 * t), 1.0 + 0.3 * np.sin(1.1 * t)]
    rv = np.c_[0.4 * np.sin(0.3 * t), 0.3 * np.cos(0.5 * t) - 0.3, 0.5 * t]
    return rt.quat_from_rotvec(rv), p


def _euroc_stamps(n: int, seed: int = 0) -> np.ndarray:
    """200 Hz integer nanoseconds near NS0, with the sub-microsecond jitter real files have."""
    rng = np.random.default_rng(seed)
    return NS0 + 5_000_000 * np.arange(n, dtype=np.int64) + rng.integers(-300, 300, n)


def _state_line(ns: int, p: np.ndarray, q: np.ndarray, v: np.ndarray) -> str:
    bias = [-0.003172, 0.021267, 0.078502, -0.025266, 0.136696, 0.075593]
    return f"{ns}," + ",".join(f"{x:.6f}" for x in [*p, *q, *v, *bias])


def _state_csv(path: Path, ns: np.ndarray, q: np.ndarray, p: np.ndarray, repeat: int | None = None) -> None:
    """A ``state_groundtruth_estimate0/data.csv``; ``repeat``: write row ``repeat`` twice."""
    v = np.gradient(p, axis=0) / 0.005
    lines = [STATE_HEADER]
    for i in range(len(ns)):
        lines.append(_state_line(int(ns[i]), p[i], q[i], v[i]))
        if i == repeat:
            lines.append(lines[-1])
    path.write_text("\n".join(lines) + "\n")


def _six(a: np.ndarray) -> np.ndarray:
    """What a 6-decimal file holds."""
    return np.round(a, 6)


# -- EuRoC: reading ------------------------------------------------------------------------


def test_read_state_groundtruth_with_a_repeated_stamp(tmp_path: Path) -> None:
    ns = _euroc_stamps(40)
    q, p = _motion((ns - NS0) / 1e9)
    f = tmp_path / "data.csv"
    _state_csv(f, ns, q, p, repeat=7)
    with pytest.warns(UserWarning, match=r"data\.csv:10: duplicate timestamp \d+, the same as line 9"):
        tr = read_euroc(f)
    assert len(tr) == 40
    assert tr.time_origin.nanoseconds == int(ns[0])
    assert np.array_equal(tr.time_origin.absolute_nanoseconds(tr.times), ns)
    np.testing.assert_array_equal(tr.positions, _six(p))
    q6 = _six(q)
    np.testing.assert_allclose(tr.quaternions, q6 / np.linalg.norm(q6, axis=1, keepdims=True), atol=1e-15)
    rep = tr.repeated_rows  # the dropped row, kept for evo-style evaluation
    assert rep.twins.tolist() == [7] and rep.fits(tr.times)  # line 10 repeats line 9, row 7
    assert tr.metadata == {"source": str(f), "format": "euroc", "dropped_duplicate_stamps": 1,
                           "sorted_unordered_stamps": 0}
    with pytest.raises(InputError, match=r"data\.csv:10: duplicate timestamp"):
        read_euroc(f, strict=True)


def test_read_vicon_pose_only_and_columns_by_name(tmp_path: Path) -> None:
    ns = _euroc_stamps(10)
    q, p = _motion((ns - NS0) / 1e9)
    q, p = q.tolist(), p.tolist()  # Python floats: repr is the shortest round-trip text
    vicon = tmp_path / "vicon0.csv"
    vicon.write_text(VICON_HEADER + "\n" + "".join(
        f"{n},{p[i][0]!r},{p[i][1]!r},{p[i][2]!r},{q[i][0]!r},{q[i][1]!r},{q[i][2]!r},{q[i][3]!r}\n"
        for i, n in enumerate(ns)))
    # The same poses with the columns in another order (quaternion xyzw first, a frame index).
    shuffled = tmp_path / "shuffled.csv"
    head = "timestamp,q_RS_x,q_RS_y,q_RS_z,q_RS_w,frame,p_RS_R_z [m],p_RS_R_x [m],p_RS_R_y [m]\n"
    shuffled.write_text(head + "".join(
        f"{n},{q[i][1]!r},{q[i][2]!r},{q[i][3]!r},{q[i][0]!r},{i},{p[i][2]!r},{p[i][0]!r},{p[i][1]!r}\n"
        for i, n in enumerate(ns)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        a, b = read_euroc(vicon), read_euroc(shuffled)
    for tr in (a, b):
        assert np.array_equal(tr.time_origin.absolute_nanoseconds(tr.times), ns)
        np.testing.assert_array_equal(tr.positions, p)
        np.testing.assert_allclose(tr.quaternions, q, atol=1e-15)
    assert is_euroc_header(VICON_HEADER) and is_euroc_header(STATE_HEADER)
    assert is_euroc_header("timestamp,q_RS_w,q_RS_x,q_RS_y,q_RS_z")
    assert not is_euroc_header("# timestamp tx ty tz qx qy qz qw")
    assert not is_euroc_header("1403636579763555584,1,2,3,1,0,0,0")


@pytest.mark.parametrize("ncols", [8, 17])
def test_headerless_file_assumes_the_euroc_order_with_one_warning(tmp_path: Path, ncols: int) -> None:
    ns = _euroc_stamps(5)
    q, p = _motion((ns - NS0) / 1e9)
    f = tmp_path / "nohead.csv"
    f.write_text("".join(_state_line(int(n), p[i], q[i], np.zeros(3)).rsplit(",", 17 - ncols)[0] + "\n"
                         for i, n in enumerate(ns)))
    with pytest.warns(UserWarning, match=rf"nohead\.csv:1: no header line; assuming EuRoC's {ncols}-") as w:
        tr = read_euroc(f)
    assert len(w) == 1
    np.testing.assert_array_equal(tr.positions, _six(p))
    assert np.array_equal(tr.time_origin.absolute_nanoseconds(tr.times), ns)


def test_unordered_rows_are_sorted(tmp_path: Path) -> None:
    ns = _euroc_stamps(6)
    q, p = _motion((ns - NS0) / 1e9)
    f = tmp_path / "swap.csv"
    rows = [_state_line(int(n), p[i], q[i], np.zeros(3)) for i, n in enumerate(ns)]
    rows[2], rows[3] = rows[3], rows[2]
    f.write_text(STATE_HEADER + "\n" + "\n".join(rows) + "\n")
    with pytest.warns(UserWarning, match=r"swap\.csv:5: timestamp \d+ goes back"):
        tr = read_euroc(f)
    assert np.array_equal(tr.time_origin.absolute_nanoseconds(tr.times), ns)
    np.testing.assert_array_equal(tr.positions, _six(p))
    with pytest.raises(InputError, match=r"swap\.csv:5: timestamp \d+ is before"):
        read_euroc(f, strict=True)


# -- EuRoC: writing and round trips --------------------------------------------------------


def test_write_read_round_trip_keeps_the_nanoseconds(tmp_path: Path) -> None:
    ns = _euroc_stamps(50, seed=4)
    q, p = _motion((ns - NS0) / 1e9)
    src = tmp_path / "gt.csv"
    _state_csv(src, ns, q, p)
    tr = read_euroc(src)
    out = tmp_path / "out.csv"
    write_euroc(tr, out)
    text = out.read_text().splitlines()
    assert text[0] == ("#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],"
                       "q_RS_y [],q_RS_z []")
    assert [int(line.split(",")[0]) for line in text[1:]] == ns.tolist()
    back = read_euroc(out)
    assert np.array_equal(back.time_origin.absolute_nanoseconds(back.times), ns)
    assert back.time_origin == tr.time_origin
    np.testing.assert_allclose(back.positions, tr.positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(back.quaternions, tr.quaternions, rtol=0, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_round_trip_random_poses_and_int64_stamps(data: st.DataObject) -> None:
    n = data.draw(st.integers(1, 12))
    first = data.draw(st.integers(1_300_000_000_000_000_000, 1_500_000_000_000_000_000))
    steps = data.draw(st.lists(st.integers(1, 10**10), min_size=n - 1, max_size=n - 1))
    ns = np.array([first] + steps, dtype=np.int64).cumsum()
    q = data.draw(unit_quaternions(n))
    p = np.array(data.draw(st.lists(st.tuples(*[st.floats(-1e4, 1e4)] * 3), min_size=n, max_size=n)))
    t = (ns - ns[0]).astype(np.float64) / 1e9
    tr = Trajectory(t, q, p, time_origin=TimeOrigin(nanoseconds=int(ns[0])))
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "r.csv"
        write_euroc(tr, f)
        back = read_euroc(f)
    assert back.time_origin.absolute_nanoseconds(back.times).tolist() == ns.tolist()
    np.testing.assert_array_equal(back.positions, tr.positions)
    np.testing.assert_allclose(back.quaternions, tr.quaternions, rtol=0, atol=1e-15)


def test_writes_a_float_seconds_origin_as_nanoseconds(tmp_path: Path) -> None:
    tr = Trajectory([0.0, 0.5, 1.0], np.tile([1.0, 0, 0, 0], (3, 1)), np.zeros((3, 3)))
    shifted = tr.replace(time_origin=tr.time_origin.shifted(1403636579.5))
    write_euroc(shifted, tmp_path / "s.csv")
    stamps = [line.split(",")[0] for line in (tmp_path / "s.csv").read_text().splitlines()[1:]]
    assert stamps == ["1403636579500000000", "1403636580000000000", "1403636580500000000"]


# -- EuRoC: bad input ----------------------------------------------------------------------


GOOD = "1403636579763555584,4.688319,-1.786938,0.783338,0.534108,-0.153029,-0.827383,-0.082152"
GOOD2 = "1403636579768555520,4.688177,-1.786770,0.787350,0.534640,-0.152990,-0.826976,-0.082863"


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        (f"{VICON_HEADER}\n{GOOD}\n{GOOD2},0.5\n", 3,
         "expected 8 comma-separated values (the header's columns), found 9"),
        (f"{VICON_HEADER}\n{GOOD}\n1403636579.768,1,2,3,1,0,0,0\n", 3,
         "timestamp '1403636579.768' is not an integer"),
        (f"{VICON_HEADER}\n{GOOD}\nabc,1,2,3,1,0,0,0\n", 3, "timestamp 'abc' is not a number"),
        (f"{VICON_HEADER}\n{GOOD}\n99999999999999999999,1,2,3,1,0,0,0\n", 3, "beyond the int64 range"),
        (f"{VICON_HEADER}\n\n{GOOD}\n{GOOD2[:-9]}x\n", 4, "not a number: 'x' (q_RS_z)"),
        (f"{VICON_HEADER}\n{GOOD}\n1403636579768555520,nan,2,3,1,0,0,0\n", 3,
         "NaN or infinite value (p_RS_R_x)"),
        (f"{VICON_HEADER}\n{GOOD}\n1403636579768555520,1,2,3,0,0,0,0\n", 3, "zero quaternion"),
        ("#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m]\n1403636579763555584,1,2,3\n", 1,
         "no orientation columns"),
        ("#timestamp,p_RS_R_x,p_RS_R_y,p_RS_R_z,q_RS_w,q_RS_x,q_RS_y\n", 1, "but not q_RS_z"),
        ("#time,x,y,z\n1,2,3,4\n", 1, "no '#timestamp' column"),
        ("\n1403636579763555584,1,2,3,1\n", 2, "no header, and 5 values is not EuRoC's 8"),
    ],
)
def test_bad_euroc_files_name_file_and_line(tmp_path: Path, text: str, line: int, what: str) -> None:
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(InputError) as e:
        read_euroc(f)
    msg = str(e.value)
    assert f"bad.csv:{line}: " in msg and what in msg and "\n" not in msg
    assert e.value.line == line


@pytest.mark.parametrize(("content", "what"), [(b"", "no poses (empty file)"),
                                               (VICON_HEADER.encode() + b"\n", "no poses (only a header)"),
                                               (b"#timestamp,\xff\xfe\n", "not a text file")])
def test_empty_or_binary_euroc_files(tmp_path: Path, content: bytes, what: str) -> None:
    f = tmp_path / "bad.csv"
    f.write_bytes(content)
    with pytest.raises(InputError, match=rf"bad\.csv: {re.escape(what)}"):
        read_euroc(f)


# -- KITTI ---------------------------------------------------------------------------------


def _kitti_lines(m: np.ndarray, fmt: str = "%e") -> str:
    """Pose lines as KITTI's devkit prints them (``%e``: 7 significant digits)."""
    return "".join(" ".join(fmt % v for v in row) + "\n" for row in m[:, :3, :].reshape(-1, 12).tolist())


def _kitti_sequence(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(times s, 4x4 world_from_cam)`` at KITTI's ~10.37 Hz, starting at the identity."""
    t = np.arange(n) * 0.1036
    q, p = _motion(t)
    m = Trajectory(t, q, p).matrices()
    first = np.linalg.inv(m[0])
    return t, first @ m  # KITTI's world is the first camera


def test_read_kitti_with_times_file(tmp_path: Path) -> None:
    t, m = _kitti_sequence(30)
    poses, times = tmp_path / "00.txt", tmp_path / "times.txt"
    poses.write_text(_kitti_lines(m))
    times.write_text("".join(f"{s:e}\n" for s in t))
    assert looks_like_kitti(poses.read_text().splitlines()[0])
    assert not looks_like_kitti("0.1 1 2 3 0 0 0 1") and not looks_like_kitti(" ".join(["x"] * 12))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # 7-digit rotations are silently re-orthonormalised
        tr = read_kitti(poses, times=times)
    np.testing.assert_allclose(tr.times, [float(f"{s:e}") for s in t], rtol=0, atol=0)
    assert tr.time_origin.is_zero
    np.testing.assert_allclose(tr.matrices(), m, atol=2e-6)
    printed = np.array([[float(f"{v:e}") for v in row] for row in m[:, :3, 3]])
    np.testing.assert_array_equal(tr.positions, printed)
    r = tr.rotation_matrices()
    np.testing.assert_allclose(np.swapaxes(r, 1, 2) @ r, np.tile(np.eye(3), (30, 1, 1)), atol=1e-14)
    assert tr.metadata["format"] == "kitti" and tr.metadata["times"] == str(times)
    tr10 = read_kitti(poses)
    np.testing.assert_allclose(tr10.times, np.arange(30) / 10.0)
    assert tr10.metadata["fps"] == 10.0
    np.testing.assert_allclose(read_kitti(poses, fps=20).times, np.arange(30) / 20.0)
    with pytest.raises(CamsmoothError, match="not both"):
        read_kitti(poses, times=times, fps=10)
    with pytest.raises(CamsmoothError, match="fps must be a positive"):
        read_kitti(poses, fps=0)


def test_kitti_times_repeated_or_unordered(tmp_path: Path) -> None:
    _, m = _kitti_sequence(6)
    poses, times = tmp_path / "p.txt", tmp_path / "times.txt"
    poses.write_text(_kitti_lines(m, "%.17g"))
    times.write_text("0.0\n0.1\n0.1\n0.3\n0.2\n0.5\n")
    with pytest.warns(UserWarning) as w:
        tr = read_kitti(poses, times=times)
    msgs = [str(x.message) for x in w]
    assert any("times.txt:3: duplicate timestamp 0.1" in s for s in msgs)
    assert any("times.txt:5: timestamp 0.2 goes back" in s for s in msgs)
    np.testing.assert_array_equal(tr.times, [0.0, 0.1, 0.2, 0.3, 0.5])
    np.testing.assert_allclose(tr.matrices(), m[[0, 1, 4, 3, 5]], atol=1e-14)  # poses follow their times
    with pytest.raises(InputError, match=r"times\.txt:3: duplicate timestamp"):
        read_kitti(poses, times=times, strict=True)


def test_kitti_write_read_round_trip(tmp_path: Path) -> None:
    t, m = _kitti_sequence(25)
    q, p = _motion(t)
    tr = Trajectory(t, q, p).replace(time_origin=Trajectory(t, q, p).time_origin.shifted(1317384506.25))
    write_kitti(tr, tmp_path / "p.txt", tmp_path / "t.txt")
    assert all(len(line.split()) == 12 for line in (tmp_path / "p.txt").read_text().splitlines())
    back = read_kitti(tmp_path / "p.txt", times=tmp_path / "t.txt")
    np.testing.assert_allclose(back.matrices(), tr.matrices(), rtol=0, atol=1e-12)
    assert back.time_origin.format_seconds(back.times) == tr.time_origin.format_seconds(tr.times)
    write_kitti(tr, tmp_path / "only.txt")
    np.testing.assert_allclose(read_kitti(tmp_path / "only.txt").positions, tr.positions, rtol=0, atol=0)


@settings(max_examples=60, deadline=None)
@given(unit_quaternions(), st.integers(0, 2**31 - 1))
def test_kitti_round_trip_random_rotations(q: np.ndarray, seed: int) -> None:
    rng = np.random.default_rng(seed)
    m = np.zeros((len(q), 3, 4))
    m[:, :, :3] = rt.matrix_from_quat(q)
    m[:, :, 3] = rng.normal(scale=100.0, size=(len(q), 3))
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "p.txt"
        f.write_text(_kitti_lines(m, "%r"))
        tr = read_kitti(f)
        write_kitti(tr, Path(d) / "q.txt")
        again = read_kitti(Path(d) / "q.txt")
    np.testing.assert_allclose(tr.matrices()[:, :3, :], m, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(again.positions, tr.positions)
    np.testing.assert_allclose(again.matrices(), tr.matrices(), rtol=0, atol=1e-14)


def test_kitti_rotation_checks(tmp_path: Path) -> None:
    _, m = _kitti_sequence(4)
    f = tmp_path / "p.txt"
    scaled = m.copy()
    scaled[2, :3, :3] *= 1.01
    f.write_text(_kitti_lines(scaled, "%r"))
    with pytest.warns(UserWarning, match=r"p\.txt:3: rotation far from orthonormal .* nearest rotation"):
        tr = read_kitti(f)
    np.testing.assert_allclose(tr.matrices()[2], m[2], atol=1e-12)
    for r, det in ((np.diag([1.0, 1.0, -1.0]), "-1"), (np.diag([1.0, 1.0, 0.0]), "0")):
        bad = m.copy()
        bad[1, :3, :3] = r
        f.write_text(_kitti_lines(bad, "%r"))
        with pytest.raises(InputError, match=rf"p\.txt:2: rotation has determinant {det} "):
            read_kitti(f)


@pytest.mark.parametrize(
    ("poses", "times", "name", "line", "what"),
    [
        ("1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n", None, "p.txt", 2, "expected 12 numbers"),
        ("# kitti\n1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 x\n", None, "p.txt", 3,
         "not a number: 'x'"),
        ("1 0 0 0 0 1 0 0 0 0 1 nan\n", None, "p.txt", 1, "NaN or infinite value"),
        ("1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 1 0 1 0 0 0 0 1 0\n", "0.0\n0.1 0.2\n", "t.txt", 2,
         "expected 1 time in seconds, found 2 values"),
        ("1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 1 0 1 0 0 0 0 1 0\n", "0.0\ninf\n", "t.txt", 2, "NaN or infinite"),
    ],
)
def test_bad_kitti_files_name_file_and_line(tmp_path: Path, poses: str, times: str | None, name: str,
                                            line: int, what: str) -> None:
    (tmp_path / "p.txt").write_text(poses)
    if times is not None:
        (tmp_path / "t.txt").write_text(times)
    with pytest.raises(InputError) as e:
        read_kitti(tmp_path / "p.txt", times=None if times is None else tmp_path / "t.txt")
    assert f"{name}:{line}: " in str(e.value) and what in str(e.value)


def test_kitti_times_count_and_empty_files(tmp_path: Path) -> None:
    (tmp_path / "p.txt").write_text("1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 1 0 1 0 0 0 0 1 0\n")
    (tmp_path / "t.txt").write_text("0.0\n0.1\n0.2\n")
    with pytest.raises(InputError, match=r"t\.txt: 3 times for the 2 poses of .*p\.txt"):
        read_kitti(tmp_path / "p.txt", times=tmp_path / "t.txt")
    (tmp_path / "e.txt").write_text("\n# nothing\n")
    with pytest.raises(InputError, match=r"e\.txt: no numbers"):
        read_kitti(tmp_path / "e.txt")
    (tmp_path / "b.txt").write_bytes(b"\x89PNG\r\n\x1a\n\xff")
    with pytest.raises(InputError, match=r"b\.txt: not a text file"):
        read_kitti(tmp_path / "b.txt")


# -- evo's readers -------------------------------------------------------------------------


def test_readers_agree_with_evo(tmp_path: Path) -> None:
    pytest.importorskip("evo")
    from evo.tools import file_interface

    ns = _euroc_stamps(30)
    q, p = _motion((ns - NS0) / 1e9)
    f = tmp_path / "data.csv"
    _state_csv(f, ns, -q, p, repeat=4)  # w < 0 in the file: a sign-blind comparison
    with pytest.warns(UserWarning, match="duplicate"):
        ours = read_euroc(f)
    theirs = file_interface.read_euroc_csv_trajectory(str(f))
    assert theirs.num_poses == len(ours) + 1  # evo keeps the repeated row
    keep = np.r_[0:5, 6:31]
    np.testing.assert_array_equal(theirs.positions_xyz[keep], ours.positions)
    eq = theirs.orientations_quat_wxyz[keep]
    eq = eq / np.linalg.norm(eq, axis=1, keepdims=True)
    np.testing.assert_allclose(qt.canonical(eq), qt.canonical(ours.quaternions), atol=1e-15)
    # evo's stamps are float seconds (ns / 1e9, 0.24 us resolution); ours are exact.
    np.testing.assert_allclose(theirs.timestamps[keep], ours.absolute_times(), rtol=0, atol=5e-7)

    _, m = _kitti_sequence(20)
    for fmt, tol in (("%e", 2e-6), ("%r", 1e-14)):
        k = tmp_path / "k.txt"
        k.write_text(_kitti_lines(m, fmt))
        ours_k = read_kitti(k)
        theirs_k = file_interface.read_kitti_poses_file(str(k))
        np.testing.assert_allclose(np.array(theirs_k.poses_se3), ours_k.matrices(), rtol=0, atol=tol)
        np.testing.assert_array_equal(theirs_k.positions_xyz, ours_k.positions)


# -- evo's APE on the same files -----------------------------------------------------------


def _evo_ape(ref, est, align: str) -> dict[str, dict[str, float]]:
    """evo_ape's pipeline on already associated trajectories: Umeyama, then APE."""
    from evo.core import metrics

    est = copy.deepcopy(est)
    if align != "none":
        est.align(ref, correct_scale=align == "sim3")
    out = {}
    for part, rel in (("translation", metrics.PoseRelation.translation_part),
                      ("rotation", metrics.PoseRelation.rotation_angle_deg)):
        ape = metrics.APE(rel)
        ape.process_data((ref, est))
        out[part] = {**ape.get_all_statistics(), "error": ape.error}
    return out


def _ours(report: ev.Report) -> dict[str, dict[str, float]]:
    return {"translation": ev.stats(report.ape_translation).to_dict(),
            "rotation": ev.stats(np.degrees(report.ape_rotation)).to_dict()}


KEYS = ("rmse", "mean", "median", "std", "min", "max")


@pytest.fixture(scope="module")
def euroc_pair(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """A 200 Hz EuRoC ground truth and a 20 Hz TUM estimate on Unix seconds (stamps within
    4 us of the ground truth's, noisy, in a slightly different world frame), with one stamp repeated by a
    second, different pose; and the same estimate without the repeated row."""
    d = tmp_path_factory.mktemp("euroc_ape")
    rng = np.random.default_rng(11)
    ns = _euroc_stamps(800, seed=2)
    q, p = _motion((ns - NS0) / 1e9)
    _state_csv(d / "gt.csv", ns, q, p)
    pick = np.arange(3, 800, 10)
    est_ns = ns[pick] + rng.integers(-4000, 4000, len(pick))
    g = rt.quat_from_rotvec([0.02, -0.03, 0.05])  # the estimate's world, a little off
    noise = rt.quat_from_rotvec(rng.normal(scale=np.radians(1.0), size=(len(pick), 3)))
    eq = qt.multiply(g, qt.multiply(q[pick], noise))
    ep = qt.rotate(g, p[pick] + rng.normal(scale=0.02, size=(len(pick), 3))) + [0.05, -0.1, 0.02]

    def line(stamp: float, q1: np.ndarray, p1: np.ndarray) -> str:
        return " ".join(repr(float(v)) for v in [stamp, *p1, *q1[1:], q1[0]])

    stamps = [int(s) / 10**9 for s in est_ns]  # integer division: correctly rounded seconds
    rows = [line(s, a, b) for s, a, b in zip(stamps, eq, ep)]
    dup = 37
    other = line(stamps[dup], qt.multiply(eq[dup], rt.quat_from_rotvec([0.0, 0.05, 0.0])), ep[dup] + 0.1)
    (d / "est.tum").write_text("\n".join(rows[:dup + 1] + [other] + rows[dup + 1:]) + "\n")
    (d / "est_first.tum").write_text("\n".join(rows) + "\n")
    return {"gt": d / "gt.csv", "est": d / "est.tum", "est_first": d / "est_first.tum", "dup": dup,
            "n": len(rows)}


def _evo_ape_files(ref_path, est_path, ref_kind: str, est_kind: str, align: str):
    """``evo_ape`` on files: evo's readers, ``associate_trajectories`` (max diff 0.01 s), APE."""
    from evo.core import sync
    from evo.tools import file_interface

    readers = {"euroc": file_interface.read_euroc_csv_trajectory,
               "tum": file_interface.read_tum_trajectory_file}
    r, e = sync.associate_trajectories(readers[ref_kind](str(ref_path)), readers[est_kind](str(est_path)),
                                       max_diff=0.01)
    return _evo_ape(r, e, align), e.num_poses


@pytest.mark.parametrize("align", ["none", "se3"])
def test_ape_euroc_reference_tum_estimate_matches_evo(euroc_pair: dict, align: str) -> None:
    """``evo_ape euroc gt.csv est.tum [-a]`` against ``evaluate(..., association="nearest")``,
    with a stamp of the estimate repeated by a second, different pose.

    evo reads the repeated stamp as two poses, each paired with the same ground-truth pose
    (n + 1 pairs, that stamp weighing twice in the alignment and the statistics); camsmooth
    keeps the first row in the trajectory and the second beside it, and by default counts
    both as evo does. With ``duplicates="first"`` its numbers are evo's on the file without
    the later row."""
    pytest.importorskip("evo")
    gt, n, dup = euroc_pair["gt"], euroc_pair["n"], euroc_pair["dup"]
    with pytest.warns(UserWarning, match=rf"est\.tum:{dup + 2}: duplicate timestamp"):
        est = read_tum(euroc_pair["est"])
    ref = read_euroc(gt)
    evo_raw, pairs = _evo_ape_files(gt, euroc_pair["est"], "euroc", "tum", align)
    assert pairs == n + 1
    report = ev.evaluate(est, ref, association="nearest", max_diff=0.01, alignment=align)
    assert len(report.matched) == n + 1
    ours = _ours(report)
    for part in ("translation", "rotation"):
        for key in KEYS:
            assert ours[part][key] == pytest.approx(evo_raw[part][key], rel=0, abs=1e-9), (part, key)
        np.testing.assert_allclose(evo_raw[part]["error"], report.ape_translation if part == "translation"
                                   else np.degrees(report.ape_rotation), rtol=0, atol=1e-9)

    evo_first, pairs = _evo_ape_files(gt, euroc_pair["est_first"], "euroc", "tum", align)
    assert pairs == n
    first = ev.evaluate(est, ref, association="nearest", max_diff=0.01, alignment=align,
                        duplicates="first")
    assert len(first.matched) == n
    ours = _ours(first)
    for part in ("translation", "rotation"):
        for key in KEYS:
            assert ours[part][key] == pytest.approx(evo_first[part][key], rel=0, abs=1e-9), (part, key)
    assert abs(evo_raw["translation"]["rmse"] - evo_first["translation"]["rmse"]) > 1e-4  # it matters


def test_cli_eval_gives_evos_ape_on_a_euroc_reference(euroc_pair: dict, capsys) -> None:
    """The command, end to end: ``camsmooth eval est.tum -r gt.csv --align se3 --json``."""
    pytest.importorskip("evo")
    from camsmooth.cli.main import main

    evo_raw, _ = _evo_ape_files(euroc_pair["gt"], euroc_pair["est"], "euroc", "tum", "se3")
    assert main(["eval", str(euroc_pair["est"]), "-r", str(euroc_pair["gt"]), "--align", "se3",
                 "--json"]) == 0
    out = capsys.readouterr()
    assert "est.tum:39: duplicate timestamp" in out.err  # said once, on stderr
    d = json.loads(out.out)
    assert d["association"]["repeated_stamp_pairs"] == 1
    for part in ("translation", "rotation"):
        for key in ("rmse", "mean", "median", "max"):
            assert d["ape"][part][key] == pytest.approx(evo_raw[part][key], rel=0, abs=1e-9), (part, key)


def test_a_repeated_stamp_in_the_longer_trajectory_pairs_as_evo_pairs_it(tmp_path: Path) -> None:
    """A ground truth (the longer file, as TUM fr2/desk's at line 10863) repeating a stamp with
    a second pose: evo's search takes the later row for queries at or after the stamp and the
    first before it; so does camsmooth, and the APE is evo's."""
    pytest.importorskip("evo")
    rng = np.random.default_rng(3)
    t = 1311868164.25 + np.arange(400) / 128.0  # exact float stamps, 128 Hz
    q, p = _motion(t - t[0])
    rows = [" ".join(repr(float(v)) for v in [s, *b, *a[1:], a[0]]) for s, a, b in zip(t, q, p)]
    dup = 200
    moved = qt.multiply(q[dup], rt.quat_from_rotvec([0.0, 0.0, 0.1]))
    rows.insert(dup + 1, " ".join(repr(float(v)) for v in [t[dup], *(p[dup] + 0.3), *moved[1:], moved[0]]))
    (tmp_path / "gt.txt").write_text("\n".join(rows) + "\n")
    pick = np.unique(np.r_[np.arange(6, 400, 13), dup])  # includes the repeated stamp itself
    est_t = t[pick] + rng.choice([-0.002, 0.0, 0.002], len(pick))
    est_t[pick == dup] = t[dup] + 0.001  # after it: evo takes the later row
    est_t[np.searchsorted(pick, dup) - 1] = t[pick[np.searchsorted(pick, dup) - 1]]
    noise = rt.quat_from_rotvec(rng.normal(scale=0.01, size=(len(pick), 3)))
    eq, ep = qt.multiply(q[pick], noise), p[pick] + rng.normal(scale=0.01, size=(len(pick), 3))
    (tmp_path / "est.txt").write_text("\n".join(" ".join(repr(float(v)) for v in [s, *b, *a[1:], a[0]])
                                                for s, a, b in zip(est_t, eq, ep)) + "\n")
    with pytest.warns(UserWarning, match="gt.txt:202: duplicate timestamp"):
        ref = read_tum(tmp_path / "gt.txt")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        est = read_tum(tmp_path / "est.txt")
    for align in ("none", "se3"):
        theirs, pairs = _evo_ape_files(tmp_path / "gt.txt", tmp_path / "est.txt", "tum", "tum", align)
        report = ev.evaluate(est, ref, association="nearest", max_diff=0.01, alignment=align)
        assert len(report.matched) == pairs == len(pick)
        ours = _ours(report)
        for part in ("translation", "rotation"):
            for key in KEYS:
                assert ours[part][key] == pytest.approx(theirs[part][key], rel=0, abs=1e-9), \
                    (align, part, key)


def test_evo_picks_the_later_row_of_a_repeated_stamp_in_the_longer_trajectory() -> None:
    """Where the repeated stamp is in the trajectory evo searches (the longer one), its
    binary search (``searchsorted(side="right")``, ties to the earlier neighbour) lands on
    the later row of the two for a stamp at or after it; camsmooth, having dropped that row,
    pairs the first."""
    pytest.importorskip("evo")
    from evo.core.sync import matching_time_indices

    short = np.array([0.0, 1.0, 1.0004, 2.0])
    long = np.array([0.0, 0.5, 1.0, 1.0, 1.5, 2.0])
    assert matching_time_indices(short, long, max_diff=0.01) == ([0, 1, 2, 3], [0, 3, 3, 5])
    assert matching_time_indices(np.array([0.9996]), long, max_diff=0.01) == ([0], [2])


def test_ape_kitti_sim3_matches_evo(tmp_path: Path) -> None:
    """``evo_ape kitti ref.txt est.txt -as``: evo pairs the poses by index; camsmooth gives
    both files the same index / fps times, so nearest association pairs them alike."""
    pytest.importorskip("evo")
    from evo.tools import file_interface

    rng = np.random.default_rng(5)
    t, m = _kitti_sequence(120)
    ref = Trajectory.from_matrices(t, m)
    g = rt.quat_from_rotvec([0.3, -0.5, 1.2])
    noise = rt.quat_from_rotvec(rng.normal(scale=np.radians(0.5), size=(len(t), 3)))
    est = Trajectory(t, qt.multiply(g, qt.multiply(ref.quaternions, noise)),
                     2.5 * qt.rotate(g, ref.positions + rng.normal(scale=0.01, size=(len(t), 3)))
                     + [10.0, -4.0, 2.0])
    write_kitti(ref, tmp_path / "ref.txt")
    write_kitti(est, tmp_path / "est.txt")
    report = ev.evaluate(read_kitti(tmp_path / "est.txt"), read_kitti(tmp_path / "ref.txt"),
                         association="nearest", max_diff=0.01, alignment="sim3")
    assert len(report.matched) == 120
    np.testing.assert_array_equal(report.matched.est_index, report.matched.ref_index)
    assert report.alignment.scale == pytest.approx(1 / 2.5, rel=1e-2)
    ref_e = file_interface.read_kitti_poses_file(str(tmp_path / "ref.txt"))
    est_e = file_interface.read_kitti_poses_file(str(tmp_path / "est.txt"))
    theirs = _evo_ape(ref_e, est_e, "sim3")
    ours = _ours(report)
    for part in ("translation", "rotation"):
        for key in KEYS:
            assert ours[part][key] == pytest.approx(theirs[part][key], rel=0, abs=1e-9), (part, key)
    _, _, s = copy.deepcopy(est_e).align(ref_e, correct_scale=True)
    assert report.alignment.scale == pytest.approx(s, rel=1e-12)


def test_cli_eval_kitti_sim3_gives_evos_ape(tmp_path: Path, capsys) -> None:
    """``camsmooth eval est.txt -r ref.txt --align sim3`` = ``evo_ape kitti ref.txt est.txt -as``."""
    pytest.importorskip("evo")
    from evo.tools import file_interface

    from camsmooth.cli.main import main

    rng = np.random.default_rng(9)
    t, m = _kitti_sequence(90)
    ref = Trajectory.from_matrices(t, m)
    g = rt.quat_from_rotvec([-0.2, 0.4, 2.0])
    est = Trajectory(t, qt.multiply(g, ref.quaternions),
                     0.3 * qt.rotate(g, ref.positions + rng.normal(scale=0.02, size=(len(t), 3))) + [1, 2, 3])
    write_kitti(ref, tmp_path / "ref.txt")
    write_kitti(est, tmp_path / "est.txt")
    assert main(["eval", str(tmp_path / "est.txt"), "-r", str(tmp_path / "ref.txt"), "--align", "sim3",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    theirs = _evo_ape(file_interface.read_kitti_poses_file(str(tmp_path / "ref.txt")),
                      file_interface.read_kitti_poses_file(str(tmp_path / "est.txt")), "sim3")
    assert d["association"]["matched"] == 90
    for part in ("translation", "rotation"):
        for key in ("rmse", "mean", "median", "max"):
            assert d["ape"][part][key] == pytest.approx(theirs[part][key], rel=0, abs=1e-9), (part, key)
