"""The bad-input corpus: damaged, partial and hostile logs and configs, each with the outcome it expects.

    python tests/badinput/make_corpus.py DIR     # write every case into DIR and print the table

The tests build the corpus once per session in a temporary directory (`conftest.py`); nothing large is
committed. Every case is built from one short simulated walk (about 3.5 s, MCAP and CSV), so the
damaged files look exactly like real recordings up to the damage.

A case expects an exit code of `vsfs analyze`, a substring of its stderr (the error line, or a warning
when the log is partly usable) and whether the outputs are written. Decisions (see README, "Bad input"):
- a truncated MCAP or one without summary (power loss): the readable prefix is analysed, exit 0, warning;
- a corrupted chunk (CRC or compression), a chunk claiming an absurd size: exit 3, nothing written;
- NaN runs: the rows become gaps, the rest is analysed in segments, exit 0, warning;
- absurd values (|force| > 1e6 N, |acc| > 1e5 m/s², |ZMP| > 1e5 m): treated as missing, like NaN, with
  a warning naming the channel, the count and the worst value; a channel with nothing left is exit 3;
- a NaN quaternion: the orientation is interpolated from neighbours (or ignored if never valid), warning;
- a log shorter than tau1 (1 s): analysed, with a warning that the offset filter has not settled.
"""

from __future__ import annotations

import dataclasses
import os
import struct
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

MCAP_MAGIC = b"\x89MCAP0\r\n"
OP_CHUNK, OP_DATA_END = 0x06, 0x0F


@dataclass(frozen=True)
class Case:
    """One corpus entry. `build(dir, base)` writes the input and returns the path to analyse."""

    name: str
    build: Callable[[Path, Base], Path]
    exit_code: int
    stderr: str  # a substring of stderr (case-insensitive)
    outputs: bool  # are the outputs (slip.csv, events.csv, summary.json) written?
    config: str | None = None  # vsfs.toml text written into the case's directory
    xfail: str | None = None  # reason, for cases whose reader has not landed yet


@dataclass(frozen=True)
class Base:
    """The healthy logs every case derives from (in `dir`)."""

    dir: Path
    mcap: Path
    csv: Path

    def sim(self, **changes: object) -> object:
        return _simulation(**changes)


# --- healthy logs ---------------------------------------------------------------------------------

_SPEC = {"steps": 1, "stand_start": 1.2, "stand_end": 0.5, "seed": 7}
_SIM_CACHE: dict[tuple[tuple[str, object], ...], object] = {}


def _simulation(**changes: object) -> object:
    from vsfs_cli.sim.gait import GaitSpec
    from vsfs_cli.sim.lipm import simulate

    key = tuple(sorted({**_SPEC, **changes}.items()))
    if key not in _SIM_CACHE:
        _SIM_CACHE[key] = simulate(GaitSpec(**{**_SPEC, **changes}))  # type: ignore[arg-type]
    return _SIM_CACHE[key]


def write_mcap(sim: object, path: Path, chunk_size: int = 256 * 1024) -> Path:
    """The simulator's MCAP writer, with small chunks so that a file has several."""
    from mcap import writer as mcap_writer

    from vsfs_cli.sim import logfiles as simlogs

    original = mcap_writer.Writer.__init__

    def small_chunks(self: object, *args: object, **kw: object) -> None:
        kw.setdefault("chunk_size", chunk_size)
        original(self, *args, **kw)  # type: ignore[arg-type]

    mcap_writer.Writer.__init__ = small_chunks  # type: ignore[method-assign]
    try:
        simlogs._write_mcap(sim, path)  # type: ignore[arg-type]
    finally:
        mcap_writer.Writer.__init__ = original  # type: ignore[method-assign]
    return path


def write_csv(sim: object, path: Path) -> Path:
    from vsfs_cli.sim import logfiles as simlogs

    simlogs._write_csv(sim, path)  # type: ignore[arg-type]
    return path


def make_base(directory: Path) -> Base:
    directory.mkdir(parents=True, exist_ok=True)
    sim = _simulation()
    return Base(
        directory, write_mcap(sim, directory / "healthy.mcap"), write_csv(sim, directory / "healthy.csv")
    )


def with_channels(sim: object, drop: tuple[str, ...] = (), **fields: Callable[[dict], dict]) -> object:
    """The simulation without some roles, and with some channels' fields changed."""
    channels = {}
    for role, ch in sim.channels.items():  # type: ignore[attr-defined]
        if role in drop:
            continue
        if role in fields:
            ch = dataclasses.replace(ch, fields=fields[role](dict(ch.fields)))
        channels[role] = ch
    return dataclasses.replace(sim, channels=channels)  # type: ignore[type-var]


# --- MCAP surgery ---------------------------------------------------------------------------------


def mcap_records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, total length) of every top-level record, until the data stops making sense."""
    out, pos = [], len(MCAP_MAGIC)
    while pos + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        if pos + 9 + length > len(data):
            break
        out.append((pos, opcode, 9 + length))
        pos += 9 + length
    return out


def chunks(data: bytes) -> list[tuple[int, int]]:
    return [(off, n) for off, op, n in mcap_records(data) if op == OP_CHUNK]


def _bytes(name: str, data: bytes) -> Callable[[Path, Base], Path]:
    def build(d: Path, base: Base) -> Path:
        path = d / name
        path.write_bytes(data)
        return path

    return build


def _random(name: str, n: int = 4096, seed: int = 1) -> Callable[[Path, Base], Path]:
    return _bytes(name, np.random.default_rng(seed).bytes(n))


def _mcap_truncated_in_chunk(d: Path, base: Base) -> Path:
    data = base.mcap.read_bytes()
    off, n = chunks(data)[-1]  # the last chunk: the ones before and half of it are readable
    path = d / "truncated_in_chunk.mcap"
    path.write_bytes(data[: off + n // 2])
    return path


def _mcap_truncated_early(d: Path, base: Base) -> Path:
    data = base.mcap.read_bytes()
    off, n = chunks(data)[1]  # the second chunk: less than a second of all channels is readable
    path = d / "truncated_early.mcap"
    path.write_bytes(data[: off + n // 2])
    return path


def _mcap_no_summary(d: Path, base: Base) -> Path:
    data = base.mcap.read_bytes()
    end = next(off for off, op, _ in mcap_records(data) if op == OP_DATA_END)
    path = d / "no_summary.mcap"
    path.write_bytes(data[:end])  # every chunk, then nothing: the recorder lost power
    return path


def _mcap_chunk_patch(
    name: str, patch: Callable[[bytearray, int, int], None]
) -> Callable[[Path, Base], Path]:
    def build(d: Path, base: Base) -> Path:
        data = bytearray(base.mcap.read_bytes())
        off, n = chunks(bytes(data))[1]
        patch(data, off, n)
        path = d / name
        path.write_bytes(bytes(data))
        return path

    return build


def _bad_crc(data: bytearray, off: int, n: int) -> None:
    crc_at = off + 9 + 24  # opcode, length; start, end, uncompressed_size; then the CRC
    (crc,) = struct.unpack_from("<I", data, crc_at)
    struct.pack_into("<I", data, crc_at, crc ^ 0xDEADBEEF)


def _bad_compression(data: bytearray, off: int, n: int) -> None:
    body = off + 9 + 28
    (clen,) = struct.unpack_from("<I", data, off + 9 + 24 + 4)
    start = body + clen + 8  # after the compression name and the records length
    for k in range(start + 16, start + 64):  # garble the zstd frame just after its header
        data[k] ^= 0x5A


def _absurd_size(data: bytearray, off: int, n: int) -> None:
    struct.pack_into("<Q", data, off + 9 + 16, 1 << 50)  # claims 1 PiB uncompressed


def _mcap_of(name: str, make: Callable[[Base], object]) -> Callable[[Path, Base], Path]:
    def build(d: Path, base: Base) -> Path:
        return write_mcap(make(base), d / name)

    return build


def _csv_of(name: str, make: Callable[[Base], object]) -> Callable[[Path, Base], Path]:
    def build(d: Path, base: Base) -> Path:
        return write_csv(make(base), d / name)

    return build


def _nan_run(key: str, a: int, b: int, value: float = np.nan) -> Callable[[dict], dict]:
    def change(fields: dict) -> dict:
        col = np.array(fields[key], dtype=float)
        col[a:b] = value
        return {**fields, key: col}

    return change


def _all(keys: tuple[str, ...], value: float) -> Callable[[dict], dict]:
    def change(fields: dict) -> dict:
        return {**fields, **{k: np.full(len(fields[k]), value) for k in keys}}

    return change


def _empty_topics(d: Path, base: Base) -> Path:
    """The four topics registered (schemas and channels) but the recorder wrote no message."""
    sim = base.sim()
    empty = {
        r: dataclasses.replace(ch, header_ns=ch.header_ns[:0], log_ns=ch.log_ns[:0],
                               fields={k: v[:0] for k, v in ch.fields.items()})
        for r, ch in sim.channels.items()  # type: ignore[attr-defined]
    }  # fmt: skip
    return write_mcap(dataclasses.replace(sim, channels=empty), d / "empty_topics.mcap")  # type: ignore[type-var]


def _csv_text(name: str, edit: Callable[[list[str]], list[str]]) -> Callable[[Path, Base], Path]:
    def build(d: Path, base: Base) -> Path:
        lines = base.csv.read_text().splitlines()
        path = d / name
        path.write_text("\n".join(edit(lines)) + "\n")
        return path

    return build


def _csv_bytes(name: str, edit: Callable[[bytes], bytes]) -> Callable[[Path, Base], Path]:
    def build(d: Path, base: Base) -> Path:
        path = d / name
        path.write_bytes(edit(base.csv.read_bytes()))
        return path

    return build


def _row_edit(data: bytes, row: int, first_cell: bytes) -> bytes:
    """Replace the first cell of a data row."""
    lines = data.split(b"\n")
    cells = lines[row].split(b",")
    lines[row] = b",".join([first_cell, *cells[1:]])
    return b"\n".join(lines)


def _drop_columns(*names: str) -> Callable[[list[str]], list[str]]:
    def edit(lines: list[str]) -> list[str]:
        header = lines[0].split(",")
        keep = [i for i, h in enumerate(header) if h not in names]
        return [",".join(row.split(",")[i] for i in keep) for row in lines]

    return edit


def _text_cell(lines: list[str]) -> list[str]:
    row = lines[500].split(",")
    row[9] = "FAULT"  # left_fy: a status word where a number belongs
    return [*lines[:500], ",".join(row), *lines[501:]]


def _shuffled_time(lines: list[str]) -> list[str]:
    body = lines[1:]
    return [lines[0], *body[1500:], *body[:1500]]  # two halves swapped: time jumps back once


def _ros1_bag(d: Path, base: Base, truncate: bool = True) -> Path:
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    from vsfs_cli.sim import rosmsgs

    store = get_typestore(Stores.ROS1_NOETIC)
    path = d / "truncated.bag"
    with Writer(path) as w:
        conns: dict[str, object] = {}
        for topic, msgtype, log_ns, msg in rosmsgs.ros_messages(base.sim(), store):  # type: ignore[arg-type]
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=store)
            w.write(conns[topic], log_ns, store.serialize_ros1(msg, msgtype))  # type: ignore[arg-type]
    if truncate:
        data = path.read_bytes()
        path.write_bytes(data[: len(data) * 2 // 3])
    return path


def _ros2_bag(d: Path, base: Base, remove: str, name: str = "") -> Path:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from vsfs_cli.sim import rosmsgs

    store = get_typestore(Stores.ROS2_HUMBLE)
    path = d / (name or ("ros2_no_metadata" if remove == "metadata.yaml" else "ros2_no_db3"))
    with Writer(path, version=8, storage_plugin=StoragePlugin.SQLITE3) as w:
        conns: dict[str, object] = {}
        for topic, msgtype, log_ns, msg in rosmsgs.ros_messages(base.sim(), store):  # type: ignore[arg-type]
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=store)
            w.write(conns[topic], log_ns, bytes(store.serialize_cdr(msg, msgtype)))  # type: ignore[arg-type]
    for f in path.iterdir():
        if f.name.endswith(remove):
            f.unlink()
    return path


def _with_config(name: str) -> Callable[[Path, Base], Path]:
    def build(d: Path, base: Base) -> Path:
        path = d / name
        path.write_bytes(base.mcap.read_bytes())
        return path

    return build


_ABSURD = 1e12
CASES: tuple[Case, ...] = (
    # files that are not logs at all
    Case("empty.mcap", _bytes("empty.mcap", b""), 3, "not an mcap file", False),
    Case("empty.csv", _bytes("empty.csv", b""), 3, "empty.csv: cannot read as csv", False),
    Case("empty.bag", _bytes("empty.bag", b""), 3, "empty.bag", False),
    Case("random.mcap", _random("random.mcap"), 3, "not an mcap file", False),
    Case("random.csv", _random("random.csv"), 3, "random.csv", False),
    Case("random.bag", _random("random.bag"), 3, "ros 1 bag", False),
    Case("magic_only.mcap", _bytes("magic_only.mcap", MCAP_MAGIC), 3, "magic_only.mcap", False),
    # damaged MCAP
    Case("truncated_in_chunk.mcap", _mcap_truncated_in_chunk, 0, "analysing what was read", True),
    Case("truncated_early.mcap", _mcap_truncated_early, 3, "less than tau1", False),
    Case("no_summary.mcap", _mcap_no_summary, 0, "no summary section", True),
    Case("bad_crc.mcap", _mcap_chunk_patch("bad_crc.mcap", _bad_crc), 3, "crc", False),
    Case(
        "bad_compression.mcap",
        _mcap_chunk_patch("bad_compression.mcap", _bad_compression),
        3,
        "damaged",
        False,
    ),
    Case(
        "absurd_chunk_size.mcap",
        _mcap_chunk_patch("absurd_chunk_size.mcap", _absurd_size),
        3,
        "uncompressed",
        False,
    ),
    # ROS bags (reader: issue 3)
    # ROS bags cut off mid-write are salvaged (issue 16)
    Case("truncated.bag", _ros1_bag, 0, "no usable index", True),
    Case("ros2_no_metadata", lambda d, b: _ros2_bag(d, b, "metadata.yaml"), 0, "storage files alone", True),
    Case("ros2_no_db3", lambda d, b: _ros2_bag(d, b, ".db3"), 3, ".db3", False),
    # CSV
    Case(
        "missing_columns.csv",
        _csv_text("missing_columns.csv", _drop_columns("right_fz", "zmp_y")),
        3,
        "missing column(s) right_fz, zmp_y",
        False,
    ),
    Case(
        "text_in_numbers.csv",
        _csv_text("text_in_numbers.csv", _text_cell),
        3,
        "'FAULT' is not a number",
        False,
    ),
    Case(
        "ns_in_time_s.csv",
        _csv_text("ns_in_time_s.csv", lambda lines: [lines[0].replace("stamp_ns", "time_s"), *lines[1:]]),
        3,
        "nanosecond stamps belong in a stamp_ns column",
        False,
    ),
    Case(
        "truncated.csv",
        _csv_bytes("truncated.csv", lambda data: data[: len(data) // 2 + 7]),
        0,
        "samples with nan/inf treated as missing",
        True,
    ),
    Case(
        "unclosed_quote.csv",
        _csv_bytes("unclosed_quote.csv", lambda d: _row_edit(d, 40, b'"1.0')),
        3,
        "eof inside string",
        False,
    ),
    Case(
        "bad_utf8_row.csv",
        _csv_bytes("bad_utf8_row.csv", lambda d: _row_edit(d, 2000, b"\xff\xfe")),
        3,
        "not utf-8",
        False,
    ),
    Case("time_backwards.csv", _csv_text("time_backwards.csv", _shuffled_time), 0, "out of order", True),
    Case(
        "single_row.csv",
        _csv_text("single_row.csv", lambda lines: lines[:2]),
        3,
        "1 usable samples; a channel needs at least 2 finite samples: check the channel, or analyse a longer",
        False,
    ),
    Case(
        "header_only.csv", _csv_text("header_only.csv", lambda lines: lines[:1]), 3, "0 usable samples", False
    ),
    Case(
        "nan_run.csv",
        _csv_of("nan_run.csv", lambda b: with_channels(b.sim(), left=_nan_run("fx", 1500, 1800))),
        0,
        "nan/inf treated as missing",
        True,
    ),
    # channels missing, empty, absurd, short
    Case(
        "no_right_foot.mcap",
        _mcap_of("no_right_foot.mcap", lambda b: with_channels(b.sim(), ("right",))),
        3,
        "right",
        False,
    ),
    Case(
        "imu_only.mcap",
        _mcap_of("imu_only.mcap", lambda b: with_channels(b.sim(), ("left", "right", "zmp"))),
        3,
        "left",
        False,
    ),
    Case("empty_topics.mcap", _empty_topics, 3, "no messages", False),
    Case(
        "absurd_force.mcap",
        _mcap_of(
            "absurd_force.mcap", lambda b: with_channels(b.sim(), left=_nan_run("fz", 2000, 2003, _ABSURD))
        ),
        0,
        "left (/left_foot/wrench): 3 samples with |value| above",
        True,
    ),
    Case(
        "absurd_force_all.mcap",
        _mcap_of("absurd_force_all.mcap", lambda b: with_channels(b.sim(), right=_all(("fx",), _ABSURD))),
        3,
        "right (/right_foot/wrench) has 0 usable samples",
        False,
    ),
    Case(
        "nan_quaternion.mcap",
        _mcap_of("nan_quaternion.mcap", lambda b: with_channels(b.sim(), imu=_nan_run("qw", 1000, 1200))),
        0,
        "without valid orientation",
        True,
    ),
    Case(
        "nan_quaternion_all.mcap",
        _mcap_of("nan_quaternion_all.mcap", lambda b: with_channels(b.sim(), imu=_all(("qw",), np.nan))),
        0,
        "no valid orientation",
        True,
    ),
    Case("short_0.5s.mcap", _mcap_of("short_0.5s.mcap", lambda b: _short(b, 0.5)), 0, "shorter than", True),
    Case("short_5ms.csv", _csv_of("short_5ms.csv", lambda b: _short(b, 0.005)), 3, "need at least", False),
    # configuration
    Case(
        "config_unknown_key",
        _with_config("log.mcap"),
        2,
        "unknown key 'mas'",
        False,
        config="[robot]\nmas = 40\ncom_height = 0.8\n",
    ),
    Case(
        "config_wrong_type",
        _with_config("log.mcap"),
        2,
        "[robot] mass = '40': must be a number",
        False,
        config='[robot]\nmass = "40"\ncom_height = 0.8\n',
    ),
    Case(
        "config_negative_mass",
        _with_config("log.mcap"),
        2,
        "must be greater than 0",
        False,
        config="[robot]\nmass = -40\ncom_height = 0.8\n",
    ),
    Case("config_bad_toml", _with_config("log.mcap"), 2, "invalid toml", False, config="[robot\nmass = 4\n"),
    Case(
        "config_unknown_section",
        _with_config("log.mcap"),
        2,
        "unknown section [robt]",
        False,
        config="[robt]\nmass = 4\n",
    ),
)


def _short(base: Base, seconds: float) -> object:
    """The first `seconds` of the walk."""
    sim = base.sim()
    t0 = min(int(ch.header_ns[0]) for ch in sim.channels.values())  # type: ignore[attr-defined]
    cut = {}
    for role, ch in sim.channels.items():  # type: ignore[attr-defined]
        keep = ch.header_ns < t0 + round(seconds * 1e9)
        cut[role] = dataclasses.replace(ch, header_ns=ch.header_ns[keep], log_ns=ch.log_ns[keep],
                                        fields={k: v[keep] for k, v in ch.fields.items()})  # fmt: skip
    return dataclasses.replace(sim, channels=cut)  # type: ignore[type-var]


ROBOT_TOML = "[robot]\nmass = 114.0\ncom_height = 0.8\n"


def build_case(case: Case, root: Path, base: Base) -> Path:
    """Write one case into root/<name>/ (with its vsfs.toml) and return the log path."""
    d = root / case.name.replace("/", "_")
    d.mkdir(parents=True, exist_ok=True)
    (d / "vsfs.toml").write_text(case.config if case.config is not None else ROBOT_TOML)
    return case.build(d, base)


def build_corpus(root: Path) -> dict[str, Path]:
    base = make_base(root / "_base")
    return {case.name: build_case(case, root, base) for case in CASES}


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: make_corpus.py DIR", file=sys.stderr)
        return 2
    root = Path(argv[1])
    paths = build_corpus(root)
    print(f"{'case':<28} {'exit':>4}  {'outputs':<7}  stderr contains")
    for case in CASES:
        note = f"   [xfail: {case.xfail}]" if case.xfail else ""
        print(
            f"{case.name:<28} {case.exit_code:>4}  {'yes' if case.outputs else 'no':<7}"
            f"  {case.stderr!r}{note}"
        )
    print(f"\n{len(paths)} cases in {os.fspath(root)}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    raise SystemExit(main(sys.argv))
