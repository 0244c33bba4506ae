"""Malformed values in COLMAP models: one line naming the file, the image and what is wrong,
through the command line (no traceback, exit 1, nothing written); never a silent bad pose.

Models are written by pycolmap, then single fields are changed in the files as they lie on
disk (binary offsets from COLMAP's layout, text fields by position), so the checks see what a
corrupt or hand-made file holds before pycolmap normalises anything. Also: the memory-lean
reading of images.bin gives what pycolmap's own reading gives."""

from __future__ import annotations

import struct
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pycolmap
import pytest
from scipy.spatial.transform import Rotation

import camsmooth as cs
from camsmooth import InputError
from camsmooth.cli.main import main
from camsmooth.io.colmap import binary, model, points3d

NAN, INF = float("nan"), float("inf")
# (layout, pose file): with frames, pycolmap takes poses from frames.*; COLMAP 3 models (no
# rigs/frames files) keep them in images.*
LAYOUTS = {"bin": "frames.bin", "txt": "frames.txt", "bin-legacy": "images.bin",
           "txt-legacy": "images.txt"}


def write_model(folder: Path, layout: str, n: int = 4, seed: int = 0) -> Path:
    """``n`` images ``img{i}.png`` (id i + 1, camera 1) with random poses, a few points."""
    rng = np.random.default_rng(seed)
    rec = pycolmap.Reconstruction()
    rec.add_camera_with_trivial_rig(pycolmap.Camera(camera_id=1, model="PINHOLE", width=64,
                                                    height=48, params=[50, 50, 32, 24]))
    for i in range(n):
        im = pycolmap.Image(name=f"img{i}.png", keypoints=rng.uniform(0, 40, size=(3, 2)),
                            camera_id=1, image_id=i + 1)
        pose = pycolmap.Rigid3d(pycolmap.Rotation3d(Rotation.random(random_state=rng).as_quat()),
                                rng.normal(size=3))
        rec.add_image_with_trivial_frame(im, pose)
    for j in range(3):
        track = pycolmap.Track([pycolmap.TrackElement(i + 1, j) for i in range(n)])
        rec.add_point3D(rng.normal(size=3), track, np.array([1, 2, 3], dtype=np.uint8))
    folder.mkdir(parents=True)
    text = layout.startswith("txt")
    (rec.write_text if text else rec.write)(str(folder))
    if layout.endswith("legacy"):
        ext = ".txt" if text else ".bin"
        (folder / f"rigs{ext}").unlink()
        (folder / f"frames{ext}").unlink()
    return folder


def _image_record(buf: bytes, name: str) -> int:
    """Offset of the images.bin record of ``name``: 64 bytes of id, pose and camera before it."""
    at = buf.find(name.encode() + b"\0")
    assert at > 0
    return at - 64


def _frame_record(buf: bytes, image_id: int) -> int:
    """Offset of the frames.bin record holding ``image_id`` (trivial frames: 84 bytes each)."""
    n = struct.unpack_from("<Q", buf, 0)[0]
    assert len(buf) == 8 + 84 * n
    for k in range(n):
        if struct.unpack_from("<Q", buf, 8 + 84 * k + 76)[0] == image_id:
            return 8 + 84 * k
    raise AssertionError(image_id)


def _edit_text_line(path: Path, match, edit) -> None:
    """Replace the fields of the first record line ``match(fields)`` picks by ``edit(fields)``."""
    lines = path.read_bytes().split(b"\n")
    for k, line in enumerate(lines):
        f = line.split()
        if f and not line.startswith(b"#") and match(f):
            lines[k] = b" ".join(edit(f))
            path.write_bytes(b"\n".join(lines))
            return
    raise AssertionError(path)


def set_pose(folder: Path, layout: str, image_id: int, q=None, t=None) -> None:
    """Write ``q`` (wxyz) and/or ``t`` into the record pycolmap takes image ``image_id``'s
    pose from: its frame (``rig_from_world``) or, without frames, the image itself."""
    name = f"img{image_id - 1}.png"
    path = folder / LAYOUTS[layout]
    if layout.startswith("bin"):
        buf = bytearray(path.read_bytes())
        at = _frame_record(buf, image_id) + 8 if layout == "bin" else _image_record(buf, name) + 4
        if q is not None:
            struct.pack_into("<4d", buf, at, *q)
        if t is not None:
            struct.pack_into("<3d", buf, at + 32, *t)
        path.write_bytes(bytes(buf))
        return
    first = 2 if layout == "txt" else 1  # frames: FRAME_ID RIG_ID Q T ...; images: IMAGE_ID Q T
    match = (lambda f: f[-1] == str(image_id).encode()) if layout == "txt" else \
        (lambda f: f[-1] == name.encode())

    def edit(f):
        if q is not None:
            f[first:first + 4] = [repr(float(v)).encode() for v in q]
        if t is not None:
            f[first + 4:first + 7] = [repr(float(v)).encode() for v in t]
        return f

    _edit_text_line(path, match, edit)


def fit_fails_with_one_line(model: Path, tmp_path: Path, capsys, *words: str) -> str:
    out = tmp_path / "out"
    out.mkdir(parents=True)
    code = main(["fit", str(model), "-o", str(out / "o.tum"), "-q"])
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1, (code, err)
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert list(out.iterdir()) == [], "wrote something on a failure"
    return lines[0]


# -- poses --------------------------------------------------------------------------------


BAD_POSES = {
    "nan quaternion": ({"q": (NAN, 0.0, 0.0, 0.0)}, "not finite"),
    "zero quaternion": ({"q": (0.0, 0.0, 0.0, 0.0)}, "is zero"),
    "underflowing quaternion": ({"q": (1e-300, 0.0, 0.0, 1e-300)}, "no rotation"),
    "infinite translation": ({"t": (0.0, INF, 0.0)}, "not finite"),
    "nan translation": ({"t": (0.0, 0.0, NAN)}, "not finite"),
    "1e308 translation": ({"t": (1e308, 1e308, 0.0)}, "beyond"),
    "far translation": ({"t": (0.0, 2e12, 0.0)}, "beyond"),
}


@pytest.mark.parametrize("layout", list(LAYOUTS))
@pytest.mark.parametrize("case", list(BAD_POSES))
def test_bad_pose_is_one_line_naming_file_and_image(tmp_path, capsys, layout, case):
    model = write_model(tmp_path / "m", layout)
    change, what = BAD_POSES[case]
    set_pose(model, layout, 3, **change)
    line = fit_fails_with_one_line(model, tmp_path, capsys, LAYOUTS[layout], "img2.png", what)
    if layout.startswith("txt"):
        assert f"{LAYOUTS[layout]}:" in line and line.split(LAYOUTS[layout] + ":")[1][0].isdigit()


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_unnormalised_quaternion_is_read_as_colmap_does(tmp_path, layout):
    """A quaternion of norm 3 is a rotation (COLMAP normalises it): read, not refused."""
    model = write_model(tmp_path / "m", layout)
    q = Rotation.from_euler("xyz", [10, 20, 30], degrees=True).as_quat()  # xyzw
    set_pose(model, layout, 2, q=3 * q[[3, 0, 1, 2]], t=(1.0, 2.0, 3.0))
    traj = cs.read(model)
    k = traj.image_ids.index(2)
    R_cw = Rotation.from_quat(q).as_matrix()
    np.testing.assert_allclose(traj.rotation_matrices()[k], R_cw.T, atol=1e-12)
    np.testing.assert_allclose(traj.positions[k], -R_cw.T @ [1.0, 2.0, 3.0], atol=1e-12)


def test_centre_overflow_after_composition_is_refused():
    """A pose that only overflows in pycolmap's product (in memory, no file to check)."""
    from camsmooth.io.colmap import from_reconstruction

    rec = pycolmap.Reconstruction()
    rec.add_camera_with_trivial_rig(pycolmap.Camera(camera_id=1, model="PINHOLE", width=64,
                                                    height=48, params=[50, 50, 32, 24]))
    im = pycolmap.Image(name="far.png", camera_id=1, image_id=1)
    rec.add_image_with_trivial_frame(im, pycolmap.Rigid3d(pycolmap.Rotation3d([0, 0, 0, 1]),
                                                          [1.5e308, 1.5e308, 0.0]))
    with pytest.raises(InputError, match=r"image 1 'far.png'.*camera centre") as e:
        from_reconstruction(rec, images_file="images.bin")
    assert "\n" not in str(e.value)


def test_bad_sensor_from_rig_is_refused(tmp_path, capsys):
    """The second camera of a rig: its sensor_from_rig pose enters every one of its images."""
    rec = pycolmap.Reconstruction()
    for cid in (1, 2):
        rec.add_camera(pycolmap.Camera(camera_id=cid, model="PINHOLE", width=64, height=48,
                                       params=[50, 50, 32, 24]))
    rig = pycolmap.Rig(rig_id=1)
    rig.add_ref_sensor(pycolmap.sensor_t(pycolmap.SensorType.CAMERA, 1))
    rig.add_sensor(pycolmap.sensor_t(pycolmap.SensorType.CAMERA, 2),
                   pycolmap.Rigid3d(pycolmap.Rotation3d([0, 0, 0, 1]), np.array([0.1, 0, 0])))
    rec.add_rig(rig)
    for k in range(3):
        fr = pycolmap.Frame(frame_id=k + 1, rig_id=1)
        fr.rig_from_world = pycolmap.Rigid3d(pycolmap.Rotation3d([0, 0, 0, 1]), [k, 0.0, 0.0])
        for cid in (1, 2):
            fr.add_data_id(pycolmap.data_t(pycolmap.sensor_t(pycolmap.SensorType.CAMERA, cid),
                                           2 * k + cid))
        rec.add_frame(fr)
        for cid in (1, 2):
            im = pycolmap.Image(name=f"cam{cid}/{k}.png", camera_id=cid, image_id=2 * k + cid)
            im.frame_id = k + 1
            rec.add_image(im)
        rec.register_frame(k + 1)
    for text in (False, True):
        model = tmp_path / f"rig{text}"
        model.mkdir()
        (rec.write_text if text else rec.write)(str(model))
        if text:
            _edit_text_line(model / "rigs.txt", lambda f: True,
                            lambda f: f[:7] + [b"nan"] + f[8:])  # qw of sensor 2
        else:
            buf = bytearray((model / "rigs.bin").read_bytes())
            # count (8), rig id, sensor count (8), reference (8), type, id, has_pose (9)
            assert buf[32] == 1
            struct.pack_into("<d", buf, 33, NAN)
            (model / "rigs.bin").write_bytes(bytes(buf))
        name = "rigs.txt" if text else "rigs.bin"
        fit_fails_with_one_line(model, tmp_path / name, capsys, name, "sensor 2", "cam2/0.png",
                                "not finite")


# -- names, cameras, links --------------------------------------------------------------------


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_name_not_utf8(tmp_path, capsys, layout):
    model = write_model(tmp_path / "m", layout)
    f = model / ("images.txt" if layout.startswith("txt") else "images.bin")
    f.write_bytes(f.read_bytes().replace(b"img1.png", b"img\xff\xfe1.png"))
    fit_fails_with_one_line(model, tmp_path, capsys, f.name, "image 2", "not UTF-8",
                            r"\xff\xfe")


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_no_cameras(tmp_path, capsys, layout):
    model = write_model(tmp_path / "m", layout)
    if layout.startswith("txt"):
        (model / "cameras.txt").write_text("# Camera list\n# Number of cameras: 0\n")
    else:
        (model / "cameras.bin").write_bytes(struct.pack("<Q", 0))
    name = "cameras.txt" if layout.startswith("txt") else "cameras.bin"
    fit_fails_with_one_line(model, tmp_path, capsys, name, "no cameras")


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_image_of_a_missing_camera(tmp_path, capsys, layout):
    model = write_model(tmp_path / "m", layout)
    if layout.startswith("txt"):
        _edit_text_line(model / "images.txt", lambda f: f[-1] == b"img2.png",
                        lambda f: f[:8] + [b"7"] + f[9:])
    else:
        buf = bytearray((model / "images.bin").read_bytes())
        struct.pack_into("<I", buf, _image_record(buf, "img2.png") + 60, 7)
        (model / "images.bin").write_bytes(bytes(buf))
    images = "images.txt" if layout.startswith("txt") else "images.bin"
    line = fit_fails_with_one_line(model, tmp_path, capsys, images, "image 3 'img2.png'",
                                   "camera 7")
    assert "Rig with ID" not in line and "Check failed" not in line


def test_frame_listing_a_missing_image(tmp_path, capsys):
    model = write_model(tmp_path / "m", "bin")
    buf = bytearray((model / "frames.bin").read_bytes())
    struct.pack_into("<Q", buf, _frame_record(buf, 2) + 76, 99)
    (model / "frames.bin").write_bytes(bytes(buf))
    fit_fails_with_one_line(model, tmp_path, capsys, "frames.bin", "image 99")


def test_command_in_a_process(tmp_path):
    """The installed command: exit status, stderr and nothing written, as a user sees them."""
    model = write_model(tmp_path / "m", "bin-legacy")
    set_pose(model, "bin-legacy", 1, q=(0.0, 0.0, 0.0, 0.0))
    exe = Path(sys.executable).with_name("camsmooth")
    out = tmp_path / "out.tum"
    p = subprocess.run([str(exe), "fit", str(model), "-o", str(out)], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 1 and "Traceback" not in p.stderr
    assert p.stderr.strip().count("\n") == 0 and "images.bin" in p.stderr
    assert "image 1 'img0.png'" in p.stderr and "zero" in p.stderr
    assert not out.exists()


# -- reading images.bin lean ---------------------------------------------------------------


def big_model(folder: Path, n_images: int = 30, n_points: int = 2000):
    """Every point seen by 3 images, every image with 5 2D points without a 3D point."""
    rng = np.random.default_rng(1)
    rec = pycolmap.Reconstruction()
    rec.add_camera_with_trivial_rig(pycolmap.Camera(camera_id=1, model="PINHOLE", width=64,
                                                    height=48, params=[50, 50, 32, 24]))
    seen = [rng.choice(n_images, size=3, replace=False) for _ in range(n_points)]
    per_image: list[list[int]] = [[] for _ in range(n_images)]
    for j, imgs in enumerate(seen):
        for i in imgs:
            per_image[i].append(j)
    for i in range(n_images):
        im = pycolmap.Image(name=f"v{i}.png", camera_id=1, image_id=i + 1,
                            keypoints=rng.uniform(0, 40, size=(len(per_image[i]) + 5, 2)))
        rec.add_image_with_trivial_frame(im, pycolmap.Rigid3d(
            pycolmap.Rotation3d(Rotation.random(random_state=rng).as_quat()), rng.normal(size=3)))
    for j, imgs in enumerate(seen):
        track = pycolmap.Track([pycolmap.TrackElement(int(i) + 1, per_image[i].index(j))
                                for i in imgs])
        rec.add_point3D(rng.normal(size=3), track, np.array([9, 9, 9], dtype=np.uint8))
    folder.mkdir()
    rec.write(str(folder))
    return rec


def test_track_counts_match_pycolmap_in_chunks(tmp_path, monkeypatch):
    rec = big_model(tmp_path / "m")
    monkeypatch.setattr(binary, "_CHUNK", 97)  # many partial passes over the images
    hint = binary.check_binary_model(tmp_path / "m")
    want = np.zeros(len(hint), dtype=np.int64)
    for pid, p in rec.points3D.items():
        want[pid] = p.track.length()
    np.testing.assert_array_equal(hint, want)


def test_sparse_point_ids_give_no_hint_and_the_same_points(tmp_path):
    rec = big_model(tmp_path / "m")
    f = binary._check_images(tmp_path / "m" / "images.bin")
    assert binary._track_lengths(f, 2000) is not None
    assert binary._track_lengths(f, 100) is None  # ids up to 2000 > 8 * 100 + 1024
    cloud = points3d.read_points3d(tmp_path / "m", ".bin", None)  # the walk
    assert len(cloud) == rec.num_points3D()
    np.testing.assert_array_equal(cloud.xyz[10], rec.points3D[int(cloud.ids[10])].xyz)


def test_images_without_2d_points_give_pycolmap_the_same_model(tmp_path):
    big_model(tmp_path / "m")
    full = pycolmap.Reconstruction(str(tmp_path / "m"))
    rec, _ = model.load_reconstruction(tmp_path / "m", ".bin")
    assert rec.num_images() == full.num_images() and rec.num_points3D() == 0
    for image_id, im in full.images.items():
        other = rec.images[image_id]
        assert other.name == im.name and other.camera_id == im.camera_id
        assert other.num_points2D() == 0
        np.testing.assert_array_equal(other.cam_from_world().matrix(), im.cam_from_world().matrix())


def test_checking_images_bin_holds_little_more_than_the_file(tmp_path, monkeypatch):
    """Peak Python-heap allocation while checking the model: the file's bytes and chunks of
    ids, not an index array per byte (which held 64 bytes per 24-byte 2D point)."""
    big_model(tmp_path / "m", n_images=40, n_points=6000)
    size = (tmp_path / "m" / "images.bin").stat().st_size
    monkeypatch.setattr(binary, "_CHUNK", 2000)
    binary.check_binary_model(tmp_path / "m")  # imports and caches outside the measure
    tracemalloc.start()
    try:
        binary.check_binary_model(tmp_path / "m")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 1.5 * size + 400_000, (peak, size)
