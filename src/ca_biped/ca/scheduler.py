"""The gait-phase scheduler: a per-leg clock through the CA states, corrected by events.

The walking controller calls :meth:`PhaseScheduler.update` every control tick
(250-1000 Hz). Per leg the scheduler keeps the cycle fraction ``c`` (advancing at
``1 / period_s`` per second), the current and previous CA code and the CA's Eq. 5
prediction of the next code (:mod:`ca_biped.ca.rules`). Plain Python, no numpy, no mujoco:
at this size a few float operations on lists beat any array library.

Behaviour
---------
* **Clock.** ``c`` of each leg is computed from an anchor, ``c = c0 + (t - t0) / period``,
  so it does not drift by summing per-tick increments. When ``c`` reaches the end of the
  current state the leg advances one state (cause ``"clock"``); a tick that jumps over
  several boundaries records each crossing in time order (both legs interleaved), each
  stamped with its interpolated crossing time (never later than the tick). Crossings
  of the two legs within 1 ns count as simultaneous, and an entry into swing is then
  processed last, so a leg leaving swing exactly when the other enters it (six-state
  variant without the TSw hold) is not a priority violation.
* **Reset.** :meth:`PhaseScheduler.reset` puts the right leg half a cycle after the left
  one (``c_right = c_left + 0.5 mod 1``), the CA's contralateral offset. Each leg's
  previous code is set to the state before its current one, as if it had walked there,
  so the CA can predict from the first tick.
* **Events** (reported per tick, index 0 left, 1 right; heel strikes are handled before
  toe-offs, left before right):

  - *heel strike* of leg X puts X in IC with ``c = 0`` (cause ``"event"``). The other leg
    Y should then be in ``contralateral(IC of X)`` (PSw; the merged ISw in the six-state
    variant). If it is not, Y is set to the start of that state (cause ``"rule"``). This
    keeps the half-cycle relation at every heel strike: X's LR coincides with Y's PSw.
  - *toe-off* of leg X puts X in the first swing state (ISw) with ``c`` at the variant's
    toe-off instant: the start of ISw in the eight-state variant; 60 % (Perry's end of
    pre-swing) inside the merged initial swing of the six-state variant.
  - An event that leaves the leg's code unchanged (e.g. a toe-off while the clock has
    already moved the leg into ISw) only re-anchors the clock; it records nothing.
* **Hold at the end of terminal swing.** With ``hold_swing_until_heel_strike`` (default),
  a leg whose clock reaches the end of TSw stays in TSw with ``c = 1.0`` until its heel
  strike is reported. Without it the clock wraps to IC (cause ``"clock"``).
* **Priority rule.** A leg may not enter swing (by clock or by toe-off) while the other
  leg is in swing. It is then held at the end of its last stance state (PSw, or TSt in
  the six-state variant; phase fraction 1, clock stopped) and a :class:`Violation` of kind
  ``"priority"`` is recorded. It enters swing (cause ``"clock"``) as soon as the other leg
  leaves swing. A toe-off from an earlier stance state is deferred the same way (the
  leg moves to the end of its last stance state and waits). A tick with both legs in
  swing is never returned.
* **Records.** Every change of a leg's code is a :class:`Transition`; it carries the
  CA's prediction for that leg from its (previous, current) pair (None if that pair was
  not a valid consecutive pair) and ``mismatch = to_code != predicted_code``, so a
  transition the CA could not predict counts as a mismatch. Drain them with
  :meth:`PhaseScheduler.pop_transitions` / :meth:`PhaseScheduler.pop_violations`; the
  counters keep running totals since the last reset.

Hot path
--------
:class:`SchedulerTick` is one flat NamedTuple (13 fields, built with ``tuple.__new__``),
which measured about three times cheaper than a tuple of two per-leg NamedTuples; the
per-leg view :class:`LegTick` is built only on demand (``tick.left``, ``tick.leg(i)``).
A tick without a boundary crossing or event does two clock evaluations, one comparison
per leg and one tuple build; everything else (records, notes, predictions) happens only
on transitions.

In the six-state variant pre-swing is part of the swing state, so there is no double
support: if a heel strike comes after the other leg's clock has reached the end of
terminal stance, that leg is held (a priority violation) until the heel strike.
"""

from __future__ import annotations

import bisect
import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final, NamedTuple

from ca_biped.ca.rules import (
    EIGHT_STATE,
    PERRY_BOUNDARIES_PCT,
    GaitVariant,
    Leg,
    SubPhase,
    build_prediction_table,
    classify_pair,
    validate_boundaries_pct,
)
from ca_biped.exceptions import ConfigError, PriorityViolationError, TimeStampError

__all__ = [
    "Cause",
    "Hold",
    "LegTick",
    "PhaseScheduler",
    "SchedulerConfig",
    "SchedulerSnapshot",
    "SchedulerTick",
    "Transition",
    "Violation",
]

_INF: Final = math.inf
#: Clock crossings of the two legs closer than this are treated as simultaneous [s]
#: (far below a control tick, far above float rounding of the crossing times).
_TIE_S: Final = 1e-9
_NO_EVENTS: Final = (False, False)
_LEGS: Final = (Leg.LEFT, Leg.RIGHT)
_new = tuple.__new__
_RELEASED: Final = "released after priority hold"
_DEFERRED: Final = "toe-off deferred by priority rule"
_ALWAYS_NOTED: Final = (_RELEASED, _DEFERRED)


class Cause(str, enum.Enum):
    """What made a leg's CA code change (the ``cause`` of a :class:`Transition`)."""

    CLOCK = "clock"  # a sub-phase boundary crossing, or the release after a priority hold
    EVENT = "event"  # a heel strike or a toe-off of this leg
    RULE = "rule"  # the contralateral rule at the other leg's heel strike

    def __str__(self) -> str:
        """The value (a plain str-mixin Enum would print ``Cause.CLOCK``)."""
        return self.value

    def __format__(self, format_spec: str) -> str:
        return format(self.value, format_spec)


class Hold(enum.IntEnum):
    """Why a leg's clock is stopped."""

    FREE = 0  # running
    TSW = 1  # at the end of TSw, waiting for its heel strike
    PRIORITY = 2  # at the end of stance, waiting for the other leg to leave swing
    RULE = 3  # at the end of TSt, waiting for the other leg's heel strike


@dataclass(frozen=True)
class SchedulerConfig:
    """Configuration of :class:`PhaseScheduler`.

    Attributes:
        period_s: Gait-cycle period of each leg's clock [s]; finite and > 0.
        boundaries_pct: State boundaries [% of the cycle]: one more value than the
            variant has states, starting at 0, ending at 100, strictly increasing, and
            swing may not start before 50 % (otherwise the half-cycle offset alone would
            put both legs in swing). For the six-state variant pass
            ``SIX_STATE.boundaries_pct`` or use :meth:`for_variant`.
        variant: The CA state set (:data:`~ca_biped.ca.rules.EIGHT_STATE` by default).
        hold_swing_until_heel_strike: Keep a leg in TSw at ``c = 1`` until its heel strike
            instead of wrapping to IC by the clock.
        hold_stance_for_contralateral_strike: Let a leg enter ``contralateral(IC)`` (PSw)
            only through the rule at the other leg's heel strike: a leg whose clock reaches
            the end of TSt while the other leg is still in swing waits there (no record;
            it is the CA's own relation, not a violation). This keeps pre-swing from
            starting before the other foot is down.
    """

    period_s: float = 1.1
    boundaries_pct: tuple[float, ...] = PERRY_BOUNDARIES_PCT
    variant: GaitVariant = EIGHT_STATE
    hold_swing_until_heel_strike: bool = True
    hold_stance_for_contralateral_strike: bool = False

    def __post_init__(self) -> None:
        p = self.period_s
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not math.isfinite(p) or p <= 0:
            raise ConfigError(f"period_s must be a finite number > 0 [s], got {p!r}")
        if not isinstance(self.variant, GaitVariant):
            raise ConfigError(f"variant must be a GaitVariant, got {self.variant!r}")
        variant = self.variant
        validate_boundaries_pct(
            self.boundaries_pct,
            variant.n_states,
            f"boundaries_pct (for the {variant.name} variant)",
        )
        swing_start = self.boundaries_pct[variant.n_stance]
        if swing_start < 50:
            raise ConfigError(
                f"boundaries_pct must not start swing before 50 % of the cycle (the legs are "
                f"half a cycle apart, so both would swing at once), got swing start "
                f"{swing_start!r} in {self.boundaries_pct!r}"
            )
        variant.resolve_toe_off_pct(self.boundaries_pct)
        if not isinstance(self.hold_stance_for_contralateral_strike, bool):
            raise ConfigError(
                f"hold_stance_for_contralateral_strike must be a bool, got "
                f"{self.hold_stance_for_contralateral_strike!r}"
            )
        if not isinstance(self.hold_swing_until_heel_strike, bool):
            raise ConfigError(
                f"hold_swing_until_heel_strike must be a bool, got "
                f"{self.hold_swing_until_heel_strike!r}"
            )

    @classmethod
    def for_variant(
        cls,
        variant: GaitVariant,
        period_s: float = 1.1,
        hold_swing_until_heel_strike: bool = True,
    ) -> SchedulerConfig:
        """A config using the variant's own default boundaries."""
        return cls(period_s, variant.boundaries_pct, variant, hold_swing_until_heel_strike)

    @property
    def toe_off_fraction(self) -> float:
        """Cycle fraction a toe-off event puts the leg at [0, 1)."""
        return self.variant.resolve_toe_off_pct(self.boundaries_pct) / 100.0


class Transition(NamedTuple):
    """One change of a leg's CA code.

    Attributes:
        time_s: When it happened [s] (interpolated crossing time for clock transitions).
        leg: The leg whose code changed.
        from_code: Code before, 0..15.
        to_code: Code after, 0..15.
        cause: ``"clock"`` (boundary crossing or release after a priority hold),
            ``"event"`` (heel strike or toe-off) or ``"rule"`` (contralateral rule at the
            other leg's heel strike).
        predicted_code: The CA's Eq. 5 prediction from the leg's (previous, current) pair,
            None if that pair was not a valid consecutive pair.
        mismatch: ``to_code != predicted_code`` (True also when there was no prediction).
        note: Human-readable context for mismatches and special cases, else None.
    """

    time_s: float
    leg: Leg
    from_code: int
    to_code: int
    cause: Cause
    predicted_code: int | None
    mismatch: bool
    note: str | None = None


class Violation(NamedTuple):
    """A request the scheduler refused (it never produces the violating state).

    Attributes:
        time_s: When the request was refused [s].
        leg: The leg that was held.
        kind: ``"priority"``: the leg would have entered swing with the other in swing.
        cause: What asked for it: ``"clock"`` or ``"event"`` (a toe-off).
        held_code: The code the leg is held in (end of its last stance state).
        blocked_code: The swing code it was kept out of.
        other_code: The other leg's code at that time.
        note: Human-readable summary.
    """

    time_s: float
    leg: Leg
    kind: str
    cause: Cause
    held_code: int
    blocked_code: int
    other_code: int
    note: str


class LegTick(NamedTuple):
    """One leg's part of a :class:`SchedulerTick`.

    Attributes:
        code: Current CA code 0..15.
        sub_phase: Short name of the state, e.g. ``"PSw"``.
        phase_fraction: Progress through the current state [0, 1].
        cycle_fraction: The leg's cycle fraction ``c`` [0, 1] (1 only while held in TSw).
        predicted_code: The CA's prediction of the next code, None if it has none.
        is_stance: True in a stance state.
    """

    code: int
    sub_phase: str
    phase_fraction: float
    cycle_fraction: float
    predicted_code: int | None
    is_stance: bool


class SchedulerTick(NamedTuple):
    """The scheduler's output for one instant: flat, so it is one tuple to build.

    Use :attr:`left`, :attr:`right` or :meth:`leg` for a per-leg :class:`LegTick`.
    """

    time_s: float
    left_code: int
    left_sub_phase: str
    left_phase_fraction: float
    left_cycle_fraction: float
    left_predicted_code: int | None
    left_is_stance: bool
    right_code: int
    right_sub_phase: str
    right_phase_fraction: float
    right_cycle_fraction: float
    right_predicted_code: int | None
    right_is_stance: bool

    @property
    def left(self) -> LegTick:
        """The left leg's view."""
        return _new(LegTick, self[1:7])

    @property
    def right(self) -> LegTick:
        """The right leg's view."""
        return _new(LegTick, self[7:13])

    def leg(self, leg: Leg | int) -> LegTick:
        """The view of leg 0 (left) or 1 (right)."""
        if leg == 0:
            return self.left
        if leg == 1:
            return self.right
        raise ValueError(f"leg must be 0 (left) or 1 (right), got {leg!r}")

    @property
    def codes(self) -> tuple[int, int]:
        """(left code, right code)."""
        return (self[1], self[7])


@dataclass(frozen=True)
class SchedulerSnapshot:
    """The mutable state of a :class:`PhaseScheduler` (per-leg pairs are (left, right)).

    The configuration and the tables derived from it are immutable and not included, so a
    snapshot restores only into a scheduler with the same configuration.
    """

    c0: tuple[float, ...]  # clock anchors: cycle fraction at t0
    t0: tuple[float, ...]  # clock anchor times [s]
    div: tuple[float, ...]  # periods [s], inf while held
    lim: tuple[float, ...]  # cycle fractions ending the current states, inf while held
    hold: tuple[Hold, ...]
    idx: tuple[int, ...]  # positions of the current states in the variant
    code: tuple[int, ...]
    prev: tuple[int, ...]
    pred: tuple[int | None, ...]
    transitions: tuple[Transition, ...]  # recorded and not yet popped
    violations: tuple[Violation, ...]
    n_transitions: int
    n_mismatches: int
    n_violations: int
    time_s: float
    tick: SchedulerTick


class PhaseScheduler:
    """Per-leg CA-state clock with event corrections, priority rule and records.

    See the module docstring for the behaviour. ``update`` must be called with
    nondecreasing ``time_s``.
    """

    __slots__ = (
        "_c0",
        "_code",
        "_codes",
        "_config",
        "_div",
        "_ends",
        "_first_swing",
        "_hold",
        "_hold_stance",
        "_hold_swing",
        "_idx",
        "_labels",
        "_last",
        "_lim",
        "_n_mismatches",
        "_n_transitions",
        "_n_violations",
        "_period",
        "_pred",
        "_pred_table",
        "_prev",
        "_rule_target",
        "_stance",
        "_starts",
        "_t0",
        "_tick",
        "_time",
        "_toe_off",
        "_transitions",
        "_violations",
        "_widths",
    )

    # Per-leg state, index 0 left, 1 right (lists, mutated in place on the hot path).
    _c0: list[float]  # clock anchor: cycle fraction at time _t0
    _t0: list[float]  # clock anchor time [s]
    _div: list[float]  # period [s], or inf while the clock is held
    _lim: list[float]  # cycle fraction ending the current state, or inf while held
    _hold: list[Hold]
    _idx: list[int]  # position of the current state in the variant
    _code: list[int]
    _prev: list[int]
    _pred: list[int | None]
    _transitions: list[Transition]
    _violations: list[Violation]

    def __init__(
        self,
        config: SchedulerConfig | None = None,
        *,
        time_s: float = 0.0,
        left_cycle_fraction: float = 0.0,
    ) -> None:
        cfg = SchedulerConfig() if config is None else config
        if not isinstance(cfg, SchedulerConfig):
            raise ConfigError(f"config must be a SchedulerConfig, got {cfg!r}")
        self._config = cfg
        variant = cfg.variant
        n = variant.n_states
        fractions = [b / 100.0 for b in cfg.boundaries_pct]
        self._starts = tuple(fractions[:n])
        self._ends = tuple(fractions[1:])
        # Widths from the same floats as starts/ends, so (end - start) / width == 1.0
        # exactly for a leg held at the end of a state.
        self._widths = tuple(e - s for s, e in zip(self._starts, self._ends, strict=True))
        self._labels = variant.labels
        self._stance = tuple(p.is_stance for p in variant.sub_phases)
        self._codes = (variant.codes(Leg.LEFT), variant.codes(Leg.RIGHT))
        self._pred_table = build_prediction_table(variant)
        self._first_swing = variant.n_stance
        self._last = n - 1
        # contralateral(IC of X) is the other leg's state half the cycle (n/2 states) on.
        self._rule_target = variant.index_of[variant.rules[SubPhase.IC.value] & 0b0111]
        self._toe_off = cfg.toe_off_fraction
        self._period = float(cfg.period_s)
        self._hold_swing = cfg.hold_swing_until_heel_strike
        self._hold_stance = cfg.hold_stance_for_contralateral_strike
        self.reset(time_s, left_cycle_fraction)

    # ------------------------------------------------------------------ public API

    @property
    def config(self) -> SchedulerConfig:
        """The configuration."""
        return self._config

    @property
    def time_s(self) -> float:
        """Time of the last reset or update [s]."""
        return self._time

    @property
    def tick(self) -> SchedulerTick:
        """The tick returned by the last reset or update."""
        return self._tick

    @property
    def transition_count(self) -> int:
        """Transitions recorded since the last reset (drained or not)."""
        return self._n_transitions

    @property
    def mismatch_count(self) -> int:
        """Transitions with ``mismatch`` since the last reset."""
        return self._n_mismatches

    @property
    def violation_count(self) -> int:
        """Violations recorded since the last reset."""
        return self._n_violations

    def snapshot(self) -> SchedulerSnapshot:
        """The scheduler's mutable state (clocks, codes, holds, records, counters)."""
        return SchedulerSnapshot(
            tuple(self._c0),
            tuple(self._t0),
            tuple(self._div),
            tuple(self._lim),
            tuple(self._hold),
            tuple(self._idx),
            tuple(self._code),
            tuple(self._prev),
            tuple(self._pred),
            tuple(self._transitions),
            tuple(self._violations),
            self._n_transitions,
            self._n_mismatches,
            self._n_violations,
            self._time,
            self._tick,
        )

    def restore(self, snapshot: SchedulerSnapshot) -> None:
        """Return to a :meth:`snapshot` taken from a scheduler with the same config.

        Raises:
            TypeError: ``snapshot`` is not a :class:`SchedulerSnapshot`.
        """
        if not isinstance(snapshot, SchedulerSnapshot):
            raise TypeError(f"expected a SchedulerSnapshot, got {type(snapshot).__name__}")
        self._c0 = list(snapshot.c0)
        self._t0 = list(snapshot.t0)
        self._div = list(snapshot.div)
        self._lim = list(snapshot.lim)
        self._hold = list(snapshot.hold)
        self._idx = list(snapshot.idx)
        self._code = list(snapshot.code)
        self._prev = list(snapshot.prev)
        self._pred = list(snapshot.pred)
        self._transitions = list(snapshot.transitions)
        self._violations = list(snapshot.violations)
        self._n_transitions = snapshot.n_transitions
        self._n_mismatches = snapshot.n_mismatches
        self._n_violations = snapshot.n_violations
        self._time = snapshot.time_s
        self._tick = snapshot.tick

    def pop_transitions(self) -> list[Transition]:
        """Return and forget the transitions recorded since the last call."""
        out = self._transitions
        self._transitions = []
        return out

    def pop_violations(self) -> list[Violation]:
        """Return and forget the violations recorded since the last call."""
        out = self._violations
        self._violations = []
        return out

    def reset(self, time_s: float, left_cycle_fraction: float = 0.0) -> SchedulerTick:
        """Restart both clocks: left at ``left_cycle_fraction``, right half a cycle on.

        Discards undrained records and zeroes the counters.

        Raises:
            TimeStampError: ``time_s`` is not a finite number.
            ConfigError: ``left_cycle_fraction`` is not a number in [0, 1).
        """
        if isinstance(time_s, bool) or not isinstance(time_s, (int, float)):
            raise TimeStampError(f"time_s must be a finite number [s], got {time_s!r}")
        if not math.isfinite(time_s):
            raise TimeStampError(f"time_s must be a finite number [s], got {time_s!r}")
        f = left_cycle_fraction
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not 0.0 <= f < 1.0:
            raise ConfigError(f"left_cycle_fraction must be a number in [0, 1), got {f!r}")
        cycle = (float(f), (f + 0.5) % 1.0)
        n = self._last + 1
        self._time = time_s
        self._c0 = list(cycle)
        self._t0 = [time_s, time_s]
        self._div = [self._period, self._period]
        self._hold = [Hold.FREE, Hold.FREE]
        self._idx = [0, 0]
        self._code = [0, 0]
        self._prev = [0, 0]
        self._pred = [None, None]
        self._lim = [0.0, 0.0]
        for leg in (0, 1):
            i = bisect.bisect_right(self._starts, cycle[leg]) - 1
            codes = self._codes[leg]
            self._idx[leg] = i
            self._code[leg] = codes[i]
            self._prev[leg] = codes[(i - 1) % n]
            self._pred[leg] = self._pred_table[codes[(i - 1) % n] * 16 + codes[i]]
            self._lim[leg] = self._ends[i]
        self._transitions = []
        self._violations = []
        self._n_transitions = 0
        self._n_mismatches = 0
        self._n_violations = 0
        return self._build_tick(time_s)

    def update(
        self,
        time_s: float,
        heel_strike: Sequence[bool] = _NO_EVENTS,
        toe_off: Sequence[bool] = _NO_EVENTS,
    ) -> SchedulerTick:
        """Advance to ``time_s`` and apply the events observed at that instant.

        Args:
            time_s: Current time [s], finite and not before the previous call.
            heel_strike: (left, right) heel strike detected at ``time_s``.
            toe_off: (left, right) toe-off detected at ``time_s``.

        Returns:
            The :class:`SchedulerTick` at ``time_s``.

        Raises:
            TimeStampError: ``time_s`` is not finite or goes backwards.
        """
        # One chained comparison rejects NaN, +-inf and time going backwards.
        if not 0.0 <= time_s - self._time < _INF:
            raise self._time_error(time_s)
        self._time = time_s
        c0 = self._c0
        t0 = self._t0
        div = self._div
        lim = self._lim
        # A held leg has div = lim = inf, so its c stays at c0 and never "crosses".
        cl = c0[0] + (time_s - t0[0]) / div[0]
        cr = c0[1] + (time_s - t0[1]) / div[1]
        if (
            cl >= lim[0]
            or cr >= lim[1]
            or heel_strike[0]
            or heel_strike[1]
            or toe_off[0]
            or toe_off[1]
        ):
            self._step_slow(time_s, heel_strike, toe_off)
            cl = c0[0] + (time_s - t0[0]) / div[0]
            cr = c0[1] + (time_s - t0[1]) / div[1]
        idx = self._idx
        il = idx[0]
        ir = idx[1]
        starts = self._starts
        widths = self._widths
        labels = self._labels
        stance = self._stance
        code = self._code
        pred = self._pred
        tick = _new(
            SchedulerTick,
            (
                time_s,
                code[0],
                labels[il],
                (cl - starts[il]) / widths[il],
                cl,
                pred[0],
                stance[il],
                code[1],
                labels[ir],
                (cr - starts[ir]) / widths[ir],
                cr,
                pred[1],
                stance[ir],
            ),
        )
        self._tick = tick
        return tick

    # ------------------------------------------------------------------ internals

    def _time_error(self, time_s: object) -> TimeStampError:
        return TimeStampError(
            f"time_s must be finite and not before the previous time {self._time!r} s, "
            f"got {time_s!r}"
        )

    def _build_tick(self, time_s: float) -> SchedulerTick:
        c = [self._c0[k] + (time_s - self._t0[k]) / self._div[k] for k in (0, 1)]
        fields: list[object] = [time_s]
        for k in (0, 1):
            i = self._idx[k]
            fields += (
                self._code[k],
                self._labels[i],
                (c[k] - self._starts[i]) / self._widths[i],
                c[k],
                self._pred[k],
                self._stance[i],
            )
        tick = _new(SchedulerTick, fields)
        self._tick = tick
        return tick

    def _in_swing(self, leg: int) -> bool:
        return self._idx[leg] >= self._first_swing

    def _step_slow(
        self, time_s: float, heel_strike: Sequence[bool], toe_off: Sequence[bool]
    ) -> None:
        """Boundary crossings in time order, then the events at ``time_s``."""
        c0 = self._c0
        t0 = self._t0
        div = self._div
        lim = self._lim
        last_tc = -_INF
        while True:
            first = -1
            second = -1
            t_first = t_second = 0.0
            for k in (0, 1):
                end = lim[k]
                if c0[k] + (time_s - t0[k]) / div[k] >= end:
                    tc = min(time_s, t0[k] + (end - c0[k]) * self._period)
                    if first < 0:
                        first, t_first = k, tc
                    elif tc < t_first:
                        second, t_second = first, t_first
                        first, t_first = k, tc
                    else:
                        second, t_second = k, tc
            if first < 0:
                break
            if (
                second >= 0
                and t_second - t_first <= _TIE_S
                and self._idx[first] + 1 == self._first_swing
            ):
                # Crossings closer than rounding error are simultaneous; then the other
                # leg's crossing (e.g. leaving swing) goes first, so that an entry into
                # swing at the same instant is not reported as a priority violation.
                first, t_first = second, t_second
            # Keep record times monotonic when a tie was reordered.
            last_tc = max(last_tc, t_first)
            self._cross(first, last_tc)
        for k in (0, 1):
            if heel_strike[k]:
                self._apply_heel_strike(k, time_s)
        for k in (0, 1):
            if toe_off[k]:
                self._apply_toe_off(k, time_s)
        if self._in_swing(0) and self._in_swing(1):  # pragma: no cover - invariant guard
            raise PriorityViolationError(
                f"internal error: both legs in swing at t = {time_s!r} s "
                f"(codes {self._code[0]:04b}, {self._code[1]:04b})"
            )

    def _anchor(self, leg: int, c: float, time_s: float) -> None:
        """Restart the leg's free-running clock at cycle fraction ``c`` at ``time_s``."""
        self._c0[leg] = c
        self._t0[leg] = time_s
        self._div[leg] = self._period
        self._hold[leg] = Hold.FREE
        self._lim[leg] = self._ends[self._idx[leg]]

    def _stop(self, leg: int, c: float, time_s: float, hold: Hold) -> None:
        """Freeze the leg's clock at ``c``."""
        self._c0[leg] = c
        self._t0[leg] = time_s
        self._div[leg] = _INF
        self._lim[leg] = _INF
        self._hold[leg] = hold

    def _cross(self, leg: int, tc: float) -> None:
        """The leg's clock reached the end of its current state at ``tc``."""
        i = self._idx[leg]
        if i == self._last:
            if self._hold_swing:
                self._stop(leg, 1.0, tc, Hold.TSW)
                return
            self._enter(leg, 0, tc, Cause.CLOCK, None)
            self._anchor(leg, 0.0, tc)
            self._release_if_free(tc)
            return
        if self._hold_stance and i + 1 == self._rule_target and self._in_swing(1 - leg):
            self._stop(leg, self._starts[i + 1], tc, Hold.RULE)
            return
        if i + 1 == self._first_swing and self._in_swing(1 - leg):
            self._hold_for_priority(leg, tc, Cause.CLOCK)
            return
        self._enter(leg, i + 1, tc, Cause.CLOCK, None)

    def _apply_heel_strike(self, leg: int, time_s: float) -> None:
        self._enter(leg, 0, time_s, Cause.EVENT, "heel strike")
        self._anchor(leg, 0.0, time_s)
        other = 1 - leg
        target = self._rule_target
        if self._idx[other] != target:
            self._enter(
                other,
                target,
                time_s,
                Cause.RULE,
                f"contralateral rule at {_LEGS[leg].name.lower()} heel strike",
            )
            self._anchor(other, self._starts[target], time_s)
        self._release_if_free(time_s)

    def _apply_toe_off(self, leg: int, time_s: float) -> None:
        if self._in_swing(1 - leg):
            self._hold_for_priority(leg, time_s, Cause.EVENT)
            return
        self._enter(leg, self._first_swing, time_s, Cause.EVENT, "toe-off")
        self._anchor(leg, self._toe_off, time_s)

    def _hold_for_priority(self, leg: int, time_s: float, cause: Cause) -> None:
        """Hold the leg at the end of its last stance state and record a violation."""
        last_stance = self._first_swing - 1
        other = 1 - leg
        if self._idx[leg] != last_stance:
            # A toe-off from an earlier stance state is deferred, not dropped: the leg
            # waits at the end of stance, ready to swing once the other leg lands.
            self._enter(leg, last_stance, time_s, cause, _DEFERRED)
        self._stop(leg, self._starts[self._first_swing], time_s, Hold.PRIORITY)
        held = self._code[leg]
        blocked = self._codes[leg][self._first_swing]
        other_code = self._code[other]
        what = "toe-off" if cause is Cause.EVENT else "clock"
        self._violations.append(
            Violation(
                time_s,
                _LEGS[leg],
                "priority",
                cause,
                held,
                blocked,
                other_code,
                f"{_LEGS[leg].name.lower()} {what} would enter {self._labels[self._first_swing]} "
                f"while {_LEGS[other].name.lower()} is in {self._labels[self._idx[other]]}; "
                f"held at end of {self._labels[last_stance]}",
            )
        )
        self._n_violations += 1

    def _release_if_free(self, time_s: float) -> None:
        """Let a priority-held leg enter swing once the other leg is out of swing."""
        for k in (0, 1):
            if self._hold[k] == Hold.PRIORITY and not self._in_swing(1 - k):
                self._enter(k, self._first_swing, time_s, Cause.CLOCK, _RELEASED)
                self._anchor(k, self._starts[self._first_swing], time_s)

    def _enter(self, leg: int, new_idx: int, time_s: float, cause: Cause, what: str | None) -> None:
        """Move the leg to state ``new_idx`` and record the transition (if it changes)."""
        old = self._code[leg]
        new = self._codes[leg][new_idx]
        if new == old:
            return
        predicted = self._pred[leg]
        mismatch = new != predicted
        # Notes are built only here, on transitions, never on the per-tick path. An
        # expected clock step or event needs none; rules, releases, deferrals and every
        # mismatch say what happened.
        note = None
        if mismatch:
            note = self._describe_mismatch(leg, old, new, predicted, what or cause)
        elif cause is Cause.RULE or what in _ALWAYS_NOTED:
            note = what
        self._transitions.append(
            _new(Transition, (time_s, _LEGS[leg], old, new, cause, predicted, mismatch, note))
        )
        self._n_transitions += 1
        if mismatch:
            self._n_mismatches += 1
        self._prev[leg] = old
        self._code[leg] = new
        self._idx[leg] = new_idx
        self._lim[leg] = self._ends[new_idx]
        self._pred[leg] = self._pred_table[old * 16 + new]

    def _describe_mismatch(
        self, leg: int, old: int, new: int, predicted: int | None, what: str
    ) -> str:
        variant = self._config.variant
        move = f"{variant.label_of(old)} -> {variant.label_of(new)}"
        if predicted is not None:
            return f"{what} ({move}) while CA predicted {variant.label_of(predicted)}"
        kind = classify_pair(self._prev[leg], old, variant)
        return (
            f"{what} ({move}); CA had no prediction: previous pair "
            f"({self._prev[leg]:04b}, {old:04b}) is a {kind.value} pair"
        )
