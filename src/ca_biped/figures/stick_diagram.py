"""Stick diagram of the planar body over one or more strides (Semwal, Gaud & Nandi, Fig. 3).

Body points come from the logged ``qpos`` by MuJoCo forward kinematics, run through a
:class:`~ca_biped.sim.simulation.Simulation` (the one object that owns model and data) of
the model the log was recorded with.
"""

from __future__ import annotations

import math
from typing import Any, Final, NamedTuple

import mujoco
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Rectangle

from ca_biped import constants as C
from ca_biped.analysis.gait_cycles import GaitCycles, log_gait_cycles
from ca_biped.exceptions import LogFormatError, ModelError, NotEnoughDataError
from ca_biped.figures.style import (
    LEG_DARK_COLOURS,
    SUB_PHASE_NAMES,
    log_title,
    logged_sub_phases,
    phase_colour,
    phase_handles,
    phase_text_colour,
    plot_style,
)
from ca_biped.logs.reader import RolloutLog, read_attachment
from ca_biped.sim.model import build_model
from ca_biped.sim.simulation import Simulation

__all__ = ["plot_stick_diagram"]

_BAND_HEIGHT_M: Final = 0.07  # height of a leg's sub-phase band under the ground [m]
_BAND_GAP_M: Final = 0.015  # gap between the bands [m]
# A band label fits where the run is at least this wide per character, plus a margin [m].
_LABEL_M_PER_CHAR: Final = 0.035
_LABEL_MARGIN_M: Final = 0.02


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


def _xz(v: np.ndarray) -> np.ndarray:
    return np.array([v[0], v[2]])


class _Kinematics:
    """Body points of logged poses: ``qpos`` into the simulation, then its forward pass."""

    def __init__(self, sim: Simulation) -> None:
        self.sim = sim
        model = sim.model

        def find(obj: mujoco.mjtObj, kind: str, name: str) -> int:
            i = mujoco.mj_name2id(model, obj, name)
            if i < 0:
                raise ModelError(f"the model has no {kind} {name!r}")
            return int(i)

        def body(name: str) -> int:
            return find(mujoco.mjtObj.mjOBJ_BODY, "body", name)

        def geom(name: str) -> int:
            return find(mujoco.mjtObj.mjOBJ_GEOM, "geom", name)

        self.trunk = body(C.TRUNK_BODY)
        self.shank = tuple(body(b) for b in C.SEGMENT_BODIES["shank"])
        self.foot = tuple(body(b) for b in C.FOOT_BODIES)
        self.heel = tuple(geom(g) for g in C.HEEL_GEOMS)
        self.toe = tuple(geom(g) for g in C.TOE_GEOMS)
        self.torso = geom("torso")
        self.head = geom("head")

    def pose(self, qpos: np.ndarray) -> _Pose:
        m, d = self.sim.model, self.sim.data
        d.qpos[:] = qpos
        self.sim.forward()
        # Shoulder: the end of the torso capsule farther from the hip. The capsule's axis
        # is its local z, whose sign MuJoCo may flip when it compiles a fromto.
        axis = d.geom_xmat[self.torso].reshape(3, 3)[:, 2] * m.geom_size[self.torso, 1]
        ends = (d.geom_xpos[self.torso] + axis, d.geom_xpos[self.torso] - axis)
        hip = d.xpos[self.trunk]
        top = max(ends, key=lambda e: float(np.linalg.norm(e - hip)))
        return _Pose(
            shoulder=_xz(top),
            hip=_xz(d.xpos[self.trunk]),
            head=_xz(d.geom_xpos[self.head]),
            head_radius=float(m.geom_size[self.head, 0]),
            knee=(_xz(d.xpos[self.shank[0]]), _xz(d.xpos[self.shank[1]])),
            ankle=(_xz(d.xpos[self.foot[0]]), _xz(d.xpos[self.foot[1]])),
            heel=(_xz(d.geom_xpos[self.heel[0]]), _xz(d.geom_xpos[self.heel[1]])),
            toe=(_xz(d.geom_xpos[self.toe[0]]), _xz(d.geom_xpos[self.toe[1]])),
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
        start = max(t0, t1 - n_strides * cycles.mean_stride_s())
        reason = (log.result or {}).get("reason") or "fall"
        return start, t1, f"the last {t1 - start:.2f} s, ending in the fall ({reason})"
    if n_avail >= 1:
        first = min(cycles.skip_strides, max(n_avail - n_strides, 0))
        last = min(first + n_strides, n_avail)
        k = last - first
        label = f"{k} left stride{'s' if k != 1 else ''} from the heel strike at {hs[first]:.2f} s"
        return float(hs[first]), float(hs[last]), label
    # No complete stride: show what there is (at most about one stride's time).
    end = min(t1, t0 + cycles.mean_stride_s())
    return t0, end, f"no complete stride in the log: {t0:.2f} to {end:.2f} s"


class _Frames(NamedTuple):
    """What the stick diagram shows: the poses drawn and the walk under them."""

    poses: list[_Pose]  # the drawn poses, in time order
    inside: np.ndarray  # indices of every state sample in the window
    hip_x_m: np.ndarray  # hip's forward position at those samples [m]
    start_s: float
    end_s: float
    step_ms: float  # time between drawn poses [ms]
    caption: str


def _select_frames(
    log: RolloutLog, cyc: GaitCycles, n_strides: int, frames_per_stride: int
) -> _Frames:
    kin = _Kinematics(Simulation(_model_for(log)))
    start, end, caption = _stick_window(log, cyc, n_strides)
    t = log.time_s
    inside = np.flatnonzero((t >= start - 1e-9) & (t <= end + 1e-9))
    if inside.size < 2:
        raise NotEnoughDataError(f"fewer than 2 samples between {start:.3f} and {end:.3f} s")
    covered = max(round((end - start) / max(cyc.mean_stride_s(), 1e-6)), 1)
    frame_times = np.linspace(start, end, covered * frames_per_stride + 1)
    frames = np.unique(np.clip(np.searchsorted(t, frame_times), inside[0], inside[-1]))
    poses = [kin.pose(log.qpos[i]) for i in frames]
    hip_x = np.array([kin.pose(log.qpos[i]).hip[0] for i in inside])
    step_ms = 1000.0 * (end - start) / max(len(frame_times) - 1, 1)
    return _Frames(poses, inside, hip_x, start, end, step_ms, caption)


class _Layout(NamedTuple):
    """Data limits [m] and figure geometry [inch] of the stick diagram."""

    x_lo: float
    x_hi: float
    y_lo: float
    y_hi: float
    ground_x: np.ndarray  # ends of the ground line [m]
    ground_z: np.ndarray
    band_top: float  # top of the sub-phase bands [m]
    axes_rect: tuple[float, float, float, float]  # in figure fractions
    width_in: float
    height_in: float
    legend_rows: int


def _layout(frames: _Frames, slope_rad: float) -> _Layout:
    poses = frames.poses
    points = np.array(
        [v for q in poses for v in (q.hip, q.shoulder, *q.knee, *q.ankle, *q.heel, *q.toe)]
    )
    heads = np.array([[q.head[0] - q.head_radius, q.head[0] + q.head_radius] for q in poses])
    x_lo = float(min(points[:, 0].min(), frames.hip_x_m.min(), heads.min())) - 0.12
    x_hi = float(max(points[:, 0].max(), frames.hip_x_m.max(), heads.max())) + 0.12
    gx = np.array([x_lo, x_hi])
    ground = gx * math.tan(slope_rad)
    band_top = float(ground.min()) - 0.04
    y_lo = band_top - 2 * (_BAND_HEIGHT_M + _BAND_GAP_M) - 0.03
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
    rect = (left_in / width_in, bottom_in / height_in, ax_w / width_in, ax_h / height_in)
    return _Layout(
        x_lo, x_hi, y_lo, y_hi, gx, ground, band_top, rect, width_in, height_in, legend_rows
    )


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
    cyc = log_gait_cycles(log) if cycles is None else cycles
    frames = _select_frames(log, cyc, n_strides, frames_per_stride)
    lay = _layout(frames, math.radians(float(log.run.get("slope_deg") or 0.0)))
    with plot_style():
        fig = Figure(figsize=(lay.width_in, lay.height_in))
        ax = fig.add_axes(lay.axes_rect)
        ax.grid(False)
        for p in frames.poses:
            _draw_body(ax, p)
        ax.plot(lay.ground_x, lay.ground_z, color="0.2", lw=1.2, zorder=2)
        ax.fill_between(
            lay.ground_x, lay.ground_z, lay.band_top + 0.02, color="0.9", zorder=1, lw=0
        )
        _draw_phase_bands(ax, log, frames, lay.band_top)
        ax.set_xlim(lay.x_lo - 0.15, lay.x_hi)
        ax.set_ylim(lay.y_lo, lay.y_hi)
        ax.set_aspect("equal")
        ax.set_xlabel("forward position x [m]")
        ax.set_ylabel("height z [m]")
        _add_legend(fig, lay)
        fig.suptitle(
            f"Stick diagram, a pose every {frames.step_ms:.0f} ms\n{frames.caption}\n"
            f"{log_title(log)}",
            fontsize=10.5,
            y=1.0 - 0.06 / lay.height_in,
            va="top",
        )
    return fig


def _draw_body(ax: Any, p: _Pose) -> None:
    _draw_leg(ax, p, 0, alpha=0.9)  # far leg first
    # Trunk up to the shoulder, then a thinner neck to the head.
    ax.plot(*np.stack([p.hip, p.shoulder]).T, color="0.25", lw=2.2, zorder=3)
    ax.plot(*np.stack([p.shoulder, p.head]).T, color="0.25", lw=1.0, zorder=3)
    ax.add_patch(
        Circle(tuple(p.head), p.head_radius, facecolor="0.95", edgecolor="0.3", lw=0.9, zorder=3)
    )
    _draw_leg(ax, p, 1, alpha=0.9)
    ax.plot(*p.hip, marker="o", ms=3.5, color="0.25", zorder=5)


def _draw_leg(ax: Any, p: _Pose, k: int, alpha: float) -> None:
    colour = LEG_DARK_COLOURS[C.LEGS[k]]
    chain = np.stack([p.hip, p.knee[k], p.ankle[k]])
    ax.plot(chain[:, 0], chain[:, 1], color=colour, lw=1.8, alpha=alpha, zorder=2 + 2 * k)
    foot = np.stack([p.ankle[k], p.heel[k], p.toe[k], p.ankle[k]])
    ax.plot(foot[:, 0], foot[:, 1], color=colour, lw=1.3, alpha=alpha, zorder=2 + 2 * k)


def _draw_phase_bands(ax: Any, log: RolloutLog, frames: _Frames, band_top: float) -> None:
    """CA sub-phase of each leg against the hip's forward position, under the ground."""
    hip_x = frames.hip_x_m
    sub = logged_sub_phases(log.ca_code[frames.inside])
    for k, leg in enumerate(C.LEGS):
        y0 = band_top - (k + 1) * (_BAND_HEIGHT_M + _BAND_GAP_M)
        _draw_phase_band(ax, hip_x, sub[:, k], y0, _BAND_HEIGHT_M)
        ax.text(
            float(hip_x.min()) - 0.02,
            y0 + _BAND_HEIGHT_M / 2,
            leg,
            ha="right",
            va="center",
            color=LEG_DARK_COLOURS[leg],
            fontsize=8.5,
            fontweight="bold",
        )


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
                (x0, y0), x1 - x0, h, facecolor=phase_colour(s), edgecolor="white", lw=0.5, zorder=2
            )
        )
        name = SUB_PHASE_NAMES[s] if s >= 0 else "-"
        if x1 - x0 >= _LABEL_M_PER_CHAR * len(name) + _LABEL_MARGIN_M:
            ax.text(
                (x0 + x1) / 2,
                y0 + h / 2,
                name,
                ha="center",
                va="center",
                fontsize=7.5,
                color=phase_text_colour(s),
                zorder=3,
            )


def _add_legend(fig: Figure, lay: _Layout) -> None:
    fig.legend(
        handles=[
            Line2D([], [], color=LEG_DARK_COLOURS["left"], lw=2.2, label="left leg"),
            Line2D([], [], color=LEG_DARK_COLOURS["right"], lw=2.2, label="right leg"),
            Line2D([], [], color="0.25", lw=2.0, label="trunk and head"),
            *phase_handles(),
        ],
        loc="lower center",
        bbox_to_anchor=(0.5, 0.06 / lay.height_in),
        ncol=11 if lay.legend_rows == 1 else 6,
        handlelength=1.4,
        columnspacing=1.0,
    )
