"""Many trajectories at once: a fleet of robots, the sequences of a dataset.

Each trajectory is fitted on its own with the same options, so the work spreads over worker
processes (``workers``) or a dask cluster (``executor``) with nothing shared between them;
results come back in input order. Memory is that of the paths returned plus, per worker,
one fit at a time.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable
from concurrent.futures import Executor
from typing import Any

from camsmooth.curves.path import PosePath
from camsmooth.fitting.interpolate import fit
from camsmooth.parallel import ordered_map
from camsmooth.trajectory import Trajectory

__all__ = ["fit_many"]


def fit_many(trajectories: Iterable[Trajectory], *, executor: Executor | None = None, workers: int = 1,
             progress: bool = False, **options: Any) -> list[PosePath]:
    """``[fit(t, **options) for t in trajectories]``, computed in parallel.

    ``executor``: any :class:`concurrent.futures.Executor` (a process pool,
    ``distributed.Client.get_executor()``); without one, ``workers`` processes (this one and
    ``workers - 1`` started for the call; 1: all here). ``options`` are those of
    :func:`camsmooth.fit`. The trajectories are read from the iterable as workers free up,
    so a generator that reads files keeps only the ones in flight in memory.
    """
    fitter = functools.partial(fit, **options)
    total = len(trajectories) if hasattr(trajectories, "__len__") else None
    return list(ordered_map(fitter, trajectories, executor=executor, workers=workers, batch_size=1,
                            total=total, progress=progress, description="fitting",
                            unit="trajectories"))
