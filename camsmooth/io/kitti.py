"""KITTI odometry poses: 12 numbers a line, the row-major 3x4 matrix ``[R | t]``.

The format of the KITTI odometry benchmark (Geiger et al. 2012, ``poses/XX.txt``): line ``i``
is the pose of the left camera (cam0) at frame ``i`` in the world frame of the first frame,
i.e. **world_from_cam** (``R`` rotates camera-frame vectors into the world, ``t`` is the
camera centre in metres). KITTI's camera axes are x right, y down, z forward, like
camsmooth's, so the matrices are taken as they are. Numbers are whitespace separated;
blank lines and ``#`` comments are ignored.

The poses carry no times: those live in a separate file (``sequences/XX/times.txt``, one
float in seconds a line); without one, frame ``i`` is at ``i / fps`` with KITTI's 10 Hz by
default.
"""

from __future__ import annotations

import os
import warnings
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.io.atomic import atomic_path
from camsmooth.io.stamps import order_stamps
from camsmooth.io.text import is_number, read_text
from camsmooth.timebase import rebase_seconds
from camsmooth.trajectory import Trajectory
from camsmooth.wording import count

__all__ = ["read_kitti", "write_kitti", "looks_like_kitti", "KITTI_FPS", "ORTHONORMAL_TOL"]

KITTI_FPS = 10.0  # the rate of KITTI's odometry sequences (Velodyne and cameras, 10 Hz)

# KITTI prints 6 to 9 significant digits: R^T R - I of such a matrix is ~1e-6, a rounded
# rotation. Beyond this it was not a rotation to start with; re-orthonormalised, one warning.
ORTHONORMAL_TOL = 1e-3


def looks_like_kitti(first_data_line: str) -> bool:
    """Whether ``first_data_line`` is a KITTI pose line: exactly 12 whitespace-separated numbers."""
    fields = first_data_line.split()
    if len(fields) != 12:
        return False
    return all(is_number(f) for f in fields)


def _numbers(path: Path, what: str, per_line: int, expect: str) -> tuple[np.ndarray, np.ndarray]:
    """``(values (N, per_line), file line of each row)`` of a whitespace-separated number file."""
    raw = read_text(path, what).lstrip("\ufeff").splitlines()
    lines = [line.split("#", 1)[0].strip() for line in raw]
    linenos = np.array([i + 1 for i, line in enumerate(lines) if line], dtype=np.intp)
    body = [line for line in lines if line]
    if not body:
        raise InputError(f"no {expect} (empty or only comments)", path)
    try:
        a = np.array(" ".join(body).split(), dtype=np.float64)
        ok = a.size == per_line * len(body) and all(len(line.split()) == per_line for line in body)
    except ValueError:
        ok = False
    if not ok:
        for line, lineno in zip(body, linenos):
            fields = line.split()
            if len(fields) != per_line:
                raise InputError(f"expected {per_line} {expect}, found {len(fields)} values",
                                 path, int(lineno))
            bad = next((f for f in fields if not is_number(f)), None)
            if bad is not None:
                raise InputError(f"not a number: {bad!r}", path, int(lineno))
        raise InputError("could not parse the file", path)  # pragma: no cover - defensive
    a = a.reshape(-1, per_line)
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        raise InputError("NaN or infinite value", path, int(linenos[np.argmax(bad)]))
    return a, linenos


def read_kitti(
    path: str | os.PathLike[str],
    *,
    times: str | os.PathLike[str] | None = None,
    fps: float | None = None,
    strict: bool = False,
) -> Trajectory:
    """Read KITTI poses (world_from_cam ``[R | t]``, metres); errors name ``file:line``.

    Times: from the ``times`` file (seconds, one a line, as many as poses; repeated stamps
    keep their first pose and unordered ones are sorted, each with one warning, refused with
    ``strict``; the first stamp becomes the ``time_origin``), else frame ``i`` at
    ``i / fps`` seconds, ``fps`` defaulting to KITTI's 10 Hz. ``times`` and ``fps`` together
    are an error. Rotations are re-orthonormalised (nearest rotation); one warning when some
    are further than 1e-3 (max ``|R^T R - I|``) from orthonormal; a determinant <= 0
    (a reflection, or degenerate) is refused.
    """
    if times is not None and fps is not None:
        raise CamsmoothError("KITTI poses: give a times file or fps, not both")
    if fps is not None and not (np.isfinite(fps) and fps > 0):
        raise CamsmoothError(f"fps must be a positive number, got {fps}")
    path = Path(path)
    a, linenos = _numbers(path, "KITTI pose file", 12, "numbers (a 3x4 pose matrix, row-major)")
    m = a.reshape(-1, 3, 4)
    r = m[:, :, :3]
    det = np.linalg.det(r)
    if (det <= 0).any():
        i = int(np.argmax(det <= 0))
        raise InputError(
            f"rotation has determinant {float(det[i]):.6g} (a reflection or degenerate, not a rotation)",
            path, int(linenos[i]),
        )
    err = np.abs(np.swapaxes(r, 1, 2) @ r - np.eye(3)).max(axis=(1, 2))
    off = err > ORTHONORMAL_TOL
    if off.any():
        i = int(np.argmax(off))
        more = f" (and {count(int(off.sum()) - 1, 'more line')})" if off.sum() > 1 else ""
        warnings.warn(
            f"{path}:{int(linenos[i])}: rotation far from orthonormal (max |R^T R - I| = "
            f"{float(err[i]):.3g}), replaced by the nearest rotation{more}", stacklevel=2,
        )
    meta: dict[str, object] = {"source": str(path), "format": "kitti"}
    if times is not None:
        tpath = Path(times)
        s, tlines = _numbers(tpath, "KITTI times file", 1, "time in seconds")
        s = s[:, 0]
        if len(s) != len(m):
            raise InputError(f"{count(len(s), 'time')} for the {count(len(m), 'pose')} of {path}", tpath)
        order = order_stamps(s, tpath, tlines, strict=strict)
        if order.changed:
            s, m = s[order.keep], m[order.keep]
            meta["dropped_duplicate_stamps"] = order.duplicates
            meta["sorted_unordered_stamps"] = order.unordered
        t, origin = rebase_seconds(s)
        meta["times"] = str(tpath)
    else:
        rate = KITTI_FPS if fps is None else float(fps)
        if fps is None:  # an assumed clock is said once: every time derived from it is a guess
            warnings.warn(f"{path}: KITTI poses carry no times; assuming KITTI's {KITTI_FPS:g} Hz "
                          f"(frame i at i / {KITTI_FPS:g} s): give the sequence's `times` file or "
                          "`read_kitti(fps)`", stacklevel=2)
        t, origin = np.arange(len(m), dtype=np.float64) / rate, None
        meta["fps"] = rate
    return Trajectory.from_matrices(t, m, metadata=meta, time_origin=origin, check_rotations=False)


def format_kitti(traj: Trajectory) -> str:
    """The KITTI text of ``traj``: 12 numbers a line (world_from_cam ``[R | t]``), each the
    shortest text that reads back to the same float64."""
    rows = traj.matrices()[:, :3, :].reshape(-1, 12).tolist()
    return "".join(" ".join(map(repr, row)) + "\n" for row in rows)


def write_kitti(
    traj: Trajectory, path: str | os.PathLike[str], times_path: str | os.PathLike[str] | None = None
) -> None:
    """Write ``traj`` as KITTI poses and, with ``times_path``, its times file (absolute
    seconds: the time origin added back). Each file appears whole or not at all; an error
    while writing either leaves both as they were."""
    text = format_kitti(traj)
    with ExitStack() as stack:
        tmp = stack.enter_context(atomic_path(path))
        if times_path is not None:
            ttmp = stack.enter_context(atomic_path(times_path))
            ttmp.write_text("".join(s + "\n" for s in traj.time_origin.format_seconds(traj.times)),
                            encoding="utf-8")
        tmp.write_text(text, encoding="utf-8")
