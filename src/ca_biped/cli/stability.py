"""``ca-biped stability``: Floquet analysis, slope, push and parameter sweeps, figures.

Writes into ``--out DIR``:

* ``stability.json``: every number below, with the options and controller config used
  (per perturbation size: the plain central-difference multipliers of
  :func:`ca_biped.analysis.floquet.floquet_analysis` with the columns that straddled a discrete
  switch, and the switch-consistent multipliers; see :mod:`ca_biped.studies.gait_floquet`);
* ``limit_cycles.png``: left hip angle against its velocity over the last strides, one
  curve per slope that walks;
* ``push_basin.png``: largest push survived per point of the gait cycle and direction;
* ``multipliers.png``: flat-ground Floquet multipliers in the complex plane, unit circle;
* ``convergence.png``: distance between successive section states while settling;

and prints a summary table on stdout. Progress goes to stderr.

Every option is checked before the first stride: the numbers (each error names the option,
its unit and valid range), ``--config`` (a readable file) and ``--out`` (writable; an
earlier result there is replaced only with ``--force``, what is not a regular file never).

:mod:`ca_biped.cli.main` registers it as ``Subcommand("stability", HELP, add_arguments,
run)``; :func:`add_parser` adds it to any ``argparse`` sub-parsers object. The figures are
drawn by :mod:`ca_biped.figures.stability_figures`.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple, TextIO

import numpy as np

from ca_biped.analysis.floquet import DEFAULT_EPS_VALUES, FloquetResult
from ca_biped.cli.common import (
    add_force_argument,
    add_workers_argument,
    check_input_file,
    check_output_dir,
    integer,
    number,
)
from ca_biped.constants import MAX_ABS_PUSH_N, MAX_ABS_SLOPE_DEG, MAX_PUSH_DURATION_S
from ca_biped.control.config import ControllerConfig, load_controller_config
from ca_biped.exceptions import ConfigError, SectionNotReachedError
from ca_biped.figures.stability_figures import (
    LimitCycle,
    MultiplierSet,
    PushPoint,
    plot_convergence,
    plot_limit_cycles,
    plot_multipliers,
    plot_push_basin,
)
from ca_biped.studies.gait_floquet import GaitStability, analyse_gait
from ca_biped.studies.parallel import validate_workers
from ca_biped.studies.pushes import DEFAULT_PUSH_PHASES, PushThreshold, push_recovery_basin
from ca_biped.studies.sections import SECTION_LABELS
from ca_biped.studies.stride_map import StrideMap
from ca_biped.studies.sweeps import (
    RobustnessResult,
    SlopeResult,
    parameter_variants,
    sweep_parameters,
    sweep_slopes,
)
from ca_biped.studies.walker import WalkerSpec
from ca_biped.studies.walks import WalkResult, walk_strides

__all__ = ["HELP", "add_arguments", "add_parser", "run"]

HELP = "Floquet multipliers of the gait, slope, push and parameter sweeps, with figures"

RESULTS_FILE = "stability.json"
#: The figures, in the order of the module docstring (all but the first need a result).
FIGURE_FILES = ("limit_cycles.png", "push_basin.png", "multipliers.png", "convergence.png")
#: Largest perturbation size of a Jacobian column [m, rad, m/s, rad/s]: a central
#: difference over more than this no longer measures the linearised map.
MAX_EPS = 0.1
_EPS_UNIT = "m, rad, m/s, rad/s"
#: Upper bounds of the stride and iteration counts: far beyond any useful analysis, low
#: enough that a typo does not start a run of days.
MAX_STRIDES = 1000
MAX_ITERATIONS = 1000
MAX_PUSH_ITERATIONS = 30  # bisection steps: 1000 N / 2**30 is below a micronewton
MAX_RECOVERY_STRIDES = 100
# Largest spread of max|lambda| across perturbation sizes called "agreeing" in the summary.
AGREEMENT_TOL = 0.05
_QUICK_SLOPES = (-8.0, -4.0, 0.0, 4.0, 8.0)
_QUICK_PHASES = (0.0, 0.25, 0.5, 0.75)
_QUICK_VARIANTS = ("mass all +10%", "mass all -10%", "length thigh +10%", "length thigh -10%")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the ``stability`` options to a parser."""
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="DIR",
        help="output directory (created if needed)",
    )
    add_force_argument(p, f"overwrite an earlier {RESULTS_FILE} and figures in DIR")
    add_workers_argument(p, "processes for strides and sweeps, >= 1")
    p.add_argument(
        "--quick",
        action="store_true",
        help="fewer slopes, push phases, bisection steps and variants (a couple of minutes)",
    )
    p.add_argument(
        "--slopes",
        type=number("deg", -MAX_ABS_SLOPE_DEG, MAX_ABS_SLOPE_DEG),
        nargs="+",
        metavar="DEG",
        help=f"slopes to sweep [deg], uphill positive, within +-{MAX_ABS_SLOPE_DEG:g} "
        "(default -8 to 8 in 1-deg steps)",
    )
    p.add_argument("--no-slopes", action="store_true", help="skip the slope sweep")
    p.add_argument("--no-pushes", action="store_true", help="skip the push-recovery sweep")
    p.add_argument("--no-robustness", action="store_true", help="skip the parameter sweep")
    p.add_argument(
        "--config",
        type=Path,
        metavar="FILE",
        help="controller configuration file, JSON (default: the shipped tuned one)",
    )
    p.add_argument("--no-figures", action="store_true", help="write the JSON only")
    _add_analysis_arguments(p)
    _add_push_arguments(p)


def _add_analysis_arguments(p: argparse.ArgumentParser) -> None:
    """Options of the return map, its fixed point and Jacobians, and the walks."""
    p.add_argument(
        "--eps",
        type=float,
        nargs="+",
        default=list(DEFAULT_EPS_VALUES),
        metavar="E",
        help=f"perturbation sizes of the flat-ground Jacobians [{_EPS_UNIT}], each > 0 up to "
        f"{MAX_EPS:g} (default 1e-4 3e-4 1e-3)",
    )
    p.add_argument(
        "--sweep-eps",
        type=float,
        nargs="+",
        default=[DEFAULT_EPS_VALUES[0]],
        metavar="E",
        help=f"perturbation sizes of the sweeps' Jacobians [{_EPS_UNIT}], each > 0 up to "
        f"{MAX_EPS:g} (default 1e-4)",
    )
    p.add_argument(
        "--strides",
        type=integer(1, MAX_STRIDES, "strides"),
        default=30,
        metavar="N",
        help=f"strides a walk must complete, 1 to {MAX_STRIDES} (default 30)",
    )
    p.add_argument(
        "--settle-strides",
        type=integer(1, MAX_STRIDES, "strides"),
        default=20,
        metavar="N",
        help=f"strides walked before the return map is sampled, 1 to {MAX_STRIDES} (default 20)",
    )
    p.add_argument(
        "--max-iter",
        type=integer(1, MAX_ITERATIONS, "iterations"),
        default=60,
        metavar="N",
        help=f"return-map iterations for the fixed point, 1 to {MAX_ITERATIONS} (default 60)",
    )
    p.add_argument(
        "--tol",
        type=number(f"[{_EPS_UNIT}]", 0.0, 1.0, low_open=True),
        default=1e-6,
        metavar="T",
        help=f"fixed-point tolerance on the distance of successive section states "
        f"[{_EPS_UNIT}], > 0 up to 1 (default 1e-6)",
    )


def _add_push_arguments(p: argparse.ArgumentParser) -> None:
    """Options of the push-recovery sweep."""
    p.add_argument(
        "--max-force",
        type=number("N", 0.0, MAX_ABS_PUSH_N, low_open=True),
        default=1000.0,
        metavar="N",
        help=f"upper bound of the push bisection [N], up to {MAX_ABS_PUSH_N:g} (default 1000)",
    )
    p.add_argument(
        "--push-iterations",
        type=integer(0, MAX_PUSH_ITERATIONS, "steps"),
        metavar="N",
        help=f"bisection steps per push point, 0 to {MAX_PUSH_ITERATIONS} (default 8, --quick 5)",
    )
    p.add_argument(
        "--push-duration",
        type=number("s", 0.0, MAX_PUSH_DURATION_S, low_open=True),
        default=0.2,
        metavar="S",
        help=f"push duration [s], up to {MAX_PUSH_DURATION_S:g} (default 0.2)",
    )
    p.add_argument(
        "--recovery-strides",
        type=integer(1, MAX_RECOVERY_STRIDES, "strides"),
        default=5,
        metavar="N",
        help="strides after the push that count as recovered, 1 to "
        f"{MAX_RECOVERY_STRIDES} (default 5)",
    )


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``stability`` sub-parser to an ``argparse`` sub-parsers object."""
    p: argparse.ArgumentParser = subparsers.add_parser("stability", help=HELP, description=HELP)
    add_arguments(p)
    p.set_defaults(_stability_run=run)
    return p


# ----------------------------------------------------------------------------- helpers


class _Progress:
    """Timestamped progress lines on stderr."""

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream
        self._start = time.perf_counter()

    def __call__(self, message: str) -> None:
        elapsed = time.perf_counter() - self._start
        self._stream.write(f"[stability {elapsed:6.1f} s] {message}\n")
        self._stream.flush()


def _check_args(args: argparse.Namespace) -> None:
    """What the parser does not check, before any work: the worker count, the perturbation
    sizes, the configuration file and the output folder."""
    validate_workers(args.workers, "--workers")
    eps = number(f"[{_EPS_UNIT}]", 0.0, MAX_EPS, low_open=True)
    for name in ("eps", "sweep_eps"):
        for e in getattr(args, name):
            try:
                eps(str(e))
            except argparse.ArgumentTypeError as exc:
                raise ConfigError(f"--{name.replace('_', '-')}: {exc}") from None
    if args.config is not None:
        check_input_file(args.config, "--config")
    names = [RESULTS_FILE] if args.no_figures else [RESULTS_FILE, *FIGURE_FILES]
    check_output_dir(args.out, names, force=args.force)


def _complex_list(values: np.ndarray) -> list[list[float]]:
    return [[float(v.real), float(v.imag)] for v in np.asarray(values, dtype=complex)]


def _floquet_json(result: FloquetResult) -> dict[str, Any]:
    return {
        "max_abs": result.max_abs,
        "is_stable": bool(result.is_stable),
        "eps": [float(e) for e in result.eps],
        "multipliers": _complex_list(result.multipliers),
    }


def _stability_json(g: GaitStability) -> dict[str, Any]:
    fp = g.fixed_point
    est = g.floquet
    return {
        "fixed_point": {
            "converged": bool(fp.converged),
            "residual": fp.residual,
            "iterations": fp.iterations,
            "history": [float(h) for h in fp.history],
            "x_star": dict(zip(SECTION_LABELS, (float(v) for v in fp.x_star), strict=True)),
        },
        "stride_time_s": est.base.stride_time_s,
        "stride_length_m": est.base.stride_length_m,
        "eps_values": list(g.eps_values),
        "central": [
            {
                **_floquet_json(r),
                "eps": e,
                "mode_switch_columns": [SECTION_LABELS[j] for j in cols],
            }
            for e, r, cols in zip(
                g.eps_values, est.report.results, est.mode_switch_columns, strict=True
            )
        ],
        "central_max_abs_median": est.report.max_abs,
        "central_max_abs_spread": est.report.max_abs_spread,
        "consistent": [
            {**_floquet_json(r), "unresolved_columns": [SECTION_LABELS[j] for j in cols]}
            for r, cols in zip(est.consistent, est.unresolved_columns, strict=True)
        ],
        "empirical": None if g.empirical is None else _complex_list(g.empirical),
        "map_evaluations": g.map_evaluations,
        "floquet_wall_s": est.wall_s,
        "workers": g.workers,
        "is_stable": g.is_stable,
        "iteration_error": g.iteration_error,
    }


def _walk_json(w: WalkResult | None) -> dict[str, Any] | None:
    if w is None:
        return None
    return {
        "walked": bool(w.walked),
        "strides": w.strides,
        "duration_s": w.duration_s,
        "speed_mps": None if math.isnan(w.speed_mps) else w.speed_mps,
        "reason": w.reason,
    }


def _push_json(p: PushThreshold) -> dict[str, Any]:
    def num(v: float) -> float | None:
        return None if math.isnan(v) or math.isinf(v) else v

    return {
        "phase": p.phase,
        "direction": "forward" if p.direction > 0 else "backward",
        "max_force_n": num(p.max_force_n),
        "impulse_ns": num(p.impulse_ns),
        "upper_n": num(p.upper_n),
        "saturated": p.saturated,
        "trials": p.trials,
    }


def _max_abs(g: GaitStability | None) -> tuple[float, float]:
    """(central, consistent) largest multiplier magnitude, first perturbation size."""
    if g is None:
        return math.nan, math.nan
    return g.floquet.report.results[0].max_abs, g.floquet.consistent[0].max_abs


def _fmt(v: float, spec: str = ".3f") -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


# ----------------------------------------------------------------------------- figures


def _figures(
    out: Path,
    flat: GaitStability | None,
    flat_walk: WalkResult | None,
    slopes: list[SlopeResult],
    pushes: list[PushThreshold],
    push_duration_s: float,
) -> list[Path]:
    """Draw the figures of the module docstring into ``out``; returns their paths."""
    cycles = [
        LimitCycle(
            s.slope_deg, f"{s.slope_deg:+g} deg", s.walk.hip_angle_rad, s.walk.hip_rate_radps
        )
        for s in slopes
        if s.walk is not None and s.walk.walked
    ]
    if not cycles and flat_walk is not None and flat_walk.walked:
        cycles = [LimitCycle(0.0, "0 deg", flat_walk.hip_angle_rad, flat_walk.hip_rate_radps)]
    limit_cycles, push_basin, multipliers, convergence = (out / name for name in FIGURE_FILES)
    written = [plot_limit_cycles(limit_cycles, cycles)]
    if pushes:
        points = [PushPoint(p.phase, p.direction, p.max_force_n) for p in pushes]
        written.append(plot_push_basin(push_basin, points, push_duration_s))
    if flat is not None:
        est = flat.floquet
        sets = [
            MultiplierSet(e, r.multipliers, c.multipliers)
            for e, r, c in zip(flat.eps_values, est.report.results, est.consistent, strict=True)
        ]
        written.append(plot_multipliers(multipliers, sets, flat.empirical))
        written.append(plot_convergence(convergence, flat.fixed_point.history))
    return written


# ----------------------------------------------------------------------------- summary


def _flat_summary(flat: GaitStability | None, flat_error: str | None) -> list[str]:
    lines = ["", "== Flat ground: return map at the left heel strike =="]
    if flat is None:
        return [*lines, f"no analysis: {flat_error}"]
    fp, est = flat.fixed_point, flat.floquet
    state = "converged" if fp.converged else "NOT converged"
    which = "" if fp.converged else "smallest "
    lines.append(
        f"fixed point {state}: {which}||P(x) - x|| = {fp.residual:.3g} in {fp.iterations} "
        f"iterations; stride {est.base.stride_time_s:.3f} s, {est.base.stride_length_m:.3f} m"
    )
    if flat.iteration_error:
        lines.append(flat.iteration_error)
    lines.append(f"{'eps':>8} {'central max|l|':>15} {'consistent':>11}  mode switches")
    for e, r, c, cols in zip(
        flat.eps_values, est.report.results, est.consistent, est.mode_switch_columns, strict=True
    ):
        names = ", ".join(SECTION_LABELS[j] for j in cols) or "none"
        lines.append(f"{e:8.0e} {r.max_abs:15.3f} {c.max_abs:11.3f}  {names}")
    rep = est.report
    verdict = "agree" if rep.agrees_within(AGREEMENT_TOL) else "DO NOT agree"
    lines.append(
        f"central max|l| across sizes: spread {rep.max_abs_spread:.3f} ({verdict} within "
        f"{AGREEMENT_TOL})"
    )
    tops = [c.max_abs for c in est.consistent]
    spread = max(tops) - min(tops)
    verdict = "agree" if spread <= AGREEMENT_TOL else "DO NOT agree"
    lines.append(
        f"switch-consistent max|l| across sizes: spread {spread:.3f} ({verdict} within "
        f"{AGREEMENT_TOL}); unresolved columns: {sum(len(u) for u in est.unresolved_columns)}"
    )
    lines.append(
        f"orbitally stable (converged fixed point, consistent max|l| < 1 at every size): "
        f"{flat.is_stable}"
    )
    if flat.empirical is not None:
        lines.append(
            f"least-squares multipliers of the {len(flat.iterates)} iterates: "
            f"max|l| = {abs(flat.empirical[0]):.3f}"
        )
    lines.append(
        f"one Floquet computation ({len(flat.eps_values)} sizes, {est.evaluations} strides): "
        f"{est.wall_s:.1f} s wall with {flat.workers} worker(s)"
    )
    return lines


def _slope_summary(slopes: list[SlopeResult]) -> list[str]:
    lines = [
        "",
        "== Slopes ==",
        f"{'slope':>6} {'walks':>6} {'strides':>7} "
        f"{'speed m/s':>9} {'max|l| c':>9} {'consist.':>9} {'fixed pt':>8}  note",
    ]
    for s in slopes:
        w = s.walk
        central, consistent = _max_abs(s.stability)
        settled = (
            "-" if s.stability is None else ("yes" if s.stability.fixed_point.converged else "no")
        )
        note = s.error or ""
        if s.stability is not None and s.stability.iteration_error:
            note = s.stability.iteration_error
        lines.append(
            f"{s.slope_deg:6.1f} {('yes' if w and w.walked else 'no'):>6} "
            f"{(w.strides if w else 0):7d} {_fmt(w.speed_mps if w else math.nan):>9} "
            f"{_fmt(central):>9} {_fmt(consistent):>9} {settled:>8}  {note[:60]}"
        )
    return lines


def _push_summary(pushes: list[PushThreshold], duration_s: float) -> list[str]:
    lines = ["", f"== Push recovery ({duration_s:g} s on the trunk; largest force survived, N) =="]
    lines.append(f"{'phase %':>8} {'forward':>9} {'backward':>9}")
    for ph in sorted({p.phase for p in pushes}):
        row = {p.direction: p for p in pushes if p.phase == ph}
        cells = []
        for d in (1, -1):
            p = row.get(d)
            if p is None:
                cells.append("-")
            else:
                cells.append(("" if not p.saturated else ">=") + _fmt(p.max_force_n, ".0f"))
        lines.append(f"{100 * ph:8.1f} {cells[0]:>9} {cells[1]:>9}")
    for d, name in ((1, "forward"), (-1, "backward")):
        side = [p for p in pushes if p.direction == d and not math.isnan(p.max_force_n)]
        if side:
            worst = min(side, key=lambda p: p.max_force_n)
            best = max(side, key=lambda p: p.max_force_n)
            lines.append(
                f"{name}: worst point {worst.max_force_n:.0f} N ({worst.impulse_ns:.1f} N*s) "
                f"at {100 * worst.phase:g} %, best {best.max_force_n:.0f} N "
                f"({best.impulse_ns:.1f} N*s) at {100 * best.phase:g} %"
            )
    return lines


def _robust_summary(robust: list[RobustnessResult]) -> list[str]:
    lines = [
        "",
        "== Parameter robustness ==",
        f"{'variant':>20} {'walks':>6} {'max|l| c':>9} {'consist.':>9}  note",
    ]
    for v in robust:
        central, consistent = _max_abs(v.stability)
        walks = "yes" if v.walk is not None and v.walk.walked else "no"
        lines.append(
            f"{v.name:>20} {walks:>6} {_fmt(central):>9} {_fmt(consistent):>9}  "
            f"{(v.error or (v.stability and v.stability.iteration_error) or '')[:60]}"
        )
    return lines


def _summary(study: _Study, timings: dict[str, float], push_duration_s: float) -> str:
    lines = _flat_summary(study.flat, study.flat_error)
    if study.slopes:
        lines += _slope_summary(study.slopes)
    if study.pushes:
        lines += _push_summary(study.pushes, push_duration_s)
    if study.robust:
        lines += _robust_summary(study.robust)
    lines += ["", "== Wall times [s] =="]
    lines += [f"{k}: {v:.1f}" for k, v in timings.items()]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- run


class _Study(NamedTuple):
    """Everything the command computed."""

    flat: GaitStability | None
    flat_error: str | None
    flat_walk: WalkResult
    slopes: list[SlopeResult]
    pushes: list[PushThreshold]
    robust: list[RobustnessResult]


class _Timer:
    """Wall time of each stage, by name [s]."""

    def __init__(self) -> None:
        self.timings: dict[str, float] = {}

    def time(self, name: str, start: float) -> None:
        self.timings[name] = time.perf_counter() - start


def _run_flat(
    args: argparse.Namespace, config: ControllerConfig | None, progress: _Progress, timer: _Timer
) -> tuple[GaitStability | None, str | None]:
    """Fixed point and multipliers on flat ground; a fall is a result (the error text)."""
    progress(f"flat ground: settling {args.settle_strides} strides, iterating the map")
    t0 = time.perf_counter()
    flat: GaitStability | None = None
    flat_error: str | None = None
    try:
        smap = StrideMap(WalkerSpec(controller=config), settle_strides=args.settle_strides)
        flat = analyse_gait(
            eps_values=args.eps,
            workers=args.workers,
            tol=args.tol,
            max_iter=args.max_iter,
            stride_map=smap,
        )
    except SectionNotReachedError as exc:  # a fall is a result here: reported and written
        flat_error = str(exc)
    timer.time("flat analysis", t0)
    if flat is not None:
        timer.timings["one Floquet computation"] = flat.floquet.wall_s
        progress(
            f"flat ground: max|lambda| (central) {flat.floquet.report.max_abs_values.round(3)}"
            f", fixed point converged: {flat.fixed_point.converged}"
        )
    else:
        progress(f"flat ground: no analysis ({flat_error})")
    return flat, flat_error


def _run_slopes(
    args: argparse.Namespace, config: ControllerConfig | None, progress: _Progress, timer: _Timer
) -> list[SlopeResult]:
    if args.no_slopes:
        return []
    values = (
        args.slopes
        if args.slopes is not None
        else (list(_QUICK_SLOPES) if args.quick else [float(s) for s in range(-8, 9)])
    )
    progress(f"slopes: {len(values)} slopes, {args.strides} strides each, {args.workers} workers")
    t0 = time.perf_counter()
    slopes = sweep_slopes(
        values,
        controller=config,
        strides=args.strides,
        eps_values=args.sweep_eps,
        settle_strides=args.settle_strides,
        tol=args.tol,
        max_iter=args.max_iter,
        workers=args.workers,
        progress=progress,
    )
    timer.time("slope sweep", t0)
    progress(f"slopes: {sum(1 for s in slopes if s.walk and s.walk.walked)} walk")
    return slopes


def _run_pushes(
    args: argparse.Namespace, config: ControllerConfig | None, progress: _Progress, timer: _Timer
) -> list[PushThreshold]:
    if args.no_pushes:
        return []
    quick = args.quick
    iterations = args.push_iterations if args.push_iterations is not None else (5 if quick else 8)
    phases = _QUICK_PHASES if quick else DEFAULT_PUSH_PHASES
    progress(f"pushes: {len(phases)} phases x 2 directions, {iterations} bisection steps")
    t0 = time.perf_counter()
    pushes: list[PushThreshold] = []
    try:
        pushes = push_recovery_basin(
            WalkerSpec(controller=config),
            phases=phases,
            max_force_n=args.max_force,
            iterations=iterations,
            duration_s=args.push_duration,
            recovery_strides=args.recovery_strides,
            workers=args.workers,
            progress=progress,
        )
    except SectionNotReachedError as exc:
        progress(f"pushes: skipped ({exc})")
    timer.time("push sweep", t0)
    return pushes


def _run_robustness(
    args: argparse.Namespace, config: ControllerConfig | None, progress: _Progress, timer: _Timer
) -> list[RobustnessResult]:
    if args.no_robustness:
        return []
    variants = parameter_variants()
    if args.quick:
        variants = [v for v in variants if v[0] in _QUICK_VARIANTS]
    progress(f"robustness: {len(variants)} model variants")
    t0 = time.perf_counter()
    robust = sweep_parameters(
        variants,
        controller=config,
        strides=args.strides,
        eps_values=args.sweep_eps,
        settle_strides=args.settle_strides,
        tol=args.tol,
        max_iter=args.max_iter,
        workers=args.workers,
        progress=progress,
    )
    timer.time("robustness sweep", t0)
    return robust


def _results_json(
    args: argparse.Namespace, controller: ControllerConfig, study: _Study, timer: _Timer
) -> dict[str, Any]:
    def stab(g: GaitStability | None) -> dict[str, Any] | None:
        return None if g is None else _stability_json(g)

    return {
        "section_labels": list(SECTION_LABELS),
        "options": {
            k: (str(v) if isinstance(v, Path) else v)
            for k, v in vars(args).items()
            if not k.startswith("_") and not callable(v)
        },
        "controller": controller.to_dict(),
        "flat": stab(study.flat),
        "flat_error": study.flat_error,
        "flat_walk": _walk_json(study.flat_walk),
        "slopes": [
            {
                "slope_deg": s.slope_deg,
                "walk": _walk_json(s.walk),
                "stability": stab(s.stability),
                "error": s.error,
            }
            for s in study.slopes
        ],
        "pushes": [_push_json(p) for p in study.pushes],
        "robustness": [
            {
                "name": r.name,
                "mass_scale": r.variant.mass_scale,
                "length_scale": r.variant.length_scale,
                "walk": _walk_json(r.walk),
                "stability": stab(r.stability),
                "error": r.error,
            }
            for r in study.robust
        ],
        "timings_s": timer.timings,
        "workers": args.workers,
    }


def run(args: argparse.Namespace) -> int:
    """Run the analysis and sweeps; return the exit status (0 on success)."""
    _check_args(args)
    progress = _Progress(sys.stderr)
    config: ControllerConfig | None = (
        None if args.config is None else load_controller_config(args.config)
    )
    controller = config if config is not None else load_controller_config()
    args.out.mkdir(parents=True, exist_ok=True)
    timer = _Timer()
    flat, flat_error = _run_flat(args, config, progress, timer)
    flat_walk = walk_strides(WalkerSpec(controller=config), args.strides)
    study = _Study(
        flat,
        flat_error,
        flat_walk,
        _run_slopes(args, config, progress, timer),
        _run_pushes(args, config, progress, timer),
        _run_robustness(args, config, progress, timer),
    )
    path = args.out / RESULTS_FILE
    results = _results_json(args, controller, study, timer)
    path.write_text(json.dumps(results, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    progress(f"wrote {path}")
    if not args.no_figures:
        figures = _figures(
            args.out, flat, flat_walk, study.slopes, study.pushes, args.push_duration
        )
        for fig in figures:
            progress(f"wrote {fig}")
    sys.stdout.write(_summary(study, timer.timings, args.push_duration))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``stability`` on its own (``python -m ca_biped.cli.stability``)."""
    parser = argparse.ArgumentParser(prog="ca-biped stability", description=HELP)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
