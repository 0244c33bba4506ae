"""Time origins: the absolute clock that a trajectory's small times count from.

Real files carry absolute stamps: Unix seconds (TUM ground truth, evo, ROS-derived text, about
1.3e9 to 1.8e9 s, where float64 resolves only 0.24 us) or integer nanoseconds (EuRoC, ROS 2,
about 1.4e18, beyond float64's exact integers). Curves, fits and samplers need times that
start near zero: a spline in ``t = 1.3e9`` s quantises every node to 0.24 us and loses the
1e-10 rad its tables promise.

So every stage computes on **small times** (seconds, float64, starting near zero) and a
trajectory keeps its :class:`TimeOrigin` beside them: the exact absolute time of ``t = 0``,
held as the source had it (integer nanoseconds, or float64 seconds). Writers add it back:
integer nanoseconds round-trip exactly, and float seconds print as the shortest decimal
that reads back to the same float64, which is the input's own stamp.

Rebasing float stamps on their first value is exact: for positive stamps ``s`` and origin
``s0`` with ``s0 <= s <= 2 s0`` the difference ``s - s0`` is a float64 (Sterbenz's lemma),
so ``s0 + (s - s0)`` gives back ``s`` bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from camsmooth.errors import CamsmoothError, shown

__all__ = ["TimeOrigin", "rebase_seconds", "rebase_nanoseconds", "describe_span", "format_seconds",
           "check_fittable"]

NS_PER_S = 1_000_000_000
INT64_MIN, INT64_MAX = -(1 << 63), (1 << 63) - 1  # the range of integer nanosecond stamps


@dataclass(frozen=True)
class TimeOrigin:
    """The absolute time of ``t = 0``: integer ``nanoseconds`` when the source had them,
    else ``seconds`` (float64). The zero origin (the default) means times are absolute.
    """

    seconds: float = 0.0
    nanoseconds: int | None = None

    def __post_init__(self) -> None:
        if self.nanoseconds is not None:
            ns = int(self.nanoseconds)
            if not INT64_MIN <= ns <= INT64_MAX:  # the writers' int64 nanoseconds (292 years from 1970)
                raise CamsmoothError(f"time origin: {shown(ns)} ns does not fit in 64 bits (292 years "
                                     "either side of 1970)")
            object.__setattr__(self, "nanoseconds", ns)
            object.__setattr__(self, "seconds", float(self.nanoseconds) / NS_PER_S)
        else:
            s = float(self.seconds)
            if not np.isfinite(s):
                raise CamsmoothError(f"time origin must be finite, got {s}")
            object.__setattr__(self, "seconds", s)

    # -- facts ---------------------------------------------------------------------------

    @property
    def is_zero(self) -> bool:
        return self.nanoseconds in (None, 0) and self.seconds == 0.0

    @property
    def exact(self) -> Fraction:
        """The origin in seconds, as an exact rational: the nanoseconds, or the decimal the
        float64 was read from (its shortest round-trip text: ``1305031102.1753`` is taken as
        written, not as the binary float 1305031102.17529988...)."""
        if self.nanoseconds is not None:
            return Fraction(self.nanoseconds, NS_PER_S)
        return Fraction(repr(self.seconds))

    def minus(self, other: TimeOrigin) -> float:
        """``self - other`` in seconds, computed exactly and rounded once."""
        return float(self.exact - other.exact)

    def shifted(self, dt: float) -> TimeOrigin:
        """The origin ``dt`` seconds later (exact for whole nanoseconds on a nanosecond
        origin, and for a zero float origin)."""
        if dt == 0:
            return self
        if self.nanoseconds is not None:
            return TimeOrigin(nanoseconds=self.nanoseconds + round(dt * NS_PER_S))
        return TimeOrigin(seconds=self.seconds + float(dt))

    # -- back to absolute stamps ---------------------------------------------------------

    def absolute_seconds(self, times: ArrayLike) -> NDArray[np.float64]:
        """Absolute float64 seconds (resolution 0.24 us at Unix times)."""
        return self.seconds + np.asarray(times, dtype=np.float64)

    def absolute_nanoseconds(self, times: ArrayLike) -> NDArray[np.int64]:
        """Absolute integer nanoseconds: exact for times read from nanoseconds."""
        ns = self._nanoseconds(times)
        if ns and not INT64_MIN <= min(ns) <= max(ns) <= INT64_MAX:
            # int64 arithmetic would wrap past 2^63 - 1 (year 2262) to negative stamps, silently
            bad = max(ns) if max(ns) > INT64_MAX else min(ns)
            raise CamsmoothError(f"stamp {bad} ns (origin {self}) is outside the int64 range of "
                                 "nanoseconds: not written as nanoseconds")
        return np.array(ns, dtype=np.int64)

    def _nanoseconds(self, times: ArrayLike) -> list[int]:
        """Absolute stamps as exact Python integers of nanoseconds (no int64 range)."""
        t = np.asarray(times, dtype=np.float64)
        origin_ns = self.nanoseconds if self.nanoseconds is not None else round(self.exact * NS_PER_S)
        with np.errstate(over="ignore"):
            offsets = np.rint(t * NS_PER_S).ravel()
        if not np.isfinite(offsets).all():
            raise CamsmoothError(f"a time of {float(np.max(np.abs(t))):g} s has no nanosecond stamp")
        return [origin_ns + int(v) for v in offsets.tolist()]

    def format_seconds(self, times: ArrayLike) -> list[str]:
        """Absolute stamps as decimal text: exact nanoseconds for a nanosecond origin (as
        integers of any size: text has no int64 range), else the shortest text that reads
        back to the same float64 (the input's stamp)."""
        if self.nanoseconds is not None:
            return [_ns_text(v) for v in self._nanoseconds(times)]
        return [repr(float(v)) for v in self.absolute_seconds(times)]

    # -- text and JSON -------------------------------------------------------------------

    def __str__(self) -> str:
        if self.nanoseconds is not None:
            return f"{self.nanoseconds} ns"
        return f"{self.seconds!r} s"

    def to_dict(self) -> dict[str, Any]:
        if self.nanoseconds is not None:
            return {"nanoseconds": self.nanoseconds}
        return {"seconds": self.seconds}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TimeOrigin:
        if not isinstance(d, dict) or not set(d) <= {"seconds", "nanoseconds"}:
            raise CamsmoothError(f"time origin: expected {{'seconds': s}} or {{'nanoseconds': n}}, got {d!r}")
        ns = d.get("nanoseconds")
        if ns is not None:
            if isinstance(ns, bool) or not isinstance(ns, int):
                raise CamsmoothError(f"time origin: nanoseconds must be an integer, got {ns!r}")
            return cls(nanoseconds=ns)
        s = d.get("seconds", 0.0)
        if isinstance(s, bool) or not isinstance(s, (int, float)):
            raise CamsmoothError(f"time origin: seconds must be a number, got {s!r}")
        return cls(seconds=float(s))


def _ns_text(ns: int) -> str:
    sign = "-" if ns < 0 else ""
    whole, frac = divmod(abs(ns), NS_PER_S)
    text = f"{sign}{whole}.{frac:09d}".rstrip("0")
    return text + "0" if text.endswith(".") else text


def rebase_seconds(stamps: ArrayLike) -> tuple[NDArray[np.float64], TimeOrigin]:
    """Float64 second stamps -> ``(times from the first stamp, origin)``; exact (Sterbenz)
    for positive stamps within a factor of two of the first."""
    s = np.asarray(stamps, dtype=np.float64)
    if len(s) == 0 or s[0] == 0.0:
        return s, TimeOrigin()
    s0 = float(s[0])
    return s - s0, TimeOrigin(seconds=s0)


def rebase_nanoseconds(stamps: ArrayLike) -> tuple[NDArray[np.float64], TimeOrigin]:
    """Integer nanosecond stamps (int64) -> ``(seconds from the first stamp, origin)``;
    the difference is taken in integers, so ``absolute_nanoseconds`` gives the stamps back
    exactly for spans up to 26 days (and to the nanosecond's rounding beyond)."""
    ns = np.asarray(stamps, dtype=np.int64)
    if len(ns) == 0:
        return np.zeros(0), TimeOrigin(nanoseconds=0)
    n0 = int(ns[0])
    return (ns - np.int64(n0)).astype(np.float64) / NS_PER_S, TimeOrigin(nanoseconds=n0)


def format_seconds(t: float) -> str:
    """A time for a message: nine significant digits, but never an exponent that hides the
    fraction of a Unix time (``1311868229.576``, not ``1.31187e+09``)."""
    t = float(t)
    if 1e5 <= abs(t) < 1e12:  # beyond, microseconds are past float64's digits: no 300-digit text
        return f"{t:.6f}".rstrip("0").rstrip(".")
    return f"{t:.9g}"


# What a fit can resolve (seconds). Stamps are at best nanoseconds, and a curve's tables,
# penalties and knot grids square and cube its steps and span: steps of 1e-300 s underflow to
# zero, a span of 1e300 s overflows (and a grid over it is never allocated).
MIN_STEP_S = 1e-9
MAX_SPAN_S = 1e10  # about 317 years


def check_fittable(times: ArrayLike) -> None:
    """Raise :class:`CamsmoothError` unless increasing ``times`` (seconds) span at most
    :data:`MAX_SPAN_S` in steps of at least :data:`MIN_STEP_S`; the message names the frames."""
    t = np.asarray(times, dtype=np.float64)
    if len(t) < 2:
        return
    span = float(t[-1] - t[0])
    steps = np.diff(t)
    if not span <= MAX_SPAN_S:
        j = int(np.argmax(steps))
        raise CamsmoothError(
            f"the times span {format_seconds(span)} s, more than {MAX_SPAN_S:g} s (317 years): a stamp in "
            f"another unit or a corrupt one (frame {j + 1} comes {format_seconds(steps[j])} s after "
            f"frame {j})")
    i = int(np.argmin(steps))
    if not steps[i] >= MIN_STEP_S:
        raise CamsmoothError(
            f"frames {i} and {i + 1} are {float(steps[i]):.3g} s apart, less than a nanosecond: "
            "stamps in another unit, or one pose given twice")


def describe_span(t_start: float, t_end: float, origin: TimeOrigin) -> str:
    """``t = 0 .. 93.4 s`` (and ``, from 1305031102.175304 s`` for a non-zero origin)."""
    text = f"t = {format_seconds(t_start)} .. {format_seconds(t_end)} s"
    return text if origin.is_zero else f"{text} from {origin}"
