"""Resuming a walker at a control tick it has already acted on, through the one loop.

:func:`~ca_biped.run.loop.run_loop` updates the controller *before* it steps the physics.
The studies start their walks at a tick where the controller has just acted: after
``controller.reset`` (which ends with an update at time 0), or after restoring a
snapshot taken right after a tick's update (the stride map's section, a push trial's
settled heel strike). The walking controller's update is not idempotent (it counts
unloaded ticks and remembers the last contact), so a second update at the same instant
would change the walk. :class:`ResumedController` hands the loop the controller with that
first update skipped; every later tick is the controller's own.

Studies stop a run at the exact tick something happens (the section, the last stride) by
raising :class:`StopRun` from an observer's ``on_control``: the loop's ``should_stop``
would only be polled after one more physics step and one more fall check.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ca_biped.control.interface import ControllerTelemetry
from ca_biped.control.walking import CAWalkingController
from ca_biped.sim.simulation import Simulation

__all__ = ["ResumedController", "StopRun"]


# A signal, not an error (like StopIteration), hence no Error suffix.
class StopRun(Exception):  # noqa: N818
    """Raised by an observer to end :func:`~ca_biped.run.loop.run_loop` at this tick."""


class ResumedController:
    """A :class:`~ca_biped.control.interface.GaitController` for ``run_loop`` that resumes
    ``controller`` at a tick it has already acted on (see the module docstring).

    Args:
        controller: The walking controller, already updated at the current instant.
        every_physics_step: Present a control period of one physics step, so the loop's
            observers see every physics state, while ``controller`` still acts every
            ``controller.control_period_steps`` steps (the stride map times the touchdown
            in the 1 ms states between ticks).
    """

    def __init__(
        self, controller: CAWalkingController, *, every_physics_step: bool = False
    ) -> None:
        self.controller = controller
        self._period = int(controller.control_period_steps)
        self._presented = 1 if every_physics_step else self._period
        self._since = 0  # physics steps since the controller last acted
        self.acted = False  # whether the controller acted at the last update call

    @property
    def control_period_steps(self) -> int:
        """Physics steps per call of :meth:`update` as the loop sees it."""
        return self._presented

    def reset(self, sim: Simulation, rng: np.random.Generator) -> None:
        """Reset the controller (which acts at time 0) and count from there."""
        self.controller.reset(sim, rng)
        self._since = 0
        self.acted = False

    def update(self, sim: Simulation) -> None:
        """Let the controller act when a whole control period has passed since it last did."""
        self.acted = self._since >= self._period
        if self.acted:
            self.controller.update(sim)
            self._since = 0
        self._since += self._presented

    def pop_transitions(self) -> list[Any]:
        """The controller's new CA transitions (none between its ticks)."""
        return self.controller.pop_transitions() if self.acted else []

    def telemetry(self) -> ControllerTelemetry:
        """The controller's telemetry."""
        return self.controller.telemetry()

    def config_dict(self) -> dict[str, Any]:
        """The controller's parameters."""
        return self.controller.config_dict()
