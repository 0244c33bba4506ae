"""Intrinsics refined from the tag sequence (camsmooth.apriltag.selfcalib).

The views are made here by projecting tag corners with a known camera (OpenCV's
``projectPoints``, independent of the code under test) and adding corner noise; the
refinement starts from a perturbed camera and must find the true one, or refuse when the
views cannot tell.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from camsmooth.apriltag.layouts import tag_corners
from camsmooth.apriltag.selfcalib import refine_intrinsics
from camsmooth.errors import CamsmoothError
from camsmooth.trajectory import Camera

TRUE = Camera(1280, 720, 1000.0, 1000.0, 639.5, 359.5)


def _views(camera: Camera, n: int = 30, *, tilt_deg: float = 45.0, noise_px: float = 0.1,
           seed: int = 0, dist: tuple[float, ...] = ()):
    """``n`` views of one 10 cm tag from 0.5-1.5 m, tilted up to ``tilt_deg`` about x and y."""
    rng = np.random.default_rng(seed)
    obj = tag_corners(0.10)
    objects, images = [], []
    for _ in range(n):
        rvec = np.radians(rng.uniform(-tilt_deg, tilt_deg, 3) * [1, 1, 0.3])
        tvec = np.array([rng.uniform(-0.15, 0.15), rng.uniform(-0.1, 0.1), rng.uniform(0.5, 1.5)])
        uv, _ = cv2.projectPoints(obj, rvec, tvec, camera.K,
                                  np.array(dist, float) if dist else None)
        objects.append(obj)
        images.append(uv.reshape(-1, 2) + rng.normal(0, noise_px, (4, 2)))
    return objects, images


@settings(max_examples=15, deadline=None)
@given(df=st.floats(-0.08, 0.08), dcx=st.floats(-25, 25), dcy=st.floats(-25, 25),
       aspect=st.floats(-0.03, 0.03), seed=st.integers(0, 1000))
def test_pinhole_refinement_recovers_the_true_camera(df, dcx, dcy, aspect, seed):
    start = replace(TRUE, fx=TRUE.fx * (1 + df), fy=TRUE.fy * (1 + df + aspect),
                    cx=TRUE.cx + dcx, cy=TRUE.cy + dcy)
    objects, images = _views(TRUE, seed=seed)
    r = refine_intrinsics(objects, images, start, params="pinhole")
    assert r.accepted, r.reason
    for k in ("fx", "fy", "cx", "cy"):
        # the truth within 4 stated sigmas, and the sigmas small (30 views, 0.1 px corners)
        assert abs(getattr(r.camera, k) - getattr(TRUE, k)) <= 4 * r.std[k], k
        assert r.std[k] < 10.0, k  # about 1 % of f; some view sets give 8 px
    # the residual is down to the corner noise (0.1 px per coordinate, less the dof)
    assert r.rms_after_px < 0.1 and r.rms_after_px <= r.rms_before_px


def test_focal_refinement_keeps_the_principal_point():
    start = replace(TRUE, fx=1040.0, fy=1030.0)
    objects, images = _views(TRUE, seed=4)
    r = refine_intrinsics(objects, images, start, params="focal")
    assert r.accepted, r.reason
    assert (r.camera.cx, r.camera.cy) == (TRUE.cx, TRUE.cy)
    assert abs(r.camera.fx - 1000.0) <= 4 * r.std["fx"] and r.std["fx"] < 8.0
    assert abs(r.camera.fy - 1000.0) <= 4 * r.std["fy"] and r.std["fy"] < 8.0
    assert set(r.std) == {"fx", "fy"}


def test_radial_refinement_finds_k1():
    dist = (-0.12, 0.0, 0.0, 0.0)
    objects, images = _views(TRUE, n=60, seed=5, dist=dist, tilt_deg=50.0)
    r = refine_intrinsics(objects, images, replace(TRUE, fx=1020.0), params="radial",
                          max_rel_std=0.02)
    assert r.accepted, r.reason
    assert r.camera.distortion[0] == pytest.approx(-0.12, abs=0.04)
    assert r.camera.fx == pytest.approx(1000.0, rel=0.01)


def test_views_without_rotation_are_refused():
    """Frontal views at several distances: focal length and distance trade off (a bigger
    focal length at a bigger distance fits as well), so the refinement must say no."""
    objects, images = _views(TRUE, tilt_deg=0.3, seed=2)
    start = replace(TRUE, fx=1030.0, fy=1030.0)
    r = refine_intrinsics(objects, images, start, params="pinhole")
    assert not r.accepted
    assert "do not constrain" in r.reason
    assert r.camera is start  # the given camera stays


def test_too_few_views_and_bad_arguments():
    objects, images = _views(TRUE, n=2)
    r = refine_intrinsics(objects, images, TRUE, params="pinhole")
    assert not r.accepted and "needs at least 3" in r.reason
    with pytest.raises(CamsmoothError, match="params must be one of"):
        refine_intrinsics(objects, images, TRUE, params="none")
    with pytest.raises(CamsmoothError, match="FISHEYE"):
        refine_intrinsics(objects, images, replace(TRUE, model="OPENCV_FISHEYE"))


def test_a_far_off_start_is_refused_not_trusted():
    """A focal length 40 % off means the intrinsics file is wrong, not slightly off."""
    objects, images = _views(TRUE, seed=7)
    r = refine_intrinsics(objects, images, replace(TRUE, fx=1400.0, fy=1400.0))
    assert not r.accepted and "check the intrinsics file" in r.reason


def test_many_views_are_thinned():
    objects, images = _views(TRUE, n=200, seed=8)
    r = refine_intrinsics(objects, images, replace(TRUE, fx=1010.0), max_views=40)
    assert r.views == 40 and r.accepted
    record = r.to_json()
    assert record["accepted"] and record["refined"]["fx"] == r.camera.fx
