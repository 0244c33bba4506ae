"""Camera trajectories from ROS bags (ROS 1 ``.bag``, ROS 2 sqlite3 ``.db3`` and ``.mcap``).

Reading goes through the pure-Python ``rosbags`` library (the ``ros`` extra:
``pip install 'camsmooth[ros]'``), imported only when a bag is read, so the core install does
not need it. Messages are deserialised with the type definitions the bag carries (ROS 2 bags
without them fall back to the Humble typestore; the pose messages are the same in every distro).

What is read, as world_from_cam poses (the child's pose in the parent frame: ``R`` rotates the
child's axes into the parent's, ``c`` is the child's origin in the parent frame, in metres):

* ``geometry_msgs/msg/PoseStamped`` (``pose``), ``geometry_msgs/msg/PoseWithCovarianceStamped``
  (``pose.pose``; the covariance is ignored) and ``nav_msgs/msg/Odometry`` (``pose.pose``; the
  twist is ignored), one pose per message;
* a tf tree: ``tf2_msgs/msg/TFMessage`` on ``/tf`` (and its static links on ``/tf_static``),
  with the transforms from ``parent_frame`` to ``child_frame`` composed through the tree, as
  tf2's ``lookupTransform(parent, child, t)`` would (see :func:`read_bag` for the timing).

Axes are taken as the bag has them: ROS optical frames (``*_optical_frame``) are x right, y down,
z forward, as camsmooth's cameras are; ROS body frames (``base_link``) are x forward, y left,
z up, and are not turned into camera axes here.

Stamps are the messages' ``header.stamp`` (``sec``, ``nanosec``) as integer nanoseconds, never
float seconds: times start at zero and the first stamp is the trajectory's ``time_origin``, so
``traj.time_origin.absolute_nanoseconds(traj.times)`` gives the stamps back exactly. The bag's
record times are not used. ROS quaternions are ``(x, y, z, w)``; camsmooth's are ``(w, x, y, z)``:
they are converted here. In messages and warnings ``file:N`` names the N-th message (from 1) of
the topic, in the bag's record order.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.geometry import quaternion as qt
from camsmooth.io.stamps import order_stamps
from camsmooth.io.tum import check_unit_norm
from camsmooth.lazy import optional_import
from camsmooth.timebase import rebase_nanoseconds
from camsmooth.trajectory import Trajectory

__all__ = ["read_bag", "list_pose_topics", "POSE_TYPES", "TF_TYPES"]

# Message types read as one pose per message -> the attribute path to their geometry_msgs/Pose.
POSE_TYPES: dict[str, tuple[str, ...]] = {
    "geometry_msgs/msg/PoseStamped": ("pose",),
    "geometry_msgs/msg/PoseWithCovarianceStamped": ("pose", "pose"),
    "nav_msgs/msg/Odometry": ("pose", "pose"),
}
# tf trees; ``tf/msg/tfMessage`` is the pre-tf2 ROS 1 type, with the same fields.
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")

# -- public API ----------------------------------------------------------------------------------


def list_pose_topics(path: str | os.PathLike[str]) -> list[tuple[str, str, int]]:
    """The topics :func:`read_bag` can read, as ``(topic, message type, message count)``.

    Pose topics (PoseStamped, PoseWithCovarianceStamped, Odometry) and tf topics (TFMessage;
    their ``*_static`` companions are left out, a static chain has no trajectory), sorted by
    topic name. Message types are spelled the ROS 2 way (``geometry_msgs/msg/PoseStamped``)
    for ROS 1 bags too.
    """
    path = Path(path)
    with _open(path) as reader:
        topics = _topics(reader, path)
    return [(t, m, n) for t, (m, n) in topics.items() if m in POSE_TYPES or _is_tf(t, m)]


def read_bag(
    path: str | os.PathLike[str],
    *,
    topic: str | None = None,
    parent_frame: str | None = None,
    child_frame: str | None = None,
    strict: bool = False,
) -> Trajectory:
    """Read a trajectory from a ROS bag; errors are one line naming the file.

    ``path``: a ROS 1 ``.bag`` file, a ROS 2 bag folder (``metadata.yaml`` with ``.db3`` or
    ``.mcap`` files), or a ROS 2 ``.db3``/``.mcap`` file (its folder is read when it holds a
    ``metadata.yaml``, so split bags are read whole).

    ``topic``: the topic to read. Without it, the one pose topic of the bag is read (an error
    lists the candidates when there are none or several); with ``parent_frame`` and
    ``child_frame`` but no topic, ``/tf``. Frame names are compared without a leading ``/``.

    Pose topics give one pose per message. A tf topic gives the pose of ``child_frame`` in
    ``parent_frame``, composed through the tree (up from ``parent_frame`` to the common
    ancestor and down to ``child_frame``); links seen only on ``<topic>_static`` are constant.
    **Timing:** one pose per stamp of the dynamic link nearest ``child_frame`` on that path
    (the last one met going from parent to child: in map -> odom -> base_link -> camera with a
    static camera link, odom -> base_link, usually the fastest); every other dynamic link is
    interpolated at that stamp between its two bracketing messages (positions linearly,
    rotations by slerp the short way), as tf2 does. Like tf2 it does not extrapolate: stamps
    outside another dynamic link's first..last message are dropped, with one warning.

    Exact duplicate stamps keep their first message and unordered ones are sorted, each with
    one warning (:func:`camsmooth.io.stamps.order_stamps`; for tf, per dynamic link);
    ``strict=True`` refuses both. Quaternions further than 1e-3 from unit norm are normalised
    with one warning. ``metadata``: ``source``, ``format`` (``"bag"``), ``topic``, the frames
    (``parent_frame`` from ``header.frame_id``, ``child_frame`` for Odometry and tf) and, for
    tf, ``static_topic`` and ``timing_link``.
    """
    path = Path(path)
    with _open(path) as reader:
        topics = _topics(reader, path)
        frames_given = parent_frame is not None or child_frame is not None
        name = _choose_topic(path, topics, topic, frames_given)
        msgtype = topics[name][0]
        if msgtype in POSE_TYPES:
            if frames_given:
                raise CamsmoothError(
                    f"{path}: parent and child frames apply to a tf topic; {name} is "
                    f"{_short(msgtype)}, whose frames come from its messages"
                )
            return _read_poses(reader, path, name, msgtype, strict)
        companion = topics.get(f"{name}_static")
        static = f"{name}_static" if companion and companion[0] in TF_TYPES else None
        return _read_tf(reader, path, name, static, parent_frame, child_frame, strict)


# -- opening bags and listing topics -------------------------------------------------------------


class _open:
    """``with _open(path) as reader``: an open ``AnyReader``, every rosbags failure (missing
    extra, damaged file) turned into a one-line error naming the file."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.reader: Any = None

    def __enter__(self) -> Any:
        AnyReader = optional_import("rosbags.highlevel", "reading ROS bags").AnyReader
        from rosbags.typesys import Stores, get_typestore
        source = _bag_source(self.path)
        errors = _bag_errors()
        try:
            # Only used when a ROS 2 bag carries no type definitions (sqlite3 bags before Iron).
            default = get_typestore(Stores.ROS2_HUMBLE)
            reader = AnyReader([source], default_typestore=default)
            reader.open()
        except errors as err:
            raise _damaged(self.path, err) from None
        self.reader = reader
        return reader

    def __exit__(self, *exc: object) -> None:
        if self.reader is not None:
            try:
                self.reader.close()
            except _bag_errors():  # closing a damaged bag must not hide the error being raised
                pass


def _bag_source(path: Path) -> Path:
    """What to hand to ``AnyReader``: the bag file, or the ROS 2 folder."""
    if not path.exists():
        raise InputError("no such file or folder", path)
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            raise InputError("not a ROS 2 bag folder: it has no metadata.yaml", path)
        return path
    ext = path.suffix.lower()
    if ext == ".bag":
        return path
    if ext in (".db3", ".mcap"):
        # The folder's metadata.yaml lists every split of the recording and its message counts.
        return path.parent if (path.parent / "metadata.yaml").is_file() else path
    raise InputError(
        f"not a ROS bag: expected a .bag file, a ROS 2 bag folder, or a .db3/.mcap file, "
        f"got {ext or 'no extension'!r}",
        path,
    )


def _bag_errors() -> tuple[type[BaseException], ...]:
    """The exceptions that mean a bag could not be read (rosbags' own and those of the storage
    and decompression layers it does not wrap)."""
    import sqlite3
    import struct

    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.serde import SerdeError
    from rosbags.typesys import TypesysError

    errors: list[type[BaseException]] = [
        AnyReaderError, Reader1Error, Reader2Error, SerdeError, TypesysError,
        sqlite3.Error, struct.error, EOFError, OSError, ValueError, KeyError, IndexError,
        RuntimeError,  # lz4 reports a damaged ROS 1 chunk as RuntimeError
    ]
    try:  # rosbags reads sqlite3 bags through apsw; a page damaged mid-file surfaces as its error
        import apsw

        errors.append(apsw.Error)
    except ImportError:  # pragma: no cover - older rosbags use sqlite3
        pass
    return tuple(errors)


def _damaged(path: Path, err: BaseException) -> InputError:
    detail = " ".join(str(err).split()) or type(err).__name__  # rosbags' YAML errors span lines
    if len(detail) > 200:
        detail = detail[:197] + "..."
    return InputError(f"cannot read the ROS bag ({detail})", path)


def _topics(reader: Any, path: Path) -> dict[str, tuple[str, int]]:
    """topic -> (message type, count), by topic name; a topic with several types is named
    ``"mixed"`` (it is not read)."""
    try:
        info = reader.topics
    except _bag_errors() as err:
        raise _damaged(path, err) from None
    return {name: (t.msgtype or "mixed", int(t.msgcount)) for name, t in sorted(info.items())}


def _short(msgtype: str) -> str:
    return msgtype.rsplit("/", 1)[-1]


def _is_tf(topic: str, msgtype: str) -> bool:
    return msgtype in TF_TYPES and not topic.endswith("_static")


def _listing(items: dict[str, tuple[str, int]]) -> str:
    return ", ".join(f"{t} ({_short(m)}, {n})" for t, (m, n) in items.items()) or "none"


def _choose_topic(path: Path, topics: dict[str, tuple[str, int]], topic: str | None, frames: bool) -> str:
    """The topic to read, or a one-line error listing what there is."""
    poses = {t: v for t, v in topics.items() if v[0] in POSE_TYPES}
    tfs = {t: v for t, v in topics.items() if _is_tf(t, v[0])}
    if topic is not None:
        if topic not in topics:
            raise InputError(f"no topic {topic!r}; topics there: {_listing(topics)}", path)
        msgtype = topics[topic][0]
        if msgtype in TF_TYPES and topic.endswith("_static"):
            raise InputError(
                f"{topic} holds only static links, no trajectory; read the moving tree with `topic` "
                f"{topic[: -len('_static')]} (its static links are used with it)",
                path,
            )
        if msgtype not in POSE_TYPES and not _is_tf(topic, msgtype):
            raise InputError(
                f"topic {topic} is {msgtype}, not a pose (PoseStamped, PoseWithCovarianceStamped, "
                f"Odometry) or a tf tree (TFMessage); readable topics: {_listing(poses | tfs)}",
                path,
            )
        return topic
    if frames:
        if "/tf" in tfs:
            return "/tf"
        if len(tfs) == 1:
            return next(iter(tfs))
        if tfs:
            raise InputError(f"{len(tfs)} tf topics; choose one with `topic`: {_listing(tfs)}", path)
        raise InputError(f"no tf topic to look the frames up in; topics there: {_listing(topics)}", path)
    if len(poses) == 1:
        return next(iter(poses))
    tf_hint = (
        f"; or compose the tf tree with `topic` {next(iter(tfs))} and "
        "`read_bag(parent_frame, child_frame)`" if tfs else ""
    )
    if not poses:
        raise InputError(
            f"no pose topics (PoseStamped, PoseWithCovarianceStamped, Odometry){tf_hint}; "
            f"topics there: {_listing(topics)}",
            path,
        )
    raise InputError(f"{len(poses)} pose topics; choose one with `topic`: {_listing(poses)}{tf_hint}", path)


def _messages(reader: Any, path: Path, topics: tuple[str, ...]) -> Iterator[tuple[str, Any]]:
    """``(topic, message)`` in record order, damaged data reported as a one-line error."""
    errors = _bag_errors()
    try:
        conns = [c for c in reader.connections if c.topic in topics]
        it = reader.messages(connections=conns)
    except errors as err:
        raise _damaged(path, err) from None
    while True:
        # The try covers rosbags only, not the caller's code run between the yields.
        try:
            conn, _, raw = next(it)
            msg = reader.deserialize(raw, conn.msgtype)
        except StopIteration:
            return
        except errors as err:
            raise _damaged(path, err) from None
        yield conn.topic, msg


# -- pose messages -------------------------------------------------------------------------------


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


# -- tf trees ------------------------------------------------------------------------------------


@dataclass
class _Link:
    """One parent -> child transform of the tree: dynamic samples, or a static value."""

    parent: str
    child: str
    stamps: list[int] = field(default_factory=list)
    lines: list[int] = field(default_factory=list)  # message number on the tf topic
    rows: list[tuple[float, ...]] = field(default_factory=list)  # tx ty tz qw qx qy qz
    static: tuple[float, ...] | None = None
    static_line: int = 0

    @property
    def name(self) -> str:
        return f"{self.parent}->{self.child}"

    @property
    def dynamic(self) -> bool:
        return bool(self.stamps)


@dataclass
class _Samples:
    """A link's transforms, time-ordered: ``stamps`` int64 ns (one row for a static link)."""

    stamps: NDArray[np.int64]
    q: NDArray[np.float64]  # (n, 4) wxyz, unit
    t: NDArray[np.float64]  # (n, 3)


def _read_tf(
    reader: Any,
    path: Path,
    topic: str,
    static_topic: str | None,
    parent_frame: str | None,
    child_frame: str | None,
    strict: bool,
) -> Trajectory:
    # child frame -> parent frame -> link; tf allows one parent per frame, checked on the path.
    links: dict[str, dict[str, _Link]] = {}
    names = (topic,) if static_topic is None else (topic, static_topic)
    count = dict.fromkeys(names, 0)
    where = " or ".join(names)
    for name, msg in _messages(reader, path, names):
        count[name] += 1
        for tr in msg.transforms:
            parent, child = _frame(tr.header.frame_id), _frame(tr.child_frame_id)
            link = links.setdefault(child, {}).setdefault(parent, _Link(parent, child))
            v, r = tr.transform.translation, tr.transform.rotation
            row = (v.x, v.y, v.z, r.w, r.x, r.y, r.z)
            if name == topic:
                link.stamps.append(_stamp_ns(tr.header))
                link.lines.append(count[name])
                link.rows.append(row)
            else:  # /tf_static is latched and re-recorded: the last value is the one in force
                link.static, link.static_line = row, count[name]
    if count[topic] == 0:
        raise InputError(f"topic {topic} has no messages", path)
    frames = sorted({f for child, parents in links.items() for f in (child, *parents)})
    if parent_frame is None or child_frame is None:
        raise InputError(
            "a tf topic needs a parent and a child frame (`read_bag(parent_frame, child_frame)`); "
            f"frames in {where}: "
            f"{', '.join(frames) or 'none'}",
            path,
        )
    parent, child = _frame(parent_frame), _frame(child_frame)
    for f in (parent, child):
        if f not in frames:
            raise InputError(f"no frame {f!r} in {where}; frames there: {', '.join(frames)}", path)
    if parent == child:
        raise CamsmoothError(f"{path}: parent and child frame are both {parent!r}; no motion to read")
    up, down = _path(links, parent, child, path, where)
    chain = [(link, True) for link in up] + [(link, False) for link in reversed(down)]
    dynamic = [link for link, _ in chain if link.dynamic]
    if not dynamic:
        raise InputError(f"every link from {parent} to {child} is static; no trajectory to read", path)
    timing = dynamic[-1]  # nearest the child: the chain runs parent -> child
    samples = {id(link): _samples(link, path, strict) for link, _ in chain}
    ns = samples[id(timing)].stamps
    keep = np.ones(len(ns), dtype=bool)
    for link in dynamic[:-1]:
        s = samples[id(link)].stamps
        keep &= (ns >= s[0]) & (ns <= s[-1])
    if not keep.all():
        if not keep.any():
            raise InputError(
                f"no stamp of {timing.name} lies within the stamps of every other moving link on the "
                f"way from {parent} to {child} ({', '.join(link.name for link in dynamic[:-1])}); "
                "tf does not extrapolate",
                path,
            )
        warnings.warn(
            f"{path}: {int((~keep).sum())} of {len(ns)} poses of {timing.name} lie outside the stamps "
            f"of another moving link on the way from {parent} to {child}; dropped them "
            "(tf does not extrapolate)",
            stacklevel=3,
        )
        ns = ns[keep]
    # Compose parent_from_child = inv(lca_from_parent) * lca_from_child, link by link in chain order.
    q = np.tile(qt.IDENTITY, (len(ns), 1))
    t = np.zeros((len(ns), 3))
    for link, inverted in chain:
        lq, lt = _at(samples[id(link)], ns)
        if inverted:  # going up from the parent: the link's inverse
            lq = qt.conjugate(lq)
            lt = -qt.rotate(lq, lt)
        t = t + qt.rotate(q, lt)
        q = qt.multiply(q, lq)
    times, origin = rebase_nanoseconds(ns)
    meta: dict[str, Any] = {
        "source": str(path), "format": "bag", "topic": topic, "parent_frame": parent,
        "child_frame": child, "timing_link": timing.name,
    }
    if static_topic is not None:
        meta["static_topic"] = static_topic
    return Trajectory(times, q, t, metadata=meta, time_origin=origin)


def _path(
    links: dict[str, dict[str, _Link]], parent: str, child: str, path: Path, where: str
) -> tuple[list[_Link], list[_Link]]:
    """The links up from ``parent`` to the common ancestor and up from ``child`` to it."""

    def ancestry(frame: str) -> list[_Link]:
        out: list[_Link] = []
        seen = {frame}
        while frame in links:
            parents = links[frame]
            if len(parents) > 1:
                names = ", ".join(sorted(parents))
                raise InputError(f"frame {frame!r} has several parents in {where}: {names}", path)
            link = next(iter(parents.values()))
            if link.parent in seen:
                raise InputError(f"the tf tree in {where} has a loop through {link.parent!r}", path)
            seen.add(link.parent)
            out.append(link)
            frame = link.parent
        return out

    up, down = ancestry(parent), ancestry(child)
    roots_up = [parent] + [link.parent for link in up]
    roots_down = [child] + [link.parent for link in down]
    common = next((f for f in roots_up if f in set(roots_down)), None)
    if common is None:
        raise InputError(
            f"frames {parent!r} and {child!r} are in different trees in {where} "
            f"(roots {roots_up[-1]!r} and {roots_down[-1]!r})",
            path,
        )
    return up[: roots_up.index(common)], down[: roots_down.index(common)]


def _samples(link: _Link, path: Path, strict: bool) -> _Samples:
    """A link's transforms checked, time-ordered and normalised."""
    if link.dynamic:
        ns = np.array(link.stamps, dtype=np.int64)
        a = np.array(link.rows, dtype=np.float64)
        lines = np.array(link.lines)
    else:
        ns = np.zeros(1, dtype=np.int64)
        a = np.array([link.static], dtype=np.float64)
        lines = np.array([link.static_line])
    _check_values(a[:, :3], a[:, 3:], path, lines, f"tf link {link.name}")
    if link.dynamic:
        order = order_stamps(ns, path, lines, strict=strict)
        if order.changed:
            ns, a, lines = ns[order.keep], a[order.keep], lines[order.keep]
    check_unit_norm(a[:, 3:], path, lines)
    return _Samples(ns, qt.normalize(a[:, 3:]), a[:, :3])


def _at(s: _Samples, ns: NDArray[np.int64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The link's transform at stamps ``ns`` (within its span): bracketing samples, positions
    interpolated linearly and rotations by slerp along the short arc; a static link as is."""
    n = len(s.stamps)
    if n == 1:
        return np.broadcast_to(s.q[0], (len(ns), 4)), np.broadcast_to(s.t[0], (len(ns), 3))
    i = np.clip(np.searchsorted(s.stamps, ns, side="right") - 1, 0, n - 2)
    j = i + 1
    # Differences in integers: a float64 of a stamp near 1.7e18 ns is 256 ns coarse.
    u = (ns - s.stamps[i]).astype(np.float64) / (s.stamps[j] - s.stamps[i]).astype(np.float64)
    q0, q1 = s.q[i], s.q[j]
    q1 = np.where((qt.dot(q0, q1) < 0)[:, None], -q1, q1)
    q = qt.slerp(q0, q1, u)
    t = s.t[i] + u[:, None] * (s.t[j] - s.t[i])
    return q, t
