"""sensor_msgs/JointState payloads -> `JointStates` (positions per joint name), in batches with numpy.

A robot's driver publishes one layout again and again: the same joint names in the same order, so
the same byte length and the same string bytes, with every stamp and position at a fixed offset
(the idea of readers/fast/tfcdr.py). `decode` groups the payloads by byte length, parses the first
of each group for its layout, checks every other payload of the group carries the same structural
bytes (counts, string lengths, names) and reads the stamps and positions with one strided view.
Payloads that fit no layout (another encapsulation, a cut message, a layout of its own) go through
rosbags' generic decoder, so the result never depends on which path ran (tests compare both).

Wire format: ROS 2 CDR (4-byte encapsulation header, little-endian 0x00 0x01 or big-endian 0x00
0x00, primitives aligned to their size after it, strings with their NUL) or ROS 1 (packed, a Header
with a uint32 seq, strings without the NUL). JointState: header, name[], position[], velocity[],
effort[] (the last three float64 sequences, each may be empty).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsfs_cli.errors import InputError
from vsfs_cli.model.signals import F64, I64, JointStates
from vsfs_cli.readers.fast.fastcdr import Encoding, _rows
from vsfs_cli.readers.fast.tfcdr import open_cursor

MAX_LAYOUTS = 64  # more distinct layouts than this in one log: the rest the generic way


@dataclass(frozen=True)
class Layout:
    """Where one layout's fields lie: names in order; mask: the structural bytes (counts, lengths,
    names), which every payload of the layout repeats."""

    size: int
    names: tuple[str, ...]
    positions: int  # the number of positions (0 or len(names))
    mask: NDArray[np.bool_]
    dtype: np.dtype[np.void]


def parse(payload: bytes, encoding: Encoding) -> Layout | None:
    """The layout of one JointState payload, or None if this module cannot read it."""
    data = bytes(payload)
    try:
        cur = open_cursor(data, encoding)
        if cur is None:
            return None
        if encoding == "ros1":
            cur.u32()  # seq
        e = cur.e
        fields: dict[str, tuple[object, int]] = {}
        fields["sec"] = (e + ("i4" if encoding == "cdr" else "u4"), cur.skip(4, 4))
        fields["nsec"] = (e + "u4", cur.skip(4, 4))
        cur.string()  # frame_id
        n = cur.u32(structural=True)
        if n > len(data):
            return None
        names = tuple(cur.string() for _ in range(n))
        counts = []
        for kind in ("position", "velocity", "effort"):
            k = cur.u32(structural=True)
            if k not in (0, n):
                return None  # a sequence that names a different count: generic
            counts.append(k)
            if k:
                cur.align(8)
                fields[kind] = ((e + "f8", k) if k > 1 else e + "f8", cur.skip(8 * k, 8))
        if cur.pos != len(data):
            return None
    except (ValueError, UnicodeDecodeError, struct.error):
        return None
    dtype = np.dtype({"names": list(fields), "formats": [f for f, _ in fields.values()],
                      "offsets": [o for _, o in fields.values()], "itemsize": len(data)})  # fmt: skip
    return Layout(len(data), names, counts[0], cur.mask, dtype)


def _split(
    buf: NDArray[np.uint8], offs: I64, lens: I64, encoding: Encoding
) -> tuple[list[tuple[Layout, I64]], I64]:
    """Runs of one layout ([(layout, indices)]) and the indices that fit none."""
    runs: list[tuple[Layout, I64]] = []
    left: list[I64] = []
    layouts = 0
    for size in np.unique(lens).tolist():
        idx = np.flatnonzero(lens == size)
        at = offs[idx]
        todo = np.ones(len(idx), dtype=bool)
        while todo.any():
            first = int(np.argmax(todo))
            payload = buf[at[first] : at[first] + size].tobytes()
            layout = parse(payload, encoding) if layouts < MAX_LAYOUTS else None
            if layout is None:
                left.append(idx[first : first + 1] if layouts < MAX_LAYOUTS else idx[todo])
                todo[first if layouts < MAX_LAYOUTS else slice(None)] = False
                continue
            layouts += 1
            match = todo & _same_structure(buf, at, layout, payload)
            runs.append((layout, idx[match]))
            todo &= ~match
    rest = np.sort(np.concatenate(left)) if left else np.empty(0, np.int64)
    return runs, rest


def _same_structure(buf: NDArray[np.uint8], at: I64, layout: Layout, payload: bytes) -> NDArray[np.bool_]:
    """Which payloads starting at `at` carry the structural bytes of `layout` (parsed from `payload`):
    each run of structural bytes compared as one opaque record, in place (no copy of the payloads; the
    names are one such run, a few hundred bytes of a hundred thousand messages)."""
    edges = np.diff(np.concatenate([[0], layout.mask.astype(np.int8), [0]]))
    same = np.ones(len(at), dtype=bool)
    for a, b in zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(), strict=True):
        record = np.dtype((np.void, b - a))
        starts = np.ndarray((len(buf) - (b - a) + 1,), dtype=record, buffer=buf, strides=(1,))
        same &= starts[at + a] == np.void(payload[a:b])
    return same


def _generic(
    decode: Callable[[bytes], Any], payload: bytes, topic: str
) -> tuple[int, list[str], list[float]]:
    from rosbags.serde import SerdeError
    from rosbags.typesys import TypesysError

    try:
        msg = decode(payload)
        s = msg.header.stamp
        nsec = getattr(s, "nanosec", None)
        stamp = int(s.sec) * 1_000_000_000 + int(nsec if nsec is not None else s.nsec)
        names = [str(n) for n in msg.name]
        position = [float(v) for v in msg.position]
    except (SerdeError, TypesysError, ValueError, TypeError, IndexError, KeyError, AttributeError) as err:
        raise InputError(
            f"topic {topic!r}: a sensor_msgs/msg/JointState message cannot be decoded: {err}"
        ) from err
    if position and len(position) != len(names):
        raise InputError(f"topic {topic!r}: a JointState message has {len(names)} names and "
                         f"{len(position)} positions")  # fmt: skip
    return stamp, names, position


def decode(
    payloads: Sequence[bytes | memoryview],
    log_ns: I64,
    encoding: str,
    generic: Callable[[bytes], Any],
    topic: str,
) -> JointStates:
    """The positions of every joint the messages name, message i in row i (NaN where a message does
    not give that joint). `generic`: rosbags' decoder, for the payloads no layout fits."""
    n = len(payloads)
    lens = np.fromiter(map(len, payloads), dtype=np.int64, count=n)
    offs = np.zeros(n, dtype=np.int64)
    np.cumsum(lens[:-1], out=offs[1:])
    buf = np.frombuffer(b"".join(payloads), dtype=np.uint8)
    runs, rest = _split(buf, offs, lens, encoding) if encoding in ("cdr", "ros1") else ([], np.arange(n))  # type: ignore[arg-type]
    columns: dict[str, int] = {}
    for layout, _ in runs:
        for name in layout.names:
            columns.setdefault(name, len(columns))
    extra = [_generic(generic, bytes(payloads[i]), topic) for i in rest.tolist()]
    for _, names, _ in extra:
        for name in names:
            columns.setdefault(name, len(columns))
    stamp = np.zeros(n, dtype=np.int64)
    position = np.full((n, len(columns)), np.nan)
    for layout, idx in runs:
        rows = _layout_rows(buf, offs[idx], layout)
        stamp[idx] = rows["sec"].astype(np.int64) * 1_000_000_000 + rows["nsec"]
        if layout.positions:
            cols = np.array([columns[name] for name in layout.names], dtype=np.int64)
            position[np.ix_(idx, cols)] = rows["position"].reshape(len(idx), -1)
    for i, (s, names, values) in zip(rest.tolist(), extra, strict=True):
        stamp[i] = s
        if values:
            position[i, [columns[name] for name in names]] = values
    stamp = np.where(stamp == 0, log_ns, stamp)  # an unset stamp: the log time stands in
    return JointStates(tuple(columns), stamp, np.asarray(log_ns, dtype=np.int64), position)


def _layout_rows(buf: NDArray[np.uint8], offs: I64, layout: Layout) -> np.ndarray:
    """The structured rows of `layout` at the byte offsets `offs` of `buf`."""
    return _rows(buf, offs, layout.size, layout.dtype)


def select(states: JointStates, names: Sequence[str]) -> JointStates:
    """Only the columns of `names` (those the URDF's needed chains move), in that order."""
    column = {n: j for j, n in enumerate(states.names)}
    keep = [column[n] for n in names if n in column]
    position: F64 = states.position[:, keep]
    return JointStates(tuple(states.names[j] for j in keep), states.stamp_ns, states.log_ns, position)
