"""EuRoC MAV csv (ASL format): ``#timestamp, p_RS_R_x, ..., q_RS_w, q_RS_x, q_RS_y, q_RS_z, ...``.

The files of the EuRoC MAV dataset (Burri et al. 2016) and of tools that follow it:
``state_groundtruth_estimate0/data.csv`` has 17 columns (stamp, position, quaternion,
velocity, gyroscope and accelerometer biases), ``vicon0/data.csv`` the first 8. Lines are
comma separated; the header's column names carry units in brackets
(``p_RS_R_x [m]``, ``#timestamp [ns]``).

Conventions at this boundary:

* stamps are **integer nanoseconds** (about 1.4e18, beyond float64's exact integers): they
  are parsed as int64, the times start at zero and the first stamp is kept exactly as the
  trajectory's ``TimeOrigin(nanoseconds=...)``, so writing gives the same integers back;
* the quaternion order in the file is named by the header (EuRoC: w x y z, camsmooth's own);
* the pose is taken as world_from_cam: ``p_RS_R`` is the position of the sensor S in the
  reference frame R (the world, metres) and ``q_RS`` rotates sensor-frame vectors into R.
  No body-to-camera extrinsic is applied: the trajectory is that of the frame the file
  describes (the IMU for EuRoC's ground truth).

Columns are found by their names (units and spaces stripped; ``p_<frames>_x`` and
``q_<frames>_w`` style, preferring EuRoC's ``RS``), not by position; the velocity and bias
columns are not read. A file without a header is read in EuRoC's 8- or 17-column order,
with one warning. A position-only file (``leica0/data.csv``) is refused.
"""

from __future__ import annotations

import os
import re
import warnings
from pathlib import Path

import numpy as np

from camsmooth.errors import InputError
from camsmooth.io.atomic import atomic_path
from camsmooth.io.stamps import order_stamps
from camsmooth.io.text import is_number, read_text
from camsmooth.io.tum import check_unit_norm
from camsmooth.timebase import rebase_nanoseconds
from camsmooth.trajectory import Trajectory

__all__ = ["read_euroc", "write_euroc", "is_euroc_header", "EUROC_HEADER"]

EUROC_HEADER = (
    "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []"
)

# The published column orders, for files that come without a header.
_POSE_COLUMNS = ["timestamp", "p_RS_R_x", "p_RS_R_y", "p_RS_R_z", "q_RS_w", "q_RS_x", "q_RS_y", "q_RS_z"]
_STATE_COLUMNS = _POSE_COLUMNS + [
    f"{k}_{a}" for k in ("v_RS_R", "b_w_RS_S", "b_a_RS_S") for a in "xyz"
]

_POSITION = re.compile(r"^p_(\w+)_([xyz])$", re.IGNORECASE)
_QUATERNION = re.compile(r"^q_(\w+)_([wxyz])$", re.IGNORECASE)
_UNITS = re.compile(r"\[[^\]]*\]")


def _column_name(field: str) -> str:
    """``'#timestamp [ns]'`` -> ``'timestamp'``, ``' p_RS_R_x [m]'`` -> ``'p_RS_R_x'``."""
    s = field.strip()
    if s.startswith("#"):
        s = s[1:]
    return _UNITS.sub("", s).replace(" ", "").replace("\t", "")


def _names(line: str) -> list[str]:
    return [_column_name(f) for f in line.split(",")]


def _groups(names: list[str], pattern: re.Pattern[str]) -> dict[str, dict[str, int]]:
    """``{frames: {axis: column}}`` for the columns matching ``pattern``, in column order."""
    out: dict[str, dict[str, int]] = {}
    for i, name in enumerate(names):
        m = pattern.match(name)
        if m:
            out.setdefault(m.group(1), {}).setdefault(m.group(2).lower(), i)
    return out


def _pick(groups: dict[str, dict[str, int]], prefer: str) -> tuple[str, dict[str, int]] | None:
    if not groups:
        return None
    for key, cols in groups.items():
        if key.lower() == prefer.lower():
            return key, cols
    key = next(iter(groups))
    return key, groups[key]


def _has_timestamp(names: list[str]) -> bool:
    return any(n.lower() == "timestamp" for n in names)


def is_euroc_header(line: str) -> bool:
    """Whether ``line`` (the first non-blank line of a file) is a EuRoC csv header: a comma
    separated list naming a ``timestamp`` column and ``p_RS_R_x`` or ``q_RS_w`` style ones."""
    if "," not in line:
        return False
    names = _names(line)
    return _has_timestamp(names) and any(_POSITION.match(n) or _QUATERNION.match(n) for n in names)


def _columns(path: Path, names: list[str], lineno: int) -> list[int]:
    """The columns of the stamp, position x y z and quaternion w x y z, found by name."""
    stamp = next(i for i, n in enumerate(names) if n.lower() == "timestamp")
    pos = _pick(_groups(names, _POSITION), "RS_R")
    quat = _pick(_groups(names, _QUATERNION), "RS")
    if quat is None:
        what = "positions only" if pos is not None else "no pose columns"
        raise InputError(
            f"{what}: no orientation columns (q_RS_w, q_RS_x, q_RS_y, q_RS_z), as in a leica0 "
            "file; camsmooth needs full poses", path, lineno,
        )
    if pos is None:
        raise InputError("no position columns (p_RS_R_x, p_RS_R_y, p_RS_R_z) in the header", path, lineno)
    for (frames, cols), axes, letter in ((pos, "xyz", "p"), (quat, "wxyz", "q")):
        missing = [a for a in axes if a not in cols]
        if missing:
            raise InputError(
                f"the header names {', '.join(names[c] for c in cols.values())} but not "
                f"{', '.join(f'{letter}_{frames}_{a}' for a in missing)}", path, lineno,
            )
    return [stamp] + [pos[1][a] for a in "xyz"] + [quat[1][a] for a in "wxyz"]


def read_euroc(path: str | os.PathLike[str], *, strict: bool = False) -> Trajectory:
    """Read a EuRoC csv file (ground-truth state or pose-only) as a world_from_cam trajectory.

    Stamps are integer nanoseconds (int64, never through float); times are seconds from the
    first stamp, which is the trajectory's exact ``time_origin``. Rejected, with
    ``file:line: what``: wrong column counts, non-integer stamps, non-numbers, NaN/inf, zero
    quaternions, a header without a timestamp or orientation columns. Exact duplicate
    stamps keep their first row and unordered rows are sorted, each with one warning
    (:func:`camsmooth.io.stamps.order_stamps`); ``strict=True`` refuses both. Quaternions
    further than 1e-3 from unit norm are normalised with one warning. Parsing is vectorised;
    only a file with a bad line is re-read line by line, to say where.
    """
    path = Path(path)
    raw = read_text(path, "EuRoC csv file").lstrip("\ufeff").splitlines()
    rows = [(i + 1, line.strip()) for i, line in enumerate(raw) if line.strip()]
    if not rows:
        raise InputError("no poses (empty file)", path)
    head_no, head = rows[0]
    if head.startswith("#") or not all(is_number(f) for f in head.split(",")):
        names = _names(head)
        if not _has_timestamp(names):
            raise InputError(
                "not a EuRoC csv header: no '#timestamp' column (expected '#timestamp [ns], "
                "p_RS_R_x [m], ...')", path, head_no,
            )
        cols = _columns(path, names, head_no)
        rows = rows[1:]
        ncols = len(names)
        layout = "the header's"
    else:
        ncols = len(head.split(","))
        if ncols not in (8, 17):
            raise InputError(
                f"no header, and {ncols} values is not EuRoC's 8 (pose) or 17 (state) columns",
                path, head_no,
            )
        names = (_POSE_COLUMNS if ncols == 8 else _STATE_COLUMNS)[:]
        cols = list(range(8))
        layout = "EuRoC's"
        warnings.warn(
            f"{path}:{head_no}: no header line; assuming EuRoC's {ncols}-column order "
            "(timestamp [ns], p_RS_R_x y z, q_RS_w x y z, ...)", stacklevel=2,
        )
    # Later '#' lines are comments, as evo reads them.
    rows = [(no, line) for no, line in rows if not line.startswith("#")]
    if not rows:
        raise InputError("no poses (only a header)", path)
    linenos = np.array([no for no, _ in rows])
    body = [line for _, line in rows]
    flat = ",".join(body).split(",")
    ok = len(flat) == ncols * len(body) and all(line.count(",") == ncols - 1 for line in body)
    if ok:
        try:
            ns = np.array(flat[cols[0]::ncols], dtype=np.int64)
            a = np.array([flat[c::ncols] for c in cols[1:]], dtype=np.float64).T
        except (ValueError, OverflowError):
            ok = False
    if not ok:
        _locate_bad_line(path, body, linenos, names, cols, layout)
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        col = names[cols[1 + int(np.argmax(~np.isfinite(a[i])))]]
        raise InputError(f"NaN or infinite value ({col})", path, int(linenos[i]))
    qn = np.linalg.norm(a[:, 3:7], axis=1)
    if (qn == 0).any():
        raise InputError("zero quaternion", path, int(linenos[np.argmax(qn == 0)]))
    order = order_stamps(ns, path, linenos, strict=strict)
    raw = a
    if order.changed:
        ns, a, linenos = ns[order.keep], a[order.keep], linenos[order.keep]
    check_unit_norm(a[:, 3:7], path, linenos)
    times, origin = rebase_nanoseconds(ns)
    meta: dict[str, object] = {"source": str(path), "format": "euroc"}
    if order.changed:
        meta["dropped_duplicate_stamps"] = order.duplicates
        meta["sorted_unordered_stamps"] = order.unordered
    repeated = order.repeated_rows(times, raw[:, 3:7], raw[:, 0:3]) if order.changed else None
    return Trajectory(times, a[:, 3:7], a[:, 0:3], metadata=meta, time_origin=origin, repeated_rows=repeated)


def _locate_bad_line(path: Path, body: list[str], linenos: np.ndarray, names: list[str],
                     cols: list[int], layout: str) -> None:
    """Raise the error for the first line that does not parse."""
    ncols = len(names)
    for line, lineno in zip(body, linenos):
        fields = line.split(",")
        if len(fields) != ncols:
            raise InputError(
                f"expected {ncols} comma-separated values ({layout} columns), found {len(fields)}",
                path, int(lineno),
            )
        f = fields[cols[0]].strip()
        try:
            v = int(f)
        except ValueError:
            what = "not an integer number of nanoseconds" if is_number(f) else "not a number"
            raise InputError(f"timestamp {f!r} is {what}", path, int(lineno)) from None
        if not -(2**63) <= v < 2**63:
            raise InputError(f"timestamp {f!r} is beyond the int64 range of nanoseconds", path, int(lineno))
        for c in cols[1:]:
            if not is_number(fields[c]):
                raise InputError(f"not a number: {fields[c].strip()!r} ({names[c]})", path, int(lineno))
    raise InputError("could not parse the file", path)  # pragma: no cover - defensive


def format_euroc(traj: Trajectory) -> str:
    """The 8-column pose-only EuRoC text of ``traj``: integer nanosecond stamps (the origin
    added back, exact for stamps read from nanoseconds), floats as their shortest
    round-trip text."""
    ns = traj.time_origin.absolute_nanoseconds(traj.times).tolist()
    a = np.column_stack([traj.positions, traj.quaternions]).tolist()
    body = "".join(f"{t}," + ",".join(map(repr, row)) + "\n" for t, row in zip(ns, a))
    return EUROC_HEADER + "\n" + body


def write_euroc(traj: Trajectory, path: str | os.PathLike[str]) -> None:
    """Write ``traj`` as a pose-only EuRoC csv (``vicon0/data.csv`` layout), atomically:
    ``#timestamp [ns],p_RS_R_x [m],...,q_RS_w [],...`` (world_from_cam, metres, wxyz)."""
    text = format_euroc(traj)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
