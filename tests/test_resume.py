"""Resuming the walker at a tick through the one loop (ca_biped.studies.resume)."""

from __future__ import annotations

import numpy as np

from ca_biped.control.interface import GaitController
from ca_biped.control.walking import CAWalkingController
from ca_biped.run.loop import run_loop
from ca_biped.sim.simulation import Simulation
from ca_biped.studies.resume import ResumedController
from ca_biped.studies.walker import WalkerSpec

_BEFORE = 150  # control periods walked before the snapshot (0.6 s: left in swing)
_AFTER = 100  # control periods compared after it


def _manual_periods(sim: Simulation, ctrl: CAWalkingController, periods: int) -> None:
    """The reference loop: step one control period, then update."""
    for _ in range(periods):
        sim.step(ctrl.control_period_steps)
        ctrl.update(sim)


def test_the_resumed_tick_is_not_acted_on_twice() -> None:
    spec = WalkerSpec()
    sim, ctrl = spec.build()
    ctrl.reset(sim, spec.rng())
    _manual_periods(sim, ctrl, _BEFORE)
    state, snap, gains = sim.get_state(), ctrl.snapshot(), sim.model.actuator_biasprm.copy()
    _manual_periods(sim, ctrl, _AFTER)
    sim.step(1)  # the loop's last tick steps once more after its last update
    expected = sim.get_state()

    def resume(driver: GaitController) -> np.ndarray:
        sim.model.actuator_biasprm[:] = gains
        sim.set_state(state)
        ctrl.restore(snap)
        steps = _AFTER * ctrl.control_period_steps + 1
        run_loop(sim, driver, steps=steps, stop_on_fall=False)
        return sim.get_state()

    # Both presentations reproduce the hand-written loop bit for bit.
    np.testing.assert_array_equal(resume(ResumedController(ctrl)), expected)
    np.testing.assert_array_equal(
        resume(ResumedController(ctrl, every_physics_step=True)), expected
    )
    # Handed to the loop directly, the controller acts twice at the resumed instant
    # (it counts the unloaded swing foot's ticks), and the walk changes.
    assert not np.array_equal(resume(ctrl), expected)
