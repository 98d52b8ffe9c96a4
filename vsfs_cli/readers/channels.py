"""Raw payloads of the mapped topics -> a RawLog, the same way for every format.

A reader gathers, per mapped topic, a `RawTopic` (payloads, log times, encoding and schema) and calls
`build_rawlog`. Decoding goes through the one hook, `cdr.decoder_for`; TF topics become `Transforms`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from vsfs_cli.errors import InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import F64, I64, Channel, RawLog, Salvage, Transforms
from vsfs_cli.readers.cdr import Payload, decode_all, decoder_for, first_frame_id, message_decoder
from vsfs_cli.readers.fast import fastcdr
from vsfs_cli.readers.messages import fill_missing_stamps, normalize_msgtype, resolve_paths

TF_ROLES = ("tf", "tf_static")
UNSTAMPED_OK = ("geometry_msgs/msg/Wrench",)  # types without a header: log time is expected


@dataclass(frozen=True)
class RawTopic:
    """One topic's messages as stored: payloads in log order, their log times, how to decode them."""

    topic: str
    msgtype: str
    message_encoding: str
    schema_encoding: str
    schema_data: bytes
    payloads: Sequence[Payload]
    log_ns: I64


def decode_channel(
    raw: RawTopic, role: str, channels: ChannelParams, fast: bool = True
) -> tuple[Channel, str]:
    """The channel of one role, and a warning ('' if none). InputError with the topic named.
    fast: allow the numpy decoder for fixed-layout types at their default paths (False: generic only)."""
    where = f"topic {raw.topic!r} ({role})"
    custom = channels.paths_of(role)
    try:
        paths = resolve_paths(raw.msgtype, role, custom)
    except KeyError as err:
        raise InputError(
            f"{where} is {raw.msgtype}, which vsfs does not know: give its field paths, e.g. "
            f'[channels] {role} = {{ topic = "{raw.topic}", {err.args[0]} = "path.to.field" }}'
        ) from err
    try:
        decode = decoder_for(raw.message_encoding, raw.msgtype, raw.schema_encoding, raw.schema_data, paths,
                             fast=fast and not custom)  # fmt: skip
        header_ns, fields = decode(raw.payloads)
        frame = first_frame_id(
            message_decoder(raw.message_encoding, raw.msgtype, raw.schema_encoding, raw.schema_data),
            raw.payloads[0],
        )
    except InputError as err:
        raise InputError(f"{where}: {err}") from err
    header_ns, filled = fill_missing_stamps(header_ns, raw.log_ns)
    warning = ""
    if filled and normalize_msgtype(raw.msgtype) not in UNSTAMPED_OK and "stamp" in paths:
        warning = f"{raw.topic}: messages without header stamp use the log time"
    elif "stamp" not in paths and normalize_msgtype(raw.msgtype) not in UNSTAMPED_OK:
        warning = (f"{where}: no stamp path, so the log time is used; if the message has a stamp, add "
                   f'stamp = "header.stamp" (its path) to [channels] {role}')  # fmt: skip
    msgtype = normalize_msgtype(raw.msgtype)
    return Channel(raw.topic, msgtype, header_ns, raw.log_ns, fields, frame_id=frame), warning


def _predecoded(raw: RawTopic, got: tuple[I64, I64, dict[str, F64]]) -> tuple[Channel, str]:
    header_ns, log_ns, fields = got
    header_ns, filled = fill_missing_stamps(header_ns, log_ns)
    warning = f"{raw.topic}: messages without header stamp use the log time" if filled else ""
    # the fast paths take only stamped fixed-layout types, whose frame_id sits at a known place
    frame = fastcdr.header_frame_id(bytes(raw.payloads[0]), raw.message_encoding)  # type: ignore[arg-type]
    if frame is None:
        decode = message_decoder(raw.message_encoding, raw.msgtype, raw.schema_encoding, raw.schema_data)
        frame = first_frame_id(decode, raw.payloads[0])
    return Channel(
        raw.topic, normalize_msgtype(raw.msgtype), header_ns, log_ns, fields, frame_id=frame
    ), warning


def decode_transforms(raws: Sequence[tuple[RawTopic, bool]]) -> Transforms:
    """TFMessage topics (each with: is it static) -> one table of every transform they hold."""
    stamp: list[int] = []
    log: list[int] = []
    parent: list[str] = []
    child: list[str] = []
    values: list[tuple[float, ...]] = []
    static: list[bool] = []
    for raw, is_static in raws:
        decode = message_decoder(raw.message_encoding, raw.msgtype, raw.schema_encoding, raw.schema_data)
        msgs = decode_all(decode, raw.payloads, raw.msgtype, raw.topic)
        try:
            for msg, t_log in zip(msgs, raw.log_ns.tolist(), strict=True):
                for tr in msg.transforms:
                    s, t, q = tr.header.stamp, tr.transform.translation, tr.transform.rotation
                    nsec = getattr(s, "nanosec", None)
                    stamp.append(int(s.sec) * 1_000_000_000 + int(nsec if nsec is not None else s.nsec))
                    log.append(t_log)
                    parent.append(_frame(tr.header.frame_id))
                    child.append(_frame(tr.child_frame_id))
                    values.append((t.x, t.y, t.z, q.w, q.x, q.y, q.z))
                    static.append(is_static)
        except (AttributeError, TypeError) as err:
            raise InputError(f"topic {raw.topic!r}: not a tf2_msgs/TFMessage: {err}") from err
    v = np.array(values, dtype=np.float64).reshape(-1, 7)
    stamps = np.array(stamp, dtype=np.int64)
    return Transforms(
        stamp_ns=np.where(stamps == 0, np.array(log, dtype=np.int64), stamps),
        log_ns=np.array(log, dtype=np.int64),
        parent=tuple(parent),
        child=tuple(child),
        translation=v[:, :3],
        rotation=v[:, 3:],
        static=np.array(static, dtype=bool),
    )


def _frame(name: str) -> str:
    return str(name).lstrip("/")  # tf2 frame ids carry no leading slash; ROS 1 logs often do


def build_rawlog(
    path: str,
    mapping: Mapping[str, str],
    raws: Mapping[str, RawTopic],
    channels: ChannelParams,
    metadata: Mapping[str, str] | None = None,
    warnings: Sequence[str] = (),
    decoded: Mapping[str, tuple[I64, I64, dict[str, F64]]] | None = None,
    fast: bool = True,
    salvage: Salvage | None = None,
) -> RawLog:
    """Decode the mapped topics (role -> topic) from their raw payloads. InputError naming the file.

    `decoded`: topics a fast path already decoded (header_ns, log_ns, fields at the default paths);
    their RawTopic needs only the first payload (for the frame_id).
    `fast`: see `decode_channel` (readers pass False to compare against the generic decoder).
    `salvage`: what was recovered, if the log was cut off mid-write (see signals.Salvage).
    """
    decoded = decoded or {}
    out: dict[str, Channel] = {}
    notes = list(warnings)
    tf: list[tuple[RawTopic, bool]] = []
    try:
        for role, topic in mapping.items():
            raw = raws.get(topic)
            if raw is None or len(raw.payloads) == 0:
                raise InputError(f"topic {topic!r} ({role}) has no messages")
            if role in TF_ROLES:
                tf.append((raw, role == "tf_static"))
                continue
            if topic in decoded:
                out[role], warning = _predecoded(raw, decoded[topic])
            else:
                out[role], warning = decode_channel(raw, role, channels, fast)
            if warning:
                notes.append(warning)
        transforms = decode_transforms(tf) if tf else None
    except InputError as err:
        raise InputError(f"{path}: {err}") from err
    return RawLog(path, out, dict(metadata or {}), tuple(notes), transforms, salvage)
