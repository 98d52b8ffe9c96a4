"""CSV logs (README, Inputs): one row per sample, one time column, our column names or a column map.

Each role becomes a channel "csv:<role>" of type "csv"; header and log time are both the row time.
Empty cells are missing samples (gaps for the aligner); text where a number belongs is an error.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from vsfs_cli.errors import ConfigError, InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.roles import CSV_GYRO_COLUMNS, CSV_OPTIONAL_COLUMNS, CSV_REQUIRED_COLUMNS
from vsfs_cli.model.signals import F64, I64, Channel, RawLog, TopicInfo
from vsfs_cli.model.window import LogWindow
from vsfs_cli.readers.mapping import REQUIRED_ROLES
from vsfs_cli.readers.messages import orientation_fields
from vsfs_cli.readers.metering import open_read

if TYPE_CHECKING:
    import pandas as pd

TIME_COLUMNS = ("stamp_ns", "time_s")  # first one present wins
REQUIRED_COLUMNS = CSV_REQUIRED_COLUMNS
# Optional groups: all columns of a group or none; the gyro is a group of its own.
OPTIONAL_COLUMNS = {**CSV_OPTIONAL_COLUMNS, "imu_gyro": CSV_GYRO_COLUMNS}
KNOWN_COLUMNS = frozenset(
    TIME_COLUMNS
    + tuple(c for cols in REQUIRED_COLUMNS.values() for c in cols)
    + tuple(c for cols in OPTIONAL_COLUMNS.values() for c in cols)
)
CONFIG_KEY = "[channels.columns]"
_MAX_TIME_S = 9.2e9  # int64 nanoseconds reach ±292 years


def _field(column: str) -> str:
    """'left_fx' -> 'fx', 'imu_qw' -> 'qw', 'zmp_x' -> 'x'."""
    return column.split("_", 1)[1]


class CsvLog:
    """An opened CSV log (the `OpenLog` of this format). Parses the file once, on open. With `frame`,
    the same for a pandas DataFrame in the CSV layout already in memory (`path` only names it)."""

    def __init__(self, path: Path, channels: ChannelParams, frame: pd.DataFrame | None = None) -> None:
        self.path = path
        self._frame = frame
        self._names = dict(channels.columns)  # ours -> file's
        unknown = sorted(set(self._names) - KNOWN_COLUMNS)
        if unknown:
            raise ConfigError(
                f"{CONFIG_KEY}: unknown column name(s) {', '.join(unknown)}; "
                f"the keys are vsfs names like left_fx, the values the file's names"
            )
        header = self._header()
        present = set(header)
        self._time = next((c for c in TIME_COLUMNS if self._file(c) in present), None)
        if self._time is None:
            self._fail_missing(["time_s or stamp_ns"], header)
        missing = [
            c for role in REQUIRED_ROLES for c in REQUIRED_COLUMNS[role] if self._file(c) not in present
        ]
        if missing:
            self._fail_missing(missing, header)
        self._optional: list[str] = []
        for group in OPTIONAL_COLUMNS.values():
            have = [c for c in group if self._file(c) in present]
            if have and len(have) < len(group):
                lacking = [c for c in group if c not in have]
                raise InputError(
                    f"{path}: has {', '.join(have)} but not {', '.join(lacking)}; give all of "
                    f"{', '.join(group)} or none (other names: {CONFIG_KEY} in the config)"
                )
            self._optional += have
        self._data = self._parse()
        self._stamps = self._stamp_ns()

    def _file(self, ours: str) -> str:
        return self._names.get(ours, ours)

    def _header(self) -> list[str]:
        import pandas as pd  # here, not at module level: MCAP and bag reads never pay its ~0.3 s import

        if self._frame is not None:
            return [str(c) for c in self._frame.columns]
        try:
            return [str(c) for c in pd.read_csv(self.path, nrows=0).columns]
        except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as err:
            raise InputError(
                f"{self.path}: cannot read as CSV ({_reason(err)}); give a comma-separated text file "
                "with a header row (see README, CSV input)"
            ) from err

    def _fail_missing(self, missing: list[str], header: list[str]) -> None:
        named = [f"{c} (as {self._names[c]!r})" if c in self._names else c for c in missing]
        found = ", ".join(header[:20]) + (", ..." if len(header) > 20 else "")
        raise InputError(
            f"{self.path}: missing column(s) {', '.join(named)}; columns found: {found}; "
            f'map other names under {CONFIG_KEY} in the config, e.g. left_fx = "Fx_left"'
        )

    def _columns(self) -> list[str]:
        assert self._time is not None
        ours = [self._time] + [c for role in REQUIRED_ROLES for c in REQUIRED_COLUMNS[role]] + self._optional
        return ours

    def _parse(self) -> pd.DataFrame:
        import pandas as pd

        ours = self._columns()
        theirs = [self._file(c) for c in ours]
        dtypes = {t: ("int64" if c == "stamp_ns" else "float64") for c, t in zip(ours, theirs, strict=True)}
        if self._frame is not None:
            frame = self._frame.rename(columns=str)[theirs]
            try:
                frame = frame.astype(dtypes)
            except (ValueError, TypeError, OverflowError):
                self._fail_non_numeric(frame.astype(str).replace("nan", ""), ours, theirs)
            return frame.rename(columns=dict(zip(theirs, ours, strict=True))).reset_index(drop=True)
        # ParserError and UnicodeDecodeError are ValueErrors too: they must not reach the text fallback.
        unreadable = (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError)
        try:
            try:
                # a float in stamp_ns warns, then fails: the fallback says where
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    with open_read(self.path) as f:  # fast path: all numeric
                        frame = pd.read_csv(f, usecols=theirs, dtype=dtypes)
            except unreadable:
                raise
            except (ValueError, TypeError, OverflowError):
                frame = pd.read_csv(self.path, usecols=theirs, dtype=str, keep_default_na=False)
                self._fail_non_numeric(frame, ours, theirs)
        except unreadable as err:
            raise InputError(
                f"{self.path}: cannot read as CSV ({_reason(err)}); give a comma-separated text file "
                "with a header row (see README, CSV input)"
            ) from err
        return frame.rename(columns=dict(zip(theirs, ours, strict=True)))

    def _fail_non_numeric(self, frame: pd.DataFrame, ours: list[str], theirs: list[str]) -> None:
        import pandas as pd

        """Find the first cell that is not a number (empty is fine except for the time) and say where."""
        for c, t in zip(ours, theirs, strict=True):
            text = frame[t].str.strip()
            empty = text == ""
            numbers = pd.to_numeric(text.where(~empty), errors="coerce")
            bad = numbers.isna() & ~empty
            if c in TIME_COLUMNS:
                bad |= empty
            if bad.any():
                row = int(np.argmax(bad.to_numpy()))
                shown = f"column {t!r}" + (f" ({c})" if t != c else "")
                raise InputError(
                    f"{self.path}: {shown}, line {row + 2}: {frame[t].iloc[row]!r} is not a number"
                    + ("; every row needs a time" if c in TIME_COLUMNS else "")
                )
        raise InputError(f"{self.path}: a value is out of range (time too large for int64 ns?)")

    def _stamp_ns(self) -> I64:
        col = self._data[self._time]
        if self._time == "stamp_ns":
            return np.asarray(col.to_numpy(dtype=np.int64), dtype=np.int64)
        seconds = np.asarray(col.to_numpy(dtype=np.float64), dtype=np.float64)
        if not np.isfinite(seconds).all():
            row = int(np.argmax(~np.isfinite(seconds)))
            raise InputError(f"{self.path}: {self._file('time_s')!r}, line {row + 2}: every row needs a time")
        too_big = np.abs(seconds) > _MAX_TIME_S
        if too_big.any():
            row = int(np.argmax(too_big))
            raise InputError(
                f"{self.path}: {self._file('time_s')!r}, line {row + 2}: {seconds[row]:.6g} s is out of range"
                f" (at most {_MAX_TIME_S:.3g} s); nanosecond stamps belong in a stamp_ns column"
            )
        return np.round(seconds * 1e9).astype(np.int64)

    # --- OpenLog ---------------------------------------------------------------------------------

    def topics(self) -> list[TopicInfo]:
        n = len(self._stamps)
        start, end = (int(self._stamps.min()), int(self._stamps.max())) if n else (0, 0)
        return [TopicInfo(f"csv:{role}", "csv", n, start, end) for role in REQUIRED_COLUMNS]

    def read(self, mapping: Mapping[str, str], window: LogWindow | None = None) -> RawLog:
        # a text file has no index to skip by: the rows are parsed on open, read_log cuts them
        out = {role: self._channel(topic) for role, topic in mapping.items()}
        return RawLog(path=str(self.path), channels=out)

    def _channel(self, topic: str) -> Channel:
        source = topic.partition(":")[2]
        fields: dict[str, F64] = {
            _field(c): self._data[c].to_numpy(dtype=np.float64) for c in REQUIRED_COLUMNS[source]
        }
        optional = [c for c in OPTIONAL_COLUMNS.get(source, ()) if c in self._optional]
        if source == "imu" and optional:
            quat = self._data[optional].to_numpy(dtype=np.float64)
            fields.update(orientation_fields(quat, np.zeros(len(quat))))
        else:
            fields.update({_field(c): self._data[c].to_numpy(dtype=np.float64) for c in optional})
        if source == "imu":
            gyro = [c for c in OPTIONAL_COLUMNS["imu_gyro"] if c in self._optional]
            fields.update({_field(c): self._data[c].to_numpy(dtype=np.float64) for c in gyro})
        stamps = self._stamps.copy()
        return Channel(topic, "csv", stamps, stamps.copy(), fields)

    def salvage(self) -> None:
        return None  # a CSV has no index to lose: a cut row is a missing sample (align.py)

    def close(self) -> None:
        import pandas as pd

        self._data = pd.DataFrame()


def _reason(err: Exception) -> str:
    import pandas as pd  # already imported by the parse that raised err

    if isinstance(err, pd.errors.EmptyDataError):
        return "the file is empty"
    if isinstance(err, UnicodeDecodeError):
        return f"not UTF-8 text: byte {err.object[err.start]:#04x} at offset {err.start}"
    return str(err).strip() or type(err).__name__


def open_csv(path: Path, channels: ChannelParams) -> CsvLog:
    return CsvLog(path, channels)
