"""In-memory recording of a controlled walk, for tuning, tests and analysis scripts.

:func:`ca_biped.rollout.run_rollout` is the product path (it logs to MCAP); this module is
the light path that keeps the same quantities in numpy arrays at every control tick, so
that the analysis code (:mod:`ca_biped.gait_metrics`, :mod:`ca_biped.stability`) can run
on a walk without a file in between. Both drive the controller in the same way:
``update`` then ``step(control_period_steps)``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ca_biped.constants import FALL_HIP_HEIGHT_M, FALL_PITCH_RAD
from ca_biped.control_interface import GaitController
from ca_biped.exceptions import SimulationDivergedError
from ca_biped.simulation import Simulation

__all__ = ["FALL_HIP_HEIGHT_M", "FALL_PITCH_RAD", "WalkRecord", "is_fallen", "record_walk"]


class WalkRecord(NamedTuple):
    """Arrays sampled after every control tick (n samples)."""

    time_s: np.ndarray  # (n,) [s]
    joint_angles_rad: np.ndarray  # (n, 6) [rad]
    joint_velocities_radps: np.ndarray  # (n, 6) [rad/s]
    foot_normal_n: np.ndarray  # (n, 2) vertical ground reaction, left/right [N]
    base: np.ndarray  # (n, 6) x [m], z [m], pitch [rad], vx [m/s], vz [m/s], pitch rate [rad/s]
    codes: np.ndarray  # (n, 2) CA codes of left/right (-1 without a CA)
    tracking_error_rad: np.ndarray  # (n, 6) reference minus measured [rad]
    fell: bool
    reason: str  # why the recording ended
    transitions: list[Any]  # the controller's CA transition records, in order


def is_fallen(sim: Simulation) -> str | None:
    """A description of the fall if the walker is down, else None.

    Criteria: hips lower than :data:`FALL_HIP_HEIGHT_M` above the floor (measured along the
    vertical, so slopes are handled) or trunk pitch beyond :data:`FALL_PITCH_RAD`.
    """
    base = sim.base_state()
    normal = sim.floor_normal()
    # Height above the plane through the origin with this normal, along the vertical.
    height = base.z_m + float(normal[0] / normal[2]) * base.x_m
    if height < FALL_HIP_HEIGHT_M:
        return f"hip height {height:.3f} m below {FALL_HIP_HEIGHT_M} m"
    if abs(base.pitch_rad) > FALL_PITCH_RAD:
        return f"trunk pitch {base.pitch_rad:.3f} rad beyond +-{FALL_PITCH_RAD} rad"
    return None


def record_walk(
    sim: Simulation,
    controller: GaitController,
    duration_s: float,
    *,
    reset: bool = True,
    stop_on_fall: bool = True,
    rng: np.random.Generator | None = None,
) -> WalkRecord:
    """Drive ``controller`` on ``sim`` for ``duration_s`` and record every control tick.

    Args:
        sim: The simulation (its push and slope apply).
        controller: Any :class:`~ca_biped.control_interface.GaitController`.
        duration_s: Simulated time to run [s].
        reset: Call ``controller.reset`` first (False continues from the current state).
        stop_on_fall: End the recording at the first fall.
        rng: Passed to ``reset``; ``default_rng(0)`` when None.
    """
    if reset:
        controller.reset(sim, rng if rng is not None else np.random.default_rng(0))
    n = controller.control_period_steps
    end_step = sim.step_count + max(1, round(duration_s / sim.timestep_s))
    size = (end_step - sim.step_count) // n + 2
    t = np.empty(size)
    q = np.empty((size, 6))
    qd = np.empty((size, 6))
    f = np.empty((size, 2))
    base = np.empty((size, 6))
    codes = np.full((size, 2), -1, dtype=np.int64)
    err = np.empty((size, 6))
    transitions: list[Any] = []
    fell = False
    reason = f"ran {duration_s:g} s"
    k = 0
    while sim.step_count < end_step:
        controller.update(sim)
        try:
            sim.step(min(n, end_step - sim.step_count))
        except SimulationDivergedError as exc:
            fell, reason = True, str(exc)
            break
        transitions.extend(controller.pop_transitions())
        tel = controller.telemetry()
        t[k] = sim.time_s
        q[k] = sim.joint_angles_view
        qd[k] = sim.joint_velocities_view
        f[k] = sim.foot_contacts().normal_n
        base[k] = sim.base_state()
        err[k] = tel.pd_error_rad
        if tel.legs is not None:
            codes[k] = (tel.legs[0].code, tel.legs[1].code)
        k += 1
        if stop_on_fall:
            down = is_fallen(sim)
            if down is not None:
                fell, reason = True, down
                break
    return WalkRecord(
        t[:k], q[:k], qd[:k], f[:k], base[:k], codes[:k], err[:k], fell, reason, transitions
    )
