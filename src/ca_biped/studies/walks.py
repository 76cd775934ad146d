"""Walking a given number of strides from the controller's initial state.

The walk runs through the one stepping loop (:func:`~ca_biped.run.loop.run_loop`) with
the one fall check; strides are counted at the section's left heel strike
(:func:`~ca_biped.studies.sections.is_left_heel_strike`).
"""

from __future__ import annotations

import math
from typing import Any, Final, NamedTuple

import numpy as np

from ca_biped.control.interface import GaitController
from ca_biped.run.loop import BaseObserver, run_loop
from ca_biped.sim.simulation import Simulation
from ca_biped.studies.resume import ResumedController, StopRun
from ca_biped.studies.sections import SECTION_LABELS, SectionCoordinates, is_left_heel_strike
from ca_biped.studies.walker import WalkerSpec, check_int

__all__ = ["STALL_PERIODS_PER_STRIDE", "WalkResult", "walk_strides"]

#: A walk that needs more than this many controller periods per stride has stalled.
STALL_PERIODS_PER_STRIDE: Final = 2.5
# Strides before the speed is measured: the start from the initial state is excluded.
_SPEED_FROM_STRIDE: Final = 2


class WalkResult(NamedTuple):
    """Outcome of :func:`walk_strides`.

    Attributes:
        walked: Completed the requested strides without falling.
        strides: Left strides completed (left heel strikes after the start).
        duration_s: Simulated time [s].
        speed_mps: Mean forward (horizontal) speed of the hips after the first two
            strides [m/s]; nan with fewer than four strides.
        reason: Why the walk ended ("completed", the fall, a stall).
        hip_angle_rad: Left hip angle over the last strides (for limit-cycle plots) [rad].
        hip_rate_radps: Left hip angular velocity over the same samples [rad/s].
        section_states: Section states at the left heel strike ticks, ``(strides, 17)``.
    """

    walked: bool
    strides: int
    duration_s: float
    speed_mps: float
    reason: str
    hip_angle_rad: np.ndarray
    hip_rate_radps: np.ndarray
    section_states: np.ndarray


class _WalkObserver(BaseObserver):
    """Samples the left hip at every controller tick and the section at every left heel
    strike; stops the run at the last stride or at a stall."""

    def __init__(self, sim: Simulation, strides: int, limit_s: float) -> None:
        self._coords = SectionCoordinates(sim)
        self._ix = sim.base_qpos_indices[0]
        self._hip = sim.joint_index("left_hip")
        self._strides = strides
        self._limit_s = limit_s
        self._ticks = 0
        self.times: list[float] = []
        self.xs: list[float] = []
        self.ticks: list[int] = []
        self.sections: list[np.ndarray] = []
        self.angles: list[float] = []
        self.rates: list[float] = []
        self.stalled: str | None = None

    def on_control(
        self, sim: Simulation, controller: GaitController, transitions: list[Any]
    ) -> None:
        self._ticks += 1
        if self._ticks == 1:
            return  # the resumed tick: the controller acted there before the run
        self.angles.append(float(sim.joint_angles_view[self._hip]))
        self.rates.append(float(sim.joint_velocities_view[self._hip]))
        if any(is_left_heel_strike(tr) for tr in transitions):
            self.times.append(sim.time_s)
            self.xs.append(float(sim.data.qpos[self._ix]))
            self.ticks.append(len(self.angles) - 1)
            self.sections.append(self._coords.from_sim(sim))
        if sim.time_s > self._limit_s:
            self.stalled = f"stalled: {len(self.times)} strides in {sim.time_s:.1f} s"
            raise StopRun
        if len(self.times) >= self._strides:
            raise StopRun


def walk_strides(
    spec: WalkerSpec | None = None, strides: int = 30, *, keep_strides: int = 5
) -> WalkResult:
    """Walk from the controller's initial state until ``strides`` left strides or a fall.

    Args:
        spec: The walker; the default on flat ground when None.
        strides: Left strides (heel strike to heel strike) required (>= 1).
        keep_strides: Strides at the end whose hip trajectory is returned.

    Raises:
        ModelError: The spec does not build.
    """
    spec = spec if spec is not None else WalkerSpec()
    check_int("strides", strides)
    check_int("keep_strides", keep_strides)
    sim, ctrl = spec.build()
    driver = ResumedController(ctrl)
    driver.reset(sim, spec.rng())
    ctrl.pop_transitions()
    limit_s = STALL_PERIODS_PER_STRIDE * ctrl.config.period_s * (strides + 1)
    obs = _WalkObserver(sim, strides, limit_s)
    reason, fell = "completed", False
    try:
        # The budget only backs up the observer's stall check (one tick past the limit).
        budget = math.ceil(limit_s / sim.timestep_s) + 2 * ctrl.control_period_steps
        outcome = run_loop(sim, driver, observers=(obs,), steps=budget)
        if outcome.termination in ("fell", "diverged"):
            fell, reason = True, outcome.reason
    except StopRun:
        reason = obs.stalled or reason
    walked = not fell and len(obs.times) >= strides
    speed = math.nan
    k = _SPEED_FROM_STRIDE
    if len(obs.times) >= k + 2:
        speed = (obs.xs[-1] - obs.xs[k]) / (obs.times[-1] - obs.times[k])
    start = obs.ticks[-keep_strides - 1] if len(obs.ticks) > keep_strides else 0
    return WalkResult(
        walked,
        len(obs.times),
        sim.time_s,
        float(speed),
        reason,
        np.array(obs.angles[start:]),
        np.array(obs.rates[start:]),
        np.array(obs.sections).reshape(-1, len(SECTION_LABELS)),
    )
