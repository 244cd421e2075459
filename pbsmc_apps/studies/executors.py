"""Where the studies' runs execute: a local process pool or a Dask cluster, and no run lost.

:func:`open_executor` opens a :class:`concurrent.futures.Executor`: a local
:class:`~concurrent.futures.ProcessPoolExecutor`, a ``distributed.LocalCluster`` on this
machine, or a running ``dask scheduler`` somewhere else (``pip install ".[dask]"``).
:func:`run_tasks` runs one function over a list of tasks through any of them and returns
one :class:`TaskOutcome` per task, in task order: its value, or why there is none (the
exception it raised, or the worker process that died under it). The studies build on the
two (``pbsmc compare``, the campaign's :func:`~pbsmc_apps.studies.campaign.run_campaign`).

**A worker that dies** (a segfault, ``os._exit``, the out-of-memory killer):

* on a local process pool, every unfinished task of the pool fails with
  :class:`~concurrent.futures.process.BrokenProcessPool` and the pool is unusable.
  :func:`run_tasks` reruns each of those tasks once, alone in a fresh one-process pool
  (as many at a time as the pool had workers): the innocent ones get their values, the
  one that kills its process again is reported as ``"worker died: ..."``. A pool broken
  before the call (its ``submit`` raises) sends every task that way.
* on Dask, the scheduler reschedules the tasks of the dead worker on other workers (a
  ``LocalCluster``'s nanny restarts the worker). A task that was on ``allowed-failures + 1``
  workers that died under it (the scheduler's ``distributed.scheduler.allowed-failures``,
  default 3: four deaths) fails with ``distributed.KilledWorker`` and is reported as
  ``"worker died: KilledWorker: ..."``. Dask counts a death against every task the worker
  held, queued ones too: on the ``LocalCluster`` of ``dask="local"`` a worker holds only
  the task it runs (:data:`LOCAL_CLUSTER_CONFIG`), so only the killer is given up; a
  running scheduler should set ``worker-saturation: 1.0`` for the same. Set
  ``DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=0`` (for ``dask="local"``, in this
  process's environment; for a running scheduler, in the scheduler's) to give up at the
  first death. Tasks that *raise* are not retried: ``Client.get_executor`` is used with
  its default ``retries=0``, since a run is deterministic (its seed travels in its task)
  and would raise again.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from pbsmc_robot.exceptions import ParameterError

LOCAL = "local"
"""``open_executor(dask=LOCAL)``: a ``distributed.LocalCluster`` on this machine."""

DASK_INSTALL_HINT = 'pip install ".[dask]"'
"""How to get ``distributed`` (the ``dask`` extra of the package)."""

LOCAL_CLUSTER_CONFIG: dict[str, Any] = {
    "distributed.scheduler.worker-saturation": 1.0,
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}
"""Dask settings of the ``LocalCluster`` that ``open_executor(dask="local")`` starts.

* ``worker-saturation`` 1.0: one task per worker thread at a time (Dask's default, 1.1,
  sends a one-thread worker a second task to queue). A worker that dies then takes only its
  own task with it, and no innocent queued task is counted against ``allowed-failures``. The
  cost is one scheduler round trip (about a millisecond) between runs of seconds.
* the worker's statistical profiler off (it samples the running task every 10 ms, for the
  dashboard), its event-loop tick every 1 s instead of 20 ms (it only detects a blocked event
  loop), its system monitor every 5 s and its memory monitor every 1 s (instead of 0.5 s and
  0.1 s). A closed-loop run executes in a worker thread while the event loop keeps waking
  for these, and each wake takes the GIL from the run: with Dask's defaults a campaign run
  took 1.4x as long as in the worker's own main thread, with these 1.05x
  (docs/performance.md, "Closed-loop runs per second").

Workers of a running ``dask scheduler`` read their own configuration: start them with the
same settings (``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False`` and so on) to get the same.
"""


LOCAL_HOST = "127.0.0.1"
"""The interface the ``LocalCluster`` of ``open_executor(dask="local")`` listens on: this machine only."""


def local_cluster_options(workers: int | None) -> dict[str, Any]:
    """The keywords of the ``distributed.LocalCluster`` that ``open_executor(dask="local")`` starts.

    ``workers`` one-thread worker processes; the scheduler and its HTTP server (the dashboard
    where bokeh is installed, Dask's health and metrics routes otherwise) on :data:`LOCAL_HOST`,
    the HTTP server on a free port: nothing is reachable from another machine (docs/tuning.md,
    "Running on a cluster", for reaching a remote dashboard).
    """
    return {
        "n_workers": _worker_count(workers),
        "threads_per_worker": 1,
        "processes": True,
        "host": LOCAL_HOST,
        "dashboard_address": f"{LOCAL_HOST}:0",
    }


def _distributed() -> Any:
    """The ``distributed`` module, or a :class:`ParameterError` naming the install command."""
    try:
        import distributed
    except ImportError as exc:
        raise ParameterError(
            f"the Dask executor needs the 'distributed' package ({exc}); install it with {DASK_INSTALL_HINT}"
        ) from exc
    return distributed


def _worker_count(workers: int | None) -> int:
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError(f"workers must be a positive integer, got {workers!r}")
    return workers


@contextmanager
def open_executor(dask: str | None = None, workers: int | None = None) -> Iterator[Executor]:
    """Open an executor for the studies' runs; close what was opened on leaving the block.

    Args:
        dask: ``None``: a local :class:`~concurrent.futures.ProcessPoolExecutor`.
            ``"local"``: a ``distributed.LocalCluster`` of ``workers`` worker processes of one
            thread each (:data:`LOCAL_CLUSTER_CONFIG`) and its client's executor. Its scheduler
            and its HTTP server (the dashboard, if bokeh is installed; ``client.dashboard_link``)
            listen on :data:`LOCAL_HOST` only, the dashboard on a free port. Any other string: the
            address of a running ``dask scheduler`` (``"tcp://127.0.0.1:8786"``), whose
            workers must be able to import ``pbsmc_robot`` (the same version).
        workers: Worker processes of the local pool or of the ``LocalCluster`` (default
            :func:`os.cpu_count`); ignored with a scheduler address (its workers are its own).

    Yields:
        The executor. Its futures are :class:`concurrent.futures.Future`; on Dask, tasks
        are submitted with ``pure=False`` (equal tasks still run once each).

    Raises:
        ParameterError: ``workers`` is not a positive integer; ``distributed`` is not
            installed (the message names ``pip install ".[dask]"``); no scheduler answers
            at the address (within ``distributed.comm.timeouts.connect``, default 30 s).
    """
    if dask is None:
        with _local_pool(_worker_count(workers)) as pool:
            yield pool
        return
    if not isinstance(dask, str) or not dask.strip():
        raise ParameterError(f"dask must be None, {LOCAL!r} or a scheduler address, got {dask!r}")
    distributed = _distributed()
    cluster = None
    if dask == LOCAL:
        import dask as dask_config

        with dask_config.config.set(LOCAL_CLUSTER_CONFIG):  # read by the scheduler when it starts
            cluster = distributed.LocalCluster(**local_cluster_options(workers))
        try:
            client = distributed.Client(cluster)
        except BaseException:
            cluster.close()
            raise
    else:
        try:
            client = distributed.Client(dask)
        except (OSError, TimeoutError) as exc:
            raise ParameterError(f"no dask scheduler answers at {dask!r}: {exc}") from exc
    executor = client.get_executor(pure=False)
    failed = True
    try:
        yield executor
        failed = False
    finally:
        executor.shutdown(wait=not failed)  # on an error, cancel what is still queued
        client.close()
        if cluster is not None:
            cluster.close()


@contextmanager
def _local_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    pool = ProcessPoolExecutor(max_workers=workers)
    failed = True
    try:
        yield pool
        failed = False
    finally:
        pool.shutdown(wait=True, cancel_futures=failed)


@dataclass(frozen=True)
class TaskOutcome:
    """What became of one task of :func:`run_tasks`.

    Attributes:
        index: Position of the task in the task list.
        value: ``fn(task)`` when it ran (``None`` otherwise).
        error: ``None`` when it ran; otherwise why not: ``"<Exception>: <message>"`` for a
            task that raised, ``"worker died: ..."`` when the process running it died
            (``BrokenProcessPool``, Dask's ``KilledWorker``), ``"cancelled: ..."`` when the
            executor dropped it (a Dask client that lost its scheduler).
    """

    index: int
    value: Any | None
    error: str | None

    @property
    def ok(self) -> bool:
        """The task ran and returned its value."""
        return self.error is None


def failures(outcomes: Iterable[TaskOutcome]) -> list[TaskOutcome]:
    """The outcomes of the tasks that did not run (in task order when ``outcomes`` is)."""
    return [o for o in outcomes if not o.ok]


def failure_summary(outcomes: Sequence[TaskOutcome], label: str = "runs") -> str:
    """One line on the failures: ``"2 of 40 runs failed: #3 worker died: ...; #7 ValueError: ..."``.

    Returns:
        ``"all 40 runs ran"`` when none failed.
    """
    bad = failures(outcomes)
    if not bad:
        return f"all {len(outcomes)} {label} ran"
    return f"{len(bad)} of {len(outcomes)} {label} failed: " + "; ".join(f"#{o.index} {o.error}" for o in bad)


def _describe(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def _worker_died(exc: BaseException) -> bool:
    """A Dask task given up after its workers died (``distributed.KilledWorker``)."""
    return type(exc).__name__ == "KilledWorker" and type(exc).__module__.startswith("distributed")


def _outcome(index: int, future: Future) -> TaskOutcome:
    """The outcome of a finished future; a :class:`BrokenProcessPool` propagates (the caller reruns)."""
    try:
        return TaskOutcome(index, future.result(), None)
    except BrokenProcessPool:
        raise
    except cf.CancelledError as exc:
        return TaskOutcome(index, None, f"cancelled: {_describe(exc)}")
    except (KeyboardInterrupt, GeneratorExit):
        raise
    except BaseException as exc:  # a task's SystemExit or asyncio.CancelledError comes back too
        if _worker_died(exc):
            return TaskOutcome(index, None, f"worker died: {_describe(exc)}")
        return TaskOutcome(index, None, _describe(exc))


def _alone(index: int, fn: Callable[[Any], Any], task: Any) -> TaskOutcome:
    """``fn(task)`` in a fresh one-process pool: if that process dies, this task killed it."""
    with ProcessPoolExecutor(max_workers=1) as pool:
        future = pool.submit(fn, task)
        cf.wait([future])
        try:
            return _outcome(index, future)
        except BrokenProcessPool as exc:
            return TaskOutcome(index, None, f"worker died: {_describe(exc)} (again, alone in a fresh process)")


COMPILE_NOTICE = "compiling the law's kernels (first run only; numba caches them on disk) ..."
"""The line the studies print before their runs when :func:`kernels_cached` is false."""


def kernels_cached() -> bool:
    """Whether numba's disk cache holds fresh compiled code of the control laws' main kernels.

    False when a kernel has no cache index, an index for another version of its source, or when
    numba's cache cannot be inspected: the first run of a fresh install compiles them (minutes
    on a loaded 2-core machine), every later one loads them.
    """
    try:
        from pbsmc_robot import implicit
        from pbsmc_robot.kernels import entries

        kernels = (entries.linear_step, implicit.proximal_step)
        return all(bool(kernel._cache._cache_file._load_index()) for kernel in kernels)
    except Exception:  # numba's cache internals moved: say nothing is known to be cached
        return False


def announce_compile(stream: Any = None) -> bool:
    """Print :data:`COMPILE_NOTICE` (flushed, to stderr by default) unless the kernels are cached; True if printed."""
    if kernels_cached():
        return False
    print(COMPILE_NOTICE, file=sys.stderr if stream is None else stream, flush=True)
    return True


PROGRESS_LINES = 10
"""Lines :func:`run_tasks` writes at most for its tasks when stderr is not a terminal (one per tenth)."""


class _Progress:
    """Progress of :func:`run_tasks` on stderr, flushed at once.

    On a terminal a bar rewritten in place, ``[#####.....] 12/40 runs, 1 failed``; otherwise
    (a log file, a pipe, CI) whole lines, at most :data:`PROGRESS_LINES` of them:
    ``  12/40 runs done, 1 failed (35 s)``.
    """

    def __init__(self, total: int, label: str, enabled: bool, width: int = 30, stream: Any = None) -> None:
        self.total, self.label, self.enabled, self.width = total, label, enabled, width
        self.stream = sys.stderr if stream is None else stream
        self.done = self.failed = self.shown = 0
        self.in_place = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.perf_counter()

    def step(self, outcome: TaskOutcome) -> None:
        self.done += 1
        self.failed += not outcome.ok
        if not self.enabled or self.total == 0:
            return
        failed = f", {self.failed} failed" if self.failed else ""
        if self.in_place:
            filled = int(self.width * self.done / self.total)
            self.stream.write(
                f"\r[{'#' * filled}{'.' * (self.width - filled)}] {self.done}/{self.total} {self.label}{failed}"
            )
            if self.done == self.total:
                self.stream.write("\n")
        else:
            tenth = self.done * PROGRESS_LINES // self.total  # a line each time it crosses a tenth
            if tenth == self.shown:
                return
            self.shown = tenth
            elapsed = time.perf_counter() - self.start
            self.stream.write(f"  {self.done}/{self.total} {self.label} done{failed} ({elapsed:.0f} s)\n")
        self.stream.flush()


def run_tasks(
    executor: Executor,
    fn: Callable[[Any], Any],
    tasks: Iterable[Any],
    *,
    label: str = "runs",
    progress: bool = True,
) -> list[TaskOutcome]:
    """``fn(task)`` for every task through ``executor``; one outcome per task, in task order.

    Args:
        executor: Any :class:`concurrent.futures.Executor` (:func:`open_executor`, a thread
            pool, a Dask ``Client.get_executor()``).
        fn: A picklable module-level function of one argument.
        tasks: Picklable arguments of ``fn``, one per run; whatever a run draws at random
            must be seeded from its task (the workers share no random state).
        label: What a task is, for the progress bar (``"runs"``).
        progress: Draw a progress bar on stderr (done, total and failures so far).

    Returns:
        ``outcomes[i]`` is task ``i``'s, whatever order they finished in: its value, or
        its error (the exception it raised, or ``"worker died: ..."``; module docstring).
        No task is missing; :func:`failures` and :func:`failure_summary` count the others.

    Raises:
        Exception: What ``executor.submit`` raises, but for a broken process pool (its
            tasks are run as above): a shut-down executor (``RuntimeError``), a task Dask
            cannot serialize. Submitted tasks left running are cancelled.
    """
    tasks = list(tasks)
    bar = _Progress(len(tasks), label, progress)
    outcomes: list[TaskOutcome | None] = [None] * len(tasks)
    futures: dict[Future, int] = {}
    lost: list[int] = []  # the tasks of a process pool that a dying worker broke
    try:
        for i, task in enumerate(tasks):
            if lost:  # the pool is broken: the rest go with them
                lost.append(i)
                continue
            try:
                futures[executor.submit(fn, task)] = i
            except BrokenProcessPool:
                lost.append(i)
        for future in cf.as_completed(list(futures)):
            # Drop the future once read: on Dask, a result still referenced stays on its worker
            # and is computed again if that worker dies.
            i = futures.pop(future)
            try:
                outcome = _outcome(i, future)
            except BrokenProcessPool:
                lost.append(i)
                continue
            outcomes[i] = outcome
            bar.step(outcome)
    except BaseException:
        for future in futures:
            future.cancel()
        raise
    if lost:
        width = min(len(lost), _pool_width(executor))
        with ThreadPoolExecutor(max_workers=width) as threads:
            reruns = [threads.submit(_alone, i, fn, tasks[i]) for i in sorted(lost)]
            for rerun in cf.as_completed(reruns):
                outcome = rerun.result()
                outcomes[outcome.index] = outcome
                bar.step(outcome)
    return [o if o is not None else TaskOutcome(i, None, "lost: no outcome") for i, o in enumerate(outcomes)]


def _pool_width(executor: Executor) -> int:
    """Worker processes of a process pool (its ``_max_workers``), else the CPU count."""
    width = getattr(executor, "_max_workers", None)
    return width if isinstance(width, int) and width > 0 else (os.cpu_count() or 1)
