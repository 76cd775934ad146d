"""The one stepping loop: every rollout, recording, study and benchmark drives the walker here.

Per control tick (every ``controller.control_period_steps`` physics steps), in this order:

1. stop if the walker has fallen (the one :class:`~ca_biped.sim.fall.FallCheck`, unless
   ``stop_on_fall`` is False), the step budget is used up, or ``should_stop()`` says so;
2. ``controller.update(sim)``, then ``controller.pop_transitions()``;
3. every observer's ``on_control(sim, controller, transitions)`` (the state the controller
   just saw, with its new commands; a log writer records here);
4. ``sim.step(period)`` (the last tick may be shorter, to end exactly on the budget); a
   :class:`~ca_biped.exceptions.SimulationDivergedError` ends the run with termination
   ``"diverged"``;
5. every observer's ``on_step(sim, controller)`` (the state after the physics; recorders,
   event detectors and progress bars live here).

Observers get ``on_start`` before the first tick and ``on_end`` with the outcome. Falling,
divergence and interruption are outcomes, not errors; any other exception propagates.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Final, NamedTuple, Protocol

from ca_biped.control.interface import GaitController
from ca_biped.exceptions import ConfigError, SimulationDivergedError
from ca_biped.sim.fall import FallCheck
from ca_biped.sim.simulation import Simulation

__all__ = ["TERMINATIONS", "BaseObserver", "LoopOutcome", "Observer", "run_loop"]

#: How a run can end.
TERMINATIONS: Final = ("completed", "fell", "interrupted", "diverged")


class LoopOutcome(NamedTuple):
    """How a run of :func:`run_loop` ended."""

    termination: str  # one of TERMINATIONS
    reason: str  # the fall criterion, the divergence message, ...
    steps: int  # physics steps taken by this run
    duration_s: float  # simulated time taken by this run [s]
    last_x_m: float  # base forward position at the end [m] (before a divergence reset)

    @property
    def fell(self) -> bool:
        """True when the walker fell."""
        return self.termination == "fell"


class Observer(Protocol):
    """What the loop calls; implement only what you need by subclassing :class:`BaseObserver`."""

    def on_start(self, sim: Simulation, controller: GaitController) -> None: ...

    def on_control(
        self, sim: Simulation, controller: GaitController, transitions: list[Any]
    ) -> None: ...

    def on_step(self, sim: Simulation, controller: GaitController) -> None: ...

    def on_end(self, sim: Simulation, outcome: LoopOutcome) -> None: ...


class BaseObserver:
    """An observer that does nothing; subclasses override the hooks they need."""

    def on_start(self, sim: Simulation, controller: GaitController) -> None:
        """Before the first tick."""

    def on_control(
        self, sim: Simulation, controller: GaitController, transitions: list[Any]
    ) -> None:
        """After the controller's update, before the physics step."""

    def on_step(self, sim: Simulation, controller: GaitController) -> None:
        """After the physics step."""

    def on_end(self, sim: Simulation, outcome: LoopOutcome) -> None:
        """After the last tick."""


def run_loop(
    sim: Simulation,
    controller: GaitController,
    duration_s: float | None = None,
    observers: Sequence[Observer] = (),
    *,
    steps: int | None = None,
    stop_on_fall: bool = True,
    should_stop: Callable[[], bool] | None = None,
) -> LoopOutcome:
    """Drive ``controller`` on ``sim`` from its current state (reset it first).

    Args:
        sim: The simulation, in the state to start from.
        controller: A reset controller.
        duration_s: Simulated time to run [s], rounded to whole physics steps (at least 1).
        observers: Called at every tick, in order (see the module docstring).
        steps: The budget in physics steps instead of ``duration_s`` (give exactly one).
        stop_on_fall: End the run at the first fall.
        should_stop: Polled every tick; True ends the run as ``"interrupted"``.

    Raises:
        ConfigError: Neither or both of ``duration_s`` and ``steps``, a budget < 1 step, or
            a controller period < 1 step.
    """
    if (duration_s is None) == (steps is None):
        raise ConfigError("give exactly one of duration_s [s] and steps")
    dt = sim.timestep_s
    budget = max(1, round(duration_s / dt)) if duration_s is not None else int(steps or 0)
    if budget < 1:
        raise ConfigError(f"steps = {steps!r} is out of range; valid: >= 1")
    period = int(controller.control_period_steps)
    if period < 1:
        raise ConfigError(f"control_period_steps must be >= 1, got {period}")
    fall_check = FallCheck(sim) if stop_on_fall else None
    qpos = sim.data.qpos
    ix = sim.base_qpos_indices[0]
    start = sim.step_count
    end = start + budget
    for obs in observers:
        obs.on_start(sim, controller)
    termination, reason = "completed", f"ran the full {budget * dt:g} s"
    last_x = float(qpos[ix])
    while True:
        if fall_check is not None:
            fall = fall_check()
            if fall is not None:
                termination, reason = "fell", fall
                break
        step = sim.step_count
        if step >= end:
            break
        if should_stop is not None and should_stop():
            termination, reason = "interrupted", f"stop requested at t = {step * dt:.3f} s"
            break
        controller.update(sim)
        transitions = controller.pop_transitions()
        for obs in observers:
            obs.on_control(sim, controller, transitions)
        last_x = float(qpos[ix])
        try:
            sim.step(min(period, end - step))
        except SimulationDivergedError as exc:
            termination, reason = "diverged", str(exc)
            break
        for obs in observers:
            obs.on_step(sim, controller)
    if termination != "diverged":
        last_x = float(qpos[ix])
    taken = sim.step_count - start
    outcome = LoopOutcome(termination, reason, taken, taken * dt, last_x)
    for obs in observers:
        obs.on_end(sim, outcome)
    return outcome
