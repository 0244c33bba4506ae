"""Pose messages (PoseStamped, PoseWithCovarianceStamped, Odometry): one pose per message,
stamped by ``header.stamp`` in integer nanoseconds."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import InputError
from camsmooth.io.rosbag.bags import POSE_TYPES, _messages
from camsmooth.io.stamps import order_stamps
from camsmooth.io.tum import check_unit_norm
from camsmooth.timebase import rebase_nanoseconds
from camsmooth.trajectory import Trajectory


def _stamp_ns(header: Any) -> int:
    """``header.stamp`` as integer nanoseconds (Python ints: exact at any epoch)."""
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _frame(name: str) -> str:
    # tf2 drops a leading slash (ROS 1 bags often have "/map").
    return name.lstrip("/")


def _read_poses(reader: Any, path: Path, topic: str, msgtype: str, strict: bool) -> Trajectory:
    attrs = POSE_TYPES[msgtype]
    stamps: list[int] = []
    rows: list[tuple[float, ...]] = []
    frame_id = child = None
    for _, msg in _messages(reader, path, (topic,)):
        pose = msg
        for a in attrs:
            pose = getattr(pose, a)
        p, o = pose.position, pose.orientation
        stamps.append(_stamp_ns(msg.header))
        rows.append((p.x, p.y, p.z, o.w, o.x, o.y, o.z))  # ROS xyzw -> camsmooth wxyz
        if frame_id is None:
            frame_id = msg.header.frame_id
            child = getattr(msg, "child_frame_id", None)
    if not stamps:
        raise InputError(f"topic {topic} has no messages", path)
    ns = np.array(stamps, dtype=np.int64)
    a = np.array(rows, dtype=np.float64)
    lines = np.arange(1, len(ns) + 1)
    _check_values(a[:, :3], a[:, 3:], path, lines, topic)
    if len(ns) > 1 and not ns.any():
        raise InputError(f"every header stamp on {topic} is zero: the publisher did not set them", path)
    order = order_stamps(ns, path, lines, strict=strict)
    raw = a
    if order.changed:
        ns, a, lines = ns[order.keep], a[order.keep], lines[order.keep]
    check_unit_norm(a[:, 3:], path, lines)
    times, origin = rebase_nanoseconds(ns)
    meta: dict[str, Any] = {"source": str(path), "format": "bag", "topic": topic}
    if frame_id:
        meta["parent_frame"] = _frame(frame_id)
    if child:
        meta["child_frame"] = _frame(child)
    if order.changed:
        meta["dropped_duplicate_stamps"] = order.duplicates
        meta["sorted_unordered_stamps"] = order.unordered
    repeated = order.repeated_rows(times, raw[:, 3:], raw[:, :3]) if order.changed else None
    return Trajectory(times, a[:, 3:], a[:, :3], metadata=meta, time_origin=origin, repeated_rows=repeated)


def _check_values(p: NDArray, q: NDArray, path: Path, lines: NDArray, topic: str) -> None:
    """NaN/inf and zero quaternions, named by message (Trajectory would only say the frame)."""
    bad = ~(np.isfinite(p).all(axis=1) & np.isfinite(q).all(axis=1))
    if bad.any():
        raise InputError(f"NaN or infinite value in a pose on {topic}", path, int(lines[np.argmax(bad)]))
    zero = ~q.any(axis=1)
    if zero.any():
        raise InputError(f"zero quaternion on {topic}", path, int(lines[np.argmax(zero)]))
