"""A tf tree: the pose of one frame in another, composed through the tree's links as tf2's
``lookupTransform(parent, child, t)`` would (timed by the moving link nearest the child, the
other moving links interpolated at its stamps, never extrapolated)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import CamsmoothError, InputError
from camsmooth.geometry import quaternion as qt
from camsmooth.io.rosbag.bags import _messages
from camsmooth.io.rosbag.poses import _check_values, _frame, _stamp_ns
from camsmooth.io.stamps import order_stamps
from camsmooth.io.tum import check_unit_norm
from camsmooth.timebase import rebase_nanoseconds
from camsmooth.trajectory import Trajectory
from camsmooth.wording import plural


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
            f"{path}: {int((~keep).sum())} of {len(ns)} {plural('pose', len(ns))} of {timing.name} lie "
            "outside the stamps "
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
