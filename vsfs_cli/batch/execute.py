"""Running a whole batch: plan the tasks, pick the runner (local processes or a Dask cluster), show
progress, and stop cleanly on Ctrl-C or SIGTERM. The runners build on tasks.py; this module sits above
them, so none of them imports it back."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from pathlib import Path

from vsfs_cli.batch.distributed import dask_runner
from vsfs_cli.batch.pool import default_jobs, local_runner
from vsfs_cli.batch.progress import RichProgress
from vsfs_cli.batch.tasks import AnalyzeFn, BatchResult, plan, run_batch
from vsfs_cli.config.options import Options
from vsfs_cli.engine.outputs import require_writable
from vsfs_cli.errors import ConfigError


def execute(
    paths: list[Path],
    out: Path,
    options: Options,
    *,
    glob: str | None = None,
    force: bool = False,
    jobs: int | None = None,
    scheduler: str | None = None,
    show_progress: bool = True,
    analyze: AnalyzeFn | None = None,
    label: str = "vsfs batch",
) -> BatchResult:
    """Plan, run (local processes, or the Dask cluster at `scheduler`) and summarise a batch; every log
    is analysed with `options` (its `out_dir` set per log; `formats` None: BATCH_FORMATS)."""
    if jobs is not None and jobs < 1:
        raise ConfigError(f"--jobs {jobs}: must be at least 1")
    require_writable(out)  # before any log is analysed, as `vsfs analyze` does
    tasks = plan(paths, out, options, glob=glob, force=force)
    if scheduler is not None:
        runner = dask_runner(scheduler, analyze)
    else:
        runner = local_runner(min(jobs or default_jobs(), len(tasks)), analyze)
    with _terminate_as_interrupt(), RichProgress(len(tasks), show_progress, label) as progress:
        return run_batch(tasks, out, runner, progress)


@contextlib.contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """`kill PID` (SIGTERM) ends a batch like Ctrl-C: the workers are stopped, not left running."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
