"""Google's protobuf package as an independent reader of the logs' protobuf channels.

ca_biped writes and reads its protobuf messages without the library (fixed layouts,
``ca_biped.logs.protobuf``); the tests decode them with ``google.protobuf`` (a dependency of
dm_control), from the FileDescriptorSet stored in the file, as Foxglove does.
"""

from __future__ import annotations

from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.message import Message

TIMESTAMP = "google.protobuf.Timestamp"


def message_class(schema_name: str, schema_data: bytes) -> type[Message]:
    """The message class of an MCAP protobuf schema (a serialised FileDescriptorSet)."""
    files = descriptor_pb2.FileDescriptorSet.FromString(schema_data)
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


def to_plain(message: Message) -> dict[str, Any]:
    """The message as the dict its JSON form would load to; a Timestamp becomes
    ``{"sec", "nsec"}`` like Foxglove's JSON ``time``. Unset optional fields are left out."""
    out: dict[str, Any] = {}
    for field in message.DESCRIPTOR.fields:
        value = getattr(message, field.name)
        if field.message_type is not None:
            if field.is_repeated:
                out[field.name] = [to_plain(item) for item in value]
            elif field.message_type.full_name == TIMESTAMP:
                out[field.name] = {"sec": value.seconds, "nsec": value.nanos}
            else:
                out[field.name] = to_plain(value)
        elif field.is_repeated:
            out[field.name] = list(value)
        elif not field.has_presence or message.HasField(field.name):
            out[field.name] = value
    return out


def unknown_field_count(message: Message) -> int:
    """Unknown fields in the message and all its sub-messages (0: every byte was known)."""
    from google.protobuf.unknown_fields import UnknownFieldSet

    count = len(UnknownFieldSet(message))
    for field in message.DESCRIPTOR.fields:
        if field.message_type is None:
            continue
        value = getattr(message, field.name)
        items = value if field.is_repeated else [value]
        count += sum(unknown_field_count(item) for item in items)
    return count
