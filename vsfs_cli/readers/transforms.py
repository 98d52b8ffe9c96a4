"""TF topics -> the `Transforms` table, batch by batch as a reader walks its file, keeping only the
edges the analysis uses.

A reader's fast path hands each batch of a TF topic's payloads (one buffer, offsets, lengths, log
times) to `TfCollector.add` in the same pass as the IMU and the wrenches; `tfcdr` decodes the runs of
one layout with numpy, and the few payloads that fit none go through rosbags' decoder. Each layout's
frame names are known before its values are read, so the edges off the chains the analysis may look up
(`model.frames.needed_edges`: arms, head, cameras) are never stored. That choice is made from the
names seen so far; should a later message or channel make a dropped edge needed after all (a
/tf_static published late, an IMU whose frame was not yet known), `finish` returns None and the reader
reads TF again the generic way, so the table never depends on the path that built it.

Rows come out in the generic path's order (topic by topic as the caller lists them, messages in the
order that path reads them: `seq`, then transforms in message order), so `TfTree` sees the same table.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsfs_cli.errors import InputError
from vsfs_cli.model.frames import needed_edges
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import F64, I64, Transforms
from vsfs_cli.readers.fast import fastcdr, tfcdr
from vsfs_cli.readers.fast.fastcdr import Encoding
from vsfs_cli.readers.messages import normalize_msgtype

TF_TYPE = "tf2_msgs/msg/TFMessage"
MessageDecoder = Callable[[bytes], Any]


def configured_frames(channels: ChannelParams) -> set[str]:
    """The frames [channels] names: kept whatever the log's channels say."""
    names = (channels.base_frame, channels.left_frame, channels.right_frame, channels.imu_frame,
             channels.world_frame)  # fmt: skip
    return {str(f).lstrip("/") for f in (*names, *channels.keep_frames) if f}


def frame(name: str) -> str:
    return str(name).lstrip("/")  # tf2 frame ids carry no leading slash; ROS 1 logs often do


_SEP = "=" * 80
# geometry_msgs/TransformStamped as rosbags' stores define it (`generate_msgdef` of ROS2_HUMBLE and
# ROS1_NOETIC, pinned by tests/readers/test_tf_reference_def.py): written here, since loading a store
# imports every ROS 2 distribution's types, 0.2 s of each read of a log with TF
_VECTORS = (f"MSG: geometry_msgs/Transform\ngeometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion "
            f"rotation\n{_SEP}\nMSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n{_SEP}\n"
            "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n")  # fmt: skip
TRANSFORM_STAMPED_DEF = {
    2: (f"std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n{_SEP}\n"
        f"MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n{_SEP}\n"
        f"MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n{_SEP}\n{_VECTORS}"),
    1: (f"std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n{_SEP}\n"
        f"MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n{_SEP}\n{_VECTORS}"),
}  # fmt: skip


@lru_cache(maxsize=32)
def standard_tf(message_encoding: str, schema_encoding: str, schema_data: bytes) -> bool:
    """Is this TFMessage schema the standard one (the wire layout tfcdr reads)? Parsed, not trusted
    by name: the same shape as the definition rosbags' own store generates for it."""
    allowed = {"cdr": ("ros2msg", "ros2idl"), "ros1": ("ros1msg",)}.get(message_encoding, ())
    if schema_encoding not in allowed:
        return False
    types = fastcdr.schema_types(schema_encoding, schema_data, TF_TYPE)
    if types is None:
        return False
    ref = _reference_types(1 if message_encoding == "ros1" else 2)
    entry: Any = types.get(TF_TYPE)
    if entry is None or len(entry[1]) != 1:
        return False
    name, (node, desc) = entry[1][0]  # rosbags' field definitions: (name, (node type, details))
    if name != "transforms" or node.name != "SEQUENCE" or desc[0][0].name != "NAME":
        return False
    return _shape(types, desc[0][1]) == _shape(ref, "geometry_msgs/msg/TransformStamped")


@lru_cache(maxsize=2)
def _reference_types(ros_version: int) -> Mapping[str, Any]:
    from rosbags.typesys import get_types_from_msg

    return get_types_from_msg(TRANSFORM_STAMPED_DEF[ros_version], "geometry_msgs/msg/TransformStamped")


def _shape(types: Mapping[str, Any], name: str) -> object:
    """A type's fields, nested types expanded (undefined ones, e.g. ROS 1's time, by name)."""
    entry = types.get(name)
    if entry is None:
        return name
    out: list[object] = []
    fields: list[tuple[str, tuple[Any, Any]]] = entry[1]
    for fname, (node, desc) in fields:
        if node.name == "BASE":
            out.append((fname, desc[0], desc[1]))
        elif node.name == "NAME":
            out.append((fname, _shape(types, desc)))
        else:
            out.append((fname, node.name, repr(desc)))
    return tuple(out)


@dataclass
class _Block:
    """Kept rows of one batch, in message order: frame ids, stamps, log times, values, message keys."""

    parent: NDArray[np.int32]
    child: NDArray[np.int32]
    stamp: I64
    log: I64
    trans: F64  # (n, 3): x, y, z
    rot: F64  # (n, 4): w, x, y, z
    seq: I64 | None  # None: in the order of arrival


@dataclass
class _Piece:
    """The messages of one batch in one layout (or one decoded generically: `values` then holds its
    stamps, translations and rotations), their edges' frame ids and the transforms kept (`cols`)."""

    idx: I64
    parent: NDArray[np.int32]
    child: NDArray[np.int32]
    layout: tfcdr.Layout | None = None
    values: tuple[I64, F64, F64] | None = None
    cols: NDArray[np.intp] = field(default_factory=lambda: np.empty(0, np.intp))


_COLUMNS: tuple[tuple[str, Any, tuple[int, ...]], ...] = (
    ("parent", np.int32, ()), ("child", np.int32, ()), ("stamp", np.int64, ()), ("log", np.int64, ()),
    ("trans", np.float64, (3,)), ("rot", np.float64, (4,)), ("seq", np.int64, ()),
)  # fmt: skip


class _Store:
    """One topic's kept rows in columns that grow (by half) when full: the table's own arrays, so the
    read holds each row once. Sized from the topic's expected message count where the reader knows
    it; untouched capacity costs address space, not memory."""

    def __init__(self) -> None:
        self.n = 0
        self.cols: dict[str, np.ndarray] = {}
        self.keyed = False  # some block carried message keys

    def append(self, block: _Block, expect_rows: int = 0) -> None:
        into = self.claim(len(block.stamp), block.seq is not None, expect_rows)
        for f, _, _ in _COLUMNS:
            value = getattr(block, f)
            if value is not None:
                getattr(into, f)[:] = value

    def claim(self, m: int, keyed: bool, expect_rows: int = 0) -> _Block:
        """The next m rows, as views of the columns for the caller to fill (seq None unless keyed)."""
        if self.n + m > (len(self.cols["stamp"]) if self.cols else 0):
            self._grow(max(self.n + m, expect_rows, int(1.5 * (len(self.cols["stamp"]) if self.cols else 0))))
        self.keyed |= keyed
        a, b = self.n, self.n + m
        self.n = b
        c = self.cols
        return _Block(c["parent"][a:b], c["child"][a:b], c["stamp"][a:b], c["log"][a:b], c["trans"][a:b],
                      c["rot"][a:b], c["seq"][a:b] if keyed else None)  # fmt: skip

    def _grow(self, size: int) -> None:
        new = {f: np.empty((size, *w), dtype=d) for f, d, w in _COLUMNS}
        for f, col in self.cols.items():
            new[f][: self.n] = col[: self.n]
        self.cols = new


@dataclass
class _Topic:
    encoding: Encoding
    static: bool
    generic: MessageDecoder
    layouts: dict[int, list[tfcdr.Layout]] = field(default_factory=dict)
    provisional: list[_Block] = field(default_factory=list)  # kept whole while frames are awaited
    store: _Store = field(default_factory=_Store)
    messages: int = 0
    expected: int = 0  # messages the reader expects (0: unknown)


class TfCollector:
    """The TF topics of one read, decoded batch by batch (see the module doc).

    `frames`: the frames the analysis may look up that are known up front ([channels] names, see
    `configured_frames`); `want` adds more (a channel's frame_id) as the read finds them.
    `awaiting`: the channels whose frame (`want(..., source=topic)`) and the /tf_static topics whose
    first message the read expects soon: until they are in, every row is kept (and pruned in
    `finish`), so an edge is not dropped only because the frame or static edge that links it to a
    foot comes a few messages later."""

    def __init__(self, frames: Iterable[str] = (), awaiting: Iterable[str] = ()) -> None:
        self._awaiting = set(awaiting)
        self._ids: dict[str, int] = {}
        self._edges: dict[tuple[int, int], None] = {}
        self._wanted = {frame(f) for f in frames}
        self._needed: set[int] | None = None  # child ids; None: to recompute
        self._dropped: set[int] = set()  # child ids whose rows some batch did not store
        self._topics: dict[str, _Topic] = {}
        self._layout_ids: dict[int, tuple[NDArray[np.int32], NDArray[np.int32]]] = {}
        self._kept: dict[int, NDArray[np.intp]] = {}  # layout -> its transforms kept, while `_needed` holds

    @classmethod
    def for_read(
        cls, tf_roles: Mapping[str, str], channels: ChannelParams, walked: Iterable[str]
    ) -> TfCollector:
        """The collector of a read whose TF topics are `tf_roles` (topic -> "tf" / "tf_static"): the
        [channels] frames wanted from the start, the frames of the `walked` topics and the first
        message of every /tf_static awaited (each reader's walk registers its topics after)."""
        static = {t for t, r in tf_roles.items() if r == "tf_static"}
        return cls(configured_frames(channels), awaiting={*walked, *static})

    def topic(self, name: str, encoding: str, static: bool, generic: MessageDecoder) -> None:
        """Register a TF topic; `generic`: rosbags' decoder for what tfcdr declines."""
        self._topics[name] = _Topic(encoding, static, generic)  # type: ignore[arg-type]

    @property
    def topics(self) -> tuple[str, ...]:
        return tuple(self._topics)

    def expect(self, topic: str, messages: int) -> None:
        """The messages `topic` will have (e.g. from a file's summary): sizes its columns once."""
        self._topics[topic].expected = messages

    def count(self, topic: str) -> int:
        """The messages of `topic` added so far."""
        return self._topics[topic].messages if topic in self._topics else 0

    def want(self, frames: Iterable[str], source: str = "") -> None:
        """More frames the analysis may look up (e.g. `source`'s frame_id, now that it is read)."""
        self._awaiting.discard(source)
        new = {frame(f) for f in frames if f} - self._wanted
        if new:
            self._wanted |= new
            self._needed = None

    def _id(self, name: str) -> int:
        got = self._ids.get(name)
        if got is None:
            got = self._ids[name] = len(self._ids)
        return got

    def _edge_ids(
        self, parents: Sequence[str], children: Sequence[str]
    ) -> tuple[NDArray[np.int32], NDArray[np.int32]]:
        p = np.array([self._id(frame(n)) for n in parents], dtype=np.int32)
        c = np.array([self._id(frame(n)) for n in children], dtype=np.int32)
        for e in zip(p.tolist(), c.tolist(), strict=True):
            if e not in self._edges:
                self._edges[e] = None
                self._needed = None
        return p, c

    def needed(self) -> set[int]:
        """The child ids of the edges to keep, from every edge and wanted frame seen so far."""
        if self._needed is None:
            self._kept = {}
            names = list(self._ids)
            parents = [names[p] for p, _ in self._edges]
            children = [names[c] for _, c in self._edges]
            self._needed = {self._ids[c] for c in needed_edges(parents, children, self._wanted)}
        return self._needed

    def add(
        self, topic: str, buf: NDArray[np.uint8], offs: I64, lens: I64, log_ns: I64, seq: I64 | None = None
    ) -> None:
        """One batch of `topic`: message i is buf[offs[i] : offs[i] + lens[i]], logged at log_ns[i];
        seq[i]: its place in the generic path's message order (any increasing key); None: the batches
        of this topic come in that order (then give None for all of them)."""
        t = self._topics[topic]
        n = len(offs)
        t.messages += n
        if n == 0:
            return
        runs, rest = tfcdr.split(buf, offs, lens, t.encoding, t.layouts)
        pieces: list[_Piece] = []
        for layout, idx in runs:  # frames first: every edge of the batch counts for what is kept
            ids = self._layout_ids.get(id(layout))
            if ids is None:
                ids = self._layout_ids[id(layout)] = self._edge_ids(layout.parents, layout.children)
            pieces.append(_Piece(idx, *ids, layout))
        for i in rest.tolist():
            pieces.append(self._generic(t, bytes(buf[offs[i] : offs[i] + lens[i]]), i))
        if t.static:
            self._awaiting.discard(topic)
        needed = np.array(sorted(self.needed()), dtype=np.int32)
        counts = np.zeros(n, dtype=np.int64)
        for piece in pieces:
            cached = self._kept.get(id(piece.layout)) if piece.layout is not None else None
            if cached is not None and not self._awaiting:  # a layout's choice holds until `needed` changes
                piece.cols = cached
            else:
                kept = np.isin(piece.child, needed) | bool(self._awaiting)
                self._dropped.update(piece.child[~kept].tolist())
                piece.cols = np.flatnonzero(kept)
                if piece.layout is not None and not self._awaiting:
                    self._kept[id(piece.layout)] = piece.cols
            counts[piece.idx] = len(piece.cols)
        total = int(counts.sum())
        if not total:
            return
        if self._awaiting:  # kept whole for now, pruned in _settle
            i32, i64 = np.empty(total, np.int32), np.empty(total, np.int64)
            block = _Block(i32, i32.copy(), i64, i64.copy(), np.empty((total, 3)), np.empty((total, 4)),
                           None if seq is None else i64.copy())  # fmt: skip
            t.provisional.append(block)
        else:
            self._settle(t)
            room = int(1.02 * total / n * max(t.expected - t.messages, 0)) + total + 4096
            block = t.store.claim(total, seq is not None, room)
        whole = len(pieces) == 1  # the common batch: one layout, every message in order
        start = np.zeros(n, dtype=np.int64)
        if not whole:
            np.cumsum(counts[:-1], out=start[1:])
        for piece in pieces:
            k = len(piece.cols)
            if not k:
                continue
            if piece.layout is not None:
                stamps, trans, rot = tfcdr.decode(buf, offs[piece.idx], piece.layout, piece.cols)
            else:
                assert piece.values is not None
                stamps, trans, rot = (piece.values[0][:, piece.cols], piece.values[1][:, piece.cols],
                                      piece.values[2][:, piece.cols])  # fmt: skip
            # message m's kept transforms go to rows start[m], start[m] + 1, ... in message order
            at: slice | NDArray[np.int64] = (
                slice(None) if whole else (start[piece.idx][:, None] + np.arange(k)[None, :]).ravel()
            )
            block.parent[at] = np.tile(piece.parent[piece.cols], len(piece.idx))
            block.child[at] = np.tile(piece.child[piece.cols], len(piece.idx))
            logs = np.repeat(log_ns[piece.idx], k)
            stamp = stamps.reshape(-1)
            block.stamp[at] = np.where(stamp == 0, logs, stamp)  # an unset stamp: the log time stands in
            block.log[at] = logs
            block.trans[at], block.rot[at] = trans.reshape(-1, 3), rot.reshape(-1, 4)
            if block.seq is not None and seq is not None:
                block.seq[at] = np.repeat(seq[piece.idx], k)

    def _settle(self, t: _Topic) -> None:
        """The rows kept while frames were awaited, pruned now, into the store (ahead of later ones)."""
        keep_ids = np.array(sorted(self.needed()), dtype=np.int32)
        while t.provisional:
            b = t.provisional.pop(0)
            keep = np.isin(b.child, keep_ids)
            self._dropped.update(b.child[~keep].tolist())
            pruned = _Block(b.parent[keep], b.child[keep], b.stamp[keep], b.log[keep], b.trans[keep],
                            b.rot[keep], None if b.seq is None else b.seq[keep])  # fmt: skip
            t.store.append(pruned)

    def _generic(self, t: _Topic, payload: bytes, i: int) -> _Piece:
        from rosbags.serde import SerdeError
        from rosbags.typesys import TypesysError

        try:
            msg = t.generic(payload)
            rows = [transform_row(tr) for tr in msg.transforms]
        except (SerdeError, TypesysError, ValueError, TypeError, IndexError, KeyError, AttributeError) as err:
            raise InputError(f"a {TF_TYPE} message cannot be decoded: {err}") from err
        p, c = self._edge_ids([r[0] for r in rows], [r[1] for r in rows])
        stamps = np.array([[r[2] for r in rows]], dtype=np.int64).reshape(1, -1)
        values = np.array([[r[3] for r in rows]], dtype=np.float64).reshape(1, -1, 7)
        piece = _Piece(np.array([i], dtype=np.int64), p, c)
        piece.values = (stamps, values[:, :, :3], values[:, :, 3:])
        return piece

    def finish(self, order: Sequence[str], frames: Iterable[str] = ()) -> Transforms | None:
        """The table of `order`'s topics, one after the other; None if an edge some batch dropped is
        needed now that every frame is known (`frames`: the channels' frame ids): read TF again."""
        self.want(frames)
        needed = self.needed()
        if needed & self._dropped:
            return None
        for name in order:
            self._settle(self._topics[name])
        if needed & self._dropped:
            return None
        stores = [(self._topics[name].static, self._topics[name].store) for name in order]
        for _, st in stores:
            key = st.cols.pop("seq", None)
            if st.keyed and key is not None and bool(np.any(np.diff(key[: st.n]) < 0)):
                sort = np.argsort(key[: st.n], kind="stable")  # rows in the generic path's message order
                for col in st.cols.values():
                    col[: st.n] = col[: st.n][sort]
        total = sum(st.n for _, st in stores)
        static = np.concatenate([np.full(st.n, is_static) for is_static, st in stores] or [np.empty(0, bool)])
        # the first topic's columns (the big /tf, as the mapping lists it) take the others' rows in
        # their spare room: the table is built without copying them
        first = stores[0][1] if stores else None
        if first is not None and first.cols and len(first.cols["stamp"]) >= total:
            out, at, rest = first.cols, first.n, stores[1:]
        else:
            out, at, rest = {f: np.empty((total, *w), dtype=d) for f, d, w in _COLUMNS[:-1]}, 0, stores
        for _, st in rest:
            for f, col in out.items():
                if st.n:
                    col[at : at + st.n] = st.cols[f][: st.n]
            at += st.n
            st.cols = {}
        cols = {f: out[f][:total] for f, _, _ in _COLUMNS[:-1]}
        return Transforms(tuple(self._ids), cols["parent"], cols["child"], cols["stamp"], cols["log"],
                          cols["trans"], cols["rot"], static)  # fmt: skip


def transform_row(tr: Any) -> tuple[str, str, int, tuple[float, ...]]:
    """One decoded TransformStamped: parent, child (as written), stamp ns (0 if unset), values."""
    s, t, q = tr.header.stamp, tr.transform.translation, tr.transform.rotation
    nsec = getattr(s, "nanosec", None)
    stamp = int(s.sec) * 1_000_000_000 + int(nsec if nsec is not None else s.nsec)
    return tr.header.frame_id, tr.child_frame_id, stamp, (t.x, t.y, t.z, q.w, q.x, q.y, q.z)


def prune(tf: Transforms, frames: Iterable[str]) -> Transforms:
    """Only the rows on the chains of `frames` and of the frames named like feet (`needed_edges`)."""
    edges = set(zip(tf.parent.tolist(), tf.child.tolist(), strict=True))
    wanted = {frame(f) for f in frames}
    keep_children = needed_edges([tf.frames[p] for p, _ in edges], [tf.frames[c] for _, c in edges], wanted)
    ids = [i for i, f in enumerate(tf.frames) if f in keep_children]
    keep = np.isin(tf.child, ids)
    if keep.all():
        return tf
    return Transforms(tf.frames, tf.parent[keep], tf.child[keep], tf.stamp_ns[keep], tf.log_ns[keep],
                      tf.translation[keep], tf.rotation[keep], tf.static[keep])  # fmt: skip


def is_tf(msgtype: str) -> bool:
    return normalize_msgtype(msgtype) == TF_TYPE
