"""Reads from outside: image names in a dataset's own files never reach outside its folder.

`camsmooth preview PATH -o scene.rrd` embeds the input images the poses name. The names come
from the file (transforms.json ``file_path``, an ``ns-export cameras`` list, a COLMAP model's
image names), so a file with ``../`` or an absolute path would copy a planted photo, or any
file the user can read, into the recording. Each case goes through the command line: one line
on stderr, a non-zero exit, no recording, every file in the folder byte-identical; the
explicit ``--allow-outside`` reads them, and names inside the dataset are read as before.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hostile_checks import refused

from camsmooth.cli.main import main

pytest.importorskip("rerun")

# a 1x1 PNG: the recording embeds the bytes as they are, nothing decodes them
PNG = bytes.fromhex("89504e470d0a1a0a0000000d4948445200000001000000010806000000"
                    "1f15c4890000000d49444154789c6300010000050001" "0d0a2db40000000049454e44ae426082")
PLANTED = PNG + b"planted photo"  # a file outside the dataset, told apart by its bytes


def _c2w(i: int) -> list[list[float]]:
    """OpenGL camera_to_world of frame ``i``: a camera sliding along x, as nerfstudio stores it."""
    m = np.eye(4)
    m[0, 3] = 0.1 * i
    m[2, 3] = 1.0
    return m.tolist()


def _dataset(root: Path, names: list[str]) -> Path:
    """``root/scene``: images/frame_0000N.png and a transforms.json as ns-process-data writes it
    (shared OPENCV intrinsics at the top level, ``file_path`` per frame), naming ``names``;
    and ``root/planted.png`` beside the dataset, outside it."""
    scene = root / "scene"
    (scene / "images").mkdir(parents=True)
    for i in range(len(names)):
        (scene / "images" / f"frame_{i + 1:05d}.png").write_bytes(PNG)
    (root / "planted.png").write_bytes(PLANTED)
    doc = {"w": 64, "h": 48, "fl_x": 50.0, "fl_y": 50.0, "cx": 32.0, "cy": 24.0, "k1": 0.0, "k2": 0.0,
           "p1": 0.0, "p2": 0.0, "camera_model": "OPENCV",
           "frames": [{"file_path": n, "transform_matrix": _c2w(i), "colmap_im_id": i + 1}
                      for i, n in enumerate(names)],
           "applied_transform": [[0.0, 1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [-0.0, -0.0, -1.0, -0.0]]}
    (scene / "transforms.json").write_text(json.dumps(doc, indent=4))
    return scene


def _embedded(rrd: Path) -> list[bytes]:
    """The image bytes a recording holds (rerun's own reader)."""
    from rerun.chunk import RrdReader

    blobs = []
    for c in RrdReader(rrd).stream().to_chunks():
        if c.entity_path.endswith("/image"):
            for v in c.to_record_batch().to_pydict().get("EncodedImage:blob", []):
                blobs.extend(bytes(b) for b in v)
    return blobs


NAMES = ["images/frame_00001.png", "images/frame_00002.png", "images/frame_00003.png"]


def test_images_inside_the_dataset_are_embedded(tmp_path, capfd):
    scene = _dataset(tmp_path, NAMES)
    out = tmp_path / "scene.rrd"
    assert main(["preview", str(scene / "transforms.json"), "-o", str(out)]) == 0
    assert "3 images" in capfd.readouterr().out
    assert _embedded(out) == [PNG] * 3


@pytest.mark.parametrize("bad", ["../planted.png", "images/../../planted.png", "ABSOLUTE"])
def test_transforms_file_path_outside_isrefused(tmp_path, capfd, bad):
    bad = str(tmp_path / "planted.png") if bad == "ABSOLUTE" else bad
    scene = _dataset(tmp_path, [NAMES[0], bad, NAMES[2]])
    refused(capfd, ["preview", str(scene / "transforms.json"), "-o", str(tmp_path / "scene.rrd")],
             tmp_path, "transforms.json: image name", "outside the dataset folder", "--allow-outside")


def test_a_system_file_is_never_opened_as_an_image(tmp_path, capfd):
    scene = _dataset(tmp_path, [NAMES[0], "/etc/hostname", NAMES[2]])
    refused(capfd, ["preview", str(scene / "transforms.json"), "-o", str(tmp_path / "scene.rrd")],
             tmp_path, "'/etc/hostname'", "absolute")


def test_allow_outside_reads_them(tmp_path, capfd):
    scene = _dataset(tmp_path, [NAMES[0], "../planted.png", NAMES[2]])
    out = tmp_path / "scene.rrd"
    assert main(["preview", str(scene / "transforms.json"), "-o", str(out), "--allow-outside"]) == 0
    assert sorted(_embedded(out)) == sorted([PNG, PLANTED, PNG])


def test_ns_export_camera_list_outside_isrefused(tmp_path, capfd):
    """``ns-export cameras`` writes a list of ``{file_path, transform}`` (3x4)."""
    scene = _dataset(tmp_path, NAMES)
    cams = [{"file_path": n, "transform": _c2w(i)[:3]}
            for i, n in enumerate(["frame_00001.png", "../../planted.png", "frame_00003.png"])]
    (scene / "transforms_train.json").write_text(json.dumps(cams, indent=4))
    refused(capfd, ["preview", str(scene / "transforms_train.json"), "-o", str(tmp_path / "scene.rrd")],
             tmp_path, "transforms_train.json: image name '../../planted.png'")


@pytest.mark.parametrize("ext", ["txt", "bin"])
def test_colmap_image_names_outside_arerefused(tmp_path, capfd, ext):
    """A COLMAP model written by pycolmap (text and binary), one image named ``../../planted.png``
    (from ``project/sparse/0`` that is the project's parent)."""
    pycolmap = pytest.importorskip("pycolmap")
    project = tmp_path / "project"
    model = project / "sparse" / "0"
    model.mkdir(parents=True)
    (project / "images").mkdir()
    rec = pycolmap.Reconstruction()
    rec.add_camera_with_trivial_rig(pycolmap.Camera.create_from_model_name(1, "PINHOLE", 50.0, 64, 48))
    (project / "images" / "a.png").write_bytes(PNG)
    (project / "images" / "c.png").write_bytes(PNG)
    for i, name in enumerate(["a.png", "../../planted.png", "c.png"], start=1):
        pose = pycolmap.Rigid3d(pycolmap.Rotation3d(np.array([0.0, 0.0, 0.0, 1.0])),  # xyzw
                                np.array([-0.1 * i, 0.0, 1.0]))
        rec.add_image_with_trivial_frame(pycolmap.Image(image_id=i, name=name, camera_id=1), pose)
    (tmp_path / "planted.png").write_bytes(PLANTED)
    if ext == "txt":
        rec.write_text(str(model))
    else:
        rec.write_binary(str(model))
    assert (model / f"images.{ext}").is_file()
    refused(capfd, ["preview", str(model), "-o", str(tmp_path / "scene.rrd")], tmp_path,
             "image name '../../planted.png'", "outside the dataset folder")
