"""A standing controller with a fake cellular automaton, for logging tests.

The walker holds its pose; the left leg's CA code advances every 25 ticks (no prediction
when it enters TSt, code 3), the right leg stays in PSw (code 12). Tests of the writer and
the reader know exactly which phase messages and transitions to expect.
"""

from __future__ import annotations

import enum
from typing import Any, NamedTuple

from ca_biped.control.interface import ControllerTelemetry, LegPhase, PoseHoldController
from ca_biped.sim.simulation import Simulation

SUB_PHASES = ("IC", "LR", "MSt", "TSt", "PSw", "ISw", "MSw", "TSw")


class Leg(enum.IntEnum):
    """Like the scheduler's leg enum: an int subclass the writer must accept."""

    LEFT = 0
    RIGHT = 1


class FakeTransition(NamedTuple):
    time_s: float
    leg: int
    from_code: int
    to_code: int
    cause: str
    predicted_code: int | None
    mismatch: bool
    note: str | None


class FakeCA(PoseHoldController):
    """Stands, and runs a fake CA (see the module docstring).

    Args:
        left_leg: How transition records name the left leg (``Leg.LEFT`` or plain 0).
    """

    def __init__(self, left_leg: int = Leg.LEFT) -> None:
        super().__init__()
        self.left_leg = left_leg
        self.ticks = 0
        self.left = 0
        self.pending: list[FakeTransition] = []

    def update(self, sim: Simulation) -> None:
        super().update(sim)
        if self.ticks and self.ticks % 25 == 0:
            new = (self.left + 1) % 8
            predicted = None if new == 3 else new
            note = "no prediction" if predicted is None else None
            self.pending.append(
                FakeTransition(
                    sim.time_s,
                    self.left_leg,
                    self.left,
                    new,
                    "clock",
                    predicted,
                    predicted is None,
                    note,
                )
            )
            self.left = new
        self.ticks += 1

    def telemetry(self) -> ControllerTelemetry:
        base = super().telemetry()
        left = LegPhase(self.left, SUB_PHASES[self.left], (self.left + 1) % 8, 0.5, 0.25)
        right = LegPhase(8 | 4, "PSw", 8 | 5, 0.1, 0.55)
        return ControllerTelemetry(base.reference_rad, base.pd_error_rad, (left, right))

    def pop_transitions(self) -> list[Any]:
        out, self.pending = self.pending, []
        return out
