#!/usr/bin/env python3
"""How many seeded, perturbed rollouts fall: the measurement behind control/noise.py's note.

Each seed draws its slope uniformly from ``[-MAX, MAX]`` deg (``default_rng([seed, 99])``)
and runs the shipped default for ``--duration`` s at every ``--init-noise`` scale given
(0 = the unperturbed start), optionally with ``--noise``. Prints one line per scale: the
falls, and for each fall its seed, slope [deg] and time [s].

Usage: ``python scripts/perturbation_survival.py --seeds 1000 1060 --scales 0 0.25 0.5 1``
(``--max-slope 0`` for flat ground).
"""

from __future__ import annotations

import argparse

import numpy as np

from ca_biped.run.rollout import RolloutOptions, run_rollout


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs=2, default=(1000, 1060), metavar=("LO", "HI"))
    parser.add_argument("--scales", type=float, nargs="+", default=(0.0, 1.0))
    parser.add_argument("--noise", type=float, default=0.0, help="per-tick noise scale")
    parser.add_argument("--duration", type=float, default=10.0, help="each rollout [s]")
    parser.add_argument("--max-slope", type=float, default=8.0, help="slope range [deg]")
    args = parser.parse_args(argv)
    falls: dict[float, list[tuple[int, float, float]]] = {s: [] for s in args.scales}
    for seed in range(*args.seeds):
        rng = np.random.default_rng([seed, 99])
        slope = float(rng.uniform(-args.max_slope, args.max_slope))
        for scale in args.scales:
            options = RolloutOptions(
                duration_s=args.duration,
                seed=seed,
                slope_deg=slope,
                init_noise=scale,
                noise=args.noise,
            )
            result = run_rollout(options)
            if result.fell:
                falls[scale].append((seed, round(slope, 2), round(result.duration_s, 1)))
    n = args.seeds[1] - args.seeds[0]
    for scale, fell in falls.items():
        print(f"init-noise {scale:g}, noise {args.noise:g}: {len(fell)} of {n} fell {fell}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
