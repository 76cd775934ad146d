"""Gait measures of a recorded walk, and its comparison with the human reference.

Input is recorded arrays (from a log or a rollout's recorder), never a running
simulation: time, the six joint angles, the feet's vertical ground-reaction forces and
the forward base position. Events come from the forces (:mod:`ca_biped.analysis.gait_events`),
so the measures describe what the body did, independently of the CA's own bookkeeping.

Normalised gait cycle: each stride of a leg (heel strike to its next heel strike) is
resampled to 0, 2, ..., 100 % (the reference table's grid), heel strike at 0 % and the
next heel strike of the same leg at 100 %. Both legs' strides are pooled.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from scipy import stats

from ca_biped.analysis.gait_events import (
    GaitEvents,
    detect_gait_events,
    double_support_share,
    stride_table,
)
from ca_biped.control.reference import JOINTS, load_normative
from ca_biped.exceptions import NotEnoughDataError

__all__ = [
    "CYCLE_PCT",
    "GaitMetrics",
    "JointComparison",
    "compare_with_reference",
    "compute_gait_metrics",
    "normalise_strides",
]

CYCLE_PCT = np.arange(0.0, 100.0 + 1e-9, 2.0)  # the normative table's grid [% of cycle]


class JointComparison(NamedTuple):
    """Simulated mean cycle of one joint against the human mean."""

    pearson_r: float
    spearman_rho: float
    rmse_deg: float
    mae_deg: float


class GaitMetrics(NamedTuple):
    """Measures of a walk over its complete strides (see the module docstring)."""

    strides: int  # complete strides of the left leg
    duration_s: float  # time between the first and last left heel strike [s]
    distance_m: float  # forward travel over that time [m]
    speed_mps: float  # mean forward speed [m/s]
    cadence_steps_per_min: float
    stance_share: float  # mean stance time / stride time, both legs
    double_support_share: float
    events: tuple[GaitEvents, GaitEvents]  # (left, right)
    mean_cycle_rad: np.ndarray  # (3 joints, len(CYCLE_PCT)) pooled mean over strides
    sd_cycle_rad: np.ndarray  # (3, len(CYCLE_PCT)) spread over strides
    n_cycles: int  # strides pooled into the mean (both legs)
    comparison: dict[str, JointComparison]  # hip/knee/ankle vs the reference class


def normalise_strides(
    time_s: npt.ArrayLike, values: npt.ArrayLike, heel_strikes_s: npt.ArrayLike
) -> np.ndarray:
    """Resample ``values`` over each stride onto :data:`CYCLE_PCT`.

    Args:
        time_s: (n,) sample times [s], increasing.
        values: (n, k) samples.
        heel_strikes_s: Heel-strike times of the leg [s].

    Returns:
        (n_strides, k, len(CYCLE_PCT)) array; stride i spans heel strikes i and i + 1.
    """
    t = np.asarray(time_s, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 1:
        v = v[:, None]
    hs = np.asarray(heel_strikes_s, dtype=np.float64)
    hs = hs[(hs >= t[0]) & (hs <= t[-1])]
    out = np.empty((max(len(hs) - 1, 0), v.shape[1], len(CYCLE_PCT)))
    for i in range(len(hs) - 1):
        grid = hs[i] + (hs[i + 1] - hs[i]) * CYCLE_PCT / 100.0
        for j in range(v.shape[1]):
            out[i, j] = np.interp(grid, t, v[:, j])
    return out


def _events_from(events: GaitEvents, t0: float) -> GaitEvents:
    """The events at or after ``t0``, with the contact state at ``t0``."""
    hs = events.heel_strikes_s
    to = events.toe_offs_s
    before_hs = hs[hs < t0]
    before_to = to[to < t0]
    if len(before_hs) == 0 and len(before_to) == 0:
        starts = events.starts_in_contact
    elif len(before_to) == 0:
        starts = True
    elif len(before_hs) == 0:
        starts = False
    else:
        starts = bool(before_hs[-1] > before_to[-1])
    return GaitEvents(hs[hs >= t0], to[to >= t0], starts)


def compare_with_reference(
    mean_cycle_rad: np.ndarray, speed_class: str = "Free"
) -> dict[str, JointComparison]:
    """Pearson r, Spearman rho, RMSE and MAE of each joint's mean cycle vs the human mean."""
    ref = load_normative(speed_class)
    out = {}
    for i, joint in enumerate(JOINTS):
        sim = np.degrees(mean_cycle_rad[i])
        hum = np.degrees(ref.mean_rad[joint])
        err = sim - hum
        out[joint] = JointComparison(
            float(stats.pearsonr(sim, hum).statistic),
            float(stats.spearmanr(sim, hum).statistic),
            float(np.sqrt(np.mean(err**2))),
            float(np.mean(np.abs(err))),
        )
    return out


def compute_gait_metrics(
    time_s: npt.ArrayLike,
    joint_angles_rad: npt.ArrayLike,
    foot_normal_force_n: npt.ArrayLike,
    base_x_m: npt.ArrayLike,
    *,
    speed_class: str = "Free",
    skip_strides: int = 2,
) -> GaitMetrics:
    """Measure a walk from recorded arrays.

    Args:
        time_s: (n,) sample times [s].
        joint_angles_rad: (n, 6) joint angles in ``constants.JOINT_NAMES`` order [rad].
        foot_normal_force_n: (n, 2) vertical ground reaction on the left and right foot [N].
        base_x_m: (n,) forward position of the hips [m].
        speed_class: Reference class to compare the mean cycles with.
        skip_strides: Leading strides of each leg left out of the means (the start-up
            transient); speed, cadence and shares use the same window.

    Raises:
        NotEnoughDataError: Fewer than two complete strides of each leg after skipping.
    """
    t = np.asarray(time_s, dtype=np.float64)
    q = np.asarray(joint_angles_rad, dtype=np.float64)
    f = np.asarray(foot_normal_force_n, dtype=np.float64)
    x = np.asarray(base_x_m, dtype=np.float64)
    events = (
        detect_gait_events(t, f[:, 0]),
        detect_gait_events(t, f[:, 1]),
    )
    hs_left = events[0].heel_strikes_s[skip_strides:]
    hs_right = events[1].heel_strikes_s[skip_strides:]
    if len(hs_left) < 3 or len(hs_right) < 3:
        raise NotEnoughDataError(
            f"need at least 3 heel strikes per leg after skipping {skip_strides} strides, got "
            f"{len(hs_left)} left and {len(hs_right)} right"
        )
    t0, t1 = float(hs_left[0]), float(hs_left[-1])
    tables = [stride_table(e) for e in events]
    in_window = [(tb.start_s >= t0) & (tb.end_s <= t1) for tb in tables]
    stance = np.concatenate(
        [
            tb.stance_share[w & np.isfinite(tb.stance_share)]
            for tb, w in zip(tables, in_window, strict=True)
        ]
    )
    stride_s = np.concatenate([tb.duration_s[w] for tb, w in zip(tables, in_window, strict=True)])
    cadence = 2.0 * 60.0 / float(np.mean(stride_s))  # two steps per stride
    ds = double_support_share(_events_from(events[0], t0), _events_from(events[1], t0))
    distance = float(np.interp(t1, t, x) - np.interp(t0, t, x))
    cycles = [
        normalise_strides(t, q[:, 3 * leg : 3 * leg + 3], hs)
        for leg, hs in ((0, hs_left), (1, hs_right))
    ]
    pooled = np.concatenate(cycles, axis=0)
    mean = pooled.mean(axis=0)
    return GaitMetrics(
        strides=len(hs_left) - 1,
        duration_s=t1 - t0,
        distance_m=distance,
        speed_mps=distance / (t1 - t0),
        cadence_steps_per_min=cadence,
        stance_share=float(np.mean(stance)) if len(stance) else float("nan"),
        double_support_share=float(ds),
        events=events,
        mean_cycle_rad=mean,
        sd_cycle_rad=pooled.std(axis=0),
        n_cycles=pooled.shape[0],
        comparison=compare_with_reference(mean, speed_class),
    )
