"""Layout mode: the consensus of several tags weighs each by how well it fixes the camera.

Rendered FRC-like scenes (:func:`field_frame`): 6.5 in (0.1651 m) tag36h11 tags, 1280x720,
f = 1000 px, WPILib-style world (x along the field, z up, metres); images rendered from the
TRUE tag poses, solved with the SURVEYED layout (:func:`process_frame`, as the pipeline runs
it). A near tag at about 1 m against two far tags at 6-8 m whose survey is off together (the
user's report: a camera at 0.76 m came out far higher, following the far pair).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from camsmooth.apriltag.ambiguity import rotation_angle
from camsmooth.apriltag.detect import TagDetector
from camsmooth.apriltag.layouts import WPI_FROM_CS, Layout, tag_corners
from camsmooth.apriltag.pipeline import FrameResult, process_frame
from camsmooth.apriltag.pose import layout_candidates, project, tag_candidates, tag_weights
from camsmooth.apriltag.sources import Frame
from camsmooth.errors import CamsmoothError
from camsmooth.geometry import rotations as rt
from camsmooth.geometry.aim import look_at
from camsmooth.synth.tag_images import _finish, render_frame
from camsmooth.synth.tags import TAG_CAMERA

CAM = TAG_CAMERA  # 1280x720, f = 1000 px
FRC_TAG = 0.1651  # metres
NEAR, FAR = 1, (2, 3)  # tag ids of the near/far scenes


def tag_pose(position, yaw_deg: float) -> np.ndarray:
    """world_from_tag (camsmooth tag frame) of a WPILib tag facing the direction ``yaw_deg``."""
    m = np.eye(4)
    m[:3, :3] = rt.matrix_from_quat(rt.quat_from_axis_angle([0.0, 0.0, 1.0], np.radians(yaw_deg)))
    m[:3, :3] = m[:3, :3] @ WPI_FROM_CS
    m[:3, 3] = position
    return m


def rigid(shift, axis, angle_deg: float, pivot) -> np.ndarray:
    """A 4x4 world motion: rotate ``angle_deg`` about ``axis`` through ``pivot``, then shift."""
    m = np.eye(4)
    m[:3, :3] = rt.matrix_from_quat(rt.quat_from_axis_angle(np.asarray(axis, float),
                                                            np.radians(angle_deg)))
    m[:3, 3] = np.asarray(pivot) - m[:3, :3] @ np.asarray(pivot) + np.asarray(shift)
    return m


@dataclass
class Scene:
    """``truth`` renders the image, ``surveyed`` solves it; ``world_from_cam`` is the truth."""

    truth: Layout
    surveyed: Layout
    world_from_cam: np.ndarray


def scene(tags: dict[int, np.ndarray], camera: np.ndarray, target, bad: dict[int, np.ndarray]
          ) -> Scene:
    """Tags ``{id: world_from_tag}``, the camera centre and what it looks at; ``bad``: the
    survey error (a 4x4 world motion) of some ids. The layout rows run from the farthest tag
    to the nearest: the renderer paints in row order and has no depth test."""
    far_first = sorted(tags, key=lambda i: -np.linalg.norm(tags[i][:3, 3] - np.asarray(camera)))
    ids = np.array(far_first)
    true = np.array([tags[i] for i in ids])
    surveyed = np.array([bad[i] @ tags[i] if i in bad else tags[i] for i in ids])
    m = np.eye(4)
    q = look_at(np.asarray(camera, float)[None], np.asarray(target, float)[None])[0]
    m[:3, :3] = rt.matrix_from_quat(q)
    m[:3, 3] = camera
    sizes = np.full(len(ids), FRC_TAG)
    return Scene(Layout(ids, true, sizes, "36h11", "truth"),
                 Layout(ids, surveyed, sizes, "36h11", "surveyed"), m)


def observe(sc: Scene, seed: int = 0) -> FrameResult:
    """Render ``sc`` (blur 0.5 px, noise 2 grey levels), detect and solve it as the pipeline does."""
    img = _finish(render_frame(sc.world_from_cam, CAM, sc.truth), 0.5, 2.0,
                  np.random.default_rng(seed))
    return process_frame(Frame(0, "f", 0.0, img), detector=TagDetector(), camera=CAM,
                         layout=sc.surveyed)


def pose_error(cand, m: np.ndarray) -> tuple[float, float]:
    """(position error in metres, rotation error in degrees) of the best candidate."""
    return (float(np.linalg.norm(cand.c[0] - m[:3, 3])),
            float(np.degrees(rotation_angle(cand.R_wc[0], m[:3, :3]))))


def field_frame(rng: np.random.Generator, mis_surveyed: bool = True) -> Scene:
    """A random FRC-like frame: camera 0.55-1 m high looking down the field (+x); a near tag
    0.8-1.3 m ahead, turned up to 25 degrees; two tags 0.5-1.5 m apart on a wall 6-8 m away.
    ``mis_surveyed``: both far tags' survey is off by one rigid motion (10-15 cm up or down,
    up to 5 cm sideways, 2-3 degrees about a horizontal axis through the pair), so that
    they agree with each other and not with the near tag. Placements where a tag (with its
    white border) would leave the image or overlap another are drawn again."""
    while True:
        h = rng.uniform(0.55, 1.0)
        dn = rng.uniform(0.8, 1.3)
        near = [dn, rng.uniform(-0.3, 0.3) * dn, h + rng.uniform(-0.15, 0.15) * dn]
        df = rng.uniform(6.0, 8.0)
        mid = np.array([df, rng.uniform(-0.25, 0.25) * df, h + rng.uniform(-0.08, 0.12) * df])
        gap = rng.uniform(0.5, 1.5)
        yaw = 180.0 + rng.uniform(-20, 20)
        tags = {NEAR: tag_pose(near, 180.0 + rng.uniform(-25, 25)),
                FAR[0]: tag_pose(mid + [0, gap / 2, 0], yaw),
                FAR[1]: tag_pose(mid - [0, gap / 2, 0], yaw)}
        bad = {}
        if mis_surveyed:
            a = rng.uniform(0, 2 * np.pi)
            shift = [rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05),
                     rng.choice([-1, 1]) * rng.uniform(0.10, 0.15)]
            motion = rigid(shift, [np.cos(a), np.sin(a), 0.0], rng.uniform(2.0, 3.0), mid)
            bad = {i: motion for i in FAR}
        target = [10.0, rng.uniform(-0.5, 0.5), h + rng.uniform(-0.3, 0.3)]
        sc = scene(tags, [0.0, 0.0, h], target, bad)
        if _apart_and_inside(sc):
            return sc


def _apart_and_inside(sc: Scene, margin: float = 8.0) -> bool:
    """Every tag's image box (white border included) inside the image and apart from the others."""
    m = sc.world_from_cam
    R_cw = m[:3, :3].T
    border = 10.0 / 8.0  # tag36h11: 8 cells of black square, one white cell each side
    local = tag_corners(FRC_TAG * border)
    world = np.einsum("kij,cj->kci", sc.truth.world_from_tag[:, :3, :3], local)
    world += sc.truth.world_from_tag[:, None, :3, 3]
    uv = project(CAM.K, R_cw[None], (-R_cw @ m[:3, 3])[None], world)[0]
    lo, hi = uv.min(axis=1) - margin, uv.max(axis=1) + margin
    if not (np.isfinite(uv).all() and (lo >= 0).all() and (hi < [CAM.width, CAM.height]).all()):
        return False
    overlap = (lo[:, None] < hi[None]) & (lo[None] < hi[:, None])
    return not (overlap.all(axis=-1) & ~np.eye(len(uv), dtype=bool)).any()


def four_tag_frame(rng: np.random.Generator, bad_row: int = 0) -> Scene:
    """Four tags 2.2-3.6 m ahead on either side of a camera 0.6-1 m high, each turned up to 20
    degrees; the survey of tag ``10 + bad_row`` is off by 12-15 cm (mostly up or down) and 2
    degrees. Redrawn until the tags are apart and inside the image."""
    while True:
        h = rng.uniform(0.6, 1.0)
        d = rng.uniform(2.2, 3.6, 4)
        side = rng.permutation([-1.0, -0.35, 0.35, 1.0]) * rng.uniform(0.6, 0.8)
        tags = {10 + k: tag_pose([d[k], side[k] * d[k] * 0.45, h + rng.uniform(-0.25, 0.25) * d[k]],
                                 180.0 + rng.uniform(-20, 20)) for k in range(4)}
        shift = [rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05),
                 rng.choice([-1, 1]) * rng.uniform(0.12, 0.15)]
        a = rng.uniform(0, 2 * np.pi)
        motion = rigid(shift, [np.cos(a), np.sin(a), 0.0], 2.0, tags[10 + bad_row][:3, 3])
        sc = scene(tags, [0.0, 0.0, h], [5.0, rng.uniform(-0.3, 0.3), h], {10 + bad_row: motion})
        if _apart_and_inside(sc):
            return sc


def report_scene(mis_surveyed: bool) -> Scene:
    """The report's frame: camera at 0.76 m; near tag 1 m ahead, far pair at 7 m (0.6 m apart,
    like a speaker's two tags) surveyed 12 cm high and tilted 3 degrees."""
    tags = {NEAR: tag_pose([1.0, 0.25, 0.6], 190.0),
            FAR[0]: tag_pose([7.0, -0.6, 1.3], 180.0), FAR[1]: tag_pose([7.0, -1.2, 1.3], 180.0)}
    motion = rigid([0.0, 0.0, 0.12], [0.0, 1.0, 0.0], 3.0, [7.0, -0.9, 1.3])
    bad = {i: motion for i in FAR} if mis_surveyed else {}
    return scene(tags, [0.0, 0.0, 0.76], [10.0, 0.0, 1.2], bad)


def test_near_tag_is_not_outvoted_by_two_mis_surveyed_far_tags():
    sc = report_scene(mis_surveyed=True)
    r = observe(sc)
    assert r.ids.tolist() == [NEAR, *FAR]
    # the trap is real: alone, the far pair agree with each other on a wrong camera
    far_only = layout_candidates(r.ids[1:], r.corners[1:], sc.surveyed, CAM)
    assert sorted(far_only.used.tolist()) == list(FAR)
    assert abs(far_only.c[0, 2] - 0.76) > 0.10
    cand = r.candidates
    assert cand.used.tolist() == [NEAR] and sorted(cand.rejected.tolist()) == list(FAR)
    dpos, drot = pose_error(cand, sc.world_from_cam)
    assert dpos < 0.02 and drot < 0.5, (dpos, drot)
    assert abs(cand.c[0, 2] - 0.76) < 0.02  # the camera height
    alone = layout_candidates(r.ids[:1], r.corners[:1], sc.surveyed, CAM)  # the near tag alone
    np.testing.assert_allclose(cand.c[0], alone.c[0], atol=1e-6)


def test_control_with_a_correct_survey_uses_all_three():
    sc = report_scene(mis_surveyed=False)
    cand = observe(sc).candidates
    assert cand.used.tolist() == [NEAR, *FAR] and len(cand.rejected) == 0
    dpos, drot = pose_error(cand, sc.world_from_cam)
    assert dpos < 0.02 and drot < 0.5, (dpos, drot)
    assert cand.rms[0] < 1.0


@pytest.mark.parametrize("bad_id", [12, 10], ids=["a far one", "the nearest one"])
def test_three_good_tags_reject_the_mis_surveyed_fourth(bad_id):
    """Four tags at 2.2-3.4 m, one surveyed 15 cm low and 2 degrees off. Tag 10 is the nearest
    (2.2 m) but weighs less than the other three together: it is still the odd one out."""
    tags = {10: tag_pose([2.2, 0.3, 0.5], 195.0), 11: tag_pose([3.0, -0.5, 1.0], 180.0),
            12: tag_pose([3.4, 0.6, 1.2], 170.0), 13: tag_pose([3.2, -1.1, 0.6], 185.0)}
    motion = rigid([0.0, 0.05, -0.15], [1.0, 0.0, 0.0], 2.0, tags[bad_id][:3, 3])
    sc = scene(tags, [0.0, 0.0, 0.8], [4.0, 0.0, 0.8], {bad_id: motion})
    r = observe(sc, seed=3)
    assert r.ids.tolist() == [10, 11, 12, 13]
    _, t, err = tag_candidates(r.corners, np.full(4, FRC_TAG), CAM.K)
    w = tag_weights(r.corners, np.linalg.norm(t[:, 0], axis=1), err[:, 0])
    assert w[0] == 1.0 and w[0] < w[1:].sum()  # the premise: tag 10 weighs most, not most of all
    cand = r.candidates
    assert cand.rejected.tolist() == [bad_id]
    assert sorted(cand.used.tolist()) == sorted(set(tags) - {bad_id})
    dpos, drot = pose_error(cand, sc.world_from_cam)
    assert dpos < 0.03 and drot < 0.5, (dpos, drot)


@settings(max_examples=12, derandomize=True, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(0, 3))
def test_three_good_tags_outvote_a_mis_surveyed_one_anywhere(seed, bad_row):
    """Random four-tag frames at 2.2-3.6 m: whichever tag is mis-surveyed is the one rejected."""
    sc = four_tag_frame(np.random.default_rng(seed), bad_row)
    r = observe(sc, seed=seed % 1000)
    assert r.ids.tolist() == [10, 11, 12, 13]
    cand = r.candidates
    assert cand.rejected.tolist() == [10 + bad_row]
    dpos, drot = pose_error(cand, sc.world_from_cam)
    assert dpos < 0.03 and drot < 0.5, (dpos, drot)


@settings(max_examples=20, derandomize=True, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_the_best_constrained_near_tag_wins(seed):
    """Random field placements: whenever the near tag constrains the camera better than the
    two far tags together (their weights, from the detected corners), the pose is the near
    tag's (within 3 cm and 1 degree of the truth) and the far pair is rejected."""
    sc = field_frame(np.random.default_rng(seed))
    r = observe(sc, seed=seed % 1000)
    assert r.ids.tolist() == [NEAR, *FAR]
    _, t, err = tag_candidates(r.corners, np.full(3, FRC_TAG), CAM.K)
    w = tag_weights(r.corners, np.linalg.norm(t[:, 0], axis=1), err[:, 0])
    assert w[0] > w[1] + w[2]  # the premise: the near tag is the best-constrained
    cand = r.candidates
    assert cand.used.tolist() == [NEAR] and sorted(cand.rejected.tolist()) == list(FAR)
    dpos, drot = pose_error(cand, sc.world_from_cam)
    assert dpos < 0.03 and drot < 1.0, (dpos, drot)


def test_tag_weights_follow_size_angle_and_fit():
    """Twice as far: a quarter (as the apparent area); seen at 70 degrees: less than face-on;
    an own RMS error of 1.2 px against 0.1 px (floored at 0.3): a quarter."""
    face = np.diag([1.0, -1.0, -1.0])  # cam_from_tag of a tag seen face-on
    tilt = face @ rt.matrix_from_quat(rt.quat_from_axis_angle([0.0, 1.0, 0.0], np.radians(70)))
    R = np.stack([face, face, tilt, face])
    t = np.array([[0, 0, 2.0], [0, 0, 4.0], [0, 0, 2.0], [0, 0, 2.0]])
    local = tag_corners(FRC_TAG)
    uv = np.stack([project(CAM.K, R[k:k + 1], t[k:k + 1], local)[0] for k in range(4)])
    w = tag_weights(uv, np.linalg.norm(t, axis=1), np.array([0.1, 0.1, 0.1, 1.2]))
    assert w[0] == 1.0
    assert w[1] == pytest.approx(0.25, rel=0.01)
    assert w[2] < 0.6
    assert w[3] == pytest.approx(0.25, rel=1e-9)
    # a corner set with no area (a degenerate detection) carries no weight
    assert tag_weights(np.zeros((1, 4, 2)), np.array([1.0]), np.array([0.1])).tolist() == [0.0]


@pytest.mark.parametrize("ids,corners,match", [
    (np.array([1, 2]), np.zeros((3, 4, 2)), r"shape \(2, 4, 2\)"),
    (np.array([[1, 2]]), np.zeros((2, 4, 2)), "1-D array of integers"),
    (np.array([1.5, 2.0]), np.zeros((2, 4, 2)), "1-D array of integers"),
    (np.array([1, 2]), np.full((2, 4, 2), np.nan), "finite"),
])
def test_bad_input_is_one_camsmooth_error(ids, corners, match):
    lay = report_scene(False).surveyed
    with pytest.raises(CamsmoothError, match=match):
        layout_candidates(ids, corners, lay, CAM)
    with pytest.raises(CamsmoothError, match="reject_px"):
        layout_candidates(np.array([1]), np.zeros((1, 4, 2)), lay, CAM, reject_px=0.0)
