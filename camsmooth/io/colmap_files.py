"""The files of a COLMAP model folder: finding them, checking them, and reading the 3D points.

pycolmap reads cameras, rigs, frames and images (the parts with structure); this module adds
what pycolmap does not do well for camsmooth:

* :func:`locate_model` finds the model files (``.bin`` preferred over ``.txt``, as COLMAP
  does) and names the missing file when a model is incomplete;
* :func:`check_binary_model` walks the record structure of every binary file and reports a
  truncated or padded file by name (pycolmap silently reads a truncated ``cameras.bin`` and
  fails on others with messages such as ``std::bad_alloc``);
* :func:`check_values` refuses, naming the file and the image, what pycolmap lets through or
  reports obscurely: a NaN, infinite or zero rotation quaternion and a non-finite translation
  as the file holds them (pycolmap normalises quaternions silently), image names that are
  not UTF-8, a model without cameras, an image, rig or frame naming a camera, rig or image
  the model does not have (pycolmap: ``Rig with ID 1 does not exist``, ``Check failed``);
* :func:`read_points3d` reads only ``xyz`` and colour of ``points3D.bin`` / ``.txt`` into
  arrays, without building a Python object per point (tracks are skipped);
* :func:`load_reconstruction` runs pycolmap on the model without its points file and, for
  binary models, without the 2D points of images.bin (checked here, and not needed for
  poses), so that neither is read twice nor held in memory by pycolmap.

Memory: a file is read into one ``bytes`` object and its fields are read through numpy views
of it (a structured dtype over records of one size, a sliding window gathered at record
starts), never through per-byte index arrays; 2D point ids are counted a chunk at a time.

Binary layout (COLMAP ``reconstruction_io_binary.cc``; little endian): every file starts
with a ``uint64`` record count. cameras: ``int32 id, int32 model, uint64 w, uint64 h,
double params[n(model)]``. rigs: ``uint32 id, uint32 n_sensors, [int32 type, uint32 id]
(reference), then per other sensor int32 type, uint32 id, uint8 has_pose, [7 doubles]``.
frames: ``uint32 id, uint32 rig, 7 doubles, uint32 n, n x (int32, uint32, uint64)``.
images: ``uint32 id, 7 doubles, uint32 camera, name NUL-terminated, uint64 n,
n x (double x, double y, uint64 point3D_id)``. points3D: ``uint64 id, 3 doubles, 3 uint8,
double error, uint64 n, n x (uint32 image, uint32 point2D)``. The 7 doubles of a pose are
``qw, qx, qy, qz, tx, ty, tz``. Text files hold the same fields, one record a line (an image
is two lines: the record, then its 2D points); sensor types are words there (``CAMERA``).

Which poses pycolmap uses: with ``frames`` the frames' ``rig_from_world`` composed with the
rigs' ``sensor_from_rig`` (the poses in images.bin/.txt are then ignored); without it (COLMAP
3 models), the images' own ``cam_from_world``. :func:`check_values` checks those.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import struct
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from camsmooth.errors import InputError
from camsmooth.trajectory import PointCloud

__all__ = ["MAX_CENTRE_DISTANCE", "locate_model", "check_binary_model", "check_values",
           "read_points3d", "load_reconstruction", "ImageTable", "RigTable", "FrameTable",
           "PoseTable"]

PARTS = ("cameras", "images", "points3D")
OPTIONAL = ("rigs", "frames")

_U64 = struct.Struct("<Q")
_U32 = struct.Struct("<I")
_NO_POINT = np.iinfo(np.uint64).max  # point3D_id of a 2D point without a 3D point
_CAMERA = 0  # COLMAP's SensorType::CAMERA (binary); "CAMERA" in text files
_SENSOR_TYPES = {b"CAMERA": 0, b"IMU": 1}
# A quaternion normalises to a rotation without under- or overflow only in this norm range;
# outside it (COLMAP writes unit quaternions) the record is corrupt, not a pose.
_QUAT_NORM = (1e-6, 1e6)
# The farthest a camera centre (or a rig's, or a sensor from its rig) may lie from the origin,
# in model units. Beyond it a double resolves less than 2e-4 of a unit (relative precision
# 2.2e-16), too coarse for camera motion, and the fit's squares and cubes of coordinates
# overflow near 1e308: such a centre is a corrupt value (a tvec of 1e308), not a
# reconstruction (ECEF coordinates in metres stay below 1e7).
MAX_CENTRE_DISTANCE = 1e12
# Fixed-size records and record heads (packed, little endian).
_IMAGE_HEAD = np.dtype([("id", "<u4"), ("q", "<f8", 4), ("t", "<f8", 3), ("camera", "<u4")])
_POINT2D = np.dtype([("xy", "<f8", 2), ("point3D_id", "<u8")])
_FRAME_HEAD = np.dtype([("id", "<u4"), ("rig", "<u4"), ("q", "<f8", 4), ("t", "<f8", 3),
                        ("n", "<u4")])
_DATA_ID = np.dtype([("type", "<i4"), ("sensor", "<u4"), ("data", "<u8")])
_CHUNK = 1 << 20  # 2D point ids counted per pass (8 MB of them)


def locate_model(path: str | os.PathLike[str]) -> tuple[Path, str]:
    """``(folder, ext)`` of the COLMAP model at ``path``; ``ext`` is ``".bin"`` or ``".txt"``.

    ``path`` is the model folder (``sparse/0``), a file inside it, or a folder holding
    ``sparse/0`` or ``0`` (the usual COLMAP project layouts). ``points3D`` may be missing
    (the model then has no points); ``cameras`` and ``images`` must be there.
    """
    p = Path(path)
    if not p.exists():
        raise InputError("no such file or folder", p)
    if p.is_file():
        p = p.parent
    candidates = [p, p / "sparse" / "0", p / "0", p / "sparse"]
    for folder in candidates:
        for ext in (".bin", ".txt"):
            have = [part for part in PARTS if (folder / f"{part}{ext}").is_file()]
            if not have:
                continue
            missing = [f"{part}{ext}" for part in ("cameras", "images") if part not in have]
            if missing:
                raise InputError(
                    f"incomplete COLMAP model: {', '.join(missing)} missing "
                    f"(found {', '.join(f'{h}{ext}' for h in have)})", folder,
                )
            return folder, ext
    raise InputError(
        "not a COLMAP model: no cameras.bin/images.bin (or .txt) in the folder "
        "(nor in sparse/0 below it)", p,
    )


class _Reader:
    """Bounds-checked cursor over the bytes of one binary model file."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.buf = path.read_bytes()
        self.pos = 0

    def need(self, n: int, what: str) -> None:
        if self.pos + n > len(self.buf):
            raise InputError(
                f"truncated file: {what} needs {n} bytes at offset {self.pos}, "
                f"but the file has {len(self.buf)}", self.path,
            )

    def u64(self, what: str) -> int:
        self.need(8, what)
        v = _U64.unpack_from(self.buf, self.pos)[0]
        self.pos += 8
        return v

    def u32(self, what: str) -> int:
        self.need(4, what)
        v = _U32.unpack_from(self.buf, self.pos)[0]
        self.pos += 4
        return v

    def skip(self, n: int, what: str) -> None:
        self.need(n, what)
        self.pos += n

    def count(self, record_min: int, what: str) -> int:
        n = self.u64(f"the number of {what}")
        if n * record_min > len(self.buf) - self.pos:
            raise InputError(
                f"truncated or corrupt file: it announces {n} {what} but has only "
                f"{len(self.buf) - self.pos} bytes after the count", self.path,
            )
        return n

    def end(self) -> None:
        if self.pos != len(self.buf):
            raise InputError(
                f"corrupt file: {len(self.buf) - self.pos} unexpected bytes after the last "
                f"record (offset {self.pos})", self.path,
            )


# -- tables of what the files say, before pycolmap reads them ---------------------------


@dataclass(frozen=True)
class PoseTable:
    """One pose per record as the file writes it (``q`` wxyz ``(n, 4)``, ``t`` ``(n, 3)``;
    not normalised), with the text line of each record (``None`` for binary files)."""

    path: Path
    q: np.ndarray
    t: np.ndarray
    lines: np.ndarray | None = None

    def line(self, i: int) -> int | None:
        return None if self.lines is None else int(self.lines[i])


@dataclass(frozen=True)
class ImageTable:
    """images.bin/.txt: ids, camera ids, names and ``cam_from_world`` poses."""

    ids: np.ndarray
    camera_ids: np.ndarray
    names: tuple[str, ...]
    poses: PoseTable


@dataclass(frozen=True)
class RigTable:
    """rigs.bin/.txt, one row per sensor (reference sensors too, with ``has_pose`` false):
    the rig id, sensor type and id, and ``sensor_from_rig``."""

    rig_ids: np.ndarray
    types: np.ndarray
    sensor_ids: np.ndarray
    has_pose: np.ndarray
    poses: PoseTable


@dataclass(frozen=True)
class FrameTable:
    """frames.bin/.txt: ids, rig ids and ``rig_from_world`` per frame; then one row per data
    id: the frame's row index, sensor type, sensor id and data id (an image id for a camera)."""

    ids: np.ndarray
    rig_ids: np.ndarray
    poses: PoseTable
    data_frame: np.ndarray
    data_type: np.ndarray
    data_sensor: np.ndarray
    data_id: np.ndarray


def _rows(a: list, dtype: object, width: int | None = None) -> np.ndarray:
    out = np.array(a, dtype=dtype)
    return out.reshape(-1, width) if width else out.reshape(-1)


# -- binary files ---------------------------------------------------------------------------


def _num_params() -> dict[int, int]:
    import pycolmap

    out = {}
    for name, mid in pycolmap.CameraModelId.__members__.items():
        if name == "INVALID":
            continue
        out[int(mid)] = len(pycolmap.Camera.create_from_model_id(0, mid, 1.0, 1, 1).params)
    return out


def _check_cameras(path: Path) -> np.ndarray:
    """Walk cameras.bin; return the camera ids."""
    r = _Reader(path)
    nparams = _num_params()
    n = r.count(24, "cameras")
    ids = np.empty(n, dtype=np.int64)
    for i in range(n):
        r.need(24, f"camera {i + 1} of {n}")
        cid, model = struct.unpack_from("<ii", r.buf, r.pos)
        if model not in nparams:
            raise InputError(f"camera {cid} (record {i + 1}): unknown camera model id {model}",
                             path)
        ids[i] = cid
        r.skip(24 + 8 * nparams[model], f"camera {i + 1} of {n}")
    r.end()
    return ids


def check_cameras_file(path: Path) -> np.ndarray:
    """Walk a ``cameras.bin`` (refusing a truncated, padded or unknown-model file by name);
    the camera ids."""
    return _check_cameras(path)


def _check_rigs(path: Path) -> RigTable:
    r = _Reader(path)
    n = r.count(8, "rigs")
    rows: list[tuple[int, int, int, bool]] = []
    poses: list[tuple[float, ...]] = []
    identity = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for i in range(n):
        what = f"rig {i + 1} of {n}"
        rid = r.u32(what)
        ns = r.u32(what)
        if ns > 0:
            r.need(8, what)
            rows.append((rid, *struct.unpack_from("<iI", r.buf, r.pos), False))
            poses.append(identity)
            r.pos += 8
        for _ in range(max(ns - 1, 0)):
            r.need(9, what)
            kind, sid, has_pose = struct.unpack_from("<iIB", r.buf, r.pos)
            r.pos += 9
            pose = identity
            if has_pose:
                r.need(56, what)
                pose = struct.unpack_from("<7d", r.buf, r.pos)
                r.pos += 56
            rows.append((rid, kind, sid, bool(has_pose)))
            poses.append(pose)
    r.end()
    a = _rows(rows, np.int64, 4)
    p = _rows(poses, np.float64, 7)
    return RigTable(a[:, 0], a[:, 1], a[:, 2], a[:, 3].astype(bool),
                    PoseTable(path, p[:, :4], p[:, 4:]))


def _check_frames(path: Path) -> FrameTable:
    r = _Reader(path)
    n = r.count(68, "frames")
    buf, size = r.buf, len(r.buf)
    if n and size >= 76:
        # Usually every frame has the same number of data ids (one per sensor): then the
        # records have one size and one structured view reads them all.
        k0 = _U32.unpack_from(buf, 8 + 64)[0]
        if 8 + n * (68 + 16 * k0) == size:
            record = np.dtype([("head", _FRAME_HEAD), ("data", _DATA_ID, (k0,))])
            rec = np.frombuffer(buf, dtype=record, count=n, offset=8)
            if (rec["head"]["n"] == k0).all():
                return _frame_table(path, rec["head"], rec["data"].reshape(-1),
                                    np.repeat(np.arange(n), k0))
    heads = np.empty(n, dtype=_FRAME_HEAD)
    data: list[np.ndarray] = []
    pos = 8
    unpack = _U32.unpack_from
    for i in range(n):
        if pos + 68 > size:
            raise InputError(f"truncated file: frame {i + 1} of {n} starts at offset {pos} "
                             f"of {size}", path)
        k = unpack(buf, pos + 64)[0]
        if pos + 68 + 16 * k > size:
            raise InputError(f"truncated file: frame {i + 1} of {n} runs past the end", path)
        heads[i] = np.frombuffer(buf, dtype=_FRAME_HEAD, count=1, offset=pos)[0]
        data.append(np.frombuffer(buf, dtype=_DATA_ID, count=k, offset=pos + 68))
        pos += 68 + 16 * k
    r.pos = pos
    r.end()
    counts = heads["n"].astype(np.int64)
    flat = np.concatenate(data) if data else np.empty(0, dtype=_DATA_ID)
    return _frame_table(path, heads, flat, np.repeat(np.arange(n), counts))


def _frame_table(path: Path, heads: np.ndarray, data: np.ndarray, owner: np.ndarray) -> FrameTable:
    return FrameTable(heads["id"].astype(np.int64), heads["rig"].astype(np.int64),
                      PoseTable(path, np.array(heads["q"]), np.array(heads["t"])),
                      owner, data["type"].astype(np.int64), data["sensor"].astype(np.int64),
                      data["data"].astype(np.int64))


@dataclass(frozen=True)
class _ImagesFile:
    """images.bin in memory, with where each record starts, where its name ends (at the
    NUL) and how many 2D points follow (``(n,)`` int64 each)."""

    path: Path
    buf: bytes
    starts: np.ndarray
    name_ends: np.ndarray
    counts: np.ndarray

    @property
    def points2d_starts(self) -> np.ndarray:
        return self.name_ends + 9


def _check_images(path: Path) -> _ImagesFile:
    """Walk images.bin: every record must fit, and the last end at the end of the file."""
    r = _Reader(path)
    n = r.count(69, "images")
    buf, size = r.buf, len(r.buf)
    starts = [0] * n
    ends = [0] * n
    counts = [0] * n
    find = buf.find
    unpack = _U64.unpack_from
    pos = 8
    for i in range(n):
        end = find(b"\0", pos + 64) if pos + 64 <= size else -1
        if end < 0 or end + 9 > size:
            raise InputError(f"truncated file: image {i + 1} of {n} (offset {pos}) runs past "
                             f"the end ({size} bytes)", path)
        k = unpack(buf, end + 1)[0]
        starts[i], ends[i], counts[i] = pos, end, k
        pos = end + 9 + 24 * k
    if pos > size:
        raise InputError(f"truncated file: the 2D points of image {n} of {n} run past the end",
                         path)
    r.pos = pos
    r.end()
    return _ImagesFile(path, buf, np.array(starts, dtype=np.int64),
                       np.array(ends, dtype=np.int64), np.array(counts, dtype=np.int64))


def _gather(buf: bytes, starts: np.ndarray, width: int) -> np.ndarray:
    """``(len(starts), width)`` uint8: the bytes at each start (one copy of those bytes only;
    the window view itself allocates nothing)."""
    raw = np.frombuffer(buf, dtype=np.uint8)
    if len(starts) == 0:
        return np.zeros((0, width), dtype=np.uint8)
    return sliding_window_view(raw, width)[starts]


def _image_table(f: _ImagesFile) -> ImageTable:
    head = np.ascontiguousarray(_gather(f.buf, f.starts, _IMAGE_HEAD.itemsize)).view(_IMAGE_HEAD)
    head = head.reshape(-1)
    ids = head["id"].astype(np.int64)
    names = []
    for i, (a, b) in enumerate(zip((f.starts + 64).tolist(), f.name_ends.tolist(), strict=True)):
        raw = f.buf[a:b]
        try:
            names.append(raw.decode("utf-8"))
        except UnicodeDecodeError:
            raise InputError(f"image {int(ids[i])}: its name {raw!r} is not UTF-8 text",
                             f.path) from None
    return ImageTable(ids, head["camera"].astype(np.int64), tuple(names),
                      PoseTable(f.path, np.array(head["q"]), np.array(head["t"])))


def _track_lengths(f: _ImagesFile, n_points: int) -> np.ndarray | None:
    """Observations per 3D point id, counted from images.bin (``None`` if ids are sparse:
    larger than ``8 n_points + 1024``, or if there are more points than 2D points).

    In a consistent model this is each point's track length in points3D.bin. The ids are read
    through a structured view of each image's 2D points, a chunk of images at a time.
    """
    if n_points == 0 or n_points > int(f.counts.sum()):  # every point has an observation
        return None
    bound = 8 * n_points + 1024
    lengths = np.zeros(bound, dtype=np.uint32)  # a wrong count only fails the hint's proof
    pending: list[np.ndarray] = []
    size = 0

    def flush() -> bool:
        ids = np.concatenate(pending)
        pending.clear()
        ids = ids[ids != _NO_POINT]
        if not len(ids):
            return True
        if int(ids.max()) >= bound:
            return False
        counts = np.bincount(ids.astype(np.intp))
        lengths[:len(counts)] += counts.astype(np.uint32)
        return True

    for start, k in zip(f.points2d_starts.tolist(), f.counts.tolist(), strict=True):
        if not k:
            continue
        pending.append(np.frombuffer(f.buf, dtype=_POINT2D, count=k, offset=start)["point3D_id"])
        size += k
        if size >= _CHUNK:
            if not flush():
                return None
            size = 0
    if pending and not flush():
        return None
    return lengths


def _images_without_points2d(f: _ImagesFile) -> bytes:
    """images.bin with every image's 2D points dropped (count 0): what pycolmap needs for
    poses, names and cameras."""
    buf, none = f.buf, _U64.pack(0)
    parts = [buf[:8]]
    for a, b in zip(f.starts.tolist(), f.name_ends.tolist(), strict=True):
        parts.append(buf[a:b + 1])
        parts.append(none)
    return b"".join(parts)


def _points_count(folder: Path) -> int:
    """The record count at the head of points3D.bin; 0 without the file or when the file
    cannot hold that many records (it is reported when the points are read)."""
    path = folder / "points3D.bin"
    if not path.is_file():
        return 0
    with open(path, "rb") as fh:
        head = fh.read(8)
    n = _U64.unpack(head)[0] if len(head) == 8 else 0
    return n if 8 + 51 * n <= path.stat().st_size else 0


@dataclass(frozen=True)
class _BinaryModel:
    hint: np.ndarray | None
    images_bin: bytes


def _inspect_binary(folder: Path) -> _BinaryModel:
    """Walk and check every binary file (structure, then values)."""
    cameras = _check_cameras(folder / "cameras.bin")
    rigs = _check_rigs(folder / "rigs.bin") if (folder / "rigs.bin").is_file() else None
    frames = _check_frames(folder / "frames.bin") if (folder / "frames.bin").is_file() else None
    f = _check_images(folder / "images.bin")
    check_values(folder / "cameras.bin", cameras, _image_table(f), rigs, frames)
    return _BinaryModel(_track_lengths(f, _points_count(folder)),
                        _images_without_points2d(f))


def check_binary_model(folder: Path) -> np.ndarray | None:
    """Walk every binary file of the model in ``folder``; raise :class:`InputError` naming
    the first file that is truncated, padded or structurally impossible, or whose values
    :func:`check_values` refuses.

    Returns the number of observations of each 3D point id seen in images.bin (a hint that
    lets :func:`read_points3d` find the point records without walking them), or ``None``.
    """
    return _inspect_binary(folder).hint


# -- text files -----------------------------------------------------------------------------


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


def _text_images(path: Path) -> ImageTable:
    """images.txt: the record lines (each is followed by its 2D points line, whatever it holds,
    as COLMAP reads them)."""
    ids, cams, vals, names, lines = [], [], [], [], []
    expected = "IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME"
    with open(path, "rb") as fh:
        points_line = False
        for lineno, raw in enumerate(fh, start=1):
            if points_line:
                points_line = False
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


# -- values ---------------------------------------------------------------------------------


def _fmt(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{float(x):.6g}" for x in v) + ")"


def _check_poses(poses: PoseTable, describe: Callable[[int], str]) -> None:
    """Refuse the first record whose quaternion is not finite or not near unit length
    (:data:`_QUAT_NORM`; zero included) or whose translation is not finite or longer than
    :data:`MAX_CENTRE_DISTANCE` (a rotation keeps lengths: the centre is as far)."""
    q, t = poses.q, poses.t
    if not len(q):
        return
    with np.errstate(all="ignore"):
        big = np.abs(q).max(axis=1)
        norm = big * np.linalg.norm(q / np.where(big > 0, big, 1.0)[:, None], axis=1)
        finite_q = np.isfinite(q).all(axis=1)
        bad_q = ~finite_q | ~((norm >= _QUAT_NORM[0]) & (norm <= _QUAT_NORM[1]))
        finite_t = np.isfinite(t).all(axis=1)
        big = np.abs(t).max(axis=1)
        length = big * np.linalg.norm(t / np.where(big > 0, big, 1.0)[:, None], axis=1)
        bad_t = ~finite_t | ~(length <= MAX_CENTRE_DISTANCE)
    bad = bad_q | bad_t
    if not bad.any():
        return
    i = int(np.argmax(bad))
    if not finite_q[i]:
        what = f"its rotation quaternion (qw, qx, qy, qz) = {_fmt(q[i])} is not finite"
    elif bad_q[i]:
        zero = "zero" if norm[i] == 0 else f"of norm {norm[i]:.3g}"
        what = (f"its rotation quaternion (qw, qx, qy, qz) = {_fmt(q[i])} is {zero}: "
                "no rotation")
    elif not finite_t[i]:
        what = f"its translation (tx, ty, tz) = {_fmt(t[i])} is not finite"
    else:
        what = (f"its translation (tx, ty, tz) = {_fmt(t[i])} is {length[i]:.3g} long, beyond "
                f"{MAX_CENTRE_DISTANCE:.0e}: a corrupt value, not a pose")
    raise InputError(f"{describe(i)}: {what}", poses.path, poses.line(i))


def _missing(values: np.ndarray, have: np.ndarray) -> int | None:
    """Index of the first of ``values`` not in ``have``, or ``None``."""
    out = ~np.isin(values, have)
    return int(np.argmax(out)) if out.any() else None


def _list(ids: np.ndarray, most: int = 8) -> str:
    u = np.unique(ids)
    more = f", ... ({len(u)} in all)" if len(u) > most else ""
    return ", ".join(str(int(x)) for x in u[:most]) + more


def check_values(cameras_path: Path, cameras: np.ndarray, images: ImageTable,
                 rigs: RigTable | None, frames: FrameTable | None) -> None:
    """Refuse, as one :class:`InputError` naming the file, the record and what is wrong:

    * a model without cameras, and an image whose camera is not in the cameras file;
    * with rigs: a rig sensor camera that is not in the cameras file; with frames: a frame
      of a rig the rigs file does not have, a frame listing an image that images does not
      have, or listing it as another camera's than the image says;
    * a pose pycolmap would use (see the module notes) with a NaN, infinite or zero
      quaternion (or one far from unit length), or a translation that is not finite or
      longer than :data:`MAX_CENTRE_DISTANCE`.

    Names that are not UTF-8 are refused while the tables are read.
    """
    if len(cameras) == 0:
        raise InputError("the model has no cameras", cameras_path)
    name_of = dict(zip(images.ids.tolist(), images.names, strict=True))
    cams = cameras_path.name

    def image(i: int) -> str:
        return f"image {int(images.ids[i])} {images.names[i]!r}"

    i = _missing(images.camera_ids, cameras)
    if i is not None:
        raise InputError(f"{image(i)} refers to camera {int(images.camera_ids[i])}, which "
                         f"{cams} does not have (its cameras: {_list(cameras)})",
                         images.poses.path, images.poses.line(i))
    if rigs is not None:
        cam_rows = np.flatnonzero(rigs.types == _CAMERA)
        j = _missing(rigs.sensor_ids[cam_rows], cameras)
        if j is not None:
            k = int(cam_rows[j])
            raise InputError(f"rig {int(rigs.rig_ids[k])} has camera {int(rigs.sensor_ids[k])} "
                             f"as a sensor, which {cams} does not have", rigs.poses.path,
                             rigs.poses.line(k))
    if frames is None:
        _check_poses(images.poses, image)
        return
    _check_frame_links(frames, images, rigs, name_of)

    def frame(i: int) -> str:
        mine = frames.data_id[(frames.data_frame == i) & (frames.data_type == _CAMERA)]
        shown = ", ".join(f"{int(d)} {name_of.get(int(d), '?')!r}" for d in mine[:3])
        return f"frame {int(frames.ids[i])} (image {shown})" if len(mine) else \
            f"frame {int(frames.ids[i])}"

    _check_poses(frames.poses, frame)
    if rigs is not None:
        def sensor(k: int) -> str:
            sid = int(rigs.sensor_ids[k])
            mine = images.ids[images.camera_ids == sid]
            seen = f", the pose of image {int(mine[0])} {name_of[int(mine[0])]!r} and others" \
                if len(mine) else ""
            return f"rig {int(rigs.rig_ids[k])}, sensor {sid} (sensor_from_rig{seen})"

        _check_poses(rigs.poses, sensor)


def _check_frame_links(frames: FrameTable, images: ImageTable, rigs: RigTable | None,
                       name_of: dict[int, str]) -> None:
    """Frames name rigs and images the model has, each image as its own camera's."""
    path = frames.poses.path
    if rigs is not None:
        i = _missing(frames.rig_ids, rigs.rig_ids)
        if i is not None:
            raise InputError(f"frame {int(frames.ids[i])} is of rig {int(frames.rig_ids[i])}, "
                             f"which {rigs.poses.path.name} does not have", path,
                             frames.poses.line(i))
    cam = np.flatnonzero(frames.data_type == _CAMERA)
    j = _missing(frames.data_id[cam], images.ids)
    if j is not None:
        k = int(cam[j])
        f = int(frames.data_frame[k])
        raise InputError(f"frame {int(frames.ids[f])} lists image {int(frames.data_id[k])}, "
                         f"which {images.poses.path.name} does not have", path,
                         frames.poses.line(f))
    order = np.argsort(images.ids, kind="stable")
    at = order[np.searchsorted(images.ids[order], frames.data_id[cam])]
    wrong = np.flatnonzero(images.camera_ids[at] != frames.data_sensor[cam])
    if len(wrong):
        k, im = int(cam[wrong[0]]), int(at[wrong[0]])
        f = int(frames.data_frame[k])
        raise InputError(
            f"frame {int(frames.ids[f])} lists image {int(images.ids[im])} "
            f"{name_of[int(images.ids[im])]!r} as camera {int(frames.data_sensor[k])}'s, but "
            f"{images.poses.path.name} gives it camera {int(images.camera_ids[im])}", path,
            frames.poses.line(f))


# -- 3D points ------------------------------------------------------------------------------


def _starts_from_hint(buf: bytes, n: int, lengths: np.ndarray | None) -> np.ndarray | None:
    """Record starts of points3D.bin computed from the track lengths counted in images.bin,
    assuming the records are sorted by id (as COLMAP writes them) or reverse-sorted (as
    older COLMAP often did). Returned only when every record's id and track-length field
    match at the computed offsets and the last record ends at the end of the file, which
    proves the layout; otherwise ``None``."""
    if lengths is None:
        return None
    ids = np.flatnonzero(lengths)
    if len(ids) != n or n == 0:
        return None
    for order in (ids, ids[::-1]):
        track = lengths[order].astype(np.int64)
        size = 51 + 8 * track
        starts = 8 + np.concatenate([[0], np.cumsum(size[:-1])])
        if int(starts[-1] + size[-1]) != len(buf):
            continue
        got_id = _gather(buf, starts, 8).view("<u8")[:, 0]
        if not np.array_equal(got_id, order.astype(np.uint64)):
            continue
        got_len = _gather(buf, starts + 43, 8).view("<u8")[:, 0]
        if np.array_equal(got_len, track.astype(np.uint64)):
            return starts
    return None


def _points_binary(path: Path, lengths: np.ndarray | None = None) -> PointCloud:
    r = _Reader(path)
    n = r.count(51, "points")
    buf = r.buf
    starts = _starts_from_hint(buf, n, lengths)
    if starts is None:
        starts = _walk_points(buf, n, r.pos, path)
    head = _gather(buf, starts, 35)  # id (8), xyz (24), rgb (3)
    ids = np.ascontiguousarray(head[:, :8]).view("<u8")[:, 0].astype(np.int64)
    xyz = np.ascontiguousarray(head[:, 8:32]).view("<f8").astype(np.float64)
    rgb = head[:, 32:35]
    if not np.isfinite(xyz).all():
        bad = int(ids[~np.isfinite(xyz).all(axis=1)][0])
        raise InputError(f"point {bad} has a NaN or infinite coordinate", path)
    return PointCloud(xyz, rgb, ids)


def _walk_points(buf: bytes, n: int, pos: int, path: Path) -> np.ndarray:
    """Record starts found by walking the track lengths one record after the other."""
    starts = np.empty(n, dtype=np.int64)
    unpack = _U64.unpack_from
    size = len(buf)
    for i in range(n):
        if pos + 51 > size:
            raise InputError(
                f"truncated file: point {i + 1} of {n} starts at offset {pos} of {size}", path
            )
        starts[i] = pos
        pos += 51 + 8 * unpack(buf, pos + 43)[0]
    if pos != size:
        if pos > size:
            raise InputError(f"truncated file: the track of point {n} of {n} runs past the end",
                             path)
        raise InputError(f"corrupt file: {size - pos} unexpected bytes after the last point", path)
    return starts


def _points_text(path: Path) -> PointCloud:
    ids, xyz, rgb = [], [], []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, start=1):
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            f = line.split(maxsplit=8)
            if len(f) < 8:
                raise InputError(
                    "expected 'POINT3D_ID X Y Z R G B ERROR TRACK[]', found "
                    f"{len(f)} fields", path, lineno,
                )
            try:
                ids.append(int(f[0]))
                xyz.append((float(f[1]), float(f[2]), float(f[3])))
                rgb.append((int(f[4]), int(f[5]), int(f[6])))
            except ValueError:
                raise InputError("not a number in the point record", path, lineno) from None
    a = np.array(xyz, dtype=np.float64).reshape(-1, 3)
    if not np.isfinite(a).all():
        raise InputError("a point has a NaN or infinite coordinate", path)
    return PointCloud(a, np.array(rgb, dtype=np.int64).reshape(-1, 3), ids)


def read_points3d(folder: Path, ext: str, lengths: np.ndarray | None = None) -> PointCloud:
    """The 3D points (ids, xyz, colour) of the model in ``folder``; empty without the file.

    ``lengths``: observations per point id from :func:`check_binary_model` (optional; it
    only makes reading faster, the result is the same).
    """
    path = folder / f"points3D{ext}"
    if not path.is_file():
        return PointCloud(np.zeros((0, 3)))
    return _points_binary(path, lengths) if ext == ".bin" else _points_text(path)


@contextlib.contextmanager
def _without_points(folder: Path, ext: str, images_bin: bytes | None = None) -> Iterator[Path]:
    """A temporary folder with links to the model's files and an empty points file
    (and ``images_bin`` as images.bin, when given)."""
    tmp = Path(tempfile.mkdtemp(prefix="camsmooth-colmap-"))
    try:
        if images_bin is not None:
            (tmp / "images.bin").write_bytes(images_bin)
        for part in ("cameras", "images") + OPTIONAL:
            src = folder / f"{part}{ext}"
            if src.is_file() and not (tmp / src.name).exists():
                try:
                    os.symlink(src.resolve(), tmp / src.name)
                except OSError:
                    shutil.copy(src, tmp / src.name)
        if ext == ".bin":
            (tmp / "points3D.bin").write_bytes(_U64.pack(0))
        else:
            (tmp / "points3D.txt").write_text("# no points\n", encoding="utf-8")
        yield tmp
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def load_reconstruction(folder: Path, ext: str) -> tuple[object, np.ndarray | None]:
    """``(pycolmap.Reconstruction, hint)``: the cameras, rigs, frames and images (no 3D
    points; binary models without 2D points), and the observation counts of
    :func:`check_binary_model` (binary only). The files are checked first (structure and
    :func:`check_values`)."""
    import pycolmap

    hint = images_bin = None
    if ext == ".bin":
        model = _inspect_binary(folder)
        hint, images_bin = model.hint, model.images_bin
    else:
        _inspect_text(folder)
    with _without_points(folder, ext, images_bin) as tmp:
        try:
            return pycolmap.Reconstruction(str(tmp)), hint
        except (MemoryError, Exception) as exc:  # pycolmap raises ValueError, IndexError, ...
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            if "[" in msg and "] " in msg:  # drop the C++ source location
                msg = msg.split("] ", 1)[1]
            raise InputError(f"pycolmap could not read the model: {msg}", folder) from None
