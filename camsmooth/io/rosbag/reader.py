"""Reading a trajectory from a ROS bag: the topic chosen, then its poses or its tf tree
(see the package docstring for what is read and how it is timed)."""

from __future__ import annotations

import os
from pathlib import Path

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.io.rosbag.bags import (
    POSE_TYPES,
    TF_TYPES,
    _choose_topic,
    _is_tf,
    _listing,
    _open,
    _short,
    _topics,
)
from camsmooth.io.rosbag.ids import split_tf_id
from camsmooth.io.rosbag.poses import _read_poses
from camsmooth.io.rosbag.tf import _read_tf
from camsmooth.trajectory import Trajectory

__all__ = ["read_bag", "list_pose_topics"]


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
    static_topic: str | None = None,
    strict: bool = False,
) -> Trajectory:
    """Read a trajectory from a ROS bag; errors are one line naming the file.

    ``path``: a ROS 1 ``.bag`` file, a ROS 2 bag folder (``metadata.yaml`` with ``.db3`` or
    ``.mcap`` files), or a ROS 2 ``.db3``/``.mcap`` file (its folder is read when it holds a
    ``metadata.yaml``, so split bags are read whole).

    ``topic``: the topic to read. Without it, the one pose topic of the bag is read (an error
    lists the candidates when there are none or several); with ``parent_frame`` and
    ``child_frame`` but no topic, ``/tf``. Frame names are compared without a leading ``/``.
    A topic not in the bag is also looked up with its leading ``/`` added or taken away (ROS 1
    bags name ``/groundtruth`` what evo's examples call ``groundtruth``). ``topic`` may be evo's
    tf id instead, ``/tf:parent.child`` or ``/tf:parent.child:/tf_static`` (the tf topic, the
    frames and the static links' topic; :func:`camsmooth.io.rosbag.ids.split_tf_id`).
    ``static_topic``: the topic of the static links (default ``<topic>_static`` when the bag has
    it).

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
    tf_id = split_tf_id(topic) if topic is not None else None
    if tf_id is not None:
        if parent_frame is not None or child_frame is not None or static_topic is not None:
            raise CamsmoothError(f"{path}: {topic} names its frames already; give the tf id or "
                                 "`read_bag(parent_frame, child_frame)`, not both")
        topic, parent_frame, child_frame = tf_id.topic, tf_id.parent, tf_id.child
        static_topic = tf_id.static_topic
    with _open(path) as reader:
        topics = _topics(reader, path)
        frames_given = parent_frame is not None or child_frame is not None
        name = _choose_topic(path, topics, _as_in_bag(topic, topics), frames_given)
        msgtype = topics[name][0]
        if msgtype in POSE_TYPES:
            if frames_given or static_topic is not None:
                raise CamsmoothError(
                    f"{path}: parent and child frames apply to a tf topic; {name} is "
                    f"{_short(msgtype)}, whose frames come from its messages"
                )
            return _read_poses(reader, path, name, msgtype, strict)
        if static_topic is not None:
            static = _as_in_bag(static_topic, topics)
            if static not in topics or topics[static][0] not in TF_TYPES:
                tfs = {t: v for t, v in topics.items() if v[0] in TF_TYPES}
                raise InputError(f"no tf topic {static_topic!r} for the static links; tf topics there: "
                                 f"{_listing(tfs)}", path)
        else:
            companion = topics.get(f"{name}_static")
            static = f"{name}_static" if companion and companion[0] in TF_TYPES else None
        return _read_tf(reader, path, name, static, parent_frame, child_frame, strict)


def _as_in_bag(topic: str | None, topics: dict[str, tuple[str, int]]) -> str | None:
    """``topic`` as the bag spells it: with its leading ``/`` added or taken away when only
    that spelling is there (an exact name always wins)."""
    if topic is None or topic in topics:
        return topic
    other = topic[1:] if topic.startswith("/") else "/" + topic
    return other if other in topics else topic
