"""Figures of the stability study (``ca-biped stability``): limit cycles, push basin,
Floquet multipliers and the settling of the return map.

Each function takes plain numbers (this layer sits below the studies that produce them)
and writes one PNG. Drawn with :class:`matplotlib.figure.Figure`, not pyplot: no global
figure state, no GUI backend.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Final, NamedTuple

import matplotlib
import numpy as np
from matplotlib.figure import Figure

__all__ = [
    "LimitCycle",
    "MultiplierSet",
    "PushPoint",
    "plot_convergence",
    "plot_limit_cycles",
    "plot_multipliers",
    "plot_push_basin",
]

_DPI: Final = 120
# Half-width of the multiplier plot [-]: the unit circle with a margin; multipliers
# beyond it are counted in the title instead of shrinking the circle.
_MULTIPLIER_VIEW: Final = 1.6


class LimitCycle(NamedTuple):
    """The left hip's trajectory over the last strides of one walk."""

    slope_deg: float  # terrain slope [deg]; 0 is drawn in black
    label: str
    hip_angle_rad: np.ndarray  # [rad]
    hip_rate_radps: np.ndarray  # [rad/s]


class PushPoint(NamedTuple):
    """The largest push survived at one phase and direction."""

    phase: float  # push onset, fraction of the left stride after heel strike
    direction: int  # +1 forward, -1 backward
    max_force_n: float  # [N]; nan when not even the unpushed walk survived


class MultiplierSet(NamedTuple):
    """Floquet multipliers at one perturbation size."""

    eps: float  # perturbation size [m, rad, m/s, rad/s]
    central: np.ndarray  # plain central differences (complex)
    consistent: np.ndarray  # switch-consistent Jacobian (complex)


def plot_limit_cycles(path: Path, cycles: Sequence[LimitCycle]) -> Path:
    """Left hip angle against its rate, one curve per walk; returns ``path``."""
    fig = Figure(figsize=(6.5, 5))
    ax = fig.subplots()
    cmap = matplotlib.colormaps["turbo"]
    span = max((abs(c.slope_deg) for c in cycles), default=1.0) or 1.0
    for c in cycles:
        color = "k" if c.slope_deg == 0 else cmap(0.5 + 0.45 * c.slope_deg / span)
        ax.plot(c.hip_angle_rad, c.hip_rate_radps, color=color, lw=0.7, label=c.label)
    ax.set_xlabel("left hip flexion [rad]")
    ax.set_ylabel("left hip flexion rate [rad/s]")
    ax.set_title("Limit cycles: last strides of each slope that walks")
    if ax.lines:
        ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    return path


def plot_push_basin(path: Path, pushes: Sequence[PushPoint], duration_s: float) -> Path:
    """Largest force survived per phase (columns) and direction (rows) of a
    ``duration_s`` [s] push; returns ``path``."""
    phases = sorted({p.phase for p in pushes})
    dirs = [1, -1]
    grid = np.full((2, len(phases)), np.nan)
    for p in pushes:
        grid[dirs.index(p.direction), phases.index(p.phase)] = p.max_force_n
    fig = Figure(figsize=(7, 2.8))
    ax = fig.subplots()
    im = ax.imshow(grid, aspect="auto", cmap="viridis", vmin=0)
    top = float(np.nanmax(grid)) if np.any(np.isfinite(grid)) else 1.0
    ax.set_xticks(range(len(phases)), [f"{100 * ph:g}" for ph in phases])
    ax.set_yticks([0, 1], ["forward", "backward"])
    ax.set_xlabel("push onset [% of the left stride after heel strike]")
    for (r, c), v in np.ndenumerate(grid):
        text = "-" if np.isnan(v) else f"{v:.0f}"
        # Dark text on the bright end of viridis, light text elsewhere.
        color = "k" if np.isfinite(v) and v > 0.6 * top else "w"
        ax.text(c, r, text, ha="center", va="center", color=color, fontsize=8)
    fig.colorbar(im, ax=ax, label="largest force survived [N]")
    ax.set_title(f"Push recovery: largest {duration_s:g} s push on the trunk survived")
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    return path


def plot_multipliers(
    path: Path, sets: Sequence[MultiplierSet], empirical: np.ndarray | None = None
) -> Path:
    """Multipliers in the complex plane with the unit circle; returns ``path``.

    ``empirical``: least-squares multipliers over the iterates, if any.
    """
    fig = Figure(figsize=(5.5, 5.5))
    ax = fig.subplots()
    t = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(t), np.sin(t), "k-", lw=0.8, label="unit circle")
    outside: list[float] = []
    markers = "os^vD<>"
    for k, s in enumerate(sets):
        m = markers[k % len(markers)]
        ax.plot(
            s.central.real, s.central.imag, m, mfc="none", ms=7, label=f"central, eps {s.eps:g}"
        )
        ax.plot(
            s.consistent.real,
            s.consistent.imag,
            m,
            ms=4,
            label=f"switch-consistent, eps {s.eps:g}",
        )
        outside += [abs(v) for v in s.central if abs(v) > _MULTIPLIER_VIEW]
    if empirical is not None:
        ax.plot(empirical.real, empirical.imag, "k+", ms=8, label="least squares over iterates")
    ax.set_xlim(-_MULTIPLIER_VIEW, _MULTIPLIER_VIEW)
    ax.set_ylim(-_MULTIPLIER_VIEW, _MULTIPLIER_VIEW)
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
    fig.savefig(path, dpi=_DPI)
    return path


def plot_convergence(path: Path, history: np.ndarray) -> Path:
    """Distance between successive section states per return-map iteration (log scale);
    returns ``path``."""
    fig = Figure(figsize=(6, 3.5))
    ax = fig.subplots()
    ax.semilogy(np.arange(1, len(history) + 1), history, "o-", ms=3)
    ax.set_xlabel("return-map iteration")
    ax.set_ylabel("||P(x) - x||")
    ax.set_title("Settling on the return map (flat ground)")
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    return path
