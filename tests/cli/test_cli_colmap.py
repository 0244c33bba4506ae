"""``camsmooth fit`` with COLMAP input and fly-through outputs, through the command line.

Known truth comes from ``camsmooth synth`` (its sparse/0 holds the noisy poses of
noisy.tum) and from pycolmap reading what was written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pycolmap
import pytest
from scipy.spatial.transform import Rotation

import camsmooth
from camsmooth.cli.main import main
from camsmooth.flythrough.horizon import estimate_up, roll_angles
from camsmooth.io.nerfstudio import write_transforms


def run(*args) -> int:
    return main([str(a) for a in args])


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("scene") / "orbit"
    assert run("synth", "orbit", "-o", out, "--fps", "10", "--duration", "3", "--points",
               "200") == 0
    return out


def test_keys_pass_through_the_model_poses(scene, tmp_path):
    out = tmp_path / "path.tum"
    assert run("fit", scene / "sparse/0", "-o", out, "--input-fps", "10", "-q") == 0
    got, truth = camsmooth.read(out), camsmooth.read(scene / "noisy.tum")
    np.testing.assert_allclose(got.times, truth.times, atol=1e-12)
    np.testing.assert_allclose(got.positions, truth.positions, atol=1e-9)
    dots = np.abs(np.sum(got.quaternions * truth.quaternions, axis=1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-12)


def test_fit_says_what_it_imported_from_a_model(scene, tmp_path, capsys):
    assert run("fit", scene / "sparse/0", "-o", tmp_path / "p.tum", "--input-fps", "10") == 0
    n = len(camsmooth.read(scene / "noisy.tum"))
    err = capsys.readouterr().err
    assert f"imported {n} of {n} images from the binary COLMAP model" in err, err


def test_tour_orders_shuffled_names(scene, tmp_path):
    rec = pycolmap.Reconstruction(str(scene / "sparse/0"))
    truth = [im.name for im in sorted(rec.images.values(), key=lambda im: im.name)]
    rng = np.random.default_rng(0)
    new = {n: f"photo_{k:03d}.jpg" for n, k in zip(truth, rng.permutation(len(truth)),
                                                    strict=True)}
    for im in rec.images.values():
        im.name = new[im.name]
    (tmp_path / "m").mkdir()
    rec.write(str(tmp_path / "m"))
    out = tmp_path / "tour.tum"
    assert run("fit", tmp_path / "m", "--order", "tour", "-o", out, "-q") == 0
    got = camsmooth.read(out)
    want = camsmooth.read(scene / "noisy.tum").positions
    if np.linalg.norm(got.positions[0] - want[0]) > np.linalg.norm(got.positions[0] - want[-1]):
        want = want[::-1]
    np.testing.assert_allclose(got.positions, want, atol=1e-9)


def test_level_horizon_fov_resolution_and_colmap_output(scene, tmp_path):
    out = tmp_path / "model"
    assert run("fit", scene / "sparse/0", "--format", "colmap", "-o", out, "--frames", "25",
               "--level-horizon", "--fov", "60", "--resolution", "1280x720", "-q") == 0
    rec = pycolmap.Reconstruction(str(out))
    assert rec.num_reg_images() == 25 and rec.num_points3D() == 200
    cam = rec.cameras[1]
    assert (cam.model.name, cam.width, cam.height) == ("PINHOLE", 1280, 720)
    assert cam.focal_length_y == pytest.approx(360 / np.tan(np.radians(30)))
    traj = camsmooth.read(out)
    up = estimate_up(camsmooth.read(scene / "sparse/0").quaternions)
    assert np.abs(roll_angles(traj.quaternions, up)).max() < 1e-9
    txt = tmp_path / "txt"
    assert run("fit", scene / "sparse/0", "--format", "colmap", "-o", txt, "--colmap-text",
               "--colmap-points", "none", "-q") == 0
    assert (txt / "images.txt").is_file()
    assert pycolmap.Reconstruction(str(txt)).num_points3D() == 0


def test_a_camera_path_in_the_colmap_world_is_warned_about(scene, tmp_path, capsys):
    assert run("fit", scene / "sparse/0", "-o", tmp_path / "camera_path.json", "--input-fps", "10") == 0
    warned = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert len(warned) == 1
    assert "camsmooth: warning: camera_path.json in the COLMAP model's own world" in warned[0]
    assert "--dataparser-transforms" in warned[0]
    # from a TUM file there is no COLMAP world to speak of: no warning
    assert run("fit", scene / "noisy.tum", "-o", tmp_path / "camera_path_tum.json", "--fov", "60",
               "--resolution", "640x480", "-q") == 0
    assert "COLMAP model's own world" not in capsys.readouterr().err


def test_camera_path_through_the_nerfstudio_chain(scene, tmp_path):
    model = camsmooth.read(scene / "sparse/0", fps=10)
    write_transforms(model, tmp_path / "transforms.json")
    # a dataparser transform as nerfstudio >= 0.3 stores it (from the COLMAP world)
    D = np.hstack([Rotation.from_euler("xyz", [10, -20, 30], degrees=True).as_matrix(),
                   [[0.5], [-1.0], [2.0]]])
    (tmp_path / "dp.json").write_text(json.dumps({"transform": D.tolist(), "scale": 0.3}))
    out = tmp_path / "camera_path.json"
    assert run("fit", scene / "sparse/0", "-o", out, "--input-fps", "10", "--dataparser-transforms",
               tmp_path / "dp.json", "-q") == 0
    d = json.loads(out.read_text())
    c2w = np.array([f["camera_to_world"] for f in d["camera_path"]]).reshape(-1, 4, 4)
    R = model.rotation_matrices()
    np.testing.assert_allclose(c2w[:, :3, :3], D[:, :3] @ R @ np.diag([1, -1, -1]), atol=1e-9)
    np.testing.assert_allclose(c2w[:, :3, 3], 0.3 * (model.positions @ D[:, :3].T + D[:, 3]),
                               atol=1e-9)
    assert d["fps"] == pytest.approx(10.0) and len(d["camera_path"]) == len(model)


def test_transforms_output_and_input(scene, tmp_path):
    out = tmp_path / "transforms.json"
    assert run("fit", scene / "sparse/0", "-o", out, "--input-fps", "10", "-q") == 0
    back = tmp_path / "back.tum"
    assert run("fit", out, "-o", back, "--input-fps", "10", "-q") == 0
    np.testing.assert_allclose(camsmooth.read(back).positions,
                               camsmooth.read(scene / "noisy.tum").positions, atol=1e-9)


@pytest.mark.parametrize("case", ["not_model", "truncated", "ns_option", "order_tum",
                                  "fov_no_cam"])
def test_bad_input_one_line(scene, tmp_path, capsys, case):
    out = tmp_path / "out.tum"
    if case == "not_model":
        (tmp_path / "empty").mkdir()
        args = ["fit", tmp_path / "empty", "-o", out]
        needle = str(tmp_path / "empty")
    elif case == "truncated":
        m = tmp_path / "m"
        m.mkdir()
        for f in (scene / "sparse/0").iterdir():
            (m / f.name).write_bytes(f.read_bytes())
        data = (m / "images.bin").read_bytes()
        (m / "images.bin").write_bytes(data[: len(data) // 3])
        args = ["fit", m, "-o", out]
        needle = str(m / "images.bin")
    elif case == "ns_option":
        args = ["fit", scene / "sparse/0", "-o", out, "--transforms", "t.json"]
        needle = "--transforms"
    elif case == "order_tum":
        args = ["fit", scene / "noisy.tum", "-o", out, "--order", "tour"]
        needle = "--order"
    else:
        args = ["fit", scene / "noisy.tum", "-o", tmp_path / "camera_path.json", "--fov", "50"]
        needle = "resolution"
    assert run(*args) == 1
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1 and "Traceback" not in err
    assert not out.exists() and not (tmp_path / "camera_path.json").exists()
