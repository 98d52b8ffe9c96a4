"""The decode hook: (message encoding, schema) -> a function that turns one channel's raw payloads
into (header_ns, fields).

Shaped like mcap's `DecoderFactory.decoder_for`, but per channel instead of per message, so a faster
decoder (a numpy structured view of fixed-layout CDR) can replace the generic one without any
change to the readers.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from rosbags.interfaces.typing import Typesdict
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore

from vsfs_cli.errors import InputError
from vsfs_cli.readers.messages import EXTRACTORS, extract, normalize_msgtype
from vsfs_cli.signals import F64, I64

Payload = bytes | memoryview
ChannelDecoder = Callable[[Sequence[Payload]], tuple[I64, dict[str, F64]]]

# ros2idl (rare in MCAP files) could be added here through get_types_from_idl once tested.
_PARSERS: dict[str, Callable[[str, str], Typesdict]] = {"ros2msg": get_types_from_msg}


def decoder_for(
    message_encoding: str, schema_name: str, schema_encoding: str, schema_data: bytes
) -> ChannelDecoder:
    """A decoder for one channel's payloads. Raises InputError (with no file name: the caller adds
    it) if the encoding is not CDR, the schema is not ros2msg or cannot be parsed, or the
    type is not one vsfs reads.
    """
    msgtype = normalize_msgtype(schema_name)
    if message_encoding != "cdr":
        raise InputError(f"message encoding {message_encoding!r} is not supported (need cdr, ROS 2)")
    parse = _PARSERS.get(schema_encoding)
    if parse is None:
        raise InputError(f"schema encoding {schema_encoding!r} is not supported (need ros2msg)")
    if msgtype not in EXTRACTORS:
        raise InputError(f"message type {schema_name!r} is not one vsfs reads")
    # A fresh store per channel: schemas in one file may disagree on shared dependencies.
    store = get_typestore(Stores.EMPTY)
    try:
        store.register(parse(schema_data.decode("utf-8"), msgtype))
    except (TypesysError, UnicodeDecodeError, ValueError) as err:
        raise InputError(f"schema {schema_name!r} cannot be parsed: {err}") from err

    def decode(payloads: Sequence[Payload]) -> tuple[I64, dict[str, F64]]:
        deserialize = store.deserialize_cdr
        try:
            msgs = [deserialize(p, msgtype) for p in payloads]
        except (SerdeError, TypesysError) as err:
            raise InputError(f"a {msgtype} message cannot be decoded: {err}") from err
        try:
            return extract(msgtype, msgs)
        except AttributeError as err:  # a schema with our type's name but other fields
            raise InputError(f"{msgtype} schema lacks a field vsfs needs: {err}") from err

    return decode
