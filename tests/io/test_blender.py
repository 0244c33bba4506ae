"""The Blender script output, run in Blender itself (the ``bpy`` module from PyPI).

Blender runs in a subprocess (one for the whole file): ``$CAMSMOOTH_BPY_PYTHON`` names a
Python with ``bpy`` installed, else this interpreter when it has ``bpy``; without either the
tests skip. The expected poses and pixels are computed here from camsmooth's poses with
scipy and the OpenCV pinhole model, independently of the writer's conversion; Blender's own
``world_to_camera_view`` projects through its camera (lens, sensor fit, shift, pixel aspect).
"""

from __future__ import annotations

import ast
import importlib.util
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import camsmooth as cs
from camsmooth import Camera, Trajectory
from camsmooth.cli.main import main
from camsmooth.trajectory import PointCloud

CV_TO_BLENDER_CAMERA = np.diag([1.0, -1.0, -1.0])  # x right, y down, +z view -> y up, -z view


def _blender_python() -> str | None:
    env = os.environ.get("CAMSMOOTH_BPY_PYTHON")
    if env:
        return env
    return sys.executable if importlib.util.find_spec("bpy") is not None else None


# Runs in Blender's interpreter: every script into a fresh empty file, then what Blender made.
RUNNER = r'''
import json, runpy, sys
import bpy
from bpy_extras.object_utils import world_to_camera_view
from mathutils import Vector

spec = json.load(open(sys.argv[1]))
out = {"version": bpy.app.version_string, "cases": {}}
for name, case in spec.items():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    runpy.run_path(case["script"], run_name="__main__")
    scene = bpy.context.scene
    cam = scene.camera
    r = scene.render
    got = {"camera": cam.name, "rotation_mode": cam.rotation_mode,
           "fps": r.fps, "fps_base": r.fps_base, "frame_start": scene.frame_start,
           "frame_end": scene.frame_end, "resolution": [r.resolution_x, r.resolution_y,
           r.resolution_percentage], "pixel_aspect": [r.pixel_aspect_x, r.pixel_aspect_y],
           "lens": cam.data.lens, "angle_x": cam.data.angle_x, "angle_y": cam.data.angle_y,
           "sensor_fit": cam.data.sensor_fit, "clip": [cam.data.clip_start, cam.data.clip_end],
           "matrix": [], "quat": [], "pixels": {}}
    for f in case["frames"]:
        whole = int(f // 1)
        scene.frame_set(whole, subframe=f - whole)
        got["matrix"].append([list(row) for row in cam.matrix_world])
        got["quat"].append(list(cam.rotation_quaternion))
    for f, pts in case.get("project", {}).items():
        scene.frame_set(int(f))
        got["pixels"][f] = [list(world_to_camera_view(scene, cam, Vector(p))) for p in pts]
    meshes = [o for o in scene.objects if o.type == "MESH"]
    if meshes:
        me = meshes[0].data
        got["vertices"] = [list(v.co) for v in me.vertices]
        got["world_from_mesh"] = [list(row) for row in meshes[0].matrix_world]
        if "Col" in me.color_attributes:
            got["colors"] = [list(c.color_srgb) for c in me.color_attributes["Col"].data]
    out["cases"][name] = got
json.dump(out, open(sys.argv[2], "w"))
'''


def blender_pose(q_wxyz: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The 4x4 world matrix of a Blender camera at camsmooth pose ``(q, c)``."""
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat(np.asarray(q_wxyz)[[1, 2, 3, 0]]).as_matrix() @ CV_TO_BLENDER_CAMERA
    m[:3, 3] = c
    return m


def opencv_pixels(q_wxyz: np.ndarray, c: np.ndarray, cam: Camera, X: np.ndarray) -> np.ndarray:
    """Pixels ``(u, v)`` of world points ``X`` through the OpenCV pinhole at pose ``(q, c)``."""
    R_wc = Rotation.from_quat(np.asarray(q_wxyz)[[1, 2, 3, 0]]).as_matrix()
    x = (X - c) @ R_wc  # camera frame: R_wc^T (X - c)
    return np.column_stack([cam.fx * x[:, 0] / x[:, 2] + cam.cx, cam.fy * x[:, 1] / x[:, 2] + cam.cy])


def in_front(q_wxyz: np.ndarray, c: np.ndarray, rng: np.random.Generator, k: int = 12) -> np.ndarray:
    """``k`` world points 2 to 6 units ahead of the camera, inside the image."""
    R_wc = Rotation.from_quat(np.asarray(q_wxyz)[[1, 2, 3, 0]]).as_matrix()
    local = np.column_stack([rng.uniform(-0.4, 0.4, (k, 2)), np.ones(k)]) * rng.uniform(2, 6, (k, 1))
    return c + local @ R_wc.T


def _orbit() -> Trajectory:
    """One and a half turns about a tilted axis with a rolling wobble, keys 1/24 s apart
    from t = 5 s, every third quaternion given with the other sign."""
    n = 73
    s = np.linspace(0.0, 1.0, n)
    axis = np.array([0.2, -0.3, 0.93]) / np.linalg.norm([0.2, -0.3, 0.93])
    rot = (Rotation.from_rotvec(np.outer(3 * np.pi * s, axis))
           * Rotation.from_euler("xz", np.column_stack([0.6 * np.sin(7 * s), 0.4 * np.cos(5 * s)])))
    q = rot.as_quat()[:, [3, 0, 1, 2]]
    q[::3] *= -1
    p = np.column_stack([3 * np.cos(3 * np.pi * s), 2 * np.sin(3 * np.pi * s), 0.5 * s])
    rng = np.random.default_rng(1)
    cloud = PointCloud(rng.uniform(-4, 4, (200, 3)), rng.integers(0, 256, (200, 3)))
    cam = Camera(1280, 720, 900.0, 960.0, 610.5, 385.25)  # fy > fx, principal point off centre
    return Trajectory(5.0 + np.arange(n) / 24.0, q, p, cameras=cam, points=cloud)


def _uneven() -> Trajectory:
    t = np.array([0.0, 0.13, 0.2, 0.55, 0.9, 1.0, 1.42])
    rot = Rotation.from_euler("yxz", np.column_stack([2.5 * t, np.sin(3 * t), 0.3 * t]))
    p = np.column_stack([t, t**2, -t])
    cam = Camera(800, 600, 700.0, 650.0, 380.0, 320.0)  # fy < fx
    return Trajectory(t, rot.as_quat()[:, [3, 0, 1, 2]], p, cameras=cam)


@pytest.fixture(scope="module")
def blender(tmp_path_factory):
    """Every case written by camsmooth, run through Blender once; ``(cases, inputs)``."""
    py = _blender_python()
    if py is None:
        pytest.skip("Blender's Python module is not installed (pip install bpy==4.2.23 on Python "
                    "3.11, or set CAMSMOOTH_BPY_PYTHON to a Python that has it)")
    tmp = tmp_path_factory.mktemp("blender")
    rng = np.random.default_rng(7)
    inputs: dict[str, dict] = {}

    orbit = _orbit()
    cs.write(orbit, tmp / "orbit.blender.py")
    project = {str(f): in_front(orbit.quaternions[f - 1], orbit.positions[f - 1], rng).tolist()
               for f in (1, 30, 73)}
    # the keys, then the middles between them (where Blender interpolates)
    inputs["orbit"] = {"traj": orbit, "frames": list(range(1, 74)) + [f + 0.5 for f in range(1, 73)],
                       "project": project}

    uneven = _uneven()
    cs.write(uneven, tmp / "uneven.py", fps=10, frame_start=5)
    inputs["uneven"] = {"traj": uneven, "frames": (5 + 10 * uneven.times).tolist(), "project": {}}

    bare = Trajectory([0.0, 1 / 29.97, 2 / 29.97], np.tile([1.0, 0, 0, 0], (3, 1)), np.zeros((3, 3)))
    cs.write(bare, tmp / "bare.py", format="blender")
    inputs["bare"] = {"traj": bare, "frames": [1, 2, 3], "project": {}}

    # the command line, from a COLMAP model with points (camsmooth's writer makes the model)
    model = tmp / "model"
    cs.write(orbit.replace(points=None), model, format="colmap", points=orbit.points.xyz,
             colors=orbit.points.rgb)
    assert main(["fit", str(model), "-o", str(tmp / "fly.blender.py"), "--fps", "12", "-q"]) == 0
    src = cs.read(model)
    fly = cs.fit(src).sample(fps=12)
    project = {"1": in_front(fly.quaternions[0], fly.positions[0], rng).tolist()}
    inputs["cli"] = {"traj": fly, "frames": list(range(1, len(fly) + 1)), "project": project, "source": src}

    spec = {name: {"script": str(tmp / f), "frames": d["frames"], "project": d["project"]}
            for name, f, d in zip(inputs, ("orbit.blender.py", "uneven.py", "bare.py", "fly.blender.py"),
                                  inputs.values())}
    (tmp / "spec.json").write_text(json.dumps(spec))
    (tmp / "runner.py").write_text(RUNNER)
    done = subprocess.run([py, str(tmp / "runner.py"), str(tmp / "spec.json"), str(tmp / "out.json")],
                          capture_output=True, text=True, timeout=300, cwd=tmp)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads((tmp / "out.json").read_text())["cases"], inputs


def test_camera_follows_the_path_in_blender_axes(blender):
    cases, inputs = blender
    for name in ("orbit", "uneven", "bare", "cli"):
        got, traj = cases[name], inputs[name]["traj"]
        assert got["rotation_mode"] == "QUATERNION"
        want = np.array([blender_pose(q, c) for q, c in zip(traj.quaternions, traj.positions)])
        np.testing.assert_allclose(np.array(got["matrix"])[:len(traj)], want, atol=2e-5, err_msg=name)


def test_between_keys_the_camera_turns_the_short_way(blender):
    """Halfway between two keys Blender's rotation is halfway between theirs (the keys are on
    one hemisphere: a key of the other sign would swing the camera through a large angle)."""
    cases, inputs = blender
    n = len(inputs["orbit"]["traj"])
    m = np.array(cases["orbit"]["matrix"])
    keys, mids = Rotation.from_matrix(m[:n, :3, :3]), Rotation.from_matrix(m[n:, :3, :3])
    step = (keys[1:] * keys[:-1].inv()).magnitude()
    to_prev = (mids * keys[:-1].inv()).magnitude()
    to_next = (keys[1:] * mids.inv()).magnitude()
    np.testing.assert_allclose(to_prev, step / 2, atol=1e-3)
    np.testing.assert_allclose(to_next, step / 2, atol=1e-3)


def test_quaternion_keys_do_not_jump_sign(blender):
    cases, _ = blender
    q = np.array(cases["orbit"]["quat"])[:73]
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-6)
    assert (np.einsum("ij,ij->i", q[1:], q[:-1]) > 0.9).all()  # the input flipped every third


def test_frame_rate_and_range(blender):
    cases, inputs = blender
    orbit = cases["orbit"]
    assert (orbit["fps"], orbit["fps_base"], orbit["frame_start"], orbit["frame_end"]) == (24, 1.0, 1, 73)
    uneven = cases["uneven"]
    assert uneven["fps"] / uneven["fps_base"] == pytest.approx(10.0)
    assert (uneven["frame_start"], uneven["frame_end"]) == (5, 5 + 15)  # last key at 5 + 14.2
    bare = cases["bare"]
    assert bare["fps"] / bare["fps_base"] == pytest.approx(29.97, rel=1e-6)
    assert (bare["frame_start"], bare["frame_end"]) == (1, 3)
    cli = cases["cli"]
    assert (cli["fps"], cli["fps_base"], cli["frame_start"]) == (12, 1.0, 1)
    assert cli["frame_end"] == len(inputs["cli"]["traj"])


def test_intrinsics_match_the_opencv_camera(blender):
    cases, inputs = blender
    for name in ("orbit", "uneven", "cli"):
        got = cases[name]
        traj = inputs[name]["traj"]
        cam = traj.cameras[0]
        assert got["resolution"] == [cam.width, cam.height, 100], name
        assert got["angle_x"] == pytest.approx(2 * np.arctan(cam.width / (2 * cam.fx)), rel=1e-6)
        for f, pts in inputs[name]["project"].items():
            i = int(f) - 1
            want = opencv_pixels(traj.quaternions[i], traj.positions[i], cam, np.array(pts))
            ndc = np.array(got["pixels"][f])
            pix = np.column_stack([ndc[:, 0] * cam.width, (1 - ndc[:, 1]) * cam.height])
            np.testing.assert_allclose(pix, want, atol=2e-3, err_msg=f"{name} frame {f}")
    assert cases["bare"]["lens"] == pytest.approx(50.0)  # no intrinsics: Blender's default camera


def test_points_become_mesh_vertices(blender):
    cases, inputs = blender
    cloud = inputs["orbit"]["traj"].points
    got = cases["orbit"]
    np.testing.assert_allclose(np.array(got["vertices"]), cloud.xyz, atol=1e-6)
    np.testing.assert_allclose(np.array(got["world_from_mesh"]), np.eye(4), atol=1e-12)
    np.testing.assert_allclose(np.array(got["colors"])[:, :3] * 255, cloud.rgb, atol=0.01)
    src = inputs["cli"]["source"].points  # fit on the command line keeps the model's points
    assert len(got["vertices"]) == len(src) == 200
    np.testing.assert_allclose(np.array(cases["cli"]["vertices"]), src.xyz, atol=1e-6)
    assert "vertices" not in cases["uneven"] and "vertices" not in cases["bare"]


def test_script_is_plain_python_with_the_data_inside(tmp_path):
    """No numpy, no other file: only bpy and the standard library."""
    out = tmp_path / "orbit.py"
    cs.write(_orbit(), out)
    tree = ast.parse(out.read_text())
    imports = {a.name for node in ast.walk(tree) if isinstance(node, ast.Import) for a in node.names}
    imports |= {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert imports == {"array", "base64", "sys", "zlib", "bpy", "bpy_extras"}, imports
    assert cs.io.guess_write_format("a/b.blender.py") == "blender"
