"""The one place vsfs uses internals of rosbags (pinned <0.12 in pyproject): its readers' private hooks.

- ROS 2 sqlite3: `QuickReader` is rosbags' rosbag2 `Reader` whose sqlite3 storage plugin overrides the
  private `Sqlite3Reader._open` to read only the topics and message-definitions tables (rosbags counts
  every topic's messages when it opens: ~0.5 s per 1M messages); it builds rosbags' own `Connection`
  tuples, registered through the `STORAGE_PLUGINS` class dicts of `Reader` and `DirectoryReader`.
- ROS 1: `IndexingReader` is rosbags' rosbag1 `Reader` whose `read_index_data(pos, indexes)` hook (called
  for every index data record while it opens) hands the record to `on_index_data(pos, stream)`, with the
  reader's private stream `bio` at the record; `stream(reader)` and `chunk_positions(reader)` give the
  fast path the stream and the chunks rosbags found. The read meter (metering.opened_by_us) relies on
  rosbags opening the bag by `path.open("rb")` on the path it is given, so a counting path counts.

tests/readers/test_compat_rosbags.py checks every one of these names and signatures, and that
QuickReader's connections equal rosbags' own, so a rosbags upgrade that changes them fails loudly.
"""

from __future__ import annotations

from typing import Any, BinaryIO

from rosbags.interfaces import Connection, ConnectionExtRosbag2, MessageDefinition, MessageDefinitionFormat
from rosbags.rosbag1 import Reader as Rosbag1Reader
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.reader import DirectoryReader
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader

_FORMATS = {"ros2msg": MessageDefinitionFormat.MSG, "ros2idl": MessageDefinitionFormat.IDL}


class _QuickSqlite3(Sqlite3Reader):
    """rosbags' sqlite3 storage without the message counts (see the module docstring)."""

    def _open(self) -> None:
        assert self.dbconn is not None
        db = self.dbconn
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if not {"messages", "topics"} <= tables:
            raise ReaderError(f"Cannot open database {self.path} or database missing tables.")
        columns = {r[1] for r in db.execute("PRAGMA table_info(topics)")}
        # rosbags' schema detection: the schema table, else the topics table's columns
        if "schema" in tables:
            row = db.execute("SELECT schema_version FROM schema").fetchone()
            schema = row[0] if row else -1
        else:
            schema = 2 if "offered_qos_profiles" in columns else 1
        defs: dict[str, tuple[str, str]] = {}  # the first definition of each type, as rosbags takes it
        if schema >= 4:
            q = "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions ORDER BY id"
            for name, enc, text in db.execute(q):
                defs.setdefault(name, (enc, text))

        def msgdef(msgtype: str) -> MessageDefinition:
            if msgtype not in defs:
                return MessageDefinition(MessageDefinitionFormat.NONE, "")
            enc, text = defs[msgtype]
            return MessageDefinition(_FORMATS[enc], text)  # KeyError on another encoding, as rosbags

        qos = "offered_qos_profiles" if schema >= 2 else "''"
        digest = "type_description_hash" if schema >= 4 else "''"
        q = f"SELECT id, name, type, serialization_format, {qos}, {digest} FROM topics ORDER BY id"
        self.schema = schema
        self.connections = [
            Connection(cid, topic, msgtype, msgdef(msgtype), digest_, 0,
                       ConnectionExtRosbag2(fmt, parse_qos(profiles) if schema >= 2 else []), self)
            for cid, topic, msgtype, fmt, profiles, digest_ in db.execute(q)
        ]  # fmt: skip


class _QuickDirectory(DirectoryReader):
    STORAGE_PLUGINS = {**DirectoryReader.STORAGE_PLUGINS, "sqlite3": _QuickSqlite3}  # noqa: RUF012 (rosbags' own)


class QuickReader(Reader):
    """rosbags' rosbag2 Reader of a bag directory whose sqlite3 storages open without counting."""

    STORAGE_PLUGINS = {**Reader.STORAGE_PLUGINS, "dir": _QuickDirectory}  # noqa: RUF012 (rosbags' own)


class IndexingReader(Rosbag1Reader):
    """rosbags' rosbag1 Reader that hands every index data record to `on_index_data` instead of
    building one IndexData object per message; its own `indexes` stay empty."""

    def read_index_data(self, pos: int, indexes: object) -> None:  # rosbags' private hook
        assert self.bio is not None  # open: rosbags calls this while reading the index
        self.on_index_data(pos, self.bio)

    def on_index_data(self, pos: int, stream: BinaryIO) -> None:
        raise NotImplementedError


def stream(reader: Rosbag1Reader) -> Any:
    """The open bag's file object (rosbags' private `bio`)."""
    return reader.bio
