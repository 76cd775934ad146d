"""Gait events from foot contact forces, Perry sub-phase labels and stride metrics.

Offline analysis of recorded vertical ground-reaction (normal contact) force traces,
one trace per foot:

* :func:`detect_gait_events` finds heel strikes (the force rising through a
  threshold) and toe-offs (the force falling through it), debounced so that contact
  chatter lasting a few samples creates no events, with sub-sample event times.
* :func:`label_perry_phases` labels every sample with the Perry sub-phase code 0..7
  (IC, LR, MSt, TSt, PSw, ISw, MSw, TSw) by dividing each stride by Perry's
  percentages (Perry & Burnfield, "Gait Analysis: Normal and Pathological Function",
  2nd ed., 2010, ch. 2: IC 0-2 %, LR 2-10, MSt 10-30, TSt 30-50, PSw 50-60, ISw 60-73,
  MSw 73-87, TSw 87-100 % of the gait cycle).
* :func:`stride_table`, :func:`compute_cadence_steps_per_min` and
  :func:`double_support_share` give the usual temporal gait metrics.

A "stride" (gait cycle) runs from a heel strike to the next heel strike of the same
foot. Thresholding the vertical force is the usual force-plate definition of contact
events; thresholds from about 10 N up to 5 % of body weight are common.
"""

from __future__ import annotations

from typing import Final, NamedTuple

import numpy as np
import numpy.typing as npt

from ca_biped.ca.rules import PERRY_BOUNDARIES_PCT, validate_boundaries_pct
from ca_biped.control.events import (
    CONTACT_THRESHOLD_N,
    MIN_CONTACT_S,
    MIN_FLIGHT_S,
    detect_foot_events,
)
from ca_biped.exceptions import NotEnoughDataError

__all__ = [
    "PERRY_BOUNDARIES_PCT",
    "GaitEvents",
    "StrideTable",
    "compute_cadence_steps_per_min",
    "detect_gait_events",
    "double_support_share",
    "label_perry_phases",
    "stride_table",
]

# Index in the boundaries of the stance/swing split (the start of ISw, code 5): the
# sub-phases 0..4 (IC..PSw) are stance, 5..7 (ISw..TSw) swing.
_SWING_START_INDEX: Final[int] = 5


class GaitEvents(NamedTuple):
    """Contact events of one foot.

    Attributes:
        heel_strikes_s: Times at which contact starts [s], increasing.
        toe_offs_s: Times at which contact ends [s], increasing.
        starts_in_contact: Whether the foot was in contact at the start of the
            recording. With it the contact state is known at every time: the events
            alternate (a toe-off comes first exactly when this is True).
    """

    heel_strikes_s: np.ndarray
    toe_offs_s: np.ndarray
    starts_in_contact: bool


class StrideTable(NamedTuple):
    """Per-stride timing of one foot; all arrays have one entry per complete stride.

    Attributes:
        start_s: Heel strike that opens the stride [s].
        end_s: Next heel strike of the same foot, closing the stride [s].
        duration_s: ``end_s - start_s`` [s].
        toe_off_s: Toe-off within the stride [s].
        stance_share: Fraction of the stride in contact,
            ``(toe_off_s - start_s) / duration_s`` (about 0.6 in normal walking).
    """

    start_s: np.ndarray
    end_s: np.ndarray
    duration_s: np.ndarray
    toe_off_s: np.ndarray
    stance_share: np.ndarray


# ---------------------------------------------------------------------------------
# Validation helpers
# ---------------------------------------------------------------------------------


def _as_time_axis(values: npt.ArrayLike, name: str) -> np.ndarray:
    """A 1-D finite, strictly increasing float array (may be empty)."""
    array = np.asarray(values, dtype=np.float64)
    if array.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        first = int(np.flatnonzero(~np.isfinite(array))[0])
        raise ValueError(f"{name} must be finite, but {name}[{first}] = {array[first]}")
    steps = np.diff(array)
    if np.any(steps <= 0.0):
        first = int(np.flatnonzero(steps <= 0.0)[0])
        raise ValueError(
            f"{name} must be strictly increasing, but {name}[{first + 1}] = "
            f"{array[first + 1]} follows {name}[{first}] = {array[first]}"
        )
    return array


def _check_alternation(events: GaitEvents, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Validate one foot's events; return them sorted as (times, is_heel_strike)."""
    heel_strikes = _as_time_axis(events.heel_strikes_s, f"{name}.heel_strikes_s")
    toe_offs = _as_time_axis(events.toe_offs_s, f"{name}.toe_offs_s")
    times = np.concatenate([heel_strikes, toe_offs])
    is_heel_strike = np.concatenate(
        [np.ones(heel_strikes.size, dtype=bool), np.zeros(toe_offs.size, dtype=bool)]
    )
    order = np.argsort(times, kind="stable")
    times, is_heel_strike = times[order], is_heel_strike[order]
    # After a heel strike the foot is in contact, so the next event must be a toe-off;
    # the first event is a toe-off exactly when the recording starts in contact.
    expected = np.arange(times.size) % 2 == (1 if events.starts_in_contact else 0)
    broken = is_heel_strike != expected
    broken[1:] |= np.diff(times) <= 0.0  # a heel strike and a toe-off at the same time
    if np.any(broken):
        first = int(np.flatnonzero(broken)[0])
        raise ValueError(
            f"{name}: heel strikes and toe-offs must alternate, starting with a "
            f"{'toe-off' if events.starts_in_contact else 'heel strike'} "
            f"(starts_in_contact={events.starts_in_contact}); event {first} at "
            f"t = {times[first]:.6f} s breaks the sequence"
        )
    return times, is_heel_strike


def _toe_off_per_stride(heel_strikes: np.ndarray, toe_offs: np.ndarray) -> np.ndarray:
    """The single toe-off inside each stride [HS_k, HS_k+1]; raise if not exactly one."""
    stride_of_toe_off = np.searchsorted(heel_strikes, toe_offs, side="right") - 1
    inside = (stride_of_toe_off >= 0) & (stride_of_toe_off < heel_strikes.size - 1)
    counts = np.bincount(stride_of_toe_off[inside], minlength=heel_strikes.size - 1)
    if np.any(counts != 1):
        k = int(np.flatnonzero(counts != 1)[0])
        raise ValueError(
            f"toe_offs_s must hold exactly one toe-off within each stride, but stride "
            f"{k} [{heel_strikes[k]:.6f}, {heel_strikes[k + 1]:.6f}] s has {counts[k]}"
        )
    per_stride = np.empty(heel_strikes.size - 1)
    per_stride[stride_of_toe_off[inside]] = toe_offs[inside]
    if np.any(per_stride <= heel_strikes[:-1]):
        k = int(np.flatnonzero(per_stride <= heel_strikes[:-1])[0])
        raise ValueError(
            f"toe_offs_s: the toe-off of stride {k} coincides with its heel strike at "
            f"{heel_strikes[k]:.6f} s"
        )
    return per_stride


# ---------------------------------------------------------------------------------
# Event detection
# ---------------------------------------------------------------------------------


def detect_gait_events(
    time_s: npt.ArrayLike,
    normal_force_n: npt.ArrayLike,
    threshold_n: float = CONTACT_THRESHOLD_N,
    min_flight_s: float = MIN_FLIGHT_S,
    min_contact_s: float = MIN_CONTACT_S,
) -> GaitEvents:
    """Heel strikes and toe-offs of one foot from its vertical contact force.

    The one event definition, :func:`ca_biped.control.events.detect_foot_events` (the online
    detector run over the trace: flights shorter than ``min_flight_s`` are bounces, contacts
    shorter than ``min_contact_s`` scuffs; events dated at the interpolated threshold
    crossing), with the trace validated and the result as arrays.

    Args:
        time_s: Sample times [s], 1-D, strictly increasing.
        normal_force_n: Vertical contact force of one foot [N], same length. Call once
            per foot.
        threshold_n: Contact threshold [N], > 0 (default 2 % of the model's body weight).
        min_flight_s: Shortest flight that ends a stance [s], >= 0.
        min_contact_s: Shortest contact that starts a stance [s], >= 0.

    Returns:
        The foot's :class:`GaitEvents`.

    Raises:
        ValueError: Bad shapes, lengths, non-finite values, non-increasing time, or a
            threshold / duration out of range; the message names the argument.
    """
    time = _as_time_axis(time_s, "time_s")
    force = np.asarray(normal_force_n, dtype=np.float64)
    if force.ndim != 1 or force.shape != time.shape:
        raise ValueError(
            f"normal_force_n must be 1-D with one value per entry of time_s "
            f"({time.size}), got shape {force.shape}"
        )
    if time.size < 2:
        raise ValueError(f"time_s needs at least 2 samples, got {time.size}")
    if not np.all(np.isfinite(force)):
        first = int(np.flatnonzero(~np.isfinite(force))[0])
        raise ValueError(
            f"normal_force_n must be finite, but normal_force_n[{first}] = {force[first]}"
        )
    events = detect_foot_events(
        time.tolist(), force.tolist(), threshold_n, min_flight_s, min_contact_s
    )
    return GaitEvents(
        heel_strikes_s=np.asarray(events.heel_strikes_s, dtype=np.float64),
        toe_offs_s=np.asarray(events.toe_offs_s, dtype=np.float64),
        starts_in_contact=events.starts_in_contact,
    )


# ---------------------------------------------------------------------------------
# Perry sub-phase labels
# ---------------------------------------------------------------------------------


def label_perry_phases(
    time_s: npt.ArrayLike,
    heel_strikes_s: npt.ArrayLike,
    toe_offs_s: npt.ArrayLike | None = None,
    boundaries_pct: tuple[float, ...] = PERRY_BOUNDARIES_PCT,
    split_at_toe_off: bool = False,
) -> np.ndarray:
    """Perry sub-phase code 0..7 of every sample, from one foot's heel strikes.

    Each complete stride ``[HS_k, HS_k+1)`` is divided by ``boundaries_pct``: a sample
    at ``p`` % of its stride gets the code ``k`` with
    ``boundaries_pct[k] <= p < boundaries_pct[k + 1]``, so the sample at or just after
    each heel strike is IC (0). Samples before the first heel strike, at or after the
    last one (which opens a stride the recording does not finish) get -1.

    With ``split_at_toe_off=True`` the stance/swing split is placed at the measured
    toe-off instead of at ``boundaries_pct[5]`` (60 %): stance ``[HS_k, TO_k)`` is
    mapped linearly onto ``[0, 60)`` % and swing ``[TO_k, HS_k+1)`` onto ``[60, 100)``
    %, so the stance sub-phases keep their proportions of the measured stance and
    the swing ones of the measured swing.

    Args:
        time_s: Sample times [s], 1-D, strictly increasing.
        heel_strikes_s: The foot's heel strikes [s], strictly increasing, at least two.
        toe_offs_s: The foot's toe-offs [s]; only with ``split_at_toe_off=True``, which
            requires exactly one toe-off inside each complete stride.
        boundaries_pct: Nine strictly increasing boundaries from 0 to 100 [%].
        split_at_toe_off: Use the measured toe-off as the stance/swing split.

    Returns:
        int64 array of codes 0..7, or -1 outside complete strides, one per sample.

    Raises:
        ValueError: Bad or inconsistent input, naming the argument.
        NotEnoughDataError: Fewer than two heel strikes (no complete stride).
    """
    time = _as_time_axis(time_s, "time_s")
    heel_strikes = _as_time_axis(heel_strikes_s, "heel_strikes_s")
    boundaries = np.asarray(validate_boundaries_pct(boundaries_pct, 8, "boundaries_pct"))
    if heel_strikes.size < 2:
        raise NotEnoughDataError(
            f"heel_strikes_s needs at least 2 heel strikes for one complete stride, got "
            f"{heel_strikes.size}"
        )
    if split_at_toe_off and toe_offs_s is None:
        raise ValueError("split_at_toe_off=True needs toe_offs_s")
    if not split_at_toe_off and toe_offs_s is not None:
        raise ValueError(
            "toe_offs_s is only used with split_at_toe_off=True; pass that flag or drop toe_offs_s"
        )

    stride = np.searchsorted(heel_strikes, time, side="right") - 1
    valid = (stride >= 0) & (stride < heel_strikes.size - 1)
    k = stride[valid]
    t = time[valid]
    start, end = heel_strikes[k], heel_strikes[k + 1]
    if split_at_toe_off:
        toe_offs = _as_time_axis(toe_offs_s, "toe_offs_s")  # type: ignore[arg-type]
        toe_off = _toe_off_per_stride(heel_strikes, toe_offs)[k]
        split = boundaries[_SWING_START_INDEX]
        percent = np.where(
            t < toe_off,
            split * (t - start) / (toe_off - start),
            split + (100.0 - split) * (t - toe_off) / (end - toe_off),
        )
    else:
        percent = 100.0 * (t - start) / (end - start)

    labels = np.full(time.size, -1, dtype=np.int64)
    labels[valid] = np.searchsorted(boundaries[1:-1], percent, side="right")
    return labels


# ---------------------------------------------------------------------------------
# Stride metrics
# ---------------------------------------------------------------------------------


def stride_table(events: GaitEvents) -> StrideTable:
    """Timing of every complete stride of one foot.

    Args:
        events: The foot's events (e.g. from :func:`detect_gait_events`).

    Returns:
        A :class:`StrideTable` with one row per pair of consecutive heel strikes.

    Raises:
        ValueError: Events that do not alternate or a stride without exactly one
            toe-off.
        NotEnoughDataError: Fewer than two heel strikes.
    """
    _check_alternation(events, "events")
    heel_strikes = np.asarray(events.heel_strikes_s, dtype=np.float64)
    if heel_strikes.size < 2:
        raise NotEnoughDataError(f"a stride needs two heel strikes, got {heel_strikes.size}")
    toe_off = _toe_off_per_stride(heel_strikes, np.asarray(events.toe_offs_s, np.float64))
    start, end = heel_strikes[:-1], heel_strikes[1:]
    duration = end - start
    return StrideTable(
        start_s=start,
        end_s=end,
        duration_s=duration,
        toe_off_s=toe_off,
        stance_share=(toe_off - start) / duration,
    )


def compute_cadence_steps_per_min(table: StrideTable) -> float:
    """Cadence [steps/min] from the mean stride time: two steps per stride.

    Raises:
        NotEnoughDataError: An empty table.
    """
    if table.duration_s.size == 0:
        raise NotEnoughDataError("the stride table is empty: no stride to time")
    return 2.0 * 60.0 / float(np.mean(table.duration_s))


def _contact_state(
    times: np.ndarray, is_heel_strike: np.ndarray, starts: bool, at: np.ndarray
) -> np.ndarray:
    """Contact state of a foot at the times ``at`` (events sorted and alternating)."""
    last = np.searchsorted(times, at, side="right") - 1
    state = np.full(at.shape, starts)
    after_event = last >= 0
    state[after_event] = is_heel_strike[last[after_event]]
    return state


def double_support_share(events_left: GaitEvents, events_right: GaitEvents) -> float:
    """Fraction of time both feet are in contact, over complete gait cycles.

    The cycles are the complete strides of the first foot (``events_left``): the
    window runs from its first to its last heel strike. The contact state of each foot
    at every instant follows from its alternating events and ``starts_in_contact``, so
    both must come from the same recording. Normal walking gives about 0.2 (two
    double-support periods of about 10 % of the cycle each).

    Args:
        events_left: Events of the reference foot (at least two heel strikes).
        events_right: Events of the other foot.

    Returns:
        Double-support time divided by the window length, in [0, 1].

    Raises:
        ValueError: Events that do not alternate.
        NotEnoughDataError: The reference foot has fewer than two heel strikes.
    """
    left_times, left_hs = _check_alternation(events_left, "events_left")
    right_times, right_hs = _check_alternation(events_right, "events_right")
    left_strikes = left_times[left_hs]
    if left_strikes.size < 2:
        raise NotEnoughDataError(
            "events_left needs at least two heel strikes for one complete gait cycle, "
            f"got {left_strikes.size}"
        )
    window_start, window_end = left_strikes[0], left_strikes[-1]
    # Both contact states are constant between consecutive event times, so evaluating
    # them at the middle of every elementary interval integrates their product exactly.
    inner = np.concatenate([left_times, right_times])
    inner = inner[(inner > window_start) & (inner < window_end)]
    edges = np.unique(np.concatenate([[window_start, window_end], inner]))
    middles = 0.5 * (edges[:-1] + edges[1:])
    both = _contact_state(
        left_times, left_hs, events_left.starts_in_contact, middles
    ) & _contact_state(right_times, right_hs, events_right.starts_in_contact, middles)
    return float(np.sum(np.diff(edges)[both]) / (window_end - window_start))
