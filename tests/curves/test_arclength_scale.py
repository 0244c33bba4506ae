"""Constant-speed re-timing on hard and large paths: accuracy, exact ends, monotone inverse,
and a table whose size and memory grow linearly with the keys."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from arc_reference import frame_arcs
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import car_drive, slam_errors

import camsmooth as cs
from camsmooth.curves.arclength import ArcLengthTable
from camsmooth.curves.sbezier import de_casteljau_jet
from camsmooth.curves.segment_data import SegmentOrientations, SegmentVelocities
from camsmooth.curves.speed import CHUNK, PathSpeed
from camsmooth.geometry import rotations as rt
from camsmooth.geometry.quaternion import angle
from camsmooth.vocabulary import SPEED_MODES


def dips_and_stops(hz: float = 50.0, seconds: float = 12.0, seed: int = 0) -> cs.Trajectory:
    """A camera that drives and swings its yaw back and forth (the angular speed passes
    through zero between keys), stops dead for a second (identical poses from 3 to 4 s),
    crawls at about 1 percent of its speed, then drives and turns with a little noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(hz * seconds)) / hz
    v = np.interp(t, [0, 2, 3, 4, 4.2, 6, 6.5, 12], [2, 2, 0, 0, 0.02, 0.02, 3, 3])
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) / hz)])
    yaw = np.where(t < 3, 0.5 * np.sin(1.2 * t), 0.5 * np.sin(3.6))
    yaw = yaw + 0.005 * np.clip(t - 4, 0, 2.5) + 0.3 * np.maximum(t - 6.5, 0)
    pos = np.c_[x, 0.3 * np.sin(0.5 * np.minimum(t, 3)) + 0.01 * np.maximum(t - 4, 0), np.full_like(t, 1.5)]
    rv = np.c_[np.zeros_like(t), np.zeros_like(t), yaw]
    late = t > 6.5
    pos[late] += 0.001 * rng.normal(size=(int(late.sum()), 3))
    rv[late] += np.radians(0.05) * rng.normal(size=(int(late.sum()), 3))
    return cs.Trajectory(t, rt.quat_from_rotvec(rv), pos)


def helix(n: int = 25, seed: int = 3) -> cs.Trajectory:
    """Few keys, long segments (0.5 to 1.5 s), large turns between them."""
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.5, 1.5, n))
    ang = np.linspace(0, 3 * np.pi, n)
    pos = np.c_[3 * np.cos(ang), 3 * np.sin(ang), 0.3 * ang]
    rv = np.c_[0.3 * np.sin(ang), 0.2 * np.cos(2 * ang), ang]
    return cs.Trajectory(t, rt.quat_from_rotvec(rv), pos)


def noisy_drive(keys: int, hz: float = 300.0, seed: int = 0) -> cs.Trajectory:
    """The benchmark's path: a car drive with SLAM-like errors, at ``hz``."""
    t = np.arange(keys) / hz
    q, p = car_drive(t, seed)
    q, p = slam_errors(t, q, p, seed)
    return cs.Trajectory(t, q, p)


def path_speed(path: cs.PosePath, mode: str, wired: bool = False) -> PathSpeed:
    """The arc-length table's speed of ``path``, on its local clock: from the exact curves
    alone, or ``wired`` as ``PosePath.arc_length`` builds it (with what the curves give per
    segment without evaluating them)."""
    oc, pc = path.orientation_curve, path.position_curve
    extra = {"segments": SegmentOrientations(oc), "velocities": SegmentVelocities(pc)}
    return PathSpeed(mode, np.asarray(oc.times), lambda u: oc.evaluate(u, True),
                     lambda u: pc.velocity(u, True), path.length_scale(), **(extra if wired else {}))


def worst_frame_error(path: cs.PosePath, mode: str, frames: int) -> float:
    """Largest ``|arc per frame / (length / (frames - 1)) - 1|`` of the re-timed samples,
    with arcs from the polynomial table's speeds (not the arc-length table's)."""
    table = path.arc_length(mode)
    s = np.linspace(0.0, table.length, frames)
    t = table.time_at(s)
    knots = np.asarray(path.orientation_curve.times)
    arcs = frame_arcs(lambda u: path.speed(u + path.clock_offset, mode), knots, t)
    return float(np.abs(arcs / (s[1] - s[0]) - 1).max())


@pytest.mark.parametrize("mode", SPEED_MODES)
def test_speed_is_constant_within_0_1_percent_through_dips_and_stops(mode):
    path = cs.fit(dips_and_stops())
    t = np.linspace(path.t_start, path.t_end, 20001)
    sp = path.speed(t, mode)
    assert sp.min() < 1e-3 * np.median(sp)  # the path does dip (or stop) in this mode
    assert worst_frame_error(path, mode, 3 * len(path.knots)) < 1e-3
    # The same measure on plain sampling: far from constant, so the check above can fail.
    knots = np.asarray(path.orientation_curve.times)
    plain = frame_arcs(lambda u: path.speed(u, mode), knots, np.linspace(knots[0], knots[-1], 1800))
    assert np.abs(plain / plain.mean() - 1).max() > 0.5


@pytest.mark.parametrize("mode", SPEED_MODES)
def test_speed_is_constant_within_0_1_percent_on_a_noisy_300_hz_path(mode):
    path = cs.fit(noisy_drive(600))
    assert worst_frame_error(path, mode, 1800) < 1e-3


@pytest.mark.parametrize("mode", SPEED_MODES)
def test_speed_is_constant_within_0_01_percent_on_real_vislam_keyframes(mode, shared_data):
    # Real monocular VI-SLAM keyframes (EuRoC V1_02): irregular, 8 deg apart, with gaps;
    # a sixth of their segments fail the orientation interpolant's check and are halved.
    keyframes = shared_data / "trajectories" / "euroc-v1_02-vislam" / "stamped_ba_estimate0.txt"
    path = cs.fit(cs.read(keyframes))
    assert worst_frame_error(path, mode, 3 * len(path.knots)) < 1e-4  # measured: 2.3e-5 at most


@settings(max_examples=12, deadline=None)
@given(st.sampled_from(SPEED_MODES), st.integers(0, 2**16))
def test_constant_speed_is_the_same_on_unix_times_and_utm_positions(mode, seed):
    # The same noisy drive from 0 s at the origin, and at 1.3e9 s (Unix time) and 5e6 m
    # (UTM-like): times a multiple of 2^-8 s, exact at 1.3e9 too, so both have the same knots.
    t = np.arange(240) / 256.0
    q, p = slam_errors(t, *car_drive(t, seed), seed)
    near = cs.fit(cs.Trajectory(t, q, p)).sample(n=500, constant_speed=mode)
    far = cs.fit(cs.Trajectory(1.3e9 + t, q, p + 5e6)).sample(n=500, constant_speed=mode)
    np.testing.assert_allclose(far.times - 1.3e9, near.times, rtol=0, atol=2.4e-7)  # an ulp at 1.3e9
    # (measured: 6e-9 m, 5e-9 rad, the rounding of positions at 5e6 m carried through the speed)
    np.testing.assert_allclose(far.positions - 5e6, near.positions, rtol=0, atol=1e-7)
    assert np.max(angle(far.quaternions, near.quaternions)) < 1e-7  # rad


@pytest.mark.parametrize("wired", [True, False])
@pytest.mark.parametrize("mode", SPEED_MODES)
def test_path_speed_agrees_with_the_exact_jets(mode, wired):
    rng = np.random.default_rng(5)
    for traj, end in ((noisy_drive(300), "natural"), (dips_and_stops(seconds=6.0), "clamped"),
                      (helix(), "natural")):
        path = cs.fit(traj, end=end)
        t = np.sort(rng.uniform(path.t_start, path.t_end, 4000))
        exact = path.speed(t, mode, exact=True)
        np.testing.assert_allclose(path_speed(path, mode, wired)(t - path.clock_offset), exact, rtol=3e-6,
                                   atol=1e-9 * exact.max())
    with pytest.raises(cs.CamsmoothError, match="unknown speed mode"):
        path_speed(path, "yaw")


@pytest.mark.parametrize("curve", ["bezier", "c2"])
@pytest.mark.parametrize("end", ["natural", "clamped"])
def test_what_the_curves_give_per_segment_is_the_exact_curve(curve, end):
    # Against De Casteljau by slerp and the exact jets: the geodesic midpoints at a quarter,
    # half and three quarters of each segment, and dq/dt where each segment leaves its
    # first key and reaches its second (the segment's Taylor jet at u = 0 and 1).
    path = cs.fit(helix(), end=end, curve=curve)
    oc, pc = path.orientation_curve, path.position_curve
    t = np.asarray(oc.times)
    nodes, sound = SegmentOrientations(oc).at(slice(None))  # (7, 4, segments)
    assert sound.all()
    some = np.array([0, 3, 4, len(t) - 2])  # asked for by index: the same values
    np.testing.assert_array_equal(SegmentOrientations(oc).at(some)[0], nodes[:, :, some])
    for row, f in enumerate((0.0, 0.25, 0.5, 0.75, 1.0)):
        np.testing.assert_allclose(nodes[row].T, oc.evaluate(t[:-1] + f * np.diff(t)), rtol=0, atol=1e-14)
    np.testing.assert_array_equal(nodes[0].T, oc.keys[:-1])
    np.testing.assert_array_equal(nodes[4].T, oc.keys[1:])
    h = np.diff(t)[:, None]
    for row, u in ((5, 0.0), (6, 1.0)):
        jet = de_casteljau_jet(oc.keys[:-1], oc.a, oc.b, oc.keys[1:], np.full(len(h), u), 1)
        np.testing.assert_allclose(nodes[row].T, jet[1] / h, rtol=0, atol=1e-12 * np.abs(jet[1] / h).max())
    u = np.linspace(0.0, 1.0, 7)
    v = SegmentVelocities(pc).at(slice(None)).transpose(2, 0, 1)  # (segments, term, coordinate)
    exact = pc.velocity((t[:-1, None] + np.diff(t)[:, None] * u[None, :]).reshape(-1), True)
    ours = v[:, None, 0] + u[None, :, None] * (v[:, None, 1] + u[None, :, None] * v[:, None, 2])
    np.testing.assert_allclose(ours.reshape(-1, 3), exact, rtol=1e-12, atol=1e-12 * np.abs(exact).max())


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_hermite_data_on_parts_of_segments_is_the_exact_curve(seed):
    # Parts of segments (where a segment is halved): orientations by De Casteljau at five
    # points of each part, and dq/dt at its ends by a central difference, against the
    # curve and its exact jets (the segment's own formula even at its ends).
    path = cs.fit(helix(), end="clamped")
    oc = path.orientation_curve
    t = np.asarray(oc.times)
    rng = np.random.default_rng(seed)
    which = np.sort(rng.integers(0, len(t) - 1, 12))
    u0 = rng.uniform(0.0, 0.9, 12) * rng.integers(0, 2, 12)  # some parts start on their knot
    u1 = np.minimum(u0 + rng.uniform(0.01, 1.0, 12), 1.0)
    nodes = SegmentOrientations(oc).on_parts(which, u0, u1)
    h = np.diff(t)[which]
    controls = (oc.keys[which], oc.a[which], oc.b[which], oc.keys[which + 1])
    for row, f in enumerate((0.0, 0.25, 0.5, 0.75, 1.0)):
        jet = de_casteljau_jet(*controls, u0 + f * (u1 - u0), 0)
        np.testing.assert_allclose(nodes[row].T, jet[0], rtol=0, atol=1e-14)
    for row, u in ((5, u0), (6, u1)):
        rate = de_casteljau_jet(*controls, u, 1)[1] / h[:, None]
        np.testing.assert_allclose(nodes[row].T, rate, rtol=0, atol=1e-9 * np.abs(rate).max())  # (2e-10)


def test_segments_whose_midpoints_lose_digits_take_exact_orientations():
    # A control point nearly opposite its key: the geodesic midpoint loses digits there.
    class Curve:  # what SegmentOrientations reads of a curve
        times = np.array([0.0, 1.0, 2.0])
        keys = rt.quat_from_rotvec(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.3], [0.0, 0.1, 0.5]]))
        a = np.array([-keys[0] + 1e-5, keys[1]])
        b = np.array([keys[1], keys[2]])

    assert SegmentOrientations(Curve).at(slice(None))[1].tolist() == [False, True]
    # A path whose segments are reported so: the speed still agrees with the exact jets.
    path = cs.fit(noisy_drive(300))
    oc, pc = path.orientation_curve, path.position_curve
    segments = SegmentOrientations(oc)
    honest = segments.at

    def some_unsound(which):  # and their data wrong: they must not be used
        nodes, sound = honest(which)
        bad = np.arange(len(segments))[which] % 7 == 3
        nodes[5:, :, bad] *= 1.0 + 1e-5  # a rate 1e-5 off: the interpolant's check cannot see it
        return nodes, sound & ~bad

    segments.at = some_unsound
    speed = PathSpeed("both", np.asarray(oc.times), lambda u: oc.evaluate(u, True),
                      lambda u: pc.velocity(u, True), path.length_scale(), segments=segments,
                      velocities=SegmentVelocities(pc))
    t = np.sort(np.random.default_rng(4).uniform(path.t_start, path.t_end, 3000))
    exact = path.speed(t, "both", exact=True)
    np.testing.assert_allclose(speed(t - path.clock_offset), exact, rtol=3e-6, atol=1e-9 * exact.max())


@pytest.mark.parametrize("per_segment", [1, 2])
@pytest.mark.parametrize("mode", SPEED_MODES)
def test_table_on_the_speed_series_matches_the_table_on_its_values(mode, per_segment):
    # A PathSpeed's table takes its cells' speeds from the squared speed's series rebased
    # onto each cell; the same speed as a plain function is evaluated time by time.
    path = cs.fit(dips_and_stops(seconds=6.0))
    speed = path_speed(path, mode, wired=True)
    knots = np.asarray(path.orientation_curve.times)
    series = ArcLengthTable(knots, speed, per_segment=per_segment)
    values = ArcLengthTable(knots, lambda t: speed(t), per_segment=per_segment)
    assert series.cells == pytest.approx(values.cells, rel=0.02)
    assert series.length == pytest.approx(values.length, rel=1e-9)
    s = np.linspace(0.0, series.length, 5001)
    np.testing.assert_allclose(series.time_at(s), values.time_at(s), rtol=0, atol=1e-6)


def test_path_speed_splits_pieces_where_the_squared_speed_is_not_a_polynomial():
    # |v|^2 = exp(8 t) on segments a second long: 17 nodes per segment are not enough.
    knots = np.arange(4.0)
    speed = PathSpeed("position", knots, None, lambda t: np.c_[np.exp(4 * t), np.zeros((len(t), 2))])
    assert len(speed) > len(knots) - 1
    t = np.linspace(0.0, 3.0, 3001)
    np.testing.assert_allclose(speed(t), np.exp(4 * t), rtol=1e-8)


@pytest.mark.parametrize("mode", SPEED_MODES)
def test_ends_are_exact_and_the_inverse_is_monotone(mode):
    path = cs.fit(dips_and_stops(), end="clamped")
    table = path.arc_length(mode)
    knots = np.asarray(path.orientation_curve.times)
    assert table.time_at(0.0) == knots[0] and table.time_at(table.length) == knots[-1]
    s = np.linspace(0.0, table.length, 200_001)
    t = table.time_at(s)
    assert np.all(np.diff(t) >= 0)
    perm = np.random.default_rng(2).permutation(len(s))
    np.testing.assert_array_equal(table.time_at(s[perm]), t[perm])
    # a frame's answer is the same whatever else is asked with it, and whenever
    fresh = ArcLengthTable(knots, path_speed(path, mode, wired=True))
    some = np.sort(np.random.default_rng(3).choice(len(s), fresh.cells - 1, replace=False))  # (few frames)
    first = fresh.time_at(s[some])
    np.testing.assert_array_equal(fresh.time_at(s)[some], first)
    np.testing.assert_array_equal(first, table.time_at(s[some]))
    for ease in (0.0, 0.2):
        out = path.sample(n=500, constant_speed=mode, ease=ease)
        assert out.times[0] == path.t_start and out.times[-1] == path.t_end
        ends = path.sample(np.array([path.t_start, path.t_end]))
        np.testing.assert_allclose(out.positions[[0, -1]], ends.positions, rtol=0, atol=1e-12)
        np.testing.assert_allclose(out.quaternions[[0, -1]], ends.quaternions, rtol=0, atol=1e-12)


def test_constant_position_speed_skips_a_full_stop():
    path = cs.fit(dips_and_stops())
    table = path.arc_length("position")
    t = table.time_at(np.linspace(0.0, table.length, 5000)) + path.clock_offset
    # Keys 3.0 .. 4.0 s are one position: the segments between 3.02 and 3.98 s are at rest.
    assert not np.any((t > 3.02 + 1e-9) & (t < 3.98 - 1e-9))
    assert np.any(t < 3.02) and np.any(t > 3.98)


def _sqrt_speed(c: float, a: float):
    """``sigma = sqrt((t - c)^2 + a^2)`` and its exact arc length ``S(t)`` from 0."""

    def prim(t):
        x = t - c
        r = np.sqrt(x * x + a * a)
        return 0.5 * x * r + (0.5 * a * a * np.arcsinh(x / a) if a > 0 else 0.0)

    return (lambda t: np.sqrt((t - c) ** 2 + a * a)), (lambda t: prim(t) - prim(0.0))


@pytest.mark.parametrize("a", [1e-2, 1e-5, 0.0])
def test_a_sharp_dip_inside_a_cell_against_the_exact_arc_length(a):
    speed, S = _sqrt_speed(0.3137, a)
    knots = np.linspace(0.0, 1.0, 4)
    table = ArcLengthTable(knots, speed)
    assert abs(table.length / S(1.0) - 1) < 1e-6
    s = np.linspace(0.0, table.length, 4001)
    t = table.time_at(s)
    assert np.abs(np.diff(S(t)) / (s[1] - s[0]) - 1).max() < 1e-3
    assert np.all(np.diff(t) > 0) and t[0] == 0.0 and t[-1] == 1.0


def test_a_rest_inside_a_cell_maps_to_its_end():
    # sigma = max(0, |t - 0.5| - 0.1): at rest on [0.4, 0.6], kinks inside the cells.
    knots = np.linspace(0.0, 1.0, 4)
    table = ArcLengthTable(knots, lambda t: np.maximum(0.0, np.abs(t - 0.5) - 0.1))

    def S(t):
        return np.where(t <= 0.4, 0.4 * t - 0.5 * t * t, 0.08 + 0.5 * np.maximum(t - 0.6, 0.0) ** 2)

    assert abs(table.length - S(1.0)) < 1e-9
    assert table.time_at(0.08) == pytest.approx(0.6, abs=1e-6)
    s = np.linspace(0.0, table.length, 2001)
    t = table.time_at(s)
    assert np.abs(np.diff(S(t)) / (s[1] - s[0]) - 1).max() < 1e-3
    assert not np.any((t > 0.4 + 1e-6) & (t < 0.6 - 1e-6))


def test_table_size_and_memory_grow_linearly_with_the_keys():
    stats = []
    for keys in (3000, 12000):
        path = cs.fit(noisy_drive(keys))
        speed = path_speed(path, "both")
        calls = []

        def counted(t, calls=calls, speed=speed):
            calls.append(len(t))
            return speed(t)

        tracemalloc.start()
        table = ArcLengthTable(np.asarray(path.orientation_curve.times), counted)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert table.cells <= 8 * keys and sum(calls) <= 200 * keys
        assert max(calls) <= CHUNK  # the speed is asked for in bounded chunks
        stats.append((keys, table.cells, peak))
    (k0, c0, m0), (k1, c1, m1) = stats
    assert 0.7 < (c1 / k1) / (c0 / k0) < 1.3  # cells per key does not grow
    assert (m1 - m0) / (k1 - k0) < 4096  # under 4 kB more per key (it was some 200 kB)
    assert m1 < 64e6


def test_a_speed_of_pure_noise_stops_at_the_cell_cap():
    rng = np.random.default_rng(0)
    knots = np.linspace(0.0, 10.0, 201)
    with pytest.warns(UserWarning, match="coarser than"):
        table = ArcLengthTable(knots, lambda t: rng.uniform(0.5, 1.5, len(t)))
    assert table.cells <= 16 * 200 + 4096 and table.unresolved > 0
    t = table.time_at(np.linspace(0.0, table.length, 10001))
    assert np.all(np.diff(t) >= 0) and t[0] == 0.0 and t[-1] == 10.0
