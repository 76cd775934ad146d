"""Gait cycles of a recorded walk: strides cut at the heel strikes and normalised.

A stride of a leg runs from one of its heel strikes to the next; it is resampled onto
:data:`~ca_biped.analysis.gait_metrics.CYCLE_PCT` (0 % = heel strike, 100 % = the next heel
strike of the same leg). Heel strikes come from the feet's vertical contact forces through
:func:`ca_biped.analysis.gait_events.detect_gait_events`, and resampling is
:func:`ca_biped.analysis.gait_metrics.normalise_strides`, so these strides are exactly the
ones :func:`~ca_biped.analysis.gait_metrics.compute_gait_metrics` averages.

The ``log_*`` functions apply the same to a loaded :class:`~ca_biped.logs.reader.RolloutLog`
and turn "too short" into a :class:`~ca_biped.exceptions.NotEnoughDataError` that says why.
"""

from __future__ import annotations

from typing import Final, NamedTuple

import numpy as np
import numpy.typing as npt

from ca_biped import constants as C
from ca_biped.analysis.gait_events import detect_gait_events
from ca_biped.analysis.gait_metrics import GaitMetrics, compute_gait_metrics, normalise_strides
from ca_biped.control.reference import SPEED_CLASSES
from ca_biped.exceptions import NotEnoughDataError
from ca_biped.logs.reader import RolloutLog

__all__ = [
    "SKIP_STRIDES",
    "GaitCycles",
    "extract_gait_cycles",
    "log_gait_cycles",
    "log_gait_metrics",
    "log_speed_class",
]

#: Leading strides of each leg treated as the start-up transient: drawn grey in the phase
#: portraits and left out of every mean, as in ``compute_gait_metrics``.
SKIP_STRIDES: Final = 2


class GaitCycles(NamedTuple):
    """Force-based strides of both legs, raw and normalised to ``CYCLE_PCT``.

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

    def mean_stride_s(self) -> float:
        """Mean left stride time [s]; 1.2 s (a typical adult stride) without two heel strikes."""
        hs = self.heel_strikes_s[0]
        return float(np.mean(np.diff(hs))) if len(hs) >= 2 else 1.2


def extract_gait_cycles(
    time_s: npt.ArrayLike,
    joint_positions_rad: npt.ArrayLike,
    joint_velocities_rad_s: npt.ArrayLike,
    foot_normal_force_n: npt.ArrayLike,
    skip_strides: int = SKIP_STRIDES,
) -> GaitCycles:
    """Cut a walk into strides at the heel strikes and resample each onto 0..100 %.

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


def log_speed_class(log: RolloutLog) -> str:
    """The log's walking-speed class; ``"Free"`` when it names none or an unknown one."""
    value = log.run.get("speed_class", "Free")
    return value if value in SPEED_CLASSES else "Free"


def _require_samples(log: RolloutLog) -> None:
    if log.n_samples < 2:
        raise NotEnoughDataError(f"the log has {log.n_samples} state samples; need at least 2")


def log_gait_cycles(log: RolloutLog) -> GaitCycles:
    """:func:`extract_gait_cycles` of a log's state channels.

    Raises:
        NotEnoughDataError: Fewer than two state samples.
    """
    _require_samples(log)
    return extract_gait_cycles(
        log.time_s, log.joint_positions, log.joint_velocities, log.foot_normal_force
    )


def log_gait_metrics(log: RolloutLog) -> GaitMetrics:
    """``compute_gait_metrics`` of a log (after :data:`SKIP_STRIDES`), against its speed class.

    Raises:
        NotEnoughDataError: Too few strides, with the log's length and how it ended.
    """
    _require_samples(log)
    try:
        return compute_gait_metrics(
            log.time_s,
            log.joint_positions,
            log.foot_normal_force,
            log.base_state[:, 0],
            speed_class=log_speed_class(log),
            skip_strides=SKIP_STRIDES,
        )
    except NotEnoughDataError as exc:
        raise NotEnoughDataError(
            f"too few complete strides for a mean gait cycle ({exc}); the log covers "
            f"{log.time_s[-1] - log.time_s[0]:.2f} s and ended {log.termination!r}"
        ) from None
