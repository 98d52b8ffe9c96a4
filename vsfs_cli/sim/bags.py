"""Simulations as ROS bags and as MCAP with the ROS 1 profile or JSON channels, so every input
format can be tested with the same data (logfiles.LOG_FORMATS names them).

Bags are written with rosbags' writers (`rosbags.rosbag1.Writer`, `rosbags.rosbag2.Writer`), every
log atomically: into a temporary name beside the target, then renamed.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from vsfs_cli.sim.lipm import Simulation
from vsfs_cli.sim.rosmsgs import ros_messages, simulation_metadata
from vsfs_cli.writers.atomic import atomic_path, staging_dir


def _ros1_store() -> Any:
    """Noetic's types plus tf2_msgs/TFMessage, which rosbags' Noetic store lacks."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    if "tf2_msgs/msg/TFMessage" not in store.types:
        store.register(
            get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage")
        )
    return store


def _ros1_name(msgtype: str) -> str:
    return msgtype.replace("/msg/", "/")


@contextlib.contextmanager
def _atomic_dir(path: Path) -> Iterator[Path]:
    """A directory of the same name inside a staging folder beside `path` (rosbag2 names its storage
    files after the directory), moved onto `path` (replacing it) if the block succeeds. The staging
    folder is writers.atomic's (host and pid in its name), so `remove_dead_staging` tells a killed
    writer's leftovers from a live one's here as in an analysis's --out."""
    with staging_dir(path.parent, path.name) as parent:
        yield parent / path.name
        if path.exists():
            shutil.rmtree(path)
        os.replace(parent / path.name, path)


def _fill(writer: Any, sim: Simulation, store: Any, serialize: Callable[[Any, str], Any]) -> None:
    """Open a rosbags Writer (ROS 1 or 2: the same calls), add a connection per channel, write every
    message serialized by `serialize` (ROS 1 or CDR), close it."""
    writer.open()
    conns = {
        ch.topic: writer.add_connection(ch.topic, ch.msgtype, typestore=store) for ch in sim.channels.values()
    }
    for topic, msgtype, log_ns, msg in ros_messages(sim, store):
        writer.write(conns[topic], log_ns, bytes(serialize(msg, msgtype)))
    writer.close()


# --- ROS 1 bags -----------------------------------------------------------------------------------


def _rosbag1(sim: Simulation, path: Path, compression: str | None) -> None:
    from rosbags.rosbag1 import Writer

    store = _ros1_store()
    with atomic_path(path, create=False) as tmp:
        writer = Writer(tmp)
        if compression:
            writer.set_compression(getattr(Writer.CompressionFormat, compression))
        _fill(writer, sim, store, store.serialize_ros1)


def write_rosbag1(sim: Simulation, path: Path) -> None:
    """ROS 1 bag with lz4 chunks."""
    _rosbag1(sim, path, "LZ4")


def write_rosbag1_bz2(sim: Simulation, path: Path) -> None:
    _rosbag1(sim, path, "BZ2")


def write_rosbag1_plain(sim: Simulation, path: Path) -> None:
    _rosbag1(sim, path, None)


# --- ROS 2 bags -----------------------------------------------------------------------------------


def _rosbag2(sim: Simulation, path: Path, storage: str, compress: bool) -> None:
    with _atomic_dir(path) as tmp:
        _write_rosbag2(sim, tmp, storage, compress)


def _write_rosbag2(sim: Simulation, folder: Path, storage: str, compress: bool) -> None:
    """The bag directory `folder` (not there yet), written in place."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.writer import CompressionFormat, CompressionMode  # type: ignore[attr-defined]
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    writer = Writer(folder, version=9, storage_plugin=getattr(StoragePlugin, storage))
    if compress:
        writer.set_compression(CompressionMode.FILE, CompressionFormat.ZSTD)
    _fill(writer, sim, store, store.serialize_cdr)


def write_rosbag2_sqlite3(sim: Simulation, path: Path) -> None:
    _rosbag2(sim, path, "SQLITE3", compress=False)


def write_rosbag2_mcap(sim: Simulation, path: Path) -> None:
    _rosbag2(sim, path, "MCAP", compress=False)


def write_rosbag2_sqlite3_zstd(sim: Simulation, path: Path) -> None:
    """sqlite3 storage, the file zstd-compressed (rosbag2's file compression mode)."""
    _rosbag2(sim, path, "SQLITE3", compress=True)


def write_rosbag2_mcap_zstd(sim: Simulation, path: Path) -> None:
    _rosbag2(sim, path, "MCAP", compress=True)


def write_db3(sim: Simulation, path: Path) -> None:
    """A bare .db3 (the sqlite3 file of a ROS 2 bag, without its metadata.yaml)."""
    with staging_dir(path.parent, path.name) as tmp:  # the bag beside its target, then its .db3 moved
        _write_rosbag2(sim, tmp / path.stem, "SQLITE3", compress=False)
        os.replace(next((tmp / path.stem).glob("*.db3")), path)


# --- MCAP, ROS 1 profile and JSON -----------------------------------------------------------------


def _mcap(sim: Simulation, path: Path, profile: str) -> None:
    from mcap.writer import CompressionType, Writer
    from rosbags.typesys import Stores, get_typestore

    ros1 = profile == "ros1"
    store = _ros1_store() if ros1 else get_typestore(Stores.ROS2_HUMBLE)
    with atomic_path(path, create=False) as tmp, tmp.open("wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="ros1" if ros1 else "", library="vsfs simulate")
        ids: dict[str, int] = {}
        for ch in sim.channels.values():
            if ros1:
                msgdef, _ = store.generate_msgdef(ch.msgtype, ros_version=1)
                sid = writer.register_schema(_ros1_name(ch.msgtype), "ros1msg", msgdef.encode())
                ids[ch.topic] = writer.register_channel(ch.topic, "ros1", sid)
            else:
                schema = json.dumps({"type": "object", "title": ch.msgtype}).encode()
                sid = writer.register_schema(ch.msgtype, "jsonschema", schema)
                ids[ch.topic] = writer.register_channel(ch.topic, "json", sid)
        for topic, msgtype, log_ns, msg in ros_messages(sim, store):
            data = bytes(store.serialize_ros1(msg, msgtype)) if ros1 else _json(msg)
            writer.add_message(ids[topic], log_time=log_ns, data=data, publish_time=log_ns)
        writer.add_metadata("vsfs", sim.metadata)
        writer.add_metadata("vsfs_simulation", simulation_metadata(sim))
        writer.finish()


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _json(msg: Any) -> bytes:
    # repr-exact floats: json.dumps writes the shortest text that reads back to the same double
    return json.dumps(_plain(msg), separators=(",", ":")).encode()


def write_mcap_ros1(sim: Simulation, path: Path) -> None:
    _mcap(sim, path, "ros1")


def write_mcap_json(sim: Simulation, path: Path) -> None:
    _mcap(sim, path, "json")
