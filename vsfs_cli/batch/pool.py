"""Running batch tasks in local worker processes.

At most `jobs` tasks are in flight, so "in work" is exactly what the progress bar shows. A worker that
dies (a crash in a native library, the OOM killer) breaks the pool: the logs then in flight are retried
one at a time in a fresh pool, and the log that breaks it alone is reported failed, so the rest of the
batch goes on.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections import deque
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from functools import partial
from multiprocessing.context import BaseContext

from vsfs_cli.batch.per_log import PRELOAD
from vsfs_cli.batch.tasks import AnalyzeFn, LogTask, Progress, TaskOutcome, failed_row, run_task


def default_jobs() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


# The batch is parallel across processes already: a BLAS or OpenMP thread pool in every worker would
# only oversubscribe the cores. Set before the forkserver starts, so its preloaded numpy sees them.
_ONE_THREAD = {name: "1" for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}


def _executor(jobs: int) -> ProcessPoolExecutor:
    # forkserver: children start clean, not forked from a parent whose progress thread may hold a lock.
    for name, value in _ONE_THREAD.items():
        os.environ.setdefault(name, value)
    context: BaseContext
    if "forkserver" in multiprocessing.get_all_start_methods():
        server = multiprocessing.get_context("forkserver")
        server.set_forkserver_preload([*PRELOAD, "vsfs_cli.batch.per_log"])
        context = server
    else:
        context = multiprocessing.get_context("spawn")
    return ProcessPoolExecutor(max_workers=jobs, mp_context=context, initializer=_ignore_sigint)


def _ignore_sigint() -> None:
    """Ctrl-C reaches the whole process group; only the parent handles it (and ends the workers)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _terminate(executor: ProcessPoolExecutor) -> None:
    """End the workers now, mid-log if need be: the run records make the next run redo those logs."""
    processes = list((getattr(executor, "_processes", None) or {}).values())
    for process in processes:
        process.terminate()
    executor.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.join(timeout=5)


def local_runner(jobs: int, analyze: AnalyzeFn | None = None):  # type: ignore[no-untyped-def]
    """A batch runner (see batch.run_batch) over `jobs` local processes."""

    def run(tasks: list[LogTask], progress: Progress) -> list[TaskOutcome]:
        return run_local(tasks, progress, jobs, analyze)

    return run


def run_local(
    tasks: list[LogTask], progress: Progress, jobs: int, analyze: AnalyzeFn | None = None
) -> list[TaskOutcome]:
    work = partial(run_task, analyze=analyze)
    results: dict[int, TaskOutcome] = {}
    pending = deque(range(len(tasks)))
    # Logs in flight when a worker died: each is retried alone, so only the one that kills a
    # worker by itself is failed, not the logs that happened to share the pool with it.
    suspects: deque[int] = deque()
    executor = _executor(jobs)
    inflight: dict[Future[TaskOutcome], int] = {}

    def submitted(i: int) -> bool:
        """False when the pool broke before it took the task: a worker died since the last wait, and
        the pool can already be closing its pipes (then submit raises OSError, not BrokenProcessPool)."""
        try:
            inflight[executor.submit(work, tasks[i])] = i
        except (BrokenProcessPool, OSError):
            return False
        return True

    try:
        alone = False  # the only task in flight is a suspect
        while pending or suspects or inflight:
            if suspects and not inflight:
                i = suspects.popleft()
                if submitted(i):
                    alone = True
                else:
                    suspects.appendleft(i)
            while not suspects and pending and len(inflight) < jobs:
                i = pending[0]
                if not submitted(i):
                    break
                pending.popleft()
                progress.started(tasks[i])
                alone = False
            if not inflight:  # the pool broke with nothing in flight: a new one takes the tasks
                _terminate(executor)
                executor = _executor(jobs)
                continue
            done, _ = wait(inflight, return_when=FIRST_COMPLETED)
            if any(isinstance(f.exception(), BrokenProcessPool) for f in done):
                # Every future of a broken pool fails: collect them all before starting a new pool.
                done, _ = wait(inflight)
            broken = False
            for future in done:
                i = inflight.pop(future)
                try:
                    results[i] = future.result()
                except BrokenProcessPool:
                    broken = True
                    if not alone:
                        suspects.append(i)
                        continue
                    reason = "the worker process analysing it died (a crash or out of memory)"
                    results[i] = TaskOutcome(failed_row(tasks[i].log, f"{tasks[i].path}: {reason}"))
                progress.finished(tasks[i], results[i])
            if broken:
                # End its workers ourselves: a worker the pool started while it was breaking is never
                # told to stop, and its manager thread, joining it, hangs the interpreter's exit
                _terminate(executor)
                executor = _executor(jobs)
    except BaseException:  # Ctrl-C, SIGTERM turned into an exception, or a bug: do not wait for the logs
        _terminate(executor)
        raise
    executor.shutdown(wait=True)
    return [results[i] for i in range(len(tasks))]
