"""In-memory recording of a controlled walk, for tuning, tests and analysis scripts.

:func:`ca_biped.run.rollout.run_rollout` is the product path (it logs to MCAP); this module is
the light path that keeps the same quantities in numpy arrays after every control tick, so
that the analysis code can run on a walk without a file in between. Both are observers of
the one stepping loop, :func:`ca_biped.run.loop.run_loop`.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ca_biped.control.interface import GaitController
from ca_biped.run.loop import BaseObserver, run_loop
from ca_biped.sim.simulation import Simulation

__all__ = ["WalkRecord", "WalkRecorder", "record_walk"]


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


class WalkRecorder(BaseObserver):
    """Observer that keeps the state after every physics step of a run, in arrays.

    Args:
        capacity: Samples to allocate for (control ticks of the run, plus margin).
    """

    def __init__(self, capacity: int) -> None:
        size = max(1, capacity)
        self.time_s = np.empty(size)
        self.q = np.empty((size, 6))
        self.qd = np.empty((size, 6))
        self.force = np.empty((size, 2))
        self.base = np.empty((size, 6))
        self.codes = np.full((size, 2), -1, dtype=np.int64)
        self.error = np.empty((size, 6))
        self.transitions: list[Any] = []
        self.count = 0

    def on_control(
        self, sim: Simulation, controller: GaitController, transitions: list[Any]
    ) -> None:
        self.transitions.extend(transitions)

    def on_step(self, sim: Simulation, controller: GaitController) -> None:
        k = self.count
        tel = controller.telemetry()
        self.time_s[k] = sim.time_s
        self.q[k] = sim.joint_angles_view
        self.qd[k] = sim.joint_velocities_view
        self.force[k] = sim.foot_contacts().normal_n
        self.base[k] = sim.base_state()
        self.error[k] = tel.pd_error_rad
        if tel.legs is not None:
            self.codes[k] = (tel.legs[0].code, tel.legs[1].code)
        self.count = k + 1

    def record(self, fell: bool, reason: str) -> WalkRecord:
        """The samples so far as a :class:`WalkRecord`."""
        k = self.count
        return WalkRecord(
            self.time_s[:k],
            self.q[:k],
            self.qd[:k],
            self.force[:k],
            self.base[:k],
            self.codes[:k],
            self.error[:k],
            fell,
            reason,
            self.transitions,
        )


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
        controller: Any :class:`~ca_biped.control.interface.GaitController`.
        duration_s: Simulated time to run [s].
        reset: Call ``controller.reset`` first (False continues from the current state).
        stop_on_fall: End the recording at the first fall
            (:class:`~ca_biped.sim.fall.FallCheck`).
        rng: Passed to ``reset``; ``default_rng(0)`` when None.

    ``fell`` is True after a fall or a divergence (``reason`` says which).
    """
    if reset:
        controller.reset(sim, rng if rng is not None else np.random.default_rng(0))
    steps = max(1, round(duration_s / sim.timestep_s))
    recorder = WalkRecorder(steps // controller.control_period_steps + 2)
    outcome = run_loop(
        sim, controller, observers=[recorder], steps=steps, stop_on_fall=stop_on_fall
    )
    fell = outcome.termination in ("fell", "diverged")
    reason = outcome.reason if fell else f"ran {duration_s:g} s"
    return recorder.record(fell, reason)
