"""The files of a COLMAP model folder: finding them, checking them, and reading the 3D points.

pycolmap reads cameras, rigs, frames and images (the parts with structure); this module adds
what pycolmap does not do well for camsmooth:

* :func:`locate_model` finds the model files (``.bin`` preferred over ``.txt``, as COLMAP
  does) and names the missing file when a model is incomplete;
* :func:`check_binary_model` walks the record structure of every binary file and reports a
  truncated or padded file by name (pycolmap silently reads a truncated ``cameras.bin`` and
  fails on others with messages such as ``std::bad_alloc``);
* :func:`read_points3d` reads only ``xyz`` and colour of ``points3D.bin`` / ``.txt`` into
  arrays, without building a Python object per point (tracks are skipped);
* :func:`load_reconstruction` runs pycolmap on the model without its points file, so that
  the points are not read twice.

Binary layout (COLMAP ``reconstruction_io_binary.cc``; little endian): every file starts
with a ``uint64`` record count. cameras: ``int32 id, int32 model, uint64 w, uint64 h,
double params[n(model)]``. rigs: ``uint32 id, uint32 n_sensors, [int32 type, uint32 id]
(reference), then per other sensor int32 type, uint32 id, uint8 has_pose, [7 doubles]``.
frames: ``uint32 id, uint32 rig, 7 doubles, uint32 n, n x (int32, uint32, uint64)``.
images: ``uint32 id, 7 doubles, uint32 camera, name NUL-terminated, uint64 n,
n x (double x, double y, uint64 point3D_id)``. points3D: ``uint64 id, 3 doubles, 3 uint8,
double error, uint64 n, n x (uint32 image, uint32 point2D)``.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import struct
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..points import PointCloud

__all__ = ["locate_model", "check_binary_model", "read_points3d", "load_reconstruction"]

PARTS = ("cameras", "images", "points3D")
OPTIONAL = ("rigs", "frames")

_U64 = struct.Struct("<Q")
_U32 = struct.Struct("<I")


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


def _num_params() -> dict[int, int]:
    import pycolmap

    out = {}
    for name, mid in pycolmap.CameraModelId.__members__.items():
        if name == "INVALID":
            continue
        out[int(mid)] = len(pycolmap.Camera.create_from_model_id(0, mid, 1.0, 1, 1).params)
    return out


def _check_cameras(path: Path) -> None:
    r = _Reader(path)
    nparams = _num_params()
    n = r.count(24, "cameras")
    for i in range(n):
        r.need(24, f"camera {i + 1} of {n}")
        model = struct.unpack_from("<i", r.buf, r.pos + 4)[0]
        if model not in nparams:
            cid = struct.unpack_from("<i", r.buf, r.pos)[0]
            raise InputError(f"camera {cid} (record {i + 1}): unknown camera model id {model}",
                             path)
        r.skip(24 + 8 * nparams[model], f"camera {i + 1} of {n}")
    r.end()


def _check_rigs(path: Path) -> None:
    r = _Reader(path)
    n = r.count(8, "rigs")
    for i in range(n):
        what = f"rig {i + 1} of {n}"
        r.u32(what)
        ns = r.u32(what)
        if ns > 0:
            r.skip(8, what)
        for _ in range(max(ns - 1, 0)):
            r.skip(8, what)
            r.need(1, what)
            has_pose = r.buf[r.pos]
            r.pos += 1
            if has_pose:
                r.skip(56, what)
    r.end()


def _check_frames(path: Path) -> None:
    r = _Reader(path)
    n = r.count(68, "frames")
    buf, size = r.buf, len(r.buf)
    if n and size >= 76:
        # Usually every frame has the same number of data ids (one per sensor): then the
        # records have one size, which a vectorised check of every count field proves.
        k0 = _U32.unpack_from(buf, 8 + 64)[0]
        rec = 68 + 16 * k0
        if 8 + n * rec == size:
            raw = np.frombuffer(buf, dtype=np.uint8)
            at = 8 + 64 + rec * np.arange(n)
            ks = raw[at[:, None] + np.arange(4)].view("<u4")[:, 0]
            if (ks == k0).all():
                return
    pos = 8
    unpack = _U32.unpack_from
    for i in range(n):
        if pos + 68 > size:
            raise InputError(f"truncated file: frame {i + 1} of {n} starts at offset {pos} "
                             f"of {size}", path)
        pos += 68 + 16 * unpack(buf, pos + 64)[0]
    if pos > size:
        raise InputError(f"truncated file: frame {n} of {n} runs past the end", path)
    r.pos = pos
    r.end()


def _check_images(path: Path) -> tuple[bytes, np.ndarray, np.ndarray]:
    """Walk images.bin; return its bytes and, per image, where its 2D points start and
    how many there are."""
    r = _Reader(path)
    n = r.count(69, "images")
    buf, size = r.buf, len(r.buf)
    starts = [0] * n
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
        starts[i] = end + 9
        counts[i] = k
        pos = end + 9 + 24 * k
    if pos > size:
        raise InputError(f"truncated file: the 2D points of image {n} of {n} run past the end",
                         path)
    r.pos = pos
    r.end()
    return buf, np.array(starts, dtype=np.int64), np.array(counts, dtype=np.int64)


def _track_lengths(images: tuple[bytes, np.ndarray, np.ndarray]) -> np.ndarray | None:
    """Observations per 3D point id, counted from images.bin (``None`` if ids are sparse).

    In a consistent model this is each point's track length in points3D.bin.
    """
    buf, starts, counts = images
    total = int(counts.sum())
    if total == 0:
        return None
    first = np.repeat(starts - 24 * np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)
    at = first + 24 * np.arange(total) + 16  # the point3D_id field of every 2D point
    raw = np.frombuffer(buf, dtype=np.uint8)
    ids = raw[at[:, None] + np.arange(8)].view("<u8")[:, 0]
    ids = ids[ids != np.iinfo(np.uint64).max]
    if not len(ids) or int(ids.max()) > 8 * len(ids) + 1024:
        return None
    return np.bincount(ids.astype(np.int64))
def check_binary_model(folder: Path) -> np.ndarray | None:
    """Walk every binary file of the model in ``folder``; raise :class:`InputError` naming
    the first file that is truncated, padded or structurally impossible.

    Returns the number of observations of each 3D point id seen in images.bin (a hint that
    lets :func:`read_points3d` find the point records without walking them), or ``None``.
    """
    _check_cameras(folder / "cameras.bin")
    for name, check in (("rigs.bin", _check_rigs), ("frames.bin", _check_frames)):
        if (folder / name).is_file():
            check(folder / name)
    return _track_lengths(_check_images(folder / "images.bin"))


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
    raw = np.frombuffer(buf, dtype=np.uint8)
    for order in (ids, ids[::-1]):
        size = 51 + 8 * lengths[order]
        starts = 8 + np.concatenate([[0], np.cumsum(size[:-1])])
        if int(starts[-1] + size[-1]) != len(buf):
            continue
        got_id = raw[starts[:, None] + np.arange(8)].view("<u8")[:, 0]
        if not np.array_equal(got_id, order.astype(np.uint64)):
            continue
        got_len = raw[starts[:, None] + 43 + np.arange(8)].view("<u8")[:, 0]
        if np.array_equal(got_len, lengths[order].astype(np.uint64)):
            return starts
    return None


def _points_binary(path: Path, lengths: np.ndarray | None = None) -> PointCloud:
    r = _Reader(path)
    n = r.count(51, "points")
    buf = r.buf
    starts = _starts_from_hint(buf, n, lengths)
    if starts is None:
        starts = _walk_points(buf, n, r.pos, path)
    raw = np.frombuffer(buf, dtype=np.uint8)
    head = raw[starts[:, None] + np.arange(35)]  # id (8), xyz (24), rgb (3)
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
def _without_points(folder: Path, ext: str) -> Iterator[Path]:
    """A temporary folder with links to the model's files and an empty points file."""
    tmp = Path(tempfile.mkdtemp(prefix="camsmooth-colmap-"))
    try:
        for part in ("cameras", "images") + OPTIONAL:
            src = folder / f"{part}{ext}"
            if src.is_file():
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
    points), and the observation counts of :func:`check_binary_model` (binary only)."""
    import pycolmap

    hint = check_binary_model(folder) if ext == ".bin" else None
    with _without_points(folder, ext) as tmp:
        try:
            return pycolmap.Reconstruction(str(tmp)), hint
        except (MemoryError, Exception) as exc:  # pycolmap raises ValueError, IndexError, ...
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            if "[" in msg and "] " in msg:  # drop the C++ source location
                msg = msg.split("] ", 1)[1]
            raise InputError(f"pycolmap could not read the model: {msg}", folder) from None
