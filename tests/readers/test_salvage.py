"""Recordings cut off mid-write (issue 16): one simulated walk per format, cut at many sizes.

Every cut is analysed through the CLI. It must exit 0 when at least tau1 (1 s) of all channels
remains, else 3 with one line; leave the input as it was and no temporary file; and give the uncut
analysis' slip CSV rows over the salvaged span, except within LONGEST_NON_CAUSAL_S of its end.
The default run takes a few cuts per format; `-m slow` the full sweep of 20 from 5 % to 99 %.
"""

from __future__ import annotations

import hashlib
import re
import shutil
import struct
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from vsfs_cli.batch.check import Rules, evaluate, parse_rules
from vsfs_cli.batch.tasks import TaskOutcome, ok_row
from vsfs_cli.cli.app import app
from vsfs_cli.errors import ConfigError, InputError
from vsfs_cli.model.params import ChannelParams, DetectParams, FilterParams
from vsfs_cli.readers import inspect
from vsfs_cli.sim.gait import GaitSpec, InjectedSlip
from vsfs_cli.writers import output_stem

runner = CliRunner()

# The pipeline's non-causal windows: the walking line is a centred moving average (half its window
# looks ahead), contact debounce and the minimum slip duration decide a run from the rows after its
# start. The longest of them bounds how far before the end a cut can change a row.
LONGEST_NON_CAUSAL_S = max(
    FilterParams().walking_line_window / 2, DetectParams().contact_debounce, DetectParams().min_slip_duration
)
MIN_SPAN_S = FilterParams().tau1  # what a salvaged log needs of all channels together

FULL = tuple(float(x) for x in np.linspace(0.05, 0.99, 20))
QUICK = (FULL[0], FULL[6], FULL[13], FULL[19])  # too short, early, late, nearly whole
FORMATS = ["mcap", "bag", "rosbag2-sqlite3"]

# The bias lock looks ahead through the standing start; standing 0.6 s (0.5 s are needed) puts its
# decision inside the first second, so every cut that is analysed keeps the uncut bias (asserted).
SPEC = GaitSpec(stand_start=0.6, seed=16, slips=(InjectedSlip("left", 3.0, 0.2, 40.0, 0.0),))


@pytest.fixture(scope="module")
def walks(walk_logs, tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, pd.DataFrame, dict]]:
    """format -> (the uncut log, its slip CSV as text cells, its summary). The logs are the session's
    (tests/conftest.py): every cut is a copy."""
    import json

    root = tmp_path_factory.mktemp("walks")
    out = {}
    for fmt, log in walk_logs(SPEC).logs(FORMATS).items():
        res = runner.invoke(app, ["analyze", str(log), "--out", str(root / f"out_{fmt}"), "--format", "csv"])
        assert res.exit_code == 0, res.output
        stem = output_stem(log)
        csv = pd.read_csv(root / f"out_{fmt}" / f"{stem}.slip.csv", dtype=str)
        summary = json.loads((root / f"out_{fmt}" / f"{stem}.summary.json").read_text())
        assert summary["salvage"] is None
        out[fmt] = (log, csv, summary)
    return out


def cut_copy(log: Path, fraction: float, dest: Path) -> Path:
    """A copy of `log` cut to `fraction` of its size; a ROS 2 bag: its storage file cut and its
    metadata.yaml gone (the recorder killed before closing)."""
    if log.is_dir():
        shutil.copytree(log, dest)
        (dest / "metadata.yaml").unlink()
        target = next(dest.glob("*.db3"))
        data = target.read_bytes()
        target.write_bytes(data[: int(len(data) * fraction)])
        return dest
    data = log.read_bytes()
    dest.write_bytes(data[: int(len(data) * fraction)])
    return dest


def digest(path: Path) -> str:
    files = sorted(path.rglob("*")) if path.is_dir() else [path]
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode() + f.read_bytes())
    return h.hexdigest()


def common_span_s(log: Path) -> float:
    """The span all mapped channels share, from the reader's inventory (0 if nothing is readable)."""
    try:
        found = inspect(log, ChannelParams())
    except InputError:
        return 0.0
    mapped = [t for t in found.topics if t.role and t.count]
    if len(mapped) < 4:
        return 0.0
    return (min(t.end_ns for t in mapped) - max(t.start_ns for t in mapped)) / 1e9


def check_cut(walks: dict, fmt: str, fraction: float, tmp_path: Path) -> None:
    import json

    log, uncut, summary0 = walks[fmt]
    suffix = "" if log.is_dir() else log.suffix
    cut = cut_copy(log, fraction, tmp_path / f"cut{suffix}")
    before = digest(cut)
    span = common_span_s(cut)
    out = tmp_path / "out"
    # the robot's parameters as flags: the MCAP's metadata record, written last, is cut off
    robot = ["--mass", str(SPEC.mass), "--com-height", str(SPEC.com_height)]
    res = runner.invoke(app, ["analyze", str(cut), "--out", str(out), "--format", "csv", *robot])
    assert digest(cut) == before  # nothing written into the input
    leftovers = [p for p in tmp_path.rglob("*") if p.name.startswith(".") or p.name.endswith(".tmp")]
    assert leftovers == []
    if span < MIN_SPAN_S:
        assert res.exit_code == 3, (fraction, span, res.output)
        assert len(res.stderr.strip().splitlines()) == 1, res.stderr
        return
    assert res.exit_code == 0, (fraction, span, res.output)
    stem = output_stem(cut)
    summary = json.loads((out / f"{stem}.summary.json").read_text())
    salvage = summary["salvage"]
    assert salvage is not None
    assert 0 < salvage["bytes_read"] <= salvage["bytes_present"]
    assert salvage["messages"] > 0
    assert salvage["last_good_stamp_ns"] > 0
    assert any("salvaged" in w for w in summary["warnings"])
    assert summary["bias"] == summary0["bias"]
    rows = pd.read_csv(out / f"{stem}.slip.csv", dtype=str)
    stamps = rows["stamp_ns"].astype(np.int64)
    assert stamps.iloc[0] == int(uncut["stamp_ns"].iloc[0])  # the same grid from the same start
    last_trusted = int(stamps.iloc[-1]) - round(LONGEST_NON_CAUSAL_S * 1e9)
    mine = rows[stamps <= last_trusted].reset_index(drop=True)
    theirs = uncut[uncut["stamp_ns"].astype(np.int64) <= last_trusted].reset_index(drop=True)
    # every row before the window is compared (none when the span is shorter than the window)
    assert len(mine) == max(0, len(rows) - round(LONGEST_NON_CAUSAL_S / summary["period_s"]))
    pd.testing.assert_frame_equal(mine, theirs)


@pytest.mark.parametrize("fraction", QUICK, ids=lambda f: f"{f:.0%}")
@pytest.mark.parametrize("fmt", list(FORMATS))
def test_cut_recording_quick(walks: dict, fmt: str, fraction: float, tmp_path: Path) -> None:
    check_cut(walks, fmt, fraction, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("fraction", FULL, ids=lambda f: f"{f:.0%}")
@pytest.mark.parametrize("fmt", list(FORMATS))
def test_cut_recording_sweep(walks: dict, fmt: str, fraction: float, tmp_path: Path) -> None:
    check_cut(walks, fmt, fraction, tmp_path)


# --- the cases one by one -------------------------------------------------------------------------


def test_bag_without_index_is_read_whole(walks: dict, tmp_path: Path) -> None:
    """A recorder killed after its last chunk but before the index: index_pos 0 in the bag header."""
    log = walks["bag"][0]
    data = bytearray(log.read_bytes())
    at = data.index(b"index_pos=") + len(b"index_pos=")
    data[at : at + 8] = struct.pack("<Q", 0)
    index = int(struct.unpack_from("<Q", log.read_bytes(), at)[0])
    cut = tmp_path / "noindex.bag"
    cut.write_bytes(bytes(data[:index]))  # every chunk, no index section
    found = inspect(cut, ChannelParams())
    assert found.salvage is not None
    assert found.salvage.reason == "no index"
    whole = inspect(log, ChannelParams())
    assert [(t.topic, t.count, t.start_ns, t.end_ns) for t in found.topics] == [
        (t.topic, t.count, t.start_ns, t.end_ns) for t in whole.topics
    ]
    assert found.salvage.bytes_read == found.salvage.bytes_present == index


def test_a_cut_bag_names_the_cut_record_and_reads_past_its_start(walks: dict, tmp_path: Path) -> None:
    """The reason names where the cut record starts; the readable part, its complete messages
    included, ends after that byte, which the old wording ('cut inside a record at byte X ... the
    readable part ends at byte Y', Y > X) left to look like a contradiction."""
    cut = cut_copy(walks["bag"][0], FULL[13], tmp_path / "cut.bag")
    salvage = inspect(cut, ChannelParams()).salvage
    assert salvage is not None
    found = re.fullmatch(r"cut inside the record that starts at byte (\d+), its complete messages read",
                         salvage.reason)  # fmt: skip
    assert found, salvage.reason
    assert int(found[1]) <= salvage.bytes_read


def test_mcap_cut_chunk_gives_its_complete_records(walks: dict, tmp_path: Path) -> None:
    """Half of a zstd chunk decompresses: more messages than the complete chunks before it hold."""
    log = walks["mcap"][0]
    data = log.read_bytes()
    chunks = _chunk_offsets(data)
    start, length = chunks[1]
    cut = tmp_path / "half.mcap"
    cut.write_bytes(data[: start + 9 + length // 2])
    before = tmp_path / "before.mcap"
    before.write_bytes(data[:start])
    got = inspect(cut, ChannelParams()).salvage
    complete = inspect(before, ChannelParams()).salvage
    assert got is not None
    assert complete is not None
    assert got.messages > complete.messages
    assert got.last_good_ns > complete.last_good_ns
    assert start < got.bytes_read <= len(data[: start + 9 + length // 2])


def _chunk_offsets(data: bytes) -> list[tuple[int, int]]:
    pos, out = 8, []
    while pos + 9 <= len(data):
        op, length = struct.unpack_from("<BQ", data, pos)
        if op == 0x06:
            out.append((pos, length))
        if op == 0x0F:
            break
        pos += 9 + length
    return out


def test_ros2_directory_without_metadata(walks: dict, tmp_path: Path) -> None:
    log = walks["rosbag2-sqlite3"][0]
    bag = tmp_path / "bag"
    shutil.copytree(log, bag)
    (bag / "metadata.yaml").unlink()
    found = inspect(bag, ChannelParams())
    whole = inspect(log, ChannelParams())
    assert found.salvage is not None
    assert found.salvage.reason == "no metadata.yaml"
    assert sorted((t.topic, t.count) for t in found.topics) == sorted(
        (t.topic, t.count) for t in whole.topics
    )
    assert found.salvage.messages == sum(t.count for t in whole.topics)
    res = runner.invoke(app, ["info", str(bag)])
    assert res.exit_code == 0
    assert "salvaged (no metadata.yaml)" in res.stdout


def test_ros2_db3_cut_short_beside_its_metadata(walks: dict, tmp_path: Path) -> None:
    """A bag directory whose metadata.yaml is intact but whose .db3 is cut short (a copy or a transfer
    that stopped): salvaged as without metadata.yaml, not refused as 'not a readable ROS 2 bag'."""
    log = walks["rosbag2-sqlite3"][0]
    bag = tmp_path / "bag"
    shutil.copytree(log, bag)
    db3 = next(bag.glob("*.db3"))
    data = db3.read_bytes()
    db3.write_bytes(data[: int(len(data) * 0.8)])  # sqlite reads rows of a cut at 65-89 %
    found = inspect(bag, ChannelParams())
    assert found.salvage is not None
    assert found.salvage.reason.startswith(f"{db3.name} is cut short: {int(len(data) * 0.8)} of the")
    assert 0 < found.salvage.messages < sum(t.count for t in inspect(log, ChannelParams()).topics)
    res = runner.invoke(app, ["info", str(bag)])
    assert res.exit_code == 0, res.output
    assert "is cut short" in res.stdout


def test_check_rule_allow_salvaged() -> None:
    salvage = {"reason": "no index", "bytes_read": 10, "bytes_present": 20, "messages": 5,
               "last_good_stamp_ns": 7, "last_good_s": 0.0}  # fmt: skip
    row = ok_row("a.bag", {"duration_s": 3.0})
    assert parse_rules({"allow_salvaged": False}) == Rules(allow_salvaged=False)
    with pytest.raises(ConfigError, match="true or false"):
        parse_rules({"allow_salvaged": "no"})
    strict = Rules(allow_salvaged=False)
    failed = evaluate(TaskOutcome(row, extra={"salvage": salvage}), strict)
    assert [v.rule for v in failed.violations] == ["allow_salvaged"]
    assert "10 of 20 bytes" in failed.violations[0].message
    assert evaluate(TaskOutcome(row, extra={"salvage": None}), strict).passed
    assert evaluate(TaskOutcome(row, extra={"salvage": salvage}), Rules()).passed


def test_partial_decompress_stops_at_the_cut() -> None:
    import bz2

    import lz4.frame
    import zstandard

    from vsfs_cli.readers.salvage import partial_decompress

    rng = np.random.default_rng(1)
    data = rng.integers(0, 16, 400_000, dtype=np.uint8).tobytes()
    for name, packed in (("zstd", zstandard.compress(data)), ("lz4", lz4.frame.compress(data)),
                         ("bz2", bz2.compress(data, 1)), ("none", data)):  # fmt: skip
        part = partial_decompress(name, packed[: len(packed) * 3 // 4], len(data))
        assert data.startswith(part.data), name
        assert 0 < len(part.data) < len(data), name
        assert part.bytes_for(len(part.data)) <= len(packed)
        assert partial_decompress(name, packed, 1000).data == data[:1000]  # the limit holds
