#!/usr/bin/env python3
"""Baseline benchmark: bare ``mj_step`` throughput of the biped model.

Every later performance target is a ratio against this number, measured in the same run
(``ca_biped.bench`` imports :func:`measure_bare_steps_per_s` for that). Two figures:

* ``batched``: ``mj_step(model, data, nstep)``: the physics alone, in C;
* ``python loop``: one ``mj_step`` call per step from Python, what a naive loop pays.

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="physics steps per repeat")
    parser.add_argument("--repeats", type=int, default=7, help="number of repeats (median)")
    args = parser.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
        f"MuJoCo {mujoco.__version__}"
    )
    for batched in (True, False):
        rates = measure_bare_steps_per_s(args.steps, args.repeats, batched=batched)
        label = "batched mj_step(nstep)" if batched else "python loop of mj_step"
        print(
            f"{label:>24}: median {statistics.median(rates):,.0f} steps/s "
            f"(min {min(rates):,.0f}, max {max(rates):,.0f}, {args.repeats} repeats)"
        )


if __name__ == "__main__":
    main()
