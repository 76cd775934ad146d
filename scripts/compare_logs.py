#!/usr/bin/env python3
"""Compare the walk in two rollout logs: joint positions, base state and CA codes.

A refactoring that must not change behaviour is checked by running the same rollout before
and after it and comparing the logs message by message. Metadata (git revision, versions)
legitimately differs, so whole-file equality is too strict; this compares, per topic:

* ``/joint_states``: every joint position;
* ``/robot_state``: the full ``qpos``;
* ``/ca/phase``: both legs' CA codes;
* ``/ca/transitions``: every transition record.

It reads the files with the ``mcap`` package (and Google's ``protobuf`` package for the
protobuf channels of log format 2, decoded with the schema stored in the file), so it
compares logs written by any version of ca-biped, across formats too, except
``/joint_states``, which format 2 publishes at the display rate and unrounded. Exit status 0
when all are identical, 1 otherwise.

Usage: ``python scripts/compare_logs.py BEFORE.mcap AFTER.mcap``
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.json_format import MessageToDict
from mcap.reader import make_reader

TOPICS = ("/joint_states", "/robot_state", "/ca/phase", "/ca/transitions")


def _key(topic: str, message: dict[str, Any]) -> Any:
    """What is compared of one message."""
    if topic == "/joint_states":
        return [joint["position"] for joint in message["joints"]]
    if topic == "/robot_state":
        return message["qpos"]
    if topic == "/ca/phase":
        return (message["left"]["code"], message["right"]["code"])
    return json.dumps(message, sort_keys=True)


def _protobuf_decoder(name: str, data: bytes) -> Any:
    """A function bytes -> dict for the messages of a protobuf schema (a FileDescriptorSet)."""
    pool = descriptor_pool.DescriptorPool()
    for file in descriptor_pb2.FileDescriptorSet.FromString(data).file:
        pool.Add(file)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(name))

    def decode(payload: bytes) -> dict[str, Any]:
        return MessageToDict(cls.FromString(payload), preserving_proto_field_name=True)

    return decode


def read_walk(path: Path) -> dict[str, list[tuple[int, Any]]]:
    """(log time [ns], compared value) of every message on :data:`TOPICS`."""
    out: dict[str, list[tuple[int, Any]]] = {topic: [] for topic in TOPICS}
    decoders: dict[int, Any] = {}
    with path.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(topics=list(TOPICS)):
            if channel.message_encoding == "protobuf" and schema is not None:
                if schema.id not in decoders:
                    decoders[schema.id] = _protobuf_decoder(schema.name, schema.data)
                payload = decoders[schema.id](message.data)
            else:
                payload = json.loads(message.data)
            out[channel.topic].append((message.log_time, _key(channel.topic, payload)))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path, help="log of the reference run (.mcap)")
    parser.add_argument("after", type=Path, help="log of the run to check (.mcap)")
    args = parser.parse_args(argv)
    for path in (args.before, args.after):
        if not path.is_file():
            parser.error(f"{path}: no such file")
    a, b = read_walk(args.before), read_walk(args.after)
    same = True
    for topic in TOPICS:
        first = next(
            (i for i, (x, y) in enumerate(zip(a[topic], b[topic], strict=False)) if x != y), None
        )
        equal = first is None and len(a[topic]) == len(b[topic])
        same &= equal
        where = "" if equal else f", first difference at message {first}"
        print(
            f"{topic}: {len(a[topic])} vs {len(b[topic])} messages, "
            f"{'identical' if equal else 'DIFFERENT'}{where}"
        )
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
