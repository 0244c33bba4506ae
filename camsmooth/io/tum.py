"""TUM trajectory text: ``timestamp tx ty tz qx qy qz qw`` per line, world_from_cam.

The interchange format of camsmooth, evo and many SLAM tools. Note the quaternion order in
the file is xyzw (converted to camsmooth's wxyz at this boundary). ``#`` starts a comment;
blank lines are ignored; commas are accepted as separators.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..trajectory import Trajectory
from .atomic import atomic_path

UNIT_TOL = 1e-6  # quaternions further than this from unit norm are reported when normalised


def read_tum(path: str | os.PathLike[str]) -> Trajectory:
    """Read a TUM file strictly; errors name ``file:line``.

    Rejected: lines without 8 numbers, NaN/inf, zero quaternions, timestamps that do not
    increase strictly. Non-unit quaternions are normalised with a warning.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("no such file", path) from None
    except IsADirectoryError:
        raise InputError("is a folder, not a TUM file", path) from None
    except UnicodeDecodeError:
        raise InputError("not a text file", path) from None
    rows: list[list[float]] = []
    lines: list[int] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        fields = line.replace(",", " ").split()
        if len(fields) != 8:
            raise InputError(
                f"expected 8 values 'timestamp tx ty tz qx qy qz qw', found {len(fields)}",
                path,
                lineno,
            )
        try:
            vals = [float(f) for f in fields]
        except ValueError:
            bad = next(f for f in fields if not _is_float(f))
            raise InputError(f"not a number: {bad!r}", path, lineno) from None
        if not all(np.isfinite(vals)):
            raise InputError("NaN or infinite value", path, lineno)
        if rows and vals[0] <= rows[-1][0]:
            kind = "duplicate" if vals[0] == rows[-1][0] else "decreasing"
            raise InputError(
                f"{kind} timestamp {fields[0]} (previous line {lines[-1]} has {rows[-1][0]!r}); "
                "timestamps must increase strictly",
                path,
                lineno,
            )
        qn = float(np.linalg.norm(vals[4:8]))
        if qn == 0.0:
            raise InputError("zero quaternion", path, lineno)
        if abs(qn - 1.0) > UNIT_TOL:
            warnings.warn(f"{path}:{lineno}: quaternion norm {qn:.6g}, normalised", stacklevel=2)
        rows.append(vals)
        lines.append(lineno)
    if not rows:
        raise InputError("no poses (empty or only comments)", path)
    a = np.array(rows)
    q_wxyz = a[:, [7, 4, 5, 6]]
    return Trajectory(a[:, 0], q_wxyz, a[:, 1:4], metadata={"source": str(path), "format": "tum"})


def _is_float(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def format_tum(traj: Trajectory, header: str | None = None) -> str:
    """The TUM text of ``traj``, with full float64 precision (17 significant digits)."""
    a = np.column_stack([traj.times, traj.positions, traj.quaternions[:, 1:4], traj.quaternions[:, :1]])
    out = []
    if header:
        out.extend(f"# {h}" for h in header.splitlines())
    out.append("# timestamp tx ty tz qx qy qz qw (world_from_cam, seconds)")
    body = "\n".join(" ".join(f"{v:.17g}" for v in row) for row in a)
    return "\n".join(out) + "\n" + body + ("\n" if len(a) else "")


def write_tum(traj: Trajectory, path: str | os.PathLike[str], header: str | None = None) -> None:
    """Write ``traj`` as TUM text, atomically."""
    text = format_tum(traj, header)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
