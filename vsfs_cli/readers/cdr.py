"""The decode hook: (message encoding, schema) -> a function that turns one channel's raw payloads
into (header_ns, fields). Every reader (MCAP, ROS 1 bag, ROS 2 bag) decodes through `decoder_for`.

Shaped like mcap's `DecoderFactory.decoder_for`, but per channel instead of per message, so a faster
decoder (a numpy structured view of fixed-layout CDR or ROS 1) can replace the generic one without any
change to the readers.

Encodings: `cdr` with `ros2msg` or `ros2idl` schemas (ROS 2), `ros1` with `ros1msg` schemas (ROS 1:
bags, and MCAP written with the ros1 profile, which rosbags' AnyReader refuses), and `json` (MCAP
JSON channels, `jsonschema` or no schema; the type name comes from the schema name).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from types import SimpleNamespace
from typing import Any

from rosbags.interfaces.typing import Typesdict
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, TypesysError, get_types_from_idl, get_types_from_msg, get_typestore

from vsfs_cli.errors import InputError
from vsfs_cli.model.signals import F64, I64
from vsfs_cli.readers import metering
from vsfs_cli.readers.messages import extract, frame_id, normalize_msgtype

Payload = bytes | memoryview
ChannelDecoder = Callable[[Sequence[Payload]], tuple[I64, dict[str, F64]]]
MessageDecoder = Callable[[Payload], Any]

_PARSERS: dict[str, Callable[[str, str], Typesdict]] = {
    "ros2msg": get_types_from_msg,
    "ros1msg": get_types_from_msg,  # rosbags' msg parser reads ROS 1 definitions (MSG: sections) too
    "ros2idl": lambda text, _name: get_types_from_idl(text),  # IDL names its own types
}
_SCHEMAS_OF = {"cdr": ("ros2msg", "ros2idl"), "ros1": ("ros1msg",), "json": ("jsonschema", "")}
DECODE_BATCH = 2000  # messages between two counts for the progress display


def message_decoder(
    message_encoding: str, schema_name: str, schema_encoding: str, schema_data: bytes
) -> MessageDecoder:
    """payload -> message object with the ROS field names as attributes. InputError (without a file
    name: the caller adds it) if the encoding or schema is not one vsfs reads or cannot be parsed."""
    msgtype = normalize_msgtype(schema_name)
    allowed = _SCHEMAS_OF.get(message_encoding)
    if allowed is None:
        raise InputError(
            f"message encoding {message_encoding!r} is not supported (vsfs reads cdr, ros1 and json)"
        )
    if schema_encoding not in allowed:
        raise InputError(
            f"schema encoding {schema_encoding!r} does not go with {message_encoding} messages "
            f"(need {' or '.join(a or 'none' for a in allowed)})"
        )
    if message_encoding == "json":
        return _json_message
    # A fresh store per channel: schemas in one file may disagree on shared dependencies.
    store = get_typestore(Stores.EMPTY)
    try:
        store.register(_PARSERS[schema_encoding](schema_data.decode("utf-8"), msgtype))
    except (TypesysError, UnicodeDecodeError, ValueError, KeyError) as err:
        raise InputError(f"schema {schema_name!r} cannot be parsed: {err}") from err
    if msgtype not in store.types:
        raise InputError(f"schema {schema_name!r} does not define {msgtype}")
    deserialize = store.deserialize_ros1 if message_encoding == "ros1" else store.deserialize_cdr

    def decode(payload: Payload) -> Any:
        return deserialize(payload, msgtype)

    return decode


def _json_message(payload: Payload) -> Any:
    return json.loads(bytes(payload), object_hook=lambda d: SimpleNamespace(**d))


def decode_all(
    decode: MessageDecoder, payloads: Sequence[Payload], msgtype: str, what: str = ""
) -> list[Any]:
    """Every payload decoded, counted for the progress display as the pass "decoding <what>"."""
    metering.begin(f"decoding {what or msgtype}", len(payloads))
    out: list[Any] = []
    try:
        for a in range(0, len(payloads), DECODE_BATCH):
            out += [decode(p) for p in payloads[a : a + DECODE_BATCH]]
            metering.advance(min(DECODE_BATCH, len(payloads) - a))
        return out
    except (SerdeError, TypesysError, ValueError, TypeError, IndexError, KeyError) as err:
        raise InputError(f"a {msgtype} message cannot be decoded: {err}") from err


def decoder_for(
    message_encoding: str,
    schema_name: str,
    schema_encoding: str,
    schema_data: bytes,
    paths: Mapping[str, str],
    fast: bool = False,
) -> ChannelDecoder:
    """The hook: a decoder for one channel's payloads, reading the fields at `paths` (see
    messages.resolve_paths). Raises InputError as `message_decoder` does, or when decoding fails or
    a path does not fit the messages (naming the path).

    fast: `paths` are the type's default ones, so fixed-layout cdr/ros1 batches may be decoded with
    numpy (`mcap_fast.decode_payloads`); whatever that declines goes through the generic decoder,
    with identical results (tests/readers/test_bag_fast.py)."""
    msgtype = normalize_msgtype(schema_name)
    decode = message_decoder(message_encoding, schema_name, schema_encoding, schema_data)

    def channel(payloads: Sequence[Payload]) -> tuple[I64, dict[str, F64]]:
        if fast:
            from vsfs_cli.readers.fast.mcap_fast import decode_payloads

            got = decode_payloads(message_encoding, schema_name, schema_encoding, schema_data, payloads)
            if got is not None:
                return got
        msgs = decode_all(decode, payloads, msgtype)
        try:
            return extract(msgs, paths)
        except (AttributeError, IndexError, TypeError, KeyError) as err:
            listed = ", ".join(f"{k} = {v!r}" for k, v in paths.items())
            raise InputError(f"{msgtype} messages do not fit the field paths ({listed}): {err}") from err

    return channel


def first_frame_id(decode: MessageDecoder, payload: Payload) -> str:
    """The frame_id of one message ('' if it has none or does not decode)."""
    try:
        return frame_id(decode(payload))
    except (SerdeError, TypesysError, ValueError, TypeError, IndexError, KeyError, AttributeError):
        return ""


def default_schema(msgtype: str, ros_version: int = 2) -> str | None:
    """The msg definition of a standard type from rosbags' stores, for bags that carry none."""
    store = get_typestore(Stores.ROS2_HUMBLE if ros_version == 2 else Stores.ROS1_NOETIC)
    name = normalize_msgtype(msgtype)
    if name not in store.types:
        return None
    text, _ = store.generate_msgdef(name, ros_version=ros_version)
    return text
