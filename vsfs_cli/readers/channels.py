"""Raw payloads of the mapped topics -> a RawLog, the same way for every format.

A reader gathers, per mapped topic, a `RawTopic` (payloads, log times, encoding and schema) and calls
`build_rawlog`. Decoding goes through the one hook, `cdr.decoder_for`; TF topics become `Transforms`
(`readers.transforms`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vsfs_cli.errors import InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import F64, I64, Channel, JointStates, RawLog, Salvage, Transforms
from vsfs_cli.readers import joint_states
from vsfs_cli.readers.cdr import Payload, decode_all, decoder_for, first_frame_id, message_decoder
from vsfs_cli.readers.fast import fastcdr
from vsfs_cli.readers.messages import JOINT_STATE, fill_missing_stamps, normalize_msgtype, resolve_paths
from vsfs_cli.readers.transforms import (
    TfCollector,
    configured_frames,
    frame,
    is_tf,
    prune,
    standard_tf,
    transform_row,
)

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
    """TFMessage topics (each with: is it static) -> one table of every transform they hold, through
    rosbags' generic decoder (the reference the fast path, `transforms.TfCollector`, is tested against)."""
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
                    p, c, s, row = transform_row(tr)
                    stamp.append(s)
                    log.append(t_log)
                    parent.append(frame(p))
                    child.append(frame(c))
                    values.append(row)
                    static.append(is_static)
        except (AttributeError, TypeError) as err:
            raise InputError(f"topic {raw.topic!r}: not a tf2_msgs/TFMessage: {err}") from err
    v = np.array(values, dtype=np.float64).reshape(-1, 7)
    stamps = np.array(stamp, dtype=np.int64)
    return Transforms.from_names(
        parent,
        child,
        stamp_ns=np.where(stamps == 0, np.array(log, dtype=np.int64), stamps),
        log_ns=np.array(log, dtype=np.int64),
        translation=v[:, :3],
        rotation=v[:, 3:],
        static=np.array(static, dtype=bool),
    )


def _fast_transforms(raws: Sequence[tuple[RawTopic, bool]], frames: set[str]) -> Transforms | None:
    """TF topics already in memory through `TfCollector`, as the readers' walks decode them; None
    where the generic decoder must (a non-standard schema, an edge dropped before it was needed)."""
    if not all(is_tf(r.msgtype) and standard_tf(r.message_encoding, r.schema_encoding, bytes(r.schema_data))
               for r, _ in raws):  # fmt: skip
        return None
    tf = TfCollector(frames)
    for raw, static in sorted(raws, key=lambda r: not r[1]):  # /tf_static first: it links the chains
        decode = message_decoder(raw.message_encoding, raw.msgtype, raw.schema_encoding, raw.schema_data)
        tf.topic(raw.topic, raw.message_encoding, static, decode)
        lens = np.fromiter(map(len, raw.payloads), dtype=np.int64, count=len(raw.payloads))
        offs = np.zeros_like(lens)
        np.cumsum(lens[:-1], out=offs[1:])
        buf = np.frombuffer(b"".join(raw.payloads), dtype=np.uint8)
        tf.add(raw.topic, buf, offs, lens, raw.log_ns)
    return tf.finish([r.topic for r, _ in raws])


class TfRepass(Exception):
    """The fast TF read dropped an edge that turned out to be needed (`TfCollector.finish`): the
    reader must read TF again with the generic decoder."""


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
    tf: TfCollector | None = None,
    joints: Mapping[str, joint_states.JointCollector] | None = None,
) -> RawLog:
    """Decode the mapped topics (role -> topic) from their raw payloads. InputError naming the file.

    `decoded`: topics a fast path already decoded (header_ns, log_ns, fields at the default paths);
    their RawTopic needs only the first payload (for the frame_id).
    `fast`: see `decode_channel` (readers pass False to compare against the generic decoder).
    `salvage`: what was recovered, if the log was cut off mid-write (see signals.Salvage).
    `tf`: the TF topics a fast path collected (then `raws` need no entry for them); TfRepass if it
    dropped an edge that is needed. Either way only the edges the analysis may use are kept.
    `joints`: the /joint_states topics a reader decoded in its walk (their RawTopic needs only the
    first payload, for the type).
    """
    decoded = decoded or {}
    out: dict[str, Channel] = {}
    notes = list(warnings)
    tf_raws: list[tuple[RawTopic, bool]] = []
    extra: dict[str, Any] = {}  # joint_states, robot_description (readers/kinematics_source.py)
    try:
        for role, topic in mapping.items():
            if role in TF_ROLES and tf is not None:
                if not tf.count(topic):
                    raise InputError(f"topic {topic!r} ({role}) has no messages")
                continue
            raw = raws.get(topic)
            if raw is None or len(raw.payloads) == 0:
                raise InputError(f"topic {topic!r} ({role}) has no messages")
            if role in TF_ROLES:
                tf_raws.append((raw, role == "tf_static"))
                continue
            if role in ("joint_states", "robot_description"):
                extra[role] = _joint_role(raw, role, (joints or {}).get(topic))
                continue
            if topic in decoded:
                out[role], warning = _predecoded(raw, decoded[topic])
            else:
                out[role], warning = decode_channel(raw, role, channels, fast)
            if warning:
                notes.append(warning)
        frames = configured_frames(channels) | {ch.frame_id for ch in out.values() if ch.frame_id}
        transforms = None
        if tf is not None:
            transforms = tf.finish([t for r, t in mapping.items() if r in TF_ROLES], frames)
            if transforms is None:
                raise TfRepass
        elif tf_raws:
            transforms = _fast_transforms(tf_raws, frames) if fast else None
            if transforms is None:
                transforms = prune(decode_transforms(tf_raws), frames)
    except InputError as err:
        raise InputError(f"{path}: {err}") from err
    return RawLog(path, out, dict(metadata or {}), tuple(notes), transforms, salvage, **extra)


def _decoded_once(
    raw: RawTopic | joint_states.JointCollector, decode: Callable[[bytes], Any]
) -> Callable[[], JointStates]:
    """/joint_states decoded (or, from a reader's collector, finished) on the first call, the result
    kept; the payloads are let go then, before the URDF's transforms are computed (5 minutes at
    500 Hz: ~90 MB of payloads)."""
    held, done = [raw], list[JointStates]()

    def states() -> JointStates:
        if not done:
            topic = held.pop()
            if isinstance(topic, joint_states.JointCollector):
                done.append(topic.finish(decode))
            else:
                done.append(joint_states.decode(topic.payloads, topic.log_ns, topic.message_encoding,
                                                decode, topic.topic))  # fmt: skip
        return done[0]

    return states


def _joint_role(raw: RawTopic, role: str, collected: joint_states.JointCollector | None = None) -> Any:
    """/joint_states as `JointStates`, /robot_description as its text (the last message: latched)."""
    decode = message_decoder(raw.message_encoding, raw.msgtype, raw.schema_encoding, raw.schema_data)
    if role == "joint_states":
        if normalize_msgtype(raw.msgtype) != JOINT_STATE:
            raise InputError(f"topic {raw.topic!r} ({role}) is {raw.msgtype}, not {JOINT_STATE}")
        # decoded only if TF turns out to lack the feet (kinematics_source.attach)
        return _decoded_once(raw if collected is None else collected, decode)
    last = int(np.argmax(raw.log_ns))
    msg = decode_all(decode, [raw.payloads[last]], raw.msgtype, raw.topic)[0]
    text = getattr(msg, "data", None)
    if not isinstance(text, str):
        raise InputError(f"topic {raw.topic!r} ({role}) is {raw.msgtype}: no text field 'data'")
    return text
