#!/usr/bin/env python3
"""Measure what MCAP logging costs: time overhead and file size per simulated minute.

Runs the same rollout (same options and seed) with and without a log, alternately, several
times in one process and prints medians. Process CPU time is the primary measure (it is
not inflated by other jobs on a shared machine); wall time is shown as well. This is the
cost of the log alone (the same rollout, stride counter included, without it); ``ca-biped
bench`` reports ``logging_overhead`` against the bare closed loop instead, which also
charges the rollout's own observers.

Targets: logging at the default rate adds <= 25 % time, and a simulated minute at the
default rate takes <= 5 MB.

Example: ``python scripts/bench_logging.py --duration 60 --repeats 5 [--display-rate 30]``
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from ca_biped.control.interface import GaitController
from ca_biped.logs.reader import load_log
from ca_biped.run.rollout import RolloutOptions, make_controller, run_rollout

MAX_OVERHEAD = 0.25
MAX_MB_PER_MIN = 5.0


def _controller(name: str, options: RolloutOptions) -> GaitController:
    if name == "walking":
        from ca_biped.control.walking import CAWalkingController

        return CAWalkingController()
    return make_controller(options)


def _timed(options: RolloutOptions, controller: str) -> tuple[float, float, int]:
    ctrl = _controller(controller, options)  # built outside the timed region
    cpu, wall = time.process_time(), time.perf_counter()
    result = run_rollout(options, ctrl)
    return time.process_time() - cpu, time.perf_counter() - wall, result.log_bytes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated s (default 60)")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each kind (default 3)")
    parser.add_argument(
        "--log-rate",
        type=float,
        default=100.0,
        help="requested rate [Hz] (default 100: every 3rd tick of the 250 Hz controller, 83.3 Hz)",
    )
    parser.add_argument(
        "--display-rate",
        type=float,
        default=RolloutOptions.display_rate_hz,
        help="rate of /tf and /joint_states [Hz] (default: the rollout default; 0: every sample)",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--controller",
        choices=("default", "walking"),
        default="default",
        help="default: what make_controller returns; walking: CAWalkingController",
    )
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    base = RolloutOptions(
        duration_s=args.duration,
        seed=args.seed,
        log_rate_hz=args.log_rate,
        display_rate_hz=args.display_rate,
    )
    controller = type(_controller(args.controller, base)).__name__
    cpu_off, wall_off, cpu_on, wall_on, sizes = [], [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        _timed(base, args.controller)  # warm-up: imports, first model compile, caches
        for i in range(args.repeats):
            c, w, _ = _timed(base, args.controller)
            cpu_off.append(c)
            wall_off.append(w)
            path = Path(tmp) / f"bench{i}.mcap"
            c, w, size = _timed(
                RolloutOptions(
                    duration_s=args.duration,
                    seed=args.seed,
                    log_rate_hz=args.log_rate,
                    display_rate_hz=args.display_rate,
                    log_path=path,
                ),
                args.controller,
            )
            cpu_on.append(c)
            wall_on.append(w)
            sizes.append(size)
        log = load_log(Path(tmp) / "bench0.mcap")
        samples = log.n_samples
        rate = log.run["log_rate_hz"]
        display = log.run["display_rate_hz"]
    med = statistics.median
    overhead_cpu = med(cpu_on) / med(cpu_off) - 1.0
    overhead_wall = med(wall_on) / med(wall_off) - 1.0
    mb_per_min = med(sizes) / 1e6 * 60.0 / args.duration
    per_sample_us = (med(cpu_on) - med(cpu_off)) / max(1, samples) * 1e6
    print(f"controller {controller}, {args.duration:g} s simulated, {args.repeats} repeats")
    print(f"log rate requested {args.log_rate:g} Hz, effective {rate:.2f} Hz, {samples} samples")
    print(f"display rate (/tf, /joint_states) effective {display:.2f} Hz")
    print(f"without log: CPU {med(cpu_off):.3f} s, wall {med(wall_off):.3f} s (medians)")
    print(f"with log:    CPU {med(cpu_on):.3f} s, wall {med(wall_on):.3f} s (medians)")
    print(
        f"overhead:    CPU {100 * overhead_cpu:+.1f} %, wall {100 * overhead_wall:+.1f} % "
        f"(target <= {100 * MAX_OVERHEAD:.0f} %); {per_sample_us:.1f} us CPU per sample"
    )
    print(f"size:        {mb_per_min:.2f} MB per simulated minute (target <= {MAX_MB_PER_MIN} MB)")
    ok_time = overhead_cpu <= MAX_OVERHEAD
    ok_size = mb_per_min <= MAX_MB_PER_MIN
    print(
        f"time target {'met' if ok_time else 'NOT met'}, size target "
        f"{'met' if ok_size else 'NOT met'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
