"""Every text writer prints each float64 as the shortest decimal that reads back to the same
bits, and every stamp with all its digits (nanosecond origins exactly).

Checked two ways: the numbers parsed out of the written text equal the trajectory's own
float64s bit for bit (what the writer printed), and the file read back through camsmooth's
reader gives the same positions and stamps (what a user gets). Values: any float64 up to
1e12 for positions (a Trajectory refuses larger coordinates as corrupt; subnormals, the
largest allowed, negative zero), unit quaternions with tiny components.
"""

from __future__ import annotations

import json
import tempfile
from fractions import Fraction
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from camsmooth.io.euroc import format_euroc, read_euroc
from camsmooth.io.jsonfmt import from_json_dict, to_json_dict
from camsmooth.io.kitti import format_kitti, read_kitti
from camsmooth.io.tum import format_tum, read_tum
from camsmooth.timebase import TimeOrigin
from camsmooth.trajectory import Trajectory

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

LARGEST = 1e12  # the largest coordinate a Trajectory takes (beyond it, a corrupt value)
any_float = st.floats(-LARGEST, LARGEST)  # every magnitude in between, subnormals and -0.0 included
special = st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, LARGEST, -LARGEST,
                           float(np.nextafter(LARGEST, 0)), 1.3563, 0.1, 1 / 3])
position_values = st.one_of(any_float, special)


def bits(a: np.ndarray) -> np.ndarray:
    """The float64s' bit patterns (so that -0.0 and 0.0 differ, and NaN never hides)."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


@st.composite
def trajectories(draw: st.DrawFn, origin: str = "seconds") -> Trajectory:
    """A trajectory with extreme positions, unit quaternions and a float or nanosecond origin."""
    n = draw(st.integers(1, 6))
    p = draw(arrays(np.float64, (n, 3), elements=position_values))
    q = draw(arrays(np.float64, (n, 4), elements=st.floats(-1, 1)))  # includes subnormals, -0.0
    q[np.linalg.norm(q, axis=1) < 1e-3] = [0.5, -0.5, 0.5, -0.5]
    if origin == "seconds":
        o = draw(st.one_of(st.just(0.0), st.floats(1.0, 2e9), st.sampled_from([1305031102.1753, 1.3563])))
        steps = draw(arrays(np.float64, n, elements=st.floats(1e-6, 0.5)))
        times = np.cumsum(steps) - steps[0]
        return Trajectory(times, q, p, time_origin=TimeOrigin(seconds=o))
    ns0 = draw(st.integers(1, 2**62))  # a zero origin is left out of JSON (times are absolute)
    offsets = np.cumsum(draw(arrays(np.int64, n, elements=st.integers(1, 10**12)))) - 1
    offsets -= offsets[0]
    return Trajectory(offsets / 1e9, q, p, time_origin=TimeOrigin(nanoseconds=ns0))


def _rows(text: str, sep: str | None = None) -> list[list[str]]:
    return [line.split(sep) for line in text.splitlines() if line and not line.startswith("#")]


def _tmp_file(text: str, name: str):
    folder = tempfile.TemporaryDirectory()
    path = Path(folder.name) / name
    path.write_text(text, encoding="utf-8")
    return folder, path


@SETTINGS
@given(trajectories())
def test_tum_prints_each_float_shortest_and_reads_back_bit_exact(traj):
    text = format_tum(traj)
    rows = _rows(text)
    poses = np.array([[float(v) for v in r[1:]] for r in rows])
    expected = np.column_stack([traj.positions, traj.quaternions[:, 1:4], traj.quaternions[:, :1]])
    np.testing.assert_array_equal(bits(poses), bits(expected))
    for row in rows:  # the shortest text: no digit more than repr needs
        assert all(v == repr(float(v)) for v in row[1:]), row
    stamps = np.array([float(r[0]) for r in rows])
    np.testing.assert_array_equal(bits(stamps), bits(traj.time_origin.seconds + traj.times))
    folder, path = _tmp_file(text, "t.tum")
    with folder:
        back = read_tum(path)
    np.testing.assert_array_equal(bits(back.positions), bits(traj.positions))
    np.testing.assert_array_equal(bits(back.time_origin.absolute_seconds(back.times)), bits(stamps))


@SETTINGS
@given(trajectories(origin="nanoseconds"))
def test_nanosecond_stamps_keep_every_digit_in_tum_euroc_kitti_and_json(traj):
    ns = [traj.time_origin.nanoseconds + int(round(t * 1e9)) for t in traj.times]
    exact = [Fraction(v, 10**9) for v in ns]
    # TUM and the KITTI times file: the exact decimal of each nanosecond stamp
    assert [Fraction(r[0]) for r in _rows(format_tum(traj))] == exact
    assert [Fraction(s) for s in traj.time_origin.format_seconds(traj.times)] == exact
    # EuRoC: the integers themselves, and back through the reader
    text = format_euroc(traj)
    assert [int(r[0]) for r in _rows(text, ",")] == ns
    folder, path = _tmp_file(text, "data.csv")
    with folder:
        back = read_euroc(path)
    assert back.time_origin.absolute_nanoseconds(back.times).tolist() == ns
    np.testing.assert_array_equal(bits(back.positions), bits(traj.positions))
    # camsmooth JSON: the origin as an integer, the times as float64 bits
    d = json.loads(json.dumps(to_json_dict(traj), indent=1))
    assert d["time_origin"] == {"nanoseconds": traj.time_origin.nanoseconds}
    again = from_json_dict(d)
    np.testing.assert_array_equal(bits(again.times), bits(traj.times))


@SETTINGS
@given(trajectories())
def test_euroc_kitti_and_json_print_each_float_shortest(traj):
    euroc = np.array([[float(v) for v in r[1:]] for r in _rows(format_euroc(traj), ",")])
    np.testing.assert_array_equal(bits(euroc), bits(np.column_stack([traj.positions, traj.quaternions])))
    kitti_text = format_kitti(traj)
    kitti = np.array([[float(v) for v in r] for r in _rows(kitti_text)])
    np.testing.assert_array_equal(bits(kitti), bits(traj.matrices()[:, :3, :].reshape(-1, 12)))
    assert all(v == repr(float(v)) for r in _rows(kitti_text) for v in r)
    folder, path = _tmp_file(kitti_text, "00.txt")
    with folder:
        back = read_kitti(path, fps=10.0)
    np.testing.assert_array_equal(bits(back.positions), bits(traj.positions))
    d = json.loads(json.dumps(to_json_dict(traj), indent=1))
    again = from_json_dict(d)
    np.testing.assert_array_equal(bits(again.positions), bits(traj.positions))
    np.testing.assert_array_equal(bits([p["q"] for p in d["poses"]]), bits(traj.quaternions))
    np.testing.assert_array_equal(bits(again.times), bits(traj.times))


def test_tum_numbers_are_the_shortest_round_trip_text():
    """``1.3563``, not ``1.3563000000000001`` (what ``%.17g`` printed)."""
    traj = Trajectory([0.0], [[1.0, 0.0, 0.0, 0.0]], [[1.3563, 0.1, -0.0]])
    body = format_tum(traj).splitlines()[-1]
    assert body == "0.0 1.3563 0.1 -0.0 0.0 0.0 0.0 1.0"
