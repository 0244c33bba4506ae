"""Run independent work items in worker processes or on a dask cluster, results in input order
(the frames of a tag video, the trajectories of a fleet).

:func:`ordered_map` takes any :class:`concurrent.futures.Executor` (a process pool, a thread
pool, ``distributed.Client.get_executor()``), or, with ``workers`` > 1 and no executor, works
itself beside a pool of ``workers - 1`` processes: the calling process takes a batch whenever
the pool already has enough queued, so work starts at once instead of after the workers'
start-up (about 0.3 s each to start Python and import numpy or OpenCV), which is most of a
short run. ``workers=1`` runs in this process. Items are sent in batches (fewer, larger messages)
with a bounded number in flight, so a long video is never held in memory whole. A rich
progress bar on stderr shows the items done.

:func:`executor_from_spec` turns ``--executor`` values into executors: ``process`` (default:
``None``, the pool :func:`ordered_map` runs beside the caller) or ``dask://HOST:PORT`` (a
running dask.distributed scheduler; dask is an optional extra).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any, TypeVar

from camsmooth.errors import CamsmoothError

__all__ = ["ordered_map", "executor_from_spec", "default_workers"]

T = TypeVar("T")
R = TypeVar("R")


def default_workers() -> int:
    """The CPU cores this process may use."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # pragma: no cover - not Linux
        return max(os.cpu_count() or 1, 1)


def _run_batch(fn: Callable[[Any], Any], batch: list[Any]) -> list[Any]:
    return [fn(x) for x in batch]


def _batches(items: Iterable[T], size: int) -> Iterator[list[T]]:
    batch: list[T] = []
    for x in items:
        batch.append(x)
        if len(batch) >= size:
            yield batch
            batch = []
    if batch:
        yield batch


@contextlib.contextmanager
def executor_from_spec(spec: str | None, workers: int | None = None) -> Iterator[Executor | None]:
    """An executor for ``spec``: ``None``/``'process'`` -> ``None`` (local processes:
    :func:`ordered_map` runs its own pool beside the caller, with ``workers`` in all),
    ``'dask://HOST:PORT'`` -> a dask.distributed client's executor."""
    if spec in (None, "", "process"):
        yield None
        return
    if spec.startswith("dask://"):
        try:
            from distributed import Client
        except ImportError:
            raise CamsmoothError("`executor` dask:// needs dask: pip install 'camsmooth[dask]'"
                                 ) from None
        address = "tcp://" + spec[len("dask://"):]
        try:
            client = Client(address, timeout=10)
        except (OSError, TimeoutError) as exc:
            raise CamsmoothError(f"cannot reach the dask scheduler at {address}: {exc}") from None
        try:
            yield client.get_executor()
        finally:
            client.close()
        return
    raise CamsmoothError(f"unknown executor {spec!r}; use 'process' or 'dask://HOST:PORT'")


def ordered_map(fn: Callable[[T], R], items: Iterable[T], *, executor: Executor | None = None,
                workers: int | None = None, batch_size: int = 4, total: int | None = None,
                progress: bool = True, description: str = "items",
                initializer: Callable[[], None] | None = None) -> Iterator[R]:
    """``fn`` over ``items``, yielding results in the order of ``items``.

    ``fn`` must be picklable (a module-level function or a ``functools.partial`` of one)
    when it runs in other processes. Without ``executor``, ``workers`` (default: all cores)
    processes do the work: this one and ``workers - 1`` started for the call, each running
    ``initializer`` first (for example to keep a library's own threads to one per process).
    """
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                   TimeRemainingColumn(), console=Console(stderr=True), transient=True,
                   disable=not progress)
    with bar, contextlib.ExitStack() as stack:
        task = bar.add_task(description, total=total)
        n = workers or default_workers()
        if executor is None and n <= 1:
            for x in items:
                yield fn(x)
                bar.advance(task)
            return
        caller_works = executor is None
        if caller_works:
            executor = stack.enter_context(ProcessPoolExecutor(
                max_workers=n - 1, mp_context=multiprocessing.get_context("spawn"),
                initializer=initializer))
            queue_depth = 2 * (n - 1)  # batches queued in the pool before the caller helps
        # batches held at once (submitted, or done and waiting for their turn): the caller's
        # own results are small, so it may run well ahead while a cold pool starts
        limit = 16 * n if caller_works else 4 * n
        pending: deque[tuple[Future[list[Any]], bool]] = deque()  # (batch, ran in the pool)
        queued = 0  # pool batches in `pending`
        for batch in _batches(items, max(int(batch_size), 1)):
            if caller_works and queued >= queue_depth:
                here: Future[list[Any]] = Future()
                here.set_result(_run_batch(fn, batch))
                pending.append((here, False))
            else:
                pending.append((executor.submit(_run_batch, fn, batch), True))
                queued += 1
            # hand out what is ready, in order; wait only when too much is held
            while pending and (pending[0][0].done() or len(pending) >= limit):
                head, in_pool = pending.popleft()
                queued -= in_pool
                done = head.result()
                bar.advance(task, len(done))
                yield from done
        while pending:
            done = pending.popleft()[0].result()
            bar.advance(task, len(done))
            yield from done
