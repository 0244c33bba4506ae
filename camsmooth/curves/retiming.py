"""Re-timing: how an output clock runs along a path (duration, ease, constant speed).

A :class:`Retiming` maps *output time* to *path time* and back. Output time is counted in
seconds from the output's first frame; path time is the curves' local clock (seconds, see
:class:`~camsmooth.curves.path.PosePath`). Three choices make it:

* ``duration``: the output clock runs from 0 to ``duration`` over the whole path; ``None``:
  it runs on the path's own clock (output time = path time since the path's start);
* ``ease``: a fraction of the output clock at each end over which the speed ramps up from
  rest and down to rest (a smoothstep,
  :func:`~camsmooth.curves.arclength.ease_profile`);
* ``arc``: an :class:`~camsmooth.curves.arclength.ArcLengthTable`, for constant speed
  (equal output steps cover equal arc length).

Output times are counted from the output's start, not from any clock's zero, so that a path
on Unix seconds re-times as exactly as one that starts at 0: a caller adds the output's first
time (0 with a ``duration``, the path's ``t_start`` without one) where it wants stamps.
:meth:`PosePath.sample <camsmooth.curves.path.PosePath.sample>` uses :meth:`Retiming.path_time`
(where each frame is); a viewer that places a path's keys on the output clock uses
:meth:`Retiming.output_time` (when the frames pass each key).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.curves.arclength import ArcLengthTable, ease_profile

Array = NDArray[np.float64]

# ease_profile is increasing but has no closed-form inverse: it is inverted by interpolation
# on this grid of time fractions (steps of 5e-5, far below a frame of any real video).
_EASE_GRID = np.linspace(0.0, 1.0, 20001)


@dataclass(frozen=True, eq=False)
class Retiming:
    """Output time (s from the output's start) <-> path time (the curves' local clock, s).

    ``start`` and ``length``: the path's first local time and its duration (s);
    ``duration``: the output clock's length (s), ``None`` for the path's own; ``ease``: see
    :func:`~camsmooth.curves.arclength.ease_profile`; ``arc``: the arc-length table for
    constant speed, ``None`` for speed as fitted. Build one with :meth:`PosePath.retiming
    <camsmooth.curves.path.PosePath.retiming>`.
    """

    start: float
    length: float
    duration: float | None = None
    ease: float = 0.0
    arc: ArcLengthTable | None = None

    @property
    def span(self) -> float:
        """The output clock's length (s): ``duration``, else the path's."""
        return self.length if self.duration is None else self.duration

    @property
    def identity(self) -> bool:
        """Whether the output runs on the path's own clock unchanged (nothing to re-time)."""
        return self.duration is None and not self.ease > 0 and self.arc is None

    def path_time(self, elapsed: ArrayLike) -> Array:
        """Path times (local s) of the output times ``elapsed`` (s from the output's start,
        held to ``[0, span]``)."""
        frac = np.clip(np.asarray(elapsed, dtype=np.float64) / self.span, 0.0, 1.0)
        progress = ease_profile(frac, self.ease)
        if self.arc is not None:
            return self.arc.time_at(progress * self.arc.length)
        return self.start + progress * self.length

    def output_time(self, path_t: ArrayLike) -> Array:
        """The output times (s from the output's start) at which the re-timed output passes
        the path times ``path_t`` (local s): the inverse of :meth:`path_time`. Exact at the
        knots for constant speed (they are cell boundaries of the arc-length table); the ease
        is inverted on a grid of 20001 fractions of the output clock."""
        path_t = np.asarray(path_t, dtype=np.float64)
        if self.arc is not None:
            done = np.interp(path_t, self.arc.t, self.arc.s) / self.arc.length
        else:
            done = (path_t - self.start) / self.length
        frac = np.interp(done, ease_profile(_EASE_GRID, self.ease), _EASE_GRID) if self.ease > 0 else done
        return frac * self.span
