"""The simulation core: one object owns ``MjModel`` and ``MjData``.

Everything else in the package (controller, rollout, logger, stability analysis) receives a
:class:`Simulation` and reads or drives the physics through it; nothing else creates its
own ``MjData``.

MuJoCo convention worth knowing: after ``mj_step`` the position-dependent quantities in
``MjData`` (body poses, contact forces, sensor values, centre of mass) were computed at the
*start* of that step, while ``qpos``/``qvel`` are already the new state. Joint and base
readings here come from ``qpos``/``qvel``; contact forces and the centre of mass are one
physics step (1 ms) older. :meth:`Simulation.forward` recomputes them for the current state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np
import numpy.typing as npt

from ca_biped import constants as C
from ca_biped.exceptions import ModelError, SimulationDivergedError
from ca_biped.sim.model import ModelVariant, build_model
from ca_biped.sim.names import element_id

__all__ = ["BaseState", "FootContacts", "Push", "Simulation"]

# Every quantity that determines the future of a rollout, ctrl and applied forces included.
_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
_DIVERGENCE_WARNINGS = (
    (mujoco.mjtWarning.mjWARN_BADQACC, "bad (non-finite or huge) acceleration"),
    (mujoco.mjtWarning.mjWARN_BADQVEL, "bad (non-finite or huge) velocity"),
    (mujoco.mjtWarning.mjWARN_BADQPOS, "bad (non-finite or huge) position"),
    (mujoco.mjtWarning.mjWARN_BADCTRL, "bad (non-finite) control"),
)


# Depth at which the standing walker rests on MuJoCo's default soft contact [m].
_REST_PENETRATION_M = 0.001


def _check_finite(name: str, value: float, low: float, high: float, unit: str) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number [{unit}], got {value!r}")
    if not math.isfinite(value) or not low <= value <= high:
        raise ValueError(f"{name} = {value!r} is out of range; valid: {low} to {high} {unit}")


@dataclass(frozen=True)
class Push:
    """A horizontal force on the trunk's centre of mass, constant over a time window.

    Attributes:
        force_n: Force along the walking direction [N]; positive pushes forward.
        start_s: Simulation time at which the push starts [s].
        duration_s: How long it lasts [s].
    """

    force_n: float
    start_s: float
    duration_s: float

    def __post_init__(self) -> None:
        _check_finite("push force_n", self.force_n, -C.MAX_ABS_PUSH_N, C.MAX_ABS_PUSH_N, "N")
        _check_finite("push start_s", self.start_s, 0.0, 1e6, "s")
        # The duration's range is open at 0: check it before the shared closed-range check,
        # whose message would wrongly offer 0 as valid.
        d = self.duration_s
        if isinstance(d, (int, float)) and not isinstance(d, bool) and not d > 0.0:
            raise ValueError(
                f"push duration_s = {d!r} is out of range; valid: greater than 0 up to "
                f"{C.MAX_PUSH_DURATION_S} s"
            )
        _check_finite("push duration_s", self.duration_s, 0.0, C.MAX_PUSH_DURATION_S, "s")

    @property
    def impulse_ns(self) -> float:
        """Impulse of the push [N*s]."""
        return self.force_n * self.duration_s


class BaseState(NamedTuple):
    """State of the planar floating base (the trunk frame at the hip joints)."""

    x_m: float  # forward position [m]
    z_m: float  # height [m]
    pitch_rad: float  # forward lean positive [rad]
    vx_mps: float  # [m/s]
    vz_mps: float  # [m/s]
    pitch_rate_radps: float  # [rad/s]


class FootContacts(NamedTuple):
    """Ground-reaction forces on both feet (index 0 left, 1 right), world frame."""

    normal_n: np.ndarray  # vertical force on the foot [N], >= 0
    tangential_n: np.ndarray  # horizontal force on the foot along +x [N]
    in_contact: np.ndarray  # bool: normal force above the contact threshold


class Simulation:
    """Owns the biped's ``MjModel`` and ``MjData`` and offers named, cheap access to them.

    Args:
        model: A compiled biped model; the default model when None. Its floor's tilt is
            the terrain slope (:attr:`slope_deg`); :meth:`from_file` builds sloped models.
        contact_threshold_n: Vertical force above which a foot counts as in contact [N].
    """

    def __init__(
        self,
        model: mujoco.MjModel | None = None,
        *,
        contact_threshold_n: float = C.CONTACT_THRESHOLD_N,
    ) -> None:
        self._model = model if model is not None else build_model()
        self._data = mujoco.MjData(self._model)
        self._threshold_n = float(contact_threshold_n)
        self._push: Push | None = None
        self._push_steps = (0, 0)
        self._step_count = 0
        m = self._model
        try:
            self._joint_ids = tuple(self._id(mujoco.mjtObj.mjOBJ_JOINT, n) for n in C.JOINT_NAMES)
            self._base_ids = tuple(
                self._id(mujoco.mjtObj.mjOBJ_JOINT, n) for n in C.BASE_JOINT_NAMES
            )
            self._act_ids = tuple(
                self._id(mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in C.ACTUATOR_NAMES
            )
            self._trunk_id = self._id(mujoco.mjtObj.mjOBJ_BODY, C.TRUNK_BODY)
            self._foot_ids = tuple(self._id(mujoco.mjtObj.mjOBJ_BODY, n) for n in C.FOOT_BODIES)
            # Contact spheres: left heel, left toe, right heel, right toe.
            self._sphere_list = [
                self._id(mujoco.mjtObj.mjOBJ_GEOM, name)
                for pair in zip(C.HEEL_GEOMS, C.TOE_GEOMS, strict=True)
                for name in pair
            ]
            self._floor_id = self._id(mujoco.mjtObj.mjOBJ_GEOM, C.FLOOR_GEOM)
            sensor_ids = [self._id(mujoco.mjtObj.mjOBJ_SENSOR, n) for n in C.FOOT_FORCE_SENSORS]
        except KeyError as exc:
            raise ModelError(f"the model lacks an element the simulation needs: {exc}") from exc
        qadr = m.jnt_qposadr
        dadr = m.jnt_dofadr
        self._q_idx = np.array([qadr[j] for j in self._joint_ids])
        self._v_idx = np.array([dadr[j] for j in self._joint_ids])
        self._q_slice = slice(int(self._q_idx[0]), int(self._q_idx[-1]) + 1)
        self._v_slice = slice(int(self._v_idx[0]), int(self._v_idx[-1]) + 1)
        if not (np.all(np.diff(self._q_idx) == 1) and np.all(np.diff(self._v_idx) == 1)):
            raise ModelError("the six leg joints must be consecutive in qpos, in JOINT_NAMES order")
        self._base_q = tuple(int(qadr[j]) for j in self._base_ids)
        self._base_v = tuple(int(dadr[j]) for j in self._base_ids)
        # Contact sensors: [found, fx, fy, fz]; MuJoCo reports the force of body1 (foot) on
        # body2 (floor), so the ground reaction on the foot is its negative.
        self._force_cols = np.array(
            [[m.sensor_adr[s] + 1, m.sensor_adr[s] + 3] for s in sensor_ids]
        )  # (2 feet, [fx, fz]) columns into sensordata
        self._fz_adr = (int(self._force_cols[0, 1]), int(self._force_cols[1, 1]))
        self._total_mass_kg = float(m.body_subtreemass[0])
        self._warning_counts = [0] * len(_DIVERGENCE_WARNINGS)
        self._joint_views()
        self.reset()

    # ----------------------------------------------------------------- construction
    @classmethod
    def from_file(
        cls,
        path: str | Path | None = None,
        *,
        slope_deg: float = 0.0,
        variant: ModelVariant | None = None,
        contact_threshold_n: float = C.CONTACT_THRESHOLD_N,
    ) -> Simulation:
        """Build the model (default file when ``path`` is None) with a slope or variant.

        Args:
            path: MJCF file.
            slope_deg: Terrain slope [deg], uphill positive; ignored when ``variant`` is given.
            variant: A full model variant (slope and segment scaling).
            contact_threshold_n: See the class docstring [N].

        Raises:
            ModelError: Missing or malformed file (names the path), or slope out of range.
        """
        if variant is None:
            variant = ModelVariant(slope_deg=slope_deg)
        model = build_model(path, variant)
        return cls(model, contact_threshold_n=contact_threshold_n)

    def _id(self, obj: mujoco.mjtObj, name: str) -> int:
        try:
            return element_id(self._model, obj, name)
        except ModelError as exc:
            raise KeyError(str(exc)) from None

    def element_id(self, obj: mujoco.mjtObj, name: str) -> int:
        """The id of a named model element (:func:`ca_biped.sim.names.element_id`).

        Raises:
            ModelError: No such element; the message lists the names of that kind.
        """
        return element_id(self._model, obj, name)

    def _joint_views(self) -> None:
        d = self._data
        # Views into MjData's persistent buffers: reading them costs no lookup.
        self._qpos_joints = d.qpos[self._q_slice]
        self._qvel_joints = d.qvel[self._v_slice]
        self._qpos_view = self._qpos_joints.view()
        self._qpos_view.flags.writeable = False
        self._qvel_view = self._qvel_joints.view()
        self._qvel_view.flags.writeable = False

    # ----------------------------------------------------------------- properties
    @property
    def model(self) -> mujoco.MjModel:
        """The compiled model (owned here; treat as read-only outside this class)."""
        return self._model

    @property
    def data(self) -> mujoco.MjData:
        """The simulation data (owned here)."""
        return self._data

    @property
    def timestep_s(self) -> float:
        """Physics time step [s]."""
        return float(self._model.opt.timestep)

    @property
    def time_s(self) -> float:
        """Simulation time [s]."""
        return float(self._data.time)

    @property
    def step_count(self) -> int:
        """Physics steps taken since the last reset (or as implied by a restored state)."""
        return self._step_count

    @property
    def slope_deg(self) -> float:
        """Terrain slope [deg], uphill positive, read from the floor's normal."""
        normal = self.floor_normal()
        return math.degrees(math.atan2(-float(normal[0]), float(normal[2])))

    @property
    def base_qpos_indices(self) -> tuple[int, int, int]:
        """``qpos`` indices of the base's forward slide, vertical slide and pitch hinge."""
        x, z, pitch = self._base_q
        return x, z, pitch

    @property
    def trunk_rest_height_m(self) -> float:
        """Height of the trunk frame above the world origin when the vertical slide is 0 [m]."""
        return float(self._model.body_pos[self._trunk_id, 2])

    @property
    def floor_geom_id(self) -> int:
        """Geom id of the floor plane."""
        return self._floor_id

    @property
    def foot_geom_ids(self) -> frozenset[int]:
        """Ids of every geom attached to a foot body."""
        feet = set(self._foot_ids)
        m = self._model
        return frozenset(g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in feet)

    def geom_name(self, geom_id: int) -> str:
        """Name of a geom, or ``"geom N"`` for an unnamed one."""
        return self._model.geom(geom_id).name or f"geom {geom_id}"

    @property
    def total_mass_kg(self) -> float:
        """Total mass of the walker [kg]."""
        return self._total_mass_kg

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The six actuated joints, in the order of every joint array here."""
        return C.JOINT_NAMES

    @property
    def torque_limits_nm(self) -> np.ndarray:
        """Upper torque limit of each joint's motor [N*m] (symmetric), in joint order."""
        return self._model.actuator_forcerange[list(self._act_ids), 1].copy()

    @property
    def joint_ranges_rad(self) -> np.ndarray:
        """(6, 2) joint limits [rad], in joint order."""
        return self._model.jnt_range[list(self._joint_ids)].copy()

    # ----------------------------------------------------------------- reading state
    def joint_index(self, name: str) -> int:
        """Index of a joint in the joint arrays; raises ValueError listing valid names."""
        try:
            return C.JOINT_NAMES.index(name)
        except ValueError:
            raise ValueError(
                f"unknown joint {name!r}; joints are: {', '.join(C.JOINT_NAMES)}"
            ) from None

    def joint_angles(self) -> np.ndarray:
        """The six joint angles [rad], clinical signs, in :attr:`joint_names` order (a copy)."""
        return self._qpos_joints.copy()

    def joint_velocities(self) -> np.ndarray:
        """The six joint angular velocities [rad/s] (a copy)."""
        return self._qvel_joints.copy()

    @property
    def joint_angles_view(self) -> np.ndarray:
        """Live read-only view of the six joint angles [rad] (no copy; for hot loops)."""
        return self._qpos_view

    @property
    def joint_velocities_view(self) -> np.ndarray:
        """Live read-only view of the six joint velocities [rad/s] (no copy)."""
        return self._qvel_view

    @property
    def contact_threshold_n(self) -> float:
        """Vertical force above which a foot counts as in contact [N]."""
        return self._threshold_n

    def foot_normal_forces(self) -> tuple[float, float]:
        """Vertical ground reaction on the left and right foot [N] (two scalars, no arrays)."""
        sd = self._data.sensordata
        return -float(sd[self._fz_adr[0]]), -float(sd[self._fz_adr[1]])

    def base_pitch_rate_vx(self) -> tuple[float, float, float]:
        """Trunk pitch [rad], pitch rate [rad/s] and forward velocity [m/s] as scalars."""
        d = self._data
        return (
            float(d.qpos[self._base_q[2]]),
            float(d.qvel[self._base_v[2]]),
            float(d.qvel[self._base_v[0]]),
        )

    def com_x(self) -> float:
        """Forward position of the whole-body centre of mass [m] (see the module note)."""
        return float(self._data.subtree_com[0, 0])

    def actuator_force(self, joint: int) -> float:
        """Torque the motor of joint index ``joint`` applied in the last step [N*m]."""
        return float(self._data.actuator_force[self._act_ids[joint]])

    def foot_x(self, leg: int) -> float:
        """Forward position of a foot's ankle (0 left, 1 right) [m], world frame."""
        return float(self._data.xpos[self._foot_ids[leg], 0])

    def touching_sphere_centres(
        self,
    ) -> tuple[tuple[float, float] | None, tuple[float, float] | None]:
        """For each foot (left, right), where the centre (x, z) [m] of a contact sphere that
        touches the floor (the heel if both do) would be without its contact penetration,
        world frame; None for a foot that does not touch.

        All contact spheres have one radius, so any two of these points lie on a line
        parallel to the floor (what slope estimation uses). Each centre is raised by its
        penetration depth (MuJoCo's soft contact lets a sphere sink a few millimetres, more
        under an impact than at lift-off; the vertical raise stands in for one along the
        floor normal, which differs by a factor of 1/cos(slope)). Contacts and positions
        are those of the last step's start, like every derived quantity (module note).
        """
        d = self._data
        floor = self._floor_id
        spheres = self._sphere_list
        depth = [math.inf, math.inf, math.inf, math.inf]
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            other = g2 if g1 == floor else g1 if g2 == floor else -1
            if other in spheres:
                k = spheres.index(other)
                depth[k] = min(depth[k], float(c.dist))
        xpos = d.geom_xpos
        out: list[tuple[float, float] | None] = [None, None]
        for leg in (0, 1):
            for k in (2 * leg, 2 * leg + 1):
                if depth[k] <= 0.0:
                    p = xpos[spheres[k]]
                    out[leg] = (float(p[0]), float(p[2]) - depth[k])
                    break
        return out[0], out[1]

    def joint_angle(self, name: str) -> float:
        """One joint angle by name [rad]."""
        return float(self._qpos_joints[self.joint_index(name)])

    def joint_velocity(self, name: str) -> float:
        """One joint angular velocity by name [rad/s]."""
        return float(self._qvel_joints[self.joint_index(name)])

    def base_state(self) -> BaseState:
        """Position, pitch and velocities of the trunk frame (at the hips), world frame."""
        q = self._data.qpos
        v = self._data.qvel
        ix, iz, ip = self._base_q
        jx, jz, jp = self._base_v
        z0 = float(self._model.body_pos[self._trunk_id, 2])
        return BaseState(
            float(q[ix]), float(q[iz]) + z0, float(q[ip]), float(v[jx]), float(v[jz]), float(v[jp])
        )

    def foot_contacts(self) -> FootContacts:
        """Vertical and horizontal ground-reaction force on each foot and the contact flags.

        The forces are the net of every contact between a foot and the floor, from MuJoCo
        contact sensors, in the world frame (on a slope too) [N].
        """
        f = self._data.sensordata[self._force_cols]  # (2, [fx, fz]) force of foot on floor
        normal = -f[:, 1]
        return FootContacts(normal, -f[:, 0], normal > self._threshold_n)

    def com_position(self) -> np.ndarray:
        """Whole-body centre of mass (x, z) in the world frame [m]."""
        return self._data.subtree_com[0, [0, 2]].copy()

    def com_velocity(self) -> np.ndarray:
        """Whole-body centre-of-mass velocity (vx, vz) [m/s] for the current state."""
        mujoco.mj_subtreeVel(self._model, self._data)
        return self._data.subtree_linvel[0, [0, 2]].copy()

    def linear_momentum(self) -> np.ndarray:
        """Whole-body linear momentum (px, pz) [kg*m/s] for the current state."""
        return self.com_velocity() * self._total_mass_kg

    def foot_positions(self) -> np.ndarray:
        """(2, 2) ankle (x, z) of each foot, world frame [m]."""
        return self._data.xpos[list(self._foot_ids)][:, [0, 2]].copy()

    def floor_normal(self) -> np.ndarray:
        """Unit normal of the floor plane in the world frame."""
        return self._data.geom_xmat[self._floor_id].reshape(3, 3)[:, 2].copy()

    def get_state(self) -> np.ndarray:
        """Everything that determines the future of the physics (``mjSTATE_INTEGRATION``)."""
        size = mujoco.mj_stateSize(self._model, _STATE_SPEC)
        state = np.empty(size)
        mujoco.mj_getState(self._model, self._data, state, _STATE_SPEC)
        return state

    def set_state(self, state: npt.ArrayLike) -> None:
        """Restore a state from :meth:`get_state` and recompute derived quantities."""
        arr = np.asarray(state, dtype=np.float64)
        size = mujoco.mj_stateSize(self._model, _STATE_SPEC)
        if arr.shape != (size,):
            raise ValueError(f"state must have shape ({size},), got {arr.shape}")
        mujoco.mj_setState(self._model, self._data, arr, _STATE_SPEC)
        self._step_count = round(self._data.time / self.timestep_s)
        self._reset_warnings()
        self.forward()

    # ----------------------------------------------------------------- driving
    def reset(self, keyframe: str | None = C.STAND_KEYFRAME) -> None:
        """Reset to a keyframe (the standing pose by default) or to ``qpos0`` (None)."""
        m, d = self._model, self._data
        if keyframe is None:
            mujoco.mj_resetData(m, d)
        else:
            key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, keyframe)
            if key < 0:
                raise ValueError(f"unknown keyframe {keyframe!r}")
            mujoco.mj_resetDataKeyframe(m, d, key)
        self._step_count = 0
        self._reset_warnings()
        self.forward()

    def set_pose(
        self,
        joint_angles_rad: npt.ArrayLike,
        *,
        base_x_m: float = 0.0,
        base_z_m: float | None = None,
        base_pitch_rad: float = 0.0,
        joint_velocities_radps: npt.ArrayLike | None = None,
        base_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        """Place the walker: joint angles, trunk position/pitch and velocities.

        Args:
            joint_angles_rad: Six joint angles [rad].
            base_x_m: Forward position of the hips [m].
            base_z_m: Height of the hips [m]; None rests the lowest foot point on the floor
                (sunk by the ~1 mm that MuJoCo's soft contact settles to under body weight).
            base_pitch_rad: Trunk pitch [rad], forward lean positive.
            joint_velocities_radps: Six joint velocities [rad/s]; zero when None.
            base_velocity: (vx [m/s], vz [m/s], pitch rate [rad/s]) of the trunk frame.
        """
        m, d = self._model, self._data
        angles = np.asarray(joint_angles_rad, dtype=np.float64)
        if angles.shape != (6,) or not np.all(np.isfinite(angles)):
            raise ValueError(f"joint_angles_rad must be 6 finite angles [rad], got {angles!r}")
        ix, iz, ip = self._base_q
        jx, jz, jp = self._base_v
        d.qpos[self._q_slice] = angles
        d.qpos[ix] = base_x_m
        d.qpos[ip] = base_pitch_rad
        d.qpos[iz] = 0.0
        d.qvel[:] = 0.0
        if joint_velocities_radps is not None:
            d.qvel[self._v_slice] = np.asarray(joint_velocities_radps, dtype=np.float64)
        d.qvel[jx], d.qvel[jz], d.qvel[jp] = base_velocity
        z0 = float(m.body_pos[self._trunk_id, 2])
        if base_z_m is None:
            mujoco.mj_kinematics(m, d)
            d.qpos[iz] = -self._lowest_foot_clearance() - _REST_PENETRATION_M
        else:
            d.qpos[iz] = base_z_m - z0
        self.forward()

    def _lowest_foot_clearance(self) -> float:
        """Height of the lowest contact sphere's bottom above the floor plane [m]."""
        m, d = self._model, self._data
        normal = self.floor_normal()
        floor_pos = d.geom_xpos[self._floor_id]
        lowest = math.inf
        for name in (*C.HEEL_GEOMS, *C.TOE_GEOMS):
            g = self._id(mujoco.mjtObj.mjOBJ_GEOM, name)
            h = float(np.dot(d.geom_xpos[g] - floor_pos, normal)) - float(m.geom_size[g, 0])
            lowest = min(lowest, h)
        # Moving the base up by dz raises the spheres' height above a tilted plane by
        # dz * normal_z.
        return lowest / float(normal[2])

    def set_push(self, push: Push | None) -> None:
        """Schedule a push on the trunk (replacing any earlier one), or clear it with None."""
        self._push = push
        self._data.xfrc_applied[self._trunk_id, :] = 0.0
        if push is not None:
            dt = self.timestep_s
            first = round(push.start_s / dt)
            self._push_steps = (first, first + max(1, round(push.duration_s / dt)))

    def set_ctrl(self, ctrl: npt.ArrayLike) -> None:
        """Set the six motor inputs (joint order); with zero PD gains these are torques [N*m]."""
        self._data.ctrl[:] = ctrl

    def set_pd_gains(self, kp_nm_per_rad: npt.ArrayLike, kd_nms_per_rad: npt.ArrayLike) -> None:
        """Set the motors' built-in PD gains: torque = ctrl - kp*q - kd*qdot, clamped.

        Writing the gains into the model lets MuJoCo evaluate the PD law at every physics step
        in C; the controller then sets ``ctrl = kp * q_target + kd * qdot_target + tau_ff``.
        """
        bias = self._model.actuator_biasprm
        bias[:, 1] = -np.asarray(kp_nm_per_rad, dtype=np.float64)
        bias[:, 2] = -np.asarray(kd_nms_per_rad, dtype=np.float64)

    def applied_torques(self) -> np.ndarray:
        """Motor torques of the last step, after the torque limits [N*m], joint order."""
        return self._data.actuator_force.copy()

    def forward(self) -> None:
        """Recompute every derived quantity (poses, contacts, sensors) for the current state."""
        mujoco.mj_forward(self._model, self._data)

    def step(self, nstep: int = 1) -> None:
        """Advance the physics by ``nstep`` time steps, applying any scheduled push.

        Raises:
            SimulationDivergedError: MuJoCo flagged a bad state (it resets the data when it
                does) or the state became non-finite; the error names the time and cause.
        """
        m, d = self._model, self._data
        if self._push is None:
            mujoco.mj_step(m, d, nstep)
            self._step_count += nstep
        else:
            self._step_with_push(nstep)
        self._check_divergence()

    def _step_with_push(self, nstep: int) -> None:
        m, d = self._model, self._data
        first, last = self._push_steps
        end = self._step_count + nstep
        force = self._push.force_n if self._push is not None else 0.0
        while self._step_count < end:
            k = self._step_count
            if k < first:
                n = min(end, first) - k
                d.xfrc_applied[self._trunk_id, 0] = 0.0
            elif k < last:
                n = min(end, last) - k
                d.xfrc_applied[self._trunk_id, 0] = force
            else:
                n = end - k
                d.xfrc_applied[self._trunk_id, 0] = 0.0
            mujoco.mj_step(m, d, n)
            self._step_count += n

    def _reset_warnings(self) -> None:
        w = self._data.warning
        # Views of MjData's warning counters, fetched once: reading .number is then cheap.
        self._warning_stats = [w[int(code)] for code, _ in _DIVERGENCE_WARNINGS]
        self._warning_counts = [int(stat.number) for stat in self._warning_stats]
        self._warning_total = sum(self._warning_counts)

    def _check_divergence(self) -> None:
        stats = self._warning_stats
        # mj_step checks qpos, qvel and qacc for NaN, inf and huge values every step, counts
        # a warning and resets the data; NaN controls are counted too. A moved counter is
        # therefore the complete test, and far cheaper than scanning the state here.
        if (
            stats[0].number + stats[1].number + stats[2].number + stats[3].number
            != self._warning_total
        ):
            for i, (_, cause) in enumerate(_DIVERGENCE_WARNINGS):
                if stats[i].number != self._warning_counts[i]:
                    self._reset_warnings()
                    # The data may have been reset; the step count still says when.
                    t = self._step_count * self.timestep_s
                    raise SimulationDivergedError(t, f"MuJoCo warning: {cause}")
