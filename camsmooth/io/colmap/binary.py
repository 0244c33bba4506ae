"""The binary files of a COLMAP model, walked record by record and checked.

:func:`check_binary_model` walks the record structure of every binary file and reports a
truncated or padded file by name (pycolmap silently reads a truncated ``cameras.bin`` and
fails on others with messages such as ``std::bad_alloc``), then checks the values
(:func:`camsmooth.io.colmap.values.check_values`).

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
``qw, qx, qy, qz, tx, ty, tz``.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from camsmooth.errors import InputError
from camsmooth.io.colmap.tables import FrameTable, ImageTable, PoseTable, RigTable, _rows
from camsmooth.io.colmap.values import check_values

__all__ = ["check_binary_model", "check_cameras_file"]


_U64 = struct.Struct("<Q")


_U32 = struct.Struct("<I")


_NO_POINT = np.iinfo(np.uint64).max  # point3D_id of a 2D point without a 3D point


# Fixed-size records and record heads (packed, little endian).
_IMAGE_HEAD = np.dtype([("id", "<u4"), ("q", "<f8", 4), ("t", "<f8", 3), ("camera", "<u4")])


_POINT2D = np.dtype([("xy", "<f8", 2), ("point3D_id", "<u8")])


_FRAME_HEAD = np.dtype([("id", "<u4"), ("rig", "<u4"), ("q", "<f8", 4), ("t", "<f8", 3),
                        ("n", "<u4")])


_DATA_ID = np.dtype([("type", "<i4"), ("sensor", "<u4"), ("data", "<u8")])


_CHUNK = 1 << 20  # 2D point ids counted per pass (8 MB of them)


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


def _num_params() -> dict[int, int]:
    from camsmooth.lazy import import_pycolmap

    pycolmap = import_pycolmap()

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
