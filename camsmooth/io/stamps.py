"""Stamps as real files have them: repeated, out of order, absolute.

Real ground truths repeat a stamp exactly now and then (TUM fr2/desk, EuRoC estimates) and
logs merged from several sources are not always sorted. evo reads such files; so does
camsmooth: exact duplicates keep their first row, unordered rows are sorted (stably), and
each is reported once, with a count and the first line. ``strict=True`` refuses both.

The dropped rows are not thrown away: :class:`RepeatedRows` (the trajectory's ``repeated_rows``)
keeps their poses beside the index of the row they repeat, so that an evaluation can count
every row of the file as evo does (:func:`camsmooth.evaluation.associate`). The duplicate
warning is a :class:`RepeatedStampWarning` carrying where the repeats are, so that a caller that
counts every row can say so instead of "kept the first" (``camsmooth eval`` does).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from camsmooth.errors import InputError
from camsmooth.trajectory import RepeatedRows

__all__ = ["RepeatedStamps", "RepeatedStampWarning", "StampOrder", "order_stamps"]

KEPT_FIRST = "kept the first"  # the rows after it are in Trajectory.repeated_rows


@dataclass(frozen=True)
class RepeatedStamps:
    """Where a file repeats a stamp exactly: the first repeat (``line``, the same stamp as
    ``first_line``) and how many rows repeat an earlier one (``rows``)."""

    source: str
    line: int
    stamp: str
    first_line: int
    rows: int

    def message(self, used: str = KEPT_FIRST) -> str:
        """The warning's text, ending in what was done with the rows (``used``)."""
        more = f" ({self.rows} rows in all)" if self.rows > 1 else ""
        return (f"{self.source}:{self.line}: duplicate timestamp {self.stamp}, the same as line "
                f"{self.first_line}: {used}{more}")


class RepeatedStampWarning(UserWarning):
    """A file repeats stamps exactly (the reader keeps the first row of each, the others in
    ``Trajectory.repeated_rows``). ``found`` says where; a caller that goes on to use every row
    (an evaluation counting them as evo does) can catch this and say that instead."""

    def __init__(self, found: RepeatedStamps, used: str = KEPT_FIRST) -> None:
        super().__init__(found.message(used))
        self.found = found


@dataclass(frozen=True)
class StampOrder:
    """Which rows to keep, in time order, and what was done to get there."""

    keep: NDArray[np.intp]  # row indices, in increasing time
    duplicates: int  # rows dropped because their stamp repeats an earlier row's exactly
    unordered: int  # rows whose stamp is smaller than the one before them in the file
    dropped: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, np.intp))  # their rows
    twins: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, np.intp))  # index in keep

    @property
    def changed(self) -> bool:
        return self.duplicates > 0 or self.unordered > 0

    def repeated_rows(self, times: NDArray[np.float64], quaternions: NDArray[np.float64],
                      positions: NDArray[np.float64]) -> RepeatedRows | None:
        """The dropped rows' poses (``quaternions`` wxyz and ``positions`` of every row, in
        file order) beside the ``times`` of the trajectory kept; ``None`` without repeats."""
        if len(self.dropped) == 0:
            return None
        q = np.asarray(quaternions, dtype=np.float64)[self.dropped]
        return RepeatedRows(self.twins, np.asarray(times)[self.twins],
                            q / np.linalg.norm(q, axis=1, keepdims=True),
                            np.asarray(positions, dtype=np.float64)[self.dropped])


def order_stamps(
    stamps: NDArray, path: object, lines: NDArray | None = None, *, strict: bool = False
) -> StampOrder:
    """Sort rows by stamp and drop exact repeats (the first row of each stamp is kept).

    ``stamps``: float64 seconds or int64 nanoseconds, in file order; ``lines``: the file line
    of each row (for messages; row numbers + 1 when ``None``). Warns once for duplicates and
    once for unordered rows; with ``strict`` either is an :class:`InputError` naming the line.
    """
    n = len(stamps)
    where = np.arange(1, n + 1) if lines is None else np.asarray(lines)
    steps = np.diff(stamps)
    if n < 2 or bool((steps > 0).all()):
        return StampOrder(np.arange(n), 0, 0)
    back = np.flatnonzero(steps < 0) + 1
    order = np.argsort(stamps, kind="stable")
    s = stamps[order]
    repeat = np.flatnonzero(s[1:] == s[:-1]) + 1  # positions in sorted order
    if strict:
        if len(repeat):
            i = int(order[repeat[0]])
            first = int(order[repeat[0] - 1])
            raise InputError(
                f"duplicate timestamp {_stamp(stamps[i])} (also on line {int(where[first])}); "
                "without `strict` the first is kept", path, int(where[i]),
            )
        i = int(back[0])
        raise InputError(
            f"timestamp {_stamp(stamps[i])} is before the previous line's {_stamp(stamps[i - 1])}; "
            "without `strict` the rows are sorted", path, int(where[i]),
        )
    keep_sorted = np.ones(n, dtype=bool)
    keep_sorted[repeat] = False
    keep = order[keep_sorted]
    if len(repeat):
        i = int(order[repeat[0]])
        first = int(order[repeat[0] - 1])
        found = RepeatedStamps(str(path), int(where[i]), _stamp(stamps[i]), int(where[first]), len(repeat))
        warnings.warn(RepeatedStampWarning(found), stacklevel=3)
    if len(back):
        i = int(back[0])
        more = f" ({len(back)} places in all)" if len(back) > 1 else ""
        warnings.warn(
            f"{path}:{int(where[i])}: timestamp {_stamp(stamps[i])} goes back from "
            f"{_stamp(stamps[i - 1])}; sorted the rows by time{more}",
            stacklevel=3,
        )
    run = np.cumsum(np.r_[True, s[1:] != s[:-1]]) - 1  # index in keep of each sorted row's stamp
    return StampOrder(keep, len(repeat), len(back), order[repeat], run[repeat])


def _stamp(v: object) -> str:
    """A stamp as the number it is (no ``np.float64(...)``)."""
    if isinstance(v, (np.integer, int)):
        return str(int(v))
    return repr(float(v))
