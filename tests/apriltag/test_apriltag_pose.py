"""Poses from corners: both IPPE solutions, distortion, layout PnP with rejection."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from camsmooth.apriltag.ambiguity import rotation_angle
from camsmooth.apriltag.detect import TagDetector
from camsmooth.apriltag.layouts import Layout, grid_board
from camsmooth.apriltag.pose import layout_candidates, project, tag_candidates, undistort_corners
from camsmooth.synth.tag_images import _finish, render_frame
from camsmooth.trajectory import Camera

CAM = Camera(640, 480, 600.0, 605.0, 319.5, 241.0)


def _random_view(rng: np.random.Generator, target=(0.0, 0.0, 0.0), dist=(0.3, 1.5)) -> np.ndarray:
    """world_from_cam looking at ``target`` from the +z side of the tag plane."""
    d = rng.uniform(*dist)
    direction = np.array([rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), 1.0])
    c = np.asarray(target) + d * direction / np.linalg.norm(direction)
    z = target - c
    z /= np.linalg.norm(z)
    x = np.cross(z, rng.normal(size=3))
    x /= np.linalg.norm(x)
    m = np.eye(4)
    m[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    m[:3, 3] = c
    return m


def _pix(m: np.ndarray, world: np.ndarray) -> np.ndarray:
    R_cw = m[:3, :3].T
    return project(CAM.K, R_cw[None], (-R_cw @ m[:3, 3])[None], world)[0]


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.02, 0.3))
def test_true_pose_is_one_ippe_candidate(seed, size):
    rng = np.random.default_rng(seed)
    lay = Layout.single(0, size)
    m = _random_view(rng, dist=(5 * size, 20 * size))
    uv = _pix(m, lay.corners())
    cand = layout_candidates(np.array([0]), uv, lay, CAM)
    assert 1 <= len(cand.rms) <= 2
    assert cand.rms[0] < 1e-6  # exact corners: zero residual
    err = rotation_angle(cand.R_wc, m[:3, :3])
    k = int(np.argmin(err))
    assert err[k] < 1e-6
    np.testing.assert_allclose(cand.c[k], m[:3, 3], atol=1e-7 * np.linalg.norm(m[:3, 3]))


def test_ippe_agrees_with_opencv_solvepnp_iterative():
    rng = np.random.default_rng(4)
    lay = Layout.single(0, 0.1)
    m = _random_view(rng, dist=(0.4, 0.6))
    uv = _pix(m, lay.corners())[0] + rng.normal(0, 0.3, (4, 2))
    R, t, e = tag_candidates(uv[None], np.array([0.1]), CAM.K)
    ok, rvec, tvec = cv2.solvePnP(lay.corners()[0], uv, CAM.K, None,
                                  flags=cv2.SOLVEPNP_ITERATIVE,
                                  rvec=cv2.Rodrigues(R[0, 0])[0], tvec=t[0, 0].copy(),
                                  useExtrinsicGuess=True)
    assert ok
    assert rotation_angle(cv2.Rodrigues(rvec)[0], R[0, 0]) < 1e-6
    np.testing.assert_allclose(tvec.ravel(), t[0, 0], atol=1e-8)


def test_distortion_is_removed_before_pnp():
    dist = (-0.25, 0.08, 0.001, -0.002, 0.0)
    cam_d = Camera(640, 480, 600.0, 605.0, 319.5, 241.0, "OPENCV", dist)
    lay = Layout.single(0, 0.1)
    m = _random_view(np.random.default_rng(5), dist=(0.4, 0.6))
    R_cw = m[:3, :3].T
    img_pts, _ = cv2.projectPoints(lay.corners()[0], cv2.Rodrigues(R_cw)[0],
                                   -R_cw @ m[:3, 3], CAM.K, np.array(dist))
    img_pts = img_pts.reshape(1, 4, 2)
    np.testing.assert_allclose(undistort_corners(img_pts, cam_d), _pix(m, lay.corners()),
                               atol=1e-4)
    cand = layout_candidates(np.array([0]), img_pts, lay, cam_d)
    assert rotation_angle(cand.R_wc, m[:3, :3]).min() < 1e-4
    no_d = layout_candidates(np.array([0]), img_pts, lay, CAM)  # ignoring it: worse
    assert rotation_angle(no_d.R_wc, m[:3, :3]).min() > 1e-4 > rotation_angle(cand.R_wc, m[:3, :3]).min()


def test_layout_pnp_rejects_a_moved_tag_and_matches_opencv():
    lay = grid_board(3, 2, 0.05, 0.02, first_id=10)
    rng = np.random.default_rng(6)
    m = _random_view(rng, target=np.array([0.08, 0.06, 0.0]), dist=(0.5, 0.7))
    # camera must look at the board's face (tag z = out of the face = board -z)
    m[:3, :3] = m[:3, :3] @ np.diag([1.0, -1.0, -1.0]) if m[2, 2] > 0 else m[:3, :3]
    m[:3, 3] = np.array([0.08, 0.06, 0.0]) - 0.6 * m[:3, 2]
    world = lay.corners()
    uv = _pix(m, world) + rng.normal(0, 0.2, (len(lay), 4, 2))
    bad = uv.copy()
    bad[2] += np.array([14.0, -9.0])  # tag 12 is not where the layout says
    cand = layout_candidates(lay.ids, bad, lay, CAM, reject_px=3.0)
    assert cand.rejected.tolist() == [12]
    assert sorted(cand.used.tolist()) == [10, 11, 13, 14, 15]
    assert len(cand.rms) == 1 and cand.rms[0] < 1.0
    assert np.degrees(rotation_angle(cand.R_wc[0], m[:3, :3])) < 0.5  # 0.2 px noise
    # peer: OpenCV's iterative PnP over the same agreeing corners
    keep = np.array([0, 1, 3, 4, 5])
    ok, rvec, tvec = cv2.solvePnP(world[keep].reshape(-1, 3), bad[keep].reshape(-1, 2), CAM.K,
                                  None, flags=cv2.SOLVEPNP_SQPNP)
    ok, rvec, tvec = cv2.solvePnP(world[keep].reshape(-1, 3), bad[keep].reshape(-1, 2), CAM.K,
                                  None, rvec=rvec, tvec=tvec, useExtrinsicGuess=True,
                                  flags=cv2.SOLVEPNP_ITERATIVE)  # the least-squares optimum
    R_wc = cv2.Rodrigues(rvec)[0].T
    assert np.degrees(rotation_angle(R_wc, cand.R_wc[0])) < 1e-3
    np.testing.assert_allclose(-R_wc @ tvec.ravel(), cand.c[0], atol=1e-5)


def test_unknown_tags_and_single_layout_tag():
    lay = grid_board(2, 1, 0.05, 0.01)
    m = _random_view(np.random.default_rng(7), target=np.array([0.025, 0.025, 0]))
    m[:3, :3] = m[:3, :3] @ np.diag([1.0, -1.0, -1.0]) if m[2, 2] > 0 else m[:3, :3]
    m[:3, 3] = np.array([0.025, 0.025, 0.0]) - 0.5 * m[:3, 2]
    uv = _pix(m, lay.corners())
    cand = layout_candidates(np.array([0, 77]), uv[:1].repeat(2, 0), lay, CAM)
    assert cand.unknown.tolist() == [77] and cand.used.tolist() == [0]
    assert rotation_angle(cand.R_wc, m[:3, :3]).min() < 1e-6
    empty = layout_candidates(np.array([99]), uv[:1], lay, CAM)
    assert len(empty.rms) == 0 and empty.unknown.tolist() == [99]


@pytest.mark.parametrize("rotated", [False, True])
def test_rendered_board_pose(rotated):
    """Render an upright-tag board and read it back; a board declared as drawn rotated
    (OpenCV 5.1 generateImage) must be rendered as such to give the same pose."""
    lay = grid_board(3, 2, 0.04, 0.01, tags_rotated_180=rotated)
    cam = Camera(480, 360, 450.0, 450.0, 239.5, 179.5)
    m = np.eye(4)
    m[:3, :3] = cv2.Rodrigues(np.array([0.25, -0.3, 0.1]))[0]
    m[:3, 3] = np.array([0.07, 0.045, 0.0]) - 0.35 * m[:3, 2]
    img = _finish(render_frame(m, cam, lay), 0.5, 1.0, np.random.default_rng(0))
    ids, corners = TagDetector().detect(img)
    assert sorted(ids.tolist()) == list(range(6))
    cand = layout_candidates(ids, corners, lay, cam)
    assert len(cand.rejected) == 0
    assert np.degrees(rotation_angle(cand.R_wc[0], m[:3, :3])) < 0.1
    assert np.linalg.norm(cand.c[0] - m[:3, 3]) < 0.002
