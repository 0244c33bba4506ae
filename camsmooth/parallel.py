"""Run independent work items in worker processes or on a dask cluster, results in input order
(the frames of a tag video, the trajectories of a fleet).

:func:`ordered_map` takes any :class:`concurrent.futures.Executor` (a process pool, a thread
pool, ``distributed.Client.get_executor()``), or, with ``workers`` > 1 and no executor, works
itself beside a pool of ``workers - 1`` processes: the calling process takes a batch whenever
the pool already has enough queued, so work starts at once instead of after the workers'
start-up (about 0.3 s each to start Python and import numpy or OpenCV), which is most of a
short run. ``workers=1`` runs in this process. Items are sent in batches (fewer, larger messages)
with a bounded number in flight, so a long video is never held in memory whole. The items
done show on stderr (:class:`ProgressReport`).

:class:`ProgressReport` is the one progress display of every long piece of work (tag
detection, fleets of fits, scene observations, tag images, preview renders): a rich bar on a
terminal; elsewhere (a pipe, a CI log, a file) one plain line every few seconds, such as
``observations: 1200/3000 frames (40%), 5 s, about 8 s left``. Work that ends within the
first interval prints nothing. The environment variable ``CAMSMOOTH_PROGRESS_INTERVAL`` sets
the seconds between lines (default 5; 0 prints none).

:func:`executor_from_spec` turns ``--executor`` values into executors: ``process`` (default:
``None``, the pool :func:`ordered_map` runs beside the caller) or ``dask://HOST:PORT`` (a
running dask.distributed scheduler; dask is an optional extra).
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import os
import sys
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any, TypeVar

from camsmooth.errors import CamsmoothError

__all__ = ["ordered_map", "executor_from_spec", "default_workers", "ProgressReport", "StepClock",
           "progress_interval"]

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
        from camsmooth.lazy import optional_import

        Client = optional_import("distributed", "`executor` dask://").Client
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
                progress: bool = True, description: str = "items", unit: str = "items",
                initializer: Callable[[], None] | None = None) -> Iterator[R]:
    """``fn`` over ``items``, yielding results in the order of ``items``.

    ``fn`` must be picklable (a module-level function or a ``functools.partial`` of one)
    when it runs in other processes. Without ``executor``, ``workers`` (default: all cores)
    processes do the work: this one and ``workers - 1`` started for the call, each running
    ``initializer`` first (for example to keep a library's own threads to one per process).
    ``progress``: show the ``total`` items done as ``description`` (counted in ``unit``) on
    stderr, see :class:`ProgressReport`.
    """
    bar = ProgressReport(description, total, unit=unit, enabled=progress)
    with bar, contextlib.ExitStack() as stack:
        n = workers or default_workers()
        if executor is None and n <= 1:
            for x in items:
                yield fn(x)
                bar.advance()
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
                bar.advance(len(done))
                yield from done
        while pending:
            done = pending.popleft()[0].result()
            bar.advance(len(done))
            yield from done


PROGRESS_INTERVAL_ENV = "CAMSMOOTH_PROGRESS_INTERVAL"
DEFAULT_PROGRESS_INTERVAL_S = 5.0
BAR_DELAY_S = 1.0  # a terminal's bar appears only for work that lasts longer than this


def progress_interval() -> float | None:
    """Seconds between progress lines where stderr is no terminal: the environment variable
    ``CAMSMOOTH_PROGRESS_INTERVAL`` (a number > 0), or 5; ``0`` turns the lines off (``None``).
    A value that is not a number is ignored."""
    text = os.environ.get(PROGRESS_INTERVAL_ENV, "").strip()
    try:
        value = float(text) if text else DEFAULT_PROGRESS_INTERVAL_S
    except ValueError:
        return DEFAULT_PROGRESS_INTERVAL_S
    if not math.isfinite(value) or value < 0:
        return DEFAULT_PROGRESS_INTERVAL_S
    return value if value > 0 else None


def _seconds(s: float) -> str:
    """A duration for people: ``0.4 s``, ``42 s``, ``3 min 5 s``, ``2 h 10 min``."""
    if s < 9.95:
        return f"{max(s, 0.0):.1f} s"
    s = int(round(s))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60} s"
    return f"{s // 3600} h {s % 3600 // 60} min"


class ProgressReport:
    """Progress of ``total`` pieces of work (``unit``: ``frames``, ``images``), on ``stream``
    (default ``sys.stderr``), used as ``with ProgressReport("rendering", n, unit="frames") as
    p: ... p.advance()``.

    On a terminal (or in Jupyter): a transient rich bar, shown once the work has lasted
    :data:`BAR_DELAY_S` seconds. Elsewhere: one line every ``interval`` seconds (default
    :func:`progress_interval`), ``description: done/total unit (percent), elapsed, about
    remaining left``, and a last line when the work ends if any line was printed, so work
    shorter than one interval prints nothing. Lines are written only from :meth:`advance`
    (no thread): a single piece that takes longer than the interval delays the next line.
    ``enabled=False`` shows nothing.
    """

    def __init__(self, description: str, total: int | None = None, *, unit: str = "items",
                 enabled: bool = True, interval: float | None = None, stream: Any = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.description = description
        self.total = total
        self.unit = unit
        self.enabled = enabled
        self.done = 0
        self._interval = interval
        self._stream = stream
        self._clock = clock
        self._bar: Any = None
        self._task: Any = None
        self._bar_started = False
        self._lines = 0
        self._start = 0.0
        self._next = math.inf

    def __enter__(self) -> ProgressReport:
        self.done = 0
        self._lines = 0
        self._start = self._clock()
        if not self.enabled:
            return self
        stream = self._stream if self._stream is not None else sys.stderr
        self._stream = stream
        if _is_terminal(stream):
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

            self._bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                 TimeRemainingColumn(), console=Console(file=stream), transient=True)
            self._task = self._bar.add_task(self.description, total=self.total)
        else:
            every = progress_interval() if self._interval is None else self._interval
            self._interval = every
            self._next = self._start + every if every else math.inf
        return self

    def advance(self, n: int = 1) -> None:
        """``n`` more pieces done."""
        self.done += n
        if not self.enabled:
            return
        now = self._clock()
        if self._bar is not None:
            self._bar.advance(self._task, n)
            if not self._bar_started and now - self._start >= BAR_DELAY_S:
                self._bar.start()
                self._bar_started = True
        elif now >= self._next:
            self._write(now)
            self._next = now + (self._interval or math.inf)

    def line(self, now: float | None = None) -> str:
        """The progress as one line of text."""
        elapsed = (self._clock() if now is None else now) - self._start
        if self.total:
            text = (f"{self.description}: {self.done}/{self.total} {self.unit} "
                    f"({100 * self.done // self.total}%), {_seconds(elapsed)}")
            if 0 < self.done < self.total:
                text += f", about {_seconds(elapsed * (self.total - self.done) / self.done)} left"
            return text
        return f"{self.description}: {self.done} {self.unit}, {_seconds(elapsed)}"

    def _write(self, now: float) -> None:
        try:
            print(self.line(now), file=self._stream, flush=True)
        except (OSError, ValueError):  # a closed pipe or file: progress is not worth failing for
            self.enabled = False
            return
        self._lines += 1

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            if self._bar_started:
                self._bar.stop()
            self._bar = None
        elif self.enabled and self._lines and exc[0] is None:
            self._write(self._clock())


def _is_terminal(stream: Any) -> bool:
    """Whether a live bar can be drawn on ``stream``: a terminal, or a Jupyter notebook."""
    try:
        if stream.isatty():
            return True
    except (AttributeError, ValueError):
        return False
    if "ipykernel" not in sys.modules:
        return False
    from rich.console import Console

    return Console(file=stream).is_jupyter


class StepClock:
    """The seconds each step of a long job took, said as each step ends.

    ``clock.step("fit")`` when the fit is done records the time since the previous step (or
    since the clock was made) and says it as ``"  fit            0.4 s"``; :attr:`timings`
    maps each step to its seconds (rounded to milliseconds); :meth:`finish` adds ``total``.
    """

    def __init__(self, say: Callable[[str], None] = print) -> None:
        self._say = say
        self._start = self._last = time.perf_counter()
        self.timings: dict[str, float] = {}

    def step(self, name: str) -> None:
        now = time.perf_counter()
        self.timings[name] = round(now - self._last, 3)
        self._last = now
        self._say(f"  {name:<12} {self.timings[name]:6.1f} s")

    def finish(self) -> dict[str, float]:
        """The timings, with the whole job's seconds as ``total``."""
        self.timings["total"] = round(time.perf_counter() - self._start, 3)
        return self.timings
