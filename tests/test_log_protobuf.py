"""Tests of the library-free protobuf encoding (ca_biped.logs.protobuf) against Google's.

Google's ``protobuf`` package (a dependency of dm_control) is the independent reference: it
must load every descriptor set, parse every message to exactly the values packed, and, for
messages whose scalars all have explicit presence, serialise them back to the same bytes.
"""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, timestamp_pb2
from support.proto import message_class, to_plain, unknown_field_count

from ca_biped.logs import protobuf as P

pytestmark = pytest.mark.unit

NQ, NV, NJ = 9, 9, 6
ROBOT_COUNTS = {
    "qpos": NQ,
    "qvel": NV,
    **{f"joints.{k}": NJ for k in ("position", "velocity", "torque", "reference", "pd_error")},
}
# Awkward float64s: signed zeros, denormals, extremes, infinities, a NaN with a payload.
SPECIAL = np.array(
    [0.0, -0.0, 5e-324, -2.2250738585072014e-308, 1e308, -math.inf, math.inf, 1 / 3, math.pi]
)
NAN_BITS = 0x7FF8_0000_DEAD_BEEF


def _bits(values: np.ndarray) -> bytes:
    return np.ascontiguousarray(values, dtype="<f8").tobytes()


def _robot_state_packer() -> tuple[P.Packer, int]:
    """A packer whose source row is simply the float64 values in wire order, then the two
    flags and the step."""
    family = P.LayoutFamily(P.ROBOT_STATE, counts=ROBOT_COUNTS)
    layout = family.any_layout
    doubles = {path: [8 * (first + k) for k in range(n)] for path, first, n in layout.double_paths}
    size = 8 * layout.n_doubles
    flags = {path: size + k for k, path in enumerate(layout.flag_paths)}
    packer = P.Packer(family, size + 2 + 8, doubles, flags, {"step": size + 2})
    return packer, layout.n_doubles


@pytest.mark.parametrize("value", [0, 1, 127, 128, 300, 2**21 - 1, 2**21, 999_999_999, 2**63])
def test_varint_matches_the_wire_format(value: int) -> None:
    expected = bytearray()
    v = value
    while True:
        byte = v & 0x7F
        v >>= 7
        expected.append(byte | (0x80 if v else 0))
        if not v:
            break
    assert P.varint(value) == bytes(expected)


def test_varint_refuses_negative_numbers() -> None:
    with pytest.raises(ValueError, match="negative"):
        P.varint(-1)


@pytest.mark.parametrize("ns", [0, 1, 999_999_999, 1_000_000_000, 12_345_000_000, 86_400 * 10**9])
def test_timestamps_are_what_google_serialises(ns: int) -> None:
    reference = timestamp_pb2.Timestamp(seconds=ns // 10**9, nanos=ns % 10**9)
    assert P.timestamp_payload(ns) == reference.SerializeToString()


@pytest.mark.parametrize("name", [P.ROBOT_STATE, P.FRAME_TRANSFORMS, P.JOINT_STATES])
def test_descriptor_sets_load_with_their_imports_first(name: str) -> None:
    files = descriptor_pb2.FileDescriptorSet.FromString(P.file_descriptor_set(name)).file
    seen: set[str] = set()
    for file in files:
        assert set(file.dependency) <= seen, file.name  # imports come first
        assert file.syntax == "proto3"
        seen.add(file.name)
    cls = message_class(name, P.file_descriptor_set(name))
    assert cls.DESCRIPTOR.full_name == name


def test_foxglove_field_numbers_and_names() -> None:
    """Foxglove recognises a schema by name and reads fields by name; the numbers are
    those of Foxglove's own .proto files."""
    tf = message_class(P.FRAME_TRANSFORMS, P.file_descriptor_set(P.FRAME_TRANSFORMS))
    transform = tf.DESCRIPTOR.fields_by_name["transforms"].message_type
    assert transform.full_name == "foxglove.FrameTransform"
    assert [(f.name, f.number) for f in transform.fields] == [
        ("timestamp", 1),
        ("parent_frame_id", 2),
        ("child_frame_id", 3),
        ("translation", 4),
        ("rotation", 5),
    ]
    rotation = transform.fields_by_name["rotation"].message_type
    assert [(f.name, f.number) for f in rotation.fields] == [("x", 1), ("y", 2), ("z", 3), ("w", 4)]
    js = message_class(P.JOINT_STATES, P.file_descriptor_set(P.JOINT_STATES))
    joint = js.DESCRIPTOR.fields_by_name["joints"].message_type
    assert joint.full_name == "foxglove.JointState"
    numbers = {f.name: (f.number, f.has_presence) for f in joint.fields}
    assert numbers == {
        "name": (1, False),
        "position": (2, True),  # proto3 optional, as in Foxglove's schema
        "velocity": (3, True),
        "effort": (5, True),
    }


def test_robot_state_round_trips_bit_for_bit_through_google() -> None:
    packer, n = _robot_state_packer()
    cls = message_class(P.ROBOT_STATE, P.file_descriptor_set(P.ROBOT_STATE))
    gen = np.random.default_rng(7)
    rows, stamps, expected = [], [], []
    for k, ns in enumerate((0, 4_000_000, 2_004_000_000, 268_436_000, 86_399_999_000_000)):
        values = gen.standard_normal(n) * 10.0 ** gen.integers(-300, 300, n)
        values[: len(SPECIAL)] = np.roll(SPECIAL, k)
        values.view("<u8")[-1] = NAN_BITS
        flags = bytes([k % 2, (k + 1) % 2])
        rows.append(_bits(values) + flags + struct.pack("<Q", 1000 * k + 7))
        stamps.append(P.timestamp_payload(ns))
        expected.append((values, flags, 1000 * k + 7, ns))
    data = np.frombuffer(b"".join(rows), dtype=np.uint8).reshape(len(rows), -1)
    messages = packer.pack_rows(data, stamps)
    layout = packer.family.any_layout
    for message, (values, flags, step, ns) in zip(messages, expected, strict=True):
        parsed = cls.FromString(bytes(message))
        assert unknown_field_count(parsed) == 0
        # Every scalar has explicit presence: Google writes exactly these bytes.
        assert parsed.SerializeToString() == bytes(message)
        plain = to_plain(parsed)
        assert plain["timestamp"] == {"sec": ns // 10**9, "nsec": ns % 10**9}
        assert plain["step"] == step
        for path, first, count in layout.double_paths:
            node: object = plain
            for part in path.split("."):
                node = node[part]  # type: ignore[index]
            got = np.atleast_1d(np.array(node, dtype=np.float64))
            assert _bits(got) == _bits(values[first : first + count]), path
        assert parsed.feet.left.in_contact == bool(flags[0])
        assert parsed.feet.right.in_contact == bool(flags[1])
    # The library-free decoder reads the same values back, in order.
    columns = packer.family.decode(messages)
    for path, first, count in layout.double_paths:
        want = np.array([v[first : first + count] for v, *_ in expected])
        assert _bits(columns[path]) == _bits(want), path
    assert columns["step"].tolist() == [step for _, _, step, _ in expected]
    assert columns["feet.left.in_contact"].tolist() == [bool(f[0]) for _, f, _, _ in expected]


def test_frame_transforms_and_joint_states_parse_to_the_packed_values() -> None:
    names = ("trunk", "left_thigh", "right_foot")
    strings = {f"transforms[{i}].child_frame_id": n for i, n in enumerate(names)}
    strings |= {f"transforms[{i}].parent_frame_id": "world" for i in range(len(names))}
    family = P.LayoutFamily(P.FRAME_TRANSFORMS, counts={"transforms": 3}, strings=strings)
    # Source row: 3 positions then 3 (w, x, y, z) quaternions, as MuJoCo holds them.
    doubles = {}
    for b in range(3):
        for k, axis in enumerate("xyz"):
            doubles[f"transforms[{b}].translation.{axis}"] = [24 * b + 8 * k]
        for k, axis in enumerate("wxyz"):
            doubles[f"transforms[{b}].rotation.{axis}"] = [72 + 32 * b + 8 * k]
    packer = P.Packer(family, 72 + 96, doubles)
    values = np.arange(21, dtype=np.float64) - 10.5
    values[4] = -0.0
    ns = 61_002_000_000
    (message,) = packer.pack_rows(
        np.frombuffer(_bits(values), dtype=np.uint8).reshape(1, -1), [P.timestamp_payload(ns)]
    )
    cls = message_class(P.FRAME_TRANSFORMS, P.file_descriptor_set(P.FRAME_TRANSFORMS))
    parsed = cls.FromString(bytes(message))
    assert unknown_field_count(parsed) == 0
    for b, transform in enumerate(parsed.transforms):
        assert transform.child_frame_id == names[b] and transform.parent_frame_id == "world"
        assert (transform.timestamp.seconds, transform.timestamp.nanos) == (61, 2_000_000)
        t, r = transform.translation, transform.rotation
        assert _bits(np.array([t.x, t.y, t.z])) == _bits(values[3 * b : 3 * b + 3])
        quat = values[9 + 4 * b : 13 + 4 * b]  # w, x, y, z
        assert _bits(np.array([r.w, r.x, r.y, r.z])) == _bits(quat)
    joints = P.LayoutFamily(
        P.JOINT_STATES, counts={"joints": 2}, strings={"joints[0].name": "a", "joints[1].name": "b"}
    )
    offsets = {
        f"joints[{j}].{k}": [8 * (3 * j + i)]
        for j in range(2)
        for i, k in enumerate(("position", "velocity", "effort"))
    }
    (message,) = P.Packer(joints, 48, offsets).pack_rows(
        np.frombuffer(_bits(values[:6]), dtype=np.uint8).reshape(1, -1), [b""]
    )
    parsed = message_class(P.JOINT_STATES, P.file_descriptor_set(P.JOINT_STATES)).FromString(
        bytes(message)
    )
    assert parsed.SerializeToString() == bytes(message)  # the optional doubles: same bytes
    assert [j.name for j in parsed.joints] == ["a", "b"]
    assert [j.effort for j in parsed.joints] == [values[2], values[5]]


def test_messages_of_every_timestamp_length_decode_in_order() -> None:
    packer, _ = _robot_state_packer()
    times = [0, 1_000_000, 2_000_000, 3_000_000, 500_000_000, 1_000_000_000, 129 * 10**9]
    lengths = {len(P.timestamp_payload(ns)) for ns in times}
    assert len(lengths) >= 4  # the test covers several layouts
    rows = np.zeros((len(times), packer.source_size), dtype=np.uint8)
    rows[:, :8] = np.arange(len(times), dtype="<f8").view(np.uint8).reshape(-1, 8)
    messages = packer.pack_rows(rows, [P.timestamp_payload(ns) for ns in times])
    assert len({len(m) for m in messages}) == len(lengths)
    columns = packer.family.decode(messages)
    assert columns["base.x"][:, 0].tolist() == list(range(len(times)))


def test_the_decoder_rejects_what_it_did_not_write() -> None:
    packer, _ = _robot_state_packer()
    rows = np.zeros((2, packer.source_size), dtype=np.uint8)
    good = [bytes(m) for m in packer.pack_rows(rows, [b"", b""])]
    assert packer.family.decode(good)["step"].tolist() == [0, 0]
    with pytest.raises(ValueError, match="message 1 has 3 bytes"):
        packer.family.decode([good[0], b"abc"])
    bad_tag = bytearray(good[1])
    bad_tag[2] ^= 0xFF  # the first tag after the (empty) timestamp
    with pytest.raises(ValueError, match=r"message 1 is not a ca_biped\.RobotState"):
        packer.family.decode([good[0], bytes(bad_tag)])
    layout = packer.family.for_timestamp(0)
    bad_bool = bytearray(good[0])
    bad_bool[int(layout.flag_bytes[0])] = 2
    with pytest.raises(ValueError, match="message 0: a bool is not 0 or 1"):
        packer.family.decode([bytes(bad_bool)])


def test_packers_check_their_sources() -> None:
    family = P.LayoutFamily(P.ROBOT_STATE, counts=ROBOT_COUNTS)
    layout = family.any_layout
    doubles = {path: [8 * (first + k) for k in range(n)] for path, first, n in layout.double_paths}
    flags = {path: 0 for path in layout.flag_paths}
    with pytest.raises(KeyError):
        P.Packer(family, 1000, {}, flags, {"step": 0})
    with pytest.raises(ValueError, match="outside"):
        P.Packer(family, 16, doubles, flags, {"step": 0})
    short = dict(doubles, qpos=[0])
    with pytest.raises(ValueError, match="qpos: 1 source offsets for 9 values"):
        P.Packer(family, 1000, short, flags, {"step": 0})
    packer = P.Packer(family, 8 * layout.n_doubles + 10, doubles, flags, {"step": 0})
    with pytest.raises(ValueError, match="source rows"):
        packer.pack_rows(np.zeros((1, 5), dtype=np.uint8), [b""])


def test_unknown_messages_and_missing_lengths_are_named() -> None:
    with pytest.raises(KeyError, match="known: "):
        P.file_descriptor_set("foxglove.Nope")
    with pytest.raises(KeyError, match="known: "):
        P.LayoutFamily("foxglove.Nope")
    with pytest.raises(KeyError, match="qpos: a repeated field needs its length"):
        P.LayoutFamily(P.ROBOT_STATE).any_layout  # noqa: B018
    with pytest.raises(
        KeyError, match=r"transforms\[0\].parent_frame_id: a string field needs its constant"
    ):
        P.LayoutFamily(P.FRAME_TRANSFORMS, counts={"transforms": 1}).any_layout  # noqa: B018
