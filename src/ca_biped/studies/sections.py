"""The Poincare section of the gait: the left heel strike, and the coordinates read there.

**The section** is the control tick at which the CA scheduler records the left leg's
transition to IC with cause ``"event"``: the heel strike the controller detected in the
foot force (:mod:`ca_biped.ca.scheduler`). At that tick the controller's memory is fixed by
the CA rule (left in IC with ``c = 0``, right put at the start of PSw, both clocks anchored
at that instant), so the next stride is a function of the physics state alone. A left leg
reaching IC any other way (e.g. a clock wrap without the terminal-swing hold) is no heel
strike and no section. :func:`is_left_heel_strike` is the one reading of that rule; the
stride map, the walks, the push trials and the tuning's stride count all use it.

**Section coordinates** (17 numbers, :data:`SECTION_LABELS`): every ``qpos`` entry except
the forward position and every ``qvel`` entry. The forward position is a symmetry of level
(and sloped) ground, so it is dropped; on a slope the height is taken relative to the
slope line (``root_z - x tan(slope)``), the quantity that translation along the slope
leaves unchanged.
"""

from __future__ import annotations

import math
from typing import Final

import mujoco
import numpy as np

from ca_biped import constants as C
from ca_biped.ca.rules import Leg, SubPhase, sub_phase_of
from ca_biped.ca.scheduler import Cause, Transition
from ca_biped.exceptions import ModelError
from ca_biped.sim.simulation import Simulation

__all__ = [
    "SECTION_LABELS",
    "SECTION_UNITS",
    "SectionCoordinates",
    "is_left_heel_strike",
]

SECTION_LABELS: Final[tuple[str, ...]] = (
    "root_z",
    "root_pitch",
    *C.JOINT_NAMES,
    "root_vx",
    "root_vz",
    "root_pitch_rate",
    *(f"{name}_rate" for name in C.JOINT_NAMES),
)
"""Names of the section coordinates, in order (``root_z`` relative to the slope line)."""

SECTION_UNITS: Final[tuple[str, ...]] = (
    "m",
    "rad",
    *("rad",) * 6,
    "m/s",
    "m/s",
    *("rad/s",) * 7,
)
"""Units of the section coordinates, in :data:`SECTION_LABELS` order."""


def is_left_heel_strike(transition: Transition) -> bool:
    """Whether a CA transition is the left heel strike that defines the section."""
    return (
        int(transition.leg) == Leg.LEFT
        and transition.cause == Cause.EVENT
        and sub_phase_of(int(transition.to_code)) == SubPhase.IC
    )


class SectionCoordinates:
    """Reads and writes the section coordinates of one simulation.

    The base's ``qpos`` addresses come from :attr:`Simulation.base_qpos_indices`; the
    ``qvel`` addresses of the base and the ``qpos``/``qvel`` addresses of the leg joints
    are looked up by joint name in the model (the simulation exposes those only as
    read-only views, and writing a restart state needs addresses).

    A *row* is the full recorded state ``[x, z, pitch, six joints | nine velocities]``.

    Raises:
        ModelError: The model is not the planar base plus six joints (nq = nv = 9).
    """

    def __init__(self, sim: Simulation) -> None:
        m = sim.model
        dof = []
        joint_q = []
        for name in (*C.BASE_JOINT_NAMES, *C.JOINT_NAMES):
            j = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name))
            if j < 0:
                raise ModelError(f"the model has no joint {name!r}; the section needs it")
            dof.append(int(m.jnt_dofadr[j]))
            joint_q.append(int(m.jnt_qposadr[j]))
        self.qpos_indices = np.array([*sim.base_qpos_indices, *joint_q[3:]])
        self.qvel_indices = np.array(dof)
        if len(self.qpos_indices) != m.nq or len(self.qvel_indices) != m.nv:
            raise ModelError(
                f"the section expects nq = nv = {len(self.qpos_indices)} (planar base and six "
                f"joints), the model has nq = {m.nq}, nv = {m.nv}"
            )
        self.nq = len(self.qpos_indices)
        self.row_size = self.nq + len(self.qvel_indices)
        self._tan = math.tan(math.radians(sim.slope_deg))

    def read_row(self, sim: Simulation, out: np.ndarray) -> None:
        """Write the current row of ``sim`` into ``out`` (shape ``(row_size,)``)."""
        d = sim.data
        np.take(d.qpos, self.qpos_indices, out=out[: self.nq])
        np.take(d.qvel, self.qvel_indices, out=out[self.nq :])

    def from_row(self, row: np.ndarray) -> np.ndarray:
        """The section state of a row (``root_z`` relative to the slope line)."""
        out = np.empty(len(SECTION_LABELS))
        out[0] = row[1] - self._tan * row[0]
        out[1:] = row[2:]
        return out

    def from_sim(self, sim: Simulation) -> np.ndarray:
        """The section state of the simulation's current state."""
        row = np.empty(self.row_size)
        self.read_row(sim, row)
        return self.from_row(row)

    def write(self, sim: Simulation, x: np.ndarray, base_x_m: float) -> None:
        """Put section state ``x`` into the simulation, with the forward position
        ``base_x_m`` [m] (no ``forward`` call)."""
        d = sim.data
        q, v, nq = self.qpos_indices, self.qvel_indices, self.nq
        d.qpos[q[0]] = base_x_m
        d.qpos[q[1]] = x[0] + self._tan * base_x_m
        d.qpos[q[2:]] = x[1 : nq - 1]
        d.qvel[v] = x[nq - 1 :]
