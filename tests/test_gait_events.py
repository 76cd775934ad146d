"""Tests of ca_biped.analysis.gait_events on synthetic force traces with known contact times."""

from __future__ import annotations

import itertools
from typing import NamedTuple

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from ca_biped.analysis.gait_events import (
    PERRY_BOUNDARIES_PCT,
    GaitEvents,
    compute_cadence_steps_per_min,
    detect_gait_events,
    double_support_share,
    label_perry_phases,
    stride_table,
)
from ca_biped.control.events import CONTACT_THRESHOLD_N, MAX_GLITCH_S
from ca_biped.exceptions import NotEnoughDataError

SAMPLE_PERIOD_S = 1e-3  # 1 kHz, the simulation's rate
STRIDE_S = 1.1
STANCE_SHARE = 0.62
RAMP_S = 0.06  # loading / unloading ramp of the force
PEAK_N = 686.0  # ~ body weight of 70 kg
DURATION_S = 6.0


class SyntheticFoot(NamedTuple):
    time_s: np.ndarray
    force_n: np.ndarray
    heel_strikes_s: np.ndarray  # exact threshold crossings of the noise-free force
    toe_offs_s: np.ndarray
    starts_in_contact: bool


def _clean_force(t: np.ndarray | float, contact_starts: np.ndarray) -> np.ndarray:
    """Double-hump stance force: trapezoid ramps times 0.75 + 0.35 sin^2(2 pi u)."""
    t = np.atleast_1d(np.asarray(t, dtype=np.float64))
    force = np.zeros_like(t)
    stance_s = STANCE_SHARE * STRIDE_S
    for start in contact_starts:
        u = (t - start) / stance_s
        ramp = np.clip(np.minimum(t - start, start + stance_s - t) / RAMP_S, 0.0, 1.0)
        force += PEAK_N * ramp * (0.75 + 0.35 * np.sin(2.0 * np.pi * u) ** 2)
    return force


def make_foot(first_contact_s: float, seed: int) -> SyntheticFoot:
    """One foot's force at 1 kHz with noise, chatter and the exact event times."""
    time = np.arange(0.0, DURATION_S, SAMPLE_PERIOD_S)
    starts = first_contact_s + STRIDE_S * np.arange(-2, 8)
    force = _clean_force(time, starts)
    stance_s = STANCE_SHARE * STRIDE_S

    def crossing(lo: float, hi: float) -> float:
        return brentq(lambda s: _clean_force(s, starts)[0] - CONTACT_THRESHOLD_N, lo, hi)

    heel_strikes = np.array([crossing(a, a + RAMP_S) for a in starts])
    toe_offs = np.array([crossing(a + stance_s - RAMP_S, a + stance_s) for a in starts])
    inside = (time[0], time[-1])
    heel_strikes = heel_strikes[(heel_strikes > inside[0]) & (heel_strikes < inside[1])]
    toe_offs = toe_offs[(toe_offs > inside[0]) & (toe_offs < inside[1])]

    rng = np.random.default_rng(seed)
    force = force + rng.normal(0.0, 1.0, size=time.size)
    # Chatter that must not create events: in every stride a one-sample spike in swing,
    # a one-sample drop to zero in mid-stance, and a two-sample bounce just after the
    # heel strike.
    for a in starts:
        for offset_s, value in (
            (STANCE_SHARE * STRIDE_S + 0.2, 150.0),
            (0.3, 0.0),
            (0.012, 10.0),
            (0.013, 10.0),
        ):
            index = round((a + offset_s) / SAMPLE_PERIOD_S)
            if 0 < index < time.size - 1:
                force[index] = value
    starts_in_contact = bool(force[0] > CONTACT_THRESHOLD_N)
    return SyntheticFoot(time, force, heel_strikes, toe_offs, starts_in_contact)


@pytest.fixture(scope="module")
def left() -> SyntheticFoot:
    return make_foot(first_contact_s=0.3, seed=1)


@pytest.fixture(scope="module")
def right() -> SyntheticFoot:
    # Half a stride later; its previous stance covers t = 0, so it starts in contact.
    return make_foot(first_contact_s=0.3 + STRIDE_S / 2.0, seed=2)


# ---------------------------------------------------------------------------------
# Detection
# ---------------------------------------------------------------------------------


@pytest.mark.parametrize("foot_name", ["left", "right"])
def test_every_event_found_within_one_sample(
    foot_name: str, request: pytest.FixtureRequest
) -> None:
    foot: SyntheticFoot = request.getfixturevalue(foot_name)
    events = detect_gait_events(foot.time_s, foot.force_n)
    assert events.starts_in_contact is foot.starts_in_contact
    assert events.heel_strikes_s.shape == foot.heel_strikes_s.shape
    assert events.toe_offs_s.shape == foot.toe_offs_s.shape
    assert foot.heel_strikes_s.size >= 5
    assert np.max(np.abs(events.heel_strikes_s - foot.heel_strikes_s)) < SAMPLE_PERIOD_S
    assert np.max(np.abs(events.toe_offs_s - foot.toe_offs_s)) < SAMPLE_PERIOD_S


def test_right_foot_starts_in_contact(right: SyntheticFoot) -> None:
    events = detect_gait_events(right.time_s, right.force_n)
    assert events.starts_in_contact
    assert events.toe_offs_s[0] < events.heel_strikes_s[0]


def test_chatter_makes_extra_events_without_debounce(left: SyntheticFoot) -> None:
    raw = detect_gait_events(left.time_s, left.force_n, min_flight_s=0.0, min_contact_s=0.0)
    # Per stride: spike (2 events), drop (2) and bounce (2) on top of HS and TO.
    assert raw.heel_strikes_s.size >= 3 * left.heel_strikes_s.size
    # A one-sample spike gives a rising and a falling crossing one sample apart.
    assert np.min(raw.toe_offs_s[:, None] - raw.heel_strikes_s[None, :], initial=1.0) < 0.0


def test_event_time_is_interpolated_between_samples() -> None:
    time = np.arange(100) * 0.01
    force = np.zeros(100)
    force[50] = 60.0
    force[51:] = 100.0
    events = detect_gait_events(time, force, threshold_n=30.0, min_flight_s=0.0, min_contact_s=0.0)
    # Force 0 at t = 0.49 and 60 at t = 0.50: 30 N is crossed half-way, at 0.495 s.
    np.testing.assert_allclose(events.heel_strikes_s, [0.495])
    assert events.toe_offs_s.size == 0
    assert not events.starts_in_contact


def test_debounce_uses_the_duration_threshold() -> None:
    time = np.arange(0.0, 2.0, 1e-3)
    force = np.where((time > 0.5) & (time < 1.5), 500.0, 0.0)
    force[(time > 0.9) & (time < 0.915)] = 0.0  # a 14-15 ms contact loss in stance
    debounced = detect_gait_events(time, force, min_flight_s=0.020)
    assert debounced.heel_strikes_s.size == 1 and debounced.toe_offs_s.size == 1
    strict = detect_gait_events(time, force, min_flight_s=0.010)
    assert strict.heel_strikes_s.size == 2 and strict.toe_offs_s.size == 2


@settings(max_examples=40, deadline=None)
@given(
    runs=st.lists(st.integers(min_value=25, max_value=400), min_size=2, max_size=12),
    first_in_contact=st.booleans(),
    spikes=st.lists(st.floats(min_value=0.0, max_value=1.0), max_size=6),
)
def test_square_wave_with_spikes_is_recovered(
    runs: list[int], first_in_contact: bool, spikes: list[float]
) -> None:
    """Runs of >= 25 samples survive 20 ms limits; 1-sample glitches never do."""
    state = np.concatenate(
        [np.full(n, (i % 2 == 0) == first_in_contact) for i, n in enumerate(runs)]
    )
    time = np.arange(state.size) * 1e-3
    force = np.where(state, 700.0, 0.0)
    boundaries = np.cumsum(runs)[:-1]
    # A spike closer to a real edge than MAX_GLITCH_S makes the short stretch between them a
    # change that reverts within the glitch time, a glitch by definition (found by
    # Hypothesis: a spike 4 ms after a toe-off moved the toe-off to the spike); keep spikes
    # clear of edges, of each other, and of the ends of the recording (runs cut by the
    # recording are not debounced: their true length is unknown).
    margin = round(MAX_GLITCH_S / 1e-3) + 1  # samples
    placed: list[int] = []
    for where in spikes:
        index = int(where * (state.size - 1))
        clear = np.all(np.abs(boundaries - index) > margin) and all(
            abs(index - other) > margin for other in placed
        )
        if clear and margin < index < state.size - margin - 1:
            force[index] = 700.0 - force[index]
            placed.append(index)
    events = detect_gait_events(time, force, min_flight_s=0.02, min_contact_s=0.02)
    assert events.starts_in_contact is first_in_contact
    # 0 -> 700 N crosses the threshold at its share of the jump.
    rising = state[boundaries]
    frac = CONTACT_THRESHOLD_N / 700.0
    expected = time[boundaries] - np.where(rising, 1.0 - frac, frac) * 1e-3
    np.testing.assert_allclose(events.heel_strikes_s, expected[rising], atol=1e-12)
    np.testing.assert_allclose(events.toe_offs_s, expected[~rising], atol=1e-12)


@pytest.mark.parametrize(
    ("time", "force", "kwargs", "match"),
    [
        (np.arange(5.0), np.zeros(4), {}, "normal_force_n must be 1-D with one value"),
        (np.array([0.0, 1.0, 1.0, 2.0]), np.zeros(4), {}, "time_s must be strictly"),
        (np.array([0.0, 2.0, 1.0, 3.0]), np.zeros(4), {}, "time_s must be strictly"),
        (np.array([0.0, np.nan, 2.0]), np.zeros(3), {}, r"time_s must be finite"),
        (np.arange(3.0), np.array([0.0, np.nan, 1.0]), {}, r"normal_force_n must be finite"),
        (np.arange(3.0), np.zeros((3, 2)), {}, "normal_force_n must be 1-D"),
        (np.arange(3.0), np.zeros(3), {"threshold_n": 0.0}, "threshold_n = 0.0 is out of range"),
        (np.arange(3.0), np.zeros(3), {"threshold_n": np.nan}, "threshold_n = nan is out of range"),
        (
            np.arange(3.0),
            np.zeros(3),
            {"min_flight_s": -0.01},
            "min_flight_s = -0.01 is out of range",
        ),
        (np.zeros(1), np.zeros(1), {}, "at least 2 samples"),
    ],
)
def test_detector_rejects_bad_input(
    time: np.ndarray, force: np.ndarray, kwargs: dict[str, float], match: str
) -> None:
    with pytest.raises(ValueError, match=match):
        detect_gait_events(time, force, **kwargs)


# ---------------------------------------------------------------------------------
# Perry labels
# ---------------------------------------------------------------------------------


def test_labels_start_each_stride_at_ic_and_follow_perry(left: SyntheticFoot) -> None:
    events = detect_gait_events(left.time_s, left.force_n)
    time = left.time_s
    labels = label_perry_phases(time, events.heel_strikes_s)
    hs = events.heel_strikes_s
    assert labels.dtype == np.int64 and labels.shape == time.shape
    assert np.all(labels[time < hs[0]] == -1)
    assert np.all(labels[time >= hs[-1]] == -1)
    assert np.all(labels[(time >= hs[0]) & (time < hs[-1])] >= 0)
    for start, end in itertools.pairwise(hs):
        in_stride = (time >= start) & (time < end)
        stride_labels = labels[in_stride]
        assert stride_labels[0] == 0  # the first sample after the heel strike is IC
        assert stride_labels[-1] == 7
        assert np.all(np.diff(stride_labels) >= 0)
        np.testing.assert_array_equal(np.unique(stride_labels), np.arange(8))
        counts = np.bincount(stride_labels, minlength=8)
        expected = np.diff(PERRY_BOUNDARIES_PCT) / 100.0 * (end - start) / SAMPLE_PERIOD_S
        assert np.all(np.abs(counts - expected) <= 1.0)
    # A sample exactly on a heel strike is IC; at 55 % of a stride PSw, at 61 % ISw.
    stride = hs[2] - hs[1]
    on_grid = label_perry_phases([hs[1], hs[1] + 0.55 * stride, hs[1] + 0.61 * stride], hs)
    np.testing.assert_array_equal(on_grid, [0, 4, 5])


def test_labels_with_measured_toe_off_split(left: SyntheticFoot) -> None:
    events = detect_gait_events(left.time_s, left.force_n)
    time = left.time_s
    hs, to = events.heel_strikes_s, events.toe_offs_s
    labels = label_perry_phases(time, hs, to, split_at_toe_off=True)
    boundaries = np.asarray(PERRY_BOUNDARIES_PCT, dtype=float)
    for start, end in itertools.pairwise(hs):
        toe_off = to[(to > start) & (to < end)][0]
        stance = (time >= start) & (time < toe_off)
        swing = (time >= toe_off) & (time < end)
        assert np.all(labels[stance] <= 4) and np.all(labels[swing] >= 5)
        stance_counts = np.bincount(labels[stance], minlength=5)
        expected = np.diff(boundaries[:6]) / 60.0 * (toe_off - start) / SAMPLE_PERIOD_S
        assert np.all(np.abs(stance_counts - expected) <= 1.0)
        swing_counts = np.bincount(labels[swing] - 5, minlength=3)
        expected = np.diff(boundaries[5:]) / 40.0 * (end - toe_off) / SAMPLE_PERIOD_S
        assert np.all(np.abs(swing_counts - expected) <= 1.0)
    # The measured stance is 62 % here, so the split differs from the 60 % default.
    assert np.sum(labels <= 4) > np.sum(label_perry_phases(time, hs) <= 4) >= 0


def test_labels_accept_custom_boundaries() -> None:
    percent = np.arange(100) + 0.5  # never on a boundary
    boundaries = (0, 12, 24, 36, 48, 60, 72, 84, 100)
    labels = label_perry_phases(percent / 100.0, [0.0, 1.0], boundaries_pct=boundaries)
    # A sample at p % of the stride falls in sub-phase floor(p / 12), the last one wider.
    np.testing.assert_array_equal(labels, np.minimum(np.floor(percent / 12.0), 7))


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"heel_strikes_s": [1.0]}, NotEnoughDataError, "at least 2 heel strikes"),
        ({"heel_strikes_s": [1.0, 0.5]}, ValueError, "heel_strikes_s must be strictly"),
        ({"heel_strikes_s": [0.0, np.nan]}, ValueError, "heel_strikes_s must be finite"),
        ({"boundaries_pct": (0, 50, 100)}, ValueError, "boundaries_pct needs 9 values"),
        ({"boundaries_pct": (0, 2, 10, 30, 50, 40, 73, 87, 100)}, ValueError, "boundaries_pct"),
        ({"toe_offs_s": [0.6]}, ValueError, "only used with split_at_toe_off=True"),
        ({"split_at_toe_off": True}, ValueError, "needs toe_offs_s"),
        (
            {"toe_offs_s": [0.3, 0.6], "split_at_toe_off": True},
            ValueError,
            "exactly one toe-off within each stride",
        ),
        ({"toe_offs_s": [], "split_at_toe_off": True}, ValueError, "has 0"),
    ],
)
def test_labels_reject_bad_input(kwargs: dict[str, object], error: type, match: str) -> None:
    arguments: dict[str, object] = {
        "time_s": np.arange(0.0, 2.0, 0.01),
        "heel_strikes_s": [0.0, 1.0],
    }
    arguments.update(kwargs)
    with pytest.raises(error, match=match):
        label_perry_phases(**arguments)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------
# Stride metrics
# ---------------------------------------------------------------------------------


def test_stride_table_and_cadence(left: SyntheticFoot, right: SyntheticFoot) -> None:
    for foot in (left, right):
        events = detect_gait_events(foot.time_s, foot.force_n)
        table = stride_table(events)
        n_strides = events.heel_strikes_s.size - 1
        assert table.duration_s.shape == (n_strides,)
        np.testing.assert_allclose(table.duration_s, STRIDE_S, atol=2 * SAMPLE_PERIOD_S)
        np.testing.assert_array_equal(table.end_s[:-1], table.start_s[1:])
        assert np.all((table.toe_off_s > table.start_s) & (table.toe_off_s < table.end_s))
        # Threshold crossings sit inside the ramps, symmetric: stance share unchanged.
        true_share = (
            foot.toe_offs_s[foot.toe_offs_s > foot.heel_strikes_s[0]][:n_strides]
            - foot.heel_strikes_s[:-1]
        ) / STRIDE_S
        np.testing.assert_allclose(table.stance_share, true_share, atol=2e-3)
        assert compute_cadence_steps_per_min(table) == pytest.approx(120.0 / STRIDE_S, rel=1e-3)


def test_double_support_share(left: SyntheticFoot, right: SyntheticFoot) -> None:
    events_left = detect_gait_events(left.time_s, left.force_n)
    events_right = detect_gait_events(right.time_s, right.force_n)
    # Feet half a cycle apart, each in contact for a share s of the cycle measured
    # between threshold crossings: two double-support periods of (s - 1/2) per cycle.
    contact_s = (
        left.toe_offs_s[left.toe_offs_s > left.heel_strikes_s[0]][0] - left.heel_strikes_s[0]
    )
    expected = 2.0 * (contact_s / STRIDE_S - 0.5)
    assert 0.2 < expected < 0.25
    assert double_support_share(events_left, events_right) == pytest.approx(expected, abs=2e-3)
    assert double_support_share(events_right, events_left) == pytest.approx(expected, abs=2e-3)


def test_double_support_share_exact_on_hand_made_events() -> None:
    # Left: contact [0, 0.6), [1, 1.6), [2, ...); right: contact until 0.1, [0.5, 1.1), [1.5, 2.1).
    left = GaitEvents(np.array([0.0, 1.0, 2.0]), np.array([0.6, 1.6]), starts_in_contact=False)
    right = GaitEvents(np.array([0.5, 1.5]), np.array([0.1, 1.1, 2.1]), starts_in_contact=True)
    # Window [0, 2]: overlaps [0, 0.1], [0.5, 0.6], [1.0, 1.1], [1.5, 1.6] -> 0.4 s of 2 s.
    assert double_support_share(left, right) == pytest.approx(0.2)
    # No overlap at all: feet never share contact.
    apart = GaitEvents(np.array([0.65, 1.65]), np.array([0.95, 1.95]), starts_in_contact=False)
    assert double_support_share(left, apart) == pytest.approx(0.0)


def test_metrics_reject_inconsistent_events() -> None:
    two_strikes_in_a_row = GaitEvents(np.array([0.0, 0.5, 1.0]), np.array([1.2]), False)
    with pytest.raises(ValueError, match="must alternate"):
        stride_table(two_strikes_in_a_row)
    wrong_start = GaitEvents(np.array([0.0, 1.0]), np.array([0.6]), starts_in_contact=True)
    with pytest.raises(ValueError, match="starting with a toe-off"):
        double_support_share(wrong_start, wrong_start)
    single = GaitEvents(np.array([0.0]), np.array([0.6]), starts_in_contact=False)
    with pytest.raises(NotEnoughDataError, match="two heel strikes"):
        stride_table(single)
    with pytest.raises(NotEnoughDataError, match="at least two heel strikes"):
        double_support_share(single, single)
    unsorted = GaitEvents(np.array([1.0, 0.0]), np.array([0.6]), starts_in_contact=False)
    with pytest.raises(ValueError, match=r"events.heel_strikes_s must be strictly"):
        stride_table(unsorted)
