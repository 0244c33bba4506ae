"""Tag layouts: where each tag is in the world.

**camsmooth's tag frame** (used by every layout, by single-tag mode and by the renderer):
origin at the tag centre, x to the right and y up as the official tag image is seen, z out of
the tag face towards the viewer. A tag of edge ``size`` (the black square, metres) has its
corners, in the detectors' order (official top-left, top-right, bottom-right, bottom-left;
see :mod:`camsmooth.apriltag.detect`), at ``(-s, s, 0), (s, s, 0), (s, -s, 0), (-s, -s, 0)``
with ``s = size / 2`` -- OpenCV's ``SOLVEPNP_IPPE_SQUARE`` order.

A :class:`Layout` stores ``world_from_tag`` (4x4) per tag id. Readers:

* WPILib field layouts, both schemas (``field-tags`` and the classic ``tags`` + ``field``).
  WPILib's tag frame has x out of the face, y to the viewer's right, z up; so camsmooth's
  (x, y, z) are WPILib's (y, z, x). WPILib files carry no tag size: pass ``tag_size``.
* camsmooth's simple JSON::

      {"family": "36h11", "tag_size": 0.1,
       "tags": [{"id": 0, "position": [x, y, z], "quaternion": [w, x, y, z], "size": 0.1}]}

  (``quaternion`` wxyz, world_from_tag in camsmooth's tag frame; ``size`` optional per tag).
* an OpenCV grid board::

      {"grid_board": {"markers_x": 4, "markers_y": 3, "marker_length": 0.04,
                      "marker_separation": 0.01, "first_id": 0, "family": "36h11",
                      "tags_rotated_180": false}}

  in OpenCV's board frame (origin at marker 0's outer corner, x right, y down, z into the
  board). ``tags_rotated_180``: true for a board drawn by OpenCV 5.1.0's ``generateImage``,
  whose tags are rotated from the official images; false (default) for official tag images.
"""

from __future__ import annotations

import functools
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.apriltag.detect import family_name
from camsmooth.errors import CamsmoothError, InputError, shown
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt
from camsmooth.io.text import read_json_object
from camsmooth.lazy import optional_import

__all__ = ["Layout", "TAG_CORNERS", "tag_corners", "read_layout", "write_layout", "grid_board"]

#: unit tag corners (half-size 1) in camsmooth's tag frame, detector order
TAG_CORNERS = np.array([[-1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, -1.0, 0.0], [-1.0, -1.0, 0.0]])

#: camsmooth tag axes expressed in WPILib's tag frame (columns): x_cs = y_wpi, y_cs = z_wpi,
#: z_cs = x_wpi
WPI_FROM_CS = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def tag_corners(size: float) -> NDArray[np.float64]:
    """The 4 corners ``(4, 3)`` of a tag of edge ``size`` in its own frame."""
    return TAG_CORNERS * (0.5 * float(size))


MAX_TAG_ID = 65535  # tagStandard52h13, the largest AprilTag family, numbers 48714 tags


def _whole(value: object, name: str) -> int:
    """A JSON value that must be a whole number (``2.7`` markers is a mistake, not 2)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value):
        raise ValueError(f"{name} must be a whole number, got {shown(value)}")
    return int(value)


@dataclass(frozen=True, eq=False)
class Layout:
    """Tag poses in one world frame: ``ids (M,)``, ``world_from_tag (M, 4, 4)``, ``sizes (M,)``."""

    ids: NDArray[np.int64]
    world_from_tag: NDArray[np.float64]
    sizes: NDArray[np.float64]
    family: str | None = None
    name: str = ""

    def __post_init__(self) -> None:
        raw = np.asarray(self.ids, dtype=object).reshape(-1)
        bad = [i for i in raw.tolist() if not 0 <= int(i) <= MAX_TAG_ID]
        if bad:  # 10**30 would overflow int64; no family numbers tags that far
            raise CamsmoothError(f"layout {self.name}: tag id {shown(bad[0])} is not one of 0 to "
                                 f"{MAX_TAG_ID} (the largest tag family's)")
        ids = np.asarray(self.ids, dtype=np.int64).reshape(-1)
        if len(np.unique(ids)) != len(ids):
            dup = ids[np.argmax([np.sum(ids == i) > 1 for i in ids])]
            raise CamsmoothError(f"layout {self.name}: tag id {dup} appears twice")
        if not (np.asarray(self.sizes) > 0).all():
            raise CamsmoothError(f"layout {self.name}: tag sizes must be positive")
        object.__setattr__(self, "ids", ids)

    def __len__(self) -> int:
        return len(self.ids)

    @functools.cached_property
    def _rows(self) -> dict[int, int]:
        return {int(i): r for r, i in enumerate(self.ids)}

    def index(self, ids: ArrayLike) -> NDArray[np.intp]:
        """Row of each id in the layout, -1 for ids it does not have."""
        ids = np.asarray(ids, dtype=np.int64).reshape(-1)
        if len(ids) <= 16:  # the per-frame case: a few tags, a dict is faster than sorting
            rows = self._rows
            return np.array([rows.get(int(i), -1) for i in ids], dtype=np.intp)
        order = np.argsort(self.ids)
        pos = np.searchsorted(self.ids[order], ids)
        pos = np.clip(pos, 0, max(len(self.ids) - 1, 0))
        rows = order[pos] if len(self.ids) else np.zeros(len(ids), np.intp)
        ok = (self.ids[rows] == ids) if len(self.ids) else np.zeros(len(ids), bool)
        return np.where(ok, rows, -1)

    def corners(self, rows: ArrayLike | None = None) -> NDArray[np.float64]:
        """World coordinates ``(K, 4, 3)`` of the corners of the tags at ``rows`` (default all)."""
        rows = np.arange(len(self)) if rows is None else np.asarray(rows)
        local = TAG_CORNERS[None] * (0.5 * self.sizes[rows])[:, None, None]
        m = self.world_from_tag[rows]
        return np.einsum("kij,kcj->kci", m[:, :3, :3], local) + m[:, None, :3, 3]

    @classmethod
    def single(cls, tag_id: int, size: float, family: str | None = None) -> Layout:
        """One tag at the world origin: the world is that tag's frame."""
        return cls(np.array([tag_id]), np.eye(4)[None], np.array([float(size)]), family,
                   f"tag {tag_id}")

    def to_json(self) -> dict[str, Any]:
        """camsmooth's simple layout JSON (see the module docstring)."""
        q = rt.quat_from_matrix(self.world_from_tag[:, :3, :3]) if len(self) else np.zeros((0, 4))
        tags = [
            {"id": int(i), "position": [float(v) for v in m[:3, 3]],
             "quaternion": [float(v) for v in qq], "size": float(s)}
            for i, m, qq, s in zip(self.ids, self.world_from_tag, q, self.sizes, strict=True)
        ]
        out: dict[str, Any] = {"format": "camsmooth-tag-layout", "frame": "camsmooth tag frame: "
                               "x right, y up, z out of the face; world_from_tag; quaternion wxyz"}
        if self.family:
            out["family"] = self.family
        out["tags"] = tags
        return out


def _pose(position: ArrayLike, rotation: NDArray[np.float64]) -> NDArray[np.float64]:
    m = np.eye(4)
    m[:3, :3] = rotation
    m[:3, 3] = position
    return m


def _num(d: Any, key: str, where: str, path: Path) -> float:
    try:
        v = float(d[key])
    except (KeyError, TypeError, ValueError):
        raise InputError(f"{where}: missing or non-numeric {key!r}", path) from None
    if not np.isfinite(v):
        raise InputError(f"{where}: {key!r} is not finite", path)
    return v


def _wpilib(doc: dict[str, Any], path: Path, tag_size: float | None) -> Layout:
    tags = doc.get("field-tags", doc.get("tags"))
    if tag_size is None:
        raise CamsmoothError(f"{path}: a WPILib layout has no tag size; give `tag_size` (metres)")
    ids, poses = [], []
    for k, tag in enumerate(tags):
        where = f"tag #{k}"
        try:
            tid = int(tag["ID"])
            tr = tag["pose"]["translation"]
            qd = tag["pose"]["rotation"]["quaternion"]
        except (KeyError, TypeError, ValueError):
            raise InputError(f"{where}: needs ID, pose.translation, pose.rotation.quaternion",
                             path) from None
        p = [_num(tr, a, f"tag {tid}", path) for a in "xyz"]
        q = np.array([_num(qd, a, f"tag {tid}", path) for a in "WXYZ"])
        if np.linalg.norm(q) < 1e-9:
            raise InputError(f"tag {tid}: zero quaternion", path)
        r_w_wpi = rt.matrix_from_quat(qt.normalize(q))
        ids.append(tid)
        poses.append(_pose(p, r_w_wpi @ WPI_FROM_CS))
    name = str(doc.get("name", path.stem))
    return Layout(np.array(ids), np.array(poses).reshape(-1, 4, 4),
                  np.full(len(ids), float(tag_size)), None, name)


def _simple(doc: dict[str, Any], path: Path, tag_size: float | None) -> Layout:
    default = doc.get("tag_size", tag_size)
    family = doc.get("family")
    ids, poses, sizes = [], [], []
    for k, tag in enumerate(doc["tags"]):
        try:
            tid = int(tag["id"])
            p = np.array(tag.get("position", [0, 0, 0]), dtype=float).reshape(3)
            q = np.array(tag.get("quaternion", [1, 0, 0, 0]), dtype=float).reshape(4)
        except (KeyError, TypeError, ValueError):
            raise InputError(f"tag #{k}: needs 'id', 'position' [x,y,z], 'quaternion' [w,x,y,z]",
                             path) from None
        size = tag.get("size", default)
        if size is None:
            raise InputError(f"tag {tid}: no size (give 'size' or 'tag_size' in the file, or `tag_size`)",
                             path)
        if not (np.isfinite(p).all() and np.isfinite(q).all()) or np.linalg.norm(q) < 1e-9:
            raise InputError(f"tag {tid}: position/quaternion not finite or zero", path)
        ids.append(tid)
        poses.append(_pose(p, rt.matrix_from_quat(qt.normalize(q))))
        sizes.append(float(size))
    return Layout(np.array(ids), np.array(poses).reshape(-1, 4, 4), np.array(sizes),
                  family_name(family) if family else None, str(doc.get("name", path.stem)))


def grid_board(markers_x: int, markers_y: int, marker_length: float, marker_separation: float,
               first_id: int = 0, family: str = "36h11", tags_rotated_180: bool = False) -> Layout:
    """An OpenCV ``cv2.aruco.GridBoard`` as a layout, in OpenCV's board frame.

    The marker corners come from OpenCV's own board (``getObjPoints``); ids run row by row
    from ``first_id``. See the module docstring for ``tags_rotated_180``.
    """
    cv2 = optional_import("cv2", "OpenCV grid boards")

    from camsmooth.apriltag.detect import OPENCV_CORNER_SHIFT, opencv_dictionary

    # OpenCV asserts each of these (a SystemError through its bindings), a gap of 0 included
    if (markers_x < 1 or markers_y < 1 or not 0 < marker_length < 1e6 or not 0 < marker_separation < 1e6
            or markers_x * markers_y > MAX_TAG_ID):
        raise CamsmoothError("grid board needs markers_x, markers_y >= 1, marker_length > 0 and "
                             "marker_separation > 0 (metres; OpenCV's boards have a gap between markers)")
    n = markers_x * markers_y
    dictionary = opencv_dictionary(family)
    available = len(dictionary.bytesList)
    if first_id < 0 or first_id + n > available:
        raise CamsmoothError(f"grid board of {markers_x}x{markers_y} markers from id {first_id}: the "
                             f"{family_name(family)} family has ids 0 to {available - 1} only")
    board = cv2.aruco.GridBoard((markers_x, markers_y), float(marker_length),
                                float(marker_separation), dictionary,
                                np.arange(first_id, first_id + n))
    obj = np.array(board.getObjPoints(), dtype=np.float64).reshape(n, 4, 3)
    # getObjPoints is in the cell's TL, TR, BR, BL order (x right, y down, z into the board).
    # Official tags printed upright have that corner order; OpenCV 5.1's drawing is rotated.
    if tags_rotated_180:
        obj = np.roll(obj, -OPENCV_CORNER_SHIFT, axis=1) if OPENCV_CORNER_SHIFT else obj
    centres = obj.mean(axis=1)
    x_axis = obj[:, 1] - obj[:, 0]
    y_axis = obj[:, 0] - obj[:, 3]
    r = np.stack([x_axis, y_axis, np.cross(x_axis, y_axis)], axis=-1)
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    m = np.tile(np.eye(4), (n, 1, 1))
    m[:, :3, :3] = r
    m[:, :3, 3] = centres
    return Layout(board.getIds().reshape(-1).astype(np.int64), m,
                  np.full(n, float(marker_length)), family_name(family),
                  f"grid board {markers_x}x{markers_y}")


def read_layout(path: str | os.PathLike[str], tag_size: float | None = None) -> Layout:
    """Read a layout file (WPILib, camsmooth simple JSON or grid board; see module docstring).

    ``tag_size`` (metres) is required for WPILib files and is the default size elsewhere.
    """
    path = Path(path)
    doc = read_json_object(path, "layout file", missing="no such layout file")
    if "grid_board" in doc:
        g = doc["grid_board"]
        try:
            return grid_board(_whole(g["markers_x"], "markers_x"), _whole(g["markers_y"], "markers_y"),
                              float(g["marker_length"]), float(g.get("marker_separation", 0.0)),
                              _whole(g.get("first_id", 0), "first_id"),
                              str(g.get("family", "36h11")), bool(g.get("tags_rotated_180", False)))
        except (KeyError, TypeError, ValueError, OverflowError) as exc:
            raise InputError(f"grid_board: needs markers_x, markers_y, marker_length ({exc})",
                             path) from None
        except InputError:
            raise
        except CamsmoothError as exc:  # a board the family cannot number
            raise InputError(f"grid_board: {exc}", path) from None
    tags = doc.get("field-tags", doc.get("tags"))
    if not isinstance(tags, list) or not tags:
        raise InputError("no tags: expected 'field-tags' or 'tags' (a non-empty list), or "
                         "'grid_board'", path)
    if isinstance(tags[0], dict) and "ID" in tags[0]:
        return _wpilib(doc, path, tag_size)
    return _simple(doc, path, tag_size)


def write_layout(layout: Layout, path: str | os.PathLike[str]) -> None:
    """Write ``layout`` as camsmooth's simple JSON, atomically."""
    from camsmooth.io.atomic import write_text

    write_text(path, json.dumps(layout.to_json(), indent=1) + "\n")
