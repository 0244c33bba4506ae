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

One concern a module: :mod:`.reader` (``read_bag``, ``list_pose_topics``), :mod:`.bags`
(opening bags, their topics and messages), :mod:`.poses` (pose messages), :mod:`.tf`
(composing the tf tree) and :mod:`.ids` (evo's tf ids, ``/tf:map.camera``). This front door
names the public API and loads it on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from camsmooth.lazy import lazy_attributes

if TYPE_CHECKING:
    from camsmooth.io.rosbag.bags import POSE_TYPES, TF_TYPES
    from camsmooth.io.rosbag.ids import TfId, split_tf_id
    from camsmooth.io.rosbag.reader import list_pose_topics, read_bag

__all__ = ["read_bag", "list_pose_topics", "split_tf_id", "TfId", "POSE_TYPES", "TF_TYPES"]

_LAZY = {"read_bag": "reader", "list_pose_topics": "reader", "split_tf_id": "ids", "TfId": "ids",
         "POSE_TYPES": "bags", "TF_TYPES": "bags"}

__getattr__ = lazy_attributes(__name__, _LAZY)
