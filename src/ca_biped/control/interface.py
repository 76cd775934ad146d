"""What a rollout needs from a controller, and a trivial controller that holds a pose.

The rollout loop (``ca_biped.run.rollout``) drives any object with this interface:

1. ``reset(sim, rng)`` places the walker in its initial state and resets internal state;
2. every ``control_period_steps`` physics steps, ``update(sim)`` reads the simulation and
   writes the motor commands for the next control period;
3. after each update, ``telemetry()`` says what the controller wanted (for the log), and
   ``pop_transitions()`` drains the CA transition records produced since the last call.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from ca_biped.sim.simulation import Simulation

__all__ = ["ControllerTelemetry", "GaitController", "LegPhase", "PoseHoldController"]


class LegPhase(NamedTuple):
    """The cellular automaton's view of one leg at a control tick."""

    code: int  # 4-bit state code 0..15 (high bit = leg)
    sub_phase: str  # Perry sub-phase name, e.g. "MSt"
    predicted_code: int | None  # the CA's predicted next code (None: no valid prediction)
    phase_fraction: float  # progress through the current sub-phase [0, 1]
    cycle_fraction: float  # progress through the leg's gait cycle [0, 1]


class ControllerTelemetry(NamedTuple):
    """What the controller commanded at the last update, in joint order."""

    reference_rad: np.ndarray  # (6,) joint-angle targets [rad]
    pd_error_rad: np.ndarray  # (6,) target minus measured angle [rad]
    legs: tuple[LegPhase, LegPhase] | None  # (left, right); None for controllers without a CA


@runtime_checkable
class GaitController(Protocol):
    """A controller the rollout loop can drive."""

    @property
    def control_period_steps(self) -> int:
        """Physics steps per control update."""
        ...

    def reset(self, sim: Simulation, rng: np.random.Generator) -> None:
        """Put the walker in its initial state (pose and velocities) and reset the controller."""
        ...

    def update(self, sim: Simulation) -> None:
        """Read the simulation and set the motor commands for the next control period."""
        ...

    def telemetry(self) -> ControllerTelemetry:
        """Targets and errors of the last update."""
        ...

    def pop_transitions(self) -> list[Any]:
        """CA transition records since the last call (NamedTuples with ``_asdict``)."""
        ...

    def config_dict(self) -> dict[str, Any]:
        """The controller's configuration, JSON-serialisable, for the log's metadata."""
        ...


class PoseHoldController:
    """Holds the standing pose with the motors' built-in PD (a placeholder and a test aid).

    Args:
        kp_nm_per_rad: Proportional gain of every joint [N*m/rad].
        kd_nms_per_rad: Derivative gain [N*m*s/rad].
        control_period_steps: Physics steps per update.
    """

    def __init__(
        self,
        kp_nm_per_rad: float = 800.0,
        kd_nms_per_rad: float = 40.0,
        control_period_steps: int = 4,
    ) -> None:
        if not kp_nm_per_rad >= 0 or not kd_nms_per_rad >= 0:
            raise ValueError(f"gains must be >= 0, got kp={kp_nm_per_rad!r}, kd={kd_nms_per_rad!r}")
        if control_period_steps < 1:
            raise ValueError(f"control_period_steps must be >= 1, got {control_period_steps}")
        self._kp = float(kp_nm_per_rad)
        self._kd = float(kd_nms_per_rad)
        self._period = int(control_period_steps)
        self._target = np.zeros(6)
        self._error = np.zeros(6)

    @property
    def control_period_steps(self) -> int:
        return self._period

    def reset(self, sim: Simulation, rng: np.random.Generator) -> None:
        sim.reset()
        sim.set_pd_gains(np.full(6, self._kp), np.full(6, self._kd))
        sim.set_ctrl(self._kp * self._target)

    def update(self, sim: Simulation) -> None:
        self._error = self._target - sim.joint_angles()

    def telemetry(self) -> ControllerTelemetry:
        return ControllerTelemetry(self._target.copy(), self._error.copy(), None)

    def pop_transitions(self) -> list[Any]:
        return []

    def config_dict(self) -> dict[str, Any]:
        return {
            "controller": "pose_hold",
            "kp_nm_per_rad": self._kp,
            "kd_nms_per_rad": self._kd,
            "control_period_steps": self._period,
        }
