"""The batch progress bar on stderr: overall progress, and the logs in work."""

from __future__ import annotations

from types import TracebackType

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.progress import Progress as RichBar

from vsfs_cli.batch import LogTask, Progress, TaskOutcome


class RichProgress(Progress):
    """Two lines: the overall bar (done / total, failures, time), and the file(s) being analysed."""

    def __init__(self, total: int, enabled: bool = True) -> None:
        self.console = Console(stderr=True)
        self._bar = RichBar(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[status]}"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=self.console,
            disable=not enabled,
            transient=False,
        )
        self._overall = self._bar.add_task("vsfs batch", total=total, status="")
        self._current = self._bar.add_task("in work", total=None, status="", start=False)
        self._inflight: dict[str, None] = {}
        self._failed = self._skipped = 0

    def __enter__(self) -> RichProgress:
        self._bar.start()
        return self

    def __exit__(
        self, kind: type[BaseException] | None, err: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._bar.update(self._current, visible=False)
        self._bar.stop()

    def started(self, task: LogTask) -> None:
        self._inflight[task.log] = None
        self._show()

    def finished(self, task: LogTask, outcome: TaskOutcome) -> None:
        self._inflight.pop(task.log, None)
        self._failed += outcome.row["status"] != "ok"
        self._skipped += outcome.skipped
        self._bar.advance(self._overall)
        self._show()

    def _show(self) -> None:
        names = list(self._inflight)
        shown = ", ".join(names[:3]) + (f" (+{len(names) - 3})" if len(names) > 3 else "")
        status = f"[red]{self._failed} failed[/] " if self._failed else ""
        status += f"{self._skipped} up to date " if self._skipped else ""
        self._bar.update(self._overall, status=status)
        self._bar.update(self._current, description=f"in work: {shown}" if names else "in work: -")
