"""tf2_msgs/TFMessage in batches with numpy: messages that repeat one layout decode as strided views.

A TFMessage is a sequence of TransformStamped; its only variable parts are the frame names. One
publisher (robot_state_publisher, a driver) sends the same frames in the same order every time, so its
messages share one byte length and the same string bytes: one *layout*, in which every stamp,
translation and rotation sits at a fixed offset. `split` groups a batch of payloads into such runs
(by length, then by the bytes that carry the structure: counts, string lengths, names), `decode`
reads a run's kept transforms with one structured cast. Payloads that fit no layout (malformed,
another encapsulation, too many layouts of one length) are left over for the generic decoder
(rosbags').

ROS 2 CDR: 4-byte encapsulation header (0x00 0x01 little-endian, 0x00 0x00 big-endian), primitives
aligned to their size relative to the byte after it (float64 to 8), strings as uint32 length with the
NUL, then the chars. ROS 1: packed little-endian, Header with a uint32 seq, strings without the NUL.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsfs_cli.readers.fast.fastcdr import Encoding, _rows

MAX_LAYOUTS_PER_SIZE = 16  # more distinct layouts of one byte length: the rest go the generic way


@dataclass(frozen=True)
class Layout:
    """Where the fields of one message layout lie. parents/children: the names as written (a leading
    slash kept); a payload has this layout where its bytes equal `ref`'s at the structural bytes
    (`mask` 0xFF there, 0 at the values): counts, string lengths, names, the encapsulation."""

    size: int
    parents: tuple[str, ...]
    children: tuple[str, ...]
    mask: NDArray[np.uint8]
    ref: NDArray[np.uint8]
    dtype: np.dtype[np.void]
    picks: dict[tuple[int, ...], tuple[np.dtype[np.void], np.dtype[np.void]]] = field(
        default_factory=dict, compare=False, repr=False
    )  # the transforms a reader keeps -> their dtypes in the message and packed (see `decode`)

    def __len__(self) -> int:
        return len(self.parents)

    def matches(self, rows: NDArray[np.uint8]) -> NDArray[np.bool_]:
        """Which payloads (n, size) have this layout: one XOR and AND over the bytes, no gather."""
        diff = np.bitwise_xor(rows, self.ref)
        diff &= self.mask
        out: NDArray[np.bool_] = diff.max(axis=1) == 0
        return out


class _Cursor:
    def __init__(self, data: bytes, start: int, big: bool, cdr: bool) -> None:
        self.data, self.pos, self.start, self.cdr = data, start, start, cdr
        self.e = ">" if big else "<"
        self.mask = np.zeros(len(data), dtype=bool)

    def align(self, n: int) -> None:
        if self.cdr:
            self.pos += -(self.pos - self.start) % n

    def u32(self, structural: bool = False) -> int:
        self.align(4)
        if self.pos + 4 > len(self.data):
            raise ValueError("cut short")
        (v,) = struct.unpack_from(self.e + "I", self.data, self.pos)
        if structural:
            self.mask[self.pos : self.pos + 4] = True
        self.pos += 4
        return int(v)

    def string(self) -> str:
        n = self.u32(structural=True)
        end = self.pos + n
        if end > len(self.data) or (self.cdr and (n < 1 or self.data[end - 1] != 0)):
            raise ValueError("bad string")
        raw = self.data[self.pos : end - 1 if self.cdr else end]
        self.mask[self.pos : end] = True
        self.pos = end
        return raw.decode("utf-8")

    def skip(self, n: int, align: int) -> int:
        self.align(align)
        at = self.pos
        self.pos += n
        return at


def open_cursor(data: bytes, encoding: Encoding) -> _Cursor | None:
    """A cursor at the message's first field, or None for an encapsulation this module does not read
    (CDR other than plain CDR of either byte order; an encoding that is neither)."""
    if encoding == "cdr":
        if len(data) < 8 or data[0] != 0 or data[1] not in (0, 1):
            return None
        cur = _Cursor(data, 4, big=data[1] == 0, cdr=True)
        cur.mask[:2] = True  # the encapsulation header is structural
        return cur
    if encoding == "ros1":
        return _Cursor(data, 0, big=False, cdr=False)
    return None


def parse(payload: bytes, encoding: Encoding) -> Layout | None:
    """The layout of one TFMessage payload, or None if this module cannot read it (the generic
    decoder must: another encapsulation, a malformed or cut message, bytes left over)."""
    data = bytes(payload)
    try:
        cur = open_cursor(data, encoding)
        if cur is None:
            return None
        e, sec = cur.e, ("i4" if encoding == "cdr" else "u4")
        n = cur.u32(structural=True)
        if n > len(data):
            return None
        parents: list[str] = []
        children: list[str] = []
        names: list[str] = []
        formats: list[object] = []
        offsets: list[int] = []
        for j in range(n):
            if encoding == "ros1":
                cur.u32()  # seq
            names += [f"s{j}", f"n{j}"]
            formats += [e + sec, e + "u4"]
            offsets += [cur.skip(4, 4), cur.skip(4, 4)]
            parents.append(cur.string())
            children.append(cur.string())
            names += [f"v{j}"]
            formats += [(e + "f8", 7)]
            offsets += [cur.skip(56, 8)]
        if cur.pos != len(data):
            return None
    except (ValueError, UnicodeDecodeError, struct.error):
        return None
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": len(data)})
    mask = np.where(cur.mask, 0xFF, 0).astype(np.uint8)
    ref = np.frombuffer(data, dtype=np.uint8) & mask
    return Layout(len(data), tuple(parents), tuple(children), mask, ref, dtype)


def split(
    buf: NDArray[np.uint8],
    offs: NDArray[np.int64],
    lens: NDArray[np.int64],
    encoding: Encoding,
    known: dict[int, list[Layout]],
) -> tuple[list[tuple[Layout, NDArray[np.int64]]], NDArray[np.int64]]:
    """Group the payloads buf[offs[i] : offs[i] + lens[i]] into runs of one layout: ([(layout, the
    indices in it)], the indices that fit none). `known`: byte length -> layouts seen so far (updated),
    so a reader's later batches reuse what the first ones found."""
    runs: list[tuple[Layout, NDArray[np.int64]]] = []
    left: list[NDArray[np.int64]] = []
    if len(offs) == 0:
        return runs, np.empty(0, np.int64)
    sizes = [int(lens[0])] if lens.min() == lens.max() else np.unique(lens).tolist()
    for size in sizes:
        idx = np.flatnonzero(lens == size) if len(sizes) > 1 else np.arange(len(offs))
        layouts = known.setdefault(size, [])
        void = np.dtype((np.void, size))
        starts = np.ndarray((len(buf) - size + 1,), dtype=void, buffer=buf, strides=(1,))
        rows = starts[offs[idx]].view(np.uint8).reshape(len(idx), size)
        todo = np.ones(len(idx), dtype=bool)
        checked = 0  # layouts[:checked] were tried on every row still to do
        while True:
            for layout in layouts[checked:]:
                match = todo & layout.matches(rows)
                if match.any():
                    runs.append((layout, idx[match]))
                    todo &= ~match
            checked = len(layouts)
            if not todo.any():
                break
            if len(layouts) >= MAX_LAYOUTS_PER_SIZE:
                left.append(idx[todo])
                break
            first = int(np.argmax(todo))
            fits = parse(bytes(rows[first]), encoding)
            if fits is None:  # this one goes the generic way; the rest may still fit a layout
                left.append(idx[first : first + 1])
                todo[first] = False
            else:
                layouts.append(fits)
    rest = np.sort(np.concatenate(left)) if left else np.empty(0, np.int64)
    return runs, rest


def decode(
    buf: NDArray[np.uint8], offs: NDArray[np.int64], layout: Layout, cols: NDArray[np.intp] | None = None
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """One run's messages: stamps (n, k) int64 ns (0 where the message says 0), translation (n, k, 3)
    and rotation (n, k, 4) w, x, y, z, for the transforms `cols` of each message (default: all; a
    reader decodes only the ones it keeps)."""
    picked = tuple(range(len(layout)) if cols is None else cols.tolist())
    k = len(picked)
    if picked not in layout.picks:
        layout.picks[picked] = _picked_dtypes(layout, picked)
    inside, packed = layout.picks[picked]
    # one cast copies every kept field out of the messages into packed rows [sec.., nsec.., values..]
    flat = _rows(buf, offs, layout.size, inside).astype(packed).view(np.uint8).reshape(len(offs), -1)
    stamps = flat[:, : 8 * k].view(np.int64) * 1_000_000_000 + flat[:, 8 * k : 16 * k].view(np.int64)
    values = flat[:, 16 * k :].view(np.float64).reshape(len(offs), k, 7)  # x, y, z, qx, qy, qz, qw
    return stamps, values[:, :, :3], values[:, :, _WXYZ]


_WXYZ = [6, 3, 4, 5]  # the quaternion's w, x, y, z among the wire's x, y, z, qx, qy, qz, qw


def _picked_dtypes(layout: Layout, picked: tuple[int, ...]) -> tuple[np.dtype[np.void], np.dtype[np.void]]:
    """The dtype of the kept fields where they lie in a message, and the packed one they are cast to
    (int64 seconds, int64 nanoseconds, then the 7 float64 of each transform)."""
    names = [f"{f}{j}" for f in "snv" for j in picked]
    k = len(picked)
    fields: Mapping[str, tuple[Any, ...]] = layout.dtype.fields or {}
    where: list[object] = [fields[f][0] for f in names]
    packed_formats: list[object] = [np.int64] * (2 * k) + [(np.float64, 7)] * k
    inside = np.dtype(
        {"names": names, "formats": where, "offsets": [fields[f][1] for f in names], "itemsize": layout.size}
    )
    packed = np.dtype(
        {
            "names": names,
            "formats": packed_formats,
            "offsets": [8 * i for i in range(2 * k)] + [16 * k + 56 * i for i in range(k)],
            "itemsize": 72 * k,
        }
    )
    return inside, packed
