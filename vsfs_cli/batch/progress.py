"""The batch progress display on stderr: an overall bar, and a line naming the logs in work."""

from __future__ import annotations

from types import TracebackType

from rich.console import Console, Group
from rich.live import Live
from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.progress import Progress as RichBar
from rich.text import Text

from vsfs_cli.batch.tasks import LogTask, Progress, TaskOutcome


class RichProgress(Progress):
    """`vsfs batch ━━━━╺━━━ 12/44 1 failed 0:00:06 0:00:03` and `in work: a.mcap, b.csv`."""

    def __init__(self, total: int, enabled: bool = True, label: str = "vsfs batch") -> None:
        self.console = Console(stderr=True)
        # a bar is for a person at a terminal: piped or redirected, stderr carries errors only
        self.enabled = enabled and self.console.is_terminal
        self._bar = RichBar(
            TextColumn(f"[bold]{label}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[status]}"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=self.console,
        )
        self._overall = self._bar.add_task("batch", total=total, status="")
        self._current = Text("in work: -", overflow="ellipsis", no_wrap=True)
        self._live = Live(Group(self._bar, self._current), console=self.console, refresh_per_second=8)
        self._inflight: dict[str, None] = {}
        self._failed = self._skipped = 0

    def __enter__(self) -> RichProgress:
        if self.enabled:
            self._live.start()
        return self

    def __exit__(
        self, kind: type[BaseException] | None, err: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self.enabled:
            self._current.plain = ""
            self._live.stop()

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
        self._current.plain = f"in work: {shown}" if names else "in work: -"
