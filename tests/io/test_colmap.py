"""COLMAP import and export, checked against pycolmap's own reading and OpenCV projection."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pycolmap
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import camsmooth
from camsmooth import Camera, CamsmoothError, InputError, PointCloud, Trajectory
from camsmooth.io.colmap import (
    binary,
    build_reconstruction,
    camera_from_colmap,
    colmap_camera,
    from_reconstruction,
    points3d,
    read_colmap,
    read_points,
    time_from_image_name,
    write_colmap,
)
from camsmooth.names import natural_key

SPLATAM = Path("colmap/splatam/sparse/0")


# -- models built with pycolmap alone (the peer), never with the code under test ----------


def _pose(rng: np.random.Generator) -> pycolmap.Rigid3d:
    return pycolmap.Rigid3d(pycolmap.Rotation3d(Rotation.random(random_state=rng).as_quat()),
                            rng.normal(size=3))


def peer_model(n_images: int = 6, n_points: int = 40, cameras: int = 1, seed: int = 0,
               names: list[str] | None = None) -> pycolmap.Reconstruction:
    """A model with random poses, points and tracks (every point seen by 2-3 images)."""
    rng = np.random.default_rng(seed)
    rec = pycolmap.Reconstruction()
    models = [("OPENCV", [500.0, 510.0, 320.0, 240.0, 0.01, -0.02, 0.001, 0.002]),
              ("SIMPLE_RADIAL", [400.0, 160.0, 120.0, 0.03])]
    for c in range(cameras):
        model, params = models[c % 2]
        w, h = (640, 480) if c % 2 == 0 else (320, 240)
        rec.add_camera_with_trivial_rig(
            pycolmap.Camera(camera_id=c + 1, model=model, width=w, height=h, params=params))
    names = names or [f"img{i:03d}.png" for i in range(n_images)]
    obs: list[list[int]] = [[] for _ in range(n_images)]
    for j in range(n_points):
        for i in rng.choice(n_images, size=min(n_images, 2 + j % 2), replace=False):
            obs[i].append(j)
    for i in range(n_images):
        im = pycolmap.Image(name=names[i], keypoints=rng.uniform(0, 300, size=(len(obs[i]), 2)),
                            camera_id=1 + i % cameras, image_id=i + 1)
        rec.add_image_with_trivial_frame(im, _pose(rng))
    for j in range(n_points):
        els = [pycolmap.TrackElement(i + 1, obs[i].index(j)) for i in range(n_images)
               if j in obs[i]]
        rec.add_point3D(rng.normal(size=3), pycolmap.Track(els),
                        rng.integers(0, 256, size=3).astype(np.uint8))
    return rec


def write_peer(rec: pycolmap.Reconstruction, path: Path, text: bool = False) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    (rec.write_text if text else rec.write)(str(path))
    return path


def peer_poses(rec: pycolmap.Reconstruction) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """name -> (R_wc, centre) as pycolmap computes them."""
    out = {}
    for im in rec.images.values():
        if im.has_pose:
            cfw = im.cam_from_world()
            out[im.name] = (cfw.rotation.matrix().T, np.asarray(im.projection_center()))
    return out


def assert_matches_peer(traj: Trajectory, rec: pycolmap.Reconstruction, tol: float = 1e-12):
    peer = peer_poses(rec)
    assert set(traj.names) <= set(peer)
    R = traj.rotation_matrices()
    for i, name in enumerate(traj.names):
        np.testing.assert_allclose(R[i], peer[name][0], atol=tol)
        np.testing.assert_allclose(traj.positions[i], peer[name][1], atol=tol * 10)


# -- real data -------------------------------------------------------------------------------


def test_real_model_matches_pycolmap(shared_data):
    path = shared_data / SPLATAM
    traj = read_colmap(path, time_from_name=True)
    rec = pycolmap.Reconstruction(str(path))
    assert len(traj) == rec.num_reg_images() == 50
    assert_matches_peer(traj, rec)
    # times are the numbers in the names, strictly increasing
    np.testing.assert_allclose(traj.times, [float(n[:-4]) for n in traj.names])
    assert traj.times[0] == pytest.approx(0.306) and traj.times[-1] == pytest.approx(10.107)
    cam = rec.cameras[1]
    c = traj.cameras[0]
    assert (c.width, c.height, c.model) == (640, 480, "OPENCV")
    np.testing.assert_array_equal([c.fx, c.fy, c.cx, c.cy, *c.distortion], cam.params)
    pts = traj.points
    assert len(pts) == rec.num_points3D() == 5255
    for k in [0, 17, 5254]:
        p = rec.points3D[int(pts.ids[k])]
        np.testing.assert_array_equal(pts.xyz[k], p.xyz)
        np.testing.assert_array_equal(pts.rgb[k], p.color)
    assert traj.import_report.skipped_unregistered == 0


def test_real_model_round_trip_binary_and_text(shared_data, tmp_path):
    src = shared_data / SPLATAM
    traj = read_colmap(src, time_from_name=True)
    for text in (False, True):
        out = tmp_path / f"model_{text}"
        write_colmap(traj, out, text=text)
        ext = ".txt" if text else ".bin"
        assert (out / f"images{ext}").is_file() and (out / f"rigs{ext}").is_file()
        back = read_colmap(out, time_from_name=True)
        np.testing.assert_allclose(back.positions, traj.positions, atol=1e-9)
        np.testing.assert_allclose(np.abs(np.sum(back.quaternions * traj.quaternions, 1)), 1.0,
                                   atol=1e-12)
        assert back.names == traj.names and back.cameras == traj.cameras
        # pycolmap sees the same cam_from_world as in the source model, to 1e-9
        a, b = pycolmap.Reconstruction(str(src)), pycolmap.Reconstruction(str(out))
        for im in a.images.values():
            other = b.find_image_with_name(im.name)
            np.testing.assert_allclose(other.cam_from_world().matrix(),
                                       im.cam_from_world().matrix(), atol=1e-9)
        np.testing.assert_allclose(back.points.xyz, traj.points.xyz,
                                   atol=1e-12)


def test_read_dispatch_and_tour_on_real_model(shared_data):
    traj = camsmooth.read(shared_data / SPLATAM, order="tour")
    assert sorted(traj.names) == sorted(read_colmap(shared_data / SPLATAM).names)
    np.testing.assert_allclose(np.diff(traj.times), 1 / 30.0)
    assert traj.import_report.order == "tour"


# -- hand-made models ------------------------------------------------------------------------


def test_points_fast_path_and_walk_agree_with_pycolmap(tmp_path):
    rec = peer_model(n_images=8, n_points=300, seed=3)
    rec.write(str(tmp_path))
    hint = binary.check_binary_model(tmp_path)
    fast = points3d.read_points3d(tmp_path, ".bin", hint)
    walk = points3d.read_points3d(tmp_path, ".bin", None)
    buf = (tmp_path / "points3D.bin").read_bytes()
    assert points3d._starts_from_hint(buf, 300, hint) is not None  # fast path taken
    for cloud in (fast, walk):
        assert len(cloud) == rec.num_points3D()
        for k in range(len(cloud)):
            p = rec.points3D[int(cloud.ids[k])]
            np.testing.assert_array_equal(cloud.xyz[k], p.xyz)
            np.testing.assert_array_equal(cloud.rgb[k], p.color)


def test_text_and_binary_identical(tmp_path):
    rec = peer_model(n_images=7, n_points=50, cameras=2, seed=1)
    write_peer(rec, tmp_path / "bin")
    write_peer(rec, tmp_path / "txt", text=True)
    a, b = read_colmap(tmp_path / "bin"), read_colmap(tmp_path / "txt")
    assert a.names == b.names and a.cameras == b.cameras
    np.testing.assert_allclose(a.positions, b.positions, atol=1e-9)
    np.testing.assert_allclose(a.rotation_matrices(), b.rotation_matrices(), atol=1e-12)
    np.testing.assert_allclose(a.points.xyz, b.points.xyz, atol=1e-9)
    np.testing.assert_array_equal(a.points.rgb, b.points.rgb)
    assert (a.import_report.layout, b.import_report.layout) == ("binary", "text")
    assert (a.metadata["layout"], b.metadata["layout"]) == ("binary", "text")  # where it came from
    assert_matches_peer(a, rec)


def test_one_image_model(tmp_path):
    rec = peer_model(n_images=1, n_points=0)
    rec.write(str(tmp_path))
    traj = read_colmap(tmp_path, order="tour")
    assert len(traj) == 1 and traj.times[0] == 0.0
    assert_matches_peer(traj, rec)


def test_two_cameras_keep_per_image_intrinsics(tmp_path):
    rec = peer_model(n_images=6, n_points=10, cameras=2)
    rec.write(str(tmp_path))
    traj = read_colmap(tmp_path)
    for name, cam in zip(traj.names, traj.cameras, strict=True):
        peer = rec.cameras[rec.find_image_with_name(name).camera_id]
        assert cam.model == peer.model.name and (cam.width, cam.height) == (peer.width,
                                                                           peer.height)
        assert cam.fx == peer.focal_length_x and cam.cy == peer.principal_point_y
    assert len(set(traj.cameras)) == 2 and traj.import_report.num_cameras == 2


def _rig_model() -> pycolmap.Reconstruction:
    rec = pycolmap.Reconstruction()
    rec.add_camera(pycolmap.Camera(camera_id=1, model="PINHOLE", width=640, height=480,
                                   params=[500, 500, 320, 240]))
    rec.add_camera(pycolmap.Camera(camera_id=2, model="PINHOLE", width=320, height=240,
                                   params=[250, 250, 160, 120]))
    rig = pycolmap.Rig(rig_id=1)
    rig.add_ref_sensor(pycolmap.sensor_t(pycolmap.SensorType.CAMERA, 1))
    rig.add_sensor(pycolmap.sensor_t(pycolmap.SensorType.CAMERA, 2), pycolmap.Rigid3d(
        pycolmap.Rotation3d(Rotation.from_euler("y", 30, degrees=True).as_quat()),
        np.array([0.1, 0.0, 0.0])))
    rec.add_rig(rig)
    for k in range(4):
        fr = pycolmap.Frame(frame_id=k + 1, rig_id=1)
        fr.rig_from_world = pycolmap.Rigid3d(
            pycolmap.Rotation3d(Rotation.from_euler("z", 10 * k, degrees=True).as_quat()),
            np.array([k, 0.0, 0.0]))
        for cid in (1, 2):
            fr.add_data_id(pycolmap.data_t(pycolmap.sensor_t(pycolmap.SensorType.CAMERA, cid),
                                           2 * k + cid))
        rec.add_frame(fr)
        for cid in (1, 2):
            im = pycolmap.Image(name=f"cam{cid}/{k:03d}.png", camera_id=cid,
                                image_id=2 * k + cid)
            im.frame_id = k + 1
            rec.add_image(im)
        rec.register_frame(k + 1)
    return rec


def test_rig_with_two_sensors(tmp_path):
    rec = _rig_model()
    rec.write(str(tmp_path))
    ref = read_colmap(tmp_path)
    assert ref.names == tuple(f"cam1/{k:03d}.png" for k in range(4))
    assert ref.import_report.skipped_other_sensors == 4
    other = read_colmap(tmp_path, camera=2)
    assert other.names == tuple(f"cam2/{k:03d}.png" for k in range(4))
    back = pycolmap.Reconstruction(str(tmp_path))
    assert_matches_peer(ref, back)
    assert_matches_peer(other, back)  # sensor_from_rig composed by pycolmap
    with pytest.raises(InputError, match="no camera with id 7"):
        read_colmap(tmp_path, camera=7)


def test_unregistered_images_skipped_and_counted():
    rec = peer_model(n_images=5, n_points=0)
    rec.deregister_frame(2)
    rec.deregister_frame(4)
    traj = from_reconstruction(rec)
    assert traj.names == ("img000.png", "img002.png", "img004.png")
    assert traj.import_report.skipped_unregistered == 2
    assert traj.import_report.skipped_unregistered_names == ("img001.png", "img003.png")
    assert_matches_peer(traj, rec)


def test_natural_order_and_fps(tmp_path):
    names = ["img10.png", "img2.png", "img1.png", "IMG3.png", "img0010b.png"]
    rec = peer_model(n_images=5, n_points=0, names=names)
    rec.write(str(tmp_path))
    traj = read_colmap(tmp_path, fps=10)
    assert traj.names == ("img1.png", "img2.png", "IMG3.png", "img10.png", "img0010b.png")
    np.testing.assert_allclose(traj.times, np.arange(5) / 10)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.integers(0, 10**9), min_size=1, max_size=30, unique=True))
def test_natural_key_orders_numbers_by_value(nums):
    names = [f"frame_{n}.jpg" for n in nums]
    assert sorted(names, key=natural_key) == [f"frame_{n}.jpg" for n in sorted(nums)]


@settings(max_examples=50, deadline=None)
@given(st.floats(0, 1e6, allow_nan=False), st.sampled_from(["", "rgb/", "a/b/"]),
       st.sampled_from([".png", ".jpg", ""]))
def test_time_from_image_name(t, folder, ext):
    name = f"{folder}{t!r}{ext}"
    assert time_from_image_name(name) == pytest.approx(t, rel=1e-15)


def test_time_from_name_errors(tmp_path):
    rec = peer_model(n_images=3, n_points=0, names=["1.0.png", "01.png", "2.png"])
    write_peer(rec, tmp_path / "dup")
    with pytest.raises(InputError, match="same time"):
        read_colmap(tmp_path / "dup", time_from_name=True)
    rec = peer_model(n_images=2, n_points=0, names=["a.png", "b1.png"])
    write_peer(rec, tmp_path / "none")
    with pytest.raises(InputError, match="'a.png' has no number"):
        read_colmap(tmp_path / "none", time_from_name=True)
    with pytest.raises(CamsmoothError, match="exclude"):
        read_colmap(tmp_path / "none", time_from_name=True, order="tour")


# -- cameras ---------------------------------------------------------------------------------

CAMERA_CASES = [
    ("SIMPLE_PINHOLE", [500.0, 320.0, 240.0]),
    ("PINHOLE", [500.0, 520.0, 320.0, 240.0]),
    ("SIMPLE_RADIAL", [500.0, 320.0, 240.0, -0.05]),
    ("RADIAL", [500.0, 320.0, 240.0, -0.05, 0.01]),
    ("OPENCV", [500.0, 520.0, 320.0, 240.0, -0.05, 0.01, 0.001, -0.002]),
    ("FULL_OPENCV", [500.0, 520.0, 320.0, 240.0, -0.05, 0.01, 0.001, -0.002, 0.003, 0.01,
                     -0.002, 0.0005]),
    ("OPENCV_FISHEYE", [500.0, 520.0, 320.0, 240.0, 0.01, -0.02, 0.003, -0.001]),
]


@pytest.mark.parametrize("model,params", CAMERA_CASES)
def test_camera_round_trip(model, params):
    peer = pycolmap.Camera(camera_id=1, model=model, width=640, height=480, params=params)
    cam = camera_from_colmap(peer)
    back = colmap_camera(cam, 1)
    assert back.model.name == model
    np.testing.assert_array_equal(back.params, peer.params)


@pytest.mark.parametrize("model,params", [c for c in CAMERA_CASES if "FISHEYE" not in c[0]])
def test_distortion_is_opencv_order(model, params):
    """Our Camera's distortion projects like pycolmap's camera model, through OpenCV."""
    peer = pycolmap.Camera(camera_id=1, model=model, width=640, height=480, params=params)
    cam = camera_from_colmap(peer)
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-0.4, 0.4, (50, 2)), np.ones(50)])
    ours, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.K,
                                np.array(cam.distortion) if cam.distortion else None)
    np.testing.assert_allclose(ours[:, 0], peer.img_from_cam(pts), atol=1e-8)


def test_camera_variants_when_writing():
    c = Camera(640, 480, 500, 520, 320, 240, model="SIMPLE_PINHOLE")
    assert colmap_camera(c, 1).model.name == "PINHOLE"
    c = Camera(640, 480, 500, 500, 320, 240, model="PINHOLE", distortion=(0.1, 0, 0, 0))
    assert colmap_camera(c, 1).model.name == "OPENCV"
    with pytest.raises(CamsmoothError, match="holds 4"):
        colmap_camera(Camera(640, 480, 500, 500, 320, 240, model="OPENCV",
                             distortion=(0.1, 0, 0, 0, 0.2)), 1)


# -- writing ---------------------------------------------------------------------------------


def _random_traj(n: int, seed: int = 0, cameras: bool = True) -> Trajectory:
    rng = np.random.default_rng(seed)
    q = Rotation.random(n, random_state=seed).as_quat()[:, [3, 0, 1, 2]]
    cam = Camera(640, 480, 500, 500, 320, 240)
    return Trajectory(np.arange(n) * 0.1, q, rng.normal(size=(n, 3)),
                      names=[f"v{i}.png" for i in range(n)], cameras=cam if cameras else None)


def test_write_with_observations_matches_projection(tmp_path):
    traj = _random_traj(5, seed=4)
    rng = np.random.default_rng(1)
    # points in front of every camera: 2 m along each optical axis plus scatter
    pts = np.concatenate([traj.positions[i] + 2 * traj.rotation_matrices()[i][:, 2]
                          + 0.1 * rng.normal(size=(6, 3)) for i in range(5)])
    q_cw, t_cw = traj.cam_from_world()
    obs = []
    for i in range(5):
        rvec = Rotation.from_quat(q_cw[i][[1, 2, 3, 0]]).as_rotvec()
        px, _ = cv2.projectPoints(pts, rvec, t_cw[i], traj.cameras[i].K, None)
        keep = np.arange(i * 6, i * 6 + 6)
        obs.append((keep, px[keep, 0]))
    write_colmap(traj, tmp_path / "m", points=pts, observations=obs)
    rec = pycolmap.Reconstruction(str(tmp_path / "m"))
    assert rec.num_points3D() == 30 and rec.compute_num_observations() == 30
    assert rec.compute_mean_reprojection_error() < 1e-9
    for im in rec.images.values():
        for p2 in im.points2D:
            proj = im.project_point(rec.points3D[p2.point3D_id].xyz)
            np.testing.assert_allclose(proj, p2.xy, atol=1e-8)
    assert_matches_peer(read_colmap(tmp_path / "m"), rec, tol=1e-12)


def test_build_reconstruction_checks():
    traj = _random_traj(3, cameras=False)
    with pytest.raises(CamsmoothError, match="needs camera intrinsics"):
        build_reconstruction(traj)
    cam = Camera(100, 100, 50, 50, 50, 50)
    rec = build_reconstruction(traj, camera=cam)
    assert rec.num_cameras() == 1 and rec.num_reg_images() == 3
    with pytest.raises(CamsmoothError, match="observations of frame 1"):
        build_reconstruction(traj, camera=cam, points=np.zeros((2, 3)),
                             observations=[([], []), ([5], [[1.0, 2.0]]), ([], [])])
    dup = traj.replace(names=["a", "a", "b"])
    with pytest.raises(CamsmoothError, match="'a' repeats"):
        build_reconstruction(dup, camera=cam)


def test_write_is_atomic(tmp_path):
    out = tmp_path / "model"
    write_colmap(_random_traj(3), out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    bad = _random_traj(3).replace(names=["a", "a", "b"])
    with pytest.raises(CamsmoothError):
        write_colmap(bad, out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model"]  # no temporary left
    with pytest.raises(CamsmoothError, match="does not exist"):
        write_colmap(_random_traj(2), tmp_path / "missing" / "model")


def test_write_dispatch_by_folder(tmp_path):
    traj = _random_traj(4, seed=2)
    camsmooth.write(traj, tmp_path / "out", format="colmap")
    back = camsmooth.read(tmp_path / "out")
    np.testing.assert_allclose(back.positions, traj.positions, atol=1e-12)


# -- bad input -------------------------------------------------------------------------------


@pytest.fixture
def model_dir(tmp_path):
    rec = peer_model(n_images=4, n_points=20, seed=5)
    write_peer(rec, tmp_path / "m")
    return tmp_path / "m"


def test_not_a_model(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_colmap(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="not a COLMAP model") as e:
        read_colmap(tmp_path / "empty")
    assert str(tmp_path / "empty") in str(e.value)


@pytest.mark.parametrize("missing", ["cameras.bin", "images.bin"])
def test_missing_file(model_dir, missing):
    (model_dir / missing).unlink()
    with pytest.raises(InputError, match=f"{missing} missing"):
        read_colmap(model_dir)


@pytest.mark.parametrize("name", ["cameras.bin", "images.bin", "points3D.bin", "frames.bin",
                                  "rigs.bin"])
@pytest.mark.parametrize("keep", [0.5, 0.97])
def test_truncated_file_named(model_dir, name, keep):
    f = model_dir / name
    data = f.read_bytes()
    f.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(InputError) as e:
        read_colmap(model_dir)
    msg = str(e.value)
    assert str(f) in msg and ("truncated" in msg or "corrupt" in msg)
    assert "\n" not in msg


def test_garbage_and_padding(model_dir):
    (model_dir / "images.bin").write_bytes(b"not a colmap file at all" * 4)
    with pytest.raises(InputError, match="images.bin"):
        read_colmap(model_dir)


def test_padded_points_file(model_dir):
    f = model_dir / "points3D.bin"
    f.write_bytes(f.read_bytes() + b"\0\0\0")
    with pytest.raises(InputError, match="3 unexpected bytes"):
        read_colmap(model_dir)


def test_no_registered_images(tmp_path):
    rec = pycolmap.Reconstruction()
    rec.add_camera_with_trivial_rig(pycolmap.Camera(camera_id=1, model="PINHOLE", width=10,
                                                    height=10, params=[5, 5, 5, 5]))
    rec.write(str(tmp_path))
    with pytest.raises(InputError, match="no registered images") as e:
        read_colmap(tmp_path)
    assert "images.bin" in str(e.value)


def test_text_model_errors_are_one_line(tmp_path):
    rec = peer_model(n_images=3, n_points=5)
    rec.write_text(str(tmp_path))
    (tmp_path / "images.txt").write_text("# broken\n1 0.5 x y\n", encoding="utf-8")
    with pytest.raises(InputError) as e:
        read_colmap(tmp_path)
    assert str(tmp_path) in str(e.value) and "\n" not in str(e.value)


def test_read_points_and_project_layout(tmp_path):
    rec = peer_model(n_images=3, n_points=12)
    write_peer(rec, tmp_path / "sparse" / "0")
    cloud = read_points(tmp_path)  # the project folder: sparse/0 is found
    assert len(cloud) == 12 and cloud.rgb.dtype == np.uint8
    shutil.rmtree(tmp_path / "sparse")


def test_point_cloud_ply_round_trip(tmp_path):
    from camsmooth.io.points import PointCloud, read_ply, write_ply

    rng = np.random.default_rng(0)
    cloud = PointCloud(rng.normal(size=(50, 3)), rng.integers(0, 256, (50, 3)))
    write_ply(cloud, tmp_path / "p.ply")
    back = read_ply(tmp_path / "p.ply")
    np.testing.assert_allclose(back.xyz, cloud.xyz, atol=1e-12)
    np.testing.assert_array_equal(back.rgb, cloud.rgb)
    assert repr(back) == "PointCloud(50 points)" and len(back.select(back.xyz[:, 0] > 0)) == int(
        (cloud.xyz[:, 0] > 0).sum())
    with pytest.raises(InputError, match="no such file"):
        read_ply(tmp_path / "missing.ply")
    with pytest.raises(CamsmoothError, match="colours must have shape"):
        PointCloud(np.zeros((3, 3)), np.zeros((2, 3)))


def test_legacy_layout_and_missing_points_file(tmp_path):
    """Models from COLMAP 3 have no rigs/frames files; a model may lack points3D."""
    rec = peer_model(n_images=5, n_points=30, cameras=2, seed=8)
    write_peer(rec, tmp_path / "new")
    write_peer(rec, tmp_path / "old")
    (tmp_path / "old" / "rigs.bin").unlink()
    (tmp_path / "old" / "frames.bin").unlink()
    new, old = read_colmap(tmp_path / "new"), read_colmap(tmp_path / "old")
    assert old.names == new.names and old.cameras == new.cameras
    np.testing.assert_allclose(old.positions, new.positions, atol=1e-12)
    assert_matches_peer(old, rec)
    (tmp_path / "old" / "points3D.bin").unlink()
    bare = read_colmap(tmp_path / "old")
    assert len(bare.points) == 0 and len(bare) == 5


# -- the scene points: a typed attribute, not metadata ---------------------------------------


def _peer_cloud(rec: pycolmap.Reconstruction) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """point3D_id -> (xyz, rgb) as pycolmap holds them."""
    return {int(pid): (np.asarray(p.xyz), np.asarray(p.color)) for pid, p in rec.points3D.items()}


def test_read_colmap_gives_points_as_an_attribute_and_json_metadata(tmp_path):
    import json

    rec = peer_model(n_images=5, n_points=25, seed=11)
    write_peer(rec, tmp_path / "m")
    traj = read_colmap(tmp_path / "m")
    assert isinstance(traj.points, camsmooth.PointCloud)
    peer = _peer_cloud(rec)
    assert sorted(traj.points.ids.tolist()) == sorted(peer)
    for k, pid in enumerate(traj.points.ids):
        np.testing.assert_array_equal(traj.points.xyz[k], peer[int(pid)][0])
        np.testing.assert_array_equal(traj.points.rgb[k], peer[int(pid)][1])
    assert "points" not in traj.metadata and traj.import_report.num_points3D == 25
    assert json.loads(json.dumps(traj.metadata)) == traj.metadata  # plain JSON values only
    bare = read_colmap(tmp_path / "m", points=False)
    assert bare.points is None and "num_points3D" not in bare.metadata


def test_points_travel_with_select_replace_rebased_and_trusted():
    cloud = PointCloud(np.arange(12.0).reshape(4, 3), ids=[7, 8, 9, 10])
    traj = Trajectory(np.arange(6) + 2.0, np.tile([1.0, 0, 0, 0], (6, 1)), np.zeros((6, 3)),
                      points=cloud)
    assert traj.select([1, 3]).points is cloud  # the scene, not per pose: kept whole
    assert traj.select(np.arange(6) > 2).points is cloud
    assert traj.replace(positions=np.ones((6, 3))).points is cloud
    assert traj.replace(points=None).points is None
    moved = traj.rebased()
    assert moved.times[0] == 0.0 and moved.points is cloud
    fast = Trajectory._trusted(np.arange(3.0), np.tile([1.0, 0, 0, 0], (3, 1)), np.zeros((3, 3)),
                               points=cloud)
    assert fast.points is cloud and fast.replace(times=fast.times + 1).points is cloud
    assert Trajectory._trusted(np.arange(3.0), np.tile([1.0, 0, 0, 0], (3, 1)),
                               np.zeros((3, 3))).points is None
    with pytest.raises(CamsmoothError, match="points must be a PointCloud"):
        Trajectory([0.0], [[1.0, 0, 0, 0]], [[0.0, 0, 0]], points=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="PointCloud"):
        Trajectory._trusted(np.arange(1.0), np.array([[1.0, 0, 0, 0]]), np.zeros((1, 3)),
                            points=np.zeros((3, 3)))


def test_write_colmap_writes_the_trajectory_points(tmp_path):
    rng = np.random.default_rng(4)
    xyz, rgb = rng.normal(size=(30, 3)), rng.integers(0, 256, (30, 3)).astype(np.uint8)
    traj = _random_traj(4, seed=6).replace(points=PointCloud(xyz, rgb))
    write_colmap(traj, tmp_path / "with")
    got = _peer_cloud(pycolmap.Reconstruction(str(tmp_path / "with")))
    order = np.lexsort(xyz.T)
    back_xyz = np.array([v[0] for v in got.values()])
    back_rgb = np.array([v[1] for v in got.values()])
    back = np.lexsort(back_xyz.T)
    np.testing.assert_array_equal(back_xyz[back], xyz[order])
    np.testing.assert_array_equal(back_rgb[back], rgb[order])
    write_colmap(traj.replace(points=None), tmp_path / "without")
    assert pycolmap.Reconstruction(str(tmp_path / "without")).num_points3D() == 0


def test_point_cloud_is_one_class_from_every_import():
    from camsmooth.io import points as io_points
    from camsmooth.trajectory import PointCloud as model_cloud

    assert io_points.PointCloud is model_cloud is camsmooth.PointCloud is PointCloud


# -- the import report -------------------------------------------------------------------------


def _peer_counts(rec: pycolmap.Reconstruction, camera_id: int) -> tuple[int, list[str], int]:
    """``(images, unregistered names of camera_id, images of other cameras)``, by pycolmap."""
    ims = list(rec.images.values())
    unregistered = sorted(im.name for im in ims if im.camera_id == camera_id and not im.has_pose)
    return len(ims), unregistered, sum(im.camera_id != camera_id for im in ims)


def test_import_report_counts_unregistered_images_against_the_model(tmp_path):
    from camsmooth.io.colmap import ImportReport, import_report

    rec = peer_model(n_images=12, n_points=30, seed=5)
    for frame_id in (2, 5, 9, 11, 12):  # (pycolmap does not write unregistered images)
        rec.deregister_frame(frame_id)
    total, unregistered, other = _peer_counts(rec, 1)
    assert (total, len(unregistered), other) == (12, 5, 0)

    traj = from_reconstruction(rec)
    report = import_report(traj)
    assert isinstance(report, ImportReport)
    assert report.num_images == total and report.num_imported == len(traj) == rec.num_reg_images() == 7
    assert list(report.skipped_unregistered_names) == unregistered
    assert report.skipped_unregistered == 5 and report.skipped_other_sensors == 0
    assert (report.order, report.fps, report.num_cameras) == ("name", 30.0, 1)
    with pytest.raises(AttributeError):
        report.num_imported = 0  # frozen
    # the report is the trajectory's own typed field; the metadata says only where it came from
    assert traj.import_report is report
    assert traj.metadata == {"format": "colmap", "camera_ids": [1] * 7}
    ids = {im.name: int(i) for i, im in rec.images.items()}
    assert traj.image_ids == tuple(ids[name] for name in traj.names)
    # one line for what was imported, one for what was skipped and why
    first, second = report.summary().splitlines()
    assert first.startswith("imported 7 of 12 images from the COLMAP reconstruction (ordered by name")
    assert second == f"skipped 5 unregistered (no pose: {', '.join(unregistered[:3])} and 2 more)"
    # it travels with the trajectory (select, camsmooth JSON) and counts the model as read
    assert import_report(traj.select(slice(0, 3))) == report
    camsmooth.write(traj, tmp_path / "t.json")
    assert import_report(camsmooth.read(tmp_path / "t.json")) == report
    assert camsmooth.read(tmp_path / "t.json").image_ids == traj.image_ids
    assert traj.select([0, 4]).image_ids == (traj.image_ids[0], traj.image_ids[4])


def test_import_report_of_a_model_on_disk_counts_other_rig_sensors(tmp_path):
    from camsmooth.io.colmap import import_report

    rec = _rig_model()
    rec.write(str(tmp_path))
    total, unregistered, other = _peer_counts(rec, 1)
    traj = read_colmap(tmp_path)
    report = import_report(traj)
    assert (report.num_images, report.num_imported) == (total, total - other) == (8, 4)
    assert report.skipped_other_sensors == other and report.skipped_unregistered_names == ()
    assert (report.layout, report.source) == ("binary", str(tmp_path))
    assert report.num_points3D == rec.num_points3D() == 0
    assert traj.metadata == {"format": "colmap", "camera_ids": [1] * 4, "source": str(tmp_path),
                             "layout": "binary"}
    # a camsmooth JSON file keeps the report as the keys of its metadata, and gives it back
    camsmooth.write(traj, tmp_path / "t.json")
    record = json.loads((tmp_path / "t.json").read_text())["metadata"]
    assert list(record)[:12] == [
        "format", "order", "num_images", "num_imported", "skipped_unregistered",
        "skipped_unregistered_names", "skipped_other_sensors", "num_cameras", "fps", "source",
        "layout", "num_points3D"]
    assert record["image_ids"] == list(traj.image_ids) and record["camera_ids"] == [1] * 4
    back = camsmooth.read(tmp_path / "t.json")
    assert back.import_report == report and back.metadata == traj.metadata
    lines = report.summary().splitlines()
    assert lines[0] == ("imported 4 of 8 images from the binary COLMAP model "
                        "(ordered by name, 1 camera, 0 3D points)")
    assert lines[1] == "skipped 4 of other rig sensors (not the camera read)"
    bare = import_report(read_colmap(tmp_path, points=False))
    assert bare.num_points3D is None and "num_points3D" not in bare.to_dict()


def test_import_report_of_a_reconstruction_in_memory_and_of_other_inputs():
    from camsmooth.io.colmap import import_report

    rec = peer_model(n_images=4, n_points=0)
    rec.deregister_frame(3)
    report = import_report(from_reconstruction(rec, time_from_name=True))
    assert (report.num_images, report.num_imported) == (4, 3)
    assert report.skipped_unregistered_names == ("img002.png",)
    assert report.source is None and report.layout is None and report.fps is None
    assert report.order == "time_from_name"
    assert report.summary().startswith("imported 3 of 4 images from the COLMAP reconstruction")
    other = Trajectory(np.arange(3.0), np.tile([1.0, 0, 0, 0], (3, 1)), np.zeros((3, 3)))
    assert import_report(other) is None
