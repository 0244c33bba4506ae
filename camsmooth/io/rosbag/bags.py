"""Opening a ROS bag through ``rosbags`` and listing, choosing and reading its topics, every
rosbags failure turned into a one-line error naming the file.

``rosbags`` (the ``ros`` extra) is imported only when a bag is opened. Message types are
spelled the ROS 2 way (``geometry_msgs/msg/PoseStamped``) for ROS 1 bags too.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

from camsmooth.errors import InputError
from camsmooth.lazy import optional_import

__all__ = ["POSE_TYPES", "TF_TYPES"]


# Message types read as one pose per message -> the attribute path to their geometry_msgs/Pose.
POSE_TYPES: dict[str, tuple[str, ...]] = {
    "geometry_msgs/msg/PoseStamped": ("pose",),
    "geometry_msgs/msg/PoseWithCovarianceStamped": ("pose", "pose"),
    "nav_msgs/msg/Odometry": ("pose", "pose"),
}


# tf trees; ``tf/msg/tfMessage`` is the pre-tf2 ROS 1 type, with the same fields.
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")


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
