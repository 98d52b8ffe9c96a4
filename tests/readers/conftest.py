"""Small MCAP fixtures written with the mcap Writer and rosbags' CDR serializer (no simulator)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer
from rosbags.typesys import Stores, get_typestore

STORE = get_typestore(Stores.ROS2_HUMBLE)
T = STORE.types
IMU = "sensor_msgs/msg/Imu"
WRENCH = "geometry_msgs/msg/WrenchStamped"
POINT = "geometry_msgs/msg/PointStamped"


def _header(stamp_ns: int) -> Any:
    stamp = T["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    return T["std_msgs/msg/Header"](stamp=stamp, frame_id="base_link")


def _vec(x: float, y: float, z: float) -> Any:
    return T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))


def imu_msg(
    stamp_ns: int, acc: Sequence[float], quat: Sequence[float] = (1, 0, 0, 0), cov0: float = 0.0
) -> Any:
    w, x, y, z = (float(v) for v in quat)
    cov = np.zeros(9)
    cov[0] = cov0
    return T[IMU](
        header=_header(stamp_ns),
        orientation=T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
        orientation_covariance=cov,
        angular_velocity=_vec(0, 0, 0),
        angular_velocity_covariance=np.zeros(9),
        linear_acceleration=_vec(*acc),
        linear_acceleration_covariance=np.zeros(9),
    )


def wrench_msg(stamp_ns: int, force: Sequence[float], torque: Sequence[float] = (0, 0, 0)) -> Any:
    wrench = T["geometry_msgs/msg/Wrench"](force=_vec(*force), torque=_vec(*torque))
    return T[WRENCH](header=_header(stamp_ns), wrench=wrench)


def point_msg(stamp_ns: int, x: float, y: float) -> Any:
    return T[POINT](
        header=_header(stamp_ns), point=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0)
    )


@dataclass
class Topic:
    """A topic to write: its type and (log_ns, message) pairs; raw bytes are written as they are."""

    msgtype: str
    messages: list[tuple[int, Any]]
    encoding: str = "cdr"


def write_mcap(
    path: Path,
    topics: dict[str, Topic],
    metadata: dict[str, dict[str, str]] | None = None,
    **writer_options: Any,
) -> Path:
    """Write topics (interleaved in log-time order) and metadata records; writer_options go to Writer."""
    writer_options.setdefault("compression", CompressionType.ZSTD)
    with path.open("wb") as f:
        w = Writer(f, **writer_options)
        w.start(profile="ros2", library="vsfs-tests")
        ids = {}
        schemas: dict[str, int] = {}
        for name, topic in topics.items():
            if topic.msgtype not in schemas:
                text = STORE.generate_msgdef(topic.msgtype, ros_version=2)[0] if topic.msgtype in T else ""
                schemas[topic.msgtype] = w.register_schema(topic.msgtype, "ros2msg", text.encode())
            ids[name] = w.register_channel(name, topic.encoding, schemas[topic.msgtype])
        stream = sorted(
            ((t, name, msg) for name, topic in topics.items() for t, msg in topic.messages),
            key=lambda item: item[0],
        )
        for seq, (t, name, msg) in enumerate(stream):
            data = msg if isinstance(msg, bytes) else bytes(STORE.serialize_cdr(msg, topics[name].msgtype))
            w.add_message(ids[name], log_time=t, data=data, publish_time=t, sequence=seq)
        for record, values in (metadata or {}).items():
            w.add_metadata(record, values)
        w.finish()
    return path


T0 = 1_700_000_000_000_000_000  # an absolute epoch, so int64 ns precision matters


def biped_topics(n: int = 200, period_ns: int = 1_000_000, lag_ns: int = 300_000) -> dict[str, Topic]:
    """A standard four-topic log: header stamps on the period, log times `lag_ns` later."""
    stamps = [T0 + k * period_ns for k in range(n)]

    def topic(msgtype: str, make: Callable[[int, int], Any]) -> Topic:
        return Topic(msgtype, [(s + lag_ns, make(k, s)) for k, s in enumerate(stamps)])

    return {
        "/imu/data": topic(IMU, lambda k, s: imu_msg(s, (k, -k, 9.8 + k), (1, 0, 0, 0))),
        "/left_foot/wrench": topic(WRENCH, lambda k, s: wrench_msg(s, (k, 2 * k, 300), (1, 2, 3))),
        "/right_foot/wrench": topic(WRENCH, lambda k, s: wrench_msg(s, (-k, 0, 100), (4, 5, 6))),
        "/zmp": topic(POINT, lambda k, s: point_msg(s, 0.001 * k, -0.002 * k)),
    }


@pytest.fixture
def mcap_file(tmp_path: Path) -> Callable[..., Path]:
    """mcap_file(topics=None, name="log.mcap", metadata=None, **writer_options) -> path."""

    def make(topics: dict[str, Topic] | None = None, name: str = "log.mcap", **kw: Any) -> Path:
        return write_mcap(tmp_path / name, biped_topics() if topics is None else topics, **kw)

    return make


class Ros:
    """The helpers above, for tests (a fixture, so tests need not import conftest)."""

    IMU, WRENCH, POINT, T0 = IMU, WRENCH, POINT, T0
    Topic = Topic
    imu = staticmethod(imu_msg)
    wrench = staticmethod(wrench_msg)
    point = staticmethod(point_msg)
    biped_topics = staticmethod(biped_topics)
    write_mcap = staticmethod(write_mcap)


@pytest.fixture
def ros() -> type[Ros]:
    return Ros
