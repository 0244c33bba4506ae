"""Intrinsics files: OpenCV YAML written by cv2.FileStorage, JSON, COLMAP cameras.txt written
by pycolmap; bad files give one line naming the file."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from camsmooth.apriltag.intrinsics import read_intrinsics, write_intrinsics
from camsmooth.errors import CamsmoothError, InputError
from camsmooth.trajectory import Camera

K = np.array([[800.0, 0.0, 321.5], [0.0, 790.0, 239.25], [0.0, 0.0, 1.0]])
D = np.array([-0.21, 0.05, 0.001, -0.0005, 0.01])


def test_opencv_yaml_from_filestorage(tmp_path):
    p = tmp_path / "calib.yaml"
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.write("camera_matrix", K)
    fs.write("distortion_coefficients", D.reshape(1, -1))
    fs.release()
    cam = read_intrinsics(p)
    assert (cam.width, cam.height) == (640, 480)
    np.testing.assert_allclose(cam.K, K)
    np.testing.assert_allclose(cam.distortion, D)


def test_yaml_round_trip_and_filestorage_reads_ours(tmp_path):
    cam = Camera(1280, 720, 1000.0, 1001.0, 640.5, 360.25, "OPENCV", tuple(D))
    p = tmp_path / "intr.yaml"
    write_intrinsics(cam, p)
    assert read_intrinsics(p) == cam
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    np.testing.assert_allclose(fs.getNode("camera_matrix").mat(), cam.K)
    fs.release()


def test_yaml_without_size_uses_image_size(tmp_path):
    p = tmp_path / "k.yml"
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE)
    fs.write("K", K)
    fs.release()
    with pytest.raises(InputError, match="no image size"):
        read_intrinsics(p)
    cam = read_intrinsics(p, image_size=(640, 480))
    assert cam.width == 640 and cam.distortion == ()


def test_json_forms(tmp_path):
    p = tmp_path / "k.json"
    p.write_text(json.dumps({"camera_matrix": K.tolist(), "dist_coeffs": D.tolist(),
                             "width": 640, "height": 480}))
    cam = read_intrinsics(p)
    np.testing.assert_allclose(cam.K, K)
    c2 = Camera(100, 80, 90.0, 90.0, 50.0, 40.0)
    p2 = tmp_path / "cam.json"
    p2.write_text(json.dumps(c2.to_dict()))
    assert read_intrinsics(p2) == c2


@pytest.mark.parametrize("model,params", [
    ("SIMPLE_PINHOLE", [500.0, 320.0, 240.0]),
    ("PINHOLE", [500.0, 510.0, 320.0, 240.0]),
    ("SIMPLE_RADIAL", [500.0, 320.0, 240.0, -0.1]),
    ("RADIAL", [500.0, 320.0, 240.0, -0.1, 0.02]),
    ("OPENCV", [500.0, 510.0, 320.0, 240.0, -0.1, 0.02, 0.001, 0.002]),
])
def test_colmap_cameras_txt_from_pycolmap(tmp_path, model, params):
    pycolmap = pytest.importorskip("pycolmap")
    rec = pycolmap.Reconstruction()
    cam = pycolmap.Camera(model=model, width=640, height=480, params=params, camera_id=1)
    rec.add_camera(cam)
    rec.write_text(str(tmp_path))
    (tmp_path / "model" / "sparse" / "0").mkdir(parents=True)
    rec.write(str(tmp_path / "model" / "sparse" / "0"))
    got = read_intrinsics(tmp_path / "cameras.txt")
    # the binary file and a model folder (here in its sparse/0) give the same camera
    assert read_intrinsics(tmp_path / "model" / "sparse" / "0" / "cameras.bin") == got
    assert read_intrinsics(tmp_path / "model") == got
    assert (got.width, got.height) == (640, 480)
    np.testing.assert_allclose(got.K, cam.calibration_matrix(), rtol=1e-12)
    # the distortion means the same thing: undistorting a point agrees with COLMAP
    px = np.array([[600.0, 50.0], [30.0, 420.0]])
    ours = cv2.undistortPoints(px.reshape(-1, 1, 2), got.K,
                               np.array(got.distortion or [0, 0, 0, 0], float)).reshape(-1, 2)
    theirs = np.array(cam.cam_from_img(px))[:, :2]
    np.testing.assert_allclose(ours, theirs, atol=1e-6)


def _photonvision(intrinsics, dist, width, height, dist_key="distCoeffs"):
    """A calibration as PhotonVision exports it: JsonMat objects (rows, cols, type 6 =
    CV_64F, row-major data) and the resolution as floats."""
    def mat(rows, cols, data):
        return {"rows": rows, "cols": cols, "type": 6, "data": list(map(float, data))}

    return {"resolution": {"width": float(width), "height": float(height)},
            "cameraIntrinsics": mat(3, 3, intrinsics), dist_key: mat(1, len(dist), dist),
            "calobjectWarp": [0.0, 0.0], "observations": []}


def test_photonvision_calibration_json(tmp_path):
    K = [699.37, 0.0, 345.6, 0.0, 677.71, 207.12, 0.0, 0.0, 1.0]
    dist = [0.1438, -0.9851, -0.0181, 0.0110, 1.9833, 0.0, 0.0, 0.0]
    p = tmp_path / "photon_calibration_Microsoft_LifeCam_HD-3000_640x480.json"
    p.write_text(json.dumps(_photonvision(K, dist, 640, 480)))
    cam = read_intrinsics(p)
    assert (cam.width, cam.height) == (640, 480)
    np.testing.assert_array_equal(cam.K, np.array(K).reshape(3, 3))
    assert cam.distortion == tuple(dist)
    # PhotonVision 2020 files kept the five distortion numbers under "cameraExtrinsics"
    old = tmp_path / "lifecam640p.json"
    old.write_text(json.dumps(_photonvision(K, dist[:5], 640, 480, dist_key="cameraExtrinsics")))
    assert read_intrinsics(old).distortion == tuple(dist[:5])
    half = tmp_path / "half-pixel.json"
    half.write_text(json.dumps(_photonvision(K, dist, 640.5, 480)))
    with pytest.raises(InputError, match="not whole pixels"):
        read_intrinsics(half)


def test_a_truncated_cameras_bin_or_an_empty_folder_is_one_line(tmp_path):
    pycolmap = pytest.importorskip("pycolmap")
    rec = pycolmap.Reconstruction()
    rec.add_camera(pycolmap.Camera(model="PINHOLE", width=640, height=480,
                                   params=[500.0, 500.0, 320.0, 240.0], camera_id=1))
    rec.write(str(tmp_path))
    data = (tmp_path / "cameras.bin").read_bytes()
    (tmp_path / "cameras.bin").write_bytes(data[:-5])
    with pytest.raises(InputError, match="cameras.bin"):
        read_intrinsics(tmp_path / "cameras.bin")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no COLMAP cameras.bin or cameras.txt"):
        read_intrinsics(tmp_path / "empty")


@pytest.mark.parametrize("name,text,match", [
    ("c.txt", "1 FISHEYE 640 480 1 2 3 4\n", "not supported"),
    ("c.txt", "1 PINHOLE 640 480 1 2 3\n", "needs 4"),
    ("c.txt", "# only comments\n", "no camera"),
    ("c.json", "{", "invalid JSON"),
    ("c.json", '{"camera_matrix": [1, 2, 3], "width": 1, "height": 1}', "needs 9"),
    ("c.json", '{"width": 640}', "no camera matrix"),
    ("c.json", '{"K": [[1,0,0],[0,1,0],[0,0,1]], "width": 0, "height": 1}', "positive"),
    ("c.yaml", "%YAML:1.0\n---\ncamera_matrix: [ oops\n", "OpenCV YAML"),
])
def test_bad_intrinsics(tmp_path, name, text, match):
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(CamsmoothError, match=match) as exc:
        read_intrinsics(p)
    assert str(p) in str(exc.value) and "\n" not in str(exc.value)


def test_missing_intrinsics(tmp_path):
    with pytest.raises(InputError, match="no such"):
        read_intrinsics(tmp_path / "none.yaml")
