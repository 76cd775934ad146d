"""Tests of the one gait-event definition (ca_biped.control.events)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ca_biped.constants import CONTACT_THRESHOLD_N
from ca_biped.control.events import (
    MAX_GLITCH_S,
    MIN_CONTACT_S,
    MIN_FLIGHT_S,
    FootEventDetector,
    detect_foot_events,
)

DT = 0.001  # [s]
LOAD_N = 700.0  # a loaded stance [N]


def _trace(
    segments: list[tuple[float, bool]], duration_s: float
) -> tuple[list[float], list[float]]:
    """A 1 kHz force trace: ``segments`` are (start time [s], in contact) in order."""
    t = np.arange(0.0, duration_s, DT)
    f = np.zeros_like(t)
    for k, (start, contact) in enumerate(segments):
        end = segments[k + 1][0] if k + 1 < len(segments) else duration_s
        f[(t >= start) & (t < end)] = LOAD_N if contact else 0.0
    return t.tolist(), f.tolist()


def _crossing(edge_s: float, rising: bool) -> float:
    """Where the interpolated threshold crossing of a step at ``edge_s`` lies [s]."""
    # The sample at or after edge_s is the first on the new side; the crossing lies
    # between it and the one before, at the threshold's fraction of the jump.
    first = np.ceil(edge_s / DT - 1e-9) * DT
    frac = CONTACT_THRESHOLD_N / LOAD_N
    return first - DT + (frac if rising else 1.0 - frac) * DT


def test_a_heel_rebound_does_not_end_the_stance() -> None:
    # Swing, landing at 1.0 s, 80 ms touch, 60 ms rebound flight, stance to 1.7 s, swing.
    t, f = _trace([(0.0, False), (1.0, True), (1.08, False), (1.14, True), (1.7, False)], 2.5)
    events = detect_foot_events(t, f)
    assert events.heel_strikes_s == pytest.approx([_crossing(1.0, True)])
    assert events.toe_offs_s == pytest.approx([_crossing(1.7, False)])


def test_a_toe_scuff_in_swing_is_not_a_stance() -> None:
    # Stance to 0.5 s, 30 ms scuff at 0.8 s, landing at 1.2 s.
    t, f = _trace([(0.0, True), (0.5, False), (0.8, True), (0.83, False), (1.2, True)], 1.6)
    events = detect_foot_events(t, f)
    assert events.starts_in_contact
    assert events.toe_offs_s == pytest.approx([_crossing(0.5, False)])
    assert events.heel_strikes_s == pytest.approx([_crossing(1.2, True)])


def test_a_one_sample_spike_before_landing_does_not_date_the_strike() -> None:
    t, f = _trace([(0.0, False), (1.0, True)], 1.5)
    f[995] = LOAD_N  # 5 ms before the landing
    events = detect_foot_events(t, f)
    assert events.heel_strikes_s == pytest.approx([_crossing(1.0, True)])


def test_a_stride_shorter_than_the_limits_is_merged() -> None:
    # A flight of 90 ms is a rebound at the default limits, a swing at 50 ms limits.
    t, f = _trace([(0.0, True), (0.5, False), (0.59, True)], 1.2)
    assert detect_foot_events(t, f).toe_offs_s == ()
    events = detect_foot_events(t, f, min_flight_s=0.05, min_contact_s=0.05)
    assert len(events.toe_offs_s) == 1 and len(events.heel_strikes_s) == 1


def test_online_confirmation_comes_after_the_minimum_durations() -> None:
    t, f = _trace([(0.0, False), (0.3, True), (1.0, False)], 1.5)
    det = FootEventDetector()
    confirmed = {}
    for ti, fi in zip(t, f, strict=True):
        hs, to = det.update(ti, fi)
        if hs:
            confirmed["hs"] = ti
        if to:
            confirmed["to"] = ti
    assert confirmed["hs"] == pytest.approx(0.3 + MIN_CONTACT_S, abs=2 * DT)
    assert confirmed["to"] == pytest.approx(1.0 + MIN_FLIGHT_S, abs=2 * DT)
    assert det.heel_strikes_s[0] < confirmed["hs"]  # dated at the landing


def test_the_first_sample_sets_the_state_without_an_event() -> None:
    det = FootEventDetector()
    assert det.update(0.0, LOAD_N) == (False, False)
    assert det.in_stance and det.events().starts_in_contact


@settings(max_examples=40, deadline=None)
@given(
    runs_ms=st.lists(st.integers(min_value=110, max_value=700), min_size=2, max_size=10),
    last_ms=st.integers(min_value=10, max_value=700),
    first_in_contact=st.booleans(),
    glitches=st.lists(st.floats(min_value=0.0, max_value=1.0), max_size=6),
)
def test_alternating_stances_and_swings_are_recovered(
    runs_ms: list[int], last_ms: int, first_in_contact: bool, glitches: list[float]
) -> None:
    """Runs longer than both limits are found to the interpolated crossing; glitches no
    longer than MAX_GLITCH_S never make events."""
    runs_ms = [*runs_ms, last_ms]
    state = np.concatenate(
        [np.full(n, (i % 2 == 0) == first_in_contact) for i, n in enumerate(runs_ms)]
    )
    t = np.arange(state.size) * DT
    f = np.where(state, LOAD_N, 0.0)
    edges = np.cumsum(runs_ms)[:-1]
    width = int(MAX_GLITCH_S / DT) - 1  # samples
    placed: list[int] = []
    for where in glitches:
        i = int(where * (state.size - 1))
        # Each glitch stands alone: two side by side would be one change longer than
        # MAX_GLITCH_S, which is a real (if brief) change of contact, not a glitch.
        alone = all(abs(i - j) > 2 * width for j in placed)
        if alone and np.all(np.abs(edges - i) > width + 3) and 3 < i < state.size - width - 4:
            f[i : i + width] = LOAD_N - f[i : i + width]
            placed.append(i)
    events = detect_foot_events(t.tolist(), f.tolist())
    assert events.starts_in_contact is first_in_contact
    rising = state[edges]
    expected = [_crossing(e * DT, bool(r)) for e, r in zip(edges, rising, strict=True)]
    expected_hs = [x for x, r in zip(expected, rising, strict=True) if r]
    expected_to = [x for x, r in zip(expected, rising, strict=True) if not r]
    # Offline detection accepts the last run's opening event even when the recording cut
    # that run shorter than the limits.
    assert events.heel_strikes_s == pytest.approx(expected_hs)
    assert events.toe_offs_s == pytest.approx(expected_to)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"threshold_n": 0.0}, "threshold_n = 0.0 is out of range"),
        ({"threshold_n": float("nan")}, "threshold_n"),
        ({"min_flight_s": -0.1}, "min_flight_s = -0.1 is out of range; valid: finite, >= 0 s"),
        ({"min_contact_s": float("inf")}, "min_contact_s"),
    ],
)
def test_bad_parameters_are_named(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        FootEventDetector(**kwargs)


def test_offline_detection_needs_one_force_per_sample() -> None:
    with pytest.raises(ValueError, match="differ in length"):
        detect_foot_events([0.0, 0.001], [1.0])
