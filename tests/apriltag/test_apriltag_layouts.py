"""Layouts: WPILib (both schemas), camsmooth JSON, OpenCV grid boards."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from camsmooth.apriltag.layouts import Layout, grid_board, read_layout, write_layout
from camsmooth.errors import CamsmoothError, InputError
from camsmooth.geometry import rotations as rt


def _wpilib_files(shared_data):
    folder = shared_data / "apriltag" / "wpilib-layouts"
    return [(folder / n, folder / "classic" / n) for n in ("2023-chargedup.json",
                                                            "2024-crescendo.json")]


def test_wpilib_schemas_agree(shared_data):
    for new, classic in _wpilib_files(shared_data):
        a = read_layout(new, tag_size=0.1651)
        b = read_layout(classic, tag_size=0.1651)
        assert len(a) == len(b) >= 8
        assert a.ids.tolist() == b.ids.tolist()
        np.testing.assert_allclose(a.world_from_tag, b.world_from_tag, atol=1e-12)


def test_wpilib_corners_match_the_measured_tag_frame(shared_data):
    """data/README: in the WPILib tag frame (x out of the wall) OpenCV 5.1's corner order is
    (0,+s,-s), (0,-s,-s), (0,-s,+s), (0,+s,+s); OpenCV's order is the official one rolled by
    2 (detect.OPENCV_CORNER_SHIFT), so ours is that list rolled by 2."""
    new, _ = _wpilib_files(shared_data)[1]
    doc = json.loads(new.read_text())
    s = 0.1651 / 2
    opencv_order = np.array([[0, s, -s], [0, -s, -s], [0, -s, s], [0, s, s]])
    ours = np.roll(opencv_order, -2, axis=0)
    lay = read_layout(new, tag_size=0.1651)
    for tag in doc["field-tags"]:
        q = tag["pose"]["rotation"]["quaternion"]
        R = rt.matrix_from_quat(np.array([q["W"], q["X"], q["Y"], q["Z"]]))
        p = np.array([tag["pose"]["translation"][a] for a in "xyz"])
        expect = ours @ R.T + p
        got = lay.corners(lay.index([tag["ID"]]))[0]
        np.testing.assert_allclose(got, expect, atol=1e-9)


def test_wpilib_needs_tag_size(shared_data):
    new, _ = _wpilib_files(shared_data)[0]
    with pytest.raises(CamsmoothError, match="tag size"):
        read_layout(new)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(0, 586), min_size=1, max_size=6, unique=True),
       st.floats(0.01, 1.0), st.integers(0, 2**31 - 1))
def test_simple_json_round_trip(tmp_path_factory, ids, size, seed):
    rng = np.random.default_rng(seed)
    n = len(ids)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    m = np.tile(np.eye(4), (n, 1, 1))
    m[:, :3, :3] = rt.matrix_from_quat(q)
    m[:, :3, 3] = rng.normal(size=(n, 3))
    lay = Layout(np.array(ids), m, np.full(n, size), "36h11", "x")
    path = tmp_path_factory.mktemp("lay") / "layout.json"
    write_layout(lay, path)
    back = read_layout(path)
    assert back.ids.tolist() == ids and back.family == "36h11"
    np.testing.assert_allclose(back.world_from_tag, m, atol=1e-12)
    np.testing.assert_allclose(back.corners(), lay.corners(), atol=1e-12)
    # a tag's corners are a square of the given size, in the tag plane
    c = back.corners()
    np.testing.assert_allclose(np.linalg.norm(c[:, 1] - c[:, 0], axis=-1), size, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(c[:, 2] - c[:, 0], axis=-1), size * np.sqrt(2),
                               rtol=1e-12)


def test_grid_board_matches_opencv_board():
    lay = grid_board(4, 3, 0.04, 0.01, first_id=5)
    board = cv2.aruco.GridBoard((4, 3), 0.04, 0.01,
                                cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11),
                                np.arange(5, 17))
    obj = np.array(board.getObjPoints()).reshape(-1, 4, 3)
    assert lay.ids.tolist() == list(range(5, 17))
    np.testing.assert_allclose(lay.corners(), obj, atol=1e-7)  # upright official tags
    rot = grid_board(4, 3, 0.04, 0.01, first_id=5, tags_rotated_180=True)
    np.testing.assert_allclose(rot.corners(), np.roll(obj, -2, axis=1), atol=1e-7)


def test_grid_board_from_file(tmp_path):
    p = tmp_path / "board.json"
    p.write_text(json.dumps({"grid_board": {"markers_x": 2, "markers_y": 2,
                                            "marker_length": 0.05, "marker_separation": 0.01}}))
    lay = read_layout(p)
    assert len(lay) == 4 and lay.family == "36h11"


@pytest.mark.parametrize("text,match", [
    ("{not json", "invalid JSON"),
    ("[1, 2]", "JSON object"),
    ('{"tags": []}', "no tags"),
    ('{"tags": [{"id": 1}]}', "no size"),
    ('{"tag_size": 0.1, "tags": [{"id": 1}, {"id": 1}]}', "appears twice"),
    ('{"tag_size": 0.1, "tags": [{"id": 1, "quaternion": [0, 0, 0, 0]}]}', "zero"),
    ('{"tags": [{"ID": 1, "pose": {}}]}', "needs ID"),
    ('{"grid_board": {"markers_x": 0, "markers_y": 2, "marker_length": 0.1}}', "grid board"),
])
def test_bad_layout_files(tmp_path, text, match):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(CamsmoothError, match=match) as exc:
        read_layout(p, tag_size=0.1 if "ID" in text else None)
    assert "\n" not in str(exc.value)
    if isinstance(exc.value, InputError):
        assert str(p) in str(exc.value)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such layout"):
        read_layout(tmp_path / "nope.json")


def test_index_of_unknown_ids():
    lay = grid_board(2, 1, 0.05, 0.01, first_id=3)
    assert lay.index([4, 3, 9]).tolist() == [1, 0, -1]
