"""Push recovery: the largest horizontal trunk push survived at each point of the stride.

The walker settles for some strides; every trial restores that left heel strike (physics
state, controller snapshot, PD gains), pushes at a fraction of the mean stride time after
it, and survives if a given number of left strides follow the push without a fall. Every
walk runs through the one stepping loop with the one fall check; strides are counted at
the section's left heel strike (:func:`~ca_biped.studies.sections.is_left_heel_strike`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Final, NamedTuple

import numpy as np

from ca_biped import constants as C
from ca_biped.control.interface import GaitController
from ca_biped.control.walking import CAWalkingController, ControllerSnapshot
from ca_biped.exceptions import ConfigError, SectionNotReachedError
from ca_biped.run.loop import BaseObserver, LoopOutcome, run_loop
from ca_biped.sim.simulation import Push, Simulation
from ca_biped.studies.parallel import parallel_map, validate_workers
from ca_biped.studies.progress import Progress, progress_lines
from ca_biped.studies.resume import ResumedController, StopRun
from ca_biped.studies.sections import is_left_heel_strike
from ca_biped.studies.walker import WalkerSpec, check_int, check_positive

__all__ = [
    "DEFAULT_PUSH_PHASES",
    "PushThreshold",
    "push_recovery_basin",
    "push_threshold",
    "survives_push",
]

DEFAULT_PUSH_PHASES: Final[tuple[float, ...]] = tuple(k / 8 for k in range(8))
"""Push onsets as fractions of the left leg's gait cycle after its heel strike."""

# A walk that needs more than this many controller periods per stride has stalled.
_STALL_PERIODS_PER_STRIDE: Final = 2.5


class PushThreshold(NamedTuple):
    """Largest push survived at one point of the gait cycle, in one direction.

    Attributes:
        phase: Push onset as a fraction of the left stride after its heel strike.
        direction: +1 forward, -1 backward.
        max_force_n: Largest force magnitude survived (bisection's lower bracket) [N];
            nan if the walker did not even survive without a push.
        impulse_ns: ``max_force_n * duration`` [N*s].
        upper_n: Smallest force magnitude seen to fail [N] (inf if none did).
        saturated: The upper search bound itself was survived.
        trials: Rollouts run.
    """

    phase: float
    direction: int
    max_force_n: float
    impulse_ns: float
    upper_n: float
    saturated: bool
    trials: int


class _Settled(NamedTuple):
    sim: Simulation
    ctrl: CAWalkingController
    state: np.ndarray
    snapshot: ControllerSnapshot
    biasprm: np.ndarray
    time_s: float
    stride_s: float


class _HeelStrikes(BaseObserver):
    """Times the left heel strikes after ``after_s`` [s]; stops the run at the first tick
    past ``limit_s`` [s] (setting ``stalled``), else at the ``target``-th strike."""

    def __init__(self, target: int, after_s: float, limit_s: float) -> None:
        self.times: list[float] = []
        self.stalled = False
        self._target = target
        self._after_s = after_s
        self.limit_s = limit_s

    def on_control(
        self, sim: Simulation, controller: GaitController, transitions: list[Any]
    ) -> None:
        t = sim.time_s
        for tr in transitions:
            if is_left_heel_strike(tr) and t > self._after_s:
                self.times.append(t)
        if t > self.limit_s:
            self.stalled = True
            raise StopRun
        if len(self.times) >= self._target:
            raise StopRun


def _walk_strides(
    sim: Simulation, ctrl: CAWalkingController, counter: _HeelStrikes
) -> LoopOutcome | None:
    """Walk from a tick the controller has acted on until ``counter`` stops the run
    (None) or the walker falls or diverges (the loop's outcome)."""
    # The budget only backs up the counter's stall check (one tick past the limit).
    dt = sim.timestep_s
    budget = max(1, math.ceil((counter.limit_s - sim.time_s) / dt)) + 2 * ctrl.control_period_steps
    try:
        return run_loop(sim, ResumedController(ctrl), observers=(counter,), steps=budget)
    except StopRun:
        return None


def _settle_for_pushes(spec: WalkerSpec, settle_strides: int) -> _Settled:
    sim, ctrl = spec.build()
    ctrl.reset(sim, spec.rng())
    ctrl.pop_transitions()
    limit = _STALL_PERIODS_PER_STRIDE * ctrl.config.period_s * (settle_strides + 1)
    counter = _HeelStrikes(settle_strides, -math.inf, limit)
    outcome = _walk_strides(sim, ctrl, counter)
    if outcome is not None and outcome.termination == "diverged":
        raise SectionNotReachedError(f"the simulation diverged before the push: {outcome.reason}")
    if outcome is not None and outcome.fell:
        raise SectionNotReachedError(f"the walker fell before the push: {outcome.reason}")
    if outcome is not None or counter.stalled:
        raise SectionNotReachedError(
            f"only {len(counter.times)} strides in {sim.time_s:.1f} s before the push"
        )
    times = counter.times
    recent = np.diff(times[-4:]) if len(times) >= 2 else np.array([ctrl.config.period_s])
    return _Settled(
        sim,
        ctrl,
        sim.get_state(),
        ctrl.snapshot(),
        sim.model.actuator_biasprm.copy(),
        sim.time_s,
        float(np.mean(recent)),
    )


def _push_trial(
    st: _Settled, force_n: float, phase: float, duration_s: float, recovery_strides: int
) -> bool:
    """Restore the settled heel strike, push at ``phase`` of the stride, recover?"""
    sim, ctrl = st.sim, st.ctrl
    sim.model.actuator_biasprm[:] = st.biasprm
    sim.set_state(st.state)
    ctrl.restore(st.snapshot)
    start = st.time_s + phase * st.stride_s
    sim.set_push(Push(force_n, start, duration_s) if force_n != 0.0 else None)
    end = start + duration_s
    limit = end + _STALL_PERIODS_PER_STRIDE * ctrl.config.period_s * (recovery_strides + 1)
    counter = _HeelStrikes(recovery_strides, end, limit)
    try:
        outcome = _walk_strides(sim, ctrl, counter)
    finally:
        sim.set_push(None)
    return outcome is None and not counter.stalled


class _PushTask(NamedTuple):
    spec: WalkerSpec
    phase: float
    direction: int
    max_force_n: float
    iterations: int
    duration_s: float
    settle_strides: int
    recovery_strides: int


def _run_push_task(task: _PushTask) -> PushThreshold:
    st = _settle_for_pushes(task.spec, task.settle_strides)

    def ok(force: float) -> bool:
        return _push_trial(
            st, task.direction * force, task.phase, task.duration_s, task.recovery_strides
        )

    trials = 1
    if not ok(0.0):
        return PushThreshold(task.phase, task.direction, math.nan, math.nan, 0.0, False, trials)
    trials += 1
    if ok(task.max_force_n):
        f = task.max_force_n
        return PushThreshold(
            task.phase, task.direction, f, f * task.duration_s, math.inf, True, trials
        )
    lo, hi = 0.0, task.max_force_n
    for _ in range(task.iterations):
        mid = 0.5 * (lo + hi)
        trials += 1
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return PushThreshold(task.phase, task.direction, lo, lo * task.duration_s, hi, False, trials)


def _push_task(
    spec: WalkerSpec | None,
    phase: float,
    direction: int,
    max_force_n: float,
    iterations: int,
    duration_s: float,
    settle_strides: int,
    recovery_strides: int,
) -> _PushTask:
    """A checked task (the checks name the argument and its valid range)."""
    if not (isinstance(phase, (int, float)) and 0.0 <= phase < 1.0):
        raise ConfigError(f"push phase must be a fraction of the stride in [0, 1), got {phase!r}")
    if direction not in (1, -1):
        raise ConfigError(
            f"push direction must be +1 (forward) or -1 (backward), got {direction!r}"
        )
    max_force_n = check_positive("max_force_n", max_force_n, "N")
    if max_force_n > C.MAX_ABS_PUSH_N:
        raise ConfigError(f"max_force_n must be <= {C.MAX_ABS_PUSH_N} N, got {max_force_n!r}")
    check_int("iterations", iterations, 0)
    duration_s = check_positive("duration_s", duration_s, "s")
    check_int("settle_strides", settle_strides)
    check_int("recovery_strides", recovery_strides)
    return _PushTask(
        spec if spec is not None else WalkerSpec(),
        float(phase),
        int(direction),
        max_force_n,
        iterations,
        duration_s,
        settle_strides,
        recovery_strides,
    )


def push_threshold(
    spec: WalkerSpec | None = None,
    phase: float = 0.0,
    direction: int = 1,
    *,
    max_force_n: float = 1000.0,
    iterations: int = 8,
    duration_s: float = 0.2,
    settle_strides: int = 10,
    recovery_strides: int = 5,
) -> PushThreshold:
    """Largest horizontal trunk push survived at one phase, by bisection on the force.

    The walker settles for ``settle_strides`` strides; every trial restores that left
    heel strike, pushes at ``phase`` of the mean stride time after it for ``duration_s``,
    and survives if ``recovery_strides`` left strides follow the push without a fall.
    Survival need not be monotonic in the force; bisection reports one boundary.

    Raises:
        ConfigError: Bad phase (outside [0, 1)), direction (not +-1), force bound,
            iterations or duration.
        SectionNotReachedError: The walker fell while settling.
    """
    task = _push_task(
        spec,
        phase,
        direction,
        max_force_n,
        iterations,
        duration_s,
        settle_strides,
        recovery_strides,
    )
    return _run_push_task(task)


def _describe_push(p: PushThreshold) -> str:
    side = "forward" if p.direction > 0 else "backward"
    return f"push {side} at {100 * p.phase:g} %: survives {p.max_force_n:.0f} N"


def push_recovery_basin(
    spec: WalkerSpec | None = None,
    *,
    phases: Sequence[float] = DEFAULT_PUSH_PHASES,
    directions: Sequence[int] = (1, -1),
    max_force_n: float = 1000.0,
    iterations: int = 8,
    duration_s: float = 0.2,
    settle_strides: int = 10,
    recovery_strides: int = 5,
    workers: int = 1,
    progress: Progress | None = None,
) -> list[PushThreshold]:
    """:func:`push_threshold` at every phase and direction, in parallel.

    ``progress`` receives a line per finished (phase, direction).

    Returns:
        One :class:`PushThreshold` per (phase, direction), phases outermost.
    """
    validate_workers(workers)
    tasks = [
        _push_task(
            spec, p, d, max_force_n, iterations, duration_s, settle_strides, recovery_strides
        )
        for p in phases
        for d in directions
    ]
    if not tasks:
        raise ConfigError("push_recovery_basin needs at least one phase and one direction")
    hook = progress_lines(progress, _describe_push)
    return parallel_map(_run_push_task, tasks, workers, progress=hook)


def survives_push(
    spec: WalkerSpec | None = None,
    force_n: float = 100.0,
    phases: Sequence[float] = DEFAULT_PUSH_PHASES,
    *,
    duration_s: float = 0.2,
    settle_strides: int = 10,
    recovery_strides: int = 5,
) -> list[bool]:
    """Whether one push of ``force_n`` (signed, forward positive) [N] is survived at each
    phase.

    Raises:
        ConfigError: Bad phase or duration.
        ValueError: A force outside the simulation's push range.
        SectionNotReachedError: The walker fell while settling.
    """
    for p in phases:
        _push_task(spec, p, 1, 1.0, 0, duration_s, settle_strides, recovery_strides)
    Push(force_n, 0.0, duration_s)  # validates the force
    st = _settle_for_pushes(spec if spec is not None else WalkerSpec(), settle_strides)
    return [_push_trial(st, float(force_n), p, duration_s, recovery_strides) for p in phases]
