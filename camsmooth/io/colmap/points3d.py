"""The 3D points of a COLMAP model, read as arrays.

:func:`read_points3d` reads only ``xyz`` and colour of ``points3D.bin`` / ``.txt`` into a
:class:`~camsmooth.trajectory.PointCloud`, without building a Python object per point
(tracks are skipped). Binary records are found from the track lengths counted in images.bin
when they prove the layout (one gather), else by walking the records.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from camsmooth.errors import InputError
from camsmooth.io.colmap.binary import _U64, _gather, _Reader
from camsmooth.trajectory import PointCloud

__all__ = ["read_points3d"]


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
