"""How far reading a log has got, for a progress display: the bytes of the log's files read so far,
each byte once (a reader that reads the summary at the end, then the chunks, or reads a topic twice,
still ends at the file's size, never beyond it).

The readers report what they read (readers/metering.py); a display polls `done` from another thread.
Only the reading thread writes; a display may see a value one read old, never a torn one.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from dataclasses import dataclass, field


@dataclass
class ReadMeter:
    total: int = 0  # bytes of the log's data files (0: not known yet)
    reading: bool = False  # True while a reader reads with it (readers/metering.metered)
    _spans: dict[str, list[int]] = field(default_factory=dict)  # file -> [start, end, start, end ...]
    _covered: int = 0  # bytes in the spans
    _counted: float = 0.0  # bytes reported without a place in a file (sqlite rows, rosbags' messages)
    # after the bytes, a reader may go through what it read once more (mcap's generic reader over the
    # chunks, the generic decoder over TF): that pass's name, its messages done and their number
    phase: str = ""
    phase_done: int = 0
    phase_total: int = 0

    @property
    def done(self) -> int:
        return min(self.total, self._covered + int(self._counted))

    def read(self, file: str, start: int, n: int) -> None:
        """Bytes [start, start + n) of `file` were read."""
        if n <= 0:
            return
        spans = self._spans.setdefault(file, [])
        end = start + n
        # the spans overlapping or touching [start, end) merge into one (reads are mostly in order,
        # so the list stays short and this is a couple of bisects)
        lo = bisect_left(spans, start)
        lo -= lo % 2
        hi = bisect_right(spans, end)
        hi += hi % 2
        merged = spans[lo:hi]
        if merged:
            start, end = min(start, merged[0]), max(end, merged[-1])
        before = sum(merged[i + 1] - merged[i] for i in range(0, len(merged), 2))
        spans[lo:hi] = [start, end]
        self._covered += (end - start) - before

    def begin(self, phase: str, total: int) -> None:
        """A pass over `total` messages starts (`advance` counts them)."""
        self.phase, self.phase_done, self.phase_total = phase, 0, total

    def advance(self, n: int) -> None:
        self.phase_done = min(self.phase_total, self.phase_done + n)

    def add(self, n: float) -> None:
        """`n` bytes' worth was read where no file position is known."""
        self._counted += n
