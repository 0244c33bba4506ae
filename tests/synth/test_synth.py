"""Synthetic scenes: timing, determinism, smoothness, look-at geometry, the gimbal scene's
Euler singularity and the observations, cross-checked with scipy, OpenCV and pycolmap."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import camsmooth.synth as synth
from camsmooth.errors import CamsmoothError
from camsmooth.evaluation import motion_profile
from camsmooth.geometry.rotations import xyzw_from_quat
from camsmooth.trajectory import Camera

BUILTIN = ("orbit", "flythrough", "handheld", "turntable", "gimbal")


def _R(q: np.ndarray) -> np.ndarray:
    return Rotation.from_quat(xyzw_from_quat(q)).as_matrix()


def test_registry_has_the_five_scenes() -> None:
    assert set(BUILTIN) <= set(synth.SCENES)


@pytest.mark.parametrize("name", BUILTIN)
def test_rate_length_and_determinism(name: str) -> None:
    a = synth.make_scene(name, fps=24, frames=50, seed=3, n_points=500)
    b = synth.make_scene(name, fps=24, frames=50, seed=3, n_points=500)
    c = synth.make_scene(name, fps=24, frames=50, seed=4, n_points=500)
    assert len(a.trajectory) == 50
    np.testing.assert_array_equal(a.trajectory.times, np.arange(50) / 24)
    np.testing.assert_array_equal(a.trajectory.quaternions, b.trajectory.quaternions)
    np.testing.assert_array_equal(a.trajectory.positions, b.trajectory.positions)
    np.testing.assert_array_equal(a.points, b.points)
    assert not np.array_equal(a.points, c.points)  # the seed changes the geometry at least
    assert a.points.shape == (500, 3) and a.colors.shape == (500, 3)
    assert a.colors.min() >= 0 and a.colors.max() <= 1
    assert a.trajectory.camera == synth.SCENE_CAMERA
    assert a.params["fps"] == 24 and a.params["frames"] == 50 and a.params["seed"] == 3


def test_duration_and_rate() -> None:
    s = synth.make_scene("orbit", fps=10, duration=3.0, n_points=100)
    assert len(s.trajectory) == 31 and s.trajectory.times[-1] == pytest.approx(3.0)
    with pytest.raises(CamsmoothError, match="not both"):
        synth.make_scene("orbit", frames=10, duration=1.0)
    with pytest.raises(CamsmoothError, match="at least 2 frames"):
        synth.make_scene("orbit", frames=1)
    with pytest.raises(CamsmoothError, match="unknown scene"):
        synth.make_scene("nope")


@pytest.mark.parametrize("name", BUILTIN)
def test_motion_is_continuous_at_any_rate(name: str) -> None:
    """The same scene sampled at 30 and 240 fps is one motion: the 240 fps poses at the
    30 fps times are identical, and its angular acceleration stays physically small."""
    lo = synth.make_scene(name, fps=30, duration=8, n_points=50)
    hi = synth.make_scene(name, fps=240, duration=8, n_points=50)
    Rl = _R(lo.trajectory.quaternions)
    Rh = _R(hi.trajectory.quaternions[::8])
    np.testing.assert_allclose(Rl, Rh, atol=1e-12)
    np.testing.assert_allclose(lo.trajectory.positions, hi.trajectory.positions[::8], atol=1e-12)
    m = motion_profile(hi.trajectory.times, hi.trajectory.quaternions, hi.trajectory.positions)
    assert np.degrees(np.linalg.norm(m.angular_acceleration, axis=1)).max() < 1500
    assert np.degrees(m.step_angle).max() < 2.0  # no jumps between 240 fps frames
    assert np.linalg.norm(m.acceleration, axis=1).max() < 20  # m/s^2


@pytest.mark.parametrize("name", ("orbit", "flythrough", "turntable"))
def test_cameras_look_at_their_targets(name: str) -> None:
    """OpenCV projects each camera's target onto the principal point, and a point above
    the target above it in the image (no roll: world up is image up)."""
    cv2 = pytest.importorskip("cv2")
    s = synth.make_scene(name, fps=5, duration=10, n_points=50)
    cam = s.trajectory.camera
    q_cw, t_cw = s.trajectory.cam_from_world()
    for k in range(0, len(s.trajectory), 7):
        rvec = Rotation.from_quat(xyzw_from_quat(q_cw[k])).as_rotvec()
        pts = np.array([s.targets[k], s.targets[k] + [0, 0, 0.2]])
        uv, _ = cv2.projectPoints(pts, rvec, t_cw[k], cam.K, None)
        uv = uv.reshape(-1, 2)
        np.testing.assert_allclose(uv[0], [cam.cx, cam.cy], atol=1e-6)
        assert uv[1, 1] < cam.cy - 1
        assert abs(uv[1, 0] - cam.cx) < 1e-6


def test_camera_from_body_euler_matches_scipy() -> None:
    rng = np.random.default_rng(0)
    ang = rng.uniform(-3, 3, (50, 3))
    q = synth.camera_from_body_euler(ang[:, 0], ang[:, 1], ang[:, 2])
    body = Rotation.from_euler("ZYX", ang).as_matrix()
    mount = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    np.testing.assert_allclose(_R(q), body @ mount, atol=1e-12)
    # body x forward is the camera's viewing direction
    np.testing.assert_allclose(_R(q)[:, :, 2], body[:, :, 0], atol=1e-12)


def test_gimbal_pitch_passes_through_90_degrees() -> None:
    """The body pitch, as scipy decomposes it, gets within a degree of +-90 and the yaw jumps
    by about 180 degrees there: the discontinuity Euler-angle interpolation trips over."""
    s = synth.make_scene("gimbal", fps=100, duration=16, n_points=50)
    mount = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    body = Rotation.from_matrix(_R(s.trajectory.quaternions) @ mount.T)
    ypr = np.degrees(body.as_euler("ZYX"))
    assert ypr[:, 1].max() > 89 and ypr[:, 1].min() < -89
    jumps = np.abs(np.diff(np.unwrap(np.radians(ypr[:, 0]), period=2 * np.pi)))
    assert np.degrees(jumps).max() > 120
    ours = np.degrees(synth.body_euler(s.trajectory.quaternions))
    far = np.abs(np.abs(ypr[:, 1]) - 90) > 1  # away from the singularity both agree
    np.testing.assert_allclose(ours[far, 1], ypr[far, 1], atol=1e-8)
    # and the camera really looks straight up / down at some point
    view = _R(s.trajectory.quaternions)[:, :, 2]
    assert view[:, 2].max() > 0.999 and view[:, 2].min() < -0.999


def test_register_scene_extends_the_registry() -> None:
    @synth.register_scene("test-static")
    def static(t, rng, n):  # noqa: ANN001, ANN202
        q = np.tile([1.0, 0, 0, 0], (len(t), 1))
        p = np.zeros((len(t), 3))
        return synth.Motion(q, p, rng.random((n, 3)), np.ones((n, 3)), None, {"k": 1})

    try:
        s = synth.make_scene("test-static", frames=5, n_points=10)
        assert len(s.trajectory) == 5 and s.params["k"] == 1
    finally:
        del synth.SCENES["test-static"]


def test_observations_match_pycolmap_projection() -> None:
    pycolmap = pytest.importorskip("pycolmap")
    cam = Camera.from_fov(640, 480, 70.0)
    s = synth.make_scene("turntable", fps=2, duration=5, camera=cam, n_points=3000)
    obs = synth.observations(s.trajectory, s.points, occlusion_cell_px=0, max_per_image=10**6)
    pc = pycolmap.Camera(model="PINHOLE", width=cam.width, height=cam.height,
                         params=[cam.fx, cam.fy, cam.cx, cam.cy])
    q_cw, t_cw = s.trajectory.cam_from_world()
    R = _R(q_cw)
    for k, (idx, xy) in enumerate(obs):
        assert len(idx) > 50  # the object and the floor are in view
        X = s.points @ R[k].T + t_cw[k]
        proj = np.array(pc.img_from_cam(X[idx]))
        np.testing.assert_allclose(xy, proj[:, :2], atol=1e-9)
        # and every point not listed is outside the image or behind the camera
        rest = np.setdiff1d(np.arange(len(s.points)), idx)
        z = X[rest, 2]
        front = z > 0.05
        uv = np.array(pc.img_from_cam(X[rest][front]))[:, :2]
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (
            uv[:, 1] < cam.height)
        assert not inside.any()


def test_occlusion_hides_points_behind_a_wall() -> None:
    """A dense wall between the camera and a cluster: with the depth test the cluster is
    not observed, without it it is."""
    from camsmooth.trajectory import Trajectory

    rng = np.random.default_rng(1)
    # about 15 wall points per 24 px occlusion cell
    wall = np.column_stack([rng.uniform(-2, 2, 20000), rng.uniform(-2, 2, 20000),
                            np.full(20000, 2.0)])
    hidden = np.column_stack([rng.uniform(-0.3, 0.3, 50), rng.uniform(-0.3, 0.3, 50),
                              np.full(50, 4.0)])
    pts = np.vstack([wall, hidden])
    traj = Trajectory([0.0], [[1.0, 0, 0, 0]], [[0.0, 0, 0]], cameras=synth.SCENE_CAMERA)
    with_z = synth.observations(traj, pts, max_per_image=10**6)[0][0]
    without = synth.observations(traj, pts, occlusion_cell_px=0, max_per_image=10**6)[0][0]
    assert (without >= 20000).sum() == 50
    assert (with_z >= 20000).sum() == 0
    assert (with_z < 20000).sum() > 1000
