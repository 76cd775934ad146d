"""Counting strides while a run goes: the rollout summary's strides, speed and cadence.

Strides are counted from the left foot's confirmed heel strikes
(:class:`~ca_biped.control.events.FootEventDetector`, the one event definition), so the
summary agrees with what the analysis finds in the log's foot forces.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ca_biped.control.events import FootEventDetector
from ca_biped.control.interface import GaitController
from ca_biped.run.loop import BaseObserver
from ca_biped.sim.simulation import Simulation

__all__ = ["StrideCounter", "StrideSummary"]


class StrideSummary(NamedTuple):
    """Strides of the left leg and the walking they measure."""

    strides: int  # completed left gait cycles (heel strike to heel strike)
    mean_speed_mps: float  # [m/s], see StrideCounter.summary
    cadence_steps_per_min: float  # steps (either foot) per minute; 0 without a stride


class StrideCounter(BaseObserver):
    """Observer that feeds the left foot's force to the event detector after every step and
    keeps the base's forward position, to date and place the heel strikes."""

    def __init__(self) -> None:
        self.detector = FootEventDetector()
        self._t: list[float] = []
        self._x: list[float] = []
        self._ix = 0

    def on_start(self, sim: Simulation, controller: GaitController) -> None:
        self.detector = FootEventDetector(threshold_n=sim.contact_threshold_n)
        self._ix = sim.base_qpos_indices[0]
        self._sample(sim)

    def on_step(self, sim: Simulation, controller: GaitController) -> None:
        self._sample(sim)

    def _sample(self, sim: Simulation) -> None:
        t = sim.time_s
        self._t.append(t)
        self._x.append(float(sim.data.qpos[self._ix]))
        self.detector.update(t, sim.foot_normal_forces()[0])

    def summary(self, fallback_distance_m: float, duration_s: float) -> StrideSummary:
        """Strides, speed and cadence.

        With at least two confirmed left heel strikes, the speed is the base's forward travel
        between the first and the last of them over the time between them (steady walking,
        the start excluded) and the cadence ``2 * strides`` steps over that window;
        otherwise the speed is ``fallback_distance_m / duration_s`` and the cadence 0.
        """
        strikes = self.detector.heel_strikes_s
        strides = max(0, len(strikes) - 1)
        if strides >= 1:
            window = strikes[-1] - strikes[0]
            x0, x1 = np.interp([strikes[0], strikes[-1]], self._t, self._x)
            return StrideSummary(strides, float(x1 - x0) / window, 2 * strides / window * 60.0)
        speed = fallback_distance_m / duration_s if duration_s > 0 else 0.0
        return StrideSummary(0, speed, 0.0)
