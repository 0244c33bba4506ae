"""The text files of a COLMAP model (``cameras.txt``, ``images.txt``, ``rigs.txt``,
``frames.txt``), read into tables and checked, with the line of each record for messages.

Text files hold the same fields as the binary ones, one record a line (an image is two
lines: the record, then its 2D points); sensor types are words there (``CAMERA``).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from camsmooth.errors import InputError
from camsmooth.io.colmap.tables import FrameTable, ImageTable, PoseTable, RigTable, _rows
from camsmooth.io.colmap.values import check_values
from camsmooth.io.text import is_number

_SENSOR_TYPES = {b"CAMERA": 0, b"IMU": 1}


def _text_records(path: Path) -> Iterator[tuple[int, list[bytes]]]:
    """``(line number, fields)`` of each line that is not empty or a comment."""
    with open(path, "rb") as fh:
        for lineno, raw in enumerate(fh, start=1):
            line = raw.strip()
            if line and not line.startswith(b"#"):
                yield lineno, line.split()


def _number_error(path: Path, lineno: int, expected: str, n: int) -> InputError:
    return InputError(f"expected '{expected}', found {n} fields or a field that is not a number",
                      path, lineno)


def _text_cameras(path: Path) -> np.ndarray:
    ids = []
    for lineno, f in _text_records(path):
        try:
            ids.append(int(f[0]))
        except ValueError:
            raise _number_error(path, lineno, "CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]",
                                len(f)) from None
    return _rows(ids, np.int64)


def _is_image_record(f: list[bytes]) -> bool:
    """Whether the fields of a line are an image record (``IMAGE_ID QW QX QY QZ TX TY TZ
    CAMERA_ID NAME``) that cannot be a 2D points line (``(X Y POINT3D_ID)*``, numbers in
    threes): COLMAP writes its names with an extension, never as a number."""
    if len(f) < 10 or (len(f) % 3 == 0 and all(is_number(x) for x in f)):
        return False
    try:
        int(f[0]), [float(x) for x in f[1:8]], int(f[8])
    except ValueError:
        return False
    return not is_number(f[9])


def _text_images(path: Path) -> ImageTable:
    """images.txt: the record lines (each is followed by its 2D points line, whatever it holds,
    as COLMAP reads them; but an image record there is refused: a file written without the
    points lines would lose every other image)."""
    ids, cams, vals, names, lines = [], [], [], [], []
    expected = "IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME"
    with open(path, "rb") as fh:
        points_line = False
        for lineno, raw in enumerate(fh, start=1):
            if points_line:
                points_line = False
                if _is_image_record(raw.split()):
                    # pycolmap would take it for points and drop every other image, silently
                    raise InputError(f"an image record where the 2D points line of image {ids[-1]} "
                                     f"(line {lines[-1]}) belongs: images.txt gives every image two "
                                     "lines, the second empty when it has no points", path, lineno)
                continue
            line = raw.strip()
            if not line or line.startswith(b"#"):
                continue
            f = line.split()
            try:
                if len(f) < 10:
                    raise ValueError
                iid, v, cid = int(f[0]), [float(x) for x in f[1:8]], int(f[8])
            except ValueError:
                raise _number_error(path, lineno, expected, len(f)) from None
            try:
                names.append(f[9].decode("utf-8"))
            except UnicodeDecodeError:
                raise InputError(f"image {iid}: its name {f[9]!r} is not UTF-8 text", path,
                                 lineno) from None
            ids.append(iid)
            cams.append(cid)
            vals.append(v)
            lines.append(lineno)
            points_line = True
    v = _rows(vals, np.float64, 7)
    return ImageTable(_rows(ids, np.int64), _rows(cams, np.int64), tuple(names),
                      PoseTable(path, v[:, :4], v[:, 4:], _rows(lines, np.int64)))


def _sensor_type(word: bytes) -> int:
    return _SENSOR_TYPES.get(word.upper(), -1)


def _text_rigs(path: Path) -> RigTable:
    rows, poses, lines = [], [], []
    identity = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    expected = ("RIG_ID NUM_SENSORS REF_SENSOR_TYPE REF_SENSOR_ID "
                "SENSORS[] as (SENSOR_TYPE SENSOR_ID HAS_POSE [QW QX QY QZ TX TY TZ])")
    for lineno, f in _text_records(path):
        try:
            rid, ns = int(f[0]), int(f[1])
            pos = 2
            for k in range(ns):
                kind, sid = _sensor_type(f[pos]), int(f[pos + 1])
                has_pose, pose = False, identity
                pos += 2
                if k > 0:  # the reference sensor (first) has no pose field
                    has_pose = bool(int(f[pos]))
                    pos += 1
                    if has_pose:
                        pose = [float(x) for x in f[pos:pos + 7]]
                        if len(pose) != 7:
                            raise ValueError
                        pos += 7
                rows.append((rid, kind, sid, has_pose))
                poses.append(pose)
                lines.append(lineno)
        except (ValueError, IndexError):
            raise _number_error(path, lineno, expected, len(f)) from None
    a = _rows(rows, np.int64, 4)
    p = _rows(poses, np.float64, 7)
    return RigTable(a[:, 0], a[:, 1], a[:, 2], a[:, 3].astype(bool),
                    PoseTable(path, p[:, :4], p[:, 4:], _rows(lines, np.int64)))


def _text_frames(path: Path) -> FrameTable:
    ids, rigs, vals, lines = [], [], [], []
    owner, kinds, sensors, data = [], [], [], []
    expected = ("FRAME_ID RIG_ID QW QX QY QZ TX TY TZ NUM_DATA_IDS "
                "DATA_IDS[] as (SENSOR_TYPE SENSOR_ID DATA_ID)")
    for lineno, f in _text_records(path):
        try:
            fid, rid, v, k = int(f[0]), int(f[1]), [float(x) for x in f[2:9]], int(f[9])
            if len(v) != 7 or len(f) < 10 + 3 * k:
                raise ValueError
            for j in range(10, 10 + 3 * k, 3):
                owner.append(len(ids))
                kinds.append(_sensor_type(f[j]))
                sensors.append(int(f[j + 1]))
                data.append(int(f[j + 2]))
        except (ValueError, IndexError):
            raise _number_error(path, lineno, expected, len(f)) from None
        ids.append(fid)
        rigs.append(rid)
        vals.append(v)
        lines.append(lineno)
    v = _rows(vals, np.float64, 7)
    return FrameTable(_rows(ids, np.int64), _rows(rigs, np.int64),
                      PoseTable(path, v[:, :4], v[:, 4:], _rows(lines, np.int64)),
                      _rows(owner, np.int64), _rows(kinds, np.int64), _rows(sensors, np.int64),
                      _rows(data, np.int64))


def _inspect_text(folder: Path) -> None:
    rigs = _text_rigs(folder / "rigs.txt") if (folder / "rigs.txt").is_file() else None
    frames = _text_frames(folder / "frames.txt") if (folder / "frames.txt").is_file() else None
    check_values(folder / "cameras.txt", _text_cameras(folder / "cameras.txt"),
                 _text_images(folder / "images.txt"), rigs, frames)
