"""``ca-biped tune``: search the walking controller's parameters and write a config file.

The search is :func:`ca_biped.studies.tuning.tune_controller` (differential evolution, seeded,
deterministic for a given seed, base config, bounds and worker count), local around a
base config. With ``--slopes`` it searches the slope-adaptation terms instead, scored by
walks started on each of the given slopes (:func:`ca_biped.studies.tuning.evaluate_slopes`).
The output file holds the config and the provenance needed to repeat the run: the base
file's contents, the options and the final score.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from ca_biped.cli.common import add_workers_argument, check_output_file, integer, number
from ca_biped.constants import MAX_ABS_SLOPE_DEG
from ca_biped.control.config import load_controller_config, save_controller_config
from ca_biped.exceptions import ConfigError
from ca_biped.studies.parallel import validate_workers

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--base", type=Path, default=None, help="starting config (default: the shipped one)"
    )
    parser.add_argument("--out", type=Path, required=True, help="config file to write")
    parser.add_argument("--seed", type=integer(0), default=0, help="seed of the search, >= 0")
    parser.add_argument(
        "--generations", type=integer(1), default=30, help="DE generations, >= 1 (default 30)"
    )
    parser.add_argument(
        "--population",
        type=integer(1),
        default=4,
        help="DE population per tuned parameter, >= 1 (default 4)",
    )
    parser.add_argument(
        "--duration",
        type=number("s", 0.0, 3600.0, low_open=True),
        default=20.0,
        help="simulated time per evaluation [s], up to 3600 (default 20)",
    )
    parser.add_argument(
        "--span",
        type=number("(fraction)", 0.0, 1.0, low_open=True),
        default=0.3,
        help="search half-width, fraction of each range, up to 1 (default 0.3)",
    )
    add_workers_argument(parser, "processes evaluating each generation")
    parser.add_argument(
        "--no-robustness", action="store_true", help="skip the +-20 %% initial-speed walks"
    )
    parser.add_argument(
        "--pushes",
        action="store_true",
        help="also score recovery from +-150 N, 0.2 s trunk pushes at 8 points of the stride",
    )
    parser.add_argument(
        "--slopes",
        type=number("deg", -MAX_ABS_SLOPE_DEG, MAX_ABS_SLOPE_DEG),
        nargs="+",
        default=None,
        metavar="DEG",
        help="tune the slope-adaptation terms on walks started on these slopes [deg] "
        "instead of the level-ground gait (e.g. --slopes -8 -4 0 4 8)",
    )
    parser.add_argument(
        "--strides",
        type=integer(4),
        default=20,
        help="left strides per slope walk (with --slopes), >= 4 (default 20)",
    )
    parser.add_argument("--force", action="store_true", help="overwrite --out")


def run(args: argparse.Namespace) -> int:
    from ca_biped.studies.tuning import (
        SLOPE_BOUNDS,
        bounds_around,
        evaluate_slopes,
        evaluate_walk,
        tune_controller,
    )

    try:
        check_output_file(args.out, force=args.force)  # before the search, not after it
        validate_workers(args.workers, "--workers")
    except (ConfigError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    base = load_controller_config(args.base)
    robust = not args.no_robustness
    start = time.perf_counter()
    if args.slopes is not None:
        base_cost = evaluate_slopes(base, args.slopes, args.strides).cost
        bounds = dict(SLOPE_BOUNDS)
    else:
        base_cost = evaluate_walk(base, args.duration, robustness=robust, pushes=args.pushes).cost
        bounds = bounds_around(base, args.span)
    print(f"base cost {base_cost:.3f}", file=sys.stderr)

    def progress(generation: int, cost: float, config: Any) -> None:
        elapsed = time.perf_counter() - start
        print(f"generation {generation}: best cost {cost:.3f} ({elapsed:.0f} s)", file=sys.stderr)

    best, score = tune_controller(
        base,
        duration_s=args.duration,
        max_iterations=args.generations,
        population=args.population,
        seed=args.seed,
        workers=args.workers,
        bounds=bounds,
        robustness=robust,
        pushes=args.pushes,
        slopes_deg=args.slopes,
        strides=args.strides,
        callback=progress,
    )
    provenance = {
        "tuning": {
            "method": "scipy.optimize.differential_evolution",
            "base_config": base.to_dict(),
            "options": {
                "seed": args.seed,
                "generations": args.generations,
                "population": args.population,
                "duration_s": args.duration,
                "span": args.span,
                "workers": args.workers,
                "robustness": robust,
                "pushes": args.pushes,
                "slopes_deg": args.slopes,
                "strides": args.strides,
            },
            "base_cost": base_cost,
            "cost": score.cost,
        }
    }
    save_controller_config(best, args.out, provenance)
    print(f"cost {base_cost:.3f} -> {score.cost:.3f}; wrote {args.out}")
    return 0
