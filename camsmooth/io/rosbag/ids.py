"""evo's tf trajectory ids: ``/tf:parent.child`` (and ``/tf:parent.child:/tf_static``).

evo names the trajectory of frame ``child`` in frame ``parent`` on the tf topic ``/tf`` as
``/tf:parent.child``, optionally followed by the topic of the static links
(``evo/tools/tf_id.py``: the part before the first ``:`` is the topic, the last ``:`` before
the static topic, the first ``.`` between the frames). :func:`split_tf_id` reads one the same
way, so a topic argument can be either a topic or such an id.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from camsmooth.errors import CamsmoothError

__all__ = ["TfId", "split_tf_id"]

# evo's ROS_NAME_REGEX (a topic name starts with a slash or a letter)
_TOPIC = re.compile(r"[/a-zA-Z][/_0-9a-zA-Z]+")


@dataclass(frozen=True)
class TfId:
    """A tf trajectory: ``child`` in ``parent`` from ``topic``; ``static_topic`` the static
    links' topic when the id names one (``None``: camsmooth's ``<topic>_static``)."""

    topic: str
    parent: str
    child: str
    static_topic: str | None = None


def split_tf_id(text: str) -> TfId | None:
    """``text`` as evo's tf id, or ``None`` when it has no ``:`` (a plain topic).

    A text with a ``:`` that is not a well-formed id raises :class:`CamsmoothError` with
    the form expected (a topic itself never holds a ``:``).
    """
    topic, sep, rest = text.partition(":")
    if not sep:
        return None
    static = None
    if ":" in rest:
        rest, _, static = rest.rpartition(":")
    parent, _, child = rest.partition(".")
    form = "expected a tf id as evo writes them, /tf:PARENT.CHILD (or /tf:PARENT.CHILD:/tf_static)"
    for name in (topic, static):
        if name is not None and _TOPIC.fullmatch(name) is None:
            raise CamsmoothError(f"{text!r}: {name!r} is not a topic name; {form}")
    if not parent or not child:
        raise CamsmoothError(f"{text!r}: the {'parent' if not parent else 'child'} frame is missing; {form}")
    return TfId(topic, parent, child, static or None)
