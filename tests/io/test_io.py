"""TUM and camsmooth JSON: strict reading, exact round trips, atomic writing."""

import json
import warnings

import numpy as np
import pytest

import camsmooth as cs
from camsmooth.geometry import quaternion as qt
from camsmooth.io import read_tum, write_tum


def sample_traj(n=5):
    rng = np.random.default_rng(0)
    q = qt.normalize(rng.normal(size=(n, 4)))
    cam = cs.Camera(640, 480, 500.0, 501.0, 320.5, 239.5, "OPENCV", (0.1, -0.01, 0.001, 0.0))
    return cs.Trajectory(
        np.arange(n) * 0.1 + 1e9,
        q,
        rng.normal(size=(n, 3)),
        names=[f"img{i:03d}.png" for i in range(n)],
        cameras=cam,
        metadata={"source": "test", "fps": 10},
    )


def write(tmp_path, text, name="t.tum"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_tum_roundtrip_is_exact(tmp_path):
    traj = sample_traj()
    write_tum(traj, tmp_path / "a.tum")
    back = read_tum(tmp_path / "a.tum")
    # times start at 0 on the first stamp, which is kept as the origin: the stamps come back
    np.testing.assert_array_equal(back.absolute_times(), traj.times)
    assert back.times[0] == 0 and back.time_origin.seconds == traj.times[0]
    np.testing.assert_array_equal(back.positions, traj.positions)
    np.testing.assert_allclose(back.quaternions, traj.quaternions, atol=1e-16)


def test_tum_reads_xyzw_order(tmp_path):
    p = write(tmp_path, "# comment\n\n0 1 2 3 0 0 0.7071067811865476 0.7071067811865476\n1,1,2,3,0,0,0,1\n")
    traj = read_tum(p)
    np.testing.assert_allclose(traj.quaternions[0], [0.7071067811865476, 0, 0, 0.7071067811865476])
    np.testing.assert_allclose(traj.positions[1], [1, 2, 3])


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "no poses"),
        ("# only a comment\n", "no poses"),
        ("0 1 2 3 0 0 0\n", "t.tum:1: expected 8 values"),
        ("0 0 0 0 0 0 0 1\n0 1 2 3 x 0 0 1\n", "t.tum:2: not a number: 'x'"),
        ("0 0 0 0 0 0 0 1\n1 nan 0 0 0 0 0 1\n", "t.tum:2: NaN"),
        ("0 0 0 0 0 0 0 0\n", "t.tum:1: zero quaternion"),
    ],
)
def test_tum_bad_lines_name_file_and_line(tmp_path, text, message):
    p = write(tmp_path, text)
    with pytest.raises(cs.InputError) as err:
        read_tum(p)
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_tum_non_unit_quaternions_are_normalised_with_a_warning(tmp_path):
    p = write(tmp_path, "0 0 0 0 0 0 0 2\n1 0 0 0 0 0 0 1\n")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        traj = read_tum(p)
    assert any("t.tum:1" in str(x.message) for x in w)
    np.testing.assert_allclose(traj.quaternions[0], [1, 0, 0, 0])


def test_json_roundtrip_keeps_names_cameras_metadata(tmp_path):
    traj = sample_traj()
    cs.write(traj, tmp_path / "a.json")
    back = cs.read(tmp_path / "a.json")
    np.testing.assert_array_equal(back.times, traj.times)
    np.testing.assert_array_equal(back.quaternions, traj.quaternions)
    np.testing.assert_array_equal(back.positions, traj.positions)
    assert back.names == traj.names
    assert back.cameras == traj.cameras
    assert back.metadata["fps"] == 10
    doc = json.loads((tmp_path / "a.json").read_text())
    assert doc["conventions"]["quaternion"] == "wxyz" and len(doc["cameras"]) == 1


# One output name per writable format; each is read back by format guessing.
WRITTEN_AS = {"tum": "a.tum", "euroc": "a.csv", "kitti": "a.txt", "json": "a.json", "colmap": "model",
              "nerfstudio": "camera_path.json", "transforms": "transforms.json"}


@pytest.mark.parametrize("fmt", sorted(WRITTEN_AS))
def test_every_reader_leaves_json_metadata_and_typed_points(tmp_path, fmt):
    """Metadata is plain JSON (it survives ``json.dumps`` unchanged); scene points are the
    ``points`` attribute, never a metadata entry, and only formats that store points have them."""
    rng = np.random.default_rng(1)
    cloud = cs.PointCloud(rng.normal(size=(20, 3)), rng.integers(0, 256, (20, 3)))
    traj = sample_traj().replace(points=cloud)
    out = tmp_path / WRITTEN_AS[fmt]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # nerfstudio: approximating the distorted camera
        cs.write(traj, out, format=fmt)
        back = cs.read(out, format="kitti" if fmt == "kitti" else None)
    assert json.loads(json.dumps(back.metadata)) == back.metadata
    assert "points" not in back.metadata
    if fmt == "colmap":
        assert isinstance(back.points, cs.PointCloud)
        np.testing.assert_allclose(back.points.xyz[np.lexsort(back.points.xyz.T)],
                                   cloud.xyz[np.lexsort(cloud.xyz.T)], atol=1e-12)
    else:
        assert back.points is None


def test_json_writer_leaves_points_out_of_metadata(tmp_path):
    traj = sample_traj().replace(points=cs.PointCloud(np.zeros((3, 3))))
    cs.write(traj, tmp_path / "a.json")
    doc = json.loads((tmp_path / "a.json").read_text())
    assert doc["metadata"] == {"source": "test", "fps": 10}


def test_json_bad_input(tmp_path):
    p = write(tmp_path, "{not json", "x.json")
    with pytest.raises(cs.InputError, match="x.json:1: invalid JSON"):
        cs.read(p)
    p = write(tmp_path, json.dumps({"format": "camsmooth-trajectory", "poses": [{"t": 0}]}), "y.json")
    with pytest.raises(cs.InputError, match="y.json: malformed"):
        cs.read(p)


def test_writes_are_atomic(tmp_path):
    target = tmp_path / "out.tum"
    target.write_text("precious\n")
    traj = sample_traj()

    class Boom(Exception):
        pass

    from camsmooth.io import atomic

    with pytest.raises(Boom), atomic.atomic_path(target) as tmp:
        tmp.write_text("half")
        raise Boom
    assert target.read_text() == "precious\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.tum"]  # no temporary left behind
    cs.write(traj, target)
    assert read_tum(target).absolute_times()[0] == traj.times[0]


def test_unwritable_or_unknown_outputs(tmp_path):
    traj = sample_traj()
    with pytest.raises(cs.CamsmoothError, match="does not exist"):
        cs.write(traj, tmp_path / "missing" / "a.tum")
    with pytest.raises(cs.CamsmoothError, match="output format"):
        cs.write(traj, tmp_path / "a.xyz")
    with pytest.raises(cs.InputError, match="no such file"):
        cs.read(tmp_path / "nope.tum")


def test_the_format_table_names_every_reader_and_writer_once():
    """One declaration per format: its reader and writer load, and the lists the command line
    offers come from it."""
    import subprocess
    import sys

    from camsmooth.cli.cmd_fit import BATCH_SUFFIXES
    from camsmooth.io import formats

    names = [f.name for f in formats.TABLE]
    assert len(names) == len(set(names))
    for f in formats.TABLE:
        assert (f.load_reader() is not None) == (f.name in formats.READ_FORMATS)
        assert (f.load_writer() is not None) == (f.name in formats.WRITE_FORMATS)
    assert formats.TIMED_FORMATS == ("tum", "euroc", "kitti", "bag")
    assert BATCH_SUFFIXES == {"tum": ".tum", "euroc": ".csv", "kitti": ".txt", "json": ".json"}
    code = "import sys, camsmooth.io.formats; assert 'numpy' not in sys.modules"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
