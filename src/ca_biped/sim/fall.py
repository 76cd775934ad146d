"""The one fall check: every loop that drives the walker asks this object.

The walker has fallen when any of these holds (:data:`~ca_biped.constants.FALL_HIP_HEIGHT_M`
and :data:`~ca_biped.constants.FALL_PITCH_RAD` carry the numbers and their reasons):

* the hips are lower than ``FALL_HIP_HEIGHT_M`` above the floor, measured along the vertical
  from the (possibly tilted) floor plane;
* the trunk is pitched beyond ``FALL_PITCH_RAD`` either way;
* a geom that is not part of a foot touches the floor (a knee, the trunk, the head).

The check costs a few scalar reads per call: MuJoCo's contact list is scanned only when the
walker is already low or leaning, because with the hips at least
:data:`_CONTACT_SCAN_HIP_HEIGHT_M` above the floor and the trunk within
:data:`_CONTACT_SCAN_PITCH_RAD` of upright no non-foot geom of the shipped model can reach
the floor (the trunk capsule and the head stay at least 0.6 m clear of it), so nothing is
missed.
"""

from __future__ import annotations

from typing import Final

from ca_biped.constants import FALL_HIP_HEIGHT_M, FALL_PITCH_RAD
from ca_biped.sim.simulation import Simulation

__all__ = ["FALL_HIP_HEIGHT_M", "FALL_PITCH_RAD", "FallCheck"]

_CONTACT_SCAN_HIP_HEIGHT_M: Final = 0.8  # m
_CONTACT_SCAN_PITCH_RAD: Final = 0.5  # rad


class FallCheck:
    """Callable fall test bound to one :class:`~ca_biped.sim.simulation.Simulation`.

    ``check()`` returns a description of the fall ("hip height 0.512 m below 0.55 m", "trunk
    pitch 1.012 rad beyond +-1.0 rad", "left_knee touched the floor"), or None while the
    walker is up. The floor is static, so its plane is read once, at construction.
    """

    def __init__(self, sim: Simulation) -> None:
        self._sim = sim
        d = sim.data
        self._qpos = d.qpos  # a view made once: MjData attribute access builds a new array
        self._d = d
        self._ix, self._iz, self._ip = sim.base_qpos_indices
        self._z0 = sim.trunk_rest_height_m
        normal = sim.floor_normal()
        origin = d.geom_xpos[sim.floor_geom_id]
        # Vertical height of a point p above the floor plane: (n.(p - p0)) / n_z.
        self._nx = float(normal[0] / normal[2])
        self._c = float((normal @ origin) / normal[2])
        self._floor = sim.floor_geom_id
        self._foot_geoms = sim.foot_geom_ids

    def hip_height_m(self) -> float:
        """Height of the hips above the floor, along the vertical [m]."""
        q = self._qpos
        return float(q[self._iz]) + self._z0 + self._nx * float(q[self._ix]) - self._c

    def __call__(self) -> str | None:
        """A description of the fall, or None when the walker is up."""
        h = self.hip_height_m()
        pitch = float(self._qpos[self._ip])
        if h < FALL_HIP_HEIGHT_M:
            return f"hip height {h:.3f} m below {FALL_HIP_HEIGHT_M} m"
        if abs(pitch) > FALL_PITCH_RAD:
            return f"trunk pitch {pitch:.3f} rad beyond +-{FALL_PITCH_RAD} rad"
        if h < _CONTACT_SCAN_HIP_HEIGHT_M or abs(pitch) > _CONTACT_SCAN_PITCH_RAD:
            d = self._d
            for i in range(d.ncon):
                g1, g2 = (int(g) for g in d.contact.geom[i])
                other = g2 if g1 == self._floor else g1 if g2 == self._floor else None
                if other is not None and other not in self._foot_geoms:
                    return f"{self._sim.geom_name(other)} touched the floor"
        return None
