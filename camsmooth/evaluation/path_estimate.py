"""A fitted path as the estimate: evaluated at the reference's own times, then scored as any
trajectory.

A :class:`~camsmooth.curves.path.PosePath` answers at any time inside its span, so it is
sampled where the reference has poses (each reference time moved onto the path's clock
through both exact time origins), and only there: a reference time outside the path's span
is left out, not extrapolated. The samples carry the reference's own stamps and origin, so
nearest association pairs each with its reference pose exactly. :class:`PathSampling` says
what was done, in the evaluation's report.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, TypeVar

import numpy as np

from camsmooth.curves.path import PosePath
from camsmooth.errors import CamsmoothError
from camsmooth.summaries import summary_repr
from camsmooth.timebase import format_seconds
from camsmooth.trajectory import Trajectory

__all__ = ["PathSampling", "sample_at_reference", "accepts_paths"]

R = TypeVar("R")


@dataclass(frozen=True)
class PathSampling:
    """The estimate was a fitted path, evaluated at the ``times`` reference times inside its
    span ``[t_start, t_end]`` (seconds on the reference's clock); ``outside`` reference times
    lie outside it and were left out."""

    times: int
    outside: int
    t_start: float
    t_end: float

    def summary(self) -> str:
        left = f"; {self.outside} outside it left out" if self.outside else ""
        return (f"estimate: a fitted path, evaluated at the reference's {self.times} times inside its "
                f"span [{format_seconds(self.t_start)}, {format_seconds(self.t_end)}] s{left}")

    __repr__ = summary_repr

    def to_dict(self) -> dict[str, Any]:
        return {"evaluated_at": "reference times inside the path's span", "times": int(self.times),
                "outside": int(self.outside), "span_s": [float(self.t_start), float(self.t_end)]}


def sample_at_reference(path: PosePath, reference: Trajectory) -> tuple[Trajectory, PathSampling]:
    """``path`` at the times of ``reference`` inside the path's span, on the reference's clock
    (its stamps and origin), and what was done."""
    to_path = reference.time_origin.minus(path.time_origin)  # reference clock -> path clock
    t = reference.times + to_path
    inside = (t >= path.t_start) & (t <= path.t_end)
    start, end = path.t_start - to_path, path.t_end - to_path
    if not inside.any():
        raise CamsmoothError(
            f"the path spans [{format_seconds(start)}, {format_seconds(end)}] s and no reference time "
            "lies inside it (use `offset` for a clock offset)")
    sampled = path.sample(t[inside], clamp=True)  # clamp: the end times, rounded on the way
    estimate = sampled.replace(times=reference.times[inside], time_origin=reference.time_origin,
                               metadata={**sampled.metadata, "source": "fitted path"})
    n = int(np.count_nonzero(inside))
    return estimate, PathSampling(n, len(reference) - n, float(start), float(end))


def accepts_paths(evaluate: Callable[..., R]) -> Callable[..., R]:
    """``evaluate(estimate, reference, ...)`` that also takes a fitted :class:`PosePath` as
    the estimate (:func:`sample_at_reference`), saying so in the report's ``sampled_path``."""

    @functools.wraps(evaluate)
    def wrapper(estimate: Any, reference: Any, *args: Any, **options: Any) -> R:
        if isinstance(estimate, PosePath):
            estimate, sampling = sample_at_reference(estimate, reference)
            return replace(evaluate(estimate, reference, *args, **options), sampled_path=sampling)
        if not isinstance(estimate, Trajectory):
            raise CamsmoothError(f"the estimate: a Trajectory or a fitted PosePath, got "
                                 f"{type(estimate).__name__}")
        return evaluate(estimate, reference, *args, **options)

    return wrapper
