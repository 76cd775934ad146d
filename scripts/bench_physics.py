#!/usr/bin/env python3
"""Baseline benchmark: bare ``mj_step`` throughput of the biped model, and the walking
closed loop as a ratio over it, measured interleaved in this one run.

* ``batched``: ``mj_step(model, data, nstep)`` from the standing keyframe: the physics
  alone, in C; every performance target of the project is a ratio against it;
* ``python loop``: one ``mj_step`` call per step from Python, what a naive loop pays;
* ``closed loop``: the walking controller (CA scheduler + references + PD + balance, no
  logging, :func:`ca_biped.run.loop.run_loop` with no observer) driving the model
  (target: >= 0.50 of bare).

``ca-biped bench`` reports these and every other figure; this script is the quick look.

Usage: ``python scripts/bench_physics.py [--steps N] [--repeats R]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco

from ca_biped.sim.model import build_model
from ca_biped.studies.bench import bare_steps_per_s, closed_loop_steps_per_s, machine_info


def python_loop_steps_per_s(steps: int) -> float:
    """One ``mj_step`` call per step from Python [steps/s]."""
    model = build_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="physics steps per repeat")
    parser.add_argument("--repeats", type=int, default=7, help="number of repeats (median)")
    parser.add_argument("--loop-seconds", type=float, default=10.0, help="closed loop [sim s]")
    args = parser.parse_args()
    m = machine_info()
    print(f"machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, MuJoCo {m['mujoco']}")
    bare, loop, closed, ratios = [], [], [], []
    for _ in range(args.repeats):
        b = bare_steps_per_s(args.steps)
        c = closed_loop_steps_per_s(args.loop_seconds)
        bare.append(b)
        closed.append(c)
        ratios.append(c / b)
        loop.append(python_loop_steps_per_s(args.steps))
    for label, rates in (("batched mj_step(nstep)", bare), ("python loop of mj_step", loop)):
        print(
            f"{label:>24}: median {statistics.median(rates):,.0f} steps/s "
            f"(min {min(rates):,.0f}, max {max(rates):,.0f}, {args.repeats} repeats)"
        )
    print(
        f"{'closed loop (no log)':>24}: median {statistics.median(closed):,.0f} steps/s = "
        f"{statistics.median(ratios):.2f} x bare batched, median of interleaved pairs "
        f"(target >= 0.50)"
    )


if __name__ == "__main__":
    main()
