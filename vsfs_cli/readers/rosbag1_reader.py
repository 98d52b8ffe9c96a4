"""ROS 1 `.bag` files (format 2.0, uncompressed or bz2/lz4 chunks), through rosbags' rosbag1 Reader.

rosbags reads the records and the index; decoding goes through the one hook (`cdr.decoder_for`, with
`ros1` encoding and the `ros1msg` definition every bag connection carries). `topics()` uses the index
only (counts and exact spans), no message is read. A bag whose index is missing or cut (a recorder
killed while recording) is salvaged instead: its records are walked from the start
(`rosbag1_salvage`), with a warning saying where the readable part ends.
"""

from __future__ import annotations

import struct
from collections import defaultdict
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Reader, ReaderError

from vsfs_cli.errors import InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import RawLog, Salvage, TopicInfo
from vsfs_cli.model.window import LogWindow
from vsfs_cli.readers import metering
from vsfs_cli.readers.cdr import message_decoder
from vsfs_cli.readers.channels import TF_ROLES, RawTopic, TfRepass, build_rawlog
from vsfs_cli.readers.fast.mcap_fast import Decoded
from vsfs_cli.readers.fast.rosbag1_fast import Declined, IndexReader, conn_times, read_fast
from vsfs_cli.readers.joint_states import JointCollector
from vsfs_cli.readers.messages import normalize_msgtype
from vsfs_cli.readers.rosbag1_salvage import ScannedBag, scan_bag
from vsfs_cli.readers.transforms import TfCollector, is_tf, standard_tf

# rosbags raises these for damaged bags besides its own ReaderError (struct, lz4/bz2, index errors).
_READ_ERRORS = (ReaderError, OSError, ValueError, KeyError, IndexError, EOFError)


class Rosbag1Log:
    """An opened ROS 1 bag (the `OpenLog` of this format)."""

    def __init__(self, path: Path, channels: ChannelParams | None = None, *, fast: bool = True) -> None:
        self.path = path
        self.fast = fast  # False: decode every topic with the generic decoder (tests compare both)
        self.channels = channels or ChannelParams()
        self._full: Reader | None = None  # rosbags' plain Reader, opened when the generic path needs it
        self._index: IndexReader | None = None
        self._scan: ScannedBag | None = None  # the records walked, when the index is unusable
        if fast:
            try:
                self._index = IndexReader(metering.opened_by_us(path))
                self._index.open()
            except Exception:
                self._index = None
        if self._index is None:
            try:
                self._open_full()
            except InputError as err:
                self._scan = self._salvaged(err)
        # rosbags' reader of the index; unused when the bag is salvaged (self._scan)
        self._reader: Reader = self._index or self._full or Reader(path)

    def _open_full(self) -> Reader:
        if self._full is None:
            full = Reader(metering.opened_by_us(self.path))
            try:
                full.open()
            except _READ_ERRORS as err:
                raise InputError(
                    f"{self.path}: not a readable ROS 1 bag ({type(err).__name__}: {err}); check the file"
                ) from err
            self._full = full
        return self._full

    def _salvaged(self, why: InputError) -> ScannedBag:
        """The records walked from the start, for a bag rosbags cannot open (no index, or cut)."""
        try:
            return scan_bag(self.path)
        except InputError as err:
            raise err from why

    def salvage(self) -> Salvage | None:
        return self._scan.salvage if self._scan is not None else None

    def close(self) -> None:
        for r in (self._index, self._full):
            if r is not None:
                r.close()

    def topics(self) -> list[TopicInfo]:
        by_topic: dict[str, list[np.ndarray]] = defaultdict(list)
        types: dict[str, str] = {}
        if self._scan is not None:
            for cid, c in self._scan.connections.items():
                by_topic[c.topic].append(np.array(self._scan.times[cid], dtype=np.int64))
                types.setdefault(c.topic, normalize_msgtype(c.msgtype))
        for conn in self._reader.connections if self._scan is None else ():
            if self._index is not None:
                times = conn_times(self._index, conn.id)
            else:
                times = np.array([i.time for i in self._reader.indexes.get(conn.id, [])], dtype=np.int64)
            by_topic[conn.topic].append(times)
            types.setdefault(conn.topic, normalize_msgtype(conn.msgtype))
        infos = []
        for topic, parts in by_topic.items():
            times = np.concatenate(parts)
            start, end = (int(times.min()), int(times.max())) if len(times) else (0, 0)
            infos.append(TopicInfo(topic, types[topic], len(times), start, end))
        return infos

    def read(self, mapping: Mapping[str, str], window: LogWindow | None = None) -> RawLog:
        if self._scan is not None:
            return self._read_scanned(mapping, self._scan)  # no index to skip by: read_log cuts it
        try:
            return self._read(mapping, window, tf_fast=True)
        except TfRepass:  # the fast TF read dropped an edge found needed later: TF the generic way
            return self._read(mapping, window, tf_fast=False)

    def _read(self, mapping: Mapping[str, str], window: LogWindow | None, tf_fast: bool) -> RawLog:
        wanted = set(mapping.values())
        conns = [c for c in self._reader.connections if c.topic in wanted]
        payloads: dict[str, list[bytes]] = defaultdict(list)
        times: dict[str, list[int]] = defaultdict(list)
        # the numpy path takes the known types at their default paths, not custom paths
        # /robot_description (one message) and the joints' payloads (no fixed layout) are gathered in
        # the walk, which reads only the chunks holding them: rosbags' own reader would first load
        # every chunk's index as Python objects (~3 s of CPU for a 5-minute bag) to fetch one message
        kinematic = ("robot_description", "joint_states")
        plain = {t for r, t in mapping.items()
                 if r not in TF_ROLES and r not in kinematic and not self.channels.paths_of(r)}  # fmt: skip
        walk = self.fast and self._index is not None
        # (/joint_states decoded batch by batch in the walk: its payloads are not kept)
        gathered: dict[str, tuple[list[int], list[bytes]]] = {
            t: ([], []) for r, t in mapping.items() if r == "robot_description" and walk
        }
        joints = {t: JointCollector(t, "ros1") for r, t in mapping.items() if r == "joint_states" and walk}
        tf = self._tf_collector(mapping, plain) if walk and tf_fast else None
        fast = self._read_fast(sorted(plain), window, tf, gathered, joints) if walk else {}
        untimed = {t for r, t in mapping.items() if r in TF_ROLES}  # TF is read whole
        generic = {t for t in wanted if fast.get(t) is None and not (tf is not None and t in untimed)}
        generic -= set(gathered) | set(joints)
        for topic, (t_ns, datas) in gathered.items():
            payloads[topic], times[topic] = datas, t_ns
        for topic, collector in joints.items():  # the first payload, for the type
            payloads[topic], times[topic] = (
                ([collector.first], [0]) if collector.first is not None else ([], [])
            )
        try:
            if generic:
                full = self._open_full()
                timed = [c for c in conns if c.topic in generic - untimed]
                whole = [c for c in conns if c.topic in generic & untimed]
                # rosbags decompresses only the chunks holding messages of [start, stop)
                span = {} if window is None else {"start": window.start_ns, "stop": window.end_ns + 1}
                for todo, kw in ((timed, span), (whole, {})):
                    for conn, t, data in full.messages(connections=todo, **kw) if todo else ():
                        payloads[conn.topic].append(data)
                        times[conn.topic].append(t)
        except _READ_ERRORS as err:
            raise InputError(
                f"{self.path}: cannot read the bag's messages ({type(err).__name__}: {err}); "
                "the bag is damaged"
            ) from err
        raws = {}
        decoded = {}
        for topic in wanted:
            if tf is not None and topic in untimed:
                continue
            conn = next(c for c in conns if c.topic == topic)
            got = fast.get(topic)
            if got is not None:
                decoded[topic], first = got
                payloads[topic], times[topic] = [first], [int(got[0][1][0])]
            raws[topic] = RawTopic(
                topic=topic,
                msgtype=conn.msgtype,
                message_encoding="ros1",
                schema_encoding="ros1msg",
                schema_data=conn.msgdef.data.encode(),
                payloads=payloads.get(topic, []),
                log_ns=np.array(times.get(topic, []), dtype=np.int64),
            )
        return build_rawlog(str(self.path), mapping, raws, self.channels, decoded=decoded, fast=self.fast,
                            tf=tf, joints=joints)  # fmt: skip

    def _tf_collector(self, mapping: Mapping[str, str], walked: set[str]) -> TfCollector | None:
        """A collector for the TF topics if all their connections have the standard TFMessage
        definition; None: TF goes the generic way. `walked`: the other topics of the walk (their
        frames are awaited)."""
        tf_roles = {t: r for r, t in mapping.items() if r in TF_ROLES}
        if not tf_roles:
            return None
        tf = TfCollector.for_read(tf_roles, self.channels, walked)
        for topic, role in tf_roles.items():
            mine = [c for c in self._reader.connections if c.topic == topic]
            if not mine or not all(is_tf(c.msgtype) and standard_tf("ros1", "ros1msg", c.msgdef.data.encode())
                                   for c in mine):  # fmt: skip
                return None
            decode = message_decoder("ros1", mine[0].msgtype, "ros1msg", mine[0].msgdef.data.encode())
            tf.topic(topic, "ros1", role == "tf_static", decode)
        return tf

    def _read_scanned(self, mapping: Mapping[str, str], scan: ScannedBag) -> RawLog:
        """The mapped topics from the walked records, merged by log time as rosbags merges them (ties
        by connection, then file order)."""
        assert scan.salvage is not None
        raws = {}
        for topic in set(mapping.values()):
            conns = [c for c in scan.connections.values() if c.topic == topic]
            times = np.array([t for c in conns for t in scan.times[c.id]], dtype=np.int64)
            rank = np.concatenate([np.full(len(scan.times[c.id]), k) for k, c in enumerate(conns)])
            order = np.lexsort((np.arange(len(times)), rank, times))
            payloads = [p for c in conns for p in scan.payloads[c.id]]
            raws[topic] = RawTopic(
                topic=topic,
                msgtype=conns[0].msgtype,
                message_encoding="ros1",
                schema_encoding="ros1msg",
                schema_data=conns[0].msgdef.encode(),
                payloads=[payloads[i] for i in order],
                log_ns=times[order],
            )
        warning = (
            f"{self.path}: the bag has no usable index (the recording was cut off, e.g. by power loss): "
            f"{scan.salvage.describe()}; analysing what was read (nothing was written into the bag)"
        )
        return build_rawlog(str(self.path), mapping, raws, self.channels, warnings=[warning], fast=self.fast,
                            salvage=scan.salvage)  # fmt: skip

    def _read_fast(
        self, topics: list[str], window: LogWindow | None = None, tf: TfCollector | None = None,
        raw: dict[str, tuple[list[int], list[bytes]]] | None = None,
        joints: dict[str, JointCollector] | None = None,
    ) -> dict[str, tuple[Decoded, bytes] | None]:  # fmt: skip
        """The numpy chunk walk (rosbag1_fast) for the topics it can take; None for the others, and
        for all of them if the bag is not laid out as its index says (the generic reader then
        reports what is wrong)."""
        try:
            assert self._index is not None
            if not (topics or tf is not None or raw or joints):
                return {}  # nothing to walk the chunks for (e.g. /robot_description alone)
            return read_fast(self._index, topics, window, tf, raw, joints)
        except Declined:
            if tf is not None:
                raise TfRepass from None  # everything the generic way, TF too
            if raw:
                raw.clear()  # the gathered topics too
            if joints:
                joints.clear()
            return {}
        except (*_READ_ERRORS, struct.error) as err:
            raise InputError(
                f"{self.path}: cannot read the bag's chunks ({type(err).__name__}: {err}); the bag is damaged"
            ) from err


def open_rosbag1(path: Path, channels: ChannelParams) -> Rosbag1Log:
    return Rosbag1Log(path, channels)
