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
from .text import read_text

UNIT_TOL = 1e-6  # quaternions further than this from unit norm are reported when normalised


def read_tum(path: str | os.PathLike[str]) -> Trajectory:
    """Read a TUM file strictly; errors name ``file:line``.

    Rejected: lines without 8 numbers, NaN/inf, zero quaternions, timestamps that do not
    increase strictly. Non-unit quaternions are normalised with a warning.
    Parsing is vectorised; only a file with a bad line is re-read line by line, to say where.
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
    steps = np.diff(a[:, 0])
    if (steps <= 0).any():
        i = int(np.argmax(steps <= 0)) + 1
        kind = "duplicate" if steps[i - 1] == 0 else "decreasing"
        raise InputError(
            f"{kind} timestamp {body[i].split()[0]} (previous line {linenos[i - 1]} has {a[i - 1, 0]!r}); "
            "timestamps must increase strictly",
            path, int(linenos[i]),
        )
    qn = np.linalg.norm(a[:, 4:8], axis=1)
    if (qn == 0).any():
        raise InputError("zero quaternion", path, int(linenos[np.argmax(qn == 0)]))
    off = np.abs(qn - 1.0) > UNIT_TOL
    if off.any():
        i = int(np.argmax(off))
        more = f" (and {int(off.sum()) - 1} more lines)" if off.sum() > 1 else ""
        warnings.warn(f"{path}:{linenos[i]}: quaternion norm {qn[i]:.6g}, normalised{more}", stacklevel=2)
    q_wxyz = a[:, [7, 4, 5, 6]]
    return Trajectory(a[:, 0], q_wxyz, a[:, 1:4], metadata={"source": str(path), "format": "tum"})


def _locate_bad_line(path: Path, body: list[str], linenos: np.ndarray) -> None:
    """Raise the error for the first line that is not 8 numbers."""
    for line, lineno in zip(body, linenos):
        fields = line.split()
        if len(fields) != 8:
            raise InputError(
                f"expected 8 values 'timestamp tx ty tz qx qy qz qw', found {len(fields)}", path, int(lineno)
            )
        bad = next((f for f in fields if not _is_float(f)), None)
        if bad is not None:
            raise InputError(f"not a number: {bad!r}", path, int(lineno))
    raise InputError("could not parse the file", path)  # pragma: no cover - defensive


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
