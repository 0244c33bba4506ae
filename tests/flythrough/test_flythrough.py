"""Fly-through shaping: render camera choice and the shaped path's samples."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import camsmooth
from camsmooth import Camera, CamsmoothError, Trajectory
from camsmooth.flythrough.horizon import roll_angles
from camsmooth.flythrough.shaping import Flythrough, override_intrinsics, render_camera

SRC = Camera(640, 480, 525.0, 526.0, 315.0, 239.0, model="OPENCV",
             distortion=(0.01, -0.05, 0.002, -0.009))


def test_render_camera_choices():
    assert render_camera(SRC) is SRC
    both = render_camera(SRC, fov=60.0, resolution=(1920, 1080))
    assert (both.width, both.height, both.cx, both.cy) == (1920, 1080, 960.0, 540.0)
    assert both.fx == both.fy == pytest.approx(540 / math.tan(math.radians(30)))
    res = render_camera(SRC, resolution=(1280, 960))
    assert res.vertical_fov_deg == pytest.approx(SRC.vertical_fov_deg)
    assert res.distortion == () and res.model == "PINHOLE"
    fov = render_camera(SRC, fov=40.0)
    assert (fov.width, fov.height) == (640, 480) and fov.vertical_fov_deg == pytest.approx(40)
    with pytest.raises(CamsmoothError, match="`resolution`"):
        render_camera(None, fov=40.0)
    with pytest.raises(CamsmoothError, match="`fov`"):
        render_camera(None, resolution=(10, 10))


def _rolled_keys(n: int = 12) -> Trajectory:
    """Cameras circling the origin in a z-up world, looking at it, rolled by up to 20 deg."""
    a = np.linspace(0, np.pi, n)
    pos = np.column_stack([5 * np.cos(a), 5 * np.sin(a), np.ones(n)])
    f = -pos / np.linalg.norm(pos, axis=1, keepdims=True)
    right = np.cross(f, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right, axis=1, keepdims=True)
    R = np.stack([right, np.cross(f, right), f], axis=2)
    R = R @ Rotation.from_euler("z", np.radians(20 * np.sin(3 * a))[:, None]).as_matrix()
    q = Rotation.from_matrix(R).as_quat()[:, [3, 0, 1, 2]]
    return Trajectory(np.arange(n) / 2.0, q, pos, cameras=SRC)


def test_shaped_samples_are_level_and_recalibrated():
    keys = _rolled_keys()
    path = camsmooth.fit(keys)
    shaped = Flythrough.for_path(path, source=keys, level=True, up=[0, 0, 1], fov=50.0,
                                 resolution=(800, 600))
    out = shaped.sample(path, n=200)
    assert len(out) == 200 and out.times[-1] == path.t_end
    assert shaped.shape(path.sample(n=200)).quaternions.tolist() == out.quaternions.tolist()
    assert np.abs(roll_angles(out.quaternions, [0, 0, 1])).max() < 1e-9
    assert np.abs(roll_angles(path.sample(n=200).quaternions, [0, 0, 1])).max() > 0.1
    assert out.cameras[0] == render_camera(None, fov=50.0, resolution=(800, 600))
    # the viewing directions are the path's own
    z0 = Rotation.from_quat(path.sample(n=200).quaternions[:, [1, 2, 3, 0]]).apply([0, 0, 1])
    z1 = Rotation.from_quat(out.quaternions[:, [1, 2, 3, 0]]).apply([0, 0, 1])
    np.testing.assert_allclose(z1, z0, atol=1e-12)


def test_estimated_up_is_fixed_from_the_source():
    keys = _rolled_keys()
    path = camsmooth.fit(keys)
    shaped = Flythrough.for_path(path, source=keys, level=True)
    assert np.degrees(np.arccos(shaped.up @ [0, 0, 1])) < 5
    out = shaped.sample(path, n=50)
    np.testing.assert_allclose(out.metadata["level_horizon"]["up"], shaped.up)


def test_override_intrinsics_on_trajectory():
    keys = _rolled_keys(4)
    out = override_intrinsics(keys, fov=30.0)
    assert all(c.vertical_fov_deg == pytest.approx(30.0) for c in out.cameras)
    assert override_intrinsics(keys) is keys


def test_write_options_by_format():
    from camsmooth.flythrough import ExportOptions, write_options

    keys = _rolled_keys(4)
    assert write_options("tum", keys, ExportOptions()) == {}
    ns = write_options("nerfstudio", keys, ExportOptions(ns_config="config.yml", legacy=True))
    assert ns == {"transforms": None, "dataparser_transforms": None, "ns_config": "config.yml",
                  "legacy": True}
    with pytest.raises(CamsmoothError, match="`transforms`, `ns_config`: only for nerfstudio"):
        write_options("tum", keys, ExportOptions(transforms="t.json", ns_config="c.yml"))
    with pytest.raises(CamsmoothError, match="`colmap_text`: only for COLMAP"):
        write_options("json", keys, ExportOptions(colmap_text=True))
    assert write_options("colmap", keys, ExportOptions(colmap_text=True)) == {"text": True, "force": False}


def test_shaped_keys_are_the_retimed_keys_of_the_shaped_path():
    keys = _rolled_keys()
    path = camsmooth.fit(keys)
    shaped = Flythrough.for_path(path, source=keys, level=True, fov=50.0, resolution=(800, 600))
    timing = path.retiming(duration=4.0, constant_speed="both", ease=0.2)
    out = shaped.keys(path, timing)
    plain = path.retimed_keys(timing)
    np.testing.assert_array_equal(out.times, plain.times)
    # the same poses, levelled in another order of operations: equal to rounding
    np.testing.assert_allclose(out.quaternions, shaped.shape(path.sample(path.knots)).quaternions, atol=1e-15)
    assert out.cameras[0] == shaped.camera
