"""Self-describing MCAP rollout logs: the writer.

A log holds, per channel (JSON messages, JSON-Schema schemas from
:mod:`ca_biped.logs.schemas`):

=================== ========================== =============================================
topic               schema                     when
=================== ========================== =============================================
``/tf``             ``foxglove.FrameTransforms`` every logged sample: world -> each body
``/joint_states``   ``foxglove.JointStates``   every logged sample
``/robot_state``    ``ca_biped.RobotState``    every logged sample (the data the loader reads)
``/scene``          ``foxglove.SceneUpdate``   at the start, then every ``scene_interval_s``
``/ca/phase``       ``ca_biped.GaitPhase``     whenever either leg's CA code changes
``/ca/transitions`` ``ca_biped.Transition``    every CA transition record, with its cause
=================== ========================== =============================================

plus a ``run`` metadata record (written before the first step), a ``result`` metadata record
(written at the end), and attachments (the model XML, the controller configuration).

Determinism: every timestamp in the file is *simulation* time in integer nanoseconds,
computed as ``step_count * round(timestep * 1e9)`` (never accumulated floats, never the
wall clock; attachments carry time 0), JSON is produced by orjson with a fixed key order
(metadata: sorted keys), so the same configuration and seed give a byte-identical file.
Floats are written as the shortest repr that round-trips, so ``/robot_state`` (the channel
the loader reads) gives back every float64 bit for bit; the viewing-only channels ``/tf``
and ``/joint_states`` are rounded to 1e-5 (10 um, 10 urad), which keeps a simulated minute
of walking at the default rate near 4.3 MB instead of 5.5 MB.

Crash safety: the file is written as ``NAME.mcap.active`` and renamed to ``NAME.mcap`` by
:meth:`RolloutLogWriter.finish`; chunks are closed about once per simulated second, so a
killed process leaves a ``.active`` file whose complete chunks :mod:`ca_biped.logs.reader`
can salvage. :meth:`RolloutLogWriter.abort` removes the partial file.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from enum import Enum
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
from ca_biped.logs import schemas as S
from ca_biped.logs.fast_writer import FastMessageWriter
from ca_biped.logs.format import (
    ACTIVE_SUFFIX,
    LOG_FORMAT_VERSION,
    PROFILE,
    TOPIC_JOINT_STATES,
    TOPIC_PHASE,
    TOPIC_ROBOT_STATE,
    TOPIC_SCENE,
    TOPIC_TF,
    TOPIC_TRANSITIONS,
    TOPICS,
    active_path_for,
)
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
_FLOOR_LENGTH_M: Final = 200.0  # drawn floor: from 30 m behind the origin to 170 m ahead
_FLOOR_BEHIND_M: Final = 30.0
_FLOOR_WIDTH_M: Final = 3.0
_FLOOR_THICKNESS_M: Final = 0.02
_FLOOR_RGBA: Final = (0.55, 0.6, 0.65, 1.0)
_ZERO_DURATION: Final = {"sec": 0, "nsec": 0}
_VIEW_SCALE: Final = 1e5  # /tf and /joint_states are rounded to multiples of 1 / this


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


def _vec(v: Sequence[float]) -> dict[str, float]:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def _quat(q_wxyz: Sequence[float]) -> dict[str, float]:
    # MuJoCo quaternions are (w, x, y, z); Foxglove's are (x, y, z, w).
    return {
        "x": float(q_wxyz[1]),
        "y": float(q_wxyz[2]),
        "z": float(q_wxyz[3]),
        "w": float(q_wxyz[0]),
    }


def _color(rgba: Sequence[float]) -> dict[str, float]:
    return {"r": float(rgba[0]), "g": float(rgba[1]), "b": float(rgba[2]), "a": float(rgba[3])}


def _pose(pos: Sequence[float], quat_wxyz: Sequence[float]) -> dict[str, Any]:
    return {"position": _vec(pos), "orientation": _quat(quat_wxyz)}


def _rotate(quat_wxyz: np.ndarray, vec: Sequence[float]) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vec, dtype=np.float64), quat_wxyz)
    return out


def _primitive(
    kind: str,
    pos: Sequence[float],
    quat: Sequence[float],
    size: Sequence[float],
    rgba: Sequence[float],
) -> tuple[str, dict[str, Any]]:
    prim: dict[str, Any] = {"pose": _pose(pos, quat), "size": _vec(size)}
    if kind == "cylinders":
        prim["bottom_scale"] = 1.0
        prim["top_scale"] = 1.0
    prim["color"] = _color(rgba)
    return kind, prim


class _Views:
    """Views into a simulation's MjData buffers (they persist for the life of MjData)."""

    def __init__(self, sim: Simulation, jq: tuple[int, int], jv: tuple[int, int]) -> None:
        d = sim.data
        self.xpos = d.xpos[1:]
        self.xquat = d.xquat[1:]
        self.qpos = d.qpos
        self.qvel = d.qvel
        self.jq = d.qpos[jq[0] : jq[1]]
        self.jv = d.qvel[jv[0] : jv[1]]
        self.force = d.actuator_force
        self.sensordata = d.sensordata
        self.com = d.subtree_com[0]
        self.com_vel = d.subtree_linvel[0]
        nb, nj = self.xpos.shape[0], len(C.JOINT_NAMES)
        # Scratch buffer for the rounded viewing values: [xpos | xquat | q, qdot, torque].
        self.view = np.zeros(7 * nb + 3 * nj)
        self.view_pos = self.view[: 3 * nb].reshape(nb, 3)
        self.view_quat = self.view[3 * nb : 7 * nb].reshape(nb, 4)
        self.view_joints = self.view[7 * nb :].reshape(3, nj)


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

    Raises:
        FileExistsError: ``path`` or its ``.active`` file exists and ``overwrite`` is False.
        OSError: The directory is missing or not writable (nothing is left behind).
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
    ) -> None:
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
            compression=CompressionType.ZSTD,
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
        self._body_names = tuple(m.body(i).name for i in range(1, m.nbody))

        def jid(name: str) -> int:
            return int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name))

        qadr = [int(m.jnt_qposadr[jid(n)]) for n in C.JOINT_NAMES]
        vadr = [int(m.jnt_dofadr[jid(n)]) for n in C.JOINT_NAMES]
        self._jq = (qadr[0], qadr[-1] + 1)  # consecutive (Simulation checks this)
        self._jv = (vadr[0], vadr[-1] + 1)
        self._bq = tuple(int(m.jnt_qposadr[jid(n)]) for n in C.BASE_JOINT_NAMES)
        self._bv = tuple(int(m.jnt_dofadr[jid(n)]) for n in C.BASE_JOINT_NAMES)
        trunk = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, C.TRUNK_BODY))
        self._z0 = float(m.body_pos[trunk, 2])
        act = [int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n)) for n in C.ACTUATOR_NAMES]
        self._act_idx: list[int] | None = None if act == list(range(m.nu)) else act
        self._qpos_order, self._qvel_order = self._dof_names(m)
        self._data = sim.data
        self._views = _Views(sim, self._jq, self._jv)
        self._grf_idx = []
        for name in C.FOOT_FORCE_SENSORS:
            sid = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name))
            adr = int(m.sensor_adr[sid])
            self._grf_idx.append((adr + 1, adr + 3))  # sensor layout: [found, fx, fy, fz]
        self._build_templates()
        self._scene_entities = self._build_scene(m)
        self._last_codes: tuple[int, int] | None = None

    def _build_templates(self) -> None:
        """Message dicts reused for every sample: only their leaf values change.

        orjson serialises a message immediately, so reusing the dicts is safe; the field
        order of each template fixes the byte layout of the messages.
        """
        self._ts: dict[str, int] = {"sec": 0, "nsec": 0}
        transforms = []
        self._tf_slots = []
        for name in self._body_names:
            translation = {"x": 0.0, "y": 0.0, "z": 0.0}
            rotation = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
            transforms.append(
                {
                    "timestamp": self._ts,
                    "parent_frame_id": "world",
                    "child_frame_id": name,
                    "translation": translation,
                    "rotation": rotation,
                }
            )
            self._tf_slots.append((translation, rotation))
        self._tf_msg = {"transforms": transforms}
        self._js_slots = [
            {"name": n, "position": 0.0, "velocity": 0.0, "effort": 0.0} for n in C.JOINT_NAMES
        ]
        self._js_msg = {"timestamp": self._ts, "joints": self._js_slots}
        self._rs_base = dict.fromkeys(("x", "z", "pitch", "vx", "vz", "pitch_rate"), 0.0)
        self._rs_joints: dict[str, list[float]] = {
            key: [] for key in ("position", "velocity", "torque", "reference", "pd_error")
        }
        self._rs_feet = [
            {"normal_force": 0.0, "tangential_force": 0.0, "in_contact": False} for _ in C.LEGS
        ]
        self._rs_com = dict.fromkeys(("x", "z", "vx", "vz"), 0.0)
        self._rs_msg: dict[str, Any] = {
            "timestamp": self._ts,
            "step": 0,
            "base": self._rs_base,
            "qpos": [],
            "qvel": [],
            "joints": self._rs_joints,
            "feet": dict(zip(C.LEGS, self._rs_feet, strict=True)),
            "com": self._rs_com,
        }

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

    def _build_scene(self, m: mujoco.MjModel) -> list[dict[str, Any]]:
        """Entities (without timestamps) drawing every geom in its body's frame."""
        per_body: dict[int, dict[str, list[dict[str, Any]]]] = {}
        floor_entity: dict[str, Any] | None = None
        for g in range(m.ngeom):
            gtype = int(m.geom_type[g])
            body = int(m.geom_bodyid[g])
            pos = m.geom_pos[g].copy()
            quat = m.geom_quat[g].copy()
            size = m.geom_size[g]
            matid = int(m.geom_matid[g])
            rgba = m.mat_rgba[matid] if matid >= 0 else m.geom_rgba[g]
            prims: list[tuple[str, dict[str, Any]]] = []
            if gtype == mujoco.mjtGeom.mjGEOM_PLANE:
                # A plane is infinite; draw a long thin slab whose top face is the plane.
                centre = pos + _rotate(
                    quat, (_FLOOR_LENGTH_M / 2 - _FLOOR_BEHIND_M, 0.0, -_FLOOR_THICKNESS_M / 2)
                )
                dims = (_FLOOR_LENGTH_M, _FLOOR_WIDTH_M, _FLOOR_THICKNESS_M)
                floor_entity = self._entity(
                    "world" if body == 0 else m.body(body).name,
                    m.geom(g).name or f"geom{g}",
                    [_primitive("cubes", centre, quat, dims, _FLOOR_RGBA)],
                    frame_locked=body != 0,
                )
                continue
            if gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
                prims.append(_primitive("spheres", pos, quat, [2 * size[0]] * 3, rgba))
            elif gtype == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
                prims.append(_primitive("spheres", pos, quat, 2 * size[:3], rgba))
            elif gtype == mujoco.mjtGeom.mjGEOM_BOX:
                prims.append(_primitive("cubes", pos, quat, 2 * size[:3], rgba))
            elif gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
                dims = (2 * size[0], 2 * size[0], 2 * size[1])
                prims.append(_primitive("cylinders", pos, quat, dims, rgba))
            elif gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
                # Foxglove has no capsule: a cylinder plus a sphere at each end.
                r, half = float(size[0]), float(size[1])
                prims.append(_primitive("cylinders", pos, quat, (2 * r, 2 * r, 2 * half), rgba))
                for sign in (-1.0, 1.0):
                    end = pos + _rotate(quat, (0.0, 0.0, sign * half))
                    prims.append(_primitive("spheres", end, quat, (2 * r,) * 3, rgba))
            else:  # meshes and height fields are not drawn
                continue
            bucket = per_body.setdefault(body, {})
            for kind, prim in prims:
                bucket.setdefault(kind, []).append(prim)
        entities = []
        if floor_entity is not None:
            entities.append(floor_entity)
        for body in sorted(per_body):
            name = "world" if body == 0 else m.body(body).name
            prims = [(k, p) for k, ps in per_body[body].items() for p in ps]
            entities.append(self._entity(name, name, prims, frame_locked=body != 0))
        return entities

    @staticmethod
    def _entity(
        frame_id: str, entity_id: str, prims: list[tuple[str, dict[str, Any]]], frame_locked: bool
    ) -> dict[str, Any]:
        entity: dict[str, Any] = {
            "frame_id": frame_id,
            "id": entity_id,
            "lifetime": _ZERO_DURATION,
            "frame_locked": frame_locked,
            "metadata": [],
        }
        for kind in (
            "arrows",
            "cubes",
            "spheres",
            "cylinders",
            "lines",
            "triangles",
            "texts",
            "models",
        ):
            entity[kind] = [p for k, p in prims if k == kind]
        return entity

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
                ``units``, ``timestep_s``, ``ns_per_step``, ``topics``).
            attachments: ``(name, media_type, data)`` triples, stored with time 0.
            step: Physics step count at the start (0 for a rollout from reset).
        """
        self._require("open")
        w = self._writer
        w.start(profile=PROFILE, library=f"ca-biped/{__version__}; {LIBRARY_IDENTIFIER}")
        schema_ids: dict[str, int] = {}
        for topic, schema_name in TOPICS.items():
            if schema_name not in schema_ids:
                schema_ids[schema_name] = w.register_schema(
                    schema_name, "jsonschema", S.schema_bytes(schema_name)
                )
            cid = w.register_channel(topic, "json", schema_ids[schema_name])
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
        ns, ts = self._time(step)
        entities = [{"timestamp": ts, **e} for e in self._scene_entities]
        self._add(TOPIC_SCENE, ns, {"deletions": [], "entities": entities})

    def log_state(self, sim: Simulation, telemetry: ControllerTelemetry) -> None:
        """Publish ``/tf``, ``/joint_states`` and ``/robot_state`` for the current step.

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
        # This runs at the log rate, so it works on views into MjData made once, reuses
        # message templates, and converts arrays to Python floats with a few tolist calls.
        step = sim.step_count
        ns = step * self._ns_per_step
        ts = self._ts
        ts["sec"], ts["nsec"] = divmod(ns, 1_000_000_000)
        force = self._log_view_topics(ns)
        self._log_robot_state(ns, step, telemetry, force)

    def _log_view_topics(self, ns: int) -> np.ndarray:
        """``/tf`` and ``/joint_states`` at ``ns``; returns the actuator torques [N*m]."""
        # /tf and /joint_states are for viewing: rounded to 1e-5 (10 um, 10 urad), which
        # halves their compressed size. /robot_state keeps every float64 exactly.
        v = self._views
        np.multiply(v.xpos, _VIEW_SCALE, out=v.view_pos)
        np.multiply(v.xquat, _VIEW_SCALE, out=v.view_quat)
        np.multiply(v.jq, _VIEW_SCALE, out=v.view_joints[0])
        np.multiply(v.jv, _VIEW_SCALE, out=v.view_joints[1])
        force = v.force if self._act_idx is None else v.force[self._act_idx]
        np.multiply(force, _VIEW_SCALE, out=v.view_joints[2])
        buf = v.view
        np.rint(buf, out=buf)
        np.divide(buf, _VIEW_SCALE, out=buf)
        for (tr, rot), p, q in zip(
            self._tf_slots, v.view_pos.tolist(), v.view_quat.tolist(), strict=True
        ):
            tr["x"], tr["y"], tr["z"] = p
            rot["w"], rot["x"], rot["y"], rot["z"] = q  # MuJoCo (w,x,y,z) -> Foxglove keys
        self._add(TOPIC_TF, ns, self._tf_msg)
        for slot, a, b, c in zip(self._js_slots, *v.view_joints.tolist(), strict=True):
            slot["position"] = a
            slot["velocity"] = b
            slot["effort"] = c
        self._add(TOPIC_JOINT_STATES, ns, self._js_msg)
        return force

    def _log_robot_state(
        self, ns: int, step: int, telemetry: ControllerTelemetry, force: np.ndarray
    ) -> None:
        """``/robot_state`` at ``ns``: every float64 exactly."""
        v = self._views
        qpos = v.qpos.tolist()
        qvel = v.qvel.tolist()
        sd = v.sensordata.tolist()
        com = v.com.tolist()
        mujoco.mj_subtreeVel(self._model, self._data)  # fills subtree_* only; dynamics unaffected
        comv = v.com_vel.tolist()
        (q0, q1), (v0, v1) = self._jq, self._jv
        ix, iz, ip = self._bq
        vx, vz, vp = self._bv
        base = self._rs_base
        base["x"] = qpos[ix]
        base["z"] = qpos[iz] + self._z0
        base["pitch"] = qpos[ip]
        base["vx"] = qvel[vx]
        base["vz"] = qvel[vz]
        base["pitch_rate"] = qvel[vp]
        msg = self._rs_msg
        msg["step"] = step
        msg["qpos"] = qpos
        msg["qvel"] = qvel
        joints = self._rs_joints
        joints["position"] = qpos[q0:q1]
        joints["velocity"] = qvel[v0:v1]
        joints["torque"] = force.tolist()
        joints["reference"] = telemetry.reference_rad.tolist()
        joints["pd_error"] = telemetry.pd_error_rad.tolist()
        threshold = self._threshold
        for foot, (ifx, ifz) in zip(self._rs_feet, self._grf_idx, strict=True):
            # The sensor gives the foot's force on the floor; the reaction is its negative.
            normal = -sd[ifz]
            foot["normal_force"] = normal
            foot["tangential_force"] = -sd[ifx]
            foot["in_contact"] = normal > threshold
        c = self._rs_com
        c["x"], c["z"], c["vx"], c["vz"] = com[0], com[2], comv[0], comv[2]
        self._add(TOPIC_ROBOT_STATE, ns, msg)

    def log_phase(self, step: int, legs: tuple[LegPhase, LegPhase]) -> None:
        """Publish both legs' CA state on ``/ca/phase``."""
        self._require("started")
        ns, ts = self._time(step)
        payload: dict[str, Any] = {"timestamp": ts}
        for side, leg in zip(C.LEGS, legs, strict=True):
            code = int(leg.code)
            predicted = None if leg.predicted_code is None else int(leg.predicted_code)
            payload[side] = {
                "code": code,
                "bits": format(code, "04b"),
                "sub_phase": str(leg.sub_phase),
                "predicted_code": predicted,
                "predicted_bits": None if predicted is None else format(predicted, "04b"),
                "phase_fraction": float(leg.phase_fraction),
                "cycle_fraction": float(leg.cycle_fraction),
            }
        self._add(TOPIC_PHASE, ns, payload)
        self._last_codes = (int(legs[0].code), int(legs[1].code))

    def log_transitions(self, step: int, records: Iterable[Any]) -> None:
        """Publish CA transition records (NamedTuples with ``_asdict`` or mappings).

        Raises:
            ValueError: A record's ``leg`` is neither 0/1 nor ``"left"``/``"right"``.
        """
        self._require("started")
        ns, ts = self._time(step)
        for record in records:
            fields = record._asdict() if hasattr(record, "_asdict") else dict(record)
            payload: dict[str, Any] = {"timestamp": ts}
            for key, value in fields.items():
                payload[str(key)] = _plain(value)
            if "leg" in fields:
                payload["leg"] = _leg_name(fields["leg"])
            self._add(TOPIC_TRANSITIONS, ns, payload)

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
        """End the current chunk and push it to the file (a salvage point)."""
        self._require("started")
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
