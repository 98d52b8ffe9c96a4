"""The bytes-read meter behind the progress bar: each format's reader reports what it reads, each
byte once, so a whole read ends at the log's size; during the read the count only grows."""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from vsfs_cli import readers
from vsfs_cli.config.loading import find_config, load_config
from vsfs_cli.model.meter import ReadMeter
from vsfs_cli.readers import metering
from vsfs_cli.sim.logfiles import LOG_FORMATS

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
# sqlite3 reads its pages itself: the payloads fetched stand for them, short of the page overhead
SQLITE = {"rosbag2-sqlite3", "rosbag2-sqlite3-zstd", "db3"}


class Recording(ReadMeter):
    """A meter that keeps every value `done` took, and whether it was told during the read."""

    def __init__(self) -> None:
        super().__init__()
        self.history: list[int] = []
        self.told_while_reading = True

    def read(self, file: str, start: int, n: int) -> None:
        super().read(file, start, n)
        self._note()

    def add(self, n: float) -> None:
        super().add(n)
        self._note()

    def _note(self) -> None:
        self.history.append(self.done)
        self.told_while_reading &= self.reading


def _read(path: Path) -> Recording:
    meter = Recording()
    channels = load_config(find_config(path, None, None)).channels
    readers.read_log(path, channels, meter)
    assert not meter.reading  # over when read_log returns
    assert meter.told_while_reading
    assert meter.history == sorted(meter.history), "the count went back"
    return meter


def _size(path: Path) -> int:
    """A file's size, or a bag folder's data files' (not its metadata.yaml)."""
    if path.is_file():
        return path.stat().st_size
    return sum(p.stat().st_size for p in path.iterdir() if p.name != "metadata.yaml")


@pytest.mark.parametrize("fmt", sorted(LOG_FORMATS))
def test_every_format_counts_its_bytes(short_walk, fmt) -> None:
    path = short_walk.log(fmt)  # the session's short walk (tests/conftest.py)
    meter = _read(path)
    assert meter.history, f"{fmt}: nothing counted"
    if fmt.endswith("-zstd"):
        # rosbags reads a decompressed copy of the storage: the total is that copy's size
        assert meter.total > _size(path)
    else:
        assert meter.total == _size(path)
    if fmt in SQLITE:
        assert 0.5 * meter.total < meter.done <= meter.total, (fmt, meter.done, meter.total)
    else:
        assert meter.done == meter.total, (fmt, meter.done, meter.total)
        # each byte once: the spans read are the data files, whole, without a gap or a double
        files = [path] if path.is_file() else [p for p in path.iterdir() if p.name != "metadata.yaml"]
        if fmt.endswith("-zstd"):  # the decompressed copy, wherever rosbags put it
            assert list(meter._spans.values()) == [[0, meter.total]], fmt
        else:
            assert meter._spans == {str(p.resolve()): [0, p.stat().st_size] for p in files}, fmt
        assert meter._covered == meter.total, fmt


@pytest.mark.parametrize(
    "name",
    ["slow_gait_slips.mcap", "slow_gait_slips.bag", "slow_gait_slips.csv", "tf_feet.mcap", "gap_gait.mcap",
     "short_gait_ros2_mcap", "short_gait_ros2_sqlite3"],
)  # fmt: skip
def test_sample_logs_count_their_bytes(name) -> None:
    meter = _read(SAMPLES / name)
    if name.endswith("sqlite3"):
        assert 0.5 * meter.total < meter.done <= meter.total
    else:
        assert meter.done == meter.total > 0


def test_each_byte_counts_once() -> None:
    rng = random.Random(5)
    for _ in range(500):
        meter = ReadMeter(total=10**6)
        seen: dict[str, set[int]] = {"a": set(), "b": set()}
        for _ in range(rng.randint(1, 12)):
            file, start, n = rng.choice("ab"), rng.randint(0, 60), rng.randint(0, 15)
            meter.read(file, start, n)
            seen[file] |= set(range(start, start + n))
            assert meter.done == len(seen["a"]) + len(seen["b"])
    meter = ReadMeter(total=10)
    meter.read("a", 0, 8)
    meter.add(5)
    assert meter.done == 10  # bytes' worth beyond the total is not shown as more than all of it


def test_without_a_meter_files_are_plain(tmp_path) -> None:
    f = tmp_path / "x"
    f.write_bytes(b"abc")
    with metering.open_read(f) as plain:
        assert type(plain.raw) is not metering._CountingFile  # type: ignore[attr-defined]
        assert plain.read() == b"abc"
    metering.count(10)  # no meter: nothing to count into, no error
    assert metering.opened_by_us(f) is f
    meter = ReadMeter()
    with metering.metered(meter, f):
        with metering.open_read(f) as counted:
            assert counted.read(2) == b"ab"
            assert counted.read() == b"c"
        assert metering.opened_by_us(f).read_bytes() == b"abc"  # a Path, counted when opened "rb"
    assert (meter.total, meter.done) == (3, 3)


class Phases(ReadMeter):
    """A meter that keeps each pass over messages it was told of, with where its count ended."""

    def __init__(self) -> None:
        super().__init__()
        self.passes: list[tuple[str, int, int]] = []

    def begin(self, phase: str, total: int) -> None:
        self._close()
        super().begin(phase, total)

    def _close(self) -> None:
        if self.phase:
            self.passes.append((self.phase, self.phase_done, self.phase_total))


def test_tf_is_read_in_the_one_pass_over_the_bytes(tf_walk) -> None:
    """TF decodes in the chunk walk that reads the IMU and the wrenches: the bytes reach the file's
    size and no second pass over the TF messages is begun (the bar would stop at 100 % for it)."""
    path = tf_walk.log("mcap")  # the session's TF walk (tests/conftest.py)
    meter = Phases()
    raw = readers.read_log(path, load_config(find_config(path, None, None)).channels, meter)
    meter._close()
    assert raw.transforms is not None
    assert len(raw.transforms)
    assert meter.passes == []
    assert meter.done == meter.total == path.stat().st_size


def test_passes_over_the_tf_messages_are_counted(tf_walk, monkeypatch) -> None:
    """TF the fast path declines (here: every schema taken as non-standard) is read once more by
    mcap's reader and decoded by the generic decoder: both passes count every TF message, so the bar
    goes on moving while they run."""
    from mcap.reader import make_reader

    monkeypatch.setattr("vsfs_cli.readers.mcap_reader.standard_tf", lambda *_a: False)
    monkeypatch.setattr("vsfs_cli.readers.channels.standard_tf", lambda *_a: False)
    path = tf_walk.log("mcap")  # the session's TF walk (tests/conftest.py)
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    assert summary.statistics is not None
    counts = summary.statistics.channel_message_counts
    n = {ch.topic: counts[cid] for cid, ch in summary.channels.items()}
    meter = Phases()
    readers.read_log(path, load_config(find_config(path, None, None)).channels, meter)
    meter._close()
    tf_topics = sorted(t for t in n if t.startswith("/tf"))
    on_tf = sum(n[t] for t in tf_topics)
    assert (f"reading {', '.join(tf_topics)}", on_tf, on_tf) in meter.passes
    assert ("decoding /tf", n["/tf"], n["/tf"]) in meter.passes
    assert meter.done == meter.total  # and the bytes were all read first
