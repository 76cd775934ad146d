"""Offline figures of a rollout log (issue 7).

Every figure function takes a loaded :class:`~ca_biped.logs.reader.RolloutLog` (or the
arrays it holds) and returns a :class:`matplotlib.figure.Figure`. Figures are built with
the object-oriented API (no ``pyplot``), so they never need a display, never change the
global backend and are not kept alive by a figure manager.

The figures follow Semwal, Gaud & Nandi, "Human Gait State Prediction Using Cellular
Automata and Classification Using ELM":

* :func:`plot_phase_portraits` - hip and knee angle against angular velocity (Fig. 6);
* :func:`plot_stick_diagram` - the planar body at regular intervals over a stride (Fig. 3);
* :func:`plot_human_comparison` - hip, knee and ankle over the normalised gait cycle
  against the normative band of Schwartz, Rozumalski & Trost (2008) (Fig. 5);
* :func:`plot_error_analysis` - RMSE, MAE, Pearson r and Spearman rho per joint
  (Section 4), with :func:`analyse_errors` and :func:`write_error_tables` for the numbers;
* :func:`plot_ca_timeline` - both legs' CA codes over time with the transition causes
  (Figs. 1 and 4).

Gait cycles come from the feet's contact forces exactly as in :mod:`ca_biped.analysis.gait_metrics`
(same events, same debounce, same resampling, same leading strides left out), so the
figures and the walking targets of issue 4 report the same numbers.

:func:`plot_log` draws every figure it can for one log and says why it skipped the others.
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Final, NamedTuple

import matplotlib as mpl
import mujoco
import numpy as np
import numpy.typing as npt
from matplotlib import patheffects
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Rectangle

from ca_biped import constants as C
from ca_biped.analysis.gait_events import detect_gait_events
from ca_biped.analysis.gait_metrics import (
    CYCLE_PCT,
    GaitMetrics,
    JointComparison,
    compute_gait_metrics,
    normalise_strides,
)
from ca_biped.ca.rules import SubPhase
from ca_biped.control.reference import (
    CITATION,
    JOINTS,
    PERRY_BOUNDARIES_PCT,
    SPEED_CLASSES,
    load_normative,
)
from ca_biped.exceptions import CaBipedError, LogFormatError, ModelError, NotEnoughDataError
from ca_biped.logs.reader import RolloutLog, load_log, read_attachment
from ca_biped.sim.model import build_model

__all__ = [
    "FIGURE_NAMES",
    "FORMATS",
    "LEG_COLOURS",
    "SKIP_STRIDES",
    "STYLE_RC",
    "SUB_PHASE_COLOURS",
    "SUB_PHASE_NAMES",
    "ErrorAnalysis",
    "GaitCycles",
    "PlotResult",
    "analyse_errors",
    "extract_gait_cycles",
    "format_error_table",
    "plot_ca_timeline",
    "plot_error_analysis",
    "plot_human_comparison",
    "plot_log",
    "plot_phase_portraits",
    "plot_stick_diagram",
    "plot_style",
    "save_figure",
    "write_error_tables",
]

# ----------------------------------------------------------------------------- style

#: Output formats :func:`save_figure` and :func:`plot_log` accept.
FORMATS: Final = ("png", "svg", "pdf")
#: Resolution of raster output [dots per inch]; print journals ask for 150-300.
DEFAULT_DPI: Final = 200
#: Leading strides of each leg treated as the start-up transient: drawn grey in the phase
#: portraits and left out of every mean, as in ``compute_gait_metrics``.
SKIP_STRIDES: Final = 2

#: Matplotlib settings shared by every figure (used through :func:`plot_style`).
STYLE_RC: Final[dict[str, Any]] = {
    "font.family": "DejaVu Sans",
    "font.size": 10.0,
    "axes.titlesize": 11.0,
    "axes.titleweight": "bold",
    "axes.labelsize": 10.0,
    "xtick.labelsize": 9.0,
    "ytick.labelsize": 9.0,
    "legend.fontsize": 9.0,
    "legend.frameon": False,
    "axes.grid": True,
    "grid.color": "0.85",
    "grid.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.axisbelow": True,
    "lines.linewidth": 1.5,
    "lines.solid_capstyle": "round",
    "figure.dpi": 100.0,
    "savefig.dpi": DEFAULT_DPI,
    "savefig.facecolor": "white",
    "figure.facecolor": "white",
    # Embed TrueType in PDFs: Type 3 fonts are rejected by many journals.
    "pdf.fonttype": 42,
    "svg.fonttype": "path",
}

#: Leg colours, the RGB of the model's left (blue) and right (orange) leg geoms.
LEG_COLOURS: Final[dict[str, tuple[float, float, float]]] = {
    "left": (0.3, 0.6, 0.9),
    "right": (0.9, 0.45, 0.3),
}
# Darker versions for thin lines and text, which need more contrast on white.
_LEG_DARK: Final = {
    "left": (0.12, 0.38, 0.68),
    "right": (0.75, 0.30, 0.12),
}
SUB_PHASE_NAMES: Final = tuple(p.name for p in SubPhase)
#: One fixed colour per Perry sub-phase (index = 3-bit code): stance warm, swing cool, in
#: gait-cycle order, so neighbouring sub-phases have neighbouring hues.
SUB_PHASE_COLOURS: Final = (
    "#a50026",  # IC
    "#e8602c",  # LR
    "#f9a73e",  # MSt
    "#d8b400",  # TSt
    "#8fbf3f",  # PSw
    "#1a9850",  # ISw
    "#2b83ba",  # MSw
    "#5e4fa2",  # TSw
)
_TRANSIENT_COLOUR: Final = "0.72"
_NO_PHASE_COLOUR: Final = "0.45"
_REFERENCE_COLOUR: Final = "0.55"
_SIM_COLOUR: Final = "#1b4f8a"
_MISMATCH_COLOUR: Final = "#d62728"
_CAUSE_MARKERS: Final = {
    "clock": ("o", "white", "clock (sub-phase timer)"),
    "event": ("^", "black", "event (heel strike / toe-off)"),
    "rule": ("s", "0.55", "rule (contralateral leg)"),
}


@contextmanager
def plot_style() -> Iterator[None]:
    """Context in which figures get the package's style (:data:`STYLE_RC`)."""
    with mpl.rc_context(dict(STYLE_RC)):  # type: ignore[arg-type]  # keys checked by mpl
        yield


def _new_figure(width_in: float, height_in: float) -> Figure:
    return Figure(figsize=(width_in, height_in), layout="constrained")


def save_figure(
    fig: Figure, path: str | Path, fmt: str | None = None, dpi: int = DEFAULT_DPI
) -> Path:
    """Write a figure as PNG, SVG or PDF.

    Args:
        fig: The figure.
        path: Output file; its suffix gives the format unless ``fmt`` is given.
        fmt: ``"png"``, ``"svg"`` or ``"pdf"``.
        dpi: Raster resolution [dots per inch], 150..1200 (also the PDF/SVG image DPI).

    Returns:
        The written path.

    Raises:
        ValueError: Unknown format or a resolution out of range.
    """
    p = Path(path)
    kind = (fmt or p.suffix.lstrip(".")).lower()
    if kind not in FORMATS:
        raise ValueError(f"unknown figure format {kind!r}; valid: {', '.join(FORMATS)}")
    if isinstance(dpi, bool) or not isinstance(dpi, int) or not 150 <= dpi <= 1200:
        raise ValueError(f"dpi = {dpi!r} is out of range; valid: an integer 150 to 1200")
    # No creation dates in vector output, so regenerated figures are byte-identical.
    metadata = {"png": None, "svg": {"Date": None}, "pdf": {"CreationDate": None}}[kind]
    with plot_style():
        fig.savefig(p, format=kind, dpi=dpi, metadata=metadata)
    return p


def _sub_phase(code: np.ndarray) -> np.ndarray:
    """Sub-phase 0..7 of CA codes; -1 where there is no code."""
    c = np.asarray(code, dtype=np.int64)
    return np.where(c >= 0, c & 0b0111, -1)


def _phase_colour(sub: int) -> str:
    return SUB_PHASE_COLOURS[sub] if 0 <= sub < 8 else _NO_PHASE_COLOUR


def _phase_handles() -> list[Patch]:
    return [
        Patch(facecolor=SUB_PHASE_COLOURS[k], edgecolor="none", label=f"{name}")
        for k, name in enumerate(SUB_PHASE_NAMES)
    ]


def _speed_class(log: RolloutLog) -> str:
    value = log.run.get("speed_class", "Free")
    return value if value in SPEED_CLASSES else "Free"


def _log_title(log: RolloutLog) -> str:
    run = log.run
    parts = [log.path.name]
    if run.get("speed_class"):
        parts.append(f"speed class {run['speed_class']}")
    slope = run.get("slope_deg")
    if slope not in (None, 0, 0.0):
        parts.append(f"slope {slope:g} deg")
    push = run.get("push")
    if isinstance(push, dict):
        parts.append(f"push {push.get('force_n', 0):g} N at {push.get('start_s', 0):g} s")
    parts.append(log.termination)
    return " | ".join(parts)


# ----------------------------------------------------------------------------- gait cycles


class GaitCycles(NamedTuple):
    """Force-based strides of both legs, raw and normalised to :data:`CYCLE_PCT`.

    Index 0 is the left leg, 1 the right. Stride ``i`` of a leg runs from its heel strike
    ``i`` to heel strike ``i + 1``; the first ``skip_strides`` strides are the transient.
    """

    heel_strikes_s: tuple[np.ndarray, np.ndarray]  # per leg [s]
    angle_cycles_rad: tuple[np.ndarray, np.ndarray]  # (n_strides, 3, len(CYCLE_PCT))
    velocity_cycles_rad_s: tuple[np.ndarray, np.ndarray]  # same shape [rad/s]
    skip_strides: int

    def n_strides(self, leg: int) -> int:
        """Complete strides of a leg (0 left, 1 right), transient included."""
        return int(self.angle_cycles_rad[leg].shape[0])

    def converged(self, leg: int) -> slice:
        """Stride indices of a leg after the transient (all strides if none are left)."""
        return slice(self.skip_strides if self.n_strides(leg) > self.skip_strides else 0, None)


def extract_gait_cycles(
    time_s: npt.ArrayLike,
    joint_positions_rad: npt.ArrayLike,
    joint_velocities_rad_s: npt.ArrayLike,
    foot_normal_force_n: npt.ArrayLike,
    skip_strides: int = SKIP_STRIDES,
) -> GaitCycles:
    """Cut a walk into strides at the heel strikes and resample each onto 0..100 %.

    Heel strikes are the feet's vertical force rising through the contact threshold
    (:func:`ca_biped.analysis.gait_events.detect_gait_events` with
    :data:`ca_biped.analysis.gait_metrics.EVENT_DEBOUNCE_S`); each stride is resampled with
    :func:`ca_biped.analysis.gait_metrics.normalise_strides`, so 0 % is a heel strike and 100 % the
    next heel strike of the same leg.

    Args:
        time_s: (n,) sample times [s], strictly increasing.
        joint_positions_rad: (n, 6) joint angles in ``constants.JOINT_NAMES`` order [rad].
        joint_velocities_rad_s: (n, 6) joint angular velocities [rad/s].
        foot_normal_force_n: (n, 2) vertical ground reaction on the left/right foot [N].
        skip_strides: Leading strides per leg that count as the transient, >= 0.

    Raises:
        NotEnoughDataError: Fewer than two samples.
        ValueError: Bad shapes or a negative ``skip_strides``.
    """
    t = np.asarray(time_s, dtype=np.float64)
    q = np.asarray(joint_positions_rad, dtype=np.float64)
    qd = np.asarray(joint_velocities_rad_s, dtype=np.float64)
    f = np.asarray(foot_normal_force_n, dtype=np.float64)
    if isinstance(skip_strides, bool) or not isinstance(skip_strides, int) or skip_strides < 0:
        raise ValueError(f"skip_strides must be an integer >= 0, got {skip_strides!r}")
    if t.ndim != 1 or t.size < 2:
        raise NotEnoughDataError(f"need at least 2 samples to find strides, got {t.size}")
    n_joints = len(C.JOINT_NAMES)
    for name, arr, width in (
        ("joint_positions_rad", q, n_joints),
        ("joint_velocities_rad_s", qd, n_joints),
        ("foot_normal_force_n", f, 2),
    ):
        if arr.shape != (t.size, width):
            raise ValueError(f"{name} must have shape ({t.size}, {width}), got {arr.shape}")
    strikes = []
    angles = []
    rates = []
    for leg in (0, 1):
        hs = detect_gait_events(t, f[:, leg]).heel_strikes_s
        cols = slice(3 * leg, 3 * leg + 3)
        strikes.append(hs)
        angles.append(normalise_strides(t, q[:, cols], hs))
        rates.append(normalise_strides(t, qd[:, cols], hs))
    return GaitCycles(
        (strikes[0], strikes[1]), (angles[0], angles[1]), (rates[0], rates[1]), skip_strides
    )


def _log_cycles(log: RolloutLog) -> GaitCycles:
    if log.n_samples < 2:
        raise NotEnoughDataError(f"the log has {log.n_samples} state samples; need at least 2")
    return extract_gait_cycles(
        log.time_s, log.joint_positions, log.joint_velocities, log.foot_normal_force
    )


def _log_metrics(log: RolloutLog) -> GaitMetrics:
    """``compute_gait_metrics`` of a log, with a reason in the error when it cannot."""
    if log.n_samples < 2:
        raise NotEnoughDataError(f"the log has {log.n_samples} state samples; need at least 2")
    try:
        return compute_gait_metrics(
            log.time_s,
            log.joint_positions,
            log.foot_normal_force,
            log.base_state[:, 0],
            speed_class=_speed_class(log),
            skip_strides=SKIP_STRIDES,
        )
    except NotEnoughDataError as exc:
        raise NotEnoughDataError(
            f"too few complete strides for a mean gait cycle ({exc}); the log covers "
            f"{log.time_s[-1] - log.time_s[0]:.2f} s and ended {log.termination!r}"
        ) from None


# ----------------------------------------------------------------------------- figure 1


def plot_phase_portraits(log: RolloutLog, cycles: GaitCycles | None = None) -> Figure:
    """Hip and knee phase portraits of both legs (paper Fig. 6).

    Joint angle [deg] against angular velocity [deg/s], one panel per joint and leg. Every
    complete stride (heel strike to heel strike) is drawn, coloured by the leg's CA
    sub-phase at each sample; the transient strides are light grey and later strides get
    more opaque, so the orbit is seen to settle. The mean limit cycle (mean over the
    normalised converged strides, drawn when there are at least two) is drawn on top in
    black, its heel strike marked.

    Raises:
        NotEnoughDataError: Neither leg has a complete stride.
    """
    cyc = _log_cycles(log) if cycles is None else cycles
    if cyc.n_strides(0) == 0 and cyc.n_strides(1) == 0:
        raise NotEnoughDataError(
            "no complete stride (two heel strikes of one leg) in the log "
            f"({log.time_s[-1] - log.time_s[0]:.2f} s, ended {log.termination!r})"
        )
    t = log.time_s
    q = np.degrees(log.joint_positions)
    qd = np.degrees(log.joint_velocities)
    sub = _sub_phase(log.ca_code)
    have_ca = bool(np.any(sub >= 0))
    drew_transient = False
    drew_mean = False
    with plot_style():
        fig = _new_figure(10.0, 8.4)
        axes = fig.subplots(2, 2)
        for col, leg in enumerate(C.LEGS):
            hs = cyc.heel_strikes_s[col]
            hs = hs[(hs >= t[0]) & (hs <= t[-1])]
            n = cyc.n_strides(col)
            conv = cyc.converged(col)
            n_conv = n - conv.start
            for row, kind in enumerate(("hip", "knee")):
                ax = axes[row, col]
                j = 3 * col + row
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
                for i in range(n):
                    mask = (t >= hs[i]) & (t <= hs[i + 1])
                    if np.count_nonzero(mask) < 2:
                        continue
                    points = np.stack([q[mask, j], qd[mask, j]], axis=1)
                    segs = list(np.stack([points[:-1], points[1:]], axis=1))
                    if i < conv.start:
                        drew_transient = True
                        lc = LineCollection(
                            segs, colors=_TRANSIENT_COLOUR, linewidths=0.9, zorder=1
                        )
                    else:
                        # Later strides more opaque: the converged orbit stands out.
                        k = i - conv.start
                        alpha = 0.3 + 0.55 * k / (n_conv - 1) if n_conv > 1 else 0.85
                        colours = [_phase_colour(int(s)) for s in sub[mask, col][:-1]]
                        lc = LineCollection(
                            segs, colors=colours, linewidths=1.0, alpha=alpha, zorder=2
                        )
                    ax.add_collection(lc)
                mean_q = mean_qd = np.zeros(0)
                if n_conv >= 2:  # the mean of one stride is that stride: nothing to add
                    drew_mean = True
                    mean_q = np.degrees(cyc.angle_cycles_rad[col][conv, row].mean(axis=0))
                    mean_qd = np.degrees(cyc.velocity_cycles_rad_s[col][conv, row].mean(axis=0))
                    halo = [patheffects.withStroke(linewidth=4.0, foreground="white")]
                    ax.plot(mean_q, mean_qd, color="black", lw=2.0, zorder=4, path_effects=halo)
                    ax.plot(
                        mean_q[0],
                        mean_qd[0],
                        marker="o",
                        ms=7,
                        mfc="white",
                        mec="black",
                        mew=1.5,
                        zorder=5,
                        linestyle="none",
                    )
                if n > 0:
                    # Limits from the converged strides: a wild first step must not
                    # shrink the settled orbit to a dot.
                    lo = np.searchsorted(t, hs[conv.start])
                    sel = slice(lo, np.searchsorted(t, hs[n], side="right"))
                    _pad_limits(ax, q[sel, j], qd[sel, j], mean_q, mean_qd)
                ax.axhline(0.0, color="0.6", lw=0.6, zorder=0)
                ax.set_title(f"{leg.capitalize()} {kind}", color=_LEG_DARK[leg])
                ax.set_xlabel(f"{kind} angle [deg]")
                ax.set_ylabel(f"{kind} angular velocity [deg/s]")
        handles: list[Any] = _phase_handles() if have_ca else []
        if not have_ca:
            handles.append(Line2D([], [], color=_NO_PHASE_COLOUR, label="strides (no CA codes)"))
        if drew_transient:
            label = f"first {cyc.skip_strides} strides"
            handles.append(Line2D([], [], color=_TRANSIENT_COLOUR, lw=1.5, label=label))
        if drew_mean:
            handles += [
                Line2D([], [], color="black", lw=2.0, label="mean limit cycle"),
                Line2D(
                    [], [], color="black", marker="o", mfc="white", ls="none", label="heel strike"
                ),
            ]
        fig.legend(
            handles=handles,
            loc="outside lower center",
            ncol=6,
            title="CA sub-phase" if have_ca else None,
            handlelength=1.6,
            columnspacing=1.2,
        )
        fig.suptitle(
            f"Hip and knee phase portraits, {cyc.n_strides(0)} left / {cyc.n_strides(1)} "
            f"right strides\n{_log_title(log)}",
            fontsize=11,
        )
    return fig


def _pad_limits(ax: Any, *series: np.ndarray, pad: float = 0.06) -> None:
    xs = np.concatenate([series[0], series[2]])
    ys = np.concatenate([series[1], series[3]])
    xs, ys = xs[np.isfinite(xs)], ys[np.isfinite(ys)]
    if xs.size == 0 or ys.size == 0:
        return
    for setter, v in ((ax.set_xlim, xs), (ax.set_ylim, ys)):
        lo, hi = float(v.min()), float(v.max())
        span = max(hi - lo, 1e-6)
        setter(lo - pad * span, hi + pad * span)


# ----------------------------------------------------------------------------- figure 2


class _Pose(NamedTuple):
    """Planar (x, z) points of one pose [m]."""

    shoulder: np.ndarray
    hip: np.ndarray
    head: np.ndarray
    head_radius: float
    knee: tuple[np.ndarray, np.ndarray]
    ankle: tuple[np.ndarray, np.ndarray]
    heel: tuple[np.ndarray, np.ndarray]
    toe: tuple[np.ndarray, np.ndarray]


def _model_for(log: RolloutLog) -> mujoco.MjModel:
    """The model the log was recorded with (its attachment), else the default model."""
    name = str(log.run.get("model_file") or "biped.xml")
    if name in log.attachments:
        try:
            xml = read_attachment(log.path, name).decode("utf-8")
            model = mujoco.MjModel.from_xml_string(xml)
        except (LogFormatError, UnicodeDecodeError, ValueError):
            model = build_model()
    else:
        model = build_model()
    if model.nq != log.qpos.shape[1]:
        raise NotEnoughDataError(
            f"the log's qpos has {log.qpos.shape[1]} columns but the model has nq = {model.nq}"
        )
    return model


class _Kinematics:
    """Forward kinematics of logged poses through MuJoCo (``mj_kinematics``)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self.data = mujoco.MjData(model)

        def body(name: str) -> int:
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
            if i < 0:
                raise ModelError(f"the model has no body {name!r}")
            return int(i)

        def geom(name: str) -> int:
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
            if i < 0:
                raise ModelError(f"the model has no geom {name!r}")
            return int(i)

        self.trunk = body(C.TRUNK_BODY)
        self.shank = tuple(body(b) for b in C.SEGMENT_BODIES["shank"])
        self.foot = tuple(body(b) for b in C.FOOT_BODIES)
        self.heel = tuple(geom(g) for g in C.HEEL_GEOMS)
        self.toe = tuple(geom(g) for g in C.TOE_GEOMS)
        self.torso = geom("torso")
        self.head = geom("head")

    def pose(self, qpos: np.ndarray) -> _Pose:
        m, d = self.model, self.data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)

        def xz(v: np.ndarray) -> np.ndarray:
            return np.array([v[0], v[2]])

        # Shoulder: the end of the torso capsule farther from the hip. The capsule's axis
        # is its local z, whose sign MuJoCo may flip when it compiles a fromto.
        axis = d.geom_xmat[self.torso].reshape(3, 3)[:, 2] * m.geom_size[self.torso, 1]
        ends = (d.geom_xpos[self.torso] + axis, d.geom_xpos[self.torso] - axis)
        hip = d.xpos[self.trunk]
        top = max(ends, key=lambda e: float(np.linalg.norm(e - hip)))
        return _Pose(
            shoulder=xz(top),
            hip=xz(d.xpos[self.trunk]),
            head=xz(d.geom_xpos[self.head]),
            head_radius=float(m.geom_size[self.head, 0]),
            knee=(xz(d.xpos[self.shank[0]]), xz(d.xpos[self.shank[1]])),
            ankle=(xz(d.xpos[self.foot[0]]), xz(d.xpos[self.foot[1]])),
            heel=(xz(d.geom_xpos[self.heel[0]]), xz(d.geom_xpos[self.heel[1]])),
            toe=(xz(d.geom_xpos[self.toe[0]]), xz(d.geom_xpos[self.toe[1]])),
        )


def _stick_window(log: RolloutLog, cycles: GaitCycles, n_strides: int) -> tuple[float, float, str]:
    """Time window [s] of the stick diagram and its caption.

    ``n_strides`` left strides after the transient; for a fallen rollout the same length
    of time ending at the fall, which is what a reader of such a log wants to see.
    """
    t0, t1 = float(log.time_s[0]), float(log.time_s[-1])
    hs = cycles.heel_strikes_s[0]
    hs = hs[(hs >= t0) & (hs <= t1)]
    n_avail = len(hs) - 1
    if log.termination == "fell":
        start = max(t0, t1 - n_strides * _mean_stride_s(cycles))
        reason = (log.result or {}).get("reason") or "fall"
        return start, t1, f"the last {t1 - start:.2f} s, ending in the fall ({reason})"
    if n_avail >= 1:
        first = min(cycles.skip_strides, max(n_avail - n_strides, 0))
        last = min(first + n_strides, n_avail)
        k = last - first
        label = f"{k} left stride{'s' if k != 1 else ''} from the heel strike at {hs[first]:.2f} s"
        return float(hs[first]), float(hs[last]), label
    # No complete stride: show what there is (at most about one stride's time).
    end = min(t1, t0 + _mean_stride_s(cycles))
    return t0, end, f"no complete stride in the log: {t0:.2f} to {end:.2f} s"


def plot_stick_diagram(
    log: RolloutLog,
    n_strides: int = 2,
    frames_per_stride: int = 8,
    cycles: GaitCycles | None = None,
) -> Figure:
    """Stick diagram of the planar body over one or more strides (paper Fig. 3).

    Body points come from the logged ``qpos`` through MuJoCo forward kinematics of the
    model attached to the log (the default model if it has none): trunk from the hip to the
    top of the torso with the head, thighs, shanks and feet (ankle, heel and toe sphere
    centres). Poses are drawn at regular time intervals from a left heel strike after the
    transient; the left leg is blue, the right orange. Under the ground line, a band per leg
    shows its CA sub-phase at each point of the walk (positioned by the hip's x).

    Args:
        log: The rollout log.
        n_strides: Left strides to cover, 1..4.
        frames_per_stride: Poses per stride, 4..40.
        cycles: The log's gait cycles, if already computed.

    Raises:
        NotEnoughDataError: No state samples, or qpos that does not fit the model.
        ValueError: ``n_strides`` or ``frames_per_stride`` out of range.
    """
    if isinstance(n_strides, bool) or not isinstance(n_strides, int) or not 1 <= n_strides <= 4:
        raise ValueError(f"n_strides = {n_strides!r} is out of range; valid: 1 to 4")
    if (
        isinstance(frames_per_stride, bool)
        or not isinstance(frames_per_stride, int)
        or not 4 <= frames_per_stride <= 40
    ):
        raise ValueError(f"frames_per_stride = {frames_per_stride!r} is out of range; valid: 4-40")
    if log.n_samples < 2:
        raise NotEnoughDataError(f"the log has {log.n_samples} state samples; need at least 2")
    cyc = _log_cycles(log) if cycles is None else cycles
    kin = _Kinematics(_model_for(log))
    start, end, caption = _stick_window(log, cyc, n_strides)
    t = log.time_s
    inside = np.flatnonzero((t >= start - 1e-9) & (t <= end + 1e-9))
    if inside.size < 2:
        raise NotEnoughDataError(f"fewer than 2 samples between {start:.3f} and {end:.3f} s")
    covered = max(round((end - start) / max(_mean_stride_s(cyc), 1e-6)), 1)
    frame_times = np.linspace(start, end, covered * frames_per_stride + 1)
    frames = np.unique(np.clip(np.searchsorted(t, frame_times), inside[0], inside[-1]))
    poses = [kin.pose(log.qpos[i]) for i in frames]
    hip_x = np.array([kin.pose(log.qpos[i]).hip[0] for i in inside])
    slope = math.radians(float(log.run.get("slope_deg") or 0.0))

    points = np.array(
        [v for q in poses for v in (q.hip, q.shoulder, *q.knee, *q.ankle, *q.heel, *q.toe)]
    )
    heads = np.array([[q.head[0] - q.head_radius, q.head[0] + q.head_radius] for q in poses])
    x_lo = float(min(points[:, 0].min(), hip_x.min(), heads.min())) - 0.12
    x_hi = float(max(points[:, 0].max(), hip_x.max(), heads.max())) + 0.12
    gx = np.array([x_lo, x_hi])
    ground = gx * math.tan(slope)
    band_h = 0.07
    band_top = float(ground.min()) - 0.04
    y_lo = band_top - 2 * (band_h + 0.015) - 0.03
    y_hi = max(q.head[1] + q.head_radius for q in poses) + 0.06
    # Equal aspect with a layout in inches: the figure is sized to the data, so there are
    # no empty margins, and nothing depends on a layout engine resizing a fixed-aspect axes.
    x_span, y_span = x_hi - x_lo + 0.15, y_hi - y_lo
    ax_h = 3.9
    ax_w = ax_h * x_span / y_span
    if not 6.4 <= ax_w <= 14.0:
        ax_w = min(max(ax_w, 6.4), 14.0)
        ax_h = ax_w * y_span / x_span
    left_in, right_in, top_in = 0.85, 0.25, 0.75
    legend_rows = 1 if ax_w + left_in + right_in >= 11.5 else 2
    bottom_in = 0.5 + 0.26 * legend_rows + 0.12
    width_in = ax_w + left_in + right_in
    height_in = ax_h + bottom_in + top_in
    with plot_style():
        fig = Figure(figsize=(width_in, height_in))
        ax = fig.add_axes(
            (left_in / width_in, bottom_in / height_in, ax_w / width_in, ax_h / height_in)
        )
        ax.grid(False)
        for p in poses:
            _draw_leg(ax, p, 0, alpha=0.9)  # far leg first
            # Trunk up to the shoulder, then a thinner neck to the head.
            ax.plot(*np.stack([p.hip, p.shoulder]).T, color="0.25", lw=2.2, zorder=3)
            ax.plot(*np.stack([p.shoulder, p.head]).T, color="0.25", lw=1.0, zorder=3)
            ax.add_patch(
                Circle(
                    tuple(p.head),
                    p.head_radius,
                    facecolor="0.95",
                    edgecolor="0.3",
                    lw=0.9,
                    zorder=3,
                )
            )
            _draw_leg(ax, p, 1, alpha=0.9)
            ax.plot(*p.hip, marker="o", ms=3.5, color="0.25", zorder=5)
        ax.plot(gx, ground, color="0.2", lw=1.2, zorder=2)
        ax.fill_between(gx, ground, band_top + 0.02, color="0.9", zorder=1, lw=0)
        # Sub-phase bands: CA code of each leg against the hip's forward position.
        sub = _sub_phase(log.ca_code[inside])
        for k, leg in enumerate(C.LEGS):
            y0 = band_top - (k + 1) * (band_h + 0.015)
            _draw_phase_band(ax, hip_x, sub[:, k], y0, band_h)
            ax.text(
                float(hip_x.min()) - 0.02,
                y0 + band_h / 2,
                leg,
                ha="right",
                va="center",
                color=_LEG_DARK[leg],
                fontsize=8.5,
                fontweight="bold",
            )
        ax.set_xlim(x_lo - 0.15, x_hi)
        ax.set_ylim(y_lo, y_hi)
        ax.set_aspect("equal")
        ax.set_xlabel("forward position x [m]")
        ax.set_ylabel("height z [m]")
        fig.legend(
            handles=[
                Line2D([], [], color=_LEG_DARK["left"], lw=2.2, label="left leg"),
                Line2D([], [], color=_LEG_DARK["right"], lw=2.2, label="right leg"),
                Line2D([], [], color="0.25", lw=2.0, label="trunk and head"),
                *_phase_handles(),
            ],
            loc="lower center",
            bbox_to_anchor=(0.5, 0.06 / height_in),
            ncol=11 if legend_rows == 1 else 6,
            handlelength=1.4,
            columnspacing=1.0,
        )
        step_ms = 1000.0 * (end - start) / max(len(frame_times) - 1, 1)
        fig.suptitle(
            f"Stick diagram, a pose every {step_ms:.0f} ms\n{caption}\n{_log_title(log)}",
            fontsize=10.5,
            y=1.0 - 0.06 / height_in,
            va="top",
        )
    return fig


def _mean_stride_s(cycles: GaitCycles) -> float:
    """Mean left stride time [s]; 1.2 s (a typical adult stride) without two heel strikes."""
    hs = cycles.heel_strikes_s[0]
    return float(np.mean(np.diff(hs))) if len(hs) >= 2 else 1.2


def _draw_leg(ax: Any, p: _Pose, k: int, alpha: float) -> None:
    leg = C.LEGS[k]
    colour = _LEG_DARK[leg]
    chain = np.stack([p.hip, p.knee[k], p.ankle[k]])
    ax.plot(chain[:, 0], chain[:, 1], color=colour, lw=1.8, alpha=alpha, zorder=2 + 2 * k)
    foot = np.stack([p.ankle[k], p.heel[k], p.toe[k], p.ankle[k]])
    ax.plot(foot[:, 0], foot[:, 1], color=colour, lw=1.3, alpha=alpha, zorder=2 + 2 * k)


def _runs(values: np.ndarray) -> list[tuple[int, int, int]]:
    """(start, stop, value) of each run of equal values (stop exclusive)."""
    if values.size == 0:
        return []
    cuts = np.flatnonzero(np.diff(values) != 0) + 1
    starts = np.concatenate([[0], cuts])
    stops = np.concatenate([cuts, [values.size]])
    return [(int(a), int(b), int(values[a])) for a, b in zip(starts, stops, strict=True)]


def _draw_phase_band(ax: Any, x: np.ndarray, sub: np.ndarray, y0: float, h: float) -> None:
    for a, b, s in _runs(sub):
        x0 = x[a]
        x1 = x[b] if b < x.size else x[-1]
        if x1 <= x0:
            continue
        ax.add_patch(
            Rectangle(
                (x0, y0),
                x1 - x0,
                h,
                facecolor=_phase_colour(s),
                edgecolor="white",
                lw=0.5,
                zorder=2,
            )
        )
        # A label only where it fits (about 0.035 m per character at this scale).
        name = SUB_PHASE_NAMES[s] if s >= 0 else "-"
        if x1 - x0 >= 0.035 * len(name) + 0.02:
            ax.text(
                (x0 + x1) / 2,
                y0 + h / 2,
                name,
                ha="center",
                va="center",
                fontsize=7.5,
                color="white" if s in (0, 5, 6, 7) else "black",
                zorder=3,
            )


# ----------------------------------------------------------------------------- figure 3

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
    RMSE as in :func:`analyse_errors`.

    Raises:
        NotEnoughDataError: Fewer than three heel strikes per leg after the transient.
    """
    m = _log_metrics(log) if metrics is None else metrics
    speed_class = _speed_class(log)
    ref = load_normative(speed_class)
    with plot_style():
        fig = _new_figure(7.4, 9.2)
        grid = fig.add_gridspec(4, 1, height_ratios=[0.22, 1, 1, 1])
        strip = fig.add_subplot(grid[0])
        axes = [fig.add_subplot(grid[i + 1]) for i in range(3)]
        for ax in axes[1:]:
            ax.sharex(axes[0])
        strip.sharex(axes[0])
        _draw_phase_strip(strip)
        for i, (ax, joint) in enumerate(zip(axes, JOINTS, strict=True)):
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
            ax.axvline(60.0, color="0.3", lw=0.9, ls="-", zorder=0, alpha=0.6)  # toe-off
            c = m.comparison[joint]
            ax.set_title(
                f"{joint.capitalize()}: r = {c.pearson_r:.3f}, RMSE = {c.rmse_deg:.1f} deg",
                loc="left",
                fontsize=10.5,
            )
            ax.set_ylabel(_JOINT_LABELS[joint])
            ax.grid(axis="x", visible=False)  # the sub-phase boundaries are the x guides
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
        fig.suptitle(f"Joint angles over the gait cycle\n{_log_title(log)}", fontsize=11)
    return fig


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
        white = k in (0, 5, 6, 7)
        if b - a >= 5:
            ax.text(
                (a + b) / 2,
                0.5,
                name,
                ha="center",
                va="center",
                fontsize=8.5,
                color="white" if white else "black",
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


# ----------------------------------------------------------------------------- figure 4


class ErrorAnalysis(NamedTuple):
    """Per-joint errors of the simulated mean cycle against the human mean (Section 4)."""

    speed_class: str
    n_cycles: int  # strides pooled into the simulated mean (both legs)
    joints: dict[str, JointComparison]  # hip, knee, ankle

    def as_rows(self) -> list[dict[str, Any]]:
        """One dict per joint: joint, rmse_deg, mae_deg, pearson_r, spearman_rho, ..."""
        return [
            {
                "joint": joint,
                "rmse_deg": c.rmse_deg,
                "mae_deg": c.mae_deg,
                "pearson_r": c.pearson_r,
                "spearman_rho": c.spearman_rho,
                "n_cycles": self.n_cycles,
                "speed_class": self.speed_class,
            }
            for joint, c in self.joints.items()
        ]


def analyse_errors(log: RolloutLog, metrics: GaitMetrics | None = None) -> ErrorAnalysis:
    """RMSE and MAE [deg], Pearson r and Spearman rho of each joint's mean cycle.

    The simulated mean cycle is that of :func:`ca_biped.analysis.gait_metrics.compute_gait_metrics`
    (both legs' strides after the first :data:`SKIP_STRIDES`, resampled to 0, 2, ..., 100 %);
    the human mean is the log's speed class of Schwartz et al. (2008), on the same grid.

    Raises:
        NotEnoughDataError: Too few strides for a mean cycle.
    """
    m = _log_metrics(log) if metrics is None else metrics
    return ErrorAnalysis(_speed_class(log), int(m.n_cycles), dict(m.comparison))


_TABLE_COLUMNS: Final = ("joint", "rmse_deg", "mae_deg", "pearson_r", "spearman_rho")


def format_error_table(analysis: ErrorAnalysis) -> str:
    """The error table as aligned plain text (for printing)."""
    head = f"{'joint':<6} {'RMSE [deg]':>11} {'MAE [deg]':>10} {'Pearson r':>10} {'Spearman':>9}"
    lines = [
        f"error analysis vs human {analysis.speed_class} mean, {analysis.n_cycles} strides",
        head,
    ]
    for joint, c in analysis.joints.items():
        lines.append(
            f"{joint:<6} {c.rmse_deg:>11.3f} {c.mae_deg:>10.3f} {c.pearson_r:>10.4f} "
            f"{c.spearman_rho:>9.4f}"
        )
    return "\n".join(lines)


def write_error_tables(analysis: ErrorAnalysis, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``error_analysis.csv`` and ``error_analysis.json`` (full float precision).

    Returns:
        The CSV and JSON paths.
    """
    out = Path(out_dir)
    csv_path = out / "error_analysis.csv"
    json_path = out / "error_analysis.json"
    rows = analysis.as_rows()
    with open(csv_path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})
    payload = {
        "description": (
            "Simulated mean gait cycle vs the human mean of the speed class, per joint; "
            "angles in degrees over 0, 2, ..., 100 % of the gait cycle."
        ),
        "reference": CITATION,
        "speed_class": analysis.speed_class,
        "n_cycles": analysis.n_cycles,
        "joints": {r["joint"]: {k: r[k] for k in _TABLE_COLUMNS[1:]} for r in rows},
    }
    json_path.write_text(json.dumps(payload, indent=1) + "\n", encoding="utf-8")
    return csv_path, json_path


def plot_error_analysis(analysis: ErrorAnalysis, title: str = "") -> Figure:
    """Bar charts of the error analysis: RMSE and MAE [deg], Pearson r and Spearman rho."""
    joints = list(analysis.joints)
    x = np.arange(len(joints))
    w = 0.36
    with plot_style():
        fig = _new_figure(9.0, 4.2)
        ax_err, ax_cor = fig.subplots(1, 2)
        pairs = (
            (ax_err, ("rmse_deg", "RMSE"), ("mae_deg", "MAE"), "{:.1f}"),
            (ax_cor, ("pearson_r", "Pearson r"), ("spearman_rho", "Spearman rho"), "{:.2f}"),
        )
        for ax, first, second, fmt in pairs:
            for k, ((field, label), colour) in enumerate(
                zip((first, second), ("#3b6ea8", "#9ab8d8"), strict=True)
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


# ----------------------------------------------------------------------------- figure 5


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
        # Centre on the trouble: the first mismatch, with a second of context before it.
        start = max(t0, float(log.transitions["time_s"][mism][0]) - 1.0)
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
    """
    if not (isinstance(span_s, (int, float)) and math.isfinite(span_s) and span_s > 0):
        raise ValueError(f"span_s = {span_s!r} is out of range; valid: a number > 0 [s]")
    if log.phase_time_s.size == 0 or not np.any(log.phase_code >= 0):
        raise NotEnoughDataError("the log has no /ca/phase messages: there is no CA to show")
    a, b = _timeline_window(log, window_s, float(span_s))
    tr = log.transitions
    n_mism_all = int(np.count_nonzero(tr["mismatch"])) if tr.size else 0
    with plot_style():
        fig = _new_figure(11.0, 6.4)
        axes = fig.subplots(2, 1, sharex=True)
        for k, (ax, leg) in enumerate(zip(axes, C.LEGS, strict=True)):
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
            ax.step(tt[valid], cc[valid] & 7, where="post", color=_LEG_DARK[leg], lw=1.6)
            rows = tr[tr["leg"] == leg] if tr.size else tr
            rows = rows[(rows["time_s"] >= a) & (rows["time_s"] <= b)] if rows.size else rows
            for cause, (marker, face, _) in _CAUSE_MARKERS.items():
                sel = rows[rows["cause"] == cause] if rows.size else rows
                if sel.size:
                    ax.plot(
                        sel["time_s"],
                        sel["to_code"] & 7,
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
                    other["to_code"] & 7,
                    ls="none",
                    marker="D",
                    ms=5,
                    mfc="0.8",
                    mec="black",
                    zorder=4,
                )
            bad = rows[rows["mismatch"]] if rows.size else rows
            for row in bad:
                ax.axvline(row["time_s"], color=_MISMATCH_COLOUR, lw=1.2, alpha=0.6, zorder=1)
                if row["predicted_code"] >= 0:
                    ax.plot(
                        row["time_s"],
                        row["predicted_code"] & 7,
                        ls="none",
                        marker="X",
                        ms=9,
                        color=_MISMATCH_COLOUR,
                        mec="white",
                        mew=0.6,
                        zorder=5,
                    )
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
            ax.set_title(f"{leg.capitalize()} leg (leg bit {k})", loc="left", color=_LEG_DARK[leg])
        axes[-1].set_xlim(a, b)
        axes[-1].set_xlabel("simulation time [s]")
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
        shown = int(np.count_nonzero(tr["mismatch"] & (tr["time_s"] >= a) & (tr["time_s"] <= b)))
        fig.suptitle(
            f"CA states over time, {a:.1f} to {b:.1f} s; prediction mismatches: {shown} shown, "
            f"{n_mism_all} in the log\n{_log_title(log)}",
            fontsize=11,
        )
    return fig


# ----------------------------------------------------------------------------- all figures

#: Names of the figures :func:`plot_log` draws, in order (file stems of the outputs).
FIGURE_NAMES: Final = (
    "phase_portrait",
    "stick_diagram",
    "human_comparison",
    "error_analysis",
    "ca_timeline",
)


class PlotResult(NamedTuple):
    """What :func:`plot_log` wrote for one log."""

    log_path: Path
    out_dir: Path
    figures: dict[str, tuple[Path, ...]]  # figure name -> files (one per format)
    skipped: dict[str, str]  # figure name -> why it was not drawn
    tables: tuple[Path, ...]  # error_analysis.csv and .json, if computed
    error_analysis: ErrorAnalysis | None
    metrics: GaitMetrics | None
    notes: tuple[str, ...]  # warnings raised while loading (e.g. a salvaged log)
    log: RolloutLog

    @property
    def n_drawn(self) -> int:
        """Number of figures drawn."""
        return len(self.figures)


def _check_formats(formats: Sequence[str]) -> tuple[str, ...]:
    out = tuple(dict.fromkeys(str(f).lower() for f in formats))
    bad = [f for f in out if f not in FORMATS]
    if not out or bad:
        raise ValueError(f"unknown figure format(s) {bad or '(none)'}; valid: {', '.join(FORMATS)}")
    return out


def plot_log(
    log: RolloutLog | str | Path,
    out_dir: str | Path,
    formats: Sequence[str] = ("png",),
    dpi: int = DEFAULT_DPI,
    report: Callable[[str], None] | None = None,
) -> PlotResult:
    """Draw every figure that the log allows into ``out_dir`` (created if needed).

    Figures are written as ``<name>.<format>`` (:data:`FIGURE_NAMES`); the error table as
    ``error_analysis.csv`` and ``.json``. A figure that cannot be drawn (a log too short for
    a stride, a fall before the gait settled, a missing channel) is skipped and its reason
    recorded in :attr:`PlotResult.skipped` and passed to ``report``.

    Args:
        log: A loaded log or a log file.
        out_dir: Output directory.
        formats: Any of :data:`FORMATS`.
        dpi: Raster resolution [dots per inch].
        report: Called with a one-line message per skipped figure (e.g. print to stderr).

    Raises:
        LogFormatError: The file cannot be read as a rollout log.
        ValueError: Unknown format or bad dpi.
    """
    fmts = _check_formats(formats)
    if isinstance(dpi, bool) or not isinstance(dpi, int) or not 150 <= dpi <= 1200:
        raise ValueError(f"dpi = {dpi!r} is out of range; valid: an integer 150 to 1200")
    notes: list[str] = []
    if isinstance(log, RolloutLog):
        loaded = log
    else:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            loaded = load_log(log)
        notes = [str(w.message) for w in caught]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    say = report or (lambda _msg: None)
    figures: dict[str, tuple[Path, ...]] = {}
    skipped: dict[str, str] = {}
    cycles: GaitCycles | None = None
    metrics: GaitMetrics | None = None
    analysis: ErrorAnalysis | None = None
    tables: tuple[Path, ...] = ()

    def attempt(name: str, draw: Callable[[], Figure]) -> None:
        try:
            fig = draw()
        except (NotEnoughDataError, ModelError, LogFormatError) as exc:
            skipped[name] = str(exc)
        except (CaBipedError, ValueError, IndexError, KeyError, np.linalg.LinAlgError) as exc:
            # Data the figure did not expect: skip it with the reason rather than stop the
            # other figures (this is a batch tool over logs of failed runs, too).
            skipped[name] = f"could not draw it ({type(exc).__name__}: {exc})"
        else:
            figures[name] = tuple(save_figure(fig, out / f"{name}.{f}", f, dpi) for f in fmts)
            return
        say(f"{loaded.path}: {name} skipped: {skipped[name]}")

    try:
        cycles = _log_cycles(loaded)
    except (NotEnoughDataError, ValueError) as exc:
        cycles_error: str = str(exc)
    else:
        cycles_error = ""
    try:
        metrics = _log_metrics(loaded)
    except (NotEnoughDataError, ValueError) as exc:
        metrics_error = str(exc)
    else:
        metrics_error = ""
        analysis = analyse_errors(loaded, metrics)
        tables = write_error_tables(analysis, out)

    def need_cycles() -> GaitCycles:
        if cycles is None:
            raise NotEnoughDataError(cycles_error)
        return cycles

    def need_metrics() -> GaitMetrics:
        if metrics is None:
            raise NotEnoughDataError(metrics_error)
        return metrics

    def need_analysis() -> ErrorAnalysis:
        if analysis is None:
            raise NotEnoughDataError(metrics_error)
        return analysis

    attempt("phase_portrait", lambda: plot_phase_portraits(loaded, need_cycles()))
    attempt("stick_diagram", lambda: plot_stick_diagram(loaded, cycles=need_cycles()))
    attempt("human_comparison", lambda: plot_human_comparison(loaded, need_metrics()))
    attempt("error_analysis", lambda: plot_error_analysis(need_analysis(), _log_title(loaded)))
    attempt("ca_timeline", lambda: plot_ca_timeline(loaded))
    return PlotResult(
        loaded.path, out, figures, skipped, tables, analysis, metrics, tuple(notes), loaded
    )
