"""Summary statistics of an error array, as evo's ``StatisticsType``: rmse, mean, median,
std, min, max (and the count).

Each statistic is in the unit of the errors it summarises; ``std`` is the population standard
deviation (``numpy.std``, as evo).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from camsmooth.errors import CamsmoothError

__all__ = ["Stats", "stats"]


@dataclass(frozen=True)
class Stats:
    """Summary of an error array (in its own unit)."""

    rmse: float
    mean: float
    median: float
    std: float
    min: float
    max: float
    count: int

    def to_dict(self) -> dict[str, float | int]:
        return dict(self.__dict__)


def stats(errors: ArrayLike) -> Stats:
    """RMSE, mean, median, standard deviation, min, max and count of ``errors``."""
    e = np.asarray(errors, float)
    if e.size == 0:
        raise CamsmoothError("no errors to summarise (empty)")
    return Stats(float(np.sqrt(np.mean(e * e))), float(np.mean(e)), float(np.median(e)),
                 float(np.std(e)), float(np.min(e)), float(np.max(e)), int(e.size))
