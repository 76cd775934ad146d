"""Vertical ground-reaction force per foot over stance, against the human double hump.

Issue 15: each foot's vertical ground reaction (the log's ``foot_normal_force`` [N]) in body
weights, time-normalised per stance (0 % = heel strike, 100 % = toe-off), mean ± 1 SD over
the strides after the start-up transient, beside the human pattern.

* Events are the package's one definition (:func:`ca_biped.analysis.gait_events.detect_gait_events`
  over the logged force, i.e. :mod:`ca_biped.control.events`), and a stance is the contact
  part of a complete stride of :func:`~ca_biped.analysis.gait_events.stride_table`. The
  first :data:`~ca_biped.analysis.gait_cycles.SKIP_STRIDES` strides of each foot are left
  out, as in every other figure and gait measure.
* Body weight is the total mass of the model the log was recorded with (its MJCF
  attachment; the run metadata carries no mass) times the magnitude of that model's
  gravity: ``body_subtreemass[0] * |opt.gravity|``.

The human reference is **not** a normative data set (none is shipped): it is the target
ranges stated in issue 15 as a summary of typical adult level walking, the double-hump
pattern described by Perry & Burnfield (2010), *Gait Analysis: Normal and Pathological
Function*, 2nd ed., chapter on ground reaction forces, and by Winter (2009), *Biomechanics
and Motor Control of Human Movement*, 4th ed. The ranges are: a first peak (loading
response) and a second peak (push-off) of 1.0-1.3 body weights, around 20-30 % and 70-80 %
of stance, and a trough of 0.6-0.9 body weights between them, around 50 % of stance. They
are drawn as boxes; the trough's box is 45-55 % of stance, as wide as the peak boxes (a
drawing choice: the issue gives only "around 50 %"). No curve is drawn through them, since
no numbers beyond these ranges are given.

:func:`stance_force_peaks` (first peak, trough, second peak of a mean stance curve) is a
pure function, for reuse outside the figure.
"""

from __future__ import annotations

from typing import Any, Final, NamedTuple

import mujoco
import numpy as np
import numpy.typing as npt
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from ca_biped import constants as C
from ca_biped.analysis.gait_cycles import SKIP_STRIDES
from ca_biped.analysis.gait_events import detect_gait_events, stride_table
from ca_biped.exceptions import LogFormatError, ModelError, NotEnoughDataError
from ca_biped.figures.style import LEG_COLOURS, LEG_DARK_COLOURS, log_title, new_figure, plot_style
from ca_biped.logs.reader import RolloutLog, read_attachment

__all__ = [
    "HUMAN_PEAK1_PCT",
    "HUMAN_PEAK2_PCT",
    "HUMAN_PEAK_BW",
    "HUMAN_TROUGH_BW",
    "HUMAN_TROUGH_PCT",
    "MIN_STANCES",
    "STANCE_PCT",
    "StanceForces",
    "StancePeaks",
    "log_body_weight_n",
    "log_stance_forces",
    "normalise_stances",
    "plot_ground_reaction",
    "stance_force_peak_indices",
    "stance_force_peaks",
]

#: Grid of the normalised stance [% of stance]: 0 = heel strike, 100 = toe-off. 1 % steps,
#: finer than the 2 % gait-cycle grid, because the heel-strike transient is short.
STANCE_PCT: Final = np.arange(0.0, 100.0 + 1e-9, 1.0)
#: Stances per foot after the transient needed for a mean ± SD (as the joint curves need
#: two strides per leg: three heel strikes).
MIN_STANCES: Final = 2
# Issue 15's target ranges of the human double hump (typical adult level walking; Perry &
# Burnfield 2010, Winter 2009). Nothing beyond these ranges is drawn.
#: Range of both human peaks [body weights].
HUMAN_PEAK_BW: Final = (1.0, 1.3)
#: Range of the human trough between them [body weights].
HUMAN_TROUGH_BW: Final = (0.6, 0.9)
#: Where the first human peak (loading response) lies [% of stance].
HUMAN_PEAK1_PCT: Final = (20.0, 30.0)
#: Where the second human peak (push-off) lies [% of stance].
HUMAN_PEAK2_PCT: Final = (70.0, 80.0)
#: Where the human trough lies, "around" this [% of stance].
HUMAN_TROUGH_PCT: Final = 50.0
# Half width of the trough's box [% of stance]: a drawing choice, as wide as the peak boxes.
_TROUGH_HALF_WIDTH_PCT: Final = 5.0

_HUMAN_COLOUR: Final = "0.55"
_MARKERS: Final = (("peak1", "^"), ("trough", "v"), ("peak2", "^"))
_LABEL_ROOM_BW: Final = 0.35  # height kept under a trough for its value label [BW]
_EDGE_PCT: Final = 8.0  # a label this close to either end of stance grows inwards [%]


# ----------------------------------------------------------------------------- peaks


class StancePeaks(NamedTuple):
    """First peak, trough and second peak of a stance force curve (units of the curve)."""

    peak1: float
    trough: float
    peak2: float


def _check_curve(curve: npt.ArrayLike) -> np.ndarray:
    c = np.asarray(curve, dtype=np.float64)
    if c.ndim != 1 or c.size < 3:
        raise ValueError(
            f"curve must be 1-D with at least 3 samples (a stance from heel strike to "
            f"toe-off), got shape {c.shape}"
        )
    if not np.all(np.isfinite(c)):
        first = int(np.flatnonzero(~np.isfinite(c))[0])
        raise ValueError(f"curve must be finite, but curve[{first}] = {c[first]}")
    return c


def stance_force_peak_indices(curve: npt.ArrayLike) -> tuple[int, int, int]:
    """Sample indices of the first peak, the trough and the second peak of a stance curve.

    The first peak is the maximum of the first half of the curve, the second peak the
    maximum of the second half, and the trough the minimum from the first peak to the
    second (both included). With an odd number of samples the middle one belongs to both
    halves (on a 0..100 % grid, 50 % is in both); ties go to the earliest sample.

    Args:
        curve: (n,) a force over one normalised stance, n >= 3, heel strike first.

    Returns:
        ``(i_peak1, i_trough, i_peak2)`` with ``i_peak1 <= i_trough <= i_peak2``.

    Raises:
        ValueError: Not 1-D, fewer than 3 samples, or not finite.
    """
    c = _check_curve(curve)
    n = c.size
    i1 = int(np.argmax(c[: (n + 1) // 2]))
    i2 = n // 2 + int(np.argmax(c[n // 2 :]))
    it = i1 + int(np.argmin(c[i1 : i2 + 1]))
    return i1, it, i2


def stance_force_peaks(curve: npt.ArrayLike) -> StancePeaks:
    """First peak, trough and second peak of a (mean) vertical force curve over stance.

    The peaks are the maxima of the first and the second half of the curve, the trough the
    minimum between them (:func:`stance_force_peak_indices` gives where). For a human walk
    in body weights, issue 15's targets are 1.0-1.3, 0.6-0.9 and 1.0-1.3
    (:data:`HUMAN_PEAK_BW`, :data:`HUMAN_TROUGH_BW`). A flat curve gives three equal
    values; a single hump gives a trough equal to the lower of its "peaks". Nothing is
    filtered: a heel-impact transient early in stance is the first peak, and a rebound after
    it (the foot briefly unloaded) can be the trough.

    Args:
        curve: (n,) force over one normalised stance (e.g. a row of
            :attr:`StanceForces.curves_bw` or their mean), n >= 3, any unit.

    Returns:
        :class:`StancePeaks` in the unit of ``curve``.

    Raises:
        ValueError: Not 1-D, fewer than 3 samples, or not finite.
    """
    c = _check_curve(curve)
    i1, it, i2 = stance_force_peak_indices(c)
    return StancePeaks(float(c[i1]), float(c[it]), float(c[i2]))


# ----------------------------------------------------------------------------- data


class StanceForces(NamedTuple):
    """Normalised stance force curves of both feet (index 0 left, 1 right)."""

    curves_bw: tuple[np.ndarray, np.ndarray]  # per foot (n_stances, len(STANCE_PCT)) [BW]
    stance_s: tuple[np.ndarray, np.ndarray]  # per foot (n_stances,) heel strike to toe-off [s]
    body_weight_n: float  # total mass * |gravity| [N]
    skip_strides: int  # leading strides of each foot left out

    def mean_bw(self, foot: int) -> np.ndarray:
        """Mean curve of a foot over its stances [body weights]."""
        return np.asarray(np.mean(self.curves_bw[foot], axis=0))

    def sd_bw(self, foot: int) -> np.ndarray:
        """Spread (population SD, as the joint curves) over a foot's stances [body weights]."""
        return np.asarray(np.std(self.curves_bw[foot], axis=0))


def log_body_weight_n(log: RolloutLog) -> float:
    """Body weight of the walker of a log [N]: ``body_subtreemass[0] * |opt.gravity|`` of
    the model attached to the log (``run["model_file"]``, default ``biped.xml``).

    Raises:
        ModelError: The log has no model attachment, it cannot be read or compiled, or the
            weight is not positive; the message says which.
    """
    name = str(log.run.get("model_file") or "biped.xml")
    if name not in log.attachments:
        have = ", ".join(log.attachments) or "none"
        raise ModelError(
            f"the log has no model attachment {name!r} (attachments: {have}), so its body "
            "weight is unknown"
        )
    try:
        xml = read_attachment(log.path, name).decode("utf-8")
        model = mujoco.MjModel.from_xml_string(xml)
    except (LogFormatError, UnicodeDecodeError, ValueError) as exc:
        raise ModelError(
            f"the log's model attachment {name!r} could not be compiled, so its body weight "
            f"is unknown: {exc}"
        ) from exc
    weight = float(model.body_subtreemass[0]) * float(np.linalg.norm(model.opt.gravity))
    if not (np.isfinite(weight) and weight > 0.0):
        raise ModelError(f"the log's model {name!r} has body weight {weight} N; need > 0")
    return weight


def normalise_stances(
    time_s: npt.ArrayLike,
    values: npt.ArrayLike,
    heel_strikes_s: npt.ArrayLike,
    toe_offs_s: npt.ArrayLike,
) -> np.ndarray:
    """Resample ``values`` over each stance onto :data:`STANCE_PCT` (linear interpolation).

    Args:
        time_s: (n,) sample times [s], increasing.
        values: (n,) samples (e.g. one foot's vertical force).
        heel_strikes_s: (k,) stance starts [s].
        toe_offs_s: (k,) stance ends [s], each after its heel strike.

    Returns:
        (k, len(STANCE_PCT)) array; row i runs from heel strike i to toe-off i.

    Raises:
        ValueError: Different numbers of heel strikes and toe-offs, or a toe-off not after
            its heel strike.
    """
    t = np.asarray(time_s, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    hs = np.asarray(heel_strikes_s, dtype=np.float64)
    to = np.asarray(toe_offs_s, dtype=np.float64)
    if hs.shape != to.shape or hs.ndim != 1:
        raise ValueError(
            f"heel_strikes_s and toe_offs_s must be 1-D of one length, got {hs.shape} and "
            f"{to.shape}"
        )
    if np.any(to <= hs):
        k = int(np.flatnonzero(to <= hs)[0])
        raise ValueError(
            f"stance {k}: toe-off {to[k]:.6f} s is not after heel strike {hs[k]:.6f} s"
        )
    grid = hs[:, None] + (to - hs)[:, None] * STANCE_PCT[None, :] / 100.0
    return np.interp(grid, t, v)


def log_stance_forces(log: RolloutLog, body_weight_n: float | None = None) -> StanceForces:
    """Both feet's vertical force over each converged stance of a log, in body weights.

    Args:
        log: The rollout log.
        body_weight_n: Body weight [N]; :func:`log_body_weight_n` when None.

    Raises:
        NotEnoughDataError: A foot has fewer than :data:`MIN_STANCES` complete strides
            after the first :data:`~ca_biped.analysis.gait_cycles.SKIP_STRIDES`, or the log
            has fewer than two samples.
        ModelError: No body weight (see :func:`log_body_weight_n`).
    """
    if log.n_samples < 2:
        raise NotEnoughDataError(f"the log has {log.n_samples} state samples; need at least 2")
    weight = log_body_weight_n(log) if body_weight_n is None else float(body_weight_n)
    if not (np.isfinite(weight) and weight > 0.0):
        raise ValueError(f"body_weight_n = {body_weight_n!r}; valid: finite, > 0 N")
    t = log.time_s
    curves = []
    durations = []
    for foot, leg in enumerate(C.LEGS):
        force = log.foot_normal_force[:, foot]
        events = detect_gait_events(t, force)
        n_hs = len(events.heel_strikes_s)
        n_strides = max(n_hs - 1, 0)
        if n_strides - SKIP_STRIDES < MIN_STANCES:
            raise NotEnoughDataError(
                f"too few complete strides for stance force curves: the {leg} foot has "
                f"{n_strides}, need {SKIP_STRIDES + MIN_STANCES} (the first {SKIP_STRIDES} "
                f"are the start-up transient); the log covers {t[-1] - t[0]:.2f} s and "
                f"ended {log.termination!r}"
            )
        table = stride_table(events)
        hs, to = table.start_s[SKIP_STRIDES:], table.toe_off_s[SKIP_STRIDES:]
        curves.append(normalise_stances(t, force, hs, to) / weight)
        durations.append(to - hs)
    return StanceForces((curves[0], curves[1]), (durations[0], durations[1]), weight, SKIP_STRIDES)


# ----------------------------------------------------------------------------- figure


def plot_ground_reaction(log: RolloutLog, forces: StanceForces | None = None) -> Figure:
    """Vertical ground reaction per foot over stance, in body weights, against the human
    double-hump target ranges of issue 15 (see the module docstring).

    One panel per foot: the mean ± 1 SD over the converged stances in the leg's colour,
    the human target boxes in grey, one body weight dotted, and the mean curve's first
    peak, trough and second peak (:func:`stance_force_peaks`) marked with their values.

    Args:
        log: The rollout log.
        forces: Its stance forces, if already computed (:func:`log_stance_forces`).

    Raises:
        NotEnoughDataError: Too few strides (see :func:`log_stance_forces`).
        ModelError: No body weight.
    """
    f = log_stance_forces(log) if forces is None else forces
    means = [f.mean_bw(k) for k in (0, 1)]
    sds = [f.sd_bw(k) for k in (0, 1)]
    top = max(
        HUMAN_PEAK_BW[1] + 0.25,
        *(float(np.max(m + s)) + 0.3 for m, s in zip(means, sds, strict=True)),
    )
    # Room under each trough for its label, even when the foot lifts off there (a heel
    # rebound takes the force to zero).
    bottom = min(0.0, *(stance_force_peaks(m).trough - _LABEL_ROOM_BW for m in means))
    with plot_style():
        fig = new_figure(7.4, 7.6)
        axes = fig.subplots(2, 1, sharex=True, sharey=True)
        for foot, ax in enumerate(axes):
            _draw_foot(ax, C.LEGS[foot], means[foot], sds[foot], len(f.curves_bw[foot]))
            ax.set_ylim(bottom, top)
        axes[0].tick_params(labelbottom=False)
        axes[-1].set_xlabel("stance [%] (0 = heel strike, 100 = toe-off)")
        axes[-1].set_xlim(0.0, 100.0)
        axes[-1].set_xticks(np.arange(0, 101, 10))
        handles: list[Any] = [
            (
                Patch(color=LEG_COLOURS[leg], alpha=0.3),
                Line2D([], [], color=LEG_DARK_COLOURS[leg], lw=2.0),
            )
            for leg in C.LEGS
        ]
        labels = [f"{leg} foot, simulation mean ± 1 SD" for leg in C.LEGS]
        handles.append(
            Patch(facecolor=_HUMAN_COLOUR, alpha=0.3, edgecolor="0.35", hatch="///", lw=0.8)
        )
        labels.append(
            f"human target ranges (issue 15): peaks {_span(HUMAN_PEAK_BW)} BW,\n"
            f"trough {_span(HUMAN_TROUGH_BW)} BW; typical adult level walking\n"
            "(Perry & Burnfield 2010; Winter 2009)"
        )
        fig.legend(handles, labels, loc="outside lower center", ncol=2)
        fig.suptitle(
            "Vertical ground-reaction force over stance "
            f"(1 BW = {f.body_weight_n:.1f} N; first {f.skip_strides} strides left out)\n"
            f"{log_title(log)}",
            fontsize=11,
        )
    return fig


def _span(bounds: tuple[float, float]) -> str:
    return f"{bounds[0]:.1f}-{bounds[1]:.1f}"


def _draw_human_targets(ax: Any) -> None:
    """Issue 15's target boxes: two peaks and the trough between them."""
    boxes = (
        (HUMAN_PEAK1_PCT, HUMAN_PEAK_BW),
        (
            (HUMAN_TROUGH_PCT - _TROUGH_HALF_WIDTH_PCT, HUMAN_TROUGH_PCT + _TROUGH_HALF_WIDTH_PCT),
            HUMAN_TROUGH_BW,
        ),
        (HUMAN_PEAK2_PCT, HUMAN_PEAK_BW),
    )
    for (x0, x1), (y0, y1) in boxes:
        ax.add_patch(
            Rectangle(
                (x0, y0),
                x1 - x0,
                y1 - y0,
                facecolor=_HUMAN_COLOUR,
                alpha=0.3,
                edgecolor="0.35",
                hatch="///",
                lw=0.8,
                zorder=1,
            )
        )


def _draw_foot(ax: Any, leg: str, mean: np.ndarray, sd: np.ndarray, n_stances: int) -> None:
    """One foot's panel: human targets, simulated band and mean, marked peaks and trough."""
    _draw_human_targets(ax)
    ax.axhline(1.0, color="0.3", lw=0.9, ls=":", zorder=1)
    ax.axhline(0.0, color="0.3", lw=0.8, zorder=1)
    ax.fill_between(
        STANCE_PCT, mean - sd, mean + sd, color=LEG_COLOURS[leg], alpha=0.3, lw=0, zorder=2
    )
    dark = LEG_DARK_COLOURS[leg]
    ax.plot(STANCE_PCT, mean, color=dark, lw=2.0, zorder=3)
    indices = stance_force_peak_indices(mean)
    peaks = stance_force_peaks(mean)
    for (name, marker), i, value in zip(_MARKERS, indices, peaks, strict=True):
        x = float(STANCE_PCT[i])
        ax.plot(
            x, value, marker=marker, ms=7, color=dark, mec="white", mew=0.8, ls="none", zorder=4
        )
        below = name == "trough"
        # Labels near an edge grow inwards, so that none runs over the axis.
        ha = "left" if x < _EDGE_PCT else "right" if x > 100.0 - _EDGE_PCT else "center"
        ax.annotate(
            f"{value:.2f} BW",
            (x, value),
            xytext=(0, -11 if below else 9),
            textcoords="offset points",
            ha=ha,
            va="top" if below else "bottom",
            fontsize=8.5,
            color=dark,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8},
            zorder=5,
        )
    ax.set_title(
        f"{leg.capitalize()} foot ({n_stances} stances): peaks {peaks.peak1:.2f} / "
        f"{peaks.peak2:.2f} BW, trough {peaks.trough:.2f} BW",
        loc="left",
        fontsize=10.5,
    )
    ax.set_ylabel("vertical GRF [body weights]")
