"""Many trajectories at once: a fleet of robots, the sequences of a dataset.

Each trajectory is fitted on its own with the same options, so the work spreads over worker
processes (``workers``) or a dask cluster (``executor``) with nothing shared between them;
results come back in input order. Memory is that of the paths returned plus, per worker,
one fit at a time.

A warning raised while fitting one trajectory (a worker's stderr is not the caller's) is
caught where it happens, carried back with the result, and raised again in the caller with
the trajectory's name in front: its source file, or its place in the input.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Iterable
from concurrent.futures import Executor
from dataclasses import dataclass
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
    so a generator that reads files keeps only the ones in flight in memory. Each warning of
    a fit is raised here, in input order, as ``"NAME: message"`` where NAME is the
    trajectory's ``metadata["source"]`` or ``trajectory K`` (K counted from 0).

    Parameters
    ----------
    trajectories : iterable of Trajectory
        The inputs, each fitted on its own; a generator is read lazily.
    executor : concurrent.futures.Executor, optional
        Where the fits run; ``None``: ``workers`` processes.
    workers : int, default 1
        Processes when no ``executor`` is given (1: every fit in this process).
    progress : bool, default False
        Show a progress bar (on stderr).
    **options
        The options of :func:`camsmooth.fit` (``keys``, ``end``, ``smooth``, ...), the same
        for every trajectory.

    Returns
    -------
    list of PosePath
        One path per input, in input order.

    Raises
    ------
    CamsmoothError
        The first input that :func:`camsmooth.fit` refuses, with fit's message.

    Examples
    --------
    Three synthetic scenes, keys on every fifth frame; each path passes through its keys:

    >>> import numpy as np
    >>> import camsmooth
    >>> from camsmooth.synth import make_scene
    >>> scenes = [make_scene(name, duration=1.0, n_points=10).trajectory
    ...           for name in ("orbit", "handheld", "turntable")]
    >>> paths = camsmooth.fit_many(scenes, keys="every:5")
    >>> [len(path.keys) for path in paths]
    [7, 7, 7]
    >>> [bool(np.allclose(path.position(s.times[::5]), s.positions[::5]))
    ...  for path, s in zip(paths, scenes)]
    [True, True, True]

    With ``workers=4`` (or a process pool as ``executor``) the same fits run in four
    processes; the answer is the same list.

    >>> camsmooth.fit_many(scenes, end="loop")
    Traceback (most recent call last):
    ...
    camsmooth.errors.CamsmoothError: unknown end condition 'loop'; choose one of natural, clamped, closed
    """
    fitter = functools.partial(_fit_noting_warnings, options=options)
    total = len(trajectories) if hasattr(trajectories, "__len__") else None
    paths = []
    for fitted in ordered_map(fitter, enumerate(trajectories), executor=executor, workers=workers,
                              batch_size=1, total=total, progress=progress, description="fitting",
                              unit="trajectories"):
        for note in fitted.warnings:
            message = note.message if note.message.startswith(f"{fitted.name}:") else \
                f"{fitted.name}: {note.message}"
            warnings.warn(message, note.category, stacklevel=2)
        paths.append(fitted.path)
    return paths


@dataclass(frozen=True)
class _Warning:
    """A warning caught in a worker: its class and its text (both pickle)."""

    category: type[Warning]
    message: str


@dataclass(frozen=True)
class _Fitted:
    """One fit's path, the name its warnings go under, and the warnings it raised."""

    path: PosePath
    name: str
    warnings: tuple[_Warning, ...]


def _fit_noting_warnings(numbered: tuple[int, Trajectory], options: dict[str, Any]) -> _Fitted:
    """``fit`` one trajectory, keeping its warnings (each once) instead of printing them."""
    index, trajectory = numbered
    source = trajectory.metadata.get("source")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        path = fit(trajectory, **options)
    seen = dict.fromkeys(_Warning(w.category, str(w.message)) for w in caught)
    return _Fitted(path, str(source) if source else f"trajectory {index}", tuple(seen))
