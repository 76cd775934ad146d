"""Tests of the one stepping loop (ca_biped.run.loop)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from ca_biped.control.interface import GaitController, PoseHoldController
from ca_biped.exceptions import ConfigError
from ca_biped.run.loop import BaseObserver, LoopOutcome, run_loop
from ca_biped.sim.simulation import Simulation


class Journal(BaseObserver):
    """Writes down every hook call with the step count at that moment."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, int]] = []
        self.outcome: LoopOutcome | None = None

    def on_start(self, sim: Simulation, controller: GaitController) -> None:
        self.calls.append(("start", sim.step_count))

    def on_control(
        self, sim: Simulation, controller: GaitController, transitions: list[Any]
    ) -> None:
        self.calls.append(("control", sim.step_count))

    def on_step(self, sim: Simulation, controller: GaitController) -> None:
        self.calls.append(("step", sim.step_count))

    def on_end(self, sim: Simulation, outcome: LoopOutcome) -> None:
        self.calls.append(("end", sim.step_count))
        self.outcome = outcome


class Limp(PoseHoldController):
    """No motor torque: the walker collapses."""

    def reset(self, sim: Simulation, rng: np.random.Generator) -> None:
        sim.reset()
        sim.set_pd_gains(np.zeros(6), np.zeros(6))
        sim.set_ctrl(np.zeros(6))


def _started(controller: GaitController) -> Simulation:
    sim = Simulation()
    controller.reset(sim, np.random.default_rng(0))
    return sim


def test_hooks_run_in_order_and_the_budget_is_exact() -> None:
    controller = PoseHoldController(control_period_steps=4)
    sim = _started(controller)
    journal = Journal()
    outcome = run_loop(sim, controller, observers=[journal], steps=10)
    assert journal.calls == [
        ("start", 0),
        ("control", 0),
        ("step", 4),
        ("control", 4),
        ("step", 8),
        ("control", 8),
        ("step", 10),  # the last tick is cut to end on the budget
        ("end", 10),
    ]
    assert outcome == journal.outcome
    assert outcome.termination == "completed" and outcome.steps == 10
    assert outcome.duration_s == pytest.approx(10 * sim.timestep_s)


def test_a_fall_ends_the_run_unless_told_otherwise() -> None:
    controller = Limp()
    fell = run_loop(_started(controller), controller, duration_s=3.0)
    assert fell.termination == "fell" and fell.fell and fell.duration_s < 3.0
    kept = run_loop(_started(controller), controller, duration_s=3.0, stop_on_fall=False)
    assert kept.termination == "completed" and kept.duration_s == pytest.approx(3.0)


def test_should_stop_interrupts_before_the_next_update() -> None:
    controller = PoseHoldController()
    sim = _started(controller)
    ticks = iter(range(100))
    outcome = run_loop(sim, controller, duration_s=1.0, should_stop=lambda: next(ticks) == 3)
    assert outcome.termination == "interrupted"
    assert outcome.steps == 3 * controller.control_period_steps


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({}, "exactly one"), ({"duration_s": 1.0, "steps": 5}, "exactly one"), ({"steps": 0}, ">= 1")],
)
def test_the_budget_must_be_given_once(kwargs: dict[str, Any], match: str) -> None:
    controller = PoseHoldController()
    with pytest.raises(ConfigError, match=match):
        run_loop(_started(controller), controller, **kwargs)
