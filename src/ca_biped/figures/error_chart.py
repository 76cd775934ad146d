"""Bar charts of the error analysis against human data (Semwal, Gaud & Nandi, Section 4).

The numbers come from :mod:`ca_biped.analysis.error_analysis`; this module only draws them.
"""

from __future__ import annotations

from typing import Final

import numpy as np
from matplotlib.figure import Figure

from ca_biped.analysis.error_analysis import ErrorAnalysis
from ca_biped.figures.style import new_figure, plot_style

__all__ = ["plot_error_analysis"]

_BAR_WIDTH: Final = 0.36  # in units of the distance between joints
_BAR_COLOURS: Final = ("#3b6ea8", "#9ab8d8")  # first and second measure of a panel


def plot_error_analysis(analysis: ErrorAnalysis, title: str = "") -> Figure:
    """Bar charts of the error analysis: RMSE and MAE [deg], Pearson r and Spearman rho.

    Args:
        analysis: The numbers to draw.
        title: A second title line (e.g. the log's), none when empty.
    """
    joints = list(analysis.joints)
    x = np.arange(len(joints))
    w = _BAR_WIDTH
    with plot_style():
        fig = new_figure(9.0, 4.2)
        ax_err, ax_cor = fig.subplots(1, 2)
        pairs = (
            (ax_err, ("rmse_deg", "RMSE"), ("mae_deg", "MAE"), "{:.1f}"),
            (ax_cor, ("pearson_r", "Pearson r"), ("spearman_rho", "Spearman rho"), "{:.2f}"),
        )
        for ax, first, second, fmt in pairs:
            for k, ((field, label), colour) in enumerate(
                zip((first, second), _BAR_COLOURS, strict=True)
            ):
                values = np.array([getattr(analysis.joints[j], field) for j in joints])
                bars = ax.bar(x + (k - 0.5) * w, values, w, color=colour, label=label)
                ax.bar_label(bars, labels=[fmt.format(v) for v in values], padding=2, fontsize=8)
            ax.set_xticks(x, [j.capitalize() for j in joints])
            ax.grid(axis="x", visible=False)
            ax.legend(loc="upper left", ncol=2)
        top = max(max(c.rmse_deg, c.mae_deg) for c in analysis.joints.values())
        ax_err.set_ylim(0.0, 1.25 * top if top > 0 else 1.0)
        ax_err.set_ylabel("error [deg]")
        ax_err.set_title("Angle error", loc="left")
        low = min(min(c.pearson_r, c.spearman_rho) for c in analysis.joints.values())
        ax_cor.set_ylim(min(0.0, low - 0.1), 1.18)
        ax_cor.axhline(0.0, color="0.4", lw=0.8)
        ax_cor.set_ylabel("correlation coefficient [-]")
        ax_cor.set_title("Shape agreement", loc="left")
        head = (
            f"Simulated mean cycle vs human {analysis.speed_class} mean "
            f"({analysis.n_cycles} strides)"
        )
        fig.suptitle(head + (f"\n{title}" if title else ""), fontsize=11)
    return fig
