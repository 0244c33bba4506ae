"""Detectors: one corner order and pixel convention, checked against rendered truth, against
pupil-apriltags (the official AprilTag C library) and against that library's reference
corners on real photos."""

from __future__ import annotations

import re
import subprocess
import sys

import cv2
import numpy as np
import pytest

from camsmooth.apriltag.detect import OPENCV_CORNER_SHIFT, TagDetector, family_name
from camsmooth.apriltag.layouts import Layout
from camsmooth.apriltag.pose import project
from camsmooth.errors import CamsmoothError
from camsmooth.synth.tag_images import _finish, render_frame, tag_texture
from camsmooth.trajectory import Camera

CAM = Camera(480, 360, 420.0, 420.0, 239.5, 179.5)


def _view(distance: float = 0.4, yaw_deg: float = 15.0, roll_deg: float = 20.0) -> np.ndarray:
    """world_from_cam looking at a tag at the origin (tag frame: z out of the face)."""
    yaw, roll = np.radians(yaw_deg), np.radians(roll_deg)
    # camera looks along -z of the tag: R0 maps cam axes (x right, y down, z fwd) to tag axes
    R0 = np.diag([1.0, -1.0, -1.0])
    Ry = cv2.Rodrigues(np.array([0.0, yaw, 0.0]))[0]
    Rz = cv2.Rodrigues(np.array([0.0, 0.0, roll]))[0]
    R = Ry @ R0 @ Rz
    m = np.eye(4)
    m[:3, :3] = R
    m[:3, 3] = -R[:, 2] * distance
    return m


def _truth(m: np.ndarray, layout: Layout) -> np.ndarray:
    R_cw = m[:3, :3].T
    return project(CAM.K, R_cw[None], (-R_cw @ m[:3, 3])[None], layout.corners())[0]


@pytest.mark.parametrize("family", ["16h5", "25h9", "36h10", "36h11"])
def test_rendered_tag_corners_in_official_order(family):
    lay = Layout.single(3, 0.08, family)
    m = _view()
    img = _finish(render_frame(m, CAM, lay), 0.5, 1.0, np.random.default_rng(0))
    ids, corners = TagDetector(family=family).detect(img)
    assert ids.tolist() == [3]
    err = np.linalg.norm(corners[0] - _truth(m, lay)[0], axis=-1)
    assert err.max() < 0.1, err  # same order (a wrong order is off by ~100 px)


def test_edge_refinement_removes_subpix_inward_bias():
    lay = Layout.single(0, 0.08, "36h11")
    m = _view(0.5, 20.0, 35.0)
    img = _finish(render_frame(m, CAM, lay), 0.5, 1.0, np.random.default_rng(3))
    truth = _truth(m, lay)[0]
    inward = (truth.mean(0) - truth) / np.linalg.norm(truth.mean(0) - truth, axis=1)[:, None]
    bias = {}
    for refine in ("edges", "subpix"):
        _, c = TagDetector(refine=refine).detect(img)
        bias[refine] = float(np.mean(np.sum((c[0] - truth) * inward, axis=1)))
    assert bias["subpix"] > 0.1  # the documented bias this refinement exists for
    assert abs(bias["edges"]) < 0.03


def test_refinements_agree_with_truth():
    lay = Layout.single(0, 0.08, "36h11")
    m = _view(0.5, -25.0, 5.0)
    img = _finish(render_frame(m, CAM, lay), 0.5, 1.0, np.random.default_rng(1))
    truth = _truth(m, lay)[0]
    # measured: edges ~0.01 px, subpix 0.1-0.3 px inward, apriltag ~0.1 px, none ~0.5 px
    for refine, tol in (("edges", 0.1), ("subpix", 0.5), ("apriltag", 0.5), ("none", 1.5)):
        ids, corners = TagDetector(refine=refine).detect(img)
        assert ids.tolist() == [0]
        off = corners[0] - truth
        shift = 0.5 if refine == "none" else 0.1  # unrefined corners are pixel-quantised
        assert np.abs(off.mean(axis=0)).max() < shift, (refine, off)  # no half-pixel offset
        assert np.linalg.norm(off, axis=-1).max() < tol, (refine, off)


def test_renderer_draws_official_tags_opencv_bug_accounted():
    """OpenCV 5.1's drawing is rotated 180 deg from the official tags; our texture is not."""
    tex, _ = tag_texture(5, "36h11", cell_px=10)
    raw = cv2.aruco.generateImageMarker(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11), 5, 80)
    inner = tex[10:-10, 10:-10]
    if OPENCV_CORNER_SHIFT == 2:
        assert np.array_equal(inner, raw[::-1, ::-1])
        assert not np.array_equal(inner, raw)
    assert cv2.__version__.startswith("5.1.0"), "re-measure OPENCV_CORNER_SHIFT for this OpenCV"


def _reference_corners(path):
    out = []
    for line in path.read_text().splitlines():
        nums = [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?", line)]
        if len(nums) == 9:
            out.append(np.array(nums[1:]).reshape(4, 2))
    return out


def test_opencv_corners_match_apriltag_library_on_real_photos(shared_data):
    """The AprilTag C library's corners (bottom-left, bottom-right, top-right, top-left; its
    pixel convention +0.5) against ours after the order and offset conversion."""
    folder = shared_data / "apriltag" / "apriltag-photos"
    matched = 0
    errs: list[float] = []
    for img_path in sorted(folder.glob("*.jpg")):
        ref = _reference_corners(img_path.with_suffix(".txt"))
        ref = [r[[3, 2, 1, 0]] - 0.5 for r in ref]
        ids, corners = TagDetector().detect(cv2.imread(str(img_path)))
        for c in corners:
            d = [np.linalg.norm(r.mean(0) - c.mean(0)) for r in ref]
            j = int(np.argmin(d))
            if d[j] > 3.0:
                continue  # a tag only one of the detectors found
            err = np.linalg.norm(ref[j] - c, axis=-1)
            edge = np.linalg.norm(c[1] - c[0])
            assert err.max() < 0.2 * edge, (img_path.name, err)  # a wrong order: ~1 edge off
            errs.extend(err)
            matched += 1
    assert matched >= 15
    assert np.median(errs) < 0.75  # small JPEG tags: the two libraries agree to < 1 px


_PUPIL_SCRIPT = r"""
import numpy as np, sys
sys.path.insert(0, {root!r})
from camsmooth.apriltag.detect import TagDetector
img = np.load({path!r})
ids, c = TagDetector(backend="pupil", family="{family}").detect(img)
np.save({out!r}, np.concatenate([ids[:, None].astype(float), c.reshape(len(ids), -1)], 1))
"""


@pytest.mark.parametrize("family", ["16h5", "36h11"])
def test_pupil_backend_agrees_with_opencv(tmp_path, family):
    pytest.importorskip("pupil_apriltags")
    lay = Layout.single(7, 0.08, family)
    m = _view(0.45, 30.0, -40.0)
    img = _finish(render_frame(m, CAM, lay), 0.5, 1.0, np.random.default_rng(2))
    np.save(tmp_path / "img.npy", img)
    # pupil-apriltags and OpenCV's AprilTag code share C symbols: one process each
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[2])
    script = _PUPIL_SCRIPT.format(root=root, path=str(tmp_path / "img.npy"),
                                  out=str(tmp_path / "out.npy"), family=family)
    subprocess.run([sys.executable, "-c", script], check=True, timeout=120)
    res = np.load(tmp_path / "out.npy")
    assert res[:, 0].tolist() == [7]
    pupil = res[0, 1:].reshape(4, 2)
    ids, cv = TagDetector(family=family).detect(img)
    assert np.linalg.norm(pupil - cv[0], axis=-1).max() < 0.5
    assert np.linalg.norm(pupil - _truth(m, lay)[0], axis=-1).max() < 0.5


def test_bad_configuration():
    with pytest.raises(CamsmoothError, match="unknown tag family"):
        TagDetector(family="99h9")
    with pytest.raises(CamsmoothError, match="unknown detector"):
        TagDetector(backend="magic")
    with pytest.raises(CamsmoothError, match="refinement"):
        TagDetector(refine="best")
    assert family_name("tag36h11") == "36h11"


def test_no_tags_and_colour_input():
    det = TagDetector()
    ids, corners = det.detect(np.full((120, 160, 3), 128, np.uint8))
    assert ids.shape == (0,) and corners.shape == (0, 4, 2)
    import pickle

    det2 = pickle.loads(pickle.dumps(det))  # picklable after use (workers)
    assert det2._impl is None
