#!/usr/bin/env python3
"""Baseline benchmark: bare ``mj_step`` throughput of the biped model.

Every later performance target is a ratio against this number, measured in the same run
(``ca_biped.bench`` imports :func:`measure_bare_steps_per_s` for that). Two figures:

* ``batched``: ``mj_step(model, data, nstep)``: the physics alone, in C;
* ``python loop``: one ``mj_step`` call per step from Python, what a naive loop pays;
* ``closed loop``: the walking controller driving the model (no logging), as a ratio
  over the batched figure measured in the same run (issue 4's target: >= 0.50).

The walker stands on the floor under a zero-torque command, so the contact solver works as
in a rollout (it slumps slowly; the state is reset every repeat).

Usage: ``python scripts/bench_physics.py [--steps N] [--repeats R]``
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import mujoco
import numpy as np

from ca_biped.model import build_model


def measure_bare_steps_per_s(
    steps: int = 20_000, repeats: int = 5, *, batched: bool = True
) -> list[float]:
    """Steps per second of bare ``mj_step`` on the default model, one figure per repeat."""
    model = build_model()
    data = mujoco.MjData(model)
    rates = []
    for _ in range(repeats):
        mujoco.mj_resetDataKeyframe(model, data, 0)
        start = time.perf_counter()
        if batched:
            mujoco.mj_step(model, data, steps)
        else:
            for _ in range(steps):
                mujoco.mj_step(model, data)
        rates.append(steps / (time.perf_counter() - start))
    return rates


def measure_closed_loop_steps_per_s(seconds: float = 10.0, repeats: int = 3) -> list[float]:
    """Physics steps per second of the walking closed loop (CA scheduler + references + PD +
    balance, no logging), one figure per repeat."""
    from ca_biped.controller import CAWalkingController
    from ca_biped.controller_config import load_controller_config
    from ca_biped.simulation import Simulation

    rates = []
    for _ in range(repeats):
        sim = Simulation()
        controller = CAWalkingController(load_controller_config())
        controller.reset(sim, np.random.default_rng(0))
        n = controller.control_period_steps
        end = round(seconds / sim.timestep_s)
        start = time.perf_counter()
        while sim.step_count < end:
            controller.update(sim)
            sim.step(n)
        rates.append(sim.step_count / (time.perf_counter() - start))
    return rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="physics steps per repeat")
    parser.add_argument("--repeats", type=int, default=7, help="number of repeats (median)")
    args = parser.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}, MuJoCo {mujoco.__version__}"
    )
    for batched in (True, False):
        rates = measure_bare_steps_per_s(args.steps, args.repeats, batched=batched)
        label = "batched mj_step(nstep)" if batched else "python loop of mj_step"
        print(
            f"{label:>24}: median {statistics.median(rates):,.0f} steps/s "
            f"(min {min(rates):,.0f}, max {max(rates):,.0f}, {args.repeats} repeats)"
        )
        if batched:
            bare = statistics.median(rates)
    closed = statistics.median(measure_closed_loop_steps_per_s())
    print(
        f"{'closed loop (no log)':>24}: median {closed:,.0f} steps/s = "
        f"{closed / bare:.2f} x bare batched (target >= 0.50)"
    )


if __name__ == "__main__":
    main()
