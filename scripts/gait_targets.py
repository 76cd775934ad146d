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

from ca_biped.analysis.gait_events import detect_gait_events, stride_table
from ca_biped.analysis.gait_metrics import CYCLE_PCT, compute_gait_metrics, normalise_strides
from ca_biped.constants import CONTACT_THRESHOLD_N
from ca_biped.control.config import ControllerConfig, load_controller_config
from ca_biped.control.events import MIN_FLIGHT_S
from ca_biped.control.reference import load_normative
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


def heel_flights(rec: WalkRecord, leg: int, t0: float) -> tuple[int, int]:
    """(heel strikes at or after ``t0`` followed by a flight of the same foot within
    MIN_FLIGHT_S, heel strikes counted): the normal force drops below the contact
    threshold within 0.1 s of a confirmed heel strike."""
    f = rec.foot_normal_n[:, leg]
    hs = detect_gait_events(rec.time_s, f).heel_strikes_s
    hs = hs[hs >= t0]
    n = 0
    for t in hs:
        # From the first sample after the (interpolated) crossing: that one is above.
        w = (rec.time_s > t + 1e-9) & (rec.time_s <= t + MIN_FLIGHT_S)
        if np.any(f[w] <= CONTACT_THRESHOLD_N):
            n += 1
    return n, len(hs)


def per_leg_stance(rec: WalkRecord, skip: int) -> tuple[float, float]:
    """Mean stance share [%] of the left and right foot over strides after ``skip``."""
    out = []
    for leg in (0, 1):
        tb = stride_table(detect_gait_events(rec.time_s, rec.foot_normal_n[:, leg]))
        s = tb.stance_share[skip:]
        out.append(100 * float(np.mean(s[np.isfinite(s)])))
    return out[0], out[1]


def grf_peaks(rec: WalkRecord, leg: int, skip: int, weight_n: float) -> tuple[float, float, float]:
    """First peak, trough and second peak [body weights] of the mean stance vertical GRF of
    one foot, stance normalised 0..100 % (heel strike to toe-off); peaks: maxima of the
    first and the second half of stance, trough: the minimum between them."""
    f = rec.foot_normal_n[:, leg]
    ev = detect_gait_events(rec.time_s, f)
    tb = stride_table(ev)
    curves = []
    grid = np.linspace(0.0, 1.0, 101)
    for a, b in zip(tb.start_s[skip:], tb.toe_off_s[skip:], strict=True):
        if np.isfinite(b):
            curves.append(np.interp(a + (b - a) * grid, rec.time_s, f) / weight_n)
    m = np.mean(curves, axis=0)
    i1 = int(np.argmax(m[:50]))
    i2 = 50 + int(np.argmax(m[50:]))
    return float(m[i1]), float(np.min(m[i1 : i2 + 1])), float(m[i2])


def ankle_pushoff(rec: WalkRecord, skip: int) -> tuple[float, float, float]:
    """Least ankle angle [deg] of the pooled mean cycle in 50-75 % of the cycle (toe-off
    plantarflexion), the human Free mean's least angle there, and the greatest angle of the
    mean cycle in 20-55 % (late-stance dorsiflexion)."""
    cycles = []
    for leg in (0, 1):
        hs = detect_gait_events(rec.time_s, rec.foot_normal_n[:, leg]).heel_strikes_s[skip:]
        cycles.append(normalise_strides(rec.time_s, rec.joint_angles_rad[:, 3 * leg + 2], hs))
    mean = np.degrees(np.concatenate(cycles, axis=0)[:, 0].mean(axis=0))
    human = np.degrees(load_normative("Free").mean_rad["ankle"])
    w = (CYCLE_PCT >= 50) & (CYCLE_PCT <= 75)
    d = (CYCLE_PCT >= 20) & (CYCLE_PCT <= 55)
    return float(mean[w].min()), float(human[w].min()), float(mean[d].max())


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
        rec.time_s,
        rec.joint_angles_rad,
        rec.foot_normal_n,
        rec.base[:, 0],
        skip_strides=3,
        speed_class=config.speed_class,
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
    skip = 3
    t_skip = float(detect_gait_events(rec.time_s, rec.foot_normal_n[:, 0]).heel_strikes_s[skip])
    flights = [heel_flights(rec, leg, t_skip) for leg in (0, 1)]
    stance_lr = per_leg_stance(rec, skip)
    sim = Simulation()
    weight_n = sim.total_mass_kg * float(-sim.model.opt.gravity[2])
    grf = [grf_peaks(rec, leg, skip, weight_n) for leg in (0, 1)]
    plantar, plantar_human, dorsi = ankle_pushoff(rec, skip)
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
        "heel_flights": {"left": flights[0], "right": flights[1]},
        "stance_share_left_right_pct": stance_lr,
        "grf_peak_trough_peak_bw": {"left": grf[0], "right": grf[1]},
        "ankle_min_50_75_deg": plantar,
        "ankle_min_50_75_human_deg": plantar_human,
        "ankle_max_20_55_deg": dorsi,
        "ca_mismatches": sum(1 for t in rec.transitions if t.mismatch),
    }
    rows = [
        ("consecutive strides without falling", f"{strides}", ">= 100"),
        ("mean forward speed [m/s]", f"{m.speed_mps:.3f}", "1.0-1.4"),
        ("cadence [steps/min]", f"{m.cadence_steps_per_min:.1f}", "100-120"),
        ("stance share [%]", f"{100 * m.stance_share:.1f}", "57-63"),
        ("double support share [%]", f"{100 * m.double_support_share:.1f}", "15-25"),
    ]
    limits = {"hip": (0.99, 4.0), "knee": (0.98, 4.0), "ankle": (0.90, 5.0)}  # issue 15
    for joint, c in m.comparison.items():
        r_min, rmse_max = limits[joint]
        rows.append((f"{joint} Pearson r vs Free mean", f"{c.pearson_r:.3f}", f">= {r_min}"))
        rows.append((f"{joint} RMSE vs Free mean [deg]", f"{c.rmse_deg:.2f}", f"<= {rmse_max}"))
    for side, (n, of) in zip(("left", "right"), flights, strict=True):
        rows.append((f"{side} heel strikes followed by a flight < 0.1 s", f"{n}/{of}", "0"))
    rows.append(
        (
            "stance share left / right [%]",
            f"{stance_lr[0]:.1f}/{stance_lr[1]:.1f}",
            "58-62, diff<=1.5",
        )
    )
    for side, (p1, tr, p2) in zip(("left", "right"), grf, strict=True):
        rows.append(
            (
                f"{side} vertical GRF peak/trough/peak [BW]",
                f"{p1:.2f}/{tr:.2f}/{p2:.2f}",
                "1.0-1.3 / 0.6-0.9 / 1.0-1.3",
            )
        )
    rows.append(
        ("ankle least angle 50-75 % [deg]", f"{plantar:.1f}", f"{plantar_human:.1f} +- 5 (human)")
    )
    rows.append(("ankle greatest angle 20-55 % [deg]", f"{dorsi:.1f}", "about 11 (human)"))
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
