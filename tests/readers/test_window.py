"""The time window (--start / --end): parsing, resolving on a log, and the readers skipping what lies
outside it (issue 15). Every format's windowed read must equal its whole read cut to the window, on
the fast and on the generic path; the chunked formats must not decode the chunks outside it."""

from __future__ import annotations

from contextlib import closing
from pathlib import Path

import numpy as np
import pytest

from vsfs_cli import readers
from vsfs_cli.errors import ConfigError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.window import LogWindow, TimeBound, Window, parse_bound
from vsfs_cli.sim.gait import GaitSpec

S = 1_000_000_000
FORMATS = ["mcap", "mcap-ros1", "bag", "bag-plain", "rosbag2-sqlite3", "rosbag2-mcap", "db3", "csv"]
SPEC = GaitSpec(steps=8, stand_start=1.0, seed=3)  # ~15 s: the MCAP and the bag have many chunks


@pytest.fixture(scope="module")
def logs(walk_logs) -> dict[str, Path]:
    """This spec's walk in FORMATS, shared through the session (tests/conftest.py)."""
    return walk_logs(SPEC).logs(FORMATS)


# --- parsing and resolving -------------------------------------------------------------------------


def test_bounds_parse_as_documented() -> None:
    assert parse_bound("12.5", "--start") == TimeBound(seconds=12.5)
    assert parse_bound("3s", "--start") == TimeBound(seconds=3.0)
    assert parse_bound("1765000000123456789", "--start") == TimeBound(epoch_ns=1765000000123456789)
    assert parse_bound("42ns", "--end") == TimeBound(epoch_ns=42)
    assert parse_bound("1970-01-01T00:00:02Z", "--end") == TimeBound(epoch_ns=2 * S)
    assert parse_bound("1970-01-01T00:00:02.5", "--end") == TimeBound(epoch_ns=2 * S + S // 2)  # naive: UTC
    assert parse_bound("1970-01-01T01:00:02+01:00", "--end") == TimeBound(epoch_ns=2 * S)


@pytest.mark.parametrize(
    ("text", "says"),
    [("soon", "is not a time"), ("-3", "must be >= 0"), ("1.5ns", "whole number"), ("nan", "is not a time")],
)
def test_bad_bounds_are_one_clear_error(text: str, says: str) -> None:
    with pytest.raises(ConfigError, match=says) as err:
        parse_bound(text, "--start")
    assert "--start" in str(err.value)


def test_end_before_start_is_refused() -> None:
    with pytest.raises(ConfigError, match="--end 2 is not after --start 5"):
        Window.parse("5", "2")


def test_resolve_relative_and_absolute_bounds() -> None:
    first, last = 1_765_000_100 * S, 1_765_000_160 * S
    assert Window.parse("2", "3.5").resolve(first, last, "x") == LogWindow(
        first + 2 * S, first + 3 * S + S // 2
    )
    at = 1_765_000_110 * S
    assert Window.parse(str(at), None).resolve(first, last, "x") == LogWindow(at, last)
    assert Window.parse(None, "1000").resolve(first, last, "x") == LogWindow(first, last)  # clipped


OUTSIDE = [("61", None, "after the log's end"), (None, "1765000000000000000", "before the log's first")]


@pytest.mark.parametrize(("start", "end", "says"), OUTSIDE)
def test_window_outside_the_log_says_where_the_log_is(start: str | None, end: str | None, says: str) -> None:
    with pytest.raises(ConfigError, match=says) as err:
        Window.parse(start, end).resolve(1_765_000_100 * S, 1_765_000_160 * S, "walk.mcap")
    assert "walk.mcap" in str(err.value)
    assert "span 0 to 60.000 s" in str(err.value)


# --- the readers -----------------------------------------------------------------------------------


def _read(log: Path, channels: ChannelParams, fast: bool = True) -> dict[str, tuple[np.ndarray, ...]]:
    with closing(readers.open_log(log, channels)) as opened:
        if hasattr(opened, "fast"):
            opened.fast = fast
        raw = readers._read_mapped(opened, channels, str(log))
    return {
        role: (ch.log_ns, ch.header_ns, *(ch.fields[k] for k in sorted(ch.fields)))
        for role, ch in raw.channels.items()
    }


def _cut(whole: dict[str, tuple[np.ndarray, ...]], lo: int, hi: int) -> dict[str, tuple[np.ndarray, ...]]:
    out = {}
    for role, arrays in whole.items():
        keep = (arrays[0] >= lo) & (arrays[0] <= hi)
        out[role] = tuple(a[keep] for a in arrays)
    return out


def _first_message(log: Path) -> int:
    with closing(readers.open_log(log, ChannelParams())) as opened:
        return min(t.start_ns for t in opened.topics() if t.count)


# the generic path of a variant (ROS 1 in MCAP, an uncompressed bag, a .db3) is its family's generic
# reader, which the default run covers on mcap, bag and rosbag2-sqlite3: the variants' run with `-m slow`
GENERIC_VARIANTS = {"mcap-ros1", "bag-plain", "db3"}
READS = [
    pytest.param(
        fast,
        fmt,
        id=f"{fast}-{fmt}",
        marks=[pytest.mark.slow] if not fast and fmt in GENERIC_VARIANTS else [],
    )
    for fast in (True, False)
    for fmt in FORMATS
]


@pytest.mark.parametrize(("fast", "fmt"), READS)
def test_windowed_read_is_the_whole_read_cut_to_the_window(
    logs: dict[str, Path], fmt: str, fast: bool
) -> None:
    log = logs[fmt]
    whole = _read(log, ChannelParams(), fast)
    first = _first_message(log)
    got = _read(log, ChannelParams(start="4.25", end="9.5"), fast)
    want = _cut(whole, first + 4_250_000_000, first + 9_500_000_000)
    assert set(got) == set(want)
    for role in want:
        assert len(got[role][0]) > 1000, role
        for a, b in zip(got[role], want[role], strict=True):
            np.testing.assert_array_equal(a, b, err_msg=f"{fmt} {role}")


def test_absolute_and_iso_bounds_read_the_same_rows(logs: dict[str, Path]) -> None:
    from datetime import UTC, datetime

    log = logs["mcap"]
    first = _first_message(log)
    lo = first + 3 * S
    iso = datetime.fromtimestamp(lo // S, tz=UTC).isoformat()  # whole seconds: exact in ISO
    lo = (lo // S) * S
    by_seconds = _read(log, ChannelParams(start=str((lo - first) / 1e9), end=str(lo + 2 * S)))
    by_iso = _read(log, ChannelParams(start=iso, end=f"{lo + 2 * S}ns"))
    for role in by_seconds:
        np.testing.assert_array_equal(by_seconds[role][0], by_iso[role][0])
        assert by_iso[role][0][0] >= lo
        assert by_iso[role][0][-1] <= lo + 2 * S


def test_window_outside_the_log_fails_before_reading(logs: dict[str, Path]) -> None:
    with pytest.raises(ConfigError, match=r"after the log's end: its messages span 0 to 1\d\.\d{3} s"):
        readers.read_log(logs["bag"], ChannelParams(start="500"))


def test_mcap_fast_path_skips_the_chunks_outside(logs: dict[str, Path], monkeypatch) -> None:
    from vsfs_cli.readers.fast import mcap_records

    seen: list[int] = []
    real = mcap_records._Reader._chunk_data

    def counting(self, content):
        seen.append(len(content))
        return real(self, content)

    monkeypatch.setattr(mcap_records._Reader, "_chunk_data", counting)
    _read(logs["mcap"], ChannelParams())
    every = len(seen)
    seen.clear()
    _read(logs["mcap"], ChannelParams(start="6", end="7.5"))  # 1.5 s of ~15.5 s
    assert every >= 8, "the test log should have many chunks"
    assert 1 <= len(seen) <= 0.1 * every + 2


def test_rosbag1_fast_path_reads_only_the_chunks_inside(logs: dict[str, Path], monkeypatch) -> None:
    from vsfs_cli.readers.fast import rosbag1_fast

    seen: list[int] = []
    real = rosbag1_fast._groups

    def counting(reader, positions):
        seen.append(len(positions))
        return real(reader, positions)

    monkeypatch.setattr(rosbag1_fast, "_groups", counting)
    _read(logs["bag"], ChannelParams())
    every = sum(seen)
    seen.clear()
    _read(logs["bag"], ChannelParams(start="6", end="7.5"))
    assert every >= 8, "the test bag should have many chunks"
    assert 1 <= sum(seen) <= 0.1 * every + 2


def test_rosbag2_fast_path_fetches_only_the_rows_inside(logs: dict[str, Path], monkeypatch) -> None:
    from vsfs_cli.readers.fast import rosbag2_sqlite

    rows: list[int] = []
    real = rosbag2_sqlite.fastcdr.decode_batch

    def counting(msgtype, batch, *args):
        rows.append(len(batch[1]))
        return real(msgtype, batch, *args)

    monkeypatch.setattr(rosbag2_sqlite.fastcdr, "decode_batch", counting)
    _read(logs["rosbag2-sqlite3"], ChannelParams())
    every = sum(rows)
    rows.clear()
    _read(logs["rosbag2-sqlite3"], ChannelParams(start="6", end="7.5"))
    assert 0.08 * every <= sum(rows) <= 0.11 * every


def test_salvaged_mcap_reads_a_window_too(logs: dict[str, Path], tmp_path: Path) -> None:
    """A recording cut off mid-write has no index: it is walked as far as it goes, then cut."""
    data = logs["mcap"].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.7)])
    raw = readers.read_log(cut, ChannelParams(start="2", end="5"))
    assert raw.salvage is not None
    first = _first_message(logs["mcap"])
    for ch in raw.channels.values():
        assert ch.log_ns.min() >= first + 2 * S
        assert ch.log_ns.max() <= first + 5 * S
        assert len(ch) > 1000


def test_salvaged_bag_reads_a_window_too(logs: dict[str, Path], tmp_path: Path) -> None:
    data = logs["bag"].read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: int(len(data) * 0.7)])
    raw = readers.read_log(cut, ChannelParams(start="2", end="5"))
    assert raw.salvage is not None
    first = _first_message(logs["bag"])
    for ch in raw.channels.values():
        assert ch.log_ns.min() >= first + 2 * S
        assert ch.log_ns.max() <= first + 5 * S
        assert len(ch) > 1000
