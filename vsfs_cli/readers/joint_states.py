"""sensor_msgs/JointState payloads -> `JointStates` (positions per joint name), in batches with numpy.

A robot's driver publishes one layout again and again: the same joint names in the same order, so
the same byte length and the same string bytes, with every stamp and position at a fixed offset
(the idea of readers/fast/tfcdr.py). A batch's payloads are grouped by byte length; a group's
payloads that carry the structural bytes (counts, string lengths, names) of a layout already known
are read with one strided view, and the first of the rest is parsed for a new layout. Payloads that
fit no layout (another encapsulation, a cut message, a layout of its own) go through rosbags'
generic decoder, so the result never depends on which path ran (tests compare both).

`JointCollector` takes a topic batch by batch, as the MCAP and ROS 1 readers walk their chunks, and
keeps only stamps and positions (an hour at 500 Hz is 1.8M payloads, ~1 GB); `decode` is the same
over payloads already fetched (the ROS 2 and generic paths), a few MB of them joined at a time.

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
    names), which every payload of the layout repeats, as `ref` has them."""

    size: int
    names: tuple[str, ...]
    positions: int  # the number of positions (0 or len(names))
    mask: NDArray[np.bool_]
    dtype: np.dtype[np.void]
    ref: bytes  # the payload it was parsed from
    # the 8-byte words that hold the structural bytes: their offsets, the mask's and ref's bytes in them
    words: tuple[I64, NDArray[np.uint64], NDArray[np.uint64]] | None = None


def _words(mask: NDArray[np.bool_], ref: bytes) -> tuple[I64, NDArray[np.uint64], NDArray[np.uint64]] | None:
    """`Layout.words`: every structural byte in some word (a word starts at most 8 bytes before
    the end, so words may overlap); None for a payload under 8 bytes."""
    size = len(ref)
    if size < 8:
        return None
    starts = np.unique(np.minimum(np.flatnonzero(mask) // 8 * 8, size - 8)).astype(np.int64)
    at = starts[:, None] + np.arange(8)
    m = np.where(mask[at], np.uint8(0xFF), np.uint8(0)).view("<u8").ravel()
    r = np.frombuffer(ref, np.uint8)[at].view("<u8").ravel() & m
    return starts, m, r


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
    return Layout(len(data), names, counts[0], cur.mask, dtype, data, _words(cur.mask, data))


def _split(
    buf: NDArray[np.uint8], offs: I64, lens: I64, encoding: Encoding, known: dict[int, list[Layout]],
    parsed: int,
) -> tuple[list[tuple[Layout, I64]], I64, int]:  # fmt: skip
    """Runs of one layout ([(layout, indices)]), the indices that fit none, and the layouts parsed so
    far. `known`: the layouts of earlier batches by byte length (new ones are added to it); a payload
    is parsed only if it fits none of them, at most MAX_LAYOUTS in all (`parsed` so far)."""
    runs: list[tuple[Layout, I64]] = []
    left: list[I64] = []
    for size in np.unique(lens).tolist():
        idx = np.flatnonzero(lens == size)
        at = offs[idx]
        todo = np.ones(len(idx), dtype=bool)
        for seen in known.get(size, []):
            if not todo.any():
                break
            match = todo & _same_structure(buf, at, seen)
            if match.any():
                runs.append((seen, idx[match]))
                todo &= ~match
        while todo.any():
            first = int(np.argmax(todo))
            payload = buf[at[first] : at[first] + size].tobytes()
            layout = parse(payload, encoding) if parsed < MAX_LAYOUTS else None
            if layout is None:
                left.append(idx[first : first + 1] if parsed < MAX_LAYOUTS else idx[todo])
                todo[first if parsed < MAX_LAYOUTS else slice(None)] = False
                continue
            parsed += 1
            known.setdefault(size, []).append(layout)
            match = todo & _same_structure(buf, at, layout)
            runs.append((layout, idx[match]))
            todo &= ~match
    rest = np.sort(np.concatenate(left)) if left else np.empty(0, np.int64)
    return runs, rest, parsed


def _same_structure(buf: NDArray[np.uint8], at: I64, layout: Layout) -> NDArray[np.bool_]:
    """Which payloads starting at `at` carry the structural bytes of `layout`: the words that hold
    them gathered straight from `buf` (no copy of the payloads: ~30 words of a 530-byte message),
    masked and compared with the layout's own."""
    if layout.words is None:
        return np.array([bytes(buf[a : a + layout.size]) == layout.ref for a in at.tolist()], dtype=bool)
    starts, mask, ref = layout.words
    view = np.ndarray((len(buf) - 7,), dtype="<u8", buffer=buf, strides=(1,))  # a word at every byte
    words = view[at[:, None] + starts[None, :]]
    words &= mask
    same: NDArray[np.bool_] = (words == ref).all(axis=1)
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


class _Rows:
    """Rows appended to preallocated columns, grown by half when full: untouched capacity costs
    address space, not memory, so a reader that knows the message count sizes them once."""

    def __init__(self, width: int, dtype: type, capacity: int) -> None:
        self.n = 0
        self.width = width
        self.data: np.ndarray = np.empty((max(capacity, 16), width), dtype=dtype)

    def claim(self, m: int) -> np.ndarray:
        """The next m rows, for the caller to fill."""
        if self.n + m > len(self.data):
            grown = np.empty((max(self.n + m, int(1.5 * len(self.data))), self.width), self.data.dtype)
            grown[: self.n] = self.data[: self.n]
            self.data = grown
        self.n += m
        return self.data[self.n - m : self.n]

    def view(self) -> np.ndarray:
        return self.data[: self.n]


class JointCollector:
    """One /joint_states topic decoded batch by batch, as a reader walks its file: the runs of a known
    layout with one strided view each (see `parse`), the rest kept as payloads for rosbags' decoder.
    What is kept is the stamps, log times and positions (~110 bytes a message for 12 joints) instead
    of the payloads (~530 bytes, and a copy when joined): an hour at 500 Hz is 1.8M messages.

    Rows are in the order the batches give them, or in `seq` order where the reader gives keys (its
    generic path's message order). `finish` gives what `decode` of all the payloads at once gives:
    columns in the order the joints first appear, NaN where a message leaves a joint out; payloads no
    layout fits are decoded (or raise) only then."""

    def __init__(self, topic: str, encoding: str, expected: int = 0) -> None:
        self.topic = topic
        self.encoding = encoding
        self.first: bytes | None = None  # the first payload added (its type and frame for the reader)
        self._expected = 0
        self._times = _Rows(2, np.int64, 0)  # header stamp (0 until decoded), log time
        self.expect(expected)
        self._seq: _Rows | None = None
        self._known: dict[int, list[Layout]] = {}
        self._parsed = 0
        self._runs: dict[int, tuple[Layout, _Rows, _Rows]] = {}  # id(layout) -> layout, rows, positions
        self._rest: list[tuple[int, bytes]] = []  # (row, payload) for the generic decoder

    @property
    def count(self) -> int:
        return self._times.n

    def expect(self, messages: int) -> None:
        """The messages the topic will have (e.g. from a file's index): sizes the columns once."""
        if not self._times.n and messages > self._expected:
            self._expected = messages
            self._times = _Rows(2, np.int64, messages)

    def add(self, buf: NDArray[np.uint8], offs: I64, lens: I64, log_ns: I64, seq: I64 | None = None) -> None:
        """One batch: message i is buf[offs[i] : offs[i] + lens[i]], logged at log_ns[i]; seq[i]: its
        place in the generic path's order (give it for every batch or for none)."""
        n = len(offs)
        if n == 0:
            return
        if self.first is None:
            self.first = buf[int(offs[0]) : int(offs[0] + lens[0])].tobytes()
        r0 = self._times.n
        times = self._times.claim(n)
        times[:, 0] = 0
        times[:, 1] = log_ns
        if seq is not None:
            if self._seq is None:
                self._seq = _Rows(1, np.int64, self._expected)
            self._seq.claim(n)[:, 0] = seq
        if self.encoding in ("cdr", "ros1"):
            runs, rest, self._parsed = _split(buf, offs, lens, self.encoding, self._known, self._parsed)  # type: ignore[arg-type]
        else:
            runs, rest = [], np.arange(n)
        for layout, idx in runs:
            rows = _layout_rows(buf, offs[idx], layout)
            times[idx, 0] = rows["sec"].astype(np.int64) * 1_000_000_000 + rows["nsec"]
            got = self._runs.get(id(layout))
            if got is None:
                # the first layout is the robot's own, as a rule: sized for the whole topic
                room = max(self._expected - r0, len(idx)) if not self._runs else len(idx)
                got = self._runs[id(layout)] = (layout, _Rows(1, np.int64, room),
                                                _Rows(layout.positions, np.float64, room))  # fmt: skip
            got[1].claim(len(idx))[:, 0] = r0 + idx
            if layout.positions:
                got[2].claim(len(idx))[:] = rows["position"].reshape(len(idx), -1)
        for i in rest.tolist():
            self._rest.append((r0 + i, buf[int(offs[i]) : int(offs[i] + lens[i])].tobytes()))

    def finish(self, generic: Callable[[bytes], Any]) -> JointStates:
        """The positions of every joint the messages name (see the class doc). `generic`: rosbags'
        decoder, for the payloads no layout fits (InputError naming the topic if one fails)."""
        n = self._times.n
        times = self._times.view()
        extra = [(row, *_generic(generic, payload, self.topic)) for row, payload in self._rest]
        self._rest = []
        for row, at_ns, _, _ in extra:
            times[row, 0] = at_ns
        order = None
        if self._seq is not None:
            key = self._seq.view()[:, 0]
            if bool(np.any(np.diff(key) < 0)):
                order = np.argsort(key, kind="stable")
        rank = None
        if order is not None:
            rank = np.empty(n, dtype=np.int64)
            rank[order] = np.arange(n)
        # the columns in the order the joints first appear (each source at its first message)
        sources: list[tuple[int, tuple[str, ...]]] = []
        for layout, rows, _ in self._runs.values():
            at = rows.view()[:, 0]
            sources.append((int(at.min() if rank is None else rank[at].min()), layout.names))
        for row, _, given, _ in extra:
            sources.append((row if rank is None else int(rank[row]), tuple(given)))
        columns: dict[str, int] = {}
        for _, named in sorted(sources, key=lambda s: s[0]):
            for name in named:
                columns.setdefault(name, len(columns))
        position = self._positions(n, columns, extra)
        log: I64 = np.ascontiguousarray(times[:, 1])
        stamp: I64 = np.where(times[:, 0] == 0, log, times[:, 0])  # an unset stamp: the log time stands in
        if order is not None:
            stamp, log, position = stamp[order], log[order], position[order]
        self._runs, self._times = {}, _Rows(2, np.int64, 0)
        return JointStates(tuple(columns), stamp, log, position)

    def _positions(
        self, n: int, columns: dict[str, int], extra: list[tuple[int, int, list[str], list[float]]]
    ) -> F64:
        runs = list(self._runs.values())
        if len(runs) == 1 and not extra:
            layout, rows, values = runs[0]
            if layout.positions and rows.n == n and layout.names == tuple(columns):
                out: F64 = values.view()  # one layout in every message, in order: no copy
                return out
        position = np.full((n, len(columns)), np.nan)
        for layout, rows, values in runs:
            if layout.positions:
                cols = np.array([columns[name] for name in layout.names], dtype=np.int64)
                position[np.ix_(rows.view()[:, 0], cols)] = values.view()
        for row, _, names, given in extra:
            if given:
                position[row, [columns[name] for name in names]] = given
        return position


BATCH_BYTES = 8 << 20  # payloads joined per batch by `decode`: bounded memory however long the topic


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
    log_ns = np.asarray(log_ns, dtype=np.int64)
    collector = JointCollector(topic, encoding, n)
    ends = np.cumsum(lens)
    start = 0
    while start < n:
        stop = max(int(np.searchsorted(ends, ends[start] - lens[start] + BATCH_BYTES, "right")), start + 1)
        part = lens[start:stop]
        offs = np.zeros(len(part), dtype=np.int64)
        np.cumsum(part[:-1], out=offs[1:])
        buf = np.frombuffer(b"".join(payloads[start:stop]), dtype=np.uint8)
        collector.add(buf, offs, part, log_ns[start:stop])
        start = stop
    return collector.finish(generic)


def _layout_rows(buf: NDArray[np.uint8], offs: I64, layout: Layout) -> np.ndarray:
    """The structured rows of `layout` at the byte offsets `offs` of `buf`."""
    return _rows(buf, offs, layout.size, layout.dtype)


def select(states: JointStates, names: Sequence[str]) -> JointStates:
    """Only the columns of `names` (those the URDF's needed chains move), in that order."""
    column = {n: j for j, n in enumerate(states.names)}
    keep = [column[n] for n in names if n in column]
    position: F64 = states.position[:, keep]
    return JointStates(tuple(states.names[j] for j in keep), states.stamp_ns, states.log_ns, position)
