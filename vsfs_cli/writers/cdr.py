"""Vectorized CDR for fixed-layout stamped ROS 2 messages.

A message whose only variable part is `header.frame_id` has a fixed layout once the frame id is known,
so a whole series serializes as one numpy structured array (about 100 times faster than a per-message
serializer). The layouts follow XCDR1 little endian as rclcpp and rosbags write it: a 4-byte
encapsulation header, then each primitive aligned to min(size, 8) relative to the end of that header.
`tests/writers/test_cdr.py` checks every layout byte for byte against rosbags' `serialize_cdr`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

CDR_LE = (0, 1, 0, 0)  # encapsulation: plain CDR, little endian
Body = Sequence[tuple[str, str, int]]  # (field, numpy scalar format, count)

WRENCH_BODY: Body = (("force", "<f8", 3), ("torque", "<f8", 3))
POINT_BODY: Body = (("point", "<f8", 3),)
IMU_BODY: Body = (
    ("orientation", "<f8", 4),  # x, y, z, w
    ("orientation_covariance", "<f8", 9),
    ("angular_velocity", "<f8", 3),
    ("angular_velocity_covariance", "<f8", 9),
    ("linear_acceleration", "<f8", 3),
    ("linear_acceleration_covariance", "<f8", 9),
)
# vsfs_msgs/msg/Contact (see mcap_writer.CONTACT_MSG)
CONTACT_BODY: Body = (
    ("left", "u1", 1),
    ("right", "u1", 1),
    ("phase", "u1", 1),
    ("slip_left", "u1", 1),
    ("slip_right", "u1", 1),
    ("alpha", "<f8", 1),
)

# vsfs_msgs/msg/FootSlip: the fused detector's evidence of one foot at one grid step
FOOT_SLIP_BODY: Body = (
    ("velocity", "<f8", 3),
    ("speed", "<f8", 1),
    ("traction", "<f8", 1),
    ("score", "<f8", 1),
    ("slipping", "u1", 1),
)


# std_msgs/msg/Float64: no header, so a plot of `.data` needs no transform
FLOAT64_BODY: Body = (("data", "<f8", 1),)


def stamped_dtype(frame_id: str | None, body: Body) -> np.dtype:
    """The packed dtype of one `std_msgs/Header header` + `body` message, itemsize = message length.
    frame_id None: a message without a header (just the body, e.g. std_msgs/msg/Float64)."""
    names: list[str]
    formats: list[object]
    if frame_id is None:
        names, formats, offsets, pos = ["encap"], [("u1", 4)], [0], 0
    else:
        frame = frame_id.encode() + b"\0"
        names = ["encap", "sec", "nanosec", "frame_len", "frame_id"]
        formats = [("u1", 4), "<i4", "<u4", "<u4", f"S{len(frame)}"]
        offsets = [0, 4, 8, 12, 16]
        pos = 12 + len(frame)  # relative to the end of the encapsulation header
    for name, fmt, count in body:
        size = np.dtype(fmt).itemsize
        align = min(size, 8)
        pos = -(-pos // align) * align
        names.append(name)
        formats.append(fmt if count == 1 else (fmt, (count,)))
        offsets.append(pos + 4)
        pos += size * count
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": pos + 4})


def stamped(stamp_ns: NDArray[np.int64], frame_id: str, body: Body) -> NDArray[np.void]:
    """An array of messages with encapsulation and header filled; the caller fills the body fields."""
    out = np.zeros(len(stamp_ns), dtype=stamped_dtype(frame_id, body))
    out["encap"] = CDR_LE
    sec, nsec = np.divmod(np.asarray(stamp_ns, dtype=np.int64), 1_000_000_000)
    if len(sec) and (sec.min() < -(2**31) or sec.max() >= 2**31):
        raise ValueError("stamp outside the int32 seconds range of builtin_interfaces/Time")
    out["sec"] = sec
    out["nanosec"] = nsec
    out["frame_len"] = len(frame_id.encode()) + 1
    out["frame_id"] = frame_id.encode()
    return out


def xyz(xy: NDArray[np.float64], z: NDArray[np.float64] | float = 0.0) -> NDArray[np.float64]:
    """(N, 2) horizontal vectors plus a z column -> (N, 3)."""
    out = np.empty((len(xy), 3))
    out[:, :2] = xy
    out[:, 2] = z
    return out


@dataclass(frozen=True)
class Planar:
    """(N, 2) horizontal vectors and a z (an (N,) column or one value) for a Vector3 / Point field,
    laid out a block of rows at a time (`rows`): `xyz` of an hour's grid is 86 MB a series, and the
    writer has a dozen of them."""

    xy: NDArray[np.float64]
    z: NDArray[np.float64] | float = 0.0

    def __len__(self) -> int:
        return len(self.xy)

    def rows(self, a: int, b: int) -> NDArray[np.float64]:
        """`xyz(xy, z)[a:b]`, built for those rows only."""
        z = self.z if isinstance(self.z, float | int) else self.z[a:b]
        return xyz(self.xy[a:b], z)


def wrench(stamp_ns: NDArray[np.int64], frame_id: str, force: NDArray[np.float64]) -> NDArray[np.void]:
    """geometry_msgs/msg/WrenchStamped with force (N, 3) and zero torque."""
    msgs = stamped(stamp_ns, frame_id, WRENCH_BODY)
    msgs["force"] = force
    return msgs


def point(stamp_ns: NDArray[np.int64], frame_id: str, p: NDArray[np.float64]) -> NDArray[np.void]:
    """geometry_msgs/msg/PointStamped with point (N, 3)."""
    msgs = stamped(stamp_ns, frame_id, POINT_BODY)
    msgs["point"] = p
    return msgs


def as_bytes(msgs: NDArray[np.void]) -> NDArray[np.uint8]:
    """(N,) messages -> (N, itemsize) bytes, one row per message."""
    return np.ascontiguousarray(msgs).view(np.uint8).reshape(len(msgs), msgs.dtype.itemsize)
