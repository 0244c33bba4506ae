"""`camsmooth preview ... -o scene.rrd`: a rerun recording, read back with rerun's own reader.

The scene is synthetic (`camsmooth synth`, 40 frames, tag images), the path is `camsmooth fit`'s
smoothing of its noisy poses; what the recording holds is checked against the files read by
camsmooth's readers, scipy's rotations, open3d's PLY reader and the synth's scene.json.
"""

from __future__ import annotations

import importlib.util
import json
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import camsmooth as cs
from camsmooth.cli.main import main

HAVE_RERUN = importlib.util.find_spec("rerun") is not None
needs_rerun = pytest.mark.skipif(not HAVE_RERUN, reason="rerun-sdk (the 'rerun' extra) is not installed")
FRAMES, POINTS = 40, 300


def _reader():  # noqa: ANN202
    """rerun's own .rrd reader (``rerun.chunk.RrdReader``, rerun-sdk 0.46 has it)."""
    return pytest.importorskip("rerun.chunk", reason="this rerun-sdk has no rerun.chunk.RrdReader").RrdReader


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    """A synthetic scene folder with a smoothed path ``fit.tum`` beside its files."""
    d = tmp_path_factory.mktemp("rrd") / "scene"
    assert main(["synth", "orbit", "-o", str(d), "--frames", str(FRAMES), "--points", str(POINTS),
                 "--width", "160", "--height", "120", "--images", "--rot-noise", "1",
                 "--pos-noise", "0.02"]) == 0
    assert main(["fit", str(d / "noisy.tum"), "-o", str(d / "fit.tum"), "--smooth", "auto", "-q"]) == 0
    return d


def _preview(scene: Path, out: Path, *extra: str) -> int:
    return main(["preview", str(scene / "fit.tum"), "-o", str(out), "--reference", str(scene / "gt.tum"),
                 "--raw", str(scene / "sparse" / "0"), "--points", str(scene / "points.ply"), *extra])


@pytest.fixture(scope="module")
def recording(scene) -> dict[str, list]:
    """The recording's chunks by entity path: ``[(static, {column: values})]``."""
    RrdReader = _reader()
    out = scene / "scene.rrd"
    assert _preview(scene, out) == 0
    chunks: dict[str, list] = defaultdict(list)
    for c in RrdReader(out).stream().to_chunks():
        chunks[c.entity_path].append((c.is_static, c.to_record_batch().to_pydict()))
    return chunks


def _static(rec, entity: str, column: str) -> list:
    """The instances of ``entity``'s one static ``column`` value."""
    rows = [row for s, d in rec[entity] if s and column in d for row in d[column]]
    assert len(rows) == 1, f"{entity}: {len(rows)} static {column}"
    return rows[0]


def _temporal(rec, entity: str, column: str) -> tuple[np.ndarray, list]:
    """(seconds on the ``time`` timeline, values), in time order."""
    t, v = [], []
    for s, d in rec[entity]:
        if not s and column in d:
            t += [x.value / 1e9 for x in d["time"]]  # durations, nanoseconds
            v += d[column]
    order = np.argsort(t, kind="stable")
    return np.asarray(t)[order], [v[i] for i in order]


@needs_rerun
def test_the_recording_holds_every_entity(recording):
    want = {"/world", "/world/points", "/world/path", "/world/path/frustums", "/world/path/camera",
            "/world/path/camera/image", "/world/reference", "/world/reference/current", "/world/raw",
            "/world/raw/camera", "/world/raw/camera/image", "/errors/rotation_deg", "/errors/position_m"}
    assert want <= set(recording), want - set(recording)


@needs_rerun
def test_the_camera_moves_through_the_path_poses(recording, scene):
    path = cs.read(scene / "fit.tum")
    t, trans = _temporal(recording, "/world/path/camera", "Transform3D:translation")
    _, quat = _temporal(recording, "/world/path/camera", "Transform3D:quaternion")
    assert len(t) == FRAMES == len(path)
    np.testing.assert_allclose(t, path.times - path.times[0], atol=1e-9)
    np.testing.assert_allclose(np.array([v[0] for v in trans]), path.positions, rtol=1e-6, atol=1e-6)
    R = Rotation.from_quat(np.array([v[0] for v in quat])).as_matrix()  # rerun: x, y, z, w
    np.testing.assert_allclose(R, path.rotation_matrices(), atol=1e-6)
    (strip,) = _static(recording, "/world/path", "LineStrips3D:strips")
    np.testing.assert_allclose(np.array(strip), path.positions, rtol=1e-6, atol=1e-6)


@needs_rerun
def test_the_pinhole_has_the_intrinsics_and_opencv_axes(recording, scene):
    import rerun as rr

    cam = json.loads((scene / "scene.json").read_text())["camera"]
    K = np.array(_static(recording, "/world/raw/camera/image", "Pinhole:image_from_camera")[0])
    K = K.reshape(3, 3).T  # rerun stores matrices column by column
    np.testing.assert_allclose(K, [[cam["fx"], 0, cam["cx"]], [0, cam["fy"], cam["cy"]], [0, 0, 1]],
                               rtol=1e-6)
    assert _static(recording, "/world/raw/camera/image", "Pinhole:resolution") == [[160, 120]]
    rdf = [int(d.value) for d in rr.ViewCoordinates.RDF.coordinates]
    assert _static(recording, "/world/path/camera/image", "Pinhole:camera_xyz") == [rdf]
    z_up = [int(d.value) for d in rr.ViewCoordinates.RIGHT_HAND_Z_UP.coordinates]
    assert _static(recording, "/world", "ViewCoordinates:xyz") == [z_up]  # the synth's world is z up


@needs_rerun
def test_the_input_images_are_the_files_at_their_frames(recording, scene):
    raw = cs.read(scene / "sparse" / "0")
    t, blobs = _temporal(recording, "/world/raw/camera/image", "EncodedImage:blob")
    assert len(blobs) == len(raw) == FRAMES
    np.testing.assert_allclose(t, raw.times - raw.times[0], atol=1e-9)
    for k in (0, FRAMES // 2, FRAMES - 1):
        assert bytes(blobs[k][0]) == (scene / "images" / raw.names[k]).read_bytes()


@needs_rerun
def test_the_points_are_the_ply_points(recording, scene):
    import open3d as o3d

    want = np.asarray(o3d.io.read_point_cloud(str(scene / "points.ply")).points)
    got = np.array(_static(recording, "/world/points", "Points3D:positions"))
    assert len(got) == len(want) == POINTS
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)


@needs_rerun
def test_the_error_series_are_the_errors_against_the_reference(recording, scene):
    path, gt = cs.read(scene / "fit.tum"), cs.read(scene / "gt.tum")
    assert np.array_equal(path.times, gt.times)  # no frames dropped: pose k against pose k
    rot_deg = np.degrees(Rotation.from_matrix(
        np.einsum("nji,njk->nik", gt.rotation_matrices(), path.rotation_matrices())).magnitude())
    pos_m = np.linalg.norm(path.positions - gt.positions, axis=1)
    report = cs.evaluation.evaluate(path, gt)
    np.testing.assert_allclose(np.degrees(report.ape_rotation), rot_deg, atol=1e-9)
    for entity, want in (("/errors/rotation_deg", rot_deg), ("/errors/position_m", pos_m)):
        t, v = _temporal(recording, entity, "Scalars:scalars")
        np.testing.assert_allclose(t, path.times - path.times[0], atol=1e-9)
        np.testing.assert_allclose(np.array([x[0] for x in v]), want, rtol=1e-9, atol=1e-12)
    assert rot_deg.max() > 0.05 and pos_m.max() > 1e-3  # the noise left errors to see


@needs_rerun
def test_a_users_file_is_not_replaced_without_force(scene, tmp_path, capsys):
    RrdReader = _reader()
    out = tmp_path / "scene.rrd"
    out.write_text("the user's own recording\n")
    assert _preview(scene, out) == 1
    err = capsys.readouterr().err.strip()
    assert "camsmooth did not write it" in err and "\n" not in err and "Traceback" not in err, err
    assert out.read_text() == "the user's own recording\n"
    assert _preview(scene, out, "--force") == 0
    assert _preview(scene, out) == 0  # its own output now: replaced freely
    assert len(RrdReader(out).recordings()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.rrd"]  # no temporaries left


def test_without_rerun_one_line_names_the_extra(scene, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, "rerun", None)  # as if not installed
    out = tmp_path / "scene.rrd"
    assert _preview(scene, out) == 1
    err = capsys.readouterr().err.strip()
    assert "pip install 'camsmooth[rerun]'" in err and "\n" not in err, err
    assert not out.exists() and not list(tmp_path.iterdir())
