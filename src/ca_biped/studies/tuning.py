"""Tuning the walking controller's parameters by derivative-free global search.

Method: :func:`scipy.optimize.differential_evolution` (Storn & Price 1997). Why: the
objective is a whole rollout, so it has no gradient and jumps where the walker starts or
stops falling; DE is global, needs only bounds, is deterministic for a seed, and
evaluates a population in parallel on local cores (``workers``) with no extra dependency.
CMA-ES would do as well but is not in scipy.

Objective (minimised), for a rollout of ``duration_s`` on flat ground:

* if the walker falls at time T: ``1000 + 100 * (duration_s - T) / duration_s`` (any fall is
  worse than any walk; a later fall is better than an earlier one);
* otherwise :func:`human_deviation_cost`: for hip, knee and ankle (the ankle weighted 1.5),
  RMSE/3 [deg] + 10 (1 - Pearson r) of the mean normalised cycle against the human mean,
  plus ``speed_weight`` times the distance of the speed from 1.3 m/s (human free walking)
  [m/s], plus penalties on stance share,
  double support and cadence away from human values; plus 5 per CA mismatch or priority
  violation per stride; plus, with ``robustness``, 200 for each fall of two short walks
  started 20 % slower and 20 % faster (the walker must recover from a wrong initial
  speed); plus, with ``pushes``, 20 for each push of +-150 N for 0.2 s at 8 points of the
  stride that the walker does not recover from (its worst phase must survive it).

Strides are counted at the left heel strike as the stability analysis defines it
(:func:`ca_biped.studies.sections.is_left_heel_strike`).

Slope objective (:func:`evaluate_slopes`, ``slopes_deg`` given): the walker starts on each
slope of a set and walks up to ``strides`` left strides
(:func:`ca_biped.studies.walks.walk_strides`);
the cost is the sum over slopes of 10 per stride missing plus, for a completed walk, the
distance of its speed from 1.2 m/s [m/s], or 5 for a fall. It tunes the slope-adaptation
terms, which do nothing on level ground, and the initial speed, which changes only the
start (:data:`SLOPE_BOUNDS`): the level gait's limit cycle stays as it was.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from ca_biped.analysis.gait_metrics import GaitMetrics, compute_gait_metrics
from ca_biped.control.config import ControllerConfig
from ca_biped.control.walking import CAWalkingController
from ca_biped.exceptions import NotEnoughDataError, SectionNotReachedError
from ca_biped.run.recorder import record_walk
from ca_biped.sim.model import ModelVariant
from ca_biped.sim.simulation import Simulation
from ca_biped.studies.parallel import make_pool, validate_workers
from ca_biped.studies.pushes import DEFAULT_PUSH_PHASES, survives_push
from ca_biped.studies.sections import is_left_heel_strike
from ca_biped.studies.walker import WalkerSpec
from ca_biped.studies.walks import walk_strides

__all__ = [
    "DEFAULT_TUNING_SLOPES_DEG",
    "SLOPE_BOUNDS",
    "TUNED_BOUNDS",
    "SlopeScore",
    "WalkScore",
    "bounds_around",
    "evaluate_slopes",
    "evaluate_walk",
    "human_deviation_cost",
    "tune_controller",
]

# Parameter -> (low, high) search range.
TUNED_BOUNDS: dict[str, tuple[float, float]] = {
    "period_s": (0.95, 1.25),
    "target_speed_mps": (0.9, 1.4),
    "trunk_pitch_rad": (-0.1, 0.25),
    "thigh_offset_rad": (-0.15, 0.2),
    "kp_trunk": (300.0, 2500.0),
    "kd_trunk": (30.0, 250.0),
    "kp_stance_knee": (200.0, 1500.0),
    "kd_stance_knee": (10.0, 100.0),
    "kp_stance_ankle": (50.0, 600.0),
    "kd_stance_ankle": (5.0, 50.0),
    "kp_loading_knee": (50.0, 1500.0),
    "kd_loading_knee": (5.0, 100.0),
    "kp_pushoff_ankle": (50.0, 900.0),
    "kd_pushoff_ankle": (5.0, 60.0),
    "kp_swing_hip": (100.0, 900.0),
    "kd_swing_hip": (10.0, 80.0),
    "kp_swing_knee": (50.0, 500.0),
    "kd_swing_knee": (5.0, 50.0),
    "kp_swing_ankle": (30.0, 300.0),
    "c_d": (0.0, 1.0),
    "c_v": (0.0, 0.8),
    "swing_hip_offset_rad": (-0.2, 0.3),
    "stance_knee_offset_rad": (-0.3, 0.1),
    "pushoff_ankle_offset_rad": (-0.2, 0.3),
    "swing_ankle_offset_rad": (0.0, 0.3),
}

# The slope-adaptation terms (zero effect on level ground) and the initial speed, searched
# over their whole ranges by the slope objective.
SLOPE_BOUNDS: dict[str, tuple[float, float]] = {
    "slope_thigh_gain": (-1.0, 2.0),
    "slope_trunk_gain": (-1.0, 3.0),
    "slope_pushoff_gain": (-1.0, 4.0),
    "slope_pushoff_stiffness_gain": (-3.0, 8.0),
    "slope_stance_knee_gain": (-2.0, 2.0),
    "slope_swing_knee_gain": (-2.0, 4.0),
    "slope_speed_gain": (-4.0, 4.0),
    "initial_speed_mps": (1.0, 1.5),
}
DEFAULT_TUNING_SLOPES_DEG = (-8.0, -6.0, -4.0, -2.0, 0.0, 2.0, 4.0, 6.0, 8.0)
_SLOPE_SPEED_MPS = 1.2  # m/s, the speed the slope objective prefers
_MISSING_STRIDE_COST = 10.0
_SLOPE_FALL_COST = 5.0


class WalkScore(NamedTuple):
    """Outcome of one evaluation rollout."""

    cost: float
    fell: bool
    time_s: float  # simulated time reached [s]
    distance_m: float
    tracking_rmse_deg: tuple[float, float, float]  # hip, knee, ankle
    heel_strikes: int  # left-leg heel strikes (strides)
    mismatches: int
    violations: int
    metrics: GaitMetrics | None  # None when the walk fell or was too short to measure


def evaluate_walk(
    config: ControllerConfig,
    duration_s: float = 20.0,
    speed_weight: float = 10.0,
    *,
    robustness: bool = False,
    pushes: bool = False,
) -> WalkScore:
    """Walk ``duration_s`` on flat ground with ``config`` and score it (see module doc).

    With ``robustness``, two more short walks start with the initial speed off by
    :data:`ROBUSTNESS_FACTORS` from the walk's measured speed; each fall among them adds
    :data:`ROBUSTNESS_FALL_COST`. With ``pushes``, pushes of +-:data:`PUSH_TUNING_FORCE_N`
    at :data:`ca_biped.studies.pushes.DEFAULT_PUSH_PHASES` each add :data:`PUSH_FALL_COST`
    when not recovered from.
    """
    sim = Simulation()
    ctl = CAWalkingController(config)
    rec = record_walk(sim, ctl, duration_s)
    t = float(rec.time_s[-1]) if len(rec.time_s) else 0.0
    distance = float(rec.base[-1, 0] - rec.base[0, 0]) if len(rec.time_s) else 0.0
    rms = np.degrees(np.sqrt(np.mean(rec.tracking_error_rad**2, axis=0)))
    per_joint = tuple(float((rms[i] + rms[i + 3]) / 2) for i in range(3))
    strikes = sum(1 for tr in rec.transitions if is_left_heel_strike(tr))
    sched = ctl.scheduler
    metrics = None
    if not rec.fell:
        try:
            metrics = compute_gait_metrics(
                rec.time_s,
                rec.joint_angles_rad,
                rec.foot_normal_n,
                rec.base[:, 0],
                speed_class=config.speed_class,
            )
        except (NotEnoughDataError, ValueError):
            metrics = None
    if rec.fell or metrics is None:
        cost = 1000.0 + 100.0 * (duration_s - t) / duration_s
    else:
        cost = human_deviation_cost(metrics, speed_weight)
        expected = duration_s / config.period_s
        cost += 5.0 * (sched.mismatch_count + sched.violation_count) / max(expected, 1.0)
        if robustness:
            for factor in ROBUSTNESS_FACTORS:
                start = config.replace(initial_speed_mps=factor * metrics.speed_mps)
                trial = record_walk(Simulation(), CAWalkingController(start), ROBUSTNESS_DURATION_S)
                if trial.fell:
                    cost += ROBUSTNESS_FALL_COST
        if pushes:
            cost += PUSH_FALL_COST * _push_failures(config)
    return WalkScore(
        cost,
        rec.fell,
        t,
        distance,
        (per_joint[0], per_joint[1], per_joint[2]),
        strikes,
        sched.mismatch_count,
        sched.violation_count,
        metrics,
    )


class SlopeScore(NamedTuple):
    """Outcome of :func:`evaluate_slopes`: the cost and, per slope, strides and speed."""

    cost: float
    slopes_deg: tuple[float, ...]
    strides: tuple[int, ...]  # left strides walked on each slope
    speeds_mps: tuple[float, ...]  # mean speed on each slope [m/s]; nan when too short


def evaluate_slopes(
    config: ControllerConfig,
    slopes_deg: Sequence[float] = DEFAULT_TUNING_SLOPES_DEG,
    strides: int = 20,
) -> SlopeScore:
    """Walk ``strides`` left strides from a start on each slope [deg] and score it (see the
    module doc).

    Raises:
        ModelError: A slope is outside the model's valid range.
    """
    cost = 0.0
    walked: list[int] = []
    speeds: list[float] = []
    for slope in slopes_deg:
        walk = walk_strides(WalkerSpec(ModelVariant(slope_deg=float(slope)), config), strides)
        cost += _MISSING_STRIDE_COST * (strides - walk.strides)
        if not walk.walked:
            cost += _SLOPE_FALL_COST
        elif math.isfinite(walk.speed_mps):
            cost += abs(walk.speed_mps - _SLOPE_SPEED_MPS)
        walked.append(walk.strides)
        speeds.append(walk.speed_mps)
    return SlopeScore(
        float(cost), tuple(float(s) for s in slopes_deg), tuple(walked), tuple(speeds)
    )


# The ankle is the hardest joint to make human-like (push-off); it weighs more.
_JOINT_WEIGHTS = {"hip": 1.0, "knee": 1.0, "ankle": 1.5}
# Robustness runs: initial speed errors of +-20 % must not make it fall.
ROBUSTNESS_FACTORS = (0.8, 1.2)
ROBUSTNESS_DURATION_S = 16.0
ROBUSTNESS_FALL_COST = 200.0
# Push runs: 0.2 s trunk pushes of this size [N], forward and backward.
PUSH_TUNING_FORCE_N = 150.0
PUSH_FALL_COST = 20.0
_PUSH_SETTLE_STRIDES = 6
_PUSH_RECOVERY_STRIDES = 4


def _push_failures(config: ControllerConfig) -> int:
    """Pushes of +-PUSH_TUNING_FORCE_N (at 8 points of the stride) not recovered from."""
    spec = WalkerSpec(controller=config)
    failures = 0
    for force in (PUSH_TUNING_FORCE_N, -PUSH_TUNING_FORCE_N):
        try:
            survived = survives_push(
                spec,
                force,
                DEFAULT_PUSH_PHASES,
                settle_strides=_PUSH_SETTLE_STRIDES,
                recovery_strides=_PUSH_RECOVERY_STRIDES,
            )
        except SectionNotReachedError:
            survived = [False] * len(DEFAULT_PUSH_PHASES)
        failures += survived.count(False)
    return failures


# Human values the cost pulls towards.
_HUMAN_SPEED_MPS = 1.3  # m/s
_STANCE_SHARE = 0.60
_DOUBLE_SUPPORT = 0.20
_CADENCE = 110.0  # steps/min


def human_deviation_cost(metrics: GaitMetrics, speed_weight: float = 10.0) -> float:
    """Deviation of a walk from the human reference (lower is better).

    Sum over hip, knee and ankle of the RMSE [deg] of the mean normalised cycle against the
    human mean plus 10 * (1 - Pearson r), and penalties on speed [m/s], stance share,
    double support and cadence.
    """
    cost = 0.0
    for joint, comparison in metrics.comparison.items():
        weight = _JOINT_WEIGHTS[joint]
        cost += weight * (comparison.rmse_deg / 3.0 + 10.0 * (1.0 - comparison.pearson_r))
    # Speed is pulled towards the human free walking speed, not the config's own target,
    # which the search may move.
    cost += speed_weight * abs(metrics.speed_mps - _HUMAN_SPEED_MPS)
    cost += 50.0 * abs(metrics.stance_share - _STANCE_SHARE)
    cost += 50.0 * abs(metrics.double_support_share - _DOUBLE_SUPPORT)
    cost += 0.1 * abs(metrics.cadence_steps_per_min - _CADENCE)
    return float(cost)


def _config_from_vector(base: ControllerConfig, names: tuple[str, ...], x: np.ndarray) -> Any:
    changes: dict[str, Any] = {name: float(v) for name, v in zip(names, x, strict=True)}
    # Swing-ankle damping follows its stiffness (critical-ish ratio), one fewer dimension.
    if "kp_swing_ankle" in changes:
        changes["kd_swing_ankle"] = 0.1 * changes["kp_swing_ankle"]
    return dataclasses.replace(base, **changes)


def bounds_around(
    config: ControllerConfig, span: float = 0.3, names: tuple[str, ...] | None = None
) -> dict[str, tuple[float, float]]:
    """Search ranges centred on ``config``: +-``span`` of each :data:`TUNED_BOUNDS` range,
    clipped to it (a local search from a walking config)."""
    if not 0.0 < span <= 1.0:
        raise ValueError(f"span must be in (0, 1], got {span!r}")
    out = {}
    for name in names or tuple(TUNED_BOUNDS):
        lo, hi = TUNED_BOUNDS[name]
        v = _start_value(config, name)
        width = (hi - lo) * span
        out[name] = (max(lo, v - width), min(hi, v + width))
    return out


def _start_value(config: ControllerConfig, name: str) -> float:
    value = getattr(config, name)
    if value is None and name == "initial_speed_mps":
        return config.initial_speed
    if value is None and name in ("kp_pushoff_ankle", "kd_pushoff_ankle"):
        return config.pushoff_ankle_gains[0 if name.startswith("kp") else 1]
    if value is None and name in ("kp_loading_knee", "kd_loading_knee"):
        return config.loading_knee_gains[0 if name.startswith("kp") else 1]
    return float(value)


def _objective(
    x: np.ndarray,
    base: ControllerConfig,
    names: tuple[str, ...],
    duration_s: float,
    robustness: bool,
    slopes: tuple[tuple[float, ...], int] | None,
    pushes: bool,
) -> float:
    try:
        cfg = _config_from_vector(base, names, x)
    except ValueError:
        return 2000.0
    if slopes is not None:
        return evaluate_slopes(cfg, slopes[0], slopes[1]).cost
    return evaluate_walk(cfg, duration_s, robustness=robustness, pushes=pushes).cost


def tune_controller(
    base: ControllerConfig,
    *,
    duration_s: float = 20.0,
    max_iterations: int = 30,
    population: int = 8,
    seed: int = 0,
    workers: int = 1,
    bounds: dict[str, tuple[float, float]] | None = None,
    robustness: bool = True,
    pushes: bool = False,
    slopes_deg: Sequence[float] | None = None,
    strides: int = 20,
    callback: Callable[[int, float, ControllerConfig], None] | None = None,
) -> tuple[ControllerConfig, WalkScore | SlopeScore]:
    """Search the parameters in ``bounds`` (default :data:`TUNED_BOUNDS`) from ``base``.

    Args:
        base: Starting config; it is put in the initial population.
        duration_s: Simulated time of each evaluation rollout [s].
        max_iterations: DE generations.
        population: DE population size multiplier (population * n_params members).
        seed: Seed of the search (the rollouts themselves are deterministic).
        workers: Parallel evaluation processes.
        bounds: Parameter ranges.
        robustness: Score the +-20 % initial-speed walks too (see :func:`evaluate_walk`).
        pushes: Score the +-150 N push trials too (see :func:`evaluate_walk`).
        slopes_deg: Use the slope objective (:func:`evaluate_slopes`) on these slopes [deg]
            instead of the level-ground one; ``duration_s``, ``robustness`` and ``pushes``
            then do not apply.
        strides: Left strides per slope walk of the slope objective.
        callback: Called after each generation with (generation, best cost, best config).

    Returns:
        The best config and its score.
    """
    slope_task = _slope_task(slopes_deg, strides)
    workers = validate_workers(workers)
    space = bounds or (SLOPE_BOUNDS if slope_task is not None else TUNED_BOUNDS)
    names = tuple(space)
    lo = np.array([space[n][0] for n in names])
    hi = np.array([space[n][1] for n in names])
    x0 = np.clip(np.array([_start_value(base, n) for n in names]), lo, hi)
    generation = [0]

    def report(intermediate_result: Any) -> None:
        generation[0] += 1
        if callback is not None:
            cfg = _config_from_vector(base, names, intermediate_result.x)
            callback(generation[0], float(intermediate_result.fun), cfg)

    search = {
        "args": (base, names, duration_s, robustness, slope_task, pushes),
        "x0": x0,
        "maxiter": max_iterations,
        "popsize": population,
        "seed": seed,
        "callback": report,
    }
    x = _run_search(list(zip(lo, hi, strict=True)), workers, search)
    best = _config_from_vector(base, names, x)
    score: WalkScore | SlopeScore
    if slope_task is not None:
        score = evaluate_slopes(best, *slope_task)
    else:
        score = evaluate_walk(best, duration_s, robustness=robustness, pushes=pushes)
    if not math.isfinite(score.cost):
        raise RuntimeError("tuning produced a non-finite cost")
    return best, score


def _slope_task(
    slopes_deg: Sequence[float] | None, strides: int
) -> tuple[tuple[float, ...], int] | None:
    """The slope objective's (slopes [deg], strides), checked; None for level ground."""
    if slopes_deg is None:
        return None
    if not slopes_deg:
        raise ValueError("slopes_deg must name at least one slope [deg]")
    if isinstance(strides, bool) or not isinstance(strides, int) or strides < 4:
        raise ValueError(f"strides must be an integer >= 4, got {strides!r}")
    return tuple(float(s) for s in slopes_deg), strides


def _run_search(
    bounds: list[tuple[float, float]], workers: int, options: dict[str, Any]
) -> np.ndarray:
    """The best vector of :func:`scipy.optimize.differential_evolution` on
    :func:`_objective`; more than one worker evaluates each generation on a pool of the
    package's one parallel helper (scipy takes any map-like callable)."""
    from scipy.optimize import differential_evolution

    def search(worker_map: Any) -> np.ndarray:
        result = differential_evolution(
            _objective,
            bounds,
            workers=worker_map,
            # Parallel evaluation needs the whole generation at once.
            updating="deferred" if workers != 1 else "immediate",
            polish=False,
            tol=0.0,
            init="sobol",
            **options,
        )
        return np.asarray(result.x)

    if workers == 1:
        return search(1)
    with make_pool(workers) as pool:
        return search(pool.map)
