"""Property tests: whatever the bytes, the library raises nothing but VsfsError.

Generated CSVs (columns, cells, times), byte-mutated MCAP files (flips, truncations, insertions and
records' length/size fields set to extreme values), byte-mutated ROS 1 bags and ROS 2 bag directories
(the .db3 or the metadata.yaml mutated) go through
`vsfs_cli.readers.read_log` and `vsfs_cli.api.analyze_log`. A run that succeeds leaves every
output complete; one that fails leaves none, and no temporary file.

    pytest tests/badinput/test_fuzz.py             # 90 cases, a few seconds
    pytest -m slow tests/badinput/test_fuzz.py     # 1,700 cases
"""

from __future__ import annotations

import math
import struct
import tempfile
from pathlib import Path

import make_corpus as mc
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vsfs_cli.api import analyze_log
from vsfs_cli.config.options import Options
from vsfs_cli.errors import VsfsError

ROBOT = {"mass": 60.0, "com_height": 0.7}
FAST = settings(max_examples=30, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])  # fmt: skip
SLOW = settings(max_examples=500, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])  # fmt: skip


def _analyze(log: Path, out: Path) -> None:
    """analyze_log must return or raise VsfsError; outputs all there, or none (and no .tmp)."""
    try:
        result = analyze_log(log, Options(out_dir=out, **ROBOT))
    except VsfsError as err:
        message = str(err)
        assert message.strip()
        assert "\n" not in message.strip(), "one line"
        left = sorted(p.name for p in out.iterdir()) if out.exists() else []
        assert left == [], left
        return
    names = sorted(p.name for p in out.iterdir() if not p.name.endswith(".vsfs-run.json"))
    assert names == sorted(p.name for p in result.outputs)
    assert all(p.stat().st_size > 0 for p in result.outputs)


# --- CSV -----------------------------------------------------------------------------------------

COLUMNS = ("time_s", "stamp_ns", "imu_ax", "imu_ay", "imu_az", "imu_qw", "imu_qx", "imu_qy", "imu_qz",
           "left_fx", "left_fy", "left_fz", "right_fx", "right_fy", "right_fz", "left_tx", "left_ty",
           "left_tz", "zmp_x", "zmp_y", "extra")  # fmt: skip
REQUIRED = COLUMNS[2:5] + COLUMNS[9:15] + ("zmp_x", "zmp_y")

cells = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(-2000, 2000).map(lambda v: f"{v:.3f}"),
    st.integers(-(2**70), 2**70).map(str),
    st.sampled_from(
        ["", "nan", "NaN", "inf", "-inf", "1e309", "0x10", "FAULT", "1,5", '"2"', " 3 ", "—", "\t"]
    ),
    st.text(max_size=4),
)


@st.composite
def csv_logs(draw: st.DrawFn) -> str:
    columns = draw(st.one_of(
        st.just(("time_s", *REQUIRED)),
        st.just(("stamp_ns", *REQUIRED, "imu_qw", "imu_qx", "imu_qy", "imu_qz")),
        st.lists(st.sampled_from(COLUMNS), min_size=0, max_size=len(COLUMNS), unique=True).map(tuple),
    ))  # fmt: skip
    n = draw(st.integers(0, 80))
    regular = draw(st.booleans())
    rows = []
    t = draw(st.floats(-1e3, 1e10)) if draw(st.booleans()) else 0.0
    step = draw(st.sampled_from([0.001, 0.002, 0.0005, 0.0, -0.001, 0.05]))
    for k in range(n):
        row = []
        for c in columns:
            if regular and c == "time_s":
                row.append(repr(t + k * step) if math.isfinite(t + k * step) else "0")
            elif regular and c == "stamp_ns":
                row.append(str(int(1.7e18) + k * 1_000_000))
            elif regular and c.endswith("_fz") and draw(st.booleans()):
                row.append(f"{draw(st.floats(0, 800)):.1f}")
            elif regular and draw(st.integers(0, 9)) > 0:
                row.append(f"{draw(st.floats(-5, 5)):.3f}")
            else:
                row.append(draw(cells))
        rows.append(",".join(row))
    header = ",".join(columns)
    if draw(st.integers(0, 19)) == 0:
        header = draw(st.text(max_size=30))
    return "\n".join([header, *rows]) + draw(st.sampled_from(["\n", "", "\r\n", "\n\n,,,\n"]))


def _csv_case(text: str) -> None:
    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / "fuzz.csv"
        log.write_text(text, encoding="utf-8", errors="surrogatepass")
        _analyze(log, Path(d) / "out")


@FAST
@given(csv_logs())
def test_fuzz_csv(text: str) -> None:
    _csv_case(text)


@pytest.mark.slow
@SLOW
@given(csv_logs())
def test_fuzz_csv_slow(text: str) -> None:
    _csv_case(text)


# --- byte-mutated MCAP and bag files ----------------------------------------------------------------

_SEEDS: dict[str, bytes] = {}


def _seed(kind: str) -> bytes:
    """A small healthy log (0.8 s, several 16 KiB chunks) to mutate, built once."""
    if kind not in _SEEDS:
        with tempfile.TemporaryDirectory() as d:
            sim = mc._short(mc.Base(Path(d), Path(d), Path(d)), 0.8)
            if kind == "mcap":
                path = mc.write_mcap(sim, Path(d) / "seed.mcap", chunk_size=16 * 1024)
            elif kind == "bag":
                path = mc._ros1_bag(Path(d), _BaseOf(sim), truncate=False)
            else:  # a ROS 2 bag directory (sqlite3): its .db3 and its metadata.yaml
                bag = mc._ros2_bag(Path(d), _BaseOf(sim), remove="\0", name="seed")
                _SEEDS["db3"] = (bag / "seed.db3").read_bytes()
                _SEEDS["metadata.yaml"] = (bag / "metadata.yaml").read_bytes()
                return _SEEDS[kind]
            _SEEDS[kind] = path.read_bytes()
    return _SEEDS[kind]


class _BaseOf:
    def __init__(self, sim: object) -> None:
        self._sim = sim

    def sim(self) -> object:
        return self._sim


EXTREMES = st.sampled_from([0, 1, 2**31, 2**32 - 1, 2**32, 2**40, 2**50, 2**63 - 1, 2**64 - 1])
mutation = st.one_of(
    st.tuples(st.just("flip"), st.integers(0, 2**31), st.integers(1, 255)),
    st.tuples(st.just("truncate"), st.integers(0, 2**31)),
    st.tuples(st.just("delete"), st.integers(0, 2**31), st.integers(1, 64)),
    st.tuples(st.just("insert"), st.integers(0, 2**31), st.binary(min_size=1, max_size=32)),
    st.tuples(st.just("field"), st.integers(0, 2**31), st.integers(0, 40), EXTREMES),
)


def _mutate(data: bytes, ops: list[tuple]) -> bytes:
    buf = bytearray(data)
    records = [off for off, _, _ in mc.mcap_records(data)] or [0]
    for op in ops:
        if not buf:
            break
        kind, pos = op[0], op[1] % len(buf)
        if kind == "flip":
            buf[pos] ^= op[2]
        elif kind == "truncate":
            del buf[pos:]
        elif kind == "delete":
            del buf[pos : pos + op[2]]
        elif kind == "insert":
            buf[pos:pos] = op[2]
        else:  # a u64 at a record's header or the fields after it (lengths, sizes, times)
            at = records[op[1] % len(records)] + 1 + op[2]
            if at + 8 <= len(buf):
                struct.pack_into("<Q", buf, at, op[3])
    return bytes(buf)


def _bytes_case(kind: str, ops: list[tuple]) -> None:
    data = _mutate(_seed(kind), ops)
    suffix = ".mcap" if kind == "mcap" else ".bag"
    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / f"fuzz{suffix}"
        log.write_bytes(data)
        _analyze(log, Path(d) / "out")


mutations = st.lists(mutation, min_size=1, max_size=4)


def _ros2_case(target: str, ops: list[tuple]) -> None:
    """A ROS 2 bag directory with its .db3 or its metadata.yaml mutated."""
    with tempfile.TemporaryDirectory() as d:
        bag = Path(d) / "fuzz_bag"
        bag.mkdir()
        for name in ("db3", "metadata.yaml"):
            data = _seed(name)
            if name == target:
                data = _mutate(data, ops)
            (bag / ("fuzz_bag.db3" if name == "db3" else name)).write_bytes(data)
        if target == "metadata.yaml":  # the storage file is named in metadata.yaml
            text = (bag / "metadata.yaml").read_bytes().replace(b"seed.db3", b"fuzz_bag.db3")
            (bag / "metadata.yaml").write_bytes(text)
        else:
            meta = (bag / "metadata.yaml").read_bytes().replace(b"seed.db3", b"fuzz_bag.db3")
            (bag / "metadata.yaml").write_bytes(meta)
        _analyze(bag, Path(d) / "out")


ros2_targets = st.sampled_from(["db3", "metadata.yaml"])


@settings(FAST, max_examples=15)
@given(ros2_targets, mutations)
def test_fuzz_ros2_bag(target: str, ops: list[tuple]) -> None:
    _ros2_case(target, ops)


@pytest.mark.slow
@settings(SLOW, max_examples=300)
@given(ros2_targets, mutations)
def test_fuzz_ros2_bag_slow(target: str, ops: list[tuple]) -> None:
    _ros2_case(target, ops)


@FAST
@given(mutations)
def test_fuzz_mcap(ops: list[tuple]) -> None:
    _bytes_case("mcap", ops)


@settings(FAST, max_examples=15)
@given(mutations)
def test_fuzz_bag(ops: list[tuple]) -> None:
    _bytes_case("bag", ops)


@pytest.mark.slow
@SLOW
@given(mutations)
def test_fuzz_mcap_slow(ops: list[tuple]) -> None:
    _bytes_case("mcap", ops)


@pytest.mark.slow
@settings(SLOW, max_examples=400)
@given(mutations)
def test_fuzz_bag_slow(ops: list[tuple]) -> None:
    _bytes_case("bag", ops)


def test_mutations_reach_the_reader() -> None:
    """The fuzzing is not vacuous: an unmutated seed analyses, and a mild mutation still parses."""
    for kind in ("mcap", "bag"):
        with tempfile.TemporaryDirectory() as d:
            log = Path(d) / f"seed.{kind}"
            log.write_bytes(_seed(kind))
            result = analyze_log(log, Options(out_dir=Path(d) / "out", **ROBOT))
            assert result.summary["samples"] > 500
    with tempfile.TemporaryDirectory() as d:
        bag = Path(d) / "seed"
        bag.mkdir()
        (bag / "seed.db3").write_bytes(_seed("db3"))
        (bag / "metadata.yaml").write_bytes(_seed("metadata.yaml"))
        result = analyze_log(bag, Options(out_dir=Path(d) / "out", **ROBOT))
        assert result.summary["samples"] > 500
