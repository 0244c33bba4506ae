"""Command-line options that say how to read an input trajectory, for every format.

``add_input_arguments(parser)`` while building the parser; ``input_options(args)`` gives the
keyword options for ``camsmooth.read(args.input, format=..., **options)`` beside the
COLMAP importer's own (``colmap_input_options.import_options``). The options only parse and
check; the readers are in ``camsmooth.io``.

What to read from a ROS bag is said the same way by every command that reads a trajectory:
``--topic`` (a pose topic, a tf topic, or evo's tf id ``/tf:PARENT.CHILD``) and ``--tf
PARENT:CHILD`` (:func:`add_bag_arguments`); a second input has its own pair (``--ref-topic``,
``--ref-tf`` for the reference), and :func:`read_trajectory` reads any input with its pair.
"""

from __future__ import annotations

import argparse
from typing import Any

from camsmooth.errors import CamsmoothError
from camsmooth.io.formats import READ_FORMATS, TIMED_FORMATS

__all__ = ["add_bag_arguments", "add_input_arguments", "bag_options", "input_format", "input_options",
           "read_trajectory"]

TOPIC_HELP = ("ROS bag {what}: the PoseStamped / PoseWithCovarianceStamped / Odometry topic, a tf "
              "topic with {tf}, or evo's tf id /tf:PARENT.CHILD (/tf:PARENT.CHILD:/tf_static "
              "names the static links' topic too; default: the only pose topic, several are listed)")
TF_HELP = ("ROS bag {what}: the pose of frame CHILD in frame PARENT from the tf tree (e.g. "
           "map:camera; on {topic}, default /tf)")


def add_bag_arguments(group: argparse._ActionsContainer, prefix: str = "", what: str = "INPUT") -> None:
    """``--topic``/``--tf`` for the input ``what``, or ``--ref-topic``/``--ref-tf`` with
    ``prefix="ref_"`` (the destinations are ``prefix + "topic"`` and ``prefix + "tf"``)."""
    flag = "--" + prefix.replace("_", "-")
    group.add_argument(f"{flag}topic", dest=f"{prefix}topic", default=None, metavar="TOPIC",
                       help=TOPIC_HELP.format(what=what, tf=f"{flag}tf"))
    group.add_argument(f"{flag}tf", dest=f"{prefix}tf", default=None, metavar="PARENT:CHILD",
                       help=TF_HELP.format(what=what, topic=f"{flag}topic"))


def add_input_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("input")
    g.add_argument("--input-format", choices=READ_FORMATS, default=None,
                   help="how to read INPUT (default: from its content and extension: EuRoC csv "
                   "by its header, KITTI by 12 numbers a line, a COLMAP file means its model folder)")
    g.add_argument("--strict", action="store_true",
                   help="refuse duplicate or unordered timestamps (default: keep the first of "
                   "a repeated stamp, sort unordered lines, and say so)")
    g.add_argument("--times", default=None, metavar="FILE",
                   help="KITTI input: the sequence's times.txt (seconds, one a line; default: "
                   "index / --input-fps, 10 Hz)")
    add_bag_arguments(g, "", "INPUT")


def input_format(args: argparse.Namespace) -> str:
    from camsmooth.io import guess_read_format

    return args.input_format or guess_read_format(args.input)


def input_options(args: argparse.Namespace) -> dict[str, Any]:
    """Reader options from the generic input flags; rejects flags the format does not take."""
    fmt = input_format(args)
    opts: dict[str, Any] = {}
    if args.strict:
        if fmt not in TIMED_FORMATS:
            raise CamsmoothError(f"--strict: only for timed input ({', '.join(TIMED_FORMATS)}); "
                                 f"{args.input} is {fmt}")
        opts["strict"] = True
    if args.times is not None:
        if fmt != "kitti":
            raise CamsmoothError(f"--times: only for KITTI poses; {args.input} is {fmt}")
        opts["times"] = args.times
    opts.update(bag_options(args, args.input, fmt))
    return opts


def bag_options(args: argparse.Namespace, path: object, fmt: str, prefix: str = "") -> dict[str, Any]:
    """``read_bag``'s options from ``--{prefix}topic`` and ``--{prefix}tf`` for the input
    ``path`` of format ``fmt``; refused for an input that is not a bag."""
    topic, tf = getattr(args, f"{prefix}topic", None), getattr(args, f"{prefix}tf", None)
    flag = "--" + prefix.replace("_", "-")
    opts: dict[str, Any] = {}
    if topic is None and tf is None:
        return opts
    if fmt != "bag":
        raise CamsmoothError(f"{flag}topic/{flag}tf: only for ROS bags; {path} is {fmt}")
    if topic is not None:
        opts["topic"] = topic
    if tf is not None:
        parent, sep, child = tf.partition(":")
        if not sep or not parent or not child:
            raise CamsmoothError(f"{flag}tf: expected PARENT:CHILD (e.g. map:camera), got {tf!r}")
        opts["parent_frame"], opts["child_frame"] = parent, child
        opts.setdefault("topic", "/tf")
    return opts


def read_trajectory(args: argparse.Namespace, path: str, prefix: str | None = "", *, strict: bool = False):  # noqa: ANN201
    """Read the input ``path`` with its own bag flags (``prefix``: ``""`` for ``--topic``,
    ``"ref_"`` for ``--ref-topic``; ``None``: an input without them). ``strict`` applies to
    timed formats only. The reader's hints name the flags of this input."""
    from camsmooth.io import guess_read_format, read

    fmt = guess_read_format(path)
    opts = bag_options(args, path, fmt, prefix) if prefix is not None else {}
    if strict and fmt in TIMED_FORMATS:
        opts["strict"] = True
    try:
        return read(path, **opts)
    except CamsmoothError as exc:
        if not prefix:
            raise
        # the library's hints say `topic` and `read_bag(parent_frame, child_frame)`: for
        # this input those are --ref-topic and --ref-tf
        message = (str(exc).replace("`topic`", f"`{prefix}topic`")
                   .replace("`read_bag(parent_frame, child_frame)`", f"`{prefix}tf`"))
        raise CamsmoothError(message) from None
