"""Sweeps over terrain slopes and body variants: does it walk, and how stable is it?

Each slope or variant is one task (:func:`~ca_biped.studies.walks.walk_strides`, then
:func:`~ca_biped.studies.gait_floquet.analyse_gait` where it walks), run in parallel by
:func:`~ca_biped.studies.parallel.parallel_map`, one process per task.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import NamedTuple

from ca_biped import constants as C
from ca_biped.analysis.floquet import DEFAULT_EPS_VALUES
from ca_biped.control.config import ControllerConfig
from ca_biped.exceptions import ConfigError, ModelError, SectionNotReachedError
from ca_biped.sim.model import ModelVariant
from ca_biped.studies.gait_floquet import GaitStability, analyse_gait
from ca_biped.studies.parallel import parallel_map, validate_workers
from ca_biped.studies.progress import Progress, progress_lines
from ca_biped.studies.walker import WalkerSpec
from ca_biped.studies.walks import WalkResult, walk_strides

__all__ = [
    "RobustnessResult",
    "SlopeResult",
    "parameter_variants",
    "sweep_parameters",
    "sweep_slopes",
]


class SlopeResult(NamedTuple):
    """One slope of :func:`sweep_slopes`.

    Attributes:
        slope_deg: Terrain slope [deg], uphill positive.
        walk: The walk from the initial state (None if the model did not build).
        stability: Fixed point and multipliers (None where it does not walk, or when
            skipped or failed; then ``error`` says why).
        error: Why there is no walk or no stability result, else None.
    """

    slope_deg: float
    walk: WalkResult | None
    stability: GaitStability | None
    error: str | None


class RobustnessResult(NamedTuple):
    """One model variant of :func:`sweep_parameters`.

    Attributes:
        name: E.g. ``"mass hat +10%"``.
        variant: The model variant.
        walk: The walk from the initial state.
        stability: Fixed point and multipliers (None where it does not walk or failed).
        error: Why a result is missing, else None.
    """

    name: str
    variant: ModelVariant
    walk: WalkResult | None
    stability: GaitStability | None
    error: str | None


class _StabilityTask(NamedTuple):
    spec: WalkerSpec
    strides: int
    eps_values: tuple[float, ...]
    floquet: bool
    settle_strides: int
    tol: float
    max_iter: int


def _walk_and_analyse(task: _StabilityTask) -> tuple[WalkResult, GaitStability | None, str | None]:
    walk = walk_strides(task.spec, task.strides)
    if not walk.walked:
        return walk, None, f"does not walk {task.strides} strides: {walk.reason}"
    if not task.floquet:
        return walk, None, None
    try:
        stab = analyse_gait(
            task.spec,
            eps_values=task.eps_values,
            settle_strides=task.settle_strides,
            tol=task.tol,
            max_iter=task.max_iter,
        )
    except SectionNotReachedError as exc:
        return walk, None, f"no multipliers: {exc}"
    return walk, stab, None


def _describe_outcome(walk: WalkResult | None, stab: GaitStability | None, err: str | None) -> str:
    if walk is None:
        return f"error: {err}"
    text = f"walks {walk.strides} strides" if walk.walked else f"falls: {walk.reason}"
    if stab is not None:
        text += (
            f", max|lambda| {stab.floquet.report.results[0].max_abs:.3f} (switch-consistent "
            f"{stab.floquet.consistent[0].max_abs:.3f})"
        )
    elif walk.walked and err is not None:
        text += f", {err}"
    return text


def _describe_slope(r: SlopeResult) -> str:
    return f"slope {r.slope_deg:+g} deg: {_describe_outcome(r.walk, r.stability, r.error)}"


def _describe_variant(r: RobustnessResult) -> str:
    return f"{r.name}: {_describe_outcome(r.walk, r.stability, r.error)}"


def _run_slope_task(task: _StabilityTask) -> SlopeResult:
    slope = task.spec.variant.slope_deg
    try:
        walk, stab, err = _walk_and_analyse(task)
    except ModelError as exc:
        return SlopeResult(slope, None, None, str(exc))
    return SlopeResult(slope, walk, stab, err)


def sweep_slopes(
    slopes_deg: Iterable[float] = range(-8, 9),
    *,
    controller: ControllerConfig | None = None,
    strides: int = 30,
    floquet: bool = True,
    eps_values: Sequence[float] = DEFAULT_EPS_VALUES,
    settle_strides: int = 20,
    tol: float = 1e-6,
    max_iter: int = 60,
    workers: int = 1,
    progress: Progress | None = None,
) -> list[SlopeResult]:
    """Walk ``strides`` strides on each slope [deg] (starting on it) and, where it walks,
    find the largest Floquet multiplier. Slopes run in parallel, one process each.

    A slope the model rejects (outside +-:data:`~ca_biped.constants.MAX_ABS_SLOPE_DEG`)
    is reported with its :class:`~ca_biped.exceptions.ModelError` message in ``error``.
    """
    validate_workers(workers)
    tasks = []
    bad: dict[int, SlopeResult] = {}
    for k, s in enumerate(slopes_deg):
        try:
            spec = WalkerSpec(ModelVariant(slope_deg=float(s)), controller)
        except ModelError as exc:
            bad[k] = SlopeResult(float(s), None, None, str(exc))
            continue
        tasks.append(
            _StabilityTask(spec, strides, tuple(eps_values), floquet, settle_strides, tol, max_iter)
        )
    hook = progress_lines(progress, _describe_slope)
    done = iter(parallel_map(_run_slope_task, tasks, workers, progress=hook))
    return [bad[k] if k in bad else next(done) for k in range(len(tasks) + len(bad))]


def parameter_variants(delta: float = 0.1) -> list[tuple[str, ModelVariant]]:
    """Segment masses (each, and all together) and lengths (thigh, shank) scaled by
    ``1 +- delta``, on flat ground."""
    if not (isinstance(delta, (int, float)) and 0.0 < delta <= 0.5):
        raise ConfigError(f"delta must be a fraction in (0, 0.5], got {delta!r}")
    out: list[tuple[str, ModelVariant]] = []
    pct = round(100 * delta)
    segments = ("hat", *C.SEGMENT_BODIES)
    for sign in (1, -1):
        s = 1.0 + sign * delta
        tag = f"{'+' if sign > 0 else '-'}{pct}%"
        for seg in segments:
            out.append((f"mass {seg} {tag}", ModelVariant(mass_scale={seg: s})))
        out.append((f"mass all {tag}", ModelVariant(mass_scale=dict.fromkeys(segments, s))))
        for seg in ("thigh", "shank"):
            out.append((f"length {seg} {tag}", ModelVariant(length_scale={seg: s})))
    return out


def _run_variant_task(item: tuple[str, _StabilityTask]) -> RobustnessResult:
    name, task = item
    try:
        walk, stab, err = _walk_and_analyse(task)
    except ModelError as exc:
        return RobustnessResult(name, task.spec.variant, None, None, str(exc))
    return RobustnessResult(name, task.spec.variant, walk, stab, err)


def sweep_parameters(
    variants: Sequence[tuple[str, ModelVariant]] | None = None,
    *,
    controller: ControllerConfig | None = None,
    strides: int = 30,
    floquet: bool = True,
    eps_values: Sequence[float] = DEFAULT_EPS_VALUES,
    settle_strides: int = 20,
    tol: float = 1e-6,
    max_iter: int = 60,
    workers: int = 1,
    progress: Progress | None = None,
) -> list[RobustnessResult]:
    """Walk and analyse each model variant (default :func:`parameter_variants`), in
    parallel."""
    validate_workers(workers)
    items = parameter_variants() if variants is None else list(variants)
    tasks = [
        (
            name,
            _StabilityTask(
                WalkerSpec(v, controller),
                strides,
                tuple(eps_values),
                floquet,
                settle_strides,
                tol,
                max_iter,
            ),
        )
        for name, v in items
    ]
    hook = progress_lines(progress, _describe_variant)
    return parallel_map(_run_variant_task, tasks, workers, progress=hook)
