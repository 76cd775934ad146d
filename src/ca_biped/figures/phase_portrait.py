"""Hip and knee phase portraits of both legs (Semwal, Gaud & Nandi, Fig. 6)."""

from __future__ import annotations

from typing import Any, Final

import numpy as np
from matplotlib import patheffects
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ca_biped import constants as C
from ca_biped.analysis.gait_cycles import GaitCycles, log_gait_cycles
from ca_biped.exceptions import NotEnoughDataError
from ca_biped.figures.style import (
    LEG_DARK_COLOURS,
    NO_PHASE_COLOUR,
    log_title,
    logged_sub_phases,
    new_figure,
    phase_colour,
    phase_handles,
    plot_style,
)
from ca_biped.logs.reader import RolloutLog

__all__ = ["plot_phase_portraits"]

_TRANSIENT_COLOUR: Final = "0.72"
_JOINT_KINDS: Final = ("hip", "knee")  # panel rows; index = joint within the leg


def plot_phase_portraits(log: RolloutLog, cycles: GaitCycles | None = None) -> Figure:
    """Hip and knee phase portraits of both legs (paper Fig. 6).

    Joint angle [deg] against angular velocity [deg/s], one panel per joint and leg. Every
    complete stride (heel strike to heel strike) is drawn, coloured by the leg's CA
    sub-phase at each sample; the transient strides are light grey and later strides get
    more opaque, so the orbit is seen to settle. The mean limit cycle (mean over the
    normalised converged strides, drawn when there are at least two) is drawn on top in
    black, its heel strike marked.

    Args:
        log: The rollout log.
        cycles: The log's gait cycles, if already computed.

    Raises:
        NotEnoughDataError: Neither leg has a complete stride.
    """
    cyc = log_gait_cycles(log) if cycles is None else cycles
    if cyc.n_strides(0) == 0 and cyc.n_strides(1) == 0:
        raise NotEnoughDataError(
            "no complete stride (two heel strikes of one leg) in the log "
            f"({log.time_s[-1] - log.time_s[0]:.2f} s, ended {log.termination!r})"
        )
    have_ca = bool(np.any(logged_sub_phases(log.ca_code) >= 0))
    drew_transient = False
    drew_mean = False
    with plot_style():
        fig = new_figure(10.0, 8.4)
        axes = fig.subplots(2, 2)
        for col, leg in enumerate(C.LEGS):
            for row, kind in enumerate(_JOINT_KINDS):
                transient, mean = _draw_panel(axes[row, col], log, cyc, col, row)
                drew_transient |= transient
                drew_mean |= mean
                ax = axes[row, col]
                ax.set_title(f"{leg.capitalize()} {kind}", color=LEG_DARK_COLOURS[leg])
                ax.set_xlabel(f"{kind} angle [deg]")
                ax.set_ylabel(f"{kind} angular velocity [deg/s]")
        _add_legend(fig, have_ca, drew_transient, drew_mean, cyc.skip_strides)
        fig.suptitle(
            f"Hip and knee phase portraits, {cyc.n_strides(0)} left / {cyc.n_strides(1)} "
            f"right strides\n{log_title(log)}",
            fontsize=11,
        )
    return fig


def _draw_panel(ax: Any, log: RolloutLog, cyc: GaitCycles, leg: int, row: int) -> tuple[bool, bool]:
    """One joint's portrait; returns (transient strides drawn, mean cycle drawn)."""
    t = log.time_s
    j = 3 * leg + row
    q = np.degrees(log.joint_positions[:, j])
    qd = np.degrees(log.joint_velocities[:, j])
    sub = logged_sub_phases(log.ca_code[:, leg])
    hs = cyc.heel_strikes_s[leg]
    hs = hs[(hs >= t[0]) & (hs <= t[-1])]
    n = cyc.n_strides(leg)
    conv = cyc.converged(leg)
    if n == 0:
        ax.text(
            0.5,
            0.5,
            "no complete stride",
            ha="center",
            va="center",
            transform=ax.transAxes,
            color="0.4",
        )
        ax.set_xticks([])
        ax.set_yticks([])
    drew_transient = _draw_strides(ax, t, q, qd, sub, hs, n, conv.start)
    mean_q = mean_qd = np.zeros(0)
    if n - conv.start >= 2:  # the mean of one stride is that stride: nothing to add
        mean_q = np.degrees(cyc.angle_cycles_rad[leg][conv, row].mean(axis=0))
        mean_qd = np.degrees(cyc.velocity_cycles_rad_s[leg][conv, row].mean(axis=0))
        _draw_mean_cycle(ax, mean_q, mean_qd)
    if n > 0:
        # Limits from the converged strides: a wild first step must not shrink the
        # settled orbit to a dot.
        lo = np.searchsorted(t, hs[conv.start])
        sel = slice(lo, np.searchsorted(t, hs[n], side="right"))
        _pad_limits(ax, q[sel], qd[sel], mean_q, mean_qd)
    ax.axhline(0.0, color="0.6", lw=0.6, zorder=0)
    return drew_transient, mean_q.size > 0


def _draw_strides(
    ax: Any,
    t: np.ndarray,
    q_deg: np.ndarray,
    qd_deg_s: np.ndarray,
    sub: np.ndarray,
    heel_strikes_s: np.ndarray,
    n_strides: int,
    first_converged: int,
) -> bool:
    """Each stride as a line coloured by sub-phase; returns whether a transient one was drawn."""
    drew_transient = False
    n_conv = n_strides - first_converged
    for i in range(n_strides):
        mask = (t >= heel_strikes_s[i]) & (t <= heel_strikes_s[i + 1])
        if np.count_nonzero(mask) < 2:
            continue
        points = np.stack([q_deg[mask], qd_deg_s[mask]], axis=1)
        segs = list(np.stack([points[:-1], points[1:]], axis=1))
        if i < first_converged:
            drew_transient = True
            lc = LineCollection(segs, colors=_TRANSIENT_COLOUR, linewidths=0.9, zorder=1)
        else:
            # Later strides more opaque: the converged orbit stands out.
            k = i - first_converged
            alpha = 0.3 + 0.55 * k / (n_conv - 1) if n_conv > 1 else 0.85
            colours = [phase_colour(int(s)) for s in sub[mask][:-1]]
            lc = LineCollection(segs, colors=colours, linewidths=1.0, alpha=alpha, zorder=2)
        ax.add_collection(lc)
    return drew_transient


def _draw_mean_cycle(ax: Any, mean_q_deg: np.ndarray, mean_qd_deg_s: np.ndarray) -> None:
    halo = [patheffects.withStroke(linewidth=4.0, foreground="white")]
    ax.plot(mean_q_deg, mean_qd_deg_s, color="black", lw=2.0, zorder=4, path_effects=halo)
    ax.plot(
        mean_q_deg[0],
        mean_qd_deg_s[0],
        marker="o",
        ms=7,
        mfc="white",
        mec="black",
        mew=1.5,
        zorder=5,
        linestyle="none",
    )


def _pad_limits(ax: Any, *series: np.ndarray, pad: float = 0.06) -> None:
    """Axis limits around (x, y, mean x, mean y) with ``pad`` of the span on each side."""
    xs = np.concatenate([series[0], series[2]])
    ys = np.concatenate([series[1], series[3]])
    xs, ys = xs[np.isfinite(xs)], ys[np.isfinite(ys)]
    if xs.size == 0 or ys.size == 0:
        return
    for setter, v in ((ax.set_xlim, xs), (ax.set_ylim, ys)):
        lo, hi = float(v.min()), float(v.max())
        span = max(hi - lo, 1e-6)
        setter(lo - pad * span, hi + pad * span)


def _add_legend(
    fig: Figure, have_ca: bool, drew_transient: bool, drew_mean: bool, skip_strides: int
) -> None:
    handles: list[Any] = phase_handles() if have_ca else []
    if not have_ca:
        handles.append(Line2D([], [], color=NO_PHASE_COLOUR, label="strides (no CA codes)"))
    if drew_transient:
        label = f"first {skip_strides} strides"
        handles.append(Line2D([], [], color=_TRANSIENT_COLOUR, lw=1.5, label=label))
    if drew_mean:
        handles += [
            Line2D([], [], color="black", lw=2.0, label="mean limit cycle"),
            Line2D([], [], color="black", marker="o", mfc="white", ls="none", label="heel strike"),
        ]
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncol=6,
        title="CA sub-phase" if have_ca else None,
        handlelength=1.6,
        columnspacing=1.2,
    )
