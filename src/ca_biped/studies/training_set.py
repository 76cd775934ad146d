"""The classifier's training set: a plan of varied rollouts, run in parallel, with a manifest.

:func:`plan_training_set` chooses the rollouts (distinct slopes, pushes, speed classes,
seeds); :func:`make_training_set` runs them over worker processes with
:func:`ca_biped.studies.parallel.parallel_map` and writes :data:`MANIFEST_NAME` next to
the logs. ``ca-biped dataset`` (:mod:`ca_biped.cli.dataset`) is the command line for it;
:func:`ca_biped.analysis.dataset.build_phase_dataset` reads the logs afterwards.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import TYPE_CHECKING, Final, NamedTuple

import numpy as np
import orjson

from ca_biped import constants as C
from ca_biped.exceptions import CaBipedError, ConfigError
from ca_biped.studies.parallel import parallel_map, validate_workers

if TYPE_CHECKING:
    from ca_biped.run.rollout import RolloutOptions
    from ca_biped.sim.simulation import Push

# ca_biped.run.rollout and ca_biped.sim.simulation (mujoco) are imported where used: the
# ``ca-biped`` command line imports this module for its argument parser, and every command
# would pay for them at start-up.

__all__ = ["MANIFEST_NAME", "TrainingRun", "make_training_set", "plan_training_set"]

#: File written by :func:`make_training_set` next to the logs.
MANIFEST_NAME: Final = "training_set.json"
#: Rollouts shorter than this are never pushed (no room for a push and its recovery) [s].
_MIN_PUSHED_DURATION_S: Final = 4.0


class TrainingRun(NamedTuple):
    """Outcome of one rollout of a training set."""

    path: str
    seed: int
    slope_deg: float  # [deg]
    push: dict[str, float] | None  # force_n [N], start_s [s], duration_s [s]
    speed_class: str
    duration_s: float  # simulated time actually run (shorter than planned after a fall) [s]
    termination: str
    strides: int
    reason: str


# ----------------------------------------------------------------------------- the plan


def _log_name(
    index: int, seed: int, slope: float, speed: str, duration: float, push: Push | None
) -> str:
    name = f"train{index:03d}_seed{seed}_{slope:+.2f}deg_{speed}_{duration:g}s"
    if push is not None:
        name += f"_push{push.force_n:+.0f}N-at{push.start_s:.2f}s"
    return name + ".mcap"


def _check_plan_arguments(
    count: int,
    seed: int,
    max_slope_deg: float,
    push_force_range_n: tuple[float, float],
    speed_classes: Sequence[str],
) -> tuple[float, float]:
    """Raise ConfigError for out-of-range arguments; return the push force range [N]."""
    from ca_biped.control.reference import SPEED_CLASSES

    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ConfigError(f"count must be an integer >= 1, got {count!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed must be an integer >= 0, got {seed!r}")
    if not (math.isfinite(max_slope_deg) and 0.0 <= max_slope_deg <= C.MAX_ABS_SLOPE_DEG):
        raise ConfigError(
            f"max_slope_deg = {max_slope_deg!r} is out of range; valid: 0 to "
            f"{C.MAX_ABS_SLOPE_DEG} deg"
        )
    low, high = (float(f) for f in push_force_range_n)
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 <= low <= high):
        raise ConfigError(
            f"push_force_range_n = {push_force_range_n!r} is invalid; valid: 0 <= low <= high [N]"
        )
    if not speed_classes:
        raise ConfigError(f"speed_classes is empty; valid: some of {', '.join(SPEED_CLASSES)}")
    for speed in speed_classes:
        if speed not in SPEED_CLASSES:
            raise ConfigError(
                f"speed class {speed!r} is unknown; valid: {', '.join(SPEED_CLASSES)}"
            )
    return low, high


def plan_training_set(
    out_dir: str | Path,
    count: int = 12,
    *,
    duration_s: float = 20.0,
    seed: int = 0,
    max_slope_deg: float = 4.0,
    push_force_range_n: tuple[float, float] = (50.0, 100.0),
    push_duration_s: float = 0.2,
    speed_classes: Sequence[str] = ("Free",),
    log_rate_hz: float = 100.0,
    overwrite: bool = False,
    init_noise: float = 0.0,
    noise: float = 0.0,
) -> list[RolloutOptions]:
    """The rollouts of a varied training set.

    Every rollout gets its own slope [deg]: the range ``[-max_slope_deg, max_slope_deg]``
    is cut into ``count`` equal strata and each rollout draws one point from its own
    stratum (the strata shuffled). Distinct slopes matter: the controller's start is
    deterministic, so two rollouts on the same slope repeat each other exactly until a
    push, and held out against each other they would inflate the test scores. With
    ``init_noise`` or ``noise`` > 0 (scales of :mod:`ca_biped.control.noise`) each seed also
    draws its own start or sensor and motor noise, which varies every rollout further. Every
    other rollout (in shuffled order) is pushed once on the trunk for
    ``push_duration_s`` [s], forward or backward with a magnitude drawn from
    ``push_force_range_n`` [N], at a time drawn from the middle half of the rollout
    (rollouts shorter than 4 s are not pushed). Speed classes are used in turn. The
    controller seeds are ``seed + index``.

    Raises:
        ConfigError: Out-of-range arguments.
    """
    from ca_biped.run.rollout import RolloutOptions
    from ca_biped.sim.simulation import Push

    low, high = _check_plan_arguments(count, seed, max_slope_deg, push_force_range_n, speed_classes)
    folder = Path(out_dir)
    rng = np.random.default_rng([seed, count])
    strata = rng.permutation(count)
    pushed = np.zeros(count, dtype=bool)
    pushed[rng.permutation(count)[1::2]] = True
    plan = []
    for i in range(count):
        u = (strata[i] + rng.uniform()) / count
        slope = round(-max_slope_deg + 2.0 * max_slope_deg * u, 2)
        push = None
        # Both draws happen for every rollout, so the plan's random stream (and with it
        # every later rollout) does not depend on which rollouts are pushed.
        force = rng.uniform(low, high) * rng.choice([-1.0, 1.0])
        start = rng.uniform(0.25, 0.75) * duration_s
        if pushed[i] and duration_s >= _MIN_PUSHED_DURATION_S and high > 0.0:
            push = Push(round(float(force), 1), round(float(start), 2), push_duration_s)
        speed = speed_classes[i % len(speed_classes)]
        plan.append(
            RolloutOptions(
                duration_s=duration_s,
                seed=seed + i,
                slope_deg=slope,
                push=push,
                speed_class=speed,
                log_rate_hz=log_rate_hz,
                log_path=folder / _log_name(i, seed + i, slope, speed, duration_s, push),
                overwrite=overwrite,
                init_noise=init_noise,
                noise=noise,
            )
        )
    return plan


# ----------------------------------------------------------------------------- running it


class _Attempt(NamedTuple):
    """What one worker sends back: the outcome, or why the rollout raised."""

    path: str
    run: TrainingRun | None
    error: str | None  # "<log path>: <exception type>: <message>"


def _run_planned(options: RolloutOptions) -> TrainingRun:
    """Run one planned rollout."""
    from ca_biped.run.rollout import run_rollout

    result = run_rollout(options)
    described = options.to_dict()
    return TrainingRun(
        path=str(options.log_path),
        seed=int(options.seed),
        slope_deg=float(options.slope_deg),
        push=described["push"],
        speed_class=options.speed_class,
        duration_s=float(result.duration_s),
        termination=result.termination,
        strides=int(result.strides),
        reason=result.reason,
    )


def _attempt(options: RolloutOptions) -> _Attempt:
    """Run one planned rollout in a worker; an exception becomes a message, so that one
    failed rollout neither stops the others nor hides their failures."""
    try:
        return _Attempt(str(options.log_path), _run_planned(options), None)
    except Exception as exc:
        message = f"{options.log_path}: {type(exc).__name__}: {exc}"
        return _Attempt(str(options.log_path), None, message)


def _check_plan(plan: Sequence[RolloutOptions]) -> None:
    """Raise before any rollout starts if a log path is missing or would be overwritten."""
    if not plan:
        raise ConfigError("the training-set plan is empty")
    for options in plan:
        if options.log_path is None:
            raise ConfigError(f"planned rollout {options} has no log path")
        if options.log_path.exists() and not options.overwrite:
            raise FileExistsError(
                f"log {options.log_path} already exists (overwrite it with --force)"
            )
        options.log_path.parent.mkdir(parents=True, exist_ok=True)


def _write_manifest(target: Path, done: list[TrainingRun], failures: list[str]) -> None:
    target.write_bytes(
        orjson.dumps(
            {
                "rollouts": [r._asdict() for r in done],
                "failed": failures,
                "command": "ca-biped dataset",
            },
            option=orjson.OPT_INDENT_2,
        )
    )


def make_training_set(
    plan: Sequence[RolloutOptions],
    *,
    workers: int = 2,
    progress: Callable[[TrainingRun], None] | None = None,
    manifest: str | Path | None = None,
    executor: Executor | None = None,
) -> list[TrainingRun]:
    """Run the planned rollouts over ``workers`` processes and write a JSON manifest.

    Args:
        plan: Rollouts with log paths (e.g. from :func:`plan_training_set`).
        workers: Worker processes, >= 1 (see :mod:`ca_biped.studies.parallel`).
        progress: Called with each finished rollout, in completion order.
        manifest: JSON file listing the rollouts and outcomes; default
            :data:`MANIFEST_NAME` in the folder of the first log.
        executor: Run on this executor instead of a new pool (it is not shut down).

    Returns:
        The outcomes, in plan order. Falls are outcomes, not errors.

    Raises:
        ConfigError: ``workers`` out of range, an empty plan or a rollout without a log.
        FileExistsError: A planned log exists and its options do not allow overwriting
            (checked before any rollout starts).
        CaBipedError: A rollout raised (the others still finish; every failure is named),
            or a worker process died.
    """
    workers = validate_workers(workers)
    _check_plan(plan)
    finished: dict[str, _Attempt] = {}

    def collect(done: int, total: int, attempt: _Attempt) -> None:
        finished[attempt.path] = attempt
        if progress is not None and attempt.run is not None:
            progress(attempt.run)

    broken = None
    try:
        parallel_map(_attempt, list(plan), workers, progress=collect, executor=executor)
    except BrokenProcessPool as exc:  # a worker died (killed, out of memory, ...)
        broken = f"a worker process died ({exc}); {len(finished)} of {len(plan)} rollouts ended"
    attempts = [finished[str(o.log_path)] for o in plan if str(o.log_path) in finished]
    done = [a.run for a in attempts if a.run is not None]
    failures = [a.error for a in attempts if a.error is not None]
    assert plan[0].log_path is not None  # checked by _check_plan
    target = Path(manifest) if manifest is not None else plan[0].log_path.parent / MANIFEST_NAME
    _write_manifest(target, done, failures if broken is None else [*failures, broken])
    if broken is not None:
        raise CaBipedError("; ".join([broken, *failures]))
    if failures:
        raise CaBipedError(f"{len(failures)} rollout(s) failed: " + "; ".join(failures))
    return done
