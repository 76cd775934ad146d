"""The one definition of the gait events heel strike and toe-off, online and offline.

A foot is **in contact** while its vertical ground reaction exceeds
:data:`~ca_biped.constants.CONTACT_THRESHOLD_N` (2 % of body weight, 13.7 N for the 70 kg
walker: well above the contact solver's noise and below any loaded stance).

A **stance** is a stretch of contact; a **flight** (swing) a stretch without. Two rules make
the events survive what a simulated (or a real) foot does besides walking:

* a flight shorter than :data:`MIN_FLIGHT_S` does not end a stance: the rigid heel of the
  model rebounds for 48-80 ms after touch-down (measured on the shipped default), and a
  force plate drops out for a sample; human swing lasts 0.35-0.5 s;
* a contact shorter than :data:`MIN_CONTACT_S` does not start a stance: a toe scuff in
  mid swing touches for one to a few tens of milliseconds; human stance lasts 0.5-0.8 s.

A change of contact that reverts within :data:`MAX_GLITCH_S` (one control tick) is a glitch
and is forgotten, so a strike is dated at the landing, not at a force spike just before it.

A **heel strike** is the start of a stance and a **toe-off** its end. Both are dated at the
threshold crossing, interpolated linearly between the two samples around it. A heel strike
is *confirmed* once the foot has been in contact (allowing bounces) for ``MIN_CONTACT_S``
after it, a toe-off once the foot has been off the floor for ``MIN_FLIGHT_S`` after it, so
an online reader learns of an event that much later, and offline detection
(:func:`detect_foot_events`) is this same state machine run over a recorded trace, which
at the end of the trace accepts a change still pending (the recording cut it short).

The walking controller cannot wait 100 ms to react to a landing: it acts on the same contact
signal at once, gated by the CA phase (:mod:`ca_biped.control.walking`), and these
confirmed events are what every count, summary and analysis uses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final, NamedTuple

from ca_biped.constants import CONTACT_THRESHOLD_N

__all__ = [
    "CONTACT_THRESHOLD_N",
    "MAX_GLITCH_S",
    "MIN_CONTACT_S",
    "MIN_FLIGHT_S",
    "FootEventDetector",
    "FootEvents",
    "detect_foot_events",
]

#: Shortest flight that ends a stance [s]: longer than a heel rebound (48-80 ms), far
#: shorter than a human swing (350-500 ms).
MIN_FLIGHT_S: Final = 0.1
#: Shortest contact that starts a stance [s]: longer than a toe scuff, far shorter than a
#: human stance (500-800 ms).
MIN_CONTACT_S: Final = 0.1
#: Longest change of contact that is a glitch [s]: a force spike or dropout of a few physics
#: steps. A heel's first touch before its rebound lasts tens of milliseconds, so it is kept.
MAX_GLITCH_S: Final = 0.005


class FootEvents(NamedTuple):
    """Confirmed events of one foot.

    Attributes:
        heel_strikes_s: Times at which stances start [s], increasing.
        toe_offs_s: Times at which stances end [s], increasing.
        starts_in_contact: Whether the foot was in stance at the first sample. The events
            alternate; a toe-off comes first exactly when this is True.
    """

    heel_strikes_s: tuple[float, ...]
    toe_offs_s: tuple[float, ...]
    starts_in_contact: bool


class FootEventDetector:
    """Heel strikes and toe-offs of one foot, one force sample at a time.

    Args:
        threshold_n: Contact threshold [N], > 0.
        min_flight_s: Shortest flight that ends a stance [s], >= 0.
        min_contact_s: Shortest contact that starts a stance [s], >= 0.

    The first sample fixes the initial state (stance if in contact); it makes no event.
    """

    def __init__(
        self,
        threshold_n: float = CONTACT_THRESHOLD_N,
        min_flight_s: float = MIN_FLIGHT_S,
        min_contact_s: float = MIN_CONTACT_S,
    ) -> None:
        for name, value, low_ok in (
            ("threshold_n", threshold_n, False),
            ("min_flight_s", min_flight_s, True),
            ("min_contact_s", min_contact_s, True),
        ):
            if not (isinstance(value, (int, float)) and math.isfinite(value)) or (
                value < 0 or (value == 0 and not low_ok)
            ):
                valid = "> 0 N" if name == "threshold_n" else ">= 0 s"
                raise ValueError(f"{name} = {value!r} is out of range; valid: finite, {valid}")
        self._threshold = float(threshold_n)
        # A hair below the limits, so that a duration of exactly the limit (as sampled at a
        # fixed rate) counts.
        self._min_flight = float(min_flight_s) - 1e-9
        self._min_contact = float(min_contact_s) - 1e-9
        self._started = False
        self._stance = False  # confirmed state
        self._contact = False  # raw state at the last sample
        self._prev_t = 0.0
        self._prev_f = 0.0
        self._pending: float | None = None  # crossing that would change the confirmed state
        self._last_change = 0.0  # time of the last raw crossing
        self.heel_strikes_s: list[float] = []
        self.toe_offs_s: list[float] = []
        self.starts_in_contact = False

    @property
    def in_stance(self) -> bool:
        """The confirmed state: True between a confirmed heel strike and its toe-off."""
        return self._stance

    @property
    def threshold_n(self) -> float:
        """Contact threshold [N]."""
        return self._threshold

    def update(self, time_s: float, force_n: float) -> tuple[bool, bool]:
        """Feed one sample: time [s] (increasing) and vertical ground reaction [N].

        Returns:
            ``(heel_strike, toe_off)``: whether this sample confirmed an event. The event's
            time is the last entry of :attr:`heel_strikes_s` or :attr:`toe_offs_s`.
        """
        contact = force_n > self._threshold
        if not self._started:
            self._started = True
            self._stance = self._contact = self.starts_in_contact = contact
            self._prev_t, self._prev_f, self._last_change = time_s, force_n, time_s
            return False, False
        if contact != self._contact:
            f0, t0 = self._prev_f, self._prev_t
            crossing = t0 + (self._threshold - f0) / (force_n - f0) * (time_s - t0)
            self._contact = contact
            self._last_change = crossing
            if contact != self._stance and self._pending is None:
                self._pending = crossing
        self._prev_t, self._prev_f = time_s, force_n
        pending = self._pending
        if pending is None:
            return False, False
        if contact == self._stance and self._last_change - pending < MAX_GLITCH_S:
            self._pending = None  # a glitch: forget it
            return False, False
        if contact == self._stance:
            # Back in the confirmed state: the excursion was a scuff (or a dropout) once the
            # return has lasted as long as a real stance (or flight) would have to.
            if time_s - self._last_change >= self._min_duration(contact):
                self._pending = None
            return False, False
        if time_s - pending < self._min_duration(contact):
            return False, False
        return self._accept(pending)

    def finish(self) -> tuple[bool, bool]:
        """End of the recording: accept a pending change that lasted to the last sample.

        The recording cut that stance or flight short, so its length says nothing (the first
        sample, likewise, is taken as it is). Offline detection calls this; an online reader
        that must not date events it cannot confirm does not. Returns as :meth:`update`.
        """
        pending = self._pending
        if pending is None or self._contact == self._stance:
            return False, False
        if self._prev_t - self._last_change < MAX_GLITCH_S:
            return False, False
        return self._accept(pending)

    def _min_duration(self, contact: bool) -> float:
        """How long a stance (``contact``) or a flight must last to count [s]."""
        return self._min_contact if contact else self._min_flight

    def _accept(self, pending: float) -> tuple[bool, bool]:
        """Make the pending change (dated ``pending`` [s]) the confirmed state."""
        self._pending = None
        self._stance = self._contact
        if self._contact:
            self.heel_strikes_s.append(pending)
            return True, False
        self.toe_offs_s.append(pending)
        return False, True

    def events(self) -> FootEvents:
        """The events confirmed so far."""
        return FootEvents(
            tuple(self.heel_strikes_s), tuple(self.toe_offs_s), self.starts_in_contact
        )


def detect_foot_events(
    time_s: Sequence[float],
    normal_force_n: Sequence[float],
    threshold_n: float = CONTACT_THRESHOLD_N,
    min_flight_s: float = MIN_FLIGHT_S,
    min_contact_s: float = MIN_CONTACT_S,
) -> FootEvents:
    """Confirmed events of one foot in a recorded force trace: :class:`FootEventDetector`
    run over every sample, so offline and online detection cannot disagree.

    Args:
        time_s: Sample times [s], strictly increasing.
        normal_force_n: Vertical ground reaction of the foot [N], one per sample.
        threshold_n, min_flight_s, min_contact_s: As for :class:`FootEventDetector`.

    Raises:
        ValueError: Lengths differ, or an argument is out of range.
    """
    if len(time_s) != len(normal_force_n):
        raise ValueError(
            f"time_s and normal_force_n differ in length ({len(time_s)} vs "
            f"{len(normal_force_n)}); give one force per sample"
        )
    detector = FootEventDetector(threshold_n, min_flight_s, min_contact_s)
    for t, f in zip(time_s, normal_force_n, strict=True):
        detector.update(float(t), float(f))
    detector.finish()
    return detector.events()
