"""Batch decoding of fixed-layout messages with numpy: the fast path beside the generic decoder.

The messages vsfs reads (Imu, WrenchStamped, PointStamped, Vector3Stamped) have one variable-length
field, `header.frame_id`. Messages that share its length share one byte layout, so a group of them is a
numpy structured array over the concatenated payloads: no per-message Python.

`decode_batch` returns None whenever anything is unusual (big-endian CDR, another encapsulation, a size
that does not match the layout, an unknown type); the caller then uses the generic decoder, which gives
identical values for the messages this module accepts (tested against rosbags).

CDR (ROS 2): 4-byte encapsulation header (0x00 0x01 = CDR little-endian), then the data; alignment of
primitives is relative to the byte after the encapsulation header. Header = int32 sec, uint32 nanosec,
uint32 string length (incl. NUL), chars; the float64 body is aligned to 8.
ROS 1: no encapsulation, packed, little-endian. Header = uint32 seq, uint32 secs, uint32 nsecs,
uint32 string length (no NUL), chars; then the float64 body.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from vsfs_cli.readers.messages import normalize_msgtype

Encoding = Literal["cdr", "ros1"]
Batch = Sequence[bytes] | tuple[object, NDArray[np.integer], NDArray[np.integer]]

# Per type: number of float64 in the body after the header, and output name -> float64 index in it.
_IMU = {
    # orientation x, y, z, w; orientation_covariance[9]; angular_velocity[3] + cov[9];
    # linear_acceleration[3] (index 25..27) + cov[9]
    "n": 37,
    "fields": {
        "ax": 25, "ay": 26, "az": 27,
        "wx": 13, "wy": 14, "wz": 15,
        "qw": 3, "qx": 0, "qy": 1, "qz": 2,
        "orientation_cov0": 4,
    },
}  # fmt: skip
_WRENCH = {"n": 6, "fields": {"fx": 0, "fy": 1, "fz": 2, "tx": 3, "ty": 4, "tz": 5}}
_POINT = {"n": 3, "fields": {"x": 0, "y": 1, "z": 2}}

LAYOUTS: dict[str, dict[str, object]] = {
    "sensor_msgs/msg/Imu": _IMU,
    "geometry_msgs/msg/WrenchStamped": _WRENCH,
    "geometry_msgs/msg/PointStamped": _POINT,
    "geometry_msgs/msg/Vector3Stamped": _POINT,
}

_CDR_PREFIX = 16  # encapsulation (4) + sec (4) + nanosec (4) + string length (4)
_ROS1_PREFIX = 16  # seq (4) + secs (4) + nsecs (4) + string length (4)


def schema_types(schema_encoding: str, schema_data: bytes, msgtype: str) -> dict[str, Any] | None:
    """rosbags' type definitions from a schema's text (ros2msg or ros1msg naming `msgtype`, or ros2idl,
    which names its own), for the layout checks that decide a fast path; None if it does not parse
    (the check then declines, and the generic decoder says what is wrong)."""
    from rosbags.typesys import get_types_from_idl, get_types_from_msg

    try:
        text = schema_data.decode("utf-8")
        return dict(
            get_types_from_idl(text) if schema_encoding == "ros2idl" else get_types_from_msg(text, msgtype)
        )
    except Exception:
        return None


def supports(msgtype: str) -> bool:
    return normalize_msgtype(msgtype) in LAYOUTS


def field_names(msgtype: str) -> tuple[str, ...]:
    layout = LAYOUTS[normalize_msgtype(msgtype)]
    return tuple(layout["fields"])  # type: ignore[arg-type]


def _as_buffer(payloads: Batch) -> tuple[NDArray[np.uint8], NDArray[np.int64], NDArray[np.int64]] | None:
    if (
        isinstance(payloads, tuple)
        and len(payloads) == 3
        and not isinstance(payloads[1], bytes | bytearray | memoryview)
    ):
        buffer, offsets, lengths = payloads
    else:
        seq = list(payloads)
        lengths = np.fromiter((len(p) for p in seq), dtype=np.int64, count=len(seq))
        offsets = np.zeros(len(seq), dtype=np.int64)
        np.cumsum(lengths[:-1], out=offsets[1:])
        buffer = b"".join(seq)
    try:
        buf = np.frombuffer(buffer, dtype=np.uint8)  # type: ignore[call-overload]
    except (TypeError, ValueError):
        return None
    offs = np.asarray(offsets, dtype=np.int64)
    lens = np.asarray(lengths, dtype=np.int64)
    if offs.shape != lens.shape or offs.ndim != 1:
        return None
    if len(offs) and (offs.min() < 0 or int((offs + lens).max()) > len(buf)):
        return None
    return buf, offs, lens


def _u32_at(buf: NDArray[np.uint8], pos: NDArray[np.int64]) -> NDArray[np.int64]:
    """Little-endian uint32 at each position (a view with one u32 starting at every byte: one gather)."""
    u32 = np.ndarray((len(buf) - 3,), dtype="<u4", buffer=buf, strides=(1,))
    return u32[pos].astype(np.int64)


def _distinct(values: NDArray[np.int64]) -> list[int]:
    """np.unique(values) as a list; the common case, all equal, without its sort."""
    if values.min() == values.max():
        return [int(values[0])]
    return np.unique(values).tolist()  # type: ignore[no-any-return]


def decode_batch(
    msgtype: str,
    payloads: Batch,
    encoding: Encoding = "cdr",
    out: Mapping[str, np.ndarray] | None = None,
) -> dict[str, NDArray[np.float64] | NDArray[np.int64]] | None:
    """Decode many messages of one type at once.

    payloads: a sequence of serialized messages, or (buffer, offsets, lengths) with message i at
    buffer[offsets[i] : offsets[i] + lengths[i]].
    Returns {"header_ns": int64 (n,), <field>: float64 (n,), ...} in input order, field names as in
    `field_names(msgtype)` (signals.ROLE_FIELDS names, plus `orientation_cov0` and `z`), or None when the
    batch is not in the fixed layout this module knows (the caller must then use the generic decoder).
    out: arrays of length n (at least those keys) to write the result into instead of new ones, e.g.
    slices of a reader's preallocated columns; untouched when the batch is declined.
    """
    layout = LAYOUTS.get(normalize_msgtype(msgtype))
    if layout is None or encoding not in ("cdr", "ros1"):
        return None
    got = _as_buffer(payloads)
    if got is None:
        return None
    buf, offs, lens = got
    n = len(offs)
    nbody: int = layout["n"]  # type: ignore[assignment]
    fields: dict[str, int] = layout["fields"]  # type: ignore[assignment]
    if n == 0:
        return _output(fields, 0, out)
    if int(lens.min()) < 16:
        return None
    if encoding == "cdr":
        # 0x00 0x01: CDR little-endian (0x00 0x00 would be big-endian; anything else: not plain CDR).
        u16 = np.ndarray((len(buf) - 1,), dtype=">u2", buffer=buf, strides=(1,))
        if not np.all(u16[offs] == 0x0001):
            return None
        strlen = _u32_at(buf, offs + 12)
        # The body starts at (12 + strlen) relative to the data start, aligned to 8.
        pad = (-(12 + strlen)) % 8
        expected = _CDR_PREFIX + strlen + pad + 8 * nbody
    else:
        strlen = _u32_at(buf, offs + 12)
        pad = np.zeros_like(strlen)
        expected = _ROS1_PREFIX + strlen + 8 * nbody
    if not np.array_equal(expected, lens):
        return None
    out = _output(fields, n, out)
    uniq = _distinct(strlen)
    single = len(uniq) == 1
    for slen in uniq:
        idx = None if single else np.flatnonzero(strlen == slen)
        group_offs = offs if idx is None else offs[idx]
        ppad = int(pad[0] if idx is None else pad[idx[0]])
        body = _CDR_PREFIX + slen + ppad if encoding == "cdr" else _ROS1_PREFIX + slen
        itemsize = body + 8 * nbody
        stamp = 4  # cdr: after the encapsulation header; ros1: after seq
        dt = np.dtype(
            {
                "names": ["sec", "nsec", *fields],
                "formats": ["<i4" if encoding == "cdr" else "<u4", "<u4"] + ["<f8"] * len(fields),
                "offsets": [stamp, stamp + 4] + [body + 8 * k for k in fields.values()],
                "itemsize": itemsize,
            }
        )
        rows = _rows(buf, group_offs, itemsize, dt)
        stamps = rows["sec"].astype(np.int64) * 1_000_000_000 + rows["nsec"].astype(np.int64)
        if idx is None:
            out["header_ns"][:] = stamps
            for name in fields:
                out[name][:] = rows[name]
        else:
            out["header_ns"][idx] = stamps
            for name in fields:
                out[name][idx] = rows[name]
    return out


def _output(
    fields: Mapping[str, int],
    n: int,
    out: Mapping[str, np.ndarray] | None,
) -> dict[str, NDArray[np.float64] | NDArray[np.int64]]:
    if out is not None:
        if any(out[k].shape != (n,) for k in ("header_ns", *fields)):
            raise ValueError(f"decode_batch: out arrays must have shape ({n},)")
        return {k: out[k] for k in ("header_ns", *fields)}
    new = {name: np.empty(n, dtype=np.float64) for name in fields}
    return {"header_ns": np.empty(n, dtype=np.int64), **new}


def _rows(buf: NDArray[np.uint8], offs: NDArray[np.int64], itemsize: int, dt: np.dtype) -> NDArray:  # type: ignore[type-arg]
    """The messages at offs as a structured array: zero-copy when evenly spaced, else one row gather."""
    n = len(offs)
    if n == 1 or (n > 1 and np.all(np.diff(offs) == offs[1] - offs[0]) and offs[1] - offs[0] >= itemsize):
        stride = int(offs[1] - offs[0]) if n > 1 else itemsize
        return np.ndarray((n,), dtype=dt, buffer=buf, offset=int(offs[0]), strides=(stride,))
    # A view with one (overlapping) void record starting at every byte; fancy indexing it is one memcpy
    # per message (≈10M msg/s here), no n*itemsize index array.
    void = np.dtype((np.void, itemsize))
    starts = np.ndarray((len(buf) - itemsize + 1,), dtype=void, buffer=buf, strides=(1,))
    return starts[offs].view(dt)


def header_frame_id(payload: bytes, encoding: Encoding = "cdr") -> str | None:
    """`header.frame_id` of one stamped message, read at its fixed place (None where the generic
    decoder must read it: big-endian or other CDR, a length that leaves the payload, bad UTF-8).
    Building a generic decoder only for this costs ~10 ms per topic."""
    if encoding not in ("cdr", "ros1") or (encoding == "cdr" and payload[:2] != b"\x00\x01"):
        return None
    if len(payload) < 16:
        return None
    size = int.from_bytes(payload[12:16], "little")
    if encoding == "cdr":
        if size < 1 or 16 + size > len(payload) or payload[15 + size] != 0:
            return None
        size -= 1  # CDR strings end with a NUL
    elif 16 + size > len(payload):
        return None
    try:
        return payload[16 : 16 + size].decode("utf-8")
    except UnicodeDecodeError:
        return None
