"""A progress line on stderr for one long analysis: the stage it is in and the time so far.

Shown only when stderr is a terminal and the work has taken longer than `DELAY_S`, so short runs,
pipes and CI logs stay as they are; `--no-progress` turns it off.
"""

from __future__ import annotations

import sys
import threading
from types import TracebackType
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rich.status import Status

DELAY_S = 1.5


class StageProgress:
    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self._stage = "starting"
        self._status: Status | None = None
        self._lock = threading.Lock()
        self._timer = threading.Timer(DELAY_S, self._show)
        self._timer.daemon = True

    def __call__(self, stage: str) -> None:
        with self._lock:
            self._stage = stage
            if self._status is not None:
                self._status.update(f"vsfs analyze: {stage}")

    def __enter__(self) -> StageProgress:
        if self.enabled:
            self._timer.start()
        return self

    def __exit__(
        self, kind: type[BaseException] | None, err: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._timer.cancel()
        with self._lock:
            if self._status is not None:
                self._status.stop()
                self._status = None

    def _show(self) -> None:
        from rich.console import Console
        from rich.status import Status

        with self._lock:
            self._status = Status(f"vsfs analyze: {self._stage}", console=Console(stderr=True))
            self._status.start()
