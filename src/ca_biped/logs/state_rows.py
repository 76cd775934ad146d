"""The state channels of a rollout log, sampled cheaply and encoded in bulk.

``/robot_state`` (every logged sample), ``/tf`` and ``/joint_states`` (display samples) carry
numbers that MuJoCo already holds in float64 arrays. At the log rate the writer runs between
physics steps, which evict the interpreter from the CPU caches, so every call there costs
several times what it costs in a tight loop. :class:`StateRows` therefore does as little as
possible per sample: it copies MjData's arrays, as they are, into one row of a byte buffer
(raw buffer copies into memoryviews made once, far cheaper than numpy calls or Python
floats). When the writer ends a chunk (about once per simulated second), :meth:`encode`
derives the few computed values for all the rows at once (numpy, vectorised) and gathers the
three protobuf messages from the rows (:class:`ca_biped.logs.protobuf.Packer`).

A row holds, as float64: qpos | qvel | actuator_force | reference | pd_error | sensordata |
subtree_com[0] | subtree_linvel[0] | base z | the feet's ground reactions (left normal, left
tangential, right normal, right tangential) | the step (uint64) | the two contact flags (a
byte each, padded) | xpos[1:] | xquat[1:] (MuJoCo's w, x, y, z). The state part comes first
(what ``/robot_state`` and ``/joint_states`` read), the body poses last (what ``/tf`` reads),
so each message copies only its part. Every value is copied bit for bit; the derived ones
(a negation, one addition, a comparison) are the float64 operations the JSON writer of log
format 1 did, so both formats hold the same numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Final

import mujoco
import numpy as np

from ca_biped import constants as C
from ca_biped.control.interface import ControllerTelemetry
from ca_biped.logs import protobuf as P
from ca_biped.sim.simulation import Simulation

__all__ = ["StateRows"]

#: Samples a :class:`StateRows` holds at most (a writer encodes them when it is full).
CAPACITY: Final = 256


def _copy_float64(destination: memoryview, values: np.ndarray) -> None:
    """Copy an array into a float64 memoryview: one buffer copy for a 1-D float64 array of
    the right length, anything else is converted first.

    Raises:
        ValueError: ``values`` has the wrong number of elements.
    """
    try:
        destination[:] = values.data
    except (TypeError, ValueError):  # another dtype or shape
        converted = np.ascontiguousarray(values, dtype=np.float64).reshape(-1)
        if converted.size != len(destination):
            raise ValueError(
                f"telemetry array of {converted.size} values, expected {len(destination)}"
            ) from None
        destination[:] = converted.data


class StateRows:
    """Samples of one simulation's state, waiting to be encoded as protobuf messages.

    Args:
        sim: The simulation (its model fixes the layout; its MjData is read at each sample).
        contact_threshold_n: Vertical force above which a foot is in contact [N].
        capacity: Samples held at most.
    """

    def __init__(
        self, sim: Simulation, contact_threshold_n: float, capacity: int = CAPACITY
    ) -> None:
        m = sim.model
        self._model, self._data = m, sim.data
        self._threshold = float(contact_threshold_n)
        self.capacity = capacity
        self._n = 0
        self._index_model(m)
        nj, nb = len(C.JOINT_NAMES), m.nbody - 1
        self._sizes = {
            "qpos": m.nq,
            "qvel": m.nv,
            "force": m.nu,
            "reference": nj,
            "pd_error": nj,
            "sensordata": m.nsensordata,
            "com": 3,
            "com_vel": 3,
            "base_z": 1,
            "feet": 4,
            "step": 1,
            "flags": 1,
            "xpos": 3 * nb,
            "xquat": 4 * nb,
        }
        self._at: dict[str, int] = {}  # first float64 of each region
        width = 0
        for name, n in self._sizes.items():
            self._at[name] = width
            width += n
        self._rows = np.zeros((capacity, 8 * width), dtype=np.uint8)
        self._state_bytes = 8 * self._at["xpos"]  # the rows' state part: [0, this)
        self._joint_bytes = 8 * self._at["reference"]  # qpos | qvel | force: [0, this)
        self._build_packers(m)
        d = sim.data
        self._flat = self._rows.data.cast("B")
        self._state_arrays = tuple(
            (name, array.data.cast("B"))
            for name, array in (
                ("qpos", d.qpos),
                ("qvel", d.qvel),
                ("force", d.actuator_force),
                ("sensordata", d.sensordata),
                ("com", d.subtree_com[0]),
                ("com_vel", d.subtree_linvel[0]),
            )
        )
        self._pose_arrays = (
            ("xpos", d.xpos[1:].data.cast("B")),
            ("xquat", d.xquat[1:].data.cast("B")),
        )
        self._targets: list[Any] = [None] * capacity  # made when a row is first used

    def _index_model(self, m: mujoco.MjModel) -> None:
        """Where the logged quantities live in MjData."""

        def jid(name: str) -> int:
            return int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name))

        qadr = [int(m.jnt_qposadr[jid(n)]) for n in C.JOINT_NAMES]
        vadr = [int(m.jnt_dofadr[jid(n)]) for n in C.JOINT_NAMES]
        self._jq = (qadr[0], qadr[-1] + 1)  # consecutive (Simulation checks this)
        self._jv = (vadr[0], vadr[-1] + 1)
        self._bq = tuple(int(m.jnt_qposadr[jid(n)]) for n in C.BASE_JOINT_NAMES)
        self._bv = tuple(int(m.jnt_dofadr[jid(n)]) for n in C.BASE_JOINT_NAMES)
        trunk = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, C.TRUNK_BODY))
        self._z0 = float(m.body_pos[trunk, 2])  # the z slide moves the trunk from here [m]
        self._act = [
            int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n)) for n in C.ACTUATOR_NAMES
        ]
        self._grf: list[tuple[int, int]] = []  # (fx, fz) of each foot's force sensor
        for name in C.FOOT_FORCE_SENSORS:
            sid = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name))
            adr = int(m.sensor_adr[sid])
            self._grf.append((adr + 1, adr + 3))  # sensor layout: [found, fx, fy, fz]
        self.body_names = tuple(m.body(i).name for i in range(1, m.nbody))

    def _f8(self, region: str, *elements: int) -> list[int]:
        """Byte offsets in a row of float64 elements of a region."""
        return [8 * (self._at[region] + k) for k in elements]

    def _build_packers(self, m: mujoco.MjModel) -> None:
        """The three messages' packers: which row bytes each value comes from."""
        f8, nj = self._f8, len(C.JOINT_NAMES)
        (q0, q1), (v0, v1) = self._jq, self._jv
        ix, _, ip = self._bq
        vx, vz, vp = self._bv
        state = {
            "base.x": f8("qpos", ix),
            "base.z": f8("base_z", 0),
            "base.pitch": f8("qpos", ip),
            "base.vx": f8("qvel", vx),
            "base.vz": f8("qvel", vz),
            "base.pitch_rate": f8("qvel", vp),
            "qpos": f8("qpos", *range(m.nq)),
            "qvel": f8("qvel", *range(m.nv)),
            "joints.position": f8("qpos", *range(q0, q1)),
            "joints.velocity": f8("qvel", *range(v0, v1)),
            "joints.torque": f8("force", *self._act),
            "joints.reference": f8("reference", *range(nj)),
            "joints.pd_error": f8("pd_error", *range(nj)),
            "com.x": f8("com", 0),
            "com.z": f8("com", 2),
            "com.vx": f8("com_vel", 0),
            "com.vz": f8("com_vel", 2),
        }
        for k, side in enumerate(C.LEGS):
            state[f"feet.{side}.normal_force"] = f8("feet", 2 * k)
            state[f"feet.{side}.tangential_force"] = f8("feet", 2 * k + 1)
        flags = 8 * self._at["flags"]
        self._state = P.Packer(
            P.robot_state_family(m.nq, m.nv, nj),
            self._state_bytes,
            state,
            flags={f"feet.{side}.in_contact": flags + k for k, side in enumerate(C.LEGS)},
            integers={"step": 8 * self._at["step"]},
        )
        nb = len(self.body_names)
        transforms: dict[str, list[int]] = {}
        names: dict[str, str] = {}
        for b, name in enumerate(self.body_names):
            names[f"transforms[{b}].parent_frame_id"] = "world"
            names[f"transforms[{b}].child_frame_id"] = name
            # Offsets within the rows' body-pose part, which begins at xpos.
            for k, axis in enumerate("xyz"):
                transforms[f"transforms[{b}].translation.{axis}"] = [24 * b + 8 * k]
            for k, axis in enumerate("wxyz"):  # MuJoCo's order; Foxglove names the fields
                transforms[f"transforms[{b}].rotation.{axis}"] = [24 * nb + 32 * b + 8 * k]
        self._transforms = P.Packer(
            P.LayoutFamily(P.FRAME_TRANSFORMS, counts={"transforms": nb}, strings=names),
            self._rows.shape[1] - self._state_bytes,
            transforms,
        )
        joints: dict[str, list[int]] = {}
        names = {}
        for j, name in enumerate(C.JOINT_NAMES):
            names[f"joints[{j}].name"] = name
            joints[f"joints[{j}].position"] = f8("qpos", q0 + j)
            joints[f"joints[{j}].velocity"] = f8("qvel", v0 + j)
            joints[f"joints[{j}].effort"] = f8("force", self._act[j])
        self._joints = P.Packer(
            P.LayoutFamily(P.JOINT_STATES, counts={"joints": nj}, strings=names),
            self._joint_bytes,
            joints,
        )

    def _row_targets(self, k: int) -> Any:
        """Row ``k``'s copy targets: (state copies, pose copies, reference, pd_error)."""
        flat, at, sizes, row = self._flat, self._at, self._sizes, self._rows.shape[1]

        def region(name: str) -> memoryview:
            start = k * row + 8 * at[name]
            return flat[start : start + 8 * sizes[name]]

        targets = (
            tuple((region(name), array) for name, array in self._state_arrays),
            tuple((region(name), array) for name, array in self._pose_arrays),
            region("reference").cast("d"),  # float64 views: telemetry arrays copy in as is
            region("pd_error").cast("d"),
        )
        self._targets[k] = targets
        return targets

    def __len__(self) -> int:
        return self._n

    @property
    def full(self) -> bool:
        """No room for another sample."""
        return self._n == self.capacity

    def add(self, telemetry: ControllerTelemetry, poses: bool) -> None:
        """Copy the simulation's state now (and the body poses if ``poses``) into a row.

        Body poses, contact forces, torques and the centre of mass are those MuJoCo computed
        at the start of the last physics step (``mj_subtreeVel`` fills the centre-of-mass
        velocity; it does not touch the dynamics).

        Raises:
            IndexError: The rows are full.
            ValueError: A telemetry array has the wrong number of values.
        """
        k = self._n
        copies, pose_copies, reference, pd_error = self._targets[k] or self._row_targets(k)
        mujoco.mj_subtreeVel(self._model, self._data)
        for destination, array in copies:
            destination[:] = array
        try:
            reference[:] = telemetry.reference_rad
            pd_error[:] = telemetry.pd_error_rad
        except (TypeError, ValueError):  # not 1-D float64 arrays: converted
            _copy_float64(reference, telemetry.reference_rad)
            _copy_float64(pd_error, telemetry.pd_error_rad)
        if poses:
            for destination, array in pose_copies:
                destination[:] = array
        self._n = k + 1

    def encode(
        self, steps: Sequence[int], log_times_ns: Sequence[int], shown: Sequence[int]
    ) -> tuple[list[memoryview], list[memoryview], list[memoryview]]:
        """The rows' messages, and empty rows after.

        Args:
            steps: Physics step count of each row.
            log_times_ns: Each row's log time [ns].
            shown: The rows (indices, ascending) whose body poses were copied: the display
                samples.

        Returns:
            ``/robot_state`` for every row, ``/tf`` and ``/joint_states`` for the rows
            ``shown``, each in row order.
        """
        n = self._n
        rows = self._rows[:n]
        values = rows.view("<f8")
        at = self._at
        # The derived values: each foot's ground reaction is the negated sensor force (the
        # sensor gives the foot's force on the floor); base z is the z slide plus the
        # trunk's height in the model; a foot is in contact above the threshold.
        feet = np.arange(at["feet"], at["feet"] + 4)
        sensors = [at["sensordata"] + i for fx, fz in self._grf for i in (fz, fx)]
        values[:, feet] = -values[:, sensors]
        values[:, at["base_z"]] = values[:, at["qpos"] + self._bq[1]] + self._z0
        flags = 8 * at["flags"]
        rows[:, flags : flags + 2] = values[:, feet[::2]] > self._threshold
        rows.view("<u8")[:, at["step"]] = np.asarray(steps, dtype=np.uint64)
        stamps = list(map(P.timestamp_payload, log_times_ns))
        shown_stamps = [stamps[i] for i in shown]
        state = self._state.pack_rows(rows[:, : self._state_bytes], stamps)
        transforms = self._transforms.pack_rows(rows[:, self._state_bytes :][shown], shown_stamps)
        joints = self._joints.pack_rows(rows[:, : self._joint_bytes][shown], shown_stamps)
        self._n = 0
        return state, transforms, joints
