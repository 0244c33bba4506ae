"""nerfstudio export: OpenGL cameras, the transforms.json / dataparser world chain, and
transforms.json round trips, checked against nerfstudio's own formulas transcribed here
(ns-process-data's ``colmap_to_json``, the dataparser's orient/centre/scale, ns-render's
focal length) and against OpenCV projection."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import camsmooth
from camsmooth import Camera, CamsmoothError, InputError, Trajectory
from camsmooth.io.nerfstudio import (
    camera_path_dict,
    nerfstudio_world,
    read_transforms,
    transforms_dict,
    write_nerfstudio,
    write_transforms,
)

CAM = Camera(640, 480, 500.0, 500.0, 320.0, 240.0)


def _traj(n: int = 8, seed: int = 0, cam: Camera = CAM) -> Trajectory:
    rng = np.random.default_rng(seed)
    q = Rotation.random(n, random_state=seed).as_quat()[:, [3, 0, 1, 2]]
    return Trajectory(np.arange(n) / 10, q, rng.normal(size=(n, 3)) * 2,
                      names=[f"frame_{i:03d}.png" for i in range(n)], cameras=cam,
                      image_ids=range(1, n + 1))


# -- nerfstudio's formulas, transcribed (the peer) --------------------------------------------


def ns_colmap_to_json_c2w(R_wc: np.ndarray, c: np.ndarray, keep_world: bool = False):
    """nerfstudio.process_data.colmap_utils.colmap_to_json, per image."""
    R_cw = R_wc.T
    w2c = np.eye(4)
    w2c[:3, :3] = R_cw
    w2c[:3, 3] = -R_cw @ c
    c2w = np.linalg.inv(w2c)
    c2w[0:3, 1:3] *= -1
    if not keep_world:
        c2w = c2w[np.array([0, 2, 1, 3]), :]
        c2w[2, :] *= -1
    return c2w


def ns_applied_transform():
    a = np.eye(4)[:3, :]
    a = a[np.array([0, 2, 1]), :]
    a[2, :] *= -1
    return a


def ns_dataparser(poses: np.ndarray, rot: np.ndarray):
    """The dataparser's orient ('rot' stands in for auto-orientation), centre on the mean
    of the poses and auto-scale, as in nerfstudio_dataparser.py: returns the final poses
    (3x4), the 3x4 transform and the scale factor."""
    transform = np.zeros((3, 4))
    transform[:, :3] = rot
    transform[:, 3] = -rot @ poses[:, :3, 3].mean(axis=0)
    out = transform @ poses  # (3x4) @ (N, 4, 4)
    scale = 1.0 / float(np.max(np.abs(out[:, :3, 3])))
    out[:, :3, 3] *= scale
    return out, transform, scale


def ns_render_focal(fov_deg: float, height: int) -> float:
    """ns-render's three_js_perspective_camera_focal_length."""
    return (height / 2.0) / np.tan(fov_deg * (np.pi / 180.0) / 2.0)


def project_gl(c2w: np.ndarray, fov: float, w: int, h: int, X: np.ndarray) -> np.ndarray:
    """Pixels of world points through an OpenGL camera (x right, y up, looking along -z),
    principal point at the image centre, as ns-render's Cameras do."""
    R, t = c2w[:3, :3], c2w[:3, 3]
    p = (X - t) @ R  # R^T (X - t)
    f = ns_render_focal(fov, h)
    u = w / 2 + f * p[:, 0] / -p[:, 2]
    v = h / 2 - f * p[:, 1] / -p[:, 2]
    return np.column_stack([u, v])


def project_colmap(traj: Trajectory, i: int, X: np.ndarray) -> np.ndarray:
    """Pixels through the COLMAP (OpenCV) camera, with OpenCV's projectPoints."""
    R_wc = Rotation.from_quat(traj.quaternions[i][[1, 2, 3, 0]]).as_matrix()
    R_cw = R_wc.T
    t = -R_cw @ traj.positions[i]
    px, _ = cv2.projectPoints(X, cv2.Rodrigues(R_cw)[0], t, traj.cameras[i].K, None)
    return px[:, 0]


def points_in_front(traj: Trajectory, i: int, rng: np.random.Generator, k: int = 20):
    R = Rotation.from_quat(traj.quaternions[i][[1, 2, 3, 0]]).as_matrix()
    local = np.column_stack([rng.uniform(-1, 1, (k, 2)), rng.uniform(2, 6, k)])
    return traj.positions[i] + local @ R.T


def write_ns_files(tmp_path: Path, traj: Trajectory, legacy: bool, seed: int = 0):
    """What ns-process-data and ns-train would write for ``traj``'s images."""
    R = traj.rotation_matrices()
    frames = [ns_colmap_to_json_c2w(R[i], traj.positions[i]) for i in range(len(traj))]
    tj = {"fl_x": 500.0, "fl_y": 500.0, "cx": 320.0, "cy": 240.0, "w": 640, "h": 480,
          "camera_model": "OPENCV",
          "frames": [{"file_path": f"images/{n}", "transform_matrix": f.tolist()}
                     for n, f in zip(traj.names, frames, strict=True)],
          "applied_transform": ns_applied_transform().tolist()}
    (tmp_path / "transforms.json").write_text(json.dumps(tj))
    rot = Rotation.random(random_state=seed + 7).as_matrix()
    final, transform, scale = ns_dataparser(np.array(frames), rot)
    stored = transform
    if not legacy:  # current nerfstudio composes the applied transform into the stored one
        stored = transform @ np.vstack([ns_applied_transform(), [0, 0, 0, 1]])
    (tmp_path / "dp.json").write_text(json.dumps({"transform": stored.tolist(),
                                                  "scale": scale}))
    return final, stored, scale


# -- tests --------------------------------------------------------------------------------------


@pytest.mark.parametrize("legacy", [False, True])
def test_exported_camera_is_nerfstudios_training_camera(tmp_path, legacy):
    traj = _traj(10, seed=1)
    final, _, _ = write_ns_files(tmp_path, traj, legacy)
    out = tmp_path / "camera_path.json"
    write_nerfstudio(traj, out, transforms=tmp_path / "transforms.json",
                     dataparser_transforms=tmp_path / "dp.json")
    d = json.loads(out.read_text())
    c2w = np.array([f["camera_to_world"] for f in d["camera_path"]]).reshape(-1, 4, 4)
    np.testing.assert_allclose(c2w[:, :3, :], final, atol=1e-9)
    np.testing.assert_array_equal(c2w[:, 3], np.tile([0, 0, 0, 1.0], (len(traj), 1)))
    expect = "dataparser o applied (legacy nerfstudio)" if legacy else "dataparser"
    assert d["camsmooth"]["world"]["chain"] == expect


def test_modern_dataparser_file_alone_suffices(tmp_path):
    traj = _traj(6, seed=2)
    final, _, _ = write_ns_files(tmp_path, traj, legacy=False)
    d = camera_path_dict(traj, world=nerfstudio_world(None, tmp_path / "dp.json")[0])
    c2w = np.array([f["camera_to_world"] for f in d["camera_path"]]).reshape(-1, 4, 4)
    np.testing.assert_allclose(c2w[:, :3, :], final, atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10**6), st.floats(0.05, 20.0))
def test_same_pixels_through_exported_and_colmap_camera(seed, scale):
    """Project known points with the exported OpenGL camera (in nerfstudio's world) and with
    the COLMAP camera (in COLMAP's world): the same pixels."""
    rng = np.random.default_rng(seed)
    traj = _traj(4, seed=seed % 1000)
    D = np.zeros((3, 4))
    D[:, :3] = Rotation.random(random_state=seed).as_matrix()
    D[:, 3] = rng.normal(size=3)
    W = np.vstack([D * scale, [0, 0, 0, 1]])
    d = camera_path_dict(traj, world=W)
    assert d["render_width"] == 640 and d["render_height"] == 480
    for i in range(len(traj)):
        X = points_in_front(traj, i, rng)
        X_ns = scale * (X @ D[:, :3].T + D[:, 3])  # what the trained model's world holds
        f = d["camera_path"][i]
        c2w = np.array(f["camera_to_world"]).reshape(4, 4)
        assert f["aspect"] == pytest.approx(640 / 480)
        np.testing.assert_allclose(project_gl(c2w, f["fov"], 640, 480, X_ns),
                                   project_colmap(traj, i, X), atol=1e-6)


def test_fov_resolution_fps_and_seconds():
    traj = _traj(5)
    d = camera_path_dict(traj, fov=50.0, resolution=(1920, 1080))
    assert (d["render_width"], d["render_height"]) == (1920, 1080)
    assert all(f["fov"] == 50.0 and f["aspect"] == 1920 / 1080 for f in d["camera_path"])
    assert d["fps"] == pytest.approx(10.0) and d["seconds"] == pytest.approx(0.5)
    # the source camera's vertical FOV by default
    d = camera_path_dict(traj)
    assert d["camera_path"][0]["fov"] == pytest.approx(math.degrees(2 * math.atan(240 / 500)))
    with pytest.raises(CamsmoothError, match="`fov`"):
        camera_path_dict(traj.replace(cameras=None), resolution=(640, 480))


def test_camera_path_read_back(tmp_path):
    traj = _traj(6, seed=3)
    (tmp_path / "dp.json").write_text(json.dumps({
        "transform": np.hstack([Rotation.random(random_state=3).as_matrix(),
                                [[1.0], [2.0], [3.0]]]).tolist(), "scale": 0.25}))
    out = tmp_path / "camera_path.json"
    camsmooth.write(traj, out, dataparser_transforms=tmp_path / "dp.json")
    back = camsmooth.read(out)
    np.testing.assert_allclose(back.positions, traj.positions, atol=1e-9)
    np.testing.assert_allclose(back.rotation_matrices(), traj.rotation_matrices(), atol=1e-12)
    np.testing.assert_allclose(back.times, traj.times)


def test_transforms_json_matches_ns_process_data(tmp_path):
    traj = _traj(7, seed=4)
    d = transforms_dict(traj)
    R = traj.rotation_matrices()
    for i, f in enumerate(d["frames"]):
        np.testing.assert_allclose(f["transform_matrix"],
                                   ns_colmap_to_json_c2w(R[i], traj.positions[i]), atol=1e-12)
        assert f["file_path"] == f"images/{traj.names[i]}" and f["colmap_im_id"] == i + 1
    np.testing.assert_array_equal(d["applied_transform"], ns_applied_transform())
    assert (d["fl_x"], d["w"], d["camera_model"]) == (500.0, 640, "PINHOLE")
    kept = transforms_dict(traj, applied_transform=False)
    np.testing.assert_allclose(kept["frames"][2]["transform_matrix"],
                               ns_colmap_to_json_c2w(R[2], traj.positions[2], keep_world=True),
                               atol=1e-12)
    assert "applied_transform" not in kept


@pytest.mark.parametrize("applied", [True, False])
def test_transforms_round_trip(tmp_path, applied):
    cam2 = Camera(320, 240, 250.0, 260.0, 161.0, 119.0, model="OPENCV",
                  distortion=(0.01, -0.02, 0.001, 0.002))
    traj = _traj(6, seed=5)
    traj = traj.replace(cameras=[CAM, cam2] * 3)
    path = tmp_path / "transforms.json"
    write_transforms(traj, path, applied_transform=applied)
    back = camsmooth.read(path, fps=10.0)
    assert back.names == traj.names and back.cameras == traj.cameras
    np.testing.assert_allclose(back.positions, traj.positions, atol=1e-12)
    np.testing.assert_allclose(back.rotation_matrices(), traj.rotation_matrices(), atol=1e-12)
    file_world = read_transforms(path, world="file")
    if applied:
        np.testing.assert_allclose(file_world.positions[:, 1], traj.positions[:, 2], atol=1e-12)


def test_read_instant_ngp_style(tmp_path):
    """camera_angle_x and no w/h-less frames; OpenGL matrices; order by name."""
    c2w = np.eye(4)
    c2w[:3, 3] = [1, 2, 3]
    d = {"camera_angle_x": 2 * math.atan(0.5), "w": 100, "h": 80,
         "frames": [{"file_path": "./images/b10.png", "transform_matrix": c2w.tolist()},
                    {"file_path": "./images/b9.png", "transform_matrix": np.eye(4).tolist()}]}
    (tmp_path / "transforms.json").write_text(json.dumps(d))
    t = read_transforms(tmp_path / "transforms.json")
    assert t.names == ("b9.png", "b10.png")
    assert t.cameras[0].fx == pytest.approx(100.0) and t.cameras[0].cx == 50.0
    # OpenGL identity = camera looking along -z with y up: OpenCV axes x, -y, -z
    np.testing.assert_allclose(t.rotation_matrices()[0], np.diag([1.0, -1.0, -1.0]), atol=1e-15)
    np.testing.assert_allclose(t.positions[1], [1, 2, 3])


def test_bad_files(tmp_path):
    traj = _traj(3)
    (tmp_path / "dp.json").write_text('{"transform": [[1, 0, 0]], "scale": 1}')
    with pytest.raises(InputError, match="dp.json.*3x4 or 4x4"):
        write_nerfstudio(traj, tmp_path / "camera_path.json",
                         dataparser_transforms=tmp_path / "dp.json")
    assert not (tmp_path / "camera_path.json").exists()
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(InputError, match="bad.json:1: invalid JSON"):
        write_nerfstudio(traj, tmp_path / "camera_path.json", transforms=tmp_path / "bad.json")
    with pytest.raises(InputError, match="no such file"):
        write_nerfstudio(traj, tmp_path / "camera_path.json", transforms=tmp_path / "nope.json")
    (tmp_path / "t.json").write_text(json.dumps({"w": 10, "h": 10, "fl_x": 5, "frames": [
        {"file_path": "a.png", "transform_matrix": [[1, 2], [3, 4]]}]}))
    with pytest.raises(InputError, match="frame 0: transform_matrix"):
        read_transforms(tmp_path / "t.json")
    (tmp_path / "t2.json").write_text(json.dumps({"frames": [
        {"file_path": "a.png", "transform_matrix": np.eye(4).tolist()}]}))
    with pytest.raises(InputError, match="no image size"):
        read_transforms(tmp_path / "t2.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json", "dp.json", "t.json",
                                                          "t2.json"]


def test_fit_duration_and_fps_give_every_formats_frames_and_a_lap_is_a_cycle(tmp_path):
    """ns-render plays len(camera_path) frames over ``seconds`` (its fps is frames / seconds):
    --duration 10 --fps 30 is the 301 frames of every format (0, 1/30, ..., 10 s), fps 30,
    seconds 301/30, so frame i plays at i/30; a closed path's end is its first pose again, so
    its lap is 300 frames without the repeat, flagged ``is_cycle`` as the viewer writes loops."""
    from camsmooth.cli.main import main

    model = Path(__file__).resolve().parents[2] / "samples" / "colmap-splatam" / "sparse" / "0"
    for end, name in (("natural", "camera_path.json"), ("closed", "camera_path_loop.json")):
        out = tmp_path / name
        assert main(["fit", str(model), "-o", str(out), "--duration", "10", "--fps", "30",
                     "--end", end, "-q"]) == 0
        d = json.loads(out.read_text())
        frames = np.array([f["camera_to_world"] for f in d["camera_path"]]).reshape(-1, 4, 4)
        n = 300 if end == "closed" else 301
        assert (len(frames), d["fps"], d["seconds"]) == (n, 30.0, n / 30)
        assert len(frames) / d["seconds"] == d["fps"]
        assert d["is_cycle"] is (end == "closed")
        centres = frames[:, :3, 3]
        steps = np.linalg.norm(np.diff(centres, axis=0), axis=1)
        wrap = np.linalg.norm(centres[0] - centres[-1])
        if end == "closed":  # the lap closes with a step like its neighbours, not a repeat
            beside = 0.5 * (steps[0] + steps[-1])
            assert 0.3 * beside < wrap < 3 * beside, (wrap, steps[0], steps[-1])
        else:
            assert wrap > 10 * np.median(steps)


def test_fit_to_transforms_json_keeps_the_input_images_names_and_ids(tmp_path):
    """Sampled at the model's own image times, each frame is one of its images: the CLI's
    transforms.json names them and gives their COLMAP image ids, as the API's writer does."""
    import pycolmap

    from camsmooth.cli.main import main

    model = Path(__file__).resolve().parents[2] / "samples" / "colmap-splatam" / "sparse" / "0"
    out = tmp_path / "transforms.json"
    assert main(["fit", str(model), "-o", str(out), "--smooth", "auto", "-q"]) == 0
    frames = json.loads(out.read_text())["frames"]
    rec = pycolmap.Reconstruction(str(model))
    by_name = {img.name: img_id for img_id, img in rec.images.items()}
    assert len(frames) == len(by_name)
    for f in frames:
        name = Path(f["file_path"]).name
        assert f["colmap_im_id"] == by_name[name]
    # a resampled path is new frames: no image names or ids are claimed for it
    assert main(["fit", str(model), "-o", str(out), "--frames", "20", "-q"]) == 0
    assert all("colmap_im_id" not in f for f in json.loads(out.read_text())["frames"])
