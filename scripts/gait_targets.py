#!/usr/bin/env python3
"""Measure the walking controller against the walking targets of the README and print a table.

Runs the default controller (or ``--config FILE``) on flat ground, unpropped, and reports:
strides walked without falling, mean speed, cadence, stance and double-support shares,
hip/knee/ankle Pearson r and RMSE of the mean normalised cycle against the Schwartz (2008)
``Free`` mean, and recovery from a +-20 % error of the initial forward velocity (strides
until the per-stride speed is back within 5 % of the steady cycle's speed and stays there).

Usage: ``python scripts/gait_targets.py [--duration 130] [--config FILE] [--json OUT]``
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ca_biped.analysis.gait_events import detect_gait_events
from ca_biped.analysis.gait_metrics import compute_gait_metrics
from ca_biped.control.config import ControllerConfig, load_controller_config
from ca_biped.control.walking import CAWalkingController
from ca_biped.run.recorder import WalkRecord, record_walk
from ca_biped.sim.simulation import Simulation

RECOVERY_TOLERANCE = 0.05  # within 5 % of the cycle's speed
RECOVERY_HOLD_STRIDES = 3  # ... and staying there this many strides


def per_stride_speed(rec: WalkRecord) -> tuple[np.ndarray, np.ndarray]:
    """Left heel-strike times [s] and the mean forward speed of each stride [m/s].

    The walk starts at a left heel strike (t = 0), so the first stride runs from t = 0 to
    the first detected left heel strike.
    """
    hs = detect_gait_events(rec.time_s, rec.foot_normal_n[:, 0]).heel_strikes_s
    hs = np.concatenate([[0.0], hs])
    x = np.interp(hs, rec.time_s, rec.base[:, 0], left=float(rec.base[0, 0]))
    return hs, np.diff(x) / np.diff(hs)


def strides_to_recover(speeds: np.ndarray, cycle_speed: float) -> int | None:
    """First stride index from which the speed stays within tolerance (None: never)."""
    ok = np.abs(speeds - cycle_speed) <= RECOVERY_TOLERANCE * cycle_speed
    for i in range(len(ok) - RECOVERY_HOLD_STRIDES + 1):
        if np.all(ok[i : i + RECOVERY_HOLD_STRIDES]):
            return i
    return None


def walk(config: ControllerConfig, duration_s: float) -> WalkRecord:
    return record_walk(Simulation(), CAWalkingController(config), duration_s)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=130.0, help="simulated time [s]")
    parser.add_argument("--config", type=Path, default=None, help="controller config JSON")
    parser.add_argument("--json", type=Path, default=None, help="also write the figures here")
    args = parser.parse_args(argv)
    config = load_controller_config(args.config)

    rec = walk(config, args.duration)
    hs, speeds = per_stride_speed(rec)
    strides = len(hs) - 1
    print(f"walked {rec.time_s[-1]:.1f} s, {strides} strides, fell: {rec.fell} ({rec.reason})")
    if strides < 5:
        print("too few strides to measure", file=sys.stderr)
        return 1
    m = compute_gait_metrics(
        rec.time_s, rec.joint_angles_rad, rec.foot_normal_n, rec.base[:, 0], skip_strides=3
    )
    cycle_speed = float(np.median(speeds[3:]))
    recovery = {}
    for factor in (0.8, 1.2):
        perturbed = config.replace(initial_speed_mps=cycle_speed * factor)
        prec = walk(perturbed, 25 * config.period_s)
        _, p_speeds = per_stride_speed(prec)
        recovery[f"{factor:.1f}"] = {
            "fell": prec.fell,
            "strides_to_recover": None if prec.fell else strides_to_recover(p_speeds, cycle_speed),
            "first_strides_mps": [round(float(v), 3) for v in p_speeds[:8]],
        }
    figures = {
        "strides_without_falling": strides,
        "fell": rec.fell,
        "mean_speed_mps": m.speed_mps,
        "cycle_speed_mps": cycle_speed,
        "cadence_steps_per_min": m.cadence_steps_per_min,
        "stance_share_pct": 100 * m.stance_share,
        "double_support_share_pct": 100 * m.double_support_share,
        **{f"{j}_pearson_r": c.pearson_r for j, c in m.comparison.items()},
        **{f"{j}_rmse_deg": c.rmse_deg for j, c in m.comparison.items()},
        "recovery": recovery,
        "ca_mismatches": sum(1 for t in rec.transitions if t.mismatch),
    }
    rows = [
        ("consecutive strides without falling", f"{strides}", ">= 100"),
        ("mean forward speed [m/s]", f"{m.speed_mps:.3f}", "1.0-1.4"),
        ("cadence [steps/min]", f"{m.cadence_steps_per_min:.1f}", "100-120"),
        ("stance share [%]", f"{100 * m.stance_share:.1f}", "57-63"),
        ("double support share [%]", f"{100 * m.double_support_share:.1f}", "15-25"),
    ]
    limits = {"hip": (0.95, 6.0), "knee": (0.95, 8.0), "ankle": (0.80, 6.0)}
    for joint, c in m.comparison.items():
        r_min, rmse_max = limits[joint]
        rows.append((f"{joint} Pearson r vs Free mean", f"{c.pearson_r:.3f}", f">= {r_min}"))
        rows.append((f"{joint} RMSE vs Free mean [deg]", f"{c.rmse_deg:.2f}", f"<= {rmse_max}"))
    for factor, r in recovery.items():
        got = "fell" if r["fell"] else str(r["strides_to_recover"])
        rows.append((f"recovery from x{factor} initial speed [strides]", got, "<= 5"))
    width = max(len(r[0]) for r in rows)
    print(f"| {'measure'.ljust(width)} | measured | target |")
    print(f"|{'-' * (width + 2)}|----------|--------|")
    for name, value, target in rows:
        print(f"| {name.ljust(width)} | {value:>8} | {target} |")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
