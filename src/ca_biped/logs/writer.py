"""Self-describing MCAP rollout logs: the writer.

A log (format 2, :data:`~ca_biped.logs.format.LOG_FORMAT_VERSION`) holds these channels:

=================== ============================ ========= ===================================
topic               schema                       encoding  when
=================== ============================ ========= ===================================
``/robot_state``    ``ca_biped.RobotState``      protobuf  every logged sample (what the
                                                           loader reads: the full state)
``/tf``             ``foxglove.FrameTransforms`` protobuf  every ``display_interval_samples``-th
                                                           sample: world -> each body
``/joint_states``   ``foxglove.JointStates``     protobuf  with ``/tf``
``/scene``          ``foxglove.SceneUpdate``     JSON      at the start, then every
                                                           ``scene_interval_s``
``/ca/phase``       ``ca_biped.GaitPhase``       JSON      whenever either leg's CA code changes
``/ca/transitions`` ``ca_biped.Transition``      JSON      every CA transition, with its cause
=================== ============================ ========= ===================================

plus a ``run`` metadata record (written before the first step), a ``result`` metadata record
(written at the end), and attachments (the model XML, the controller configuration). JSON
channels have JSON-Schema schemas (:mod:`ca_biped.logs.schemas`), protobuf channels a
FileDescriptorSet (:mod:`ca_biped.logs.protobuf`); Foxglove reads both natively.

Cost: in log format 1, building and encoding three JSON messages per sample and compressing
them made logging at the default rate cost about half again the closed loop's time. Now the
state channels are protobuf messages of fixed layout, which :mod:`ca_biped.logs.state_rows`
fills from MuJoCo's arrays with raw buffer copies at the sample and encodes in bulk at the
next chunk end, with the phase and transition messages made then too; chunks are LZ4
(about half zstd's time). The viewing topics ``/tf`` and ``/joint_states`` need no more
than a screen shows, so they go at a display rate (a rollout's ``display_rate_hz``, 50 Hz
requested by default: every 2nd sample at the default log rate); everything an analysis
reads is in ``/robot_state`` at the log rate.

Determinism: every timestamp in the file is *simulation* time in integer nanoseconds,
computed as ``step_count * round(timestep * 1e9)`` (never accumulated floats, never the
wall clock; attachments carry time 0); JSON is produced by orjson with a fixed key order
(metadata: sorted keys) and protobuf from fixed templates, so the same configuration and
seed give a byte-identical file. Protobuf stores each float64 as its 8 bytes, so
``/robot_state`` (and ``/tf``, ``/joint_states``) give back every float64 bit for bit.

Crash safety: the file is written as ``NAME.mcap.active`` and renamed to ``NAME.mcap`` by
:meth:`RolloutLogWriter.finish`; chunks are closed about once per simulated second, and
what was logged since the last chunk is written into it as the chunk closes, so a killed
process leaves a ``.active`` file whose complete chunks :mod:`ca_biped.logs.reader` can
salvage (losing, as before, the last simulated second at most).
:meth:`RolloutLogWriter.abort` removes the partial file.
"""

from __future__ import annotations

import math
import operator
import os
from collections.abc import Iterable, Mapping, Sequence
from enum import Enum
from itertools import count, repeat
from pathlib import Path
from types import TracebackType
from typing import Any, Final

import mujoco
import numpy as np
import orjson
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, IndexType

from ca_biped import __version__
from ca_biped import constants as C
from ca_biped.control.interface import ControllerTelemetry, LegPhase
from ca_biped.logs import protobuf as P
from ca_biped.logs import schemas as S
from ca_biped.logs.fast_writer import FastMessageWriter
from ca_biped.logs.format import (
    ACTIVE_SUFFIX,
    LOG_FORMAT_VERSION,
    MESSAGE_ENCODINGS,
    PROFILE,
    SCHEMA_ENCODINGS,
    TOPIC_JOINT_STATES,
    TOPIC_PHASE,
    TOPIC_ROBOT_STATE,
    TOPIC_SCENE,
    TOPIC_TF,
    TOPIC_TRANSITIONS,
    TOPICS,
    active_path_for,
)
from ca_biped.logs.scene import scene_entities
from ca_biped.logs.state_rows import StateRows
from ca_biped.logs.targets import (
    check_log_target,
    is_regular,
    kind_of,
    lexists,
    lock_exclusive,
)
from ca_biped.sim.simulation import Simulation

__all__ = [
    "ACTIVE_SUFFIX",
    "LOG_FORMAT_VERSION",
    "PROFILE",
    "TOPICS",
    "RolloutLogWriter",
    "active_path_for",
    "encode_metadata",
]

_UNITS: Final[dict[str, str]] = {
    "time": "s (timestamps: integer ns of simulation time)",
    "length": "m",
    "angle": "rad",
    "velocity": "m/s",
    "angular_velocity": "rad/s",
    "force": "N",
    "torque": "N*m",
    "slope": "deg",
}
_JSON_SCALARS: Final = frozenset({str, int, float, bool, type(None)})
_ABSENT: Final = object()
_LOG_TIME: Final = operator.itemgetter(1)  # of an add_messages tuple
_STATE, _PHASE, _TRANSITIONS = 0, 1, 2  # kinds of pending entries
# LZ4, not zstd: on a default rollout it compressed the chunks in about half the time
# (2.4 % of the closed loop's time less) for 16 % more bytes (3.4 instead of 2.9 MB per
# simulated minute); Foxglove and the mcap readers take both.
_CHUNK_COMPRESSION: Final = CompressionType.LZ4


def encode_metadata(values: Mapping[str, Any]) -> dict[str, str]:
    """MCAP metadata is string -> string: every value is stored as its JSON text.

    Keys are sorted and nested objects serialised with sorted keys, so the record's bytes
    depend only on the values.
    """
    out: dict[str, str] = {}
    for key in sorted(values):
        out[key] = orjson.dumps(_plain(values[key]), option=orjson.OPT_SORT_KEYS).decode()
    return out


def _plain(value: Any) -> Any:
    """A JSON-ready copy of a value: numpy scalars/arrays, enums, paths, tuples handled."""
    if type(value) in _JSON_SCALARS:  # exact types: not an enum or a numpy scalar
        return value
    if isinstance(value, Enum) and isinstance(value, str):
        return value.value  # a str-valued enum (a transition's cause) logs its value
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, Enum):
        return value.name
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (int, float)):
        return value
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return str(value)


def _stamp(ns: int) -> dict[str, int]:
    """A JSON ``time`` of a log time in integer ns."""
    sec, nsec = divmod(ns, 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def _leg_name(value: Any) -> str:
    if isinstance(value, Enum):
        value = value.name
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"transition leg must be 0/1 or 'left'/'right', got {value!r}")
    if isinstance(value, (int, np.integer)) and int(value) in (0, 1):
        return C.LEGS[int(value)]
    if isinstance(value, str) and value.lower() in C.LEGS:
        return value.lower()
    raise ValueError(f"transition leg must be 0/1 or 'left'/'right', got {value!r}")


class RolloutLogWriter:
    """Writes one rollout to an MCAP file (see the module docstring for the layout).

    Use as a context manager; leaving the block through an exception aborts (removes the
    partial file), leaving it normally without :meth:`finish` keeps the ``.active`` file.

    Args:
        path: Final file name (conventionally ``*.mcap``); data goes to ``path + ".active"``
            until :meth:`finish`.
        sim: The simulation that will be logged (its model defines bodies, geoms, joints).
        overwrite: Replace an existing ``path`` (and a stale ``.active`` file).
        chunk_size_bytes: Upper bound of an uncompressed chunk.
        flush_interval_s: Simulated time between chunk ends (crash-safety granularity) [s].
        scene_interval_s: Simulated time between repeated ``/scene`` messages [s].
        contact_threshold_n: Vertical force above which a foot is logged as in contact [N];
            give the simulation's own threshold if it was built with a non-default one.
        display_interval_samples: The viewing topics (``/tf``, ``/joint_states``) are
            published with every this-many-th state sample, the first one included (1:
            with every sample); ``/robot_state`` always has every sample.

    Raises:
        FileExistsError: ``path`` or its ``.active`` file exists and ``overwrite`` is False.
        OSError: The directory is missing or not writable (nothing is left behind).
        ValueError: An interval or size is out of range (checked before any file exists).
    """

    def __init__(
        self,
        path: str | Path,
        sim: Simulation,
        *,
        overwrite: bool = False,
        chunk_size_bytes: int = 1 << 20,
        flush_interval_s: float = 1.0,
        scene_interval_s: float = 2.0,
        contact_threshold_n: float = C.CONTACT_THRESHOLD_N,
        display_interval_samples: int = 1,
    ) -> None:
        every = display_interval_samples
        if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
            raise ValueError(
                f"display_interval_samples must be an integer >= 1 (state samples), got {every!r}"
            )
        for name, value in (
            ("flush_interval_s", flush_interval_s),
            ("scene_interval_s", scene_interval_s),
        ):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0 [s], got {value!r}")
        if chunk_size_bytes < 1024:
            raise ValueError(f"chunk_size_bytes must be >= 1024, got {chunk_size_bytes!r}")
        self._path = Path(path)
        self._active = active_path_for(self._path)
        self._overwrite = bool(overwrite)
        check_log_target(self._path, overwrite=overwrite)
        if lexists(self._active):
            self._active.unlink()  # stale: check_log_target found it unlocked
        # Exclusive create: two rollouts never write into the same file; the lock, held until
        # the file is finished or aborted, tells other rollouts that it is being written.
        self._file = open(self._active, "xb")  # noqa: SIM115 (closed in finish/abort)
        lock_exclusive(self._file)
        self._writer = FastMessageWriter(
            self._file,
            chunk_size=chunk_size_bytes,
            compression=_CHUNK_COMPRESSION,
            index_types=IndexType.ALL,
            repeat_channels=True,
            repeat_schemas=True,
            use_chunking=True,
            use_statistics=True,
            use_summary_offsets=True,
        )
        self._state = "open"  # open -> started -> finished | aborted
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self._threshold = float(contact_threshold_n)
        self._display_every = int(every)
        self._samples = 0  # state samples logged so far
        self._prepare(sim, flush_interval_s, scene_interval_s)

    # ----------------------------------------------------------------- set-up
    def _prepare(self, sim: Simulation, flush_interval_s: float, scene_interval_s: float) -> None:
        m = sim.model
        self._model = m
        self._ns_per_step = round(float(m.opt.timestep) * 1e9)
        if self._ns_per_step <= 0:
            raise ValueError(f"timestep {m.opt.timestep!r} s is too small to log in integer ns")
        self._flush_every = max(1, round(flush_interval_s / float(m.opt.timestep)))
        self._scene_every = max(1, round(scene_interval_s / float(m.opt.timestep)))
        self._next_flush = self._flush_every
        self._next_scene = self._scene_every
        self._qpos_order, self._qvel_order = self._dof_names(m)
        self._data = sim.data
        self._rows = StateRows(sim, self._threshold)
        # What was logged and is not written yet, in call (so time) order: (kind, log time
        # [ns], display flag | phase values | transition records); state samples are rows.
        self._pending: list[tuple[int, int, Any]] = []
        self._scene_entities = scene_entities(m)
        self._last_codes: tuple[int, int] | None = None

    @staticmethod
    def _dof_names(m: mujoco.MjModel) -> tuple[list[str], list[str]]:
        qnames = [""] * m.nq
        vnames = [""] * m.nv
        for j in range(m.njnt):
            name = m.joint(j).name
            nq = {0: 7, 1: 4}.get(int(m.jnt_type[j]), 1)  # free, ball, slide/hinge
            nv = {0: 6, 1: 3}.get(int(m.jnt_type[j]), 1)
            for k in range(nq):
                qnames[int(m.jnt_qposadr[j]) + k] = name if nq == 1 else f"{name}[{k}]"
            for k in range(nv):
                vnames[int(m.jnt_dofadr[j]) + k] = name if nv == 1 else f"{name}[{k}]"
        return qnames, vnames

    # ----------------------------------------------------------------- properties
    @property
    def path(self) -> Path:
        """The final file name."""
        return self._path

    @property
    def active_path(self) -> Path:
        """The in-progress file name."""
        return self._active

    @property
    def qpos_order(self) -> list[str]:
        """Name of each ``qpos`` entry as logged."""
        return list(self._qpos_order)

    def _time(self, step: int) -> tuple[int, dict[str, int]]:
        ns = step * self._ns_per_step
        sec, nsec = divmod(ns, 1_000_000_000)
        return ns, {"sec": sec, "nsec": nsec}

    def _add(self, topic: str, ns: int, payload: Any) -> None:
        channel = self._channels[topic]
        seq = self._sequence[channel]
        self._sequence[channel] = seq + 1
        self._writer.add_message(channel, ns, orjson.dumps(payload), ns, seq)

    def _require(self, state: str) -> None:
        if self._state != state:
            raise RuntimeError(f"log writer is {self._state}; this call needs it {state}")

    # ----------------------------------------------------------------- writing
    def start(
        self,
        run: Mapping[str, Any],
        attachments: Iterable[tuple[str, str, bytes]] = (),
        *,
        step: int = 0,
    ) -> None:
        """Write the header, schemas, channels, the ``run`` metadata, attachments and the scene.

        Args:
            run: Run description (configuration, versions, ...); the writer adds the log
                layout keys (``log_format``, ``joint_order``, ``qpos_order``, ``qvel_order``,
                ``units``, ``timestep_s``, ``ns_per_step``, ``topics``,
                ``message_encodings``, ``display_interval_samples``).
            attachments: ``(name, media_type, data)`` triples, stored with time 0.
            step: Physics step count at the start (0 for a rollout from reset).
        """
        self._require("open")
        w = self._writer
        w.start(profile=PROFILE, library=f"ca-biped/{__version__}; {LIBRARY_IDENTIFIER}")
        schema_ids: dict[str, int] = {}
        for topic, schema_name in TOPICS.items():
            encoding = MESSAGE_ENCODINGS[topic]
            if schema_name not in schema_ids:
                data = (
                    P.file_descriptor_set(schema_name)
                    if encoding == "protobuf"
                    else S.schema_bytes(schema_name)
                )
                schema_ids[schema_name] = w.register_schema(
                    schema_name, SCHEMA_ENCODINGS[encoding], data
                )
            cid = w.register_channel(topic, encoding, schema_ids[schema_name])
            self._channels[topic] = cid
            self._sequence[cid] = 0
        meta = dict(run)
        meta.update(
            log_format=LOG_FORMAT_VERSION,
            joint_order=list(C.JOINT_NAMES),
            qpos_order=self._qpos_order,
            qvel_order=self._qvel_order,
            units=_UNITS,
            timestep_s=float(self._model.opt.timestep),
            ns_per_step=self._ns_per_step,
            topics=TOPICS,
            message_encodings=MESSAGE_ENCODINGS,
            display_interval_samples=self._display_every,
        )
        w.add_metadata("run", encode_metadata(meta))
        for name, media_type, data in attachments:
            # Simulation time 0, not the wall clock: files must be reproducible.
            w.add_attachment(
                create_time=0, log_time=0, name=name, media_type=media_type, data=bytes(data)
            )
        self._state = "started"
        self.log_scene(step)
        self._next_scene = step + self._scene_every
        self._next_flush = step + self._flush_every

    def log_scene(self, step: int) -> None:
        """Publish the bodies' shapes (static, in body frames) on ``/scene``."""
        self._require("started")
        self._write_pending()  # keeps the chunk in time order
        ns, ts = self._time(step)
        entities = [{"timestamp": ts, **e} for e in self._scene_entities]
        self._add(TOPIC_SCENE, ns, {"deletions": [], "entities": entities})

    def log_state(self, sim: Simulation, telemetry: ControllerTelemetry) -> None:
        """Publish ``/robot_state`` for the current step, and on every
        ``display_interval_samples``-th call (the first one included) ``/tf`` and
        ``/joint_states``.

        ``qpos``/``qvel`` are the current state; body poses, contact forces, torques and the
        centre of mass are those MuJoCo computed at the start of the last physics step
        (calling ``mj_forward`` here would be exact but costs time; it would not change the
        trajectory).

        Raises:
            ValueError: ``sim`` is not the simulation the writer was built for.
        """
        self._require("started")
        if sim.data is not self._data:
            raise ValueError("log_state was given a different Simulation than the writer's")
        # At the log rate only the copies into a row happen here (StateRows explains why);
        # the messages are made and written at the next chunk end.
        display = self._samples % self._display_every == 0
        self._rows.add(telemetry, display)
        self._samples += 1
        self._pending.append((_STATE, sim.step_count * self._ns_per_step, display))
        if self._rows.full:
            self._write_pending()

    def _write_pending(self) -> None:
        """Make and write the messages of what was logged since the last call, in the order
        it came (so in time order)."""
        pending = self._pending
        if not pending:
            return
        samples = [(ns, display) for kind, ns, display in pending if kind == _STATE]
        times = [ns for ns, _ in samples]
        shown = [i for i, (_, display) in enumerate(samples) if display]
        state, transforms, joints = self._rows.encode(
            [ns // self._ns_per_step for ns in times], times, shown
        )
        shown_times = [times[i] for i in shown]
        channels, sequence = self._channels, self._sequence
        out: list[tuple[int, int, bytes | memoryview, int, int]] = []
        for topic, stamps, datas in (
            (TOPIC_ROBOT_STATE, times, state),
            (TOPIC_TF, shown_times, transforms),
            (TOPIC_JOINT_STATES, shown_times, joints),
        ):
            channel = channels[topic]
            first = sequence[channel]
            sequence[channel] = first + len(datas)
            out += zip(repeat(channel), stamps, datas, stamps, count(first), strict=False)
        for kind, ns, data in pending:
            if kind == _PHASE:
                out.append(self._numbered(TOPIC_PHASE, ns, self._phase_message(ns, data)))
            elif kind == _TRANSITIONS:
                stamp = _stamp(ns)
                for record in data:
                    message = self._transition_message(stamp, record)
                    out.append(self._numbered(TOPIC_TRANSITIONS, ns, message))
        # In time order; a stable sort keeps each topic's order, and at one time the order
        # of logging: the state topics, then the phase, then the transitions.
        out.sort(key=_LOG_TIME)
        self._writer.add_messages(out)
        pending.clear()

    def _numbered(self, topic: str, ns: int, data: bytes) -> tuple[int, int, bytes, int, int]:
        """An add_messages tuple for ``topic`` at ``ns``, with the topic's next sequence."""
        channel = self._channels[topic]
        seq = self._sequence[channel]
        self._sequence[channel] = seq + 1
        return channel, ns, data, ns, seq

    def log_phase(self, step: int, legs: tuple[LegPhase, LegPhase]) -> None:
        """Publish both legs' CA state on ``/ca/phase`` (written with the pending samples)."""
        self._require("started")
        values = tuple(
            (
                int(leg.code),
                str(leg.sub_phase),
                None if leg.predicted_code is None else int(leg.predicted_code),
                float(leg.phase_fraction),
                float(leg.cycle_fraction),
            )
            for leg in legs
        )
        self._pending.append((_PHASE, step * self._ns_per_step, values))
        self._last_codes = (values[0][0], values[1][0])

    def _phase_message(self, ns: int, values: tuple[tuple[Any, ...], ...]) -> bytes:
        payload: dict[str, Any] = {"timestamp": _stamp(ns)}
        for side, (code, sub_phase, predicted, phase_fraction, cycle_fraction) in zip(
            C.LEGS, values, strict=True
        ):
            payload[side] = {
                "code": code,
                "bits": format(code, "04b"),
                "sub_phase": sub_phase,
                "predicted_code": predicted,
                "predicted_bits": None if predicted is None else format(predicted, "04b"),
                "phase_fraction": phase_fraction,
                "cycle_fraction": cycle_fraction,
            }
        return orjson.dumps(payload)

    def log_transitions(self, step: int, records: Iterable[Any]) -> None:
        """Publish CA transition records (NamedTuples with ``_asdict`` or mappings), written
        with the pending samples.

        Raises:
            ValueError: A record's ``leg`` is neither 0/1 nor ``"left"``/``"right"``.
        """
        self._require("started")
        kept = []
        for record in records:
            if not hasattr(record, "_asdict"):
                record = dict(record)  # a NamedTuple is immutable; a mapping is copied
                leg = record.get("leg", _ABSENT)
            else:
                leg = getattr(record, "leg", _ABSENT)
            if leg is not _ABSENT:
                _leg_name(leg)  # a bad leg raises here, not when the chunk is written
            kept.append(record)
        if kept:
            self._pending.append((_TRANSITIONS, step * self._ns_per_step, kept))

    @staticmethod
    def _transition_message(stamp: dict[str, int], record: Any) -> bytes:
        fields = record._asdict() if hasattr(record, "_asdict") else record
        payload: dict[str, Any] = {"timestamp": stamp}
        for key, value in fields.items():
            payload[str(key)] = _plain(value)
        if "leg" in fields:
            payload["leg"] = _leg_name(fields["leg"])
        return orjson.dumps(payload)

    def log_tick(
        self,
        sim: Simulation,
        telemetry: ControllerTelemetry | None,
        transitions: Sequence[Any] = (),
        *,
        sample: bool = True,
    ) -> None:
        """Everything a rollout logs at one control tick, called right after the update.

        Publishes the state when ``sample`` is true, ``/ca/phase`` when a leg's code changed,
        the transitions, the periodic ``/scene``, and ends the chunk about once per simulated
        second. ``telemetry`` may be None on ticks without a sample when the controller has
        no CA (there is no phase to watch then).

        Raises:
            ValueError: ``sample`` is true but ``telemetry`` is None.
        """
        step = sim.step_count
        # Chunk boundary and scene first: a chunk then never spans more than the interval,
        # and a new chunk starts with the scene, which helps a viewer that seeks.
        if step >= self._next_flush:
            self.flush()
            self._next_flush = step + self._flush_every
        if step >= self._next_scene:
            self.log_scene(step)
            self._next_scene = step + self._scene_every
        if sample:
            if telemetry is None:
                raise ValueError("a state sample needs the controller's telemetry")
            self.log_state(sim, telemetry)
        legs = None if telemetry is None else telemetry.legs
        if legs is not None and (int(legs[0].code), int(legs[1].code)) != self._last_codes:
            self.log_phase(step, legs)
        if transitions:
            self.log_transitions(step, transitions)

    def flush(self) -> None:
        """Write the pending samples, end the current chunk and push it to the file (a
        salvage point)."""
        self._require("started")
        self._write_pending()
        self._writer.flush()

    def finish(self, result: Mapping[str, Any]) -> int:
        """Write the ``result`` metadata and the summary, close, rename to the final name.

        Returns:
            Size of the finished file [bytes].

        Raises:
            FileExistsError: The final name appeared meanwhile and ``overwrite`` is False
                (the finished data stays in the ``.active`` file).
        """
        self._require("started")
        # End the data chunk first so that a salvaged copy keeps the result record too.
        self._write_pending()
        self._writer.flush()
        self._writer.add_metadata("result", encode_metadata(result))
        self._writer.finish()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._state = "finished"
        # The file stays open, and so locked, until it has its final name: no other rollout
        # can take the .active name in between.
        try:
            self._publish()
        finally:
            self._file.close()
        return self._path.stat().st_size

    def _publish(self) -> None:
        """Give the finished ``.active`` file its final name."""
        if lexists(self._path) and not is_regular(self._path):
            raise FileExistsError(
                f"{self._path} became {kind_of(self._path)} while writing; the finished log "
                f"is in {self._active}"
            )
        if self._overwrite:
            os.replace(self._active, self._path)
            return
        # A hard link fails if the target exists, so a log appearing meanwhile survives.
        try:
            os.link(self._active, self._path)
        except FileExistsError:
            raise FileExistsError(
                f"log {self._path} appeared while writing; the finished log is in {self._active}"
            ) from None
        except OSError:  # file systems without hard links
            os.replace(self._active, self._path)
        else:
            self._active.unlink()

    def abort(self) -> None:
        """Close and delete the partial file (idempotent; a finished log is left alone)."""
        if self._state in ("finished", "aborted"):
            return
        self._state = "aborted"
        try:
            self._active.unlink(missing_ok=True)  # while still locked: nobody else has it
        finally:
            self._file.close()

    def close_unfinished(self) -> None:
        """Close without finishing: the ``.active`` file stays for salvage."""
        if self._state in ("finished", "aborted"):
            return
        if self._state == "open":  # nothing was written: nothing worth keeping
            self.abort()
            return
        self._write_pending()
        self._writer.flush()
        self._file.close()
        self._state = "aborted"

    def __enter__(self) -> RolloutLogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is not None:
            self.abort()
        else:
            self.close_unfinished()
