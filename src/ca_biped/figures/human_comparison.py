"""Joint angles over the normalised gait cycle against human data (Semwal, Gaud & Nandi, Fig. 5).

The human reference is the normative table of Schwartz, Rozumalski & Trost (2008)
(:func:`ca_biped.control.reference.load_normative`).
"""

from __future__ import annotations

from typing import Any, Final

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from ca_biped.analysis.gait_cycles import log_gait_metrics, log_speed_class
from ca_biped.analysis.gait_metrics import CYCLE_PCT, GaitMetrics
from ca_biped.control.reference import JOINTS, PERRY_BOUNDARIES_PCT, NormativeCurves, load_normative
from ca_biped.figures.style import (
    SUB_PHASE_COLOURS,
    SUB_PHASE_NAMES,
    log_title,
    new_figure,
    phase_text_colour,
    plot_style,
)
from ca_biped.logs.reader import RolloutLog

__all__ = ["plot_human_comparison"]

_REFERENCE_COLOUR: Final = "0.55"
_SIM_COLOUR: Final = "#1b4f8a"
_TOE_OFF_PCT: Final = 60.0  # the stance/swing boundary of the normative cycle [% of cycle]
_JOINT_LABELS: Final = {
    "hip": "hip flexion [deg]",
    "knee": "knee flexion [deg]",
    "ankle": "ankle dorsiflexion [deg]",
}


def plot_human_comparison(log: RolloutLog, metrics: GaitMetrics | None = None) -> Figure:
    """Hip, knee and ankle over the normalised gait cycle against human data (paper Fig. 5).

    The simulated mean (both legs' converged strides pooled) with its ± 1 SD band over
    strides, against the normative mean ± 1 SD of the log's speed class (Schwartz et al.
    2008). Perry's sub-phase boundaries are marked. Each panel's title gives Pearson r and
    RMSE as in :func:`ca_biped.analysis.error_analysis.analyse_errors`.

    Args:
        log: The rollout log.
        metrics: The log's gait metrics, if already computed.

    Raises:
        NotEnoughDataError: Fewer than three heel strikes per leg after the transient.
    """
    m = log_gait_metrics(log) if metrics is None else metrics
    speed_class = log_speed_class(log)
    ref = load_normative(speed_class)
    with plot_style():
        fig = new_figure(7.4, 9.2)
        grid = fig.add_gridspec(4, 1, height_ratios=[0.22, 1, 1, 1])
        strip = fig.add_subplot(grid[0])
        axes = [fig.add_subplot(grid[i + 1]) for i in range(3)]
        for ax in axes[1:]:
            ax.sharex(axes[0])
        strip.sharex(axes[0])
        _draw_phase_strip(strip)
        for i, (ax, joint) in enumerate(zip(axes, JOINTS, strict=True)):
            _draw_joint(ax, m, ref, i, joint, speed_class)
            if i < 2:
                ax.tick_params(labelbottom=False)
        axes[-1].set_xlabel("gait cycle [%] (0 = heel strike, 100 = next heel strike)")
        axes[0].set_xlim(0.0, 100.0)
        axes[0].set_xticks(np.arange(0, 101, 10))
        handles: list[Any] = [
            (Patch(color=_REFERENCE_COLOUR, alpha=0.35), Line2D([], [], color="0.35", ls="--")),
            (Patch(color=_SIM_COLOUR, alpha=0.3), Line2D([], [], color=_SIM_COLOUR, lw=2.0)),
            Line2D([], [], color="0.3", alpha=0.6, lw=0.9, label="toe-off (60 %)"),
        ]
        labels = [
            f"human mean ± 1 SD, {speed_class} (Schwartz et al. 2008)",
            f"simulation mean ± 1 SD, {m.n_cycles} strides",
            "stance/swing (60 %)",
        ]
        fig.legend(handles, labels, loc="outside lower center", ncol=2)
        fig.suptitle(f"Joint angles over the gait cycle\n{log_title(log)}", fontsize=11)
    return fig


def _draw_joint(
    ax: Any, m: GaitMetrics, ref: NormativeCurves, i: int, joint: str, speed_class: str
) -> None:
    """One joint's panel: human band and mean, simulated band and mean, phase boundaries."""
    hum = np.degrees(ref.mean_rad[joint])
    hum_sd = np.degrees(ref.sd_rad[joint])
    sim = np.degrees(m.mean_cycle_rad[i])
    sim_sd = np.degrees(m.sd_cycle_rad[i])
    ax.fill_between(
        ref.cycle_pct,
        hum - hum_sd,
        hum + hum_sd,
        color=_REFERENCE_COLOUR,
        alpha=0.28,
        lw=0,
        label=f"human mean ± 1 SD ({speed_class})",
    )
    ax.plot(ref.cycle_pct, hum, color="0.35", lw=1.6, ls="--", label="_human mean")
    ax.fill_between(
        CYCLE_PCT,
        sim - sim_sd,
        sim + sim_sd,
        color=_SIM_COLOUR,
        alpha=0.22,
        lw=0,
        label=f"simulation mean ± 1 SD ({m.n_cycles} strides)",
    )
    ax.plot(CYCLE_PCT, sim, color=_SIM_COLOUR, lw=2.0, label="_simulation mean")
    for b in PERRY_BOUNDARIES_PCT[1:-1]:
        ax.axvline(b, color="0.5", lw=0.7, ls=":", zorder=0)
    ax.axvline(_TOE_OFF_PCT, color="0.3", lw=0.9, ls="-", zorder=0, alpha=0.6)
    c = m.comparison[joint]
    ax.set_title(
        f"{joint.capitalize()}: r = {c.pearson_r:.3f}, RMSE = {c.rmse_deg:.1f} deg",
        loc="left",
        fontsize=10.5,
    )
    ax.set_ylabel(_JOINT_LABELS[joint])
    ax.grid(axis="x", visible=False)  # the sub-phase boundaries are the x guides


def _draw_phase_strip(ax: Any) -> None:
    """Perry's sub-phases as coloured cells with their names, over 0..100 %."""
    ax.grid(False)
    for k, name in enumerate(SUB_PHASE_NAMES):
        a, b = PERRY_BOUNDARIES_PCT[k], PERRY_BOUNDARIES_PCT[k + 1]
        ax.add_patch(
            Rectangle(
                (a, 0.0), b - a, 1.0, facecolor=SUB_PHASE_COLOURS[k], edgecolor="white", lw=0.8
            )
        )
        if b - a >= 5:
            ax.text(
                (a + b) / 2,
                0.5,
                name,
                ha="center",
                va="center",
                fontsize=8.5,
                color=phase_text_colour(k),
            )
        else:  # too narrow (IC, 2 %): the name goes above the cell
            ax.text((a + b) / 2, 1.08, name, ha="center", va="bottom", fontsize=8.0)
    ax.text(25.0, -0.12, "stance", ha="center", va="top", fontsize=8.5, color="0.3")
    ax.text(80.0, -0.12, "swing", ha="center", va="top", fontsize=8.5, color="0.3")
    ax.set_ylim(0.0, 1.0)
    ax.set_yticks([])
    ax.tick_params(labelbottom=False, bottom=False)
    for side in ("left", "bottom", "top", "right"):
        ax.spines[side].set_visible(False)
