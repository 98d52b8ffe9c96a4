"""`<stem>.slip.csv` (one row per grid step) and `<stem>.events.csv` (one row per slip event).

The slip table is formatted by arrow's C++ number formatting, column by column on a thread pool: a
5-minute 1 kHz log (300k rows, 88 MB) takes about 1.2 s of CPU, ~0.6 s wall on 2 cores. Physical
quantities are written at float32 precision (about 7 significant digits, shortest round-trip form);
stamp_ns exactly, time_s in float64.
NaN is written as `nan`.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import IO, Any

import numpy as np

from vsfs_cli.signals import Analysis, Estimate, SlipEvent
from vsfs_cli.writers import OutputJob
from vsfs_cli.writers.atomic import atomic_write

SLIP_SUFFIX = ".slip.csv"
EVENTS_SUFFIX = ".events.csv"
OUTPUTS = (SLIP_SUFFIX, EVENTS_SUFFIX)

SLIP_COLUMNS: tuple[str, ...] = (
    "stamp_ns", "time_s",
    "com_x", "com_y",
    "com_vx", "com_vy", "com_ax", "com_ay",
    "com_offset_x", "com_offset_y",
    "ext_force_x", "ext_force_y",
    "zmp_x", "zmp_y",
    "alpha",
    "contact_left", "contact_right",
    "est_left_x", "est_left_y", "est_right_x", "est_right_y",
    "meas_left_x", "meas_left_y", "meas_right_x", "meas_right_y",
    "slip_left_x", "slip_left_y", "slip_right_x", "slip_right_y",
    "slip_left", "slip_right",
)  # fmt: skip

EVENT_COLUMNS: tuple[str, ...] = (
    "leg", "start_stamp_ns", "end_stamp_ns", "start_s", "end_s", "duration_s", "peak_slip_n",
)  # fmt: skip

_CHUNK_ROWS = 16_384  # rows per formatted chunk (~5 MB of text: stays in cache, and the 2 threads end
# together; 65k-row chunks were ~10 % slower on 300k rows)
_IN_FLIGHT = 8  # chunks formatted ahead of the file write


def write(job: OutputJob) -> list[Path]:
    """The csv format: both tables, named after the log's stem in the output directory."""
    slip = job.out_dir / f"{job.stem}{SLIP_SUFFIX}"
    events = job.out_dir / f"{job.stem}{EVENTS_SUFFIX}"
    write_slip_csv(slip, job.analysis.estimate)
    write_events_csv(events, job.analysis)
    return [slip, events]


def slip_columns(est: Estimate) -> dict[str, np.ndarray]:
    """The slip table as named 1-D arrays, in SLIP_COLUMNS order (floats still float64)."""
    stamp = np.asarray(est.stamp_ns, dtype=np.int64)
    t0 = int(stamp[0]) if len(stamp) else 0
    cols: dict[str, np.ndarray] = {"stamp_ns": stamp, "time_s": (stamp - t0) / 1e9}

    def xy(prefix: str, values: np.ndarray, names: tuple[str, str] = ("x", "y")) -> None:
        values = np.asarray(values, dtype=np.float64)
        cols[f"{prefix}{names[0]}"] = values[:, 0]
        cols[f"{prefix}{names[1]}"] = values[:, 1]

    xy("com_", est.com)
    xy("com_", est.com_vel, ("vx", "vy"))
    xy("com_", est.com_acc, ("ax", "ay"))
    xy("com_offset_", est.com_offset)
    xy("ext_force_", est.ext_force)
    xy("zmp_", est.zmp)
    cols["alpha"] = np.asarray(est.alpha, dtype=np.float64)
    contact = np.asarray(est.contact, dtype=bool)
    cols["contact_left"] = contact[:, 0].astype(np.int8)
    cols["contact_right"] = contact[:, 1].astype(np.int8)
    for kind in ("est", "meas", "slip"):
        for leg in ("left", "right"):
            xy(f"{kind}_{leg}_", getattr(est, f"{kind}_{leg}"))
    slipping = np.asarray(est.slipping, dtype=bool)
    cols["slip_left"] = slipping[:, 0].astype(np.int8)
    cols["slip_right"] = slipping[:, 1].astype(np.int8)
    assert tuple(cols) == SLIP_COLUMNS, "slip_columns out of step with SLIP_COLUMNS"
    return cols


def write_slip_csv(path: Path, est: Estimate) -> Path:
    with atomic_write(path, "wb") as f:
        f.write((",".join(SLIP_COLUMNS) + "\n").encode())
        for part in _format_rows(slip_columns(est)):
            f.write(part)
    return path


def _format_rows(cols: dict[str, np.ndarray]) -> Iterator[Any]:
    """CSV text of the rows (no header), as buffers in row order, chunk by chunk.

    In each chunk every column is cast to text by arrow's C++ formatter (what its CSV writer does
    internally), the columns are joined per row with ",", and a "\n" is appended: the joined string
    array's data buffer is then the chunk's bytes, identical to `pyarrow.csv.write_csv` at 40 % less
    CPU (its row assembly is the slow part). Arrow releases the GIL, so chunks are formatted on a
    thread pool (2 cores); at most a few chunks are in flight, which bounds memory on long logs."""
    import pyarrow as pa  # type: ignore[import-untyped]
    import pyarrow.compute as pc  # type: ignore[import-untyped]

    arrays = []
    for name, values in cols.items():
        if values.dtype.kind == "f" and name != "time_s":
            values = values.astype(np.float32) + np.float32(0.0)  # + 0 turns -0 into 0
        # from the buffer, not pa.array(values), which imports pandas (~0.15 s) to check for it
        values = np.ascontiguousarray(values)
        arrays.append(
            pa.Array.from_buffers(
                pa.from_numpy_dtype(values.dtype), len(values), [None, pa.py_buffer(values)]
            )
        )
    n = len(arrays[0])
    # the separators as string arrays built from buffers: a Python str (or pa.scalar, pa.array) here
    # would make pyarrow import pandas (~0.15 s) to check whether it is a pandas object
    rows_max = min(n, _CHUNK_ROWS)
    empty, comma, newline = (_repeated(text, rows_max) for text in (b"", b",", b"\n"))

    def render(start: int) -> memoryview:
        strings = [pc.cast(a.slice(start, _CHUNK_ROWS), pa.string()) for a in arrays]
        k = len(strings[0])
        rows = pc.binary_join_element_wise(*strings, comma.slice(0, k))
        lines = pc.binary_join_element_wise(rows, empty.slice(0, k), newline.slice(0, k))
        _, offsets, data = lines.buffers()
        first, last = np.frombuffer(offsets, dtype=np.int32)[[lines.offset, lines.offset + len(lines)]]
        return memoryview(data)[int(first) : int(last)]  # keeps the arrow buffer alive

    starts = list(range(0, n, _CHUNK_ROWS))
    if len(starts) <= 1:
        yield from map(render, starts)
        return
    with ThreadPoolExecutor(max_workers=min(2, os.cpu_count() or 1)) as pool:
        pending = [pool.submit(render, s) for s in starts[:_IN_FLIGHT]]
        for s in starts[_IN_FLIGHT:]:
            yield pending.pop(0).result()
            pending.append(pool.submit(render, s))
        for fut in pending:
            yield fut.result()


def _repeated(text: bytes, n: int) -> Any:
    """A pyarrow string array of n copies of text, from its buffers."""
    import pyarrow as pa

    offsets = np.arange(n + 1, dtype=np.int32) * len(text)
    return pa.Array.from_buffers(pa.string(), n, [None, pa.py_buffer(offsets), pa.py_buffer(text * n)])


def write_events_csv(path: Path, analysis: Analysis) -> Path:
    stamps = analysis.estimate.stamp_ns
    t0 = int(stamps[0]) if len(stamps) else 0
    with atomic_write(path) as f:
        write_events(f, analysis.events, t0)
    return path


def write_events(f: IO[str], events: tuple[SlipEvent, ...], t0_ns: int) -> None:
    """Events in time order (then left before right), times relative to t0_ns (the first row)."""
    writer = csv.writer(f, lineterminator="\n")
    writer.writerow(EVENT_COLUMNS)
    for ev in sorted(events, key=lambda e: (e.start_ns, e.leg)):
        writer.writerow(
            [
                ev.leg,
                int(ev.start_ns),
                int(ev.end_ns),
                _seconds(ev.start_ns - t0_ns),
                _seconds(ev.end_ns - t0_ns),
                _seconds(ev.end_ns - ev.start_ns),
                repr(round(float(ev.peak_n), 6)),
            ]
        )


def _seconds(ns: int) -> str:
    return repr(int(ns) / 1e9)
