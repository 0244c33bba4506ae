"""PosePath and fit: sampling, fast evaluation, constant speed, errors."""

import numpy as np
import pytest
from strategies import random_walk

import camsmooth as cs
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt


def helix(n=25, seed=3):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.5, 1.5, n))
    ang = np.linspace(0, 3 * np.pi, n)
    pos = np.c_[3 * np.cos(ang), 3 * np.sin(ang), 0.3 * ang]
    rv = np.c_[0.3 * np.sin(ang), 0.2 * np.cos(2 * ang), ang]
    return cs.Trajectory(t, rt.quat_from_rotvec(rv), pos)


def test_fast_table_matches_exact_curve_within_1e_10_rad():
    path = cs.fit(random_walk())
    t = np.linspace(path.t_start, path.t_end, 200_001)
    fast = path.evaluate_fast(t)
    assert float(qt.angle(fast[:, :4], path.orientation(t)).max()) < 1e-10
    np.testing.assert_allclose(fast[:, 4:], path.position(t), atol=1e-10)
    # Unsorted times take the gather route: same values.
    perm = np.random.default_rng(1).permutation(len(t))[:5000]
    np.testing.assert_allclose(path.evaluate_fast(t[perm]), fast[perm], atol=1e-15)
    assert path.fast_table_error is not None and path.fast_table_error < 1e-10


def test_sample_modes():
    traj = random_walk(30)
    path = cs.fit(traj)
    keys = path.sample()
    np.testing.assert_array_equal(keys.times, traj.times)
    assert float(qt.angle(keys.quaternions, traj.quaternions).max()) < 1e-10
    s = path.sample(n=7)
    np.testing.assert_allclose(s.times, np.linspace(traj.times[0], traj.times[-1], 7))
    s = path.sample(fps=20)
    assert s.times[0] == traj.times[0] and abs(s.times[-1] - traj.times[-1]) < 1e-9
    assert len(s) == int(round(traj.duration * 20)) + 1
    s = path.sample(n=11, duration=5.0)
    np.testing.assert_allclose(s.times, np.linspace(0, 5, 11))
    assert float(qt.angle(s.quaternions[[0, -1]], traj.quaternions[[0, -1]]).max()) < 1e-10
    exact = path.sample(n=50, exact=True)
    fast = path.sample(n=50)
    assert float(qt.angle(exact.quaternions, fast.quaternions).max()) < 1e-10


def test_sample_errors():
    path = cs.fit(random_walk(10))
    with pytest.raises(cs.CamsmoothError, match="outside the path"):
        path.sample(np.array([path.t_end + 1.0]))
    held = path.sample(np.array([path.t_end + 1.0]), clamp=True)
    assert float(qt.angle(held.quaternions, path.orientation([path.t_end]))[0]) < 1e-10
    with pytest.raises(cs.CamsmoothError, match="at most one"):
        path.sample(n=3, fps=2)
    with pytest.raises(cs.CamsmoothError):
        path.sample(n=0)


def arc_between(path, t, mode):
    """Arc length between consecutive times by fine quadrature (exact speeds)."""
    x, w = np.polynomial.legendre.leggauss(8)
    a, b = t[:-1], t[1:]
    tq = 0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * x
    sp = path.speed(tq.reshape(-1), mode, exact=True).reshape(tq.shape)
    return 0.5 * (b - a) * (sp @ w)


@pytest.mark.parametrize("mode", ["rotation", "position", "both"])
@pytest.mark.parametrize("end", ["natural", "clamped"])
def test_constant_speed_varies_by_less_than_0_1_percent(mode, end):
    path = cs.fit(helix(), end=end)
    table = path.arc_length(mode)
    s = np.linspace(0, table.length, 801)
    t = table.time_at(s)
    arcs = arc_between(path, t, mode)
    assert np.abs(arcs / (s[1] - s[0]) - 1).max() < 1e-3
    # The public sampler places frame k at arc length k/(n-1) of the whole.
    out = path.sample(n=801, constant_speed=mode, exact=True)
    np.testing.assert_allclose(out.positions, path.position(t), atol=1e-12)
    assert float(qt.angle(out.quaternions, path.orientation(t)).max()) < 1e-12


def test_plain_sampling_is_not_constant_speed():
    path = cs.fit(helix())
    t = np.linspace(path.t_start, path.t_end, 401)
    arcs = arc_between(path, t, "position")
    assert np.abs(arcs / arcs.mean() - 1).max() > 0.05  # so the test above can fail


def test_ease_starts_and_ends_at_rest():
    path = cs.fit(helix())
    out = path.sample(n=1001, constant_speed="position", ease=0.2)
    step = np.linalg.norm(np.diff(out.positions, axis=0), axis=1)
    assert step[0] < 0.01 * step[500] and step[-1] < 0.01 * step[500]
    np.testing.assert_allclose(out.positions[[0, -1]], path.position([path.t_start, path.t_end]), atol=1e-9)


def test_fit_keys_every_k_and_closed_loop():
    traj = helix(25)
    path = cs.fit(traj, keys="every:4")
    np.testing.assert_array_equal(path.knots, traj.times[[0, 4, 8, 12, 16, 20, 24]])
    loop = cs.fit(traj, end="closed")
    assert loop.report.closed_loop and not path.report.closed_loop
    w = loop.angular_velocity([loop.t_start, loop.t_end])
    np.testing.assert_allclose(w[0], w[1], atol=1e-10)
    np.testing.assert_allclose(loop.velocity([loop.t_start])[0], loop.velocity([loop.t_end])[0], atol=1e-10)


def test_closed_fit_of_two_keys_appends_the_first_pose_and_says_so():
    traj = helix(5).select([0, 2])
    loop = cs.fit(traj, end="closed")
    assert len(loop.knots) == 3 and loop.report.closed_loop
    np.testing.assert_allclose(loop.position([loop.t_end])[0], traj.positions[0], atol=1e-12)
    assert float(qt.angle(loop.orientation([loop.t_end])[0], traj.quaternions[0])) < 1e-12


def test_a_path_is_made_on_its_clock_and_stays_as_made():
    traj = helix(8)
    unix = traj.replace(times=traj.times + 1.7e9)
    path = cs.fit(unix)
    assert path.clock_offset == unix.times[0] and path.time_origin == unix.time_origin
    np.testing.assert_array_equal(path.knots, unix.times)
    for name in ("orientation_curve", "position_curve", "camera", "report", "time_origin", "clock_offset"):
        with pytest.raises(AttributeError):
            setattr(path, name, None)
    moved = path.with_clock(cs.TimeOrigin(), 0.0)
    np.testing.assert_array_equal(moved.knots, path.knots - path.clock_offset)
    assert moved.report is path.report and moved.clock_offset == 0.0


def test_retiming_maps_the_output_clock_onto_the_path_and_back():
    path = cs.fit(helix())
    local = np.asarray(path.orientation_curve.times)
    assert path.retiming().identity and not path.retiming(ease=0.1).identity
    for opts in ({"duration": 5.0}, {"ease": 0.3}, {"constant_speed": "both", "ease": 0.2, "duration": 7.0},
                 {"constant_speed": "position"}):
        timing = path.retiming(**opts)
        out = timing.output_time(local)
        assert out[0] == 0.0 and out[-1] == pytest.approx(timing.span)
        np.testing.assert_allclose(timing.path_time(out), local, atol=1e-6)
        # the same output times as sample's: its frames at the keys' output times are the keys
        clock = out if "duration" in opts else path.t_start + out
        at = path.sample(clock, **opts, exact=True)
        np.testing.assert_allclose(at.positions, path.keys.positions, atol=1e-6)
    with pytest.raises(cs.CamsmoothError, match="duration must be"):
        path.retiming(duration=-1.0)


def test_fit_bad_input():
    traj = helix(5)
    with pytest.raises(cs.CamsmoothError, match="at least 2 poses"):
        cs.fit(traj.select([0]))
    with pytest.raises(cs.CamsmoothError, match="end condition"):
        cs.fit(traj, end="loop")
    with pytest.raises(cs.CamsmoothError, match="every:K"):
        cs.fit(traj, keys="every:x")
    two = cs.fit(traj.select([0, 1]))  # two keys: a slerp and a straight line
    mid = two.sample(n=3)
    assert (
        float(qt.angle(mid.quaternions[1], qt.slerp(two.keys.quaternions[0], two.keys.quaternions[1], 0.5)))
        < 1e-10
    )


def test_trajectory_validation():
    with pytest.raises(cs.CamsmoothError, match="frame 1"):
        cs.Trajectory([0.0, 0.0], np.tile(qt.IDENTITY, (2, 1)), np.zeros((2, 3)))
    with pytest.raises(cs.CamsmoothError, match="NaN"):
        cs.Trajectory([0.0, 1.0], [[1, 0, 0, 0], [np.nan, 0, 0, 1]], np.zeros((2, 3)))
    with pytest.raises(cs.CamsmoothError, match="zero quaternion"):
        cs.Trajectory([0.0, 1.0], [[1, 0, 0, 0], [0, 0, 0, 0]], np.zeros((2, 3)))


def test_cam_from_world_roundtrip():
    traj = helix(6)
    q_cw, t_cw = traj.cam_from_world()
    back = cs.Trajectory.from_cam_from_world(traj.times, q_cw, t_cw)
    np.testing.assert_allclose(back.positions, traj.positions, atol=1e-12)
    # c = -R_cw^T t
    R_cw = rt.matrix_from_quat(q_cw)
    np.testing.assert_allclose(-np.einsum("nji,nj->ni", R_cw, t_cw), traj.positions, atol=1e-12)


def test_fit_report_of_an_interpolating_fit_is_frozen_and_kept_by_sampling():
    import dataclasses
    import json

    traj = random_walk(60)
    flips = int((np.einsum("ij,ij->i", traj.quaternions[1:], traj.quaternions[:-1]) < 0).sum())
    path = cs.fit(traj, keys="every:3")
    rep = path.report
    assert rep.keys == len(path.knots) == 21 and rep.input_poses == 60 and rep.smoothing is None
    assert rep.keyframes is None and not rep.closed_loop
    assert rep.lift.flipped.size > 0 and flips > 0  # the walk has sign flips for the lift to undo
    assert rep.summary().startswith(f"lift: {len(rep.lift.flipped)} quaternion signs corrected")
    with pytest.raises(dataclasses.FrozenInstanceError):
        rep.keys = 3
    with pytest.raises(AttributeError):
        path.report = None
    before = json.dumps(rep.to_dict())
    assert path.fast_table_error is None
    path.sample(n=30_000)  # builds the fast table: the path's own state, not the report
    assert path.fast_table_error is not None and json.dumps(path.report.to_dict()) == before
    other = path.with_report(None)
    assert other.report is None and path.report is rep
    np.testing.assert_array_equal(other.sample(n=50).positions, path.sample(n=50).positions)
