"""Floquet multipliers of the walker's return map, and the settled gait they describe.

A Jacobian of the stride map (:class:`~ca_biped.studies.stride_map.StrideMap`) costs
``2 n`` strides per perturbation size, each about one second of simulated walking; they
are evaluated in parallel by :func:`~ca_biped.studies.stride_map.evaluate_points`. The
Floquet code path is :func:`ca_biped.analysis.floquet.floquet_analysis` unchanged: it is
run once with a recording map to learn which states it needs, those are evaluated in
parallel, and it is run again on the cached results.

Plain and switch-consistent estimates
-------------------------------------
A perturbed stride with the same discrete course as the base stride (the same CA events
at the same ticks, contacts switched at the same physics steps; see
:class:`~ca_biped.studies.stride_map.StrideOutcome`) lies on the same smooth piece of the
map; one with a different course straddles a switch, and its difference quotient
measures a jump (it grows like 1/eps). :func:`gait_floquet` reports both the plain central
differences and a *switch-consistent* Jacobian that, column by column, uses only strides
with the base's course (central, else one-sided, else the perturbation divided by 10
until one side qualifies): the Jacobian of the smooth piece containing the point.

Measured with the shipped default controller on flat ground (20 settling strides): the
return map converges (``||P(x) - x|| < 1e-6``) in 11 strides; at the fixed point the
switch-consistent max |lambda| is 0.25, 0.23 and 0.25 for eps = 1e-4, 3e-4 and 1e-3,
while plain central differences give 2.4, 1.5 and 3.8 (5, 8 and 11 of the 17 columns
straddle a switch). ``tests/test_gait_floquet.py`` asserts max |lambda| < 1 and
``tests/test_stride_map.py`` the convergence.

References: Hurmuzlu & Moskowitz (1986), Biol. Cybern. 54:1-11; McGeer (1990), Int. J.
Robot. Res. 9(2):62-82; Garcia, Chatterjee, Ruina & Coleman (1998), J. Biomech. Eng.
120:281-288; Dingwell & Kang (2007), J. Biomech. Eng. 129:586-593 (Floquet multipliers
of noisy strides by least squares, :func:`empirical_floquet`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Final, NamedTuple, TypeGuard

import numpy as np
import numpy.typing as npt

from ca_biped.analysis.floquet import (
    DEFAULT_EPS_VALUES,
    FixedPointResult,
    FloquetReport,
    FloquetResult,
    floquet_analysis,
    floquet_multipliers,
)
from ca_biped.exceptions import ConfigError, NotEnoughDataError, SectionNotReachedError
from ca_biped.studies.parallel import validate_workers
from ca_biped.studies.sections import SECTION_LABELS
from ca_biped.studies.stride_map import StrideMap, StrideOutcome, evaluate_points, iterate_map
from ca_biped.studies.walker import WalkerSpec

__all__ = [
    "CONSISTENT_REFINEMENTS",
    "DEFAULT_EPS_VALUES",
    "FloquetEstimate",
    "GaitStability",
    "analyse_gait",
    "check_eps_values",
    "empirical_floquet",
    "gait_floquet",
]

CONSISTENT_REFINEMENTS: Final = 3
"""Times a column's perturbation is divided by 10 when both of its strides switch mode."""

Stride = StrideOutcome | SectionNotReachedError


class FloquetEstimate(NamedTuple):
    """Floquet multipliers of the return map at one point, for several sizes.

    Attributes:
        report: Central differences through :func:`ca_biped.analysis.floquet.floquet_analysis`.
        base: The map applied to the point itself.
        mode_switch_columns: Per size, the section coordinates (indices into
            :data:`SECTION_LABELS`) whose + or - perturbation changed the stride's
            discrete course. There the central difference straddles a switch: it
            measures a jump, not a slope, and grows like 1/eps.
        consistent: Per size, multipliers from a Jacobian that uses, column by column,
            only strides with the base's event sequence: central where both sides
            qualify, one-sided (O(eps)) where one does, and the perturbation divided by
            10 (up to :data:`CONSISTENT_REFINEMENTS` times) where neither does.
        unresolved_columns: Per size, columns left as central differences across a
            switch even after refinement.
        wall_s: Wall time of the strides [s].
        evaluations: Strides simulated.
    """

    report: FloquetReport
    base: StrideOutcome
    mode_switch_columns: tuple[tuple[int, ...], ...]
    consistent: tuple[FloquetResult, ...]
    unresolved_columns: tuple[tuple[int, ...], ...]
    wall_s: float
    evaluations: int


def check_eps_values(eps_values: Sequence[float]) -> tuple[float, ...]:
    """The perturbation sizes as floats, each finite and > 0 [m, rad, m/s, rad/s].

    Raises:
        ConfigError: None given, or one not a finite positive number (named).
    """
    sizes = tuple(eps_values)
    if not sizes:
        raise ConfigError("eps_values must contain at least one perturbation size, got none")
    for e in sizes:
        if isinstance(e, bool) or not isinstance(e, (int, float)):
            raise ConfigError(f"perturbation sizes must be numbers, got {e!r} in {sizes}")
        if not (math.isfinite(e) and e > 0.0):
            raise ConfigError(
                f"perturbation sizes must be finite and > 0 [m, rad, m/s, rad/s], got {e!r} "
                f"in {sizes}"
            )
    return tuple(float(e) for e in sizes)


def _ok(o: Stride, base: StrideOutcome) -> TypeGuard[StrideOutcome]:
    """Same discrete course as the base stride: CA events at the same ticks, contacts
    switched at the same physics steps."""
    return isinstance(o, StrideOutcome) and o.events == base.events and o.contacts == base.contacts


def _refine_switching_columns(
    stride_map: StrideMap,
    x: np.ndarray,
    base: StrideOutcome,
    pairs: list[list[list[Stride]]],
    steps: list[np.ndarray],
    workers: int,
) -> int:
    """Shrink, in place, the step of every column whose two strides both switch, and
    re-run them, up to :data:`CONSISTENT_REFINEMENTS` times; returns the strides run."""
    extra = 0
    for _ in range(CONSISTENT_REFINEMENTS):
        todo = [
            (s, j)
            for s in range(len(steps))
            for j in range(x.size)
            if not (_ok(pairs[s][j][0], base) or _ok(pairs[s][j][1], base))
        ]
        if not todo:
            break
        points = []
        for s, j in todo:
            steps[s][j] /= 10.0
            for sign in (1.0, -1.0):
                p = x.copy()
                p[j] += sign * steps[s][j]
                points.append(p)
        outs = evaluate_points(stride_map, points, workers)
        extra += len(points)
        for k, (s, j) in enumerate(todo):
            pairs[s][j] = [outs[2 * k], outs[2 * k + 1]]
    return extra


def _consistent_jacobian(
    x: np.ndarray, base: StrideOutcome, pairs: list[list[Stride]], steps: np.ndarray
) -> tuple[np.ndarray, tuple[int, ...]]:
    """One size's switch-free Jacobian and its unresolved columns (see
    :class:`FloquetEstimate`)."""
    n = x.size
    jac = np.empty((n, n))
    bad = []
    for j in range(n):
        h = steps[j]
        # Divide by the steps represented in floating point, as floquet does.
        up, down, width = (x[j] + h) - x[j], x[j] - (x[j] - h), (x[j] + h) - (x[j] - h)
        plus, minus = pairs[j]
        p_state = plus.section_state if _ok(plus, base) else None
        m_state = minus.section_state if _ok(minus, base) else None
        if p_state is not None and m_state is not None:
            jac[:, j] = (p_state - m_state) / width
        elif p_state is not None:
            jac[:, j] = (p_state - base.section_state) / up
        elif m_state is not None:
            jac[:, j] = (base.section_state - m_state) / down
        elif isinstance(plus, StrideOutcome) and isinstance(minus, StrideOutcome):
            # Both sides switch even at the smallest step: keep the central difference
            # and say so.
            bad.append(j)
            jac[:, j] = (plus.section_state - minus.section_state) / width
        else:
            raise SectionNotReachedError(
                f"perturbed strides of {SECTION_LABELS[j]} by +-{h:g} failed"
            )
    return jac, tuple(bad)


def _central_report(
    x: np.ndarray, sizes: tuple[float, ...], wanted: list[np.ndarray], outcomes: list[Stride]
) -> FloquetReport:
    """:func:`floquet_analysis` on the strides already run for ``wanted``."""
    cache = {p.tobytes(): o for p, o in zip(wanted, outcomes, strict=True)}

    def lookup(p: np.ndarray) -> np.ndarray:
        o = cache[p.tobytes()]
        if isinstance(o, SectionNotReachedError):
            raise SectionNotReachedError(f"a perturbed stride failed: {o}")
        return o.section_state

    return floquet_analysis(lookup, x, sizes)


def gait_floquet(
    stride_map: StrideMap,
    x_star: npt.ArrayLike,
    eps_values: Sequence[float] = DEFAULT_EPS_VALUES,
    *,
    workers: int = 1,
) -> FloquetEstimate:
    """Floquet multipliers at ``x_star`` by central differences, strides in parallel.

    Runs :func:`ca_biped.analysis.floquet.floquet_analysis` twice: first on a map that
    only records the perturbed states it asks for, then (after evaluating those states and
    ``x_star`` with :func:`evaluate_points`) on the cached results. The same strides also
    give the switch-consistent estimate (see :class:`FloquetEstimate`).

    Args:
        stride_map: The return map.
        x_star: The point to linearise at (the fixed point), shape ``(17,)``.
        eps_values: Perturbation sizes, the same for every coordinate [m, rad, m/s, rad/s].
        workers: Processes for the strides.

    Raises:
        ConfigError: A perturbation size is not finite and > 0, or none is given.
        SectionNotReachedError: The stride from ``x_star`` or a perturbed one fell (no
            multipliers are computed from a fallen stride).
    """
    sizes = check_eps_values(eps_values)
    validate_workers(workers)
    x = np.array(x_star, dtype=float)
    wanted: list[np.ndarray] = []

    def record(p: np.ndarray) -> np.ndarray:
        wanted.append(p.copy())
        return np.zeros_like(p)

    floquet_analysis(record, x, sizes)
    start = time.perf_counter()
    outcomes = evaluate_points(stride_map, [x, *wanted], workers)
    base = outcomes[0]
    if isinstance(base, SectionNotReachedError):
        raise SectionNotReachedError(f"the stride from the linearisation point failed: {base}")
    report = _central_report(x, sizes, wanted, outcomes[1:])
    # floquet_analysis asks, per size and column j, for x + eps e_j, then x - eps e_j.
    n = x.size
    pairs = [
        [list(outcomes[1 + 2 * (s * n + j) : 3 + 2 * (s * n + j)]) for j in range(n)]
        for s in range(len(sizes))
    ]
    switches = tuple(
        tuple(j for j in range(n) if not all(_ok(o, base) for o in pairs[s][j]))
        for s in range(len(sizes))
    )
    steps = [np.full(n, e) for e in sizes]
    extra = _refine_switching_columns(stride_map, x, base, pairs, steps, workers)
    consistent, unresolved = [], []
    for s, h in enumerate(steps):
        jac, bad = _consistent_jacobian(x, base, pairs[s], h)
        lam = floquet_multipliers(jac)
        top = float(np.abs(lam[0]))
        consistent.append(FloquetResult(lam, top, h, jac, top < 1.0))
        unresolved.append(bad)
    wall = time.perf_counter() - start
    return FloquetEstimate(
        report, base, switches, tuple(consistent), tuple(unresolved), wall, len(outcomes) + extra
    )


class GaitStability(NamedTuple):
    """Fixed point and Floquet multipliers of a walker's gait (:func:`analyse_gait`).

    Attributes:
        fixed_point: The settling iteration on the return map.
        iterates: Every section state the iteration visited, ``(k, 17)``.
        floquet: The multipliers at ``fixed_point.x_star``.
        empirical: Least-squares multipliers of the iterates (:func:`empirical_floquet`),
            None when the iteration converged (the iterates then carry no spread) or was
            too short.
        eps_values: The perturbation sizes [m, rad, m/s, rad/s].
        workers: Processes used for the Jacobians.
        iteration_error: Why the settling iteration stopped early (a stride of the
            iterated map fell), else None.
    """

    fixed_point: FixedPointResult
    iterates: np.ndarray
    floquet: FloquetEstimate
    empirical: np.ndarray | None
    eps_values: tuple[float, ...]
    workers: int
    iteration_error: str | None = None

    @property
    def max_abs(self) -> float:
        """Largest switch-consistent multiplier magnitude, median over perturbation sizes.

        Where no perturbed stride switches, this is the central-difference value.
        """
        return float(np.median([r.max_abs for r in self.floquet.consistent]))

    @property
    def is_stable(self) -> bool:
        """Orbitally stable: a converged fixed point, and at every perturbation size all
        switch-consistent multipliers inside the unit circle with no column unresolved."""
        est = self.floquet
        return bool(
            self.fixed_point.converged
            and all(r.is_stable for r in est.consistent)
            and not any(est.unresolved_columns)
        )

    @property
    def map_evaluations(self) -> int:
        """Strides simulated for the fixed point and the Jacobians (settling excluded)."""
        return self.fixed_point.map_evaluations + self.floquet.evaluations


def analyse_gait(
    spec: WalkerSpec | None = None,
    *,
    eps_values: Sequence[float] = DEFAULT_EPS_VALUES,
    workers: int = 1,
    settle_strides: int = 20,
    tol: float = 1e-6,
    max_iter: int = 60,
    stride_map: StrideMap | None = None,
) -> GaitStability:
    """Settle, find the fixed point of the return map and its Floquet multipliers.

    Multipliers are computed also when the iteration did not converge, at the iterate
    closest to its successor; they then describe the map's linearisation there, not a
    periodic gait, and ``is_stable`` is False. A stride of the iteration that falls ends
    the iteration (``iteration_error``); a perturbed stride that falls raises.

    Args:
        spec: The walker (ignored when ``stride_map`` is given).
        eps_values: Perturbation sizes for the Jacobians [m, rad, m/s, rad/s].
        workers: Processes for the Jacobians.
        settle_strides: Strides walked before the first section.
        tol: Fixed-point tolerance on ``||P(x) - x||_2``.
        max_iter: Map applications for the fixed point at most.
        stride_map: Reuse an existing map (and its template).

    Raises:
        ConfigError: Bad perturbation sizes (checked before any stride is run), tol,
            max_iter or workers.
        SectionNotReachedError: The walker fell while settling, iterating or in a
            perturbed stride.
        ModelError: The spec does not build (e.g. a slope outside the valid range).
    """
    sizes = check_eps_values(eps_values)
    validate_workers(workers)
    smap = stride_map if stride_map is not None else StrideMap(spec, settle_strides=settle_strides)
    fp, iterates, stopped = iterate_map(smap, None, tol, max_iter, keep_going=True)
    estimate = gait_floquet(smap, fp.x_star, sizes, workers=workers)
    empirical = None
    if not fp.converged and len(iterates) >= iterates.shape[1] + 2:
        empirical = empirical_floquet(iterates)
    return GaitStability(fp, iterates, estimate, empirical, sizes, workers, stopped)


def empirical_floquet(section_states: npt.ArrayLike) -> np.ndarray:
    """Floquet multipliers of a sequence of stride states by least squares.

    Fits ``S_{k+1} - S_mean = J (S_k - S_mean)`` over consecutive section states and
    returns the eigenvalues of ``J`` by decreasing magnitude. This is the estimator used
    for human walking, where strides never repeat exactly (Hurmuzlu & Basdogan 1994;
    Dingwell & Kang 2007); here it complements the finite-difference multipliers when the
    walker wanders around, rather than on, a fixed point. Coordinates are scaled to unit
    variance first so that m and rad/s weigh alike (eigenvalues are unchanged by scaling).

    Args:
        section_states: ``(k, n)`` section states of ``k`` consecutive strides.

    Raises:
        NotEnoughDataError: Fewer than ``n + 2`` strides (the fit would be underdetermined).
    """
    s = np.asarray(section_states, dtype=float)
    if s.ndim != 2 or s.shape[0] < s.shape[1] + 2:
        raise NotEnoughDataError(
            f"need a (k, n) array with k >= n + 2 strides, got shape {s.shape}"
        )
    centred = s - s.mean(axis=0)
    scale = centred.std(axis=0)
    scale[scale == 0.0] = 1.0
    z = centred / scale
    a, b = z[:-1], z[1:]
    # b = a J^T in the least-squares sense.
    jt = np.linalg.lstsq(a, b, rcond=None)[0]
    return floquet_multipliers(jt.T)
