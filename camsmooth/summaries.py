"""How a report shows itself: its summary, never its arrays.

Every report type (a fit's, an import's, an evaluation's, a detection's, ...) has
``summary()``, the lines a terminal shows. Its ``repr`` is that summary on one line,
``<FitReport: lift: 89 quaternion signs corrected; smoothing (cross-validation): ...>``, and
``str`` the summary as lines, so a report printed or echoed in a REPL is read, not a screen of
numbers. A plain-Python layer-0 helper: reports of every layer take it.
"""

from __future__ import annotations

from typing import Protocol

__all__ = ["Summarised", "summary_repr", "summary_str"]

MAX_REPR = 300  # characters of a repr's summary before "..."


class Summarised(Protocol):
    def summary(self) -> str: ...


def summary_str(report: Summarised) -> str:
    """``str(report)``: its summary, as lines."""
    return report.summary()


def summary_repr(report: Summarised) -> str:
    """``repr(report)``: ``<ClassName: summary lines joined by '; '>``, at most
    :data:`MAX_REPR` characters of summary."""
    text = "; ".join(line.strip() for line in report.summary().splitlines() if line.strip())
    if len(text) > MAX_REPR:
        text = text[: MAX_REPR - 3].rstrip() + "..."
    return f"<{type(report).__name__}: {text}>"
