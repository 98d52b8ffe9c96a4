"""The time window of `--start` / `--end`: which part of a log is read.

A bound is seconds since the log's first message (`12.5`, `12.5s`), or an absolute time: nanoseconds
since the epoch (`1718000000123456789ns`, or a bare integer of 13 digits or more) or ISO 8601
(`2026-12-16T10:00:05Z`; without a zone it is UTC). Bounds apply to the time the log recorded each
message (MCAP log time, bag time, a CSV's time column), so readers can skip whole chunks by their
index. Both ends are inclusive.

    >>> w = Window.parse("2", "3.5")
    >>> w.resolve(first_ns=10**9, last_ns=60 * 10**9, log="walk.mcap")
    LogWindow(start_ns=3000000000, end_ns=4500000000)
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from vsfs_cli.errors import ConfigError

_ABSOLUTE_DIGITS = 13  # a bare integer this long is ns since the epoch (1e12 ns is 17 minutes after 1970)
_NUMBER = re.compile(r"^\s*(?P<value>[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?)\s*(?P<unit>s|ns)?\s*$")


@dataclass(frozen=True)
class TimeBound:
    """One end of a window: `seconds` since the log's first message, or `epoch_ns` (absolute)."""

    seconds: float | None = None
    epoch_ns: int | None = None

    def at(self, first_ns: int) -> int:
        if self.epoch_ns is not None:
            return self.epoch_ns
        assert self.seconds is not None
        return first_ns + round(self.seconds * 1e9)


def parse_bound(bound: str | float, flag: str) -> TimeBound:
    """'12.5', '12.5s', '1718000000123456789', '...ns' or ISO 8601 (or a bare number, read as its text)
    -> TimeBound; ConfigError otherwise."""
    text = _text(bound)
    m = _NUMBER.match(text)
    if m is not None:
        value, unit = m["value"], m["unit"]
        is_int = re.fullmatch(r"[+-]?\d+", value) is not None
        if unit == "ns" or (unit is None and is_int and len(value.lstrip("+-")) >= _ABSOLUTE_DIGITS):
            if not is_int or value.startswith("-"):
                raise ConfigError(f"{flag} {text!r}: nanoseconds since the epoch are a whole number >= 0")
            return TimeBound(epoch_ns=int(value))
        seconds = float(value)
        if not np.isfinite(seconds) or seconds < 0:
            raise ConfigError(f"{flag} {text!r}: seconds since the log's first message must be >= 0")
        return TimeBound(seconds=seconds)
    try:
        when = datetime.fromisoformat(text.strip().replace("Z", "+00:00"))
    except ValueError:
        raise ConfigError(
            f"{flag} {text!r} is not a time; give seconds since the log's first message (e.g. 12.5),"
            " nanoseconds since the epoch (e.g. 1718000000123456789ns) or ISO 8601"
            " (e.g. 2026-12-16T10:00:05Z)"
        ) from None
    if when.tzinfo is None:
        when = when.replace(tzinfo=UTC)
    delta = when - datetime(1970, 1, 1, tzinfo=UTC)
    return TimeBound(epoch_ns=(delta.days * 86400 + delta.seconds) * 10**9 + delta.microseconds * 1000)


def bound_value(bound: str | float) -> str | float:
    """A bound as data (the summary's `start` / `end`): a bare number (seconds, or a whole number of
    13+ digits: ns since the epoch) as that number, whether given as one or as text; a bound with a
    unit, an ISO time, or text that is not a time, as given (the window reports the latter)."""
    if not isinstance(bound, str):
        return bound
    m = _NUMBER.match(bound)
    if m is None or m["unit"] is not None:
        return bound
    value = m["value"]
    number: float = int(value) if re.fullmatch(r"[+-]?\d+", value) else float(value)
    try:
        same = parse_bound(number, "") == parse_bound(bound, "")  # e.g. not for leading zeros
    except ConfigError:
        return bound
    return number if same else bound


def _text(bound: str | float) -> str:
    """A bound as `--start` / `--end` text: a number as Python writes it (repr: shortest, exact)."""
    return bound if isinstance(bound, str) else repr(bound)


class LogWindow(NamedTuple):
    """A window resolved on one log: log times start_ns..end_ns, both inclusive."""

    start_ns: int
    end_ns: int

    def overlaps(self, first_ns: int, last_ns: int) -> bool:
        """Whether anything stamped first_ns..last_ns (a chunk, a topic) can lie in the window."""
        return first_ns <= self.end_ns and last_ns >= self.start_ns

    def mask(self, log_ns: NDArray[np.int64]) -> NDArray[np.bool_]:
        return (log_ns >= self.start_ns) & (log_ns <= self.end_ns)


@dataclass(frozen=True)
class Window:
    """`--start` / `--end` as given (None: the log's first / last message)."""

    start: TimeBound | None = None
    end: TimeBound | None = None
    start_text: str | None = None
    end_text: str | None = None

    @classmethod
    def parse(cls, start: str | float | None, end: str | float | None) -> Window:
        """ConfigError for a bound that is not a time, or an end before the start of the same kind."""
        lo = parse_bound(start, "--start") if start is not None else None
        hi = parse_bound(end, "--end") if end is not None else None
        if lo is not None and hi is not None:
            same_kind = (lo.seconds is None) == (hi.seconds is None)
            if same_kind and hi.at(0) <= lo.at(0):
                raise ConfigError(
                    f"--end {end} is not after --start {start}; give an end later than the start"
                )
        return cls(lo, hi, None if start is None else _text(start), None if end is None else _text(end))

    @property
    def whole(self) -> bool:
        return self.start is None and self.end is None

    def describe(self) -> str:
        parts = [f"--start {self.start_text}"] if self.start is not None else []
        parts += [f"--end {self.end_text}"] if self.end is not None else []
        return " ".join(parts) or "the whole log"

    def resolve(self, first_ns: int, last_ns: int, log: str) -> LogWindow:
        """The window on a log whose messages span first_ns..last_ns. ConfigError if it holds none of them."""
        start = self.start.at(first_ns) if self.start is not None else first_ns
        end = self.end.at(first_ns) if self.end is not None else last_ns
        span = (
            f"its messages span 0 to {(last_ns - first_ns) / 1e9:.3f} s"
            f" (log times {first_ns} to {last_ns} ns)"
        )
        if start > last_ns or end < first_ns:
            where = "after the log's end" if start > last_ns else "before the log's first message"
            raise ConfigError(
                f"{log}: the window {self.describe()} lies {where}: {span}; choose a window inside"
            )
        if end < start:
            raise ConfigError(
                f"{log}: {self.describe()} ends before it starts on this log ({span});"
                " give an end later than the start"
            )
        return LogWindow(max(start, first_ns), min(end, last_ns))
