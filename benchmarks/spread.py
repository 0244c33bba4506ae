"""How the benchmarks print repeated measurements: ``min / median / max``."""

from __future__ import annotations

import statistics


def spread(values: list[float], fmt: str = ".2f") -> str:
    """``min / median / max`` of ``values`` in format ``fmt`` (one value: itself)."""
    if len(values) == 1:
        return format(values[0], fmt)
    return " / ".join(format(v, fmt) for v in (min(values), statistics.median(values), max(values)))
