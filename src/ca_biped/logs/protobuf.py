"""Protocol Buffers for the high-rate channels (``/robot_state``, ``/tf``), without a library.

Why protobuf: at the log rate, building the JSON of these messages (dicts of Python floats,
orjson, then zstd over two to three times more bytes) was most of what logging cost.
Protobuf is one of the encodings Foxglove reads natively (MCAP schema encoding
``protobuf``: the schema record holds a serialised ``google.protobuf.FileDescriptorSet``
and is named by the fully qualified message name), and it stores a float64 as its 8 bytes,
so every value reads back bit for bit.

Why no protobuf library: every message written here has the same layout in every sample
(each scalar written even when it is 0, packed arrays of fixed length, constant frame
names), except its timestamps, whose varints vary in length. So a message is a byte
*template*, compiled once per timestamp length (:class:`Layout`): tags and lengths are
constant and every value sits at a fixed offset. Encoding (:class:`Packer`) gathers a
message from a buffer that the caller fills with plain buffer copies, in one numpy call;
decoding stacks the messages of one length and reads each field as a column. The
descriptors are encoded here too, with the field numbers of
``google/protobuf/descriptor.proto``. ``tests/test_log_protobuf.py`` checks both against
the ``protobuf`` package (Google's own parser reads every message back to the same
values), which is only a test-time check: neither the writer nor the reader imports it.

Every scalar field written here is proto3 ``optional`` (explicit presence: a 0 is written
like any other value) and the layouts put the fields in field-number order, so a message is
byte for byte what Google's serialiser writes for the same values (a test checks it).
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Mapping, Sequence
from typing import Final, NamedTuple

import numpy as np

__all__ = [
    "FRAME_TRANSFORMS",
    "JOINT_STATES",
    "MESSAGES",
    "ROBOT_STATE",
    "TIMESTAMP",
    "Field",
    "Layout",
    "LayoutFamily",
    "Packer",
    "ProtoFile",
    "file_descriptor_set",
    "robot_state_family",
    "timestamp_payload",
    "varint",
]

# ----------------------------------------------------------------------------- wire format

_VARINT: Final = 0  # wire types
_I64: Final = 1
_LEN: Final = 2
_NS_PER_S: Final = 1_000_000_000


def varint(value: int) -> bytes:
    """Base-128 varint of a non-negative integer (least significant group first).

    Raises:
        ValueError: ``value`` is negative (nothing here writes negative integers).
    """
    if value < 0:
        raise ValueError(f"varint of a negative number ({value}) is not used in these logs")
    out = bytearray()
    while value > 0x7F:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


@functools.lru_cache(maxsize=256)
def _key(number: int, wire_type: int) -> bytes:
    return varint(number << 3 | wire_type)


def _varint_field(number: int, value: int) -> bytes:
    return _key(number, _VARINT) + varint(value)


def _bytes_field(number: int, payload: bytes) -> bytes:
    return _key(number, _LEN) + varint(len(payload)) + payload


def _string_field(number: int, text: str) -> bytes:
    return _bytes_field(number, text.encode())


@functools.lru_cache(maxsize=4096)
def _seconds_field(seconds: int) -> bytes:
    return _varint_field(1, seconds) if seconds else b""  # proto3: 0 is not written


@functools.lru_cache(maxsize=4096)
def _nanos_field(nanos: int) -> bytes:
    return _varint_field(2, nanos) if nanos else b""


def timestamp_payload(ns: int) -> bytes:
    """A ``google.protobuf.Timestamp`` (seconds, nanos) for a time in integer ns, serialised.

    As Google's serialiser writes it: a zero field is left out, so time 0 is empty.
    """
    seconds, nanos = divmod(ns, _NS_PER_S)
    return _seconds_field(seconds) + _nanos_field(nanos)


# ----------------------------------------------------------------------------- schemas


class Field(NamedTuple):
    """One field of a message definition."""

    name: str
    number: int
    type: str  # a scalar type ("double", "fixed64", "bool", "string", "int64", "int32")
    # or the fully qualified name of a message type ("foxglove.Vector3")
    repeated: bool = False  # repeated scalars are packed (the proto3 default)
    optional: bool = False  # proto3 ``optional``: explicit presence (same bytes on the wire)


class ProtoFile(NamedTuple):
    """A ``.proto`` file: its name, package, imports and messages (name -> fields)."""

    name: str
    package: str
    dependencies: tuple[str, ...]
    messages: tuple[tuple[str, tuple[Field, ...]], ...]


_SCALAR_TYPES: Final[dict[str, int]] = {  # FieldDescriptorProto.Type
    "double": 1,
    "int64": 3,
    "int32": 5,
    "fixed64": 6,
    "bool": 8,
    "string": 9,
}
_TYPE_MESSAGE: Final = 11
_LABEL_OPTIONAL: Final = 1  # FieldDescriptorProto.Label; proto3 singular fields say OPTIONAL
_LABEL_REPEATED: Final = 3


def _double(name: str, number: int, repeated: bool = False, optional: bool = False) -> Field:
    return Field(name, number, "double", repeated, optional)


_TIMESTAMP_FILE: Final = ProtoFile(
    "google/protobuf/timestamp.proto",
    "google.protobuf",
    (),
    ((("Timestamp", (Field("seconds", 1, "int64"), Field("nanos", 2, "int32")))),),
)
# Foxglove's schemas (https://github.com/foxglove/foxglove-sdk, schemas/proto/foxglove):
# the names and field numbers of the fields used here; Foxglove decodes with the descriptor
# stored in the file, and recognises the message by its name.
_FOXGLOVE_FILES: Final = (
    ProtoFile(
        "foxglove/Vector3.proto",
        "foxglove",
        (),
        (("Vector3", (_double("x", 1), _double("y", 2), _double("z", 3))),),
    ),
    ProtoFile(
        "foxglove/Quaternion.proto",
        "foxglove",
        (),
        (("Quaternion", (_double("x", 1), _double("y", 2), _double("z", 3), _double("w", 4))),),
    ),
    ProtoFile(
        "foxglove/FrameTransform.proto",
        "foxglove",
        (_TIMESTAMP_FILE.name, "foxglove/Vector3.proto", "foxglove/Quaternion.proto"),
        (
            (
                "FrameTransform",
                (
                    Field("timestamp", 1, "google.protobuf.Timestamp"),
                    Field("parent_frame_id", 2, "string"),
                    Field("child_frame_id", 3, "string"),
                    Field("translation", 4, "foxglove.Vector3"),  # child origin in parent [m]
                    Field("rotation", 5, "foxglove.Quaternion"),
                ),
            ),
        ),
    ),
    ProtoFile(
        "foxglove/JointState.proto",
        "foxglove",
        (),
        (
            (
                "JointState",
                (
                    Field("name", 1, "string"),
                    Field("position", 2, "double", optional=True),  # [rad] or [m]
                    Field("velocity", 3, "double", optional=True),  # [rad/s] or [m/s]
                    # (4: acceleration, not logged)
                    Field("effort", 5, "double", optional=True),  # [N*m] or [N]
                ),
            ),
        ),
    ),
    ProtoFile(
        "foxglove/JointStates.proto",
        "foxglove",
        ("foxglove/JointState.proto", _TIMESTAMP_FILE.name),
        (
            (
                "JointStates",
                (
                    Field("timestamp", 1, "google.protobuf.Timestamp"),
                    Field("joints", 2, "foxglove.JointState", True),
                ),
            ),
        ),
    ),
    ProtoFile(
        "foxglove/FrameTransforms.proto",
        "foxglove",
        ("foxglove/FrameTransform.proto",),
        (("FrameTransforms", (Field("transforms", 1, "foxglove.FrameTransform", True),)),),
    ),
)
# The project's state message: the fields (and so Foxglove's message paths, e.g.
# /robot_state.joints.position[0]) of the JSON ca_biped.RobotState of log format 1.
# Units: m, rad, m/s, rad/s, N, N*m; qpos/qvel in the run metadata's qpos_order/qvel_order,
# the joint arrays in its joint_order. Body poses, forces, torques and the centre of mass are
# one physics step older than qpos/qvel (MuJoCo computes them at the start of a step).
_ROBOT_STATE_FILE: Final = ProtoFile(
    "ca_biped/RobotState.proto",
    "ca_biped",
    (_TIMESTAMP_FILE.name,),
    (
        (
            "RobotState",
            (
                Field("timestamp", 1, "google.protobuf.Timestamp"),  # simulation time
                # physics steps since the start (fixed64: the same size at every step)
                Field("step", 2, "fixed64", optional=True),
                Field("base", 3, "ca_biped.BaseState"),
                _double("qpos", 4, repeated=True),
                _double("qvel", 5, repeated=True),
                Field("joints", 6, "ca_biped.Joints"),
                Field("feet", 7, "ca_biped.Feet"),
                Field("com", 8, "ca_biped.CenterOfMass"),
            ),
        ),
        (  # planar floating base, world frame; z is the height of the hips
            "BaseState",
            tuple(
                _double(name, i, optional=True)
                for i, name in enumerate(("x", "z", "pitch", "vx", "vz", "pitch_rate"), 1)
            ),
        ),
        (  # the six actuated joints
            "Joints",
            tuple(
                _double(name, i, repeated=True)
                for i, name in enumerate(
                    ("position", "velocity", "torque", "reference", "pd_error"), 1
                )
            ),
        ),
        (
            "Feet",
            (Field("left", 1, "ca_biped.FootContact"), Field("right", 2, "ca_biped.FootContact")),
        ),
        (  # ground reaction on one foot, world frame
            "FootContact",
            (
                _double("normal_force", 1, optional=True),
                _double("tangential_force", 2, optional=True),
                # normal force above the contact threshold
                Field("in_contact", 3, "bool", optional=True),
            ),
        ),
        (  # whole-body centre of mass, world frame
            "CenterOfMass",
            tuple(
                _double(name, i, optional=True) for i, name in enumerate(("x", "z", "vx", "vz"), 1)
            ),
        ),
    ),
)
# Every scalar is ``optional`` (explicit presence), so that a 0 is written like any other
# value, as the fixed layouts do: Google's serialiser then writes exactly these layouts.

_FILES: Final[dict[str, ProtoFile]] = {
    f.name: f for f in (_TIMESTAMP_FILE, *_FOXGLOVE_FILES, _ROBOT_STATE_FILE)
}
#: Every message type by its fully qualified name: its fields and the file that defines it.
MESSAGES: Final[dict[str, tuple[tuple[Field, ...], str]]] = {
    f"{file.package}.{name}": (fields, file.name)
    for file in _FILES.values()
    for name, fields in file.messages
}
#: Each message's fields in field-number order (the order they are written in).
_FIELDS_BY_NUMBER: Final[dict[str, tuple[Field, ...]]] = {
    name: tuple(sorted(fields, key=lambda f: f.number)) for name, (fields, _) in MESSAGES.items()
}
TIMESTAMP: Final = "google.protobuf.Timestamp"
FRAME_TRANSFORMS: Final = "foxglove.FrameTransforms"
JOINT_STATES: Final = "foxglove.JointStates"
ROBOT_STATE: Final = "ca_biped.RobotState"


def _field_descriptor(f: Field, oneof_index: int | None) -> bytes:
    """A FieldDescriptorProto; a proto3 ``optional`` field is the only member of its
    synthetic oneof ``oneof_index`` (how protoc describes it)."""
    label = _LABEL_REPEATED if f.repeated else _LABEL_OPTIONAL
    out = _string_field(1, f.name) + _varint_field(3, f.number) + _varint_field(4, label)
    if f.type in _SCALAR_TYPES:
        out += _varint_field(5, _SCALAR_TYPES[f.type])
    elif f.type in MESSAGES:
        out += _varint_field(5, _TYPE_MESSAGE) + _string_field(6, "." + f.type)
    else:
        raise KeyError(f"field {f.name!r} has unknown type {f.type!r}")
    if oneof_index is not None:
        out += _varint_field(9, oneof_index) + _varint_field(17, 1)  # proto3_optional
    return out


def _message_descriptor(name: str, fields: tuple[Field, ...]) -> bytes:
    """A DescriptorProto: name, fields, then the synthetic oneofs of optional fields."""
    out = _string_field(1, name)
    oneofs: list[str] = []
    for f in fields:
        index = None
        if f.optional:
            index = len(oneofs)
            oneofs.append(f"_{f.name}")
        out += _bytes_field(2, _field_descriptor(f, index))
    return out + b"".join(_bytes_field(8, _string_field(1, oneof)) for oneof in oneofs)


def _file_descriptor(file: ProtoFile) -> bytes:
    out = _string_field(1, file.name) + _string_field(2, file.package)
    for dependency in file.dependencies:
        out += _string_field(3, dependency)
    for name, fields in file.messages:
        out += _bytes_field(4, _message_descriptor(name, fields))
    return out + _string_field(12, "proto3")


@functools.cache
def file_descriptor_set(message: str) -> bytes:
    """The schema data of an MCAP channel of ``message``: a serialised FileDescriptorSet of
    the file that defines it and every file it imports (imports first).

    Raises:
        KeyError: Unknown message (the error lists the known ones).
    """
    if message not in MESSAGES:
        raise KeyError(f"unknown protobuf message {message!r}; known: {', '.join(MESSAGES)}")
    ordered: list[str] = []

    def visit(name: str) -> None:
        if name in ordered:
            return
        for dependency in _FILES[name].dependencies:
            visit(dependency)
        ordered.append(name)

    visit(MESSAGES[message][1])
    return b"".join(_bytes_field(1, _file_descriptor(_FILES[name])) for name in ordered)


# ----------------------------------------------------------------------------- fixed layouts


#: A value's place in a compiled message: path (e.g. "joints.position",
#: "transforms[3].translation.x"), kind ("double", "fixed64", "bool", "timestamp"), offset
#: of its first byte, and count (values of a packed double array, bytes of a timestamp, 1).
_Slot = tuple[str, str, int, int]


class Layout:
    """One message type with every field at a fixed offset, for one timestamp length.

    Every ``google.protobuf.Timestamp`` field holds ``timestamp_length`` bytes (all of a
    message's timestamps are the same time here). Build through :class:`LayoutFamily`.

    Attributes:
        size: Bytes of every message of this layout.
        double_paths: The float64 slots in wire order: (path, index of the first value
            among all the float64 values of a message, number of values).
        flag_paths, integer_paths: The bool and fixed64 fields in wire order.
        n_doubles: Float64 values in a message.
    """

    def __init__(
        self,
        message: str,
        counts: Mapping[str, int],
        strings: Mapping[str, str],
        timestamp_length: int,
    ) -> None:
        self._message = message
        self._counts = counts
        self._strings = strings
        self._ts_length = timestamp_length
        content, slots = self._compile(message, "")
        self.size = len(content)
        self._template = np.frombuffer(bytes(content), dtype=np.uint8)
        double_bytes: list[int] = []
        integer_bytes: list[int] = []
        flag_bytes: list[int] = []
        timestamps: list[range] = []
        self.double_paths: list[tuple[str, int, int]] = []
        self.flag_paths: list[str] = []
        self.integer_paths: list[str] = []
        for path, kind, offset, n in slots:
            if kind == "double":
                self.double_paths.append((path, len(double_bytes) // 8, n))
                double_bytes.extend(range(offset, offset + 8 * n))
            elif kind == "fixed64":
                integer_bytes.extend(range(offset, offset + 8))
                self.integer_paths.append(path)
            elif kind == "bool":
                flag_bytes.append(offset)
                self.flag_paths.append(path)
            else:
                timestamps.append(range(offset, offset + n))
        self.n_doubles = len(double_bytes) // 8
        #: Byte positions in the message of the float64 values (8 each, in wire order), of
        #: the fixed64 values (8 each), of the bools (1 each), of each timestamp (rows).
        self.double_bytes = np.array(double_bytes, dtype=np.intp)
        self.integer_bytes = np.array(integer_bytes, dtype=np.intp)
        self.flag_bytes = np.array(flag_bytes, dtype=np.intp)
        self.timestamp_bytes = np.array(timestamps, dtype=np.intp).reshape(
            len(timestamps), timestamp_length
        )
        constant = np.ones(self.size, dtype=bool)
        for positions in (self.double_bytes, self.integer_bytes, self.flag_bytes):
            constant[positions] = False
        constant[self.timestamp_bytes.reshape(-1)] = False
        self._constant_idx = np.flatnonzero(constant)

    @property
    def template(self) -> np.ndarray:
        """The message's bytes with every value zero (a read-only uint8 array)."""
        view = self._template.view()
        view.setflags(write=False)
        return view

    # ------------------------------------------------------------------- compiling
    def _compile(self, message: str, prefix: str) -> tuple[bytearray, list[_Slot]]:
        """The message's bytes with zeroed values, and where the values go."""
        out = bytearray()
        slots: list[_Slot] = []
        for f in _FIELDS_BY_NUMBER[message]:
            path = prefix + f.name
            if f.type == TIMESTAMP:
                if f.repeated:
                    raise ValueError(f"{path}: repeated timestamps have no fixed layout")
                out += _key(f.number, _LEN) + varint(self._ts_length)
                slots.append((path, "timestamp", len(out), self._ts_length))
                out += bytes(self._ts_length)
            elif f.type in MESSAGES:
                items = [path]
                if f.repeated:
                    items = [f"{path}[{i}]" for i in range(self._count(path))]
                for item in items:
                    content, inner = self._compile(f.type, item + ".")
                    out += _key(f.number, _LEN) + varint(len(content))
                    base = len(out)
                    slots += [(p, kind, base + offset, n) for p, kind, offset, n in inner]
                    out += content
            elif f.type == "double" and f.repeated:
                n = self._count(path)
                out += _key(f.number, _LEN) + varint(8 * n)
                slots.append((path, "double", len(out), n))
                out += bytes(8 * n)
            elif f.repeated:
                raise ValueError(f"{path}: repeated {f.type} has no fixed layout here")
            elif f.type in ("double", "fixed64"):
                out += _key(f.number, _I64)
                slots.append((path, f.type, len(out), 1))
                out += bytes(8)
            elif f.type == "bool":
                out += _key(f.number, _VARINT)
                slots.append((path, "bool", len(out), 1))
                out += b"\x00"
            elif f.type == "string":
                if path not in self._strings:
                    raise KeyError(f"{path}: a string field needs its constant value")
                out += _string_field(f.number, self._strings[path])
            else:
                raise ValueError(f"{path}: a {f.type} field has no fixed layout")
        return out, slots

    def _count(self, path: str) -> int:
        if path not in self._counts:
            raise KeyError(f"{path}: a repeated field needs its length")
        return int(self._counts[path])

    # ------------------------------------------------------------------- decoding
    def decode(self, rows: np.ndarray, index: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Columns of (n, size) uint8 messages of this layout.

        Args:
            rows: The messages, one per row.
            index: Each row's message number, for error messages (default: the row).

        Returns:
            Path -> (n, count) float64 for each double slot, (n,) bool for each flag,
            (n,) uint64 for each fixed64 field.

        Raises:
            ValueError: A message does not have this layout (a constant byte differs, or a
                bool is neither 0 nor 1); the error names the first such message.
        """
        if rows.ndim != 2 or rows.shape[1] != self.size:
            raise ValueError(f"messages of {rows.shape[1:]} bytes, expected {self.size}")
        names = np.arange(len(rows)) if index is None else index
        bad = (rows[:, self._constant_idx] != self._template[self._constant_idx]).any(axis=1)
        if bad.any():
            raise ValueError(
                f"message {names[np.flatnonzero(bad)[0]]} is not a {self._message} message "
                "as these logs write it (a tag or length differs)"
            )
        out: dict[str, np.ndarray] = {}
        doubles = np.ascontiguousarray(rows[:, self.double_bytes]).view("<f8")
        for path, start, count in self.double_paths:
            out[path] = doubles[:, start : start + count].astype(np.float64)
        flags = rows[:, self.flag_bytes]
        bad = (flags > 1).any(axis=1)
        if bad.any():
            raise ValueError(f"message {names[np.flatnonzero(bad)[0]]}: a bool is not 0 or 1")
        for k, path in enumerate(self.flag_paths):
            out[path] = flags[:, k].astype(bool)
        integers = np.ascontiguousarray(rows[:, self.integer_bytes]).view("<u8")
        for k, path in enumerate(self.integer_paths):
            out[path] = integers[:, k].copy()
        return out


@functools.lru_cache(maxsize=256)
def _layout(
    message: str,
    counts: tuple[tuple[str, int], ...],
    strings: tuple[tuple[str, str], ...],
    timestamp_length: int,
) -> Layout:
    """One compiled layout, shared by every writer and reader of the same model (a layout
    never changes once built)."""
    return Layout(message, dict(counts), dict(strings), timestamp_length)


class LayoutFamily:
    """The layouts of one message type for every timestamp length, built when first needed.

    Args:
        message: Fully qualified message name (a key of :data:`MESSAGES`).
        counts: Length of every repeated field, by path (``"qpos"``, ``"transforms"``).
        strings: Value of every string field, by path (``"transforms[0].child_frame_id"``).
    """

    # A Timestamp holds at most two keys and varints of 10 and 5 bytes.
    _MAX_TIMESTAMP_LENGTH: Final = 1 + 10 + 1 + 5

    def __init__(
        self,
        message: str,
        counts: Mapping[str, int] | None = None,
        strings: Mapping[str, str] | None = None,
    ) -> None:
        if message not in MESSAGES:
            raise KeyError(f"unknown protobuf message {message!r}; known: {', '.join(MESSAGES)}")
        self.message = message
        self._key = (
            message,
            tuple(sorted((counts or {}).items())),
            tuple(sorted((strings or {}).items())),
        )
        self._layouts: dict[int, Layout] = {}
        self._by_size: dict[int, int] | None = None

    def for_timestamp(self, length: int) -> Layout:
        """The layout whose timestamps are ``length`` bytes."""
        layout = self._layouts.get(length)
        if layout is None:
            if not 0 <= length <= self._MAX_TIMESTAMP_LENGTH:
                raise ValueError(f"a Timestamp of {length} bytes is not valid")
            layout = self._layouts[length] = _layout(*self._key, length)
        return layout

    def for_size(self, size: int) -> Layout | None:
        """The layout of messages of ``size`` bytes, or None if no timestamp length fits."""
        if self._by_size is None:
            self._by_size = {
                self.for_timestamp(n).size: n for n in range(self._MAX_TIMESTAMP_LENGTH + 1)
            }
        n = self._by_size.get(size)
        return None if n is None else self.for_timestamp(n)

    @property
    def any_layout(self) -> Layout:
        """A layout (timestamp length 0): its paths, which every length shares."""
        return self.for_timestamp(0)

    def decode(self, messages: Sequence[bytes]) -> dict[str, np.ndarray]:
        """Columns of messages of this type in their order (any mix of timestamp lengths).

        Raises:
            ValueError: A message of a size no layout has, or not of the layout of its size;
                the message says which one.
        """
        n = len(messages)
        template = self.any_layout
        out: dict[str, np.ndarray] = {
            path: np.zeros((n, count)) for path, _, count in template.double_paths
        }
        out.update({path: np.zeros(n, dtype=bool) for path in template.flag_paths})
        out.update({path: np.zeros(n, dtype=np.uint64) for path in template.integer_paths})
        if n == 0:
            return out
        sizes = np.fromiter((len(m) for m in messages), dtype=np.int64, count=n)
        for size in np.unique(sizes):
            layout = self.for_size(int(size))
            where = np.flatnonzero(sizes == size)
            if layout is None:
                raise ValueError(f"message {where[0]} has {size} bytes, which no layout has")
            joined = b"".join(messages[int(i)] for i in where)
            rows = np.frombuffer(joined, dtype=np.uint8).reshape(len(where), layout.size)
            for path, values in layout.decode(rows, where).items():
                out[path][where] = values
        return out


class Packer:
    """Writes messages of one type from rows of a byte buffer the caller fills, in bulk.

    The caller lays out a *source* row of its own (e.g. MuJoCo's arrays copied in as they
    are, with plain buffer copies that cost far less than numpy calls) and says where each
    value of the message lives in it; :meth:`pack_rows` then gathers the messages of many
    rows at once (one numpy gather per timestamp length) from the rows, their timestamps
    and the layout's constant bytes.

    Args:
        family: The message type.
        source_size: Bytes of a source row.
        doubles: Path of every float64 slot -> byte offset in the row of each of its
            values (little-endian float64, 8 bytes each).
        flags: Path of every bool -> byte offset of its byte (which must be 0 or 1).
        integers: Path of every fixed64 -> byte offset of its 8 bytes (little-endian).

    Raises:
        KeyError: A slot of the message is not given a source.
        ValueError: An offset is outside the row, or a slot has the wrong number of them.
    """

    def __init__(
        self,
        family: LayoutFamily,
        source_size: int,
        doubles: Mapping[str, Sequence[int]],
        flags: Mapping[str, int] | None = None,
        integers: Mapping[str, int] | None = None,
    ) -> None:
        self.family = family
        self.source_size = source_size
        layout = family.any_layout
        eight = np.arange(8)
        double_src: list[np.ndarray] = []
        for path, _, count in layout.double_paths:
            offsets = list(doubles[path])
            if len(offsets) != count:
                raise ValueError(f"{path}: {len(offsets)} source offsets for {count} values")
            double_src += [offset + eight for offset in offsets]
        flag_src = [np.array([(flags or {})[path]]) for path in layout.flag_paths]
        integer_src = [(integers or {})[path] + eight for path in layout.integer_paths]
        self._sources = np.concatenate(
            [np.zeros(0, dtype=np.intp), *double_src, *flag_src, *integer_src]
        ).astype(np.intp)
        if self._sources.size and not (
            self._sources.min() >= 0 and self._sources.max() < source_size
        ):
            raise ValueError(f"a source offset is outside the {source_size}-byte row")
        self._plans: dict[int, tuple[Layout, np.ndarray]] = {}

    def _plan(self, length: int) -> tuple[Layout, np.ndarray]:
        """For timestamps of ``length`` bytes: the layout, and for each byte of the message
        its position in [source row | timestamp | the layout's constant bytes]."""
        plan = self._plans.get(length)
        if plan is None:
            layout = self.family.for_timestamp(length)
            start = self.source_size + length  # where the template begins
            index = np.arange(layout.size, dtype=np.intp) + start
            values = np.concatenate((layout.double_bytes, layout.flag_bytes, layout.integer_bytes))
            index[values] = self._sources
            index[layout.timestamp_bytes] = self.source_size + np.arange(length)
            plan = self._plans[length] = (layout, index)
        return plan

    def pack_rows(self, rows: np.ndarray, timestamps: Sequence[bytes]) -> list[memoryview]:
        """One message per row of ``rows`` ((n, source_size) uint8, a view will do), stamped
        with its serialised Timestamp (:func:`timestamp_payload`), in row order.

        Rows whose timestamps have one length are gathered together (a run of consecutive
        rows: lengths change only a few times per simulated second).

        Raises:
            ValueError: ``rows`` and ``timestamps`` differ in number, or rows are not
                ``source_size`` bytes.
        """
        n = len(timestamps)
        if rows.shape != (n, self.source_size):
            raise ValueError(
                f"{rows.shape} source rows for {n} timestamps of {self.source_size}-byte rows"
            )
        out: list[memoryview] = []
        if n == 0:
            return out
        lengths = np.fromiter(map(len, timestamps), dtype=np.intp, count=n)
        bounds = [0, *(np.flatnonzero(np.diff(lengths)) + 1).tolist(), n]
        size = self.source_size
        for first, end in itertools.pairwise(bounds):
            length = int(lengths[first])
            layout, index = self._plan(length)
            start = size + length
            block = np.empty((end - first, start + layout.size), dtype=np.uint8)
            block[:, :size] = rows[first:end]
            stamps = b"".join(timestamps[first:end])
            block[:, size:start] = np.frombuffer(stamps, dtype=np.uint8).reshape(
                end - first, length
            )
            block[:, start:] = layout.template
            data = memoryview(block[:, index].tobytes())
            m = layout.size
            out += map(
                data.__getitem__, map(slice, range(0, len(data), m), range(m, len(data) + 1, m))
            )
        return out


@functools.lru_cache(maxsize=8)
def robot_state_family(nq: int, nv: int, n_joints: int) -> LayoutFamily:
    """The ``/robot_state`` layouts of a model with ``nq``/``nv`` generalised coordinates
    and ``n_joints`` actuated joints (what the writer writes and the reader expects)."""
    arrays = ("position", "velocity", "torque", "reference", "pd_error")
    counts = {"qpos": nq, "qvel": nv, **{f"joints.{k}": n_joints for k in arrays}}
    return LayoutFamily(ROBOT_STATE, counts=counts)
