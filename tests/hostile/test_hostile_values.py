"""Silently wrong: inputs that camsmooth used to take without a word and get wrong.

Each was first reproduced here through the command line, then fixed: the input is read right
(a pipe read whole), written right (a stamp past int64 in TUM text), or refused with one line
naming the file and the line or key, a non-zero exit, and the user's files byte-identical.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest
from hostile_checks import refused

import camsmooth as cs
from camsmooth.cli.main import main

REPO = Path(__file__).resolve().parents[2]


def _tum_lines(n: int) -> list[str]:
    t0 = 1_400_000_000.0
    return [f"{t0 + 0.01 * i:.2f} {0.01 * i:.4f} {math.sin(i / 100):.6f} 0.5 0 0 "
            f"{math.sin(i / 400):.9f} {math.cos(i / 400):.9f}" for i in range(n)]


def _stamps(path: Path) -> list[str]:
    return [ln.split()[0] for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]


# -- a pipe is read once, whole --------------------------------------------------------------


@pytest.mark.parametrize("how", ["stdin", "process-substitution"])
def test_a_piped_input_is_read_whole(tmp_path, how):
    """2000 poses (150 KB, far past the 16 KiB the format is told from) through a pipe."""
    lines = _tum_lines(2000)
    src = tmp_path / "f.tum"
    src.write_text("\n".join(lines) + "\n")
    out = tmp_path / "o.tum"
    cmd = f"{sys.executable} -m camsmooth fit -q -o {out} "
    cmd += f"/dev/stdin < {src}" if how == "stdin" else f"<(cat {src})"
    if how == "stdin":
        cmd = f"cat {src} | {sys.executable} -m camsmooth fit -q -o {out} /dev/stdin"
    run = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTHONPATH": str(REPO)})
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""
    got = _stamps(out)
    assert len(got) == 2000
    assert [Decimal(s) for s in got] == [Decimal(ln.split()[0]) for ln in lines]


# -- eval --json is JSON ---------------------------------------------------------------------


def test_eval_json_writes_null_for_what_overflowed(tmp_path, capfd):
    """Stamps 1e-100 s apart: the accelerations overflow float64. Python's json would print
    ``Infinity`` (no JSON reader takes it); the report says null, and why, once."""
    f = tmp_path / "tiny.tum"
    f.write_text("".join(f"{(i + 1) * 1e-100!r} {math.sin(i):.6f} {math.cos(i):.6f} 0 0 0 0 1\n"
                         for i in range(30)))
    report = tmp_path / "report.json"
    assert main(["eval", str(f), "--reference", str(f), "--json", "-o", str(report)]) == 0
    cap = capfd.readouterr()

    def no_constants(name: str) -> None:
        raise AssertionError(f"{name} is not JSON")

    for text in (cap.out, report.read_text()):
        d = json.loads(text, parse_constant=no_constants)
        assert d["smoothness"]["estimate"]["acceleration_rms_m_s2"] is None
        assert d["ape"]["translation"]["rmse"] == 0.0  # what is finite stays a number
    said = [ln for ln in cap.err.splitlines() if "written as null" in ln]
    assert len(said) == 1 and "smoothness.estimate.acceleration_rms_m_s2" in said[0], cap.err


# -- integer ranges --------------------------------------------------------------------------


def _camsmooth_json(path: Path, **top) -> Path:
    doc = {"format": "camsmooth-trajectory", "version": 1, "cameras": [],
           "poses": [{"t": 0.1 * i, "q": [1, 0, 0, 0], "p": [0.1 * i, 0, 0]} for i in range(10)],
           "metadata": {}}
    doc.update(top)
    path.write_text(json.dumps(doc))
    return path


def test_a_stamp_past_int64_nanoseconds_never_wraps(tmp_path, capfd):
    """Origin 2^63 - 1 ns, poses 0.1 s apart: TUM text has no int64 limit and gets the exact
    stamps; EuRoC's integer nanoseconds would wrap negative, and are refused."""
    src = _camsmooth_json(tmp_path / "o.json", time_origin={"nanoseconds": 2**63 - 1})
    assert main(["fit", str(src), "-o", str(tmp_path / "o.tum"), "-q"]) == 0
    want = [Decimal(2**63 - 1 + i * 100_000_000) / 10**9 for i in range(10)]
    assert [Decimal(s) for s in _stamps(tmp_path / "o.tum")] == want
    (tmp_path / "o.tum").unlink()
    refused(capfd, ["fit", str(src), "-o", str(tmp_path / "o.csv")], tmp_path,
             "9223372037754775807 ns", "outside the int64 range")


# -- COLMAP images.txt without its 2D points lines -------------------------------------------


def _colmap_text(folder: Path, n: int) -> Path:
    pycolmap = pytest.importorskip("pycolmap")
    folder.mkdir(parents=True)
    rec = pycolmap.Reconstruction()
    rec.add_camera_with_trivial_rig(pycolmap.Camera.create_from_model_name(1, "PINHOLE", 500.0, 640, 480))
    for i in range(1, n + 1):
        pose = pycolmap.Rigid3d(pycolmap.Rotation3d(np.array([0.0, 0.0, 0.0, 1.0])),
                                np.array([-1.0 * i, 0.0, 1.0]))  # whole metres: a record parses as points
        rec.add_image_with_trivial_frame(pycolmap.Image(image_id=i, name=f"{i:04d}.png", camera_id=1), pose)
    rec.write_text(str(folder))
    return folder


@pytest.mark.parametrize("layout", ["colmap 3.11", "colmap 3.12"])
def test_images_txt_without_points_lines_isrefused(tmp_path, capfd, layout):
    """COLMAP before 3.12 writes no rigs.txt / frames.txt (nothing else then names the images,
    and pycolmap read 4 of 8 images without a word); 3.12 and later write them."""
    model = _colmap_text(tmp_path / "sparse", 8)
    if layout == "colmap 3.11":
        (model / "rigs.txt").unlink()
        (model / "frames.txt").unlink()
    assert len(cs.read(model)) == 8  # as pycolmap wrote it: a record, then its (empty) points line
    images = model / "images.txt"
    lines = images.read_text().splitlines()
    images.write_text("\n".join(ln for ln in lines if ln.strip()) + "\n")  # the empty lines gone
    records = [i + 1 for i, ln in enumerate(images.read_text().splitlines()) if not ln.startswith("#")]
    assert len(records) == 8
    refused(capfd, ["fit", str(model), "-o", str(tmp_path / "o.tum")], tmp_path,
             f"images.txt:{records[1]}: an image record where the 2D points line of image 1 "
             f"(line {records[0]}) belongs")


# -- values that used to be taken as something else ------------------------------------------


@pytest.mark.parametrize("index", [-1, True, 2, 0.0])
def test_a_camera_index_that_is_not_one_isrefused(tmp_path, capfd, index):
    cam = {"width": 640, "height": 480, "fx": 500.0, "fy": 500.0, "cx": 320.0, "cy": 240.0,
           "model": "PINHOLE", "distortion": []}
    src = _camsmooth_json(tmp_path / "c.json", cameras=[cam, {**cam, "fx": 900.0}])
    doc = json.loads(src.read_text())
    for p in doc["poses"]:
        p["camera"] = 0
    doc["poses"][3]["camera"] = index
    src.write_text(json.dumps(doc))
    refused(capfd, ["fit", str(src), "-o", str(tmp_path / "o.tum")], tmp_path,
             f"c.json: poses[3].camera: {index!r} is not the index of one of its 2 cameras")


@pytest.mark.parametrize("version", [999, 0, "1", True])
def test_a_json_version_it_cannot_read_isrefused(tmp_path, capfd, version):
    src = _camsmooth_json(tmp_path / "v.json", version=version)
    refused(capfd, ["fit", str(src), "-o", str(tmp_path / "o.tum")], tmp_path,
             f"v.json: 'version' is {version!r}; this camsmooth reads version 1")


def _transforms(path: Path, model: str) -> Path:
    """transforms.json as nerfstudio writes an equirectangular (360) capture."""
    frames = []
    for i in range(5):
        c2w = np.eye(4)
        c2w[0, 3] = 0.1 * i
        frames.append({"file_path": f"images/frame_{i + 1:05d}.jpg", "transform_matrix": c2w.tolist()})
    path.write_text(json.dumps({"camera_model": model, "fl_x": 1024.0, "fl_y": 1024.0, "cx": 1024.0,
                                "cy": 512.0, "w": 2048, "h": 1024, "frames": frames}, indent=4))
    return path


@pytest.mark.parametrize("model", ["EQUIRECTANGULAR", "VR180_L", "FISHEYE624"])
def test_a_camera_that_is_no_pinhole_isrefused(tmp_path, capfd, model):
    src = _transforms(tmp_path / "transforms.json", model)
    refused(capfd, ["fit", str(src), "-o", str(tmp_path / "o.tum")], tmp_path,
             f"transforms.json: frame 0: 'camera_model' is '{model}', not a camera camsmooth models")


def test_a_pinhole_transforms_still_reads(tmp_path):
    assert len(cs.read(_transforms(tmp_path / "transforms.json", "OPENCV"))) == 5


def test_an_equirectangular_camera_path_isrefused(tmp_path, capfd):
    """ns-render's camera_path.json for a 360 render: 'fov' is no pinhole's field of view."""
    path = [{"camera_to_world": np.eye(4).ravel().tolist(), "fov": 50.0, "aspect": 2.0}] * 3
    src = tmp_path / "camera_path.json"
    src.write_text(json.dumps({"camera_type": "equirectangular", "render_height": 1024,
                               "render_width": 2048, "camera_path": path, "fps": 30, "seconds": 0.1}))
    refused(capfd, ["fit", str(src), "-o", str(tmp_path / "o.tum")], tmp_path,
             "camera_path.json: 'camera_type' is 'equirectangular'")


def test_a_colmap_equirectangular_camera_isrefused(tmp_path, capfd):
    pycolmap = pytest.importorskip("pycolmap")
    if "EQUIRECTANGULAR" not in pycolmap.CameraModelId.__members__:
        pytest.skip("this pycolmap has no EQUIRECTANGULAR model")
    model = _colmap_text(tmp_path / "sparse", 3)
    cams = model / "cameras.txt"
    cams.write_text("".join(ln if ln.startswith("#") else "1 EQUIRECTANGULAR 640 480 640 480\n"
                            for ln in cams.read_text().splitlines(keepends=True)))
    refused(capfd, ["fit", str(model), "-o", str(tmp_path / "o.tum")], tmp_path,
             "camera 1: model EQUIRECTANGULAR has no focal length")


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_elevation_must_be_a_number(tmp_path, capfd, value):
    src = tmp_path / "p.tum"
    src.write_text("\n".join(_tum_lines(20)) + "\n")
    refused(capfd, ["preview", str(src), "-o", str(tmp_path / "p.png"), f"--elevation={value}"], tmp_path,
             "argument --elevation: expected a finite number")


def test_the_api_never_writes_a_nan_literal_into_json(tmp_path):
    traj = cs.Trajectory([0.0, 1.0], [[1, 0, 0, 0]] * 2, [[0, 0, 0], [1, 0, 0]],
                         metadata={"fps": float("nan"), "note": "x"})
    with pytest.raises(cs.CamsmoothError, match=r"o.json: metadata.fps is NaN or infinite"):
        cs.write(traj, tmp_path / "o.json")
    assert not any(tmp_path.iterdir())
    with pytest.raises(cs.CamsmoothError, match="elevation_deg"):
        from camsmooth.preview import preview

        preview(traj, tmp_path / "p.png", elevation_deg=float("nan"))
