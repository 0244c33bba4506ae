"""TUM trajectory text: ``timestamp tx ty tz qx qy qz qw`` per line, world_from_cam.

The interchange format of camsmooth, evo and many SLAM tools. Note the quaternion order in
the file is xyzw (converted to camsmooth's wxyz at this boundary). ``#`` starts a comment;
blank lines are ignored; commas are accepted as separators.

Stamps are absolute seconds in most real files (Unix time, about 1.3e9): the reader starts
the times at zero and keeps the first stamp as the trajectory's time origin; the writer adds
it back, printing each stamp as the shortest text that reads back to the same float64, so
stamps read from a file are written as they were.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np

from camsmooth.errors import InputError
from camsmooth.geometry.quaternion import norm
from camsmooth.io.atomic import atomic_path
from camsmooth.io.stamps import order_stamps
from camsmooth.io.text import is_number, read_text
from camsmooth.timebase import rebase_seconds
from camsmooth.trajectory import Trajectory
from camsmooth.wording import count

# Quaternions are normalised silently up to this distance from unit norm (files print 4 to
# 9 decimals: 0.99995 is a rounded unit quaternion, not a mistake); beyond it, one warning.
UNIT_TOL = 1e-3


def check_unit_norm(q: np.ndarray, path: object, lines: np.ndarray, tol: float = UNIT_TOL) -> None:
    """Warn once (first line, count) when quaternions are further than ``tol`` from unit norm."""
    qn = norm(q)  # scaled: components of 1e160 have a norm, not an overflow
    off = np.abs(qn - 1.0) > tol
    if off.any():
        i = int(np.argmax(off))
        more = f" (and {count(int(off.sum()) - 1, 'more line')})" if off.sum() > 1 else ""
        warnings.warn(f"{path}:{int(lines[i])}: quaternion norm {float(qn[i]):.6g}, normalised{more}",
                      stacklevel=3)


def read_tum(path: str | os.PathLike[str], *, strict: bool = False) -> Trajectory:
    """Read a TUM file; errors name ``file:line``.

    Rejected: lines without 8 numbers, NaN/inf, zero quaternions. Exact duplicate stamps keep
    their first line and unordered lines are sorted, each with one warning
    (:func:`camsmooth.io.stamps.order_stamps`); ``strict=True`` refuses both. Quaternions
    further than 1e-3 from unit norm are normalised with one warning. Times start at zero;
    the first stamp becomes the trajectory's ``time_origin``. Parsing is vectorised; only a
    file with a bad line is re-read line by line, to say where.
    """
    path = Path(path)
    raw = read_text(path, "TUM file").splitlines()
    lines = [line.split("#", 1)[0].replace(",", " ").strip() for line in raw]
    linenos = np.array([i + 1 for i, line in enumerate(lines) if line])
    body = [line for line in lines if line]
    if not body:
        raise InputError("no poses (empty or only comments)", path)
    try:
        a = np.array(" ".join(body).split(), dtype=np.float64)
        ok = a.size == 8 * len(body) and all(len(line.split()) == 8 for line in body)
    except ValueError:
        ok = False
    if not ok:
        _locate_bad_line(path, body, linenos)
    a = a.reshape(-1, 8)
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        raise InputError("NaN or infinite value", path, int(linenos[np.argmax(bad)]))
    zero = (a[:, 4:8] == 0).all(axis=1)
    if zero.any():
        raise InputError("zero quaternion", path, int(linenos[np.argmax(zero)]))
    order = order_stamps(a[:, 0], path, linenos, strict=strict)
    raw = a
    if order.changed:
        a, linenos = a[order.keep], linenos[order.keep]
    check_unit_norm(a[:, 4:8], path, linenos)
    times, origin = rebase_seconds(a[:, 0])
    q_wxyz = a[:, [7, 4, 5, 6]]
    meta = {"source": str(path), "format": "tum"}
    if order.changed:
        meta["dropped_duplicate_stamps"] = order.duplicates
        meta["sorted_unordered_stamps"] = order.unordered
    repeated = order.repeated_rows(times, raw[:, [7, 4, 5, 6]], raw[:, 1:4]) if order.changed else None
    return Trajectory(times, q_wxyz, a[:, 1:4], metadata=meta, time_origin=origin, repeated_rows=repeated)


def _locate_bad_line(path: Path, body: list[str], linenos: np.ndarray) -> None:
    """Raise the error for the first line that is not 8 numbers."""
    for line, lineno in zip(body, linenos):
        fields = line.split()
        if len(fields) != 8:
            raise InputError(
                f"expected 8 values 'timestamp tx ty tz qx qy qz qw', found {len(fields)}", path, int(lineno)
            )
        bad = next((f for f in fields if not is_number(f)), None)
        if bad is not None:
            raise InputError(f"not a number: {bad!r}", path, int(lineno))
    raise InputError("could not parse the file", path)  # pragma: no cover - defensive


def format_tum(traj: Trajectory, header: str | None = None) -> str:
    """The TUM text of ``traj``: absolute stamps (origin added back: exact nanoseconds for a
    nanosecond origin, else the shortest text of the float64), and each pose number as the
    shortest decimal that reads back to the same float64 (``repr``: ``1.3563``, not
    ``1.3563000000000001``; 17 significant digits only where a number needs them)."""
    a = np.column_stack([traj.positions, traj.quaternions[:, 1:4], traj.quaternions[:, :1]]).tolist()
    stamps = traj.time_origin.format_seconds(traj.times)
    out = []
    if header:
        out.extend(f"# {h}" for h in header.splitlines())
    out.append("# timestamp tx ty tz qx qy qz qw (world_from_cam, seconds)")
    body = "\n".join(t + " " + " ".join(map(repr, row)) for t, row in zip(stamps, a))
    return "\n".join(out) + "\n" + body + ("\n" if len(a) else "")


def write_tum(traj: Trajectory, path: str | os.PathLike[str], header: str | None = None) -> None:
    """Write ``traj`` as TUM text, atomically."""
    text = format_tum(traj, header)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
