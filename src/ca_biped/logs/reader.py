"""Loading rollout logs written by :mod:`ca_biped.logs.writer` into numpy arrays.

A finished log is read through its summary and indexes. A log without a usable summary (an
unfinished ``*.mcap.active`` file, or one cut short by a crash or a full disk) is read in
*salvage mode*: the file is scanned record by record and every message of every complete,
intact chunk before the damage is recovered; a :class:`SalvageWarning` says what was lost.

Time is simulation time: ``time_s`` is the messages' integer-nanosecond log time / 1e9.

Both log formats are read (:data:`~ca_biped.logs.format.READABLE_FORMAT_VERSIONS`): a
channel is decoded by its message encoding, so format 1 (JSON ``/robot_state``) and format 2
(protobuf ``/robot_state``, :mod:`ca_biped.logs.protobuf`) give the same arrays.
"""

from __future__ import annotations

import io
import struct
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final, NamedTuple

import numpy as np
import orjson
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk

from ca_biped import constants as C
from ca_biped.exceptions import LogFormatError
from ca_biped.logs import protobuf as P
from ca_biped.logs.format import (
    ACTIVE_SUFFIX,
    PROFILE,
    READABLE_FORMAT_VERSIONS,
    TOPIC_PHASE,
    TOPIC_ROBOT_STATE,
    TOPIC_TRANSITIONS,
)

__all__ = [
    "BASE_STATE_COLUMNS",
    "NEEDED_TOPICS",
    "TRANSITION_DTYPE",
    "LogEntry",
    "RolloutLog",
    "SalvageWarning",
    "list_logs",
    "load_log",
    "read_attachment",
]

_MAGIC: Final = b"\x89MCAP0\r\n"
#: Channels a rollout log must have (others, e.g. /tf, are for viewing only).
NEEDED_TOPICS: Final = (TOPIC_ROBOT_STATE, TOPIC_PHASE, TOPIC_TRANSITIONS)
#: Columns of :attr:`RolloutLog.base_state`.
BASE_STATE_COLUMNS: Final = ("x", "z", "pitch", "vx", "vz", "pitch_rate")
_NO_CODE: Final = -1  # CA code before the first /ca/phase message, or without a CA


class SalvageWarning(UserWarning):
    """A log was read without its summary; data after the last intact chunk is lost."""


def _transition_dtype(cause_len: int = 32, note_len: int = 64) -> np.dtype:
    return np.dtype(
        [
            ("time_s", "f8"),
            ("leg", "U5"),
            ("from_code", "i2"),
            ("to_code", "i2"),
            ("cause", f"U{cause_len}"),
            ("predicted_code", "i2"),
            ("mismatch", "?"),
            ("note", f"U{note_len}"),
        ]
    )


#: dtype of :attr:`RolloutLog.transitions` (string widths grow to fit the longest entry).
TRANSITION_DTYPE: Final = _transition_dtype()


@dataclass(frozen=True)
class RolloutLog:
    """A loaded rollout log. Arrays are read-only; rows are the logged samples.

    Attributes:
        path: The file.
        finished: False when read in salvage mode (no summary).
        run: The ``run`` metadata (configuration, versions, joint order, units, ...).
        result: The ``result`` metadata, or None for an unfinished log.
        attachments: Attachment names.
        message_counts: Messages per topic as loaded.
        step: (n,) physics step count of each sample.
        time_s: (n,) simulation time [s].
        qpos, qvel: (n, nq), (n, nv) MuJoCo state (order: ``run["qpos_order"]``).
        joint_positions, joint_velocities, joint_torques: (n, 6) [rad], [rad/s], [N*m].
        reference, pd_error: (n, 6) controller targets and target-minus-measured [rad].
        base_state: (n, 6) columns :data:`BASE_STATE_COLUMNS` [m, m, rad, m/s, m/s, rad/s].
        foot_normal_force, foot_tangential_force: (n, 2) left/right [N].
        foot_in_contact: (n, 2) bool.
        com_position, com_velocity: (n, 2) (x, z) [m], [m/s].
        ca_code, predicted_code: (n, 2) int16 CA codes per leg at each sample (the last
            ``/ca/phase`` message at or before it); -1 before the first, or without a CA.
        phase_time_s: (m,) times of the ``/ca/phase`` messages [s].
        phase_code, phase_predicted_code: (m, 2) int16 codes in those messages.
        phase_fraction: (m, 2) sub-phase progress in those messages.
        transitions: (k,) structured array, dtype like :data:`TRANSITION_DTYPE`
            (``predicted_code`` -1 when there was none).
    """

    path: Path
    finished: bool
    run: dict[str, Any]
    result: dict[str, Any] | None
    attachments: tuple[str, ...]
    message_counts: dict[str, int]
    step: np.ndarray
    time_s: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    joint_torques: np.ndarray
    reference: np.ndarray
    pd_error: np.ndarray
    base_state: np.ndarray
    foot_normal_force: np.ndarray
    foot_tangential_force: np.ndarray
    foot_in_contact: np.ndarray
    com_position: np.ndarray
    com_velocity: np.ndarray
    ca_code: np.ndarray
    predicted_code: np.ndarray
    phase_time_s: np.ndarray
    phase_code: np.ndarray
    phase_predicted_code: np.ndarray
    phase_fraction: np.ndarray
    transitions: np.ndarray
    joint_names: tuple[str, ...] = field(default=C.JOINT_NAMES)

    @property
    def n_samples(self) -> int:
        """Number of logged state samples."""
        return int(self.time_s.shape[0])

    @property
    def termination(self) -> str:
        """How the rollout ended, or ``"unfinished"``."""
        if self.result is None:
            return "unfinished"
        return str(self.result.get("termination", "unknown"))


class LogEntry(NamedTuple):
    """One row of :func:`list_logs`."""

    path: Path
    size_bytes: int
    status: str  # the result's termination, "unfinished", or "invalid"
    run: dict[str, Any]  # seed, slope_deg, speed_class, duration_s, push, controller name
    result: dict[str, Any] | None
    problem: str  # why an invalid file is invalid, else ""


# ----------------------------------------------------------------------------- file access


class _Contents(NamedTuple):
    header: Header
    metadata: dict[str, dict[str, str]]
    attachments: dict[str, bytes | None]  # data only when asked for
    topics: dict[int, str]  # channel id -> topic
    encodings: dict[str, str]  # topic -> message encoding
    messages: list[tuple[str, int, bytes]]  # (topic, log_time, data), log-time order
    finished: bool
    note: str  # salvage: what was recovered and lost


def _fail(path: Path, problem: str) -> LogFormatError:
    return LogFormatError(f"{path}: {problem}")


def _check_file(path: Path) -> None:
    if not path.exists():
        raise _fail(path, "no such file")
    if not path.is_file():
        raise _fail(path, "not a regular file")


def _read_head(path: Path) -> bytes:
    with open(path, "rb") as f:
        return f.read(len(_MAGIC))


def _decode_metadata(record: Metadata, path: Path) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, text in record.metadata.items():
        try:
            out[key] = orjson.loads(text)
        except orjson.JSONDecodeError as exc:
            raise _fail(path, f"metadata {record.name!r} key {key!r} is not JSON: {exc}") from None
    return out


def _read_finished(path: Path, topics: tuple[str, ...] | None, want_data: bool) -> _Contents | None:
    """Contents via the summary, or None when there is no usable summary."""
    with open(path, "rb") as f:
        f.seek(-len(_MAGIC), io.SEEK_END)
        if f.read(len(_MAGIC)) != _MAGIC:
            return None  # no trailing magic: unfinished or truncated
        f.seek(0)
        try:
            reader = make_reader(f)
            header = reader.get_header()
            summary = reader.get_summary()
        except (McapError, struct.error, ValueError, UnicodeDecodeError, OSError):
            return None
        if summary is None:
            return None
        if header.profile != PROFILE:
            raise _fail(
                path,
                f"not a ca-biped rollout log (MCAP profile {header.profile!r}, "
                f"expected {PROFILE!r})",
            )
        try:
            metadata = {m.name: m.metadata for m in reader.iter_metadata()}
            attachments: dict[str, bytes | None] = {}
            if want_data:
                attachments = {a.name: a.data for a in reader.iter_attachments()}
            else:
                attachments = dict.fromkeys(i.name for i in summary.attachment_indexes)
            channel_topics = {cid: ch.topic for cid, ch in summary.channels.items()}
            encodings = {ch.topic: ch.message_encoding for ch in summary.channels.values()}
            messages: list[tuple[str, int, bytes]] = []
            if topics is not None:
                present = [t for t in topics if t in channel_topics.values()]
                if present:
                    messages = [
                        (channel.topic, msg.log_time, msg.data)
                        for _, channel, msg in reader.iter_messages(
                            topics=present, log_time_order=True
                        )
                    ]
        except (McapError, struct.error, ValueError, UnicodeDecodeError) as exc:
            raise _fail(path, f"corrupt MCAP data: {exc}") from None
    return _Contents(header, metadata, attachments, channel_topics, encodings, messages, True, "")


def _records(data: memoryview, start: int) -> Iterator[tuple[int, int, int, memoryview]]:
    """(offset, opcode, end, body) of each complete record from ``start``; stops at a cut."""
    pos = start
    n = len(data)
    while pos + 9 <= n:
        opcode = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        end = pos + 9 + length
        if end > n:
            return
        yield pos, opcode, end, data[pos + 9 : end]
        pos = end


def _salvage_header(
    path: Path, raw: bytes, records: Iterator[tuple[int, int, int, memoryview]]
) -> tuple[Header, int]:
    """The header record of a file read without its summary, and the byte it ends at."""
    if len(raw) < len(_MAGIC) or raw[: len(_MAGIC)] != _MAGIC:
        raise _fail(path, "not an MCAP file (no MCAP magic at the start)")
    first = next(records, None)
    if first is None or first[1] != Opcode.HEADER:
        raise _fail(path, "truncated or corrupt inside the MCAP header")
    try:
        header = Header.read(_stream(first[3]))
    except (McapError, struct.error, UnicodeDecodeError):
        raise _fail(path, "corrupt MCAP header") from None
    if header.profile != PROFILE:
        raise _fail(
            path,
            f"not a ca-biped rollout log (MCAP profile {header.profile!r}, expected {PROFILE!r})",
        )
    return header, int(first[2])


def _read_salvage(path: Path, topics: tuple[str, ...] | None, want_data: bool) -> _Contents:
    """Scan the file sequentially, keeping everything before the first damage."""
    raw = path.read_bytes()
    records = _records(memoryview(raw), len(_MAGIC))
    header, header_end = _salvage_header(path, raw, records)
    metadata: dict[str, dict[str, str]] = {}
    attachments: dict[str, bytes | None] = {}
    channel_topics: dict[int, str] = {}
    encodings: dict[str, str] = {}
    messages: list[tuple[str, int, bytes]] = []
    chunks = 0
    good_end = header_end
    stop = ""
    wanted = None if topics is None else set(topics)

    def take(record: Any) -> None:
        if isinstance(record, Channel):
            channel_topics[record.id] = record.topic
            encodings[record.topic] = record.message_encoding
        elif isinstance(record, Message) and wanted is not None:
            topic = channel_topics.get(record.channel_id)
            if topic is None:
                raise McapError(f"message on unknown channel {record.channel_id}")
            if topic in wanted:
                messages.append((topic, record.log_time, record.data))

    for offset, opcode, end, body in records:
        try:
            if opcode == Opcode.CHUNK:
                chunk = Chunk.read(_stream(body))
                inner = breakup_chunk(chunk, validate_crc=True)
                # Take a chunk only as a whole: a damaged one must not leave half its messages.
                staged_topics = dict(channel_topics)
                staged_len = len(messages)
                try:
                    for record in inner:
                        take(record)
                except McapError:
                    channel_topics.clear()
                    channel_topics.update(staged_topics)
                    del messages[staged_len:]
                    raise
                chunks += 1
            elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE):
                stream = _stream(body)
                if opcode == Opcode.CHANNEL:
                    take(Channel.read(stream))
                elif opcode == Opcode.MESSAGE:
                    take(Message.read(stream, len(body)))
                else:
                    Schema.read(stream)
            elif opcode == Opcode.METADATA:
                record = Metadata.read(_stream(body))
                metadata[record.name] = record.metadata
            elif opcode == Opcode.ATTACHMENT:
                att = Attachment.read(_stream(body))
                attachments[att.name] = att.data if want_data else None
            elif opcode in (Opcode.DATA_END, Opcode.FOOTER):
                good_end = end
                stop = "end of the data section"
                break
        except Exception as exc:  # any damage ends the salvage, whatever its kind
            stop = f"damaged record at byte {offset} ({type(exc).__name__}: {exc})"
            break
        good_end = end
    else:
        cut = good_end < len(raw)
        stop = f"a record cut off by the end of the file at byte {len(raw)}" if cut else "EOF"
    messages.sort(key=lambda m: m[1])  # stable: file order within one time
    note = (
        f"read without a summary (unfinished or truncated log): recovered {len(messages)} "
        f"messages from {chunks} complete chunks; stopped at {stop}; bytes after "
        f"{good_end} of {len(raw)} are lost"
    )
    return _Contents(
        header, metadata, attachments, channel_topics, encodings, messages, False, note
    )


def _stream(body: memoryview) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(bytes(body)))


def _open(path: Path, topics: tuple[str, ...] | None, want_data: bool = False) -> _Contents:
    _check_file(path)
    if _read_head(path) != _MAGIC:
        raise _fail(path, "not an MCAP file (no MCAP magic at the start)")
    contents = None
    if not path.name.endswith(ACTIVE_SUFFIX):
        contents = _read_finished(path, topics, want_data)
    if contents is None:
        contents = _read_salvage(path, topics, want_data)
    return contents


# ----------------------------------------------------------------------------- decoding


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _decode_state(
    path: Path, messages: list[tuple[int, bytes]], nq: int, nv: int, encoding: str
) -> dict:
    if encoding == "protobuf":
        return _decode_state_protobuf(path, messages, nq, nv)
    if encoding != "json":
        raise _fail(path, f"{TOPIC_ROBOT_STATE} has message encoding {encoding!r}")
    return _decode_state_json(path, messages, nq, nv)


def _decode_state_protobuf(path: Path, messages: list[tuple[int, bytes]], nq: int, nv: int) -> dict:
    """Format 2: every message has one fixed layout (:mod:`ca_biped.logs.protobuf`)."""
    try:
        family = P.robot_state_family(nq, nv, len(C.JOINT_NAMES))
        cols = family.decode([data for _, data in messages])
    except ValueError as exc:
        raise _fail(path, f"{TOPIC_ROBOT_STATE}: {exc} (qpos {nq}, qvel {nv} values)") from None

    def columns(*paths: str) -> np.ndarray:
        return np.column_stack([cols[p] for p in paths]) if messages else np.zeros((0, len(paths)))

    legs = C.LEGS
    return {
        "step": cols["step"].astype(np.int64),
        "time_s": np.array([t for t, _ in messages], dtype=np.float64) / 1e9,
        "qpos": cols["qpos"],
        "qvel": cols["qvel"],
        "joint_positions": cols["joints.position"],
        "joint_velocities": cols["joints.velocity"],
        "joint_torques": cols["joints.torque"],
        "reference": cols["joints.reference"],
        "pd_error": cols["joints.pd_error"],
        "base_state": columns(*(f"base.{c}" for c in BASE_STATE_COLUMNS)),
        "foot_normal_force": columns(*(f"feet.{s}.normal_force" for s in legs)),
        "foot_tangential_force": columns(*(f"feet.{s}.tangential_force" for s in legs)),
        "foot_in_contact": columns(*(f"feet.{s}.in_contact" for s in legs)).astype(bool),
        "com_position": columns("com.x", "com.z"),
        "com_velocity": columns("com.vx", "com.vz"),
    }


def _decode_state_json(path: Path, messages: list[tuple[int, bytes]], nq: int, nv: int) -> dict:
    """Format 1: one JSON object per sample."""
    n = len(messages)
    nj = len(C.JOINT_NAMES)
    out = {
        "step": np.zeros(n, dtype=np.int64),
        "time_s": np.zeros(n),
        "qpos": np.zeros((n, nq)),
        "qvel": np.zeros((n, nv)),
        "joint_positions": np.zeros((n, nj)),
        "joint_velocities": np.zeros((n, nj)),
        "joint_torques": np.zeros((n, nj)),
        "reference": np.zeros((n, nj)),
        "pd_error": np.zeros((n, nj)),
        "base_state": np.zeros((n, len(BASE_STATE_COLUMNS))),
        "foot_normal_force": np.zeros((n, 2)),
        "foot_tangential_force": np.zeros((n, 2)),
        "foot_in_contact": np.zeros((n, 2), dtype=bool),
        "com_position": np.zeros((n, 2)),
        "com_velocity": np.zeros((n, 2)),
    }
    rows: dict[str, list[Any]] = {k: [] for k in out}
    for i, (log_time, data) in enumerate(messages):
        try:
            m = orjson.loads(data)
            j = m["joints"]
            b = m["base"]
            feet = m["feet"]
            com = m["com"]
            rows["step"].append(m["step"])
            rows["qpos"].append(m["qpos"])
            rows["qvel"].append(m["qvel"])
            rows["joint_positions"].append(j["position"])
            rows["joint_velocities"].append(j["velocity"])
            rows["joint_torques"].append(j["torque"])
            rows["reference"].append(j["reference"])
            rows["pd_error"].append(j["pd_error"])
            rows["base_state"].append([b[c] for c in BASE_STATE_COLUMNS])
            rows["foot_normal_force"].append([feet[s]["normal_force"] for s in C.LEGS])
            rows["foot_tangential_force"].append([feet[s]["tangential_force"] for s in C.LEGS])
            rows["foot_in_contact"].append([feet[s]["in_contact"] for s in C.LEGS])
            rows["com_position"].append([com["x"], com["z"]])
            rows["com_velocity"].append([com["vx"], com["vz"]])
        except (orjson.JSONDecodeError, KeyError, TypeError) as exc:
            raise _fail(
                path, f"{TOPIC_ROBOT_STATE} message {i} (t = {log_time} ns) is malformed: {exc!r}"
            ) from None
        rows["time_s"].append(log_time / 1e9)
    for key, arr in out.items():
        if n:
            try:
                out[key] = np.array(rows[key], dtype=arr.dtype).reshape(arr.shape)
            except ValueError as exc:
                raise _fail(
                    path, f"{TOPIC_ROBOT_STATE} field for {key} has a bad shape: {exc}"
                ) from None
    return out


def _decode_phase(path: Path, messages: list[tuple[int, bytes]]) -> dict:
    m = len(messages)
    times = np.zeros(m, dtype=np.int64)
    code = np.full((m, 2), _NO_CODE, dtype=np.int16)
    predicted = np.full((m, 2), _NO_CODE, dtype=np.int16)
    fraction = np.zeros((m, 2))
    for i, (log_time, data) in enumerate(messages):
        try:
            msg = orjson.loads(data)
            for k, side in enumerate(C.LEGS):
                leg = msg[side]
                code[i, k] = leg["code"]
                value = leg["predicted_code"]
                predicted[i, k] = _NO_CODE if value is None else value
                fraction[i, k] = leg["phase_fraction"]
        except (orjson.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise _fail(path, f"{TOPIC_PHASE} message {i} is malformed: {exc!r}") from None
        times[i] = log_time
    return {"ns": times, "code": code, "predicted": predicted, "fraction": fraction}


def _decode_transitions(path: Path, messages: list[tuple[int, bytes]]) -> np.ndarray:
    rows = []
    for i, (_, data) in enumerate(messages):
        try:
            msg = orjson.loads(data)
            predicted = msg.get("predicted_code")
            rows.append(
                (
                    float(msg["time_s"]),
                    str(msg["leg"]),
                    int(msg["from_code"]),
                    int(msg["to_code"]),
                    str(msg["cause"]),
                    _NO_CODE if predicted is None else int(predicted),
                    bool(msg.get("mismatch", False)),
                    str(msg.get("note") or ""),
                )
            )
        except (orjson.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise _fail(path, f"{TOPIC_TRANSITIONS} message {i} is malformed: {exc!r}") from None
    cause_len = max([32, *(len(r[4]) for r in rows)])
    note_len = max([64, *(len(r[7]) for r in rows)])
    return np.array(rows, dtype=_transition_dtype(cause_len, note_len))


def _check_format(path: Path, run: dict[str, Any]) -> None:
    """Refuse a log format version this reader does not know (a log without the key, e.g.
    a test's hand-made file, is read by its channels' encodings)."""
    version = run.get("log_format")
    if version is not None and version not in READABLE_FORMAT_VERSIONS:
        readable = ", ".join(str(v) for v in READABLE_FORMAT_VERSIONS)
        raise _fail(
            path,
            f"log format version {version!r} is not one this reader reads ({readable}); "
            "a newer ca-biped wrote it",
        )


# ----------------------------------------------------------------------------- public API


def load_log(path: str | Path) -> RolloutLog:
    """Load a rollout log.

    Args:
        path: A ``*.mcap`` log, or an unfinished ``*.mcap.active`` one.

    Returns:
        The log's arrays and metadata. Unfinished or truncated files are salvaged (with a
        :class:`SalvageWarning`): every message in complete chunks before the damage.

    Raises:
        LogFormatError: The file does not exist, is not an MCAP file, is not a ca-biped
            rollout log (wrong profile or no ``run`` metadata), is of a log format version
            this reader does not read, is cut inside its header, lacks a needed channel, or
            has a malformed message. The message names the file and the problem.
    """
    p = Path(path)
    contents = _open(p, NEEDED_TOPICS)
    if not contents.finished:
        warnings.warn(f"{p}: {contents.note}", SalvageWarning, stacklevel=2)
    run_record = contents.metadata.get("run")
    if run_record is None:
        if contents.finished:
            raise _fail(p, "not a ca-biped rollout log (no 'run' metadata record)")
        run: dict[str, Any] = {}
    else:
        run = _decode_metadata(Metadata("run", run_record), p)
    _check_format(p, run)
    result_record = contents.metadata.get("result")
    result = (
        None if result_record is None else _decode_metadata(Metadata("result", result_record), p)
    )
    present = set(contents.topics.values())
    # A salvaged file cut before its first chunk has no channels yet: nothing to check.
    if contents.finished or present:
        missing = [t for t in NEEDED_TOPICS if t not in present]
        if missing:
            raise _fail(p, f"not a complete rollout log: missing channel(s) {', '.join(missing)}")
    by_topic: dict[str, list[tuple[int, bytes]]] = {t: [] for t in NEEDED_TOPICS}
    for topic, log_time, data in contents.messages:
        by_topic[topic].append((log_time, data))
    nq = len(run.get("qpos_order", ())) or len(C.BASE_JOINT_NAMES) + len(C.JOINT_NAMES)
    nv = len(run.get("qvel_order", ())) or nq
    encoding = contents.encodings.get(TOPIC_ROBOT_STATE, "json")
    state = _decode_state(p, by_topic[TOPIC_ROBOT_STATE], nq, nv, encoding)
    phase = _decode_phase(p, by_topic[TOPIC_PHASE])
    transitions = _decode_transitions(p, by_topic[TOPIC_TRANSITIONS])
    # CA codes at each sample: the last /ca/phase message at or before the sample.
    sample_ns = np.array([t for t, _ in by_topic[TOPIC_ROBOT_STATE]], dtype=np.int64)
    idx = np.searchsorted(phase["ns"], sample_ns, side="right") - 1
    ca_code = np.full((len(sample_ns), 2), _NO_CODE, dtype=np.int16)
    predicted = np.full((len(sample_ns), 2), _NO_CODE, dtype=np.int16)
    have = idx >= 0
    ca_code[have] = phase["code"][idx[have]]
    predicted[have] = phase["predicted"][idx[have]]
    joint_names = tuple(run.get("joint_order", C.JOINT_NAMES))
    arrays = {k: _frozen(v) for k, v in state.items()}
    return RolloutLog(
        path=p,
        finished=contents.finished,
        run=run,
        result=result,
        attachments=tuple(contents.attachments),
        message_counts={t: len(v) for t, v in by_topic.items()},
        ca_code=_frozen(ca_code),
        predicted_code=_frozen(predicted),
        phase_time_s=_frozen(phase["ns"] / 1e9),
        phase_code=_frozen(phase["code"]),
        phase_predicted_code=_frozen(phase["predicted"]),
        phase_fraction=_frozen(phase["fraction"]),
        transitions=_frozen(transitions),
        joint_names=joint_names,
        **arrays,
    )


def read_attachment(path: str | Path, name: str) -> bytes:
    """The bytes of one attachment of a log (e.g. the model XML).

    Raises:
        LogFormatError: Bad file (as :func:`load_log`) or no attachment of that name.
    """
    p = Path(path)
    contents = _open(p, None, want_data=True)
    data = contents.attachments.get(name)
    if data is None:
        names = ", ".join(contents.attachments) or "none"
        raise _fail(p, f"no attachment {name!r}; attachments: {names}")
    return data


def _summarise_run(run: dict[str, Any]) -> dict[str, Any]:
    controller = run.get("controller")
    return {
        "seed": run.get("seed"),
        "slope_deg": run.get("slope_deg"),
        "speed_class": run.get("speed_class"),
        "duration_s": run.get("duration_s"),
        "push": run.get("push"),
        "controller": controller.get("controller") if isinstance(controller, dict) else None,
    }


def list_logs(folder: str | Path) -> list[LogEntry]:
    """One row per log file (``*.mcap`` and ``*.mcap.active``) in a folder, sorted by name.

    Only metadata is read (no messages). Files that are not rollout logs are listed with
    status ``"invalid"`` and the reason, instead of raising.

    Raises:
        NotADirectoryError: ``folder`` is not an existing directory.
    """
    root = Path(folder)
    if not root.is_dir():
        raise NotADirectoryError(f"log folder not found or not a directory: {root}")
    files = sorted(
        p
        for p in root.iterdir()
        if p.is_file() and (p.name.endswith(".mcap") or p.name.endswith(".mcap" + ACTIVE_SUFFIX))
    )
    out = []
    for p in files:
        size = p.stat().st_size
        try:
            contents = _open(p, None)
            if "run" not in contents.metadata:
                raise _fail(p, "not a ca-biped rollout log (no 'run' metadata record)")
            run = _decode_metadata(Metadata("run", contents.metadata["run"]), p)
            record = contents.metadata.get("result")
            result = None if record is None else _decode_metadata(Metadata("result", record), p)
        except LogFormatError as exc:
            out.append(LogEntry(p, size, "invalid", {}, None, str(exc)))
            continue
        status = "unfinished" if result is None else str(result.get("termination", "unknown"))
        out.append(LogEntry(p, size, status, _summarise_run(run), result, ""))
    return out
