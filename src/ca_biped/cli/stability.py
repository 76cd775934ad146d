"""``ca-biped stability``: Floquet analysis, slope, push and parameter sweeps, figures.

Writes into ``--out DIR``:

* ``stability.json``: every number below, with the options and controller config used
  (per perturbation size: the plain central-difference multipliers of
  :func:`ca_biped.analysis.floquet.floquet_analysis` with the columns that straddled a discrete
  switch, and the switch-consistent multipliers; see :mod:`ca_biped.studies.stability`);
* ``limit_cycles.png``: left hip angle against its velocity over the last strides, one
  curve per slope that walks;
* ``push_basin.png``: largest push survived per point of the gait cycle and direction;
* ``multipliers.png``: flat-ground Floquet multipliers in the complex plane, unit circle;
* ``convergence.png``: distance between successive section states while settling;

and prints a summary table on stdout. Progress goes to stderr.

Register in ``cli.py`` with ``Subcommand("stability", HELP, add_arguments, run)``, or call
:func:`add_parser` on an ``argparse`` sub-parsers object.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from ca_biped.analysis.floquet import DEFAULT_EPS_VALUES, FloquetResult
from ca_biped.control.config import ControllerConfig, load_controller_config
from ca_biped.exceptions import ConfigError, SectionNotReachedError
from ca_biped.studies.stability import (
    DEFAULT_PUSH_PHASES,
    SECTION_LABELS,
    GaitStability,
    PushThreshold,
    RobustnessResult,
    SlopeResult,
    StrideMap,
    WalkerSpec,
    analyse_gait,
    default_workers,
    parameter_variants,
    push_recovery_basin,
    sweep_parameters,
    sweep_slopes,
    walk_strides,
)

__all__ = ["HELP", "add_arguments", "add_parser", "run"]

HELP = "Floquet multipliers of the gait, slope, push and parameter sweeps, with figures"

RESULTS_FILE = "stability.json"
# Largest spread of max|lambda| across perturbation sizes called "agreeing" in the summary.
AGREEMENT_TOL = 0.05
_QUICK_SLOPES = (-8.0, -4.0, 0.0, 4.0, 8.0)
_QUICK_PHASES = (0.0, 0.25, 0.5, 0.75)
_QUICK_VARIANTS = ("mass all +10%", "mass all -10%", "length thigh +10%", "length thigh -10%")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the ``stability`` options to a parser."""
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--workers",
        type=int,
        default=default_workers(),
        metavar="N",
        help=f"processes for strides and sweeps (default: the {default_workers()} usable cores)",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="fewer slopes, push phases, bisection steps and variants (a couple of minutes)",
    )
    p.add_argument(
        "--slopes",
        type=float,
        nargs="+",
        metavar="DEG",
        help="slopes to sweep [deg], uphill positive (default -8 to 8 in 1-deg steps)",
    )
    p.add_argument("--no-slopes", action="store_true", help="skip the slope sweep")
    p.add_argument("--no-pushes", action="store_true", help="skip the push-recovery sweep")
    p.add_argument("--no-robustness", action="store_true", help="skip the parameter sweep")
    p.add_argument(
        "--eps",
        type=float,
        nargs="+",
        default=list(DEFAULT_EPS_VALUES),
        metavar="E",
        help="perturbation sizes of the flat-ground Jacobians [m, rad, m/s, rad/s] "
        "(default 1e-4 3e-4 1e-3)",
    )
    p.add_argument(
        "--sweep-eps",
        type=float,
        nargs="+",
        default=[DEFAULT_EPS_VALUES[0]],
        metavar="E",
        help="perturbation sizes of the sweeps' Jacobians (default 1e-4)",
    )
    p.add_argument(
        "--strides", type=int, default=30, metavar="N", help="strides a walk must complete"
    )
    p.add_argument(
        "--settle-strides",
        type=int,
        default=20,
        metavar="N",
        help="strides walked before the return map is sampled (default 20)",
    )
    p.add_argument(
        "--max-iter",
        type=int,
        default=60,
        metavar="N",
        help="return-map iterations for the fixed point (default 60)",
    )
    p.add_argument(
        "--tol",
        type=float,
        default=1e-6,
        metavar="T",
        help="fixed-point tolerance on the distance of successive section states (1e-6)",
    )
    p.add_argument(
        "--max-force",
        type=float,
        default=1000.0,
        metavar="N",
        help="upper bound of the push bisection [N] (default 1000)",
    )
    p.add_argument(
        "--push-iterations",
        type=int,
        metavar="N",
        help="bisection steps per push point (default 8, --quick 5)",
    )
    p.add_argument(
        "--push-duration", type=float, default=0.2, metavar="S", help="push duration [s]"
    )
    p.add_argument(
        "--recovery-strides",
        type=int,
        default=5,
        metavar="N",
        help="strides after the push that count as recovered (default 5)",
    )
    p.add_argument("--config", type=Path, metavar="FILE", help="controller configuration file")
    p.add_argument("--no-figures", action="store_true", help="write the JSON only")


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
    if args.workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {args.workers}")
    for name in ("eps", "sweep_eps"):
        for e in getattr(args, name):
            if not (math.isfinite(e) and e > 0):
                flag = "--" + name.replace("_", "-")
                raise ConfigError(f"{flag} values must be finite and > 0, got {e!r}")
    for name in ("strides", "settle_strides", "max_iter", "recovery_strides"):
        if getattr(args, name) < 1:
            raise ConfigError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.push_iterations is not None and args.push_iterations < 0:
        raise ConfigError(f"--push-iterations must be >= 0, got {args.push_iterations}")
    if not (math.isfinite(args.tol) and args.tol > 0):
        raise ConfigError(f"--tol must be finite and > 0, got {args.tol!r}")
    if args.out.exists() and not args.out.is_dir():
        raise ConfigError(f"--out {args.out} exists and is not a directory")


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


def _walk_json(w: Any) -> dict[str, Any] | None:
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
    flat_walk: Any,
    slopes: list[SlopeResult],
    pushes: list[PushThreshold],
    push_duration_s: float,
) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    # Limit cycles.
    fig, ax = plt.subplots(figsize=(6.5, 5))
    walking = [s for s in slopes if s.walk is not None and s.walk.walked]
    cmap = plt.get_cmap("turbo")
    span = max((abs(s.slope_deg) for s in walking), default=1.0) or 1.0
    for s in walking:
        assert s.walk is not None
        color = "k" if s.slope_deg == 0 else cmap(0.5 + 0.45 * s.slope_deg / span)
        ax.plot(
            s.walk.hip_angle_rad,
            s.walk.hip_rate_radps,
            color=color,
            lw=0.7,
            label=f"{s.slope_deg:+g} deg",
        )
    if not walking and flat_walk is not None and flat_walk.walked:
        ax.plot(flat_walk.hip_angle_rad, flat_walk.hip_rate_radps, color="k", lw=0.7, label="0 deg")
    ax.set_xlabel("left hip flexion [rad]")
    ax.set_ylabel("left hip flexion rate [rad/s]")
    ax.set_title("Limit cycles: last strides of each slope that walks")
    if ax.lines:
        ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    written.append(out / "limit_cycles.png")
    fig.savefig(written[-1], dpi=120)
    plt.close(fig)

    # Push basin.
    if pushes:
        phases = sorted({p.phase for p in pushes})
        dirs = [1, -1]
        grid = np.full((2, len(phases)), np.nan)
        for p in pushes:
            grid[dirs.index(p.direction), phases.index(p.phase)] = p.max_force_n
        fig, ax = plt.subplots(figsize=(7, 2.8))
        im = ax.imshow(grid, aspect="auto", cmap="viridis", vmin=0)
        top = float(np.nanmax(grid)) if np.any(np.isfinite(grid)) else 1.0
        ax.set_xticks(range(len(phases)), [f"{100 * ph:g}" for ph in phases])
        ax.set_yticks([0, 1], ["forward", "backward"])
        ax.set_xlabel("push onset [% of the left stride after heel strike]")
        for (r, c), v in np.ndenumerate(grid):
            ax.text(
                c,
                r,
                "-" if np.isnan(v) else f"{v:.0f}",
                ha="center",
                va="center",
                color="k" if np.isfinite(v) and v > 0.6 * top else "w",
                fontsize=8,
            )
        fig.colorbar(im, ax=ax, label="largest force survived [N]")
        ax.set_title(f"Push recovery: largest {push_duration_s:g} s push on the trunk survived")
        fig.tight_layout()
        written.append(out / "push_basin.png")
        fig.savefig(written[-1], dpi=120)
        plt.close(fig)

    if flat is not None:
        # Multipliers in the complex plane.
        fig, ax = plt.subplots(figsize=(5.5, 5.5))
        t = np.linspace(0, 2 * np.pi, 400)
        ax.plot(np.cos(t), np.sin(t), "k-", lw=0.8, label="unit circle")
        outside = []
        markers = "os^vD<>"
        for k, (e, r, c) in enumerate(
            zip(flat.eps_values, flat.floquet.report.results, flat.floquet.consistent, strict=True)
        ):
            m = markers[k % len(markers)]
            ax.plot(
                r.multipliers.real,
                r.multipliers.imag,
                m,
                mfc="none",
                ms=7,
                label=f"central, eps {e:g}",
            )
            ax.plot(
                c.multipliers.real,
                c.multipliers.imag,
                m,
                ms=4,
                label=f"switch-consistent, eps {e:g}",
            )
            outside += [abs(v) for v in r.multipliers if abs(v) > 1.6]
        if flat.empirical is not None:
            ax.plot(
                flat.empirical.real,
                flat.empirical.imag,
                "k+",
                ms=8,
                label="least squares over iterates",
            )
        lim = 1.6
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.axhline(0, color="0.8", lw=0.5)
        ax.axvline(0, color="0.8", lw=0.5)
        title = "Floquet multipliers, flat ground"
        if outside:
            title += f"\n{len(outside)} outside view (largest |lambda| = {max(outside):.1f})"
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("Re")
        ax.set_ylabel("Im")
        ax.legend(fontsize=7, loc="lower left")
        fig.tight_layout()
        written.append(out / "multipliers.png")
        fig.savefig(written[-1], dpi=120)
        plt.close(fig)

        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.semilogy(
            np.arange(1, len(flat.fixed_point.history) + 1), flat.fixed_point.history, "o-", ms=3
        )
        ax.set_xlabel("return-map iteration")
        ax.set_ylabel("||P(x) - x||")
        ax.set_title("Settling on the return map (flat ground)")
        fig.tight_layout()
        written.append(out / "convergence.png")
        fig.savefig(written[-1], dpi=120)
        plt.close(fig)
    return written


# ----------------------------------------------------------------------------- summary


def _summary(
    flat: GaitStability | None,
    flat_error: str | None,
    slopes: list[SlopeResult],
    pushes: list[PushThreshold],
    robust: list[RobustnessResult],
    timings: dict[str, float],
) -> str:
    lines = ["", "== Flat ground: return map at the left heel strike =="]
    if flat is None:
        lines.append(f"no analysis: {flat_error}")
    else:
        fp = flat.fixed_point
        state = "converged" if fp.converged else "NOT converged"
        which = "" if fp.converged else "smallest "
        lines.append(
            f"fixed point {state}: {which}||P(x) - x|| = {fp.residual:.3g} in {fp.iterations} "
            f"iterations; stride {flat.floquet.base.stride_time_s:.3f} s, "
            f"{flat.floquet.base.stride_length_m:.3f} m"
        )
        if flat.iteration_error:
            lines.append(flat.iteration_error)
        lines.append(f"{'eps':>8} {'central max|l|':>15} {'consistent':>11}  mode switches")
        for e, r, c, cols in zip(
            flat.eps_values,
            flat.floquet.report.results,
            flat.floquet.consistent,
            flat.floquet.mode_switch_columns,
            strict=True,
        ):
            names = ", ".join(SECTION_LABELS[j] for j in cols) or "none"
            lines.append(f"{e:8.0e} {r.max_abs:15.3f} {c.max_abs:11.3f}  {names}")
        rep = flat.floquet.report
        verdict = "agree" if rep.agrees_within(AGREEMENT_TOL) else "DO NOT agree"
        lines.append(
            f"central max|l| across sizes: spread {rep.max_abs_spread:.3f} ({verdict} within "
            f"{AGREEMENT_TOL})"
        )
        tops = [c.max_abs for c in flat.floquet.consistent]
        spread = max(tops) - min(tops)
        verdict = "agree" if spread <= AGREEMENT_TOL else "DO NOT agree"
        lines.append(
            f"switch-consistent max|l| across sizes: spread {spread:.3f} ({verdict} within "
            f"{AGREEMENT_TOL}); unresolved columns: "
            f"{sum(len(u) for u in flat.floquet.unresolved_columns)}"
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
            f"one Floquet computation ({len(flat.eps_values)} sizes, "
            f"{flat.floquet.evaluations} strides): {flat.floquet.wall_s:.1f} s wall with "
            f"{flat.workers} worker(s)"
        )
    if slopes:
        lines += [
            "",
            "== Slopes ==",
            f"{'slope':>6} {'walks':>6} {'strides':>7} "
            f"{'speed m/s':>9} {'max|l| c':>9} {'consist.':>9} {'fixed pt':>8}  note",
        ]
        for s in slopes:
            w = s.walk
            central, consistent = _max_abs(s.stability)
            settled = (
                "-"
                if s.stability is None
                else ("yes" if s.stability.fixed_point.converged else "no")
            )
            note = s.error or ""
            if s.stability is not None and s.stability.iteration_error:
                note = s.stability.iteration_error
            lines.append(
                f"{s.slope_deg:6.1f} {('yes' if w and w.walked else 'no'):>6} "
                f"{(w.strides if w else 0):7d} {_fmt(w.speed_mps if w else math.nan):>9} "
                f"{_fmt(central):>9} {_fmt(consistent):>9} {settled:>8}  {note[:60]}"
            )
    if pushes:
        lines += ["", "== Push recovery (0.2 s on the trunk; largest force survived, N) =="]
        phases = sorted({p.phase for p in pushes})
        lines.append(f"{'phase %':>8} {'forward':>9} {'backward':>9}")
        for ph in phases:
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
    if robust:
        lines += [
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
    lines += ["", "== Wall times [s] =="]
    lines += [f"{k}: {v:.1f}" for k, v in timings.items()]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- run


def run(args: argparse.Namespace) -> int:
    """Run the analysis and sweeps; return the exit status (0 on success)."""
    _check_args(args)
    progress = _Progress(sys.stderr)
    config: ControllerConfig | None = (
        None if args.config is None else load_controller_config(args.config)
    )
    controller = config if config is not None else load_controller_config()
    args.out.mkdir(parents=True, exist_ok=True)
    workers = args.workers
    quick = args.quick
    timings: dict[str, float] = {}
    iterations = args.push_iterations if args.push_iterations is not None else (5 if quick else 8)

    # Flat ground: fixed point and multipliers.
    progress(f"flat ground: settling {args.settle_strides} strides, iterating the map")
    t0 = time.perf_counter()
    flat: GaitStability | None = None
    flat_error: str | None = None
    try:
        smap = StrideMap(WalkerSpec(controller=config), settle_strides=args.settle_strides)
        flat = analyse_gait(
            eps_values=args.eps,
            workers=workers,
            tol=args.tol,
            max_iter=args.max_iter,
            stride_map=smap,
        )
    except SectionNotReachedError as exc:  # a fall is a result here: reported and written
        flat_error = str(exc)
    timings["flat analysis"] = time.perf_counter() - t0
    if flat is not None:
        timings["one Floquet computation"] = flat.floquet.wall_s
        progress(
            f"flat ground: max|lambda| (central) {flat.floquet.report.max_abs_values.round(3)}"
            f", fixed point converged: {flat.fixed_point.converged}"
        )
    else:
        progress(f"flat ground: no analysis ({flat_error})")
    flat_walk = walk_strides(WalkerSpec(controller=config), args.strides)

    slopes: list[SlopeResult] = []
    if not args.no_slopes:
        values = (
            args.slopes
            if args.slopes is not None
            else (list(_QUICK_SLOPES) if quick else [float(s) for s in range(-8, 9)])
        )
        progress(f"slopes: {len(values)} slopes, {args.strides} strides each, {workers} workers")
        t0 = time.perf_counter()
        slopes = sweep_slopes(
            values,
            controller=config,
            strides=args.strides,
            eps_values=args.sweep_eps,
            settle_strides=args.settle_strides,
            tol=args.tol,
            max_iter=args.max_iter,
            workers=workers,
            progress=progress,
        )
        timings["slope sweep"] = time.perf_counter() - t0
        progress(f"slopes: {sum(1 for s in slopes if s.walk and s.walk.walked)} walk")

    pushes: list[PushThreshold] = []
    if not args.no_pushes:
        phases = _QUICK_PHASES if quick else DEFAULT_PUSH_PHASES
        progress(f"pushes: {len(phases)} phases x 2 directions, {iterations} bisection steps")
        t0 = time.perf_counter()
        try:
            pushes = push_recovery_basin(
                WalkerSpec(controller=config),
                phases=phases,
                max_force_n=args.max_force,
                iterations=iterations,
                duration_s=args.push_duration,
                recovery_strides=args.recovery_strides,
                workers=workers,
                progress=progress,
            )
        except SectionNotReachedError as exc:
            progress(f"pushes: skipped ({exc})")
        timings["push sweep"] = time.perf_counter() - t0

    robust: list[RobustnessResult] = []
    if not args.no_robustness:
        variants = parameter_variants()
        if quick:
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
            workers=workers,
            progress=progress,
        )
        timings["robustness sweep"] = time.perf_counter() - t0

    results = {
        "section_labels": list(SECTION_LABELS),
        "options": {
            k: (str(v) if isinstance(v, Path) else v)
            for k, v in vars(args).items()
            if not k.startswith("_") and not callable(v)
        },
        "controller": controller.to_dict(),
        "flat": None if flat is None else _stability_json(flat),
        "flat_error": flat_error,
        "flat_walk": _walk_json(flat_walk),
        "slopes": [
            {
                "slope_deg": s.slope_deg,
                "walk": _walk_json(s.walk),
                "stability": None if s.stability is None else _stability_json(s.stability),
                "error": s.error,
            }
            for s in slopes
        ],
        "pushes": [_push_json(p) for p in pushes],
        "robustness": [
            {
                "name": r.name,
                "mass_scale": r.variant.mass_scale,
                "length_scale": r.variant.length_scale,
                "walk": _walk_json(r.walk),
                "stability": None if r.stability is None else _stability_json(r.stability),
                "error": r.error,
            }
            for r in robust
        ],
        "timings_s": timings,
        "workers": workers,
    }
    path = args.out / RESULTS_FILE
    path.write_text(json.dumps(results, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    progress(f"wrote {path}")
    if not args.no_figures:
        for fig in _figures(args.out, flat, flat_walk, slopes, pushes, args.push_duration):
            progress(f"wrote {fig}")
    sys.stdout.write(_summary(flat, flat_error, slopes, pushes, robust, timings))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``stability`` on its own (``python -m ca_biped.cli.stability``)."""
    parser = argparse.ArgumentParser(prog="ca-biped stability", description=HELP)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
