"""Both legs' CA codes over time with the transition causes (Semwal, Gaud & Nandi, Figs. 1, 4)."""

from __future__ import annotations

import math
from typing import Any, Final

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ca_biped import constants as C
from ca_biped.ca.rules import SUB_PHASE_MASK
from ca_biped.exceptions import NotEnoughDataError
from ca_biped.figures.style import (
    LEG_DARK_COLOURS,
    SUB_PHASE_COLOURS,
    SUB_PHASE_NAMES,
    log_title,
    new_figure,
    plot_style,
)
from ca_biped.logs.reader import RolloutLog

__all__ = ["plot_ca_timeline"]

_MISMATCH_COLOUR: Final = "#d62728"
#: Marker, face colour and legend label of each transition cause.
_CAUSE_MARKERS: Final = {
    "clock": ("o", "white", "clock (sub-phase timer)"),
    "event": ("^", "black", "event (heel strike / toe-off)"),
    "rule": ("s", "0.55", "rule (contralateral leg)"),
}
_CONTEXT_S: Final = 1.0  # shown before the first prediction mismatch [s]


def _timeline_window(
    log: RolloutLog, window_s: tuple[float, float] | None, span_s: float
) -> tuple[float, float]:
    t0 = float(log.phase_time_s[0])
    t1 = float(max(log.phase_time_s[-1], log.time_s[-1] if log.n_samples else t0))
    if window_s is not None:
        a, b = (float(v) for v in window_s)
        if not (math.isfinite(a) and math.isfinite(b) and b > a):
            raise ValueError(f"window_s must be (start, end) with end > start [s], got {window_s}")
        return a, b
    start = t0
    mism = log.transitions["mismatch"] if log.transitions.size else np.zeros(0, bool)
    if np.any(mism):
        # Centre on the trouble: the first mismatch, with some context before it.
        start = max(t0, float(log.transitions["time_s"][mism][0]) - _CONTEXT_S)
    return start, min(t1, start + span_s) if t1 > start else start + span_s


def plot_ca_timeline(
    log: RolloutLog, window_s: tuple[float, float] | None = None, span_s: float = 6.0
) -> Figure:
    """Both legs' CA codes over time (paper Figs. 1 and 4).

    A step plot per leg of its sub-phase (y axis: the 8 names with the leg's 4-bit codes;
    the high bit is the leg, 0 left, 1 right). Transitions are marked by cause (clock,
    event, rule); transitions where the CA's prediction differed from the code it took are
    highlighted in red, with the predicted code marked.

    Args:
        log: The rollout log.
        window_s: (start, end) time window [s]; by default ``span_s`` seconds from the start,
            or from a second before the first prediction mismatch if there is one.
        span_s: Length of the default window [s], > 0.

    Raises:
        NotEnoughDataError: The log has no ``/ca/phase`` messages (no CA codes).
        ValueError: A bad ``window_s`` or ``span_s``.
    """
    if not (isinstance(span_s, (int, float)) and math.isfinite(span_s) and span_s > 0):
        raise ValueError(f"span_s = {span_s!r} is out of range; valid: a number > 0 [s]")
    if log.phase_time_s.size == 0 or not np.any(log.phase_code >= 0):
        raise NotEnoughDataError("the log has no /ca/phase messages: there is no CA to show")
    a, b = _timeline_window(log, window_s, float(span_s))
    tr = log.transitions
    n_mism_all = int(np.count_nonzero(tr["mismatch"])) if tr.size else 0
    with plot_style():
        fig = new_figure(11.0, 6.4)
        axes = fig.subplots(2, 1, sharex=True)
        for k, (ax, leg) in enumerate(zip(axes, C.LEGS, strict=True)):
            _draw_leg(ax, log, k, leg, a, b)
        axes[-1].set_xlim(a, b)
        axes[-1].set_xlabel("simulation time [s]")
        _add_legend(fig)
        shown = int(np.count_nonzero(tr["mismatch"] & (tr["time_s"] >= a) & (tr["time_s"] <= b)))
        fig.suptitle(
            f"CA states over time, {a:.1f} to {b:.1f} s; prediction mismatches: {shown} shown, "
            f"{n_mism_all} in the log\n{log_title(log)}",
            fontsize=11,
        )
    return fig


def _draw_leg(ax: Any, log: RolloutLog, k: int, leg: str, a: float, b: float) -> None:
    """One leg's panel over the window ``a``..``b`` [s]."""
    ax.grid(axis="x", visible=False)
    # Faint rows in the sub-phase colours make the levels easy to read across.
    for s in range(8):
        ax.axhspan(s - 0.5, s + 0.5, color=SUB_PHASE_COLOURS[s], alpha=0.08, lw=0)
    times = log.phase_time_s
    codes = log.phase_code[:, k].astype(np.int64)
    # Extend the last code to the end of the log, as a step plot holds it.
    tt = np.concatenate([times, [max(b, times[-1])]])
    cc = np.concatenate([codes, codes[-1:]])
    valid = cc >= 0
    ax.step(
        tt[valid], cc[valid] & SUB_PHASE_MASK, where="post", color=LEG_DARK_COLOURS[leg], lw=1.6
    )
    tr = log.transitions
    rows = tr[tr["leg"] == leg] if tr.size else tr
    rows = rows[(rows["time_s"] >= a) & (rows["time_s"] <= b)] if rows.size else rows
    _draw_transitions(ax, rows)
    _draw_mismatches(ax, rows[rows["mismatch"]] if rows.size else rows)
    base = 8 * k
    ax.set_yticks(
        range(8),
        [f"{n}  {base + s:04b} ({base + s})" for s, n in enumerate(SUB_PHASE_NAMES)],
    )
    for s, label in enumerate(ax.get_yticklabels()):
        label.set_color(SUB_PHASE_COLOURS[s])
        label.set_fontweight("bold")
    ax.set_ylim(-0.6, 7.6)
    ax.set_ylabel(f"{leg} leg CA state")
    ax.set_title(f"{leg.capitalize()} leg (leg bit {k})", loc="left", color=LEG_DARK_COLOURS[leg])


def _draw_transitions(ax: Any, rows: np.ndarray) -> None:
    """A marker per transition at the code it went to, by cause (diamond: any other cause)."""
    for cause, (marker, face, _) in _CAUSE_MARKERS.items():
        sel = rows[rows["cause"] == cause] if rows.size else rows
        if sel.size:
            ax.plot(
                sel["time_s"],
                sel["to_code"] & SUB_PHASE_MASK,
                ls="none",
                marker=marker,
                ms=6,
                mfc=face,
                mec="black",
                mew=0.9,
                zorder=4,
            )
    other = rows[~np.isin(rows["cause"], list(_CAUSE_MARKERS))] if rows.size else rows
    if other.size:
        ax.plot(
            other["time_s"],
            other["to_code"] & SUB_PHASE_MASK,
            ls="none",
            marker="D",
            ms=5,
            mfc="0.8",
            mec="black",
            zorder=4,
        )


def _draw_mismatches(ax: Any, bad: np.ndarray) -> None:
    """A red line at each mispredicted transition, and an X at the code the CA predicted."""
    for row in bad:
        ax.axvline(row["time_s"], color=_MISMATCH_COLOUR, lw=1.2, alpha=0.6, zorder=1)
        if row["predicted_code"] >= 0:
            ax.plot(
                row["time_s"],
                row["predicted_code"] & SUB_PHASE_MASK,
                ls="none",
                marker="X",
                ms=9,
                color=_MISMATCH_COLOUR,
                mec="white",
                mew=0.6,
                zorder=5,
            )


def _add_legend(fig: Figure) -> None:
    handles: list[Any] = [
        Line2D([], [], ls="none", marker=mk, mfc=face, mec="black", ms=6, label=label)
        for mk, face, label in _CAUSE_MARKERS.values()
    ]
    handles.append(
        Line2D(
            [],
            [],
            ls="-",
            color=_MISMATCH_COLOUR,
            marker="X",
            ms=8,
            alpha=0.8,
            label="prediction mismatch (X: code the CA predicted)",
        )
    )
    fig.legend(handles=handles, loc="outside lower center", ncol=4, title="transition cause")
