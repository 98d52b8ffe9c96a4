"""Running batch tasks on a Dask distributed cluster (`vsfs batch --scheduler tcp://HOST:PORT`).

Dask is an optional extra (`pip install "vsfs-cli[dask]"`) and is imported only here. Workers read the
logs and write the outputs by path, so every worker must see the input and output directories at the
same paths as the machine that runs `vsfs batch` (shared storage: NFS, a cluster file system, or one
host). Each task is the same `run_task` a local run uses, so the results are the same.
"""

from __future__ import annotations

import uuid
from typing import Any

from vsfs_cli.batch.tasks import AnalyzeFn, LogTask, Progress, TaskOutcome, failed_row, run_task
from vsfs_cli.errors import ConfigError

INSTALL_HINT = 'pip install "vsfs-cli[dask]"'
CONNECT_TIMEOUT_S = 20


def _client(scheduler: str) -> Any:
    try:
        from distributed import Client
    except ImportError as err:
        raise ConfigError(
            f"--scheduler {scheduler} needs Dask distributed, which is not installed; run: {INSTALL_HINT}"
        ) from err
    if "://" not in scheduler:
        raise ConfigError(f"--scheduler {scheduler!r}: give an address like tcp://HOST:PORT")
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)  # type: ignore[no-untyped-call]
    except (OSError, TimeoutError, ValueError) as err:
        raise ConfigError(
            f"--scheduler {scheduler}: cannot reach the Dask scheduler ({err}); "
            "check the address and that `dask scheduler` is running"
        ) from err


def dask_runner(scheduler: str, analyze: AnalyzeFn | None = None):  # type: ignore[no-untyped-def]
    """A batch runner (see batch.run_batch) on the cluster at `scheduler`. Connects before any work."""
    client = _client(scheduler)

    def run(tasks: list[LogTask], progress: Progress) -> list[TaskOutcome]:
        try:
            return run_dask(client, tasks, progress, analyze)
        finally:
            client.close()

    return run


def run_dask(
    client: Any, tasks: list[LogTask], progress: Progress, analyze: AnalyzeFn | None = None
) -> list[TaskOutcome]:
    from distributed import as_completed

    for task in tasks:
        progress.started(task)
    # pure=False: a log whose file changed must run again, whatever its task looks like.
    run_id = uuid.uuid4().hex[:8]
    keys = [f"vsfs-{run_id}-{i}" for i in range(len(tasks))]
    futures = client.map(run_task, tasks, analyze=analyze, pure=False, key=keys)
    index = {f.key: i for i, f in enumerate(futures)}
    results: dict[int, TaskOutcome] = {}
    with client.as_current():  # as_completed looks for a current client
        for future in as_completed(futures):  # type: ignore[no-untyped-call]
            i = index[future.key]
            try:
                results[i] = future.result()
            except Exception as err:  # e.g. KilledWorker: this log took workers down with it
                reason = f"{tasks[i].path}: failed on the cluster ({type(err).__name__}: {err})"
                results[i] = TaskOutcome(failed_row(tasks[i].log, reason))
            progress.finished(tasks[i], results[i])
    return [results[i] for i in range(len(tasks))]
