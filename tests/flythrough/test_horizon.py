"""Level horizon: roll removed about the viewing direction, checked with scipy rotations."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import camsmooth
from camsmooth import CamsmoothError, Trajectory
from camsmooth.flythrough.horizon import (
    POLE_BLEND,
    POLE_TILT,
    estimate_up,
    level_horizon,
    level_orientations,
    level_path,
    pole_angles,
    roll_angles,
)
from camsmooth.flythrough.shaping import Flythrough
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt
from camsmooth.io.colmap import read_colmap
from camsmooth.synth.body import CAMERA_MOUNT, camera_from_body_euler

UP = np.array([0.0, 0.0, 1.0])


def cameras(yaw, pitch, roll):
    """R_wc of OpenCV cameras in a z-up world, built by hand: forward from yaw/pitch,
    right = forward x up, down = forward x right, then roll about the camera's +z."""
    yaw, pitch, roll = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (yaw, pitch, roll))
    f = np.column_stack([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw),
                         np.sin(pitch)])
    right = np.cross(f, UP)
    right /= np.linalg.norm(right, axis=1, keepdims=True)
    down = np.cross(f, right)
    R = np.stack([right, down, f], axis=2)
    return R @ Rotation.from_euler("z", roll[:, None]).as_matrix()


def quats(R):
    return Rotation.from_matrix(R).as_quat()[:, [3, 0, 1, 2]]


def mats(q):
    return Rotation.from_quat(np.asarray(q)[:, [1, 2, 3, 0]]).as_matrix()


angles = st.lists(st.tuples(st.floats(-math.pi, math.pi), st.floats(-1.4, 1.4),
                            st.floats(-3.0, 3.0)), min_size=1, max_size=20)


@settings(max_examples=60, deadline=None)
@given(angles)
def test_roll_removed_exactly(abc):
    yaw, pitch, roll = np.array(abc).T
    q = quats(cameras(yaw, pitch, roll))
    np.testing.assert_allclose(roll_angles(q, UP), roll, atol=1e-9)
    level, undefined = level_orientations(q, UP)
    assert not undefined.any()
    np.testing.assert_allclose(mats(level), cameras(yaw, pitch, 0.0), atol=1e-9)
    assert (np.sum(level * q, axis=1) >= 0).all()  # hemisphere of the input kept


@settings(max_examples=40, deadline=None)
@given(angles, st.integers(0, 10**6))
def test_invariant_to_world_rotation(abc, seed):
    yaw, pitch, roll = np.array(abc).T
    R = cameras(yaw, pitch, roll)
    G = Rotation.random(random_state=seed).as_matrix()
    a, _ = level_orientations(quats(R), UP)
    b, _ = level_orientations(quats(G @ R), G @ UP)
    np.testing.assert_allclose(mats(b), G @ mats(a), atol=1e-9)


def test_viewing_direction_kept_and_x_horizontal():
    rng = np.random.default_rng(0)
    q = Rotation.random(200, random_state=1).as_quat()[:, [3, 0, 1, 2]]
    up = rng.normal(size=3)
    up /= np.linalg.norm(up)
    level, undefined = level_orientations(q, up)
    R0, R1 = mats(q), mats(level)
    ok = ~undefined
    np.testing.assert_allclose(R1[ok, :, 2], R0[ok, :, 2], atol=1e-12)
    np.testing.assert_allclose(R1[ok, :, 0] @ up, 0.0, atol=1e-12)
    assert (R1[ok, :, 1] @ up < 0).all()


def test_vertical_view_left_alone():
    R = np.array([[[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]]])  # looking straight down
    q = quats(R)
    level, undefined = level_orientations(q, UP)
    assert undefined.tolist() == [True]
    np.testing.assert_allclose(level, q)
    with pytest.warns(UserWarning, match="frame 0 .*left as it is"):
        t = level_horizon(Trajectory([0.0], q, [[0.0, 0, 0]]), UP)
    assert t.metadata["level_horizon"]["undefined"] == 1


def test_estimated_up_and_trajectory():
    rng = np.random.default_rng(2)
    n = 100
    R = cameras(rng.uniform(-3, 3, n), rng.uniform(-0.3, 0.3, n), rng.normal(0, 0.05, n))
    true_up = Rotation.random(random_state=4).as_matrix()
    R = true_up @ R  # the world's up is now true_up @ z
    traj = Trajectory(np.arange(n), quats(R), rng.normal(size=(n, 3)))
    up = estimate_up(traj.quaternions)
    assert math.degrees(math.acos(np.clip(up @ true_up[:, 2], -1, 1))) < 2.0
    out = level_horizon(traj)
    info = out.metadata["level_horizon"]
    assert info["up_estimated"] and info["undefined"] == 0
    np.testing.assert_allclose(roll_angles(out.quaternions, info["up"]), 0.0, atol=1e-9)
    np.testing.assert_array_equal(out.positions, traj.positions)
    with pytest.raises(CamsmoothError, match="`up`"):
        estimate_up(quats(cameras(np.zeros(8), np.zeros(8), np.linspace(0, 2 * np.pi, 8,
                                                                         endpoint=False))))
    with pytest.raises(CamsmoothError, match="non-zero"):
        level_horizon(traj, up=[0, 0, 0])


@pytest.mark.parametrize("pitch", [-0.6, -0.2, 0.3])
def test_estimated_up_not_biased_by_pitch(pitch):
    """Cameras circling an object, all pitched the same way: the mean of their up axes
    tilts towards the centre; their x axes stay horizontal."""
    rng = np.random.default_rng(5)
    yaw = np.linspace(0, np.pi, 40)  # half an orbit: the mean up would lean sideways
    R = cameras(yaw, np.full(40, pitch), rng.normal(0, 0.02, 40))
    G = Rotation.random(random_state=9).as_matrix()
    up = estimate_up(quats(G @ R))
    assert math.degrees(math.acos(np.clip(up @ (G @ UP), -1, 1))) < 1.5
    mean_up = -(G @ R)[:, :, 1].mean(axis=0)
    mean_up /= np.linalg.norm(mean_up)
    assert math.degrees(math.acos(np.clip(mean_up @ (G @ UP), -1, 1))) > 3 * abs(pitch)


def ns_vertical_up(R: np.ndarray) -> np.ndarray:
    """nerfstudio's orientation_method="vertical" up vector (camera_utils), transcribed to
    numpy. nerfstudio's poses are OpenGL (y up), so its "up" column is our -y. (It needs at
    least 3 cameras: with full_matrices=False, Vh has only 2 rows for 2 cameras.)"""
    up = np.mean(-R[:, :, 1], axis=0)
    up = up / np.linalg.norm(up)
    x_axis_matrix = R[:, :, 0]
    _, S, Vh = np.linalg.svd(x_axis_matrix, full_matrices=False)
    if S[1] > 0.17 * math.sqrt(R.shape[0]):
        up_vertical = Vh[2, :]
        up = up_vertical if np.dot(up_vertical, up) > 0 else -up_vertical
    else:
        up = up - Vh[0, :] * np.dot(up, Vh[0, :])
        up = up / np.linalg.norm(up)
    return up


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10**6), st.integers(3, 60), st.floats(0.0, 3.0), st.floats(0.0, 0.3))
def test_estimated_up_equals_nerfstudio_vertical(seed, n, yaw_spread, roll_noise):
    rng = np.random.default_rng(seed)
    R = cameras(rng.uniform(-yaw_spread, yaw_spread, n), rng.uniform(-0.8, 0.8, n),
                rng.normal(0, roll_noise, n))
    R = Rotation.random(random_state=seed).as_matrix() @ R
    x = R[:, :, 0]
    lam = np.linalg.eigvalsh(x.T @ x / n)
    assume(abs(lam[1] - 0.17**2) > 1e-6)  # not on the branch threshold itself
    np.testing.assert_allclose(estimate_up(quats(R)), ns_vertical_up(R), atol=1e-9)


def test_estimated_up_one_viewing_direction():
    R = cameras(np.zeros(10), np.zeros(10), np.random.default_rng(1).normal(0, 0.05, 10))
    up = estimate_up(quats(R))
    assert math.degrees(math.acos(np.clip(up @ UP, -1, 1))) < 3


def test_real_model_levelled(shared_data):
    traj = read_colmap(shared_data / "colmap/splatam/sparse/0", time_from_name=True)
    out = level_horizon(traj)
    info = out.metadata["level_horizon"]
    assert np.abs(roll_angles(out.quaternions, info["up"])).max() < 1e-9
    before = np.degrees(np.abs(roll_angles(traj.quaternions, info["up"]))).max()
    assert info["max_roll_removed_deg"] == pytest.approx(before)
    z0 = mats(traj.quaternions)[:, :, 2]
    z1 = mats(out.quaternions)[:, :, 2]
    np.testing.assert_allclose(z0, z1, atol=1e-12)


# -- views through the vertical -------------------------------------------------------------

ZONE = POLE_TILT + POLE_BLEND  # frames farther than this from the pole are levelled exactly


def steps(q):
    """Frame-to-frame rotation angles (radians)."""
    q = np.asarray(q)
    return qt.angle(q[:-1], q[1:])


def views(q):
    return mats(q)[:, :, 2]


def pole_dist(q, up):
    """Angle of each view from the nearer of up and down (radians), computed by hand."""
    return np.arccos(np.clip(np.abs(views(q) @ np.asarray(up)), 0, 1))


def phone_loop(fps, kind, *, down=False, miss=True, seed=0, duration=6.0):
    """An ARKit-like hand-held phone path in a z-up world, ``(times, quaternions)``.

    It pans about the vertical (+-40 deg, 6 s) with a little hand wobble; from 1.5 s the view
    pitches up (``down``: down). ``kind="peek"``: to 5 deg past straight up and back, 3 s,
    up to about 100 deg/s; ``kind="over"``: over the top and on, looking backwards (upside
    down) from 4.5 s, 90 deg/s through the pole. ``miss``: the pitch axis is the phone's
    own x axis, which the hand rolls by 1-3 deg, so the view misses the pole by about that
    (and crosses it where the roll passes 0); otherwise :func:`camera_from_body_euler`,
    whose roll turns about the view and keeps it on the pole exactly.
    """
    t = np.arange(int(round(duration * fps)) + 1) / fps
    ph = np.random.default_rng(seed).uniform(0, 2 * np.pi, 4)
    yaw = np.radians(40) * np.sin(2 * np.pi * t / 6 + ph[0]) + np.radians(3) * np.sin(5 * t + ph[1])
    roll = np.radians(2) * np.sin(2 * np.pi * 0.7 * t + ph[2]) + np.radians(1) * np.sin(12 * t + ph[3])
    s = np.clip((t - 1.5) / 3.0, 0, 1)
    if kind == "peek":
        e = np.radians(95) * np.sin(np.pi * s) ** 2
    else:
        e = np.pi * s * s * (3 - 2 * s)
    pitch = e if down else -e  # positive body pitch turns the nose down
    if miss:
        body = rt.quat_from_euler("ZXY", np.stack([yaw, roll, pitch], axis=-1))
        return t, qt.multiply(body, CAMERA_MOUNT)
    return t, camera_from_body_euler(yaw, pitch, roll)


def old_level_horizon(traj, up):
    """What level_horizon gave before: every frame levelled where it stands."""
    up = np.asarray(up, dtype=float) / np.linalg.norm(up)
    return traj.replace(quaternions=level_orientations(traj.quaternions, up)[0]).quaternions


def check_far_frames_exact(q, out, up, old=None):
    """Beyond the zone: exactly the old frame-by-frame levelling (``old``, default
    :func:`level_orientations`), level, same view."""
    far = pole_dist(q, up) >= ZONE
    assert far[:5].all() and far[-5:].all()
    old = level_orientations(q, up)[0] if old is None else old
    np.testing.assert_array_equal(out[far], old[far])
    np.testing.assert_allclose(roll_angles(out[far], up), 0.0, atol=1e-9)
    np.testing.assert_allclose(views(out), views(q), atol=1e-12)  # every frame keeps its view


@pytest.mark.parametrize("fps", [30, 60])
@pytest.mark.parametrize("down", [False, True])
@pytest.mark.parametrize("miss", [True, False])
@pytest.mark.parametrize("given_up", [True, False])
def test_peek_over_the_top_keeps_roll_continuous(fps, down, miss, given_up):
    """The reported path: the view goes up (or down) past vertical and comes back. Frame by
    frame the levelled camera flips by a half turn and back; the path keeps the input's
    motion through the stretch instead."""
    t, q = phone_loop(fps, "peek", down=down, miss=miss)
    traj = Trajectory(t, q, np.zeros((len(t), 3)))
    q = traj.quaternions  # as the trajectory stores them (normalised)
    with pytest.warns(UserWarning, match=r"level horizon: .* at frames \d+-\d+ \(t=") as rec:
        out = level_horizon(traj, UP if given_up else None)
    assert len(rec) == 1 and "\n" not in str(rec[0].message)
    up = np.array(out.metadata["level_horizon"]["up"])
    assert math.degrees(math.acos(up @ UP)) < 1.0
    q1 = out.quaternions
    extra = steps(q1) - steps(q)
    assert math.degrees(extra.max()) < 1.0  # no flip: at most 1 deg/frame more than the input
    old_extra = steps(level_orientations(q, up)[0]) - steps(q)
    assert math.degrees(old_extra.max()) > 30  # the old frame-by-frame result flips
    check_far_frames_exact(q, q1, up, old_level_horizon(traj, up))
    info = out.metadata["level_horizon"]
    assert len(info["relaxed"]) == 1 and info["undefined"] > 0
    first, last = info["relaxed"][0]
    assert (pole_dist(q[first:last + 1], up) < ZONE).all()
    assert pole_dist(q[[first - 1, last + 1]], up).min() >= ZONE


@pytest.mark.parametrize("fps", [30, 60])
@pytest.mark.parametrize("down", [False, True])
@pytest.mark.parametrize("miss", [True, False])
def test_over_the_top_and_on_spreads_the_half_turn(fps, down, miss):
    """Over the top and on, the input comes back upside down and the level output must not:
    a half turn of roll is unavoidable. It is spread evenly over the stretch (at most
    pi / (frames + 1) per frame more than the input) instead of landing in one frame."""
    t, q = phone_loop(fps, "over", down=down, miss=miss)
    res = level_path(q, UP, t)
    (s,) = res.stretches
    assert s.carried == 1.0 and s.anchors == 2 and s.closest < POLE_TILT
    assert abs(abs(s.turn) - math.pi) < math.radians(20)  # a half turn, give or take the hand
    frames = s.last - s.first + 2  # frame steps from one levelled neighbour to the other
    assert frames / fps > 0.3  # the 30 deg of pitch within 15 deg of the pole, at 90 deg/s
    extra = steps(res.quaternions) - steps(q)
    assert extra.max() <= abs(s.turn) / frames + 1e-9
    assert math.degrees(extra.max()) < (15 if fps == 30 else 8)
    assert math.degrees((steps(level_orientations(q, UP)[0]) - steps(q)).max()) > 90
    check_far_frames_exact(q, res.quaternions, UP)
    assert np.degrees(np.abs(roll_angles(q[-5:], UP))).min() > 170  # input: upside down
    assert not res.exact[s.first:s.last + 1].any() and res.exact[:s.first].all()


def test_upside_down_phone_takes_the_short_way():
    """A phone held upside down (roll about 180 deg, the hand wobbling across it) peeks over
    the top: the corrections before and after the stretch are -175 and +176 deg, 9 deg apart
    the short way round. The stretch carries those 9 deg, not a full turn the other way."""
    t, q = phone_loop(30, "peek", seed=2)
    q = qt.multiply(q, rt.quat_from_axis_angle([0.0, 0.0, 1.0], np.full(len(q), np.pi)))
    res = level_path(q, UP, t)
    (s,) = res.stretches
    before, after = -roll_angles(q[[s.first - 1, s.last + 1]], UP)
    assert before < -math.radians(170) and after > math.radians(170)  # straddling +-180 deg
    assert abs(s.turn) < math.radians(10)
    extra = steps(res.quaternions) - steps(q)
    inside = slice(s.first - 1, s.last + 1)  # the steps into, through and out of the stretch
    assert extra[inside].max() <= abs(s.turn) / (s.last - s.first + 2) + 1e-9
    assert math.degrees(extra.max()) < 1.0
    check_far_frames_exact(q, res.quaternions, UP)


def test_pole_passed_between_frames_is_caught():
    """Sparse samples (24 deg apart, e.g. a fly-through sampled at a few frames per second)
    straddle the pole at 12 deg either side: both frames are levelled where they stand, yet
    the levelled roll flips between them. The arc between them is checked too."""
    e = np.radians(6 + 24 * np.arange(8))  # 6, 30, ..., 78, 102, ... deg above the horizon
    q = camera_from_body_euler(np.zeros(8), -e, np.zeros(8))
    assert np.degrees(pole_angles(q, UP)).min() == pytest.approx(12)
    res = level_path(q, UP)
    (s,) = res.stretches
    assert (s.first, s.last) == (3, 4) and s.closest < 1e-9 and s.carried == 1.0
    extra = steps(res.quaternions) - steps(q)
    assert extra.max() <= math.pi / 3 + 1e-9  # the half turn over the 3 steps from 54 to 126 deg
    assert math.degrees((steps(level_orientations(q, UP)[0]) - steps(q)).max()) > 150


def test_near_pass_is_blended():
    """A view that misses the pole by about 9 deg (in the soft zone) is levelled partly: a
    share of the correction is carried, so the levelled camera's fast swing about the
    vertical is damped; frames beyond 15 deg stay exact."""
    t, q = phone_loop(30, "peek")
    lift = rt.quat_from_axis_angle([1.0, 0.0, 0.0], math.radians(9))  # tilt the world
    up = qt.rotate(lift, UP)
    res = level_path(q, up, t)
    (s,) = res.stretches
    assert POLE_TILT < s.closest < ZONE and 0 < s.carried < 1
    old = level_orientations(q, up)[0]
    assert steps(res.quaternions).max() < steps(old).max()
    check_far_frames_exact(q, res.quaternions, up)


def test_whole_path_near_vertical_is_left_alone():
    """A ceiling scan within 3 deg of straight up has no level frame to carry a roll from: it
    is left as it is, with one one-line warning naming the frames and times."""
    t = np.arange(30) / 30.0
    q = camera_from_body_euler(np.radians(30) * t, np.full(30, -np.pi / 2) + np.radians(3) * t,
                               np.radians(5) * np.sin(t))
    traj = Trajectory(t, q, np.zeros((30, 3)))
    with pytest.warns(UserWarning) as rec:
        out = level_horizon(traj, UP)
    (w,) = rec
    msg = str(w.message)
    assert "\n" not in msg and "frames 0-29 (t=0.000-0.967 s" in msg and "left as it is" in msg
    np.testing.assert_allclose(out.quaternions, traj.quaternions, atol=1e-15)
    info = out.metadata["level_horizon"]
    assert info["relaxed"] == [[0, 29]] and info["relaxed_frames"] == 30 and info["undefined"] == 30
    with pytest.raises(CamsmoothError, match="pole zone"):
        level_path(q, UP, min_tilt=math.radians(50), blend=math.radians(50))


def test_flythrough_through_the_vertical():
    """The fly-through samples a path fitted to the peek; its samples keep their roll
    continuous too, and are level away from the pole."""
    t, q = phone_loop(30, "peek")
    keys = Trajectory(t[::6], q[::6], np.zeros((len(t[::6]), 3)))
    path = camsmooth.fit(keys)
    with pytest.warns(UserWarning, match="frames"):
        out = Flythrough.for_path(path, source=keys, level=True, up=UP).sample(path, n=400)
    raw = path.sample(n=400)
    assert math.degrees((steps(out.quaternions) - steps(raw.quaternions)).max()) < 1.0
    check_far_frames_exact(raw.quaternions, out.quaternions, UP, old_level_horizon(raw, UP))


smooth_paths = st.tuples(
    st.integers(0, 10**6),  # seed
    st.integers(2, 80),  # frames
    st.floats(0.2, 1.29),  # largest pitch (rad): up to 74 deg, 16 deg from the pole
)


@settings(max_examples=25, deadline=None)
@given(smooth_paths)
def test_paths_away_from_the_pole_unchanged(args):
    """Smooth random paths that stay more than 15 deg from vertical, in a randomly turned
    world: exactly the old frame-by-frame result, and no warning."""
    seed, n, top = args
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.01, 0.1, n))
    ang = []
    for amp in (math.pi, top, 1.0):
        w, ph = rng.uniform(0.1, 3.0, 2), rng.uniform(0, 2 * np.pi, 2)
        a = np.sin(w[0] * t + ph[0]) + 0.5 * np.sin(w[1] * t + ph[1])
        ang.append(amp * a / 1.5)
    G = Rotation.random(random_state=seed).as_matrix()
    q = quats(G @ cameras(*ang))
    up = G @ UP
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = level_horizon(traj := Trajectory(t, q, np.zeros((n, 3))), up)
    np.testing.assert_array_equal(out.quaternions, old_level_horizon(traj, up))
    assert out.metadata["level_horizon"]["relaxed"] == []
    assert level_path(q, up, t).exact.all()
