"""Choosing the reader by content, and the inputs that carry their own clock or none:
nerfstudio camera paths (``seconds``), ns-export camera lists, COLMAP files by name."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import camsmooth as cs
from camsmooth.cli.main import main
from camsmooth.io import guess_read_format
from camsmooth.io.nerfstudio import gl_camera_to_world

SAMPLE_MODEL = Path(__file__).resolve().parents[2] / "samples" / "colmap-splatam" / "sparse" / "0"
EUROC_HEADER = ("#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
                "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
                "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
                "b_a_RS_S_z [m s^-2]")


def _traj(n=6, seed=0):
    q = Rotation.random(n, random_state=seed).as_quat()[:, [3, 0, 1, 2]]
    return cs.Trajectory(np.arange(n) / 10, q, np.random.default_rng(seed).normal(size=(n, 3)))


def test_format_by_content_not_only_extension(tmp_path):
    euroc = tmp_path / "data.csv"
    euroc.write_text(EUROC_HEADER + "\n1403636579758555392,4.688,-1.786,0.783,0.534,-0.153,-0.827,-0.082,"
                     "-0.027,0.033,-0.809,-0.003,0.021,0.079,-0.025,0.136,0.076\n")
    assert guess_read_format(euroc) == "euroc"
    kitti = tmp_path / "00.txt"
    kitti.write_text("1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0.1 0 1 0 0 0 0 1 0.8\n")
    assert guess_read_format(kitti) == "kitti"
    tum = tmp_path / "gt.txt"
    tum.write_text("# timestamp tx ty tz qx qy qz qw\n1305031102.175304 0 0 0 0 0 0 1\n")
    assert guess_read_format(tum) == "tum"
    headerless = tmp_path / "est.csv"
    headerless.write_text("1403636579758555392,4.688,-1.786,0.783,0.534,-0.153,-0.827,-0.082\n")
    assert guess_read_format(headerless) == "euroc"
    (tmp_path / "ns.json").write_text("[]")
    assert guess_read_format(tmp_path / "ns.json") == "ns-cameras"


def test_a_header_that_contradicts_the_chosen_reader_is_warned(tmp_path):
    f = tmp_path / "data.csv"
    f.write_text("#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],"
                 "q_RS_z []\n1403636579758555392,1,2,3,1,0,0,0\n1403636579763555584,1,2,3,1,0,0,0\n")
    with pytest.warns(UserWarning, match=r"reading it as tum as asked, but its header names EuRoC columns"):
        cs.read(f, format="tum")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        traj = cs.read(f)  # by content: EuRoC, wxyz, nanoseconds
    np.testing.assert_array_equal(traj.quaternions[0], [1, 0, 0, 0])
    assert traj.time_origin.nanoseconds == 1403636579758555392


def test_a_colmap_file_means_its_model_folder(tmp_path):
    whole = cs.read(SAMPLE_MODEL)
    by_file = cs.read(SAMPLE_MODEL / "images.bin")
    np.testing.assert_array_equal(by_file.positions, whole.positions)
    cs.write(whole, tmp_path / "txt", format="colmap", text=True)
    assert guess_read_format(tmp_path / "txt" / "images.txt") == "colmap"
    back = cs.read(tmp_path / "txt" / "images.txt")
    np.testing.assert_allclose(back.positions, whole.positions, atol=1e-9)
    out = tmp_path / "fly.tum"
    assert main(["fit", str(tmp_path / "txt" / "images.txt"), "-o", str(out), "-q"]) == 0
    assert len(cs.read(out)) == len(whole)


def _viewer_camera_path(n: int, seconds: float, fps: float = 30.0) -> dict:
    """A camera_path.json as nerfstudio's viewer saves it (no camsmooth block)."""
    c2w = gl_camera_to_world(_traj(n))
    return {"camera_type": "perspective", "render_height": 480, "render_width": 640, "fps": fps,
            "seconds": seconds, "smoothness_value": 0.5, "is_cycle": False,
            "camera_path": [{"camera_to_world": m.reshape(-1).tolist(), "fov": 50.0, "aspect": 4 / 3}
                            for m in c2w]}


def test_camera_path_times_follow_its_seconds_as_ns_render_plays_them(tmp_path):
    f = tmp_path / "camera_path.json"
    f.write_text(json.dumps(_viewer_camera_path(352, seconds=352.0)))
    traj = cs.read(f)
    np.testing.assert_allclose(traj.times, np.arange(352) * 352.0 / 352)  # frame i at i * seconds / N
    np.testing.assert_allclose(traj.positions, _traj(352).positions, atol=1e-9)
    d = _viewer_camera_path(4, seconds=2.0)
    del d["seconds"]
    f.write_text(json.dumps(d))
    np.testing.assert_allclose(cs.read(f).times, np.arange(4) / 30.0)  # no seconds: index / fps
    d["seconds"] = 0
    f.write_text(json.dumps(d))
    with pytest.raises(cs.InputError, match="camera_path.json: 'seconds' must be a positive number"):
        cs.read(f)


def test_ns_export_camera_list(tmp_path):
    traj = _traj(5, seed=2)
    frames = [{"file_path": f"images/frame_{i:05d}.png", "transform": m[:3].tolist()}
              for i, m in enumerate(gl_camera_to_world(traj))]
    f = tmp_path / "transforms_train.json"
    f.write_text(json.dumps(frames, indent=4))
    back = cs.read(f)
    np.testing.assert_allclose(back.positions, traj.positions, atol=1e-12)
    np.testing.assert_allclose(back.rotation_matrices(), traj.rotation_matrices(), atol=1e-12)
    assert back.names[0] == "images/frame_00000.png"
    np.testing.assert_allclose(back.times, np.arange(5) / 30.0)
    # an OpenGL camera at identity looks along -z with y up: OpenCV axes are diag(1, -1, -1)
    f.write_text(json.dumps([{"file_path": "a.png", "transform": np.eye(4)[:3].tolist()}] * 2))
    np.testing.assert_allclose(cs.read(f).rotation_matrices()[0], np.diag([1.0, -1.0, -1.0]))
    for bad, msg in [([{"file_path": "a.png"}], "camera 0: expected an object"),
                     ([{"transform": [[1, 2], [3]]}], "camera 0: transform must be a finite 3x4"),
                     ([{"transform": [["x"] * 4] * 3}], "camera 0: transform must be a finite 3x4")]:
        f.write_text(json.dumps(bad))
        with pytest.raises(cs.InputError, match=msg):
            cs.read(f)


@pytest.mark.parametrize("args, message", [
    (["--times", "t.txt"], "--times: only for KITTI poses"),
    (["--topic", "/pose"], "--topic/--tf: only for ROS bags"),
    (["--strict", "--input-format", "json"], "--strict: only for timed input"),
    (["--input-fps", "10"], "--input-fps: only for input without times"),
])
def test_input_options_that_do_not_apply_are_one_line_errors(tmp_path, capsys, args, message):
    src = tmp_path / "a.tum"
    cs.write(_traj(), src)
    if "json" in args:
        src = tmp_path / "a.json"
        cs.write(_traj(), src)
    assert main(["fit", str(src), "-o", str(tmp_path / "o.tum"), *args]) != 0
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and "Traceback" not in err
    assert not (tmp_path / "o.tum").exists()


def test_camsmooth_camera_paths_keep_the_time_origin(tmp_path):
    traj = cs.Trajectory(np.arange(4) / 8, _traj(4).quaternions, _traj(4).positions,
                         cameras=cs.Camera(640, 480, 500.0, 500.0, 320.0, 240.0),
                         time_origin=cs.TimeOrigin(nanoseconds=1_403_636_579_758_555_392))
    cs.write(traj, tmp_path / "camera_path.json")
    back = cs.read(tmp_path / "camera_path.json")
    assert back.time_origin == traj.time_origin
    np.testing.assert_array_equal(back.times, traj.times)


@pytest.mark.parametrize("name, fmt", [
    ("path.tum", "tum"), ("path.txt", "tum"), ("data.csv", "euroc"), ("fly.json", "json"),
    ("camera_path.json", "nerfstudio"), ("loop_camera_path.json", "nerfstudio"),
    ("camera_path_orbit.json", "nerfstudio"), ("transforms.json", "transforms"), ("sparse", "colmap"),
])
def test_the_output_format_read_from_the_name(name, fmt):
    from camsmooth.io import guess_write_format

    assert guess_write_format(name) == fmt
