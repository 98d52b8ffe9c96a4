"""The progress display on stderr for one long analysis: while the log is read, a bar of the bytes
read (of the log's size, with the time left), then of the messages of any pass over what was read
(mcap's generic reader, the generic decoder: "decoding /tf 45,000/150,000"); then the phase it is in.
It fits an 80-column terminal.

Shown only when stderr is a terminal and the work has taken longer than `DELAY_S`, so short runs,
pipes and CI logs stay as they are; `--no-progress` turns it off. Transient: cleared when the work
ends, so no line of it is left above what the command prints. rich is imported only when shown.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Iterable
from datetime import timedelta
from types import TracebackType
from typing import TYPE_CHECKING

from vsfs_cli.model.meter import ReadMeter

if TYPE_CHECKING:
    from rich.console import Console, RenderableType
    from rich.progress import Progress

DELAY_S = 1.5
LABEL = "vsfs analyze"
BAR_WIDTH = 12
AMOUNT_WIDTH = 13  # "148000/149502", "212.4/480.0 MB"
ELAPSED_WIDTH = 8  # " 0:00:09"
IDLE_WIDTH = 3 + ELAPSED_WIDTH  # after the reading: the three empty columns' spaces and the time
# the columns right of the description while reading, with the spaces between them
COUNTS_WIDTH = 1 + BAR_WIDTH + 1 + AMOUNT_WIDTH + 1 + 7 + ELAPSED_WIDTH


class PhaseProgress:
    """Told each phase of a run (the engine's `OnPhase`: "reading walk.mcap", "writing csv", ...); its
    `meter` counts the bytes read (the engine's `meter`).

    `delay` and `console` are for tests: a console forced onto a fake terminal, shown at once."""

    def __init__(
        self, enabled: bool = True, *, delay: float = DELAY_S, console: Console | None = None
    ) -> None:
        self.enabled = enabled and (console.is_terminal if console is not None else sys.stderr.isatty())
        self.meter = ReadMeter()
        self._console = console
        self._delay = delay
        self._phase = "starting"
        self._started = time.monotonic()
        self._bar: Progress | None = None
        self._lock = threading.Lock()
        self._timer = threading.Timer(delay, self._show)
        self._timer.daemon = True

    def __call__(self, phase: str) -> None:
        with self._lock:
            self._phase = phase
            if self._bar is not None:
                self._bar.update(self._bar.task_ids[0], description=phase)

    def __enter__(self) -> PhaseProgress:
        self._started = time.monotonic()
        if self.enabled and self._delay <= 0:
            self._show()
        elif self.enabled:
            self._timer.start()
        return self

    def __exit__(
        self, kind: type[BaseException] | None, err: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._timer.cancel()
        with self._lock:
            if self._bar is not None:
                self._bar.stop()
                self._bar = None

    def refresh(self) -> None:
        """Draw it now (rich redraws it 10 times a second by itself)."""
        with self._lock:
            if self._bar is not None:
                self._bar.refresh()

    def _show(self) -> None:
        with self._lock:
            self._bar = _bar(self.meter, self._started, self._console, lambda: self._phase)
            self._bar.add_task(self._phase, total=None)
            self._bar.start()


def _bar(meter: ReadMeter, started: float, console: Console | None, phase: Callable[[], str]) -> Progress:
    """`vsfs analyze: reading walk.mcap ━━━━━╺━━━━━━━ 212.4/480.0 MB 0:00:02 0:00:03`, then
    `vsfs analyze: decoding /tf ━━━━╺━━━━━━━━ 45,000/150,000 0:00:08 0:00:05`, then
    `vsfs analyze: estimating the slip forces 0:00:09`."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        DownloadColumn,
        MofNCompleteColumn,
        Progress,
        ProgressColumn,
        Task,
        TextColumn,
        TimeRemainingColumn,
    )
    from rich.table import Column
    from rich.text import Text

    download, items = DownloadColumn(), MofNCompleteColumn()

    class WhileReading(ProgressColumn):
        """A column shown only while the log is read (the counts mean nothing after)."""

        def __init__(self, column: ProgressColumn) -> None:
            super().__init__()
            self.column = column

        def render(self, task: Task) -> RenderableType:
            return self.column(task) if meter.reading else Text("")

    class Amount(ProgressColumn):
        """Bytes, or the messages of a pass over them."""

        def render(self, task: Task) -> RenderableType:
            if not meter.reading:
                return Text("")
            return items(task) if meter.phase else download(task)

    class Elapsed(ProgressColumn):
        """The time since the work began, not since the bar appeared."""

        def render(self, task: Task) -> RenderableType:
            return Text(str(timedelta(seconds=int(time.monotonic() - started))), style="progress.elapsed")

    class MeterProgress(Progress):
        """Takes the counts from the meter at each redraw: the readers only count."""

        def get_renderables(self) -> Iterable[RenderableType]:
            if self.task_ids:  # none yet while rich sets up
                task = self.task_ids[0]
                if meter.reading and meter.phase and meter.phase_total > 0:
                    self.update(task, description=self._fit(meter.phase), completed=meter.phase_done,
                                total=meter.phase_total)  # fmt: skip
                elif meter.reading and meter.total > 0:
                    self.update(task, description=self._fit(phase()), completed=meter.done, total=meter.total)
                else:
                    self.update(task, description=self._fit(phase()))
            yield from super().get_renderables()

        def _fit(self, text: str) -> str:
            """The description cut (…) so that the line fits the terminal: the counts stay whole."""
            room = self.console.width - len(LABEL) - 2 - (COUNTS_WIDTH if meter.reading else IDLE_WIDTH)
            return text if len(text) <= room else text[: max(room - 1, 1)] + "…"

    return MeterProgress(
        TextColumn(f"[bold]{LABEL}:[/] {{task.description}}", markup=True, table_column=Column(no_wrap=True)),
        WhileReading(BarColumn(bar_width=BAR_WIDTH)),
        Amount(table_column=Column(no_wrap=True)),
        WhileReading(TimeRemainingColumn()),
        Elapsed(),
        console=console or Console(stderr=True),
        transient=True,
    )
