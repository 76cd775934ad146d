"""Tests of the gait-phase scheduler (ca_biped.ca.scheduler)."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ca_biped.ca.rules import EIGHT_STATE, PERRY_BOUNDARIES_PCT, SIX_STATE, GaitVariant, SubPhase
from ca_biped.ca.scheduler import (
    LegTick,
    PhaseScheduler,
    SchedulerConfig,
    SchedulerTick,
    Transition,
)
from ca_biped.exceptions import ConfigError, TimeStampError

NAMES8 = ["IC", "LR", "MSt", "TSt", "PSw", "ISw", "MSw", "TSw"]
NO = (False, False)
LEFT = (True, False)
RIGHT = (False, True)


def _names(tick: SchedulerTick) -> tuple[str, str]:
    return tick.left_sub_phase, tick.right_sub_phase


def _assert_not_both_swing(tick: SchedulerTick) -> None:
    assert tick.left_is_stance or tick.right_is_stance, tick


# --------------------------------------------------------------------------- config


@pytest.mark.parametrize("period", [0, 0.0, -1, -1.0, math.nan, math.inf, -math.inf, True, "1"])
def test_bad_period_raises(period: object) -> None:
    with pytest.raises(ConfigError, match="period_s") as info:
        SchedulerConfig(period_s=period)  # type: ignore[arg-type]
    assert isinstance(info.value, ValueError)
    assert repr(period) in str(info.value)


@pytest.mark.parametrize(
    ("boundaries", "match"),
    [
        ((0, 2, 10, 30, 30, 60, 73, 87, 100), "strictly increasing"),
        ((0, 2, 10, 50, 30, 60, 73, 87, 100), "strictly increasing"),
        ((0, 2, 10, 30, 50, 60, 73, 87, 99), "end at 100"),
        ((0, 2, 10, 30, 50, 60, 73, 87, 110), "end at 100"),
        ((1, 2, 10, 30, 50, 60, 73, 87, 100), "start at 0"),
        ((0, 10, 30, 50, 73, 87, 100), "needs 9 values"),
        ((0, 2, 10, 30, 50, 60, 73, 87, 95, 100), "needs 9 values"),
        ((0, 2, 10, 30, 40, 45, 73, 87, 100), "swing before 50"),
        ((0, 2, 10, 30, 50, math.nan, 73, 87, 100), "finite"),
        ([0, 2, 10, 30, 50, 60, 73, 87, 100], "tuple"),
    ],
)
def test_bad_boundaries_raise(boundaries: object, match: str) -> None:
    with pytest.raises(ConfigError, match=match) as info:
        SchedulerConfig(boundaries_pct=boundaries)  # type: ignore[arg-type]
    assert "boundaries_pct" in str(info.value)


def test_six_state_needs_its_own_boundaries() -> None:
    with pytest.raises(ConfigError, match=r"needs 7 values .*six-state|six-state.*needs 7"):
        SchedulerConfig(variant=SIX_STATE)
    cfg = SchedulerConfig.for_variant(SIX_STATE, period_s=2.0)
    assert cfg.boundaries_pct == SIX_STATE.boundaries_pct
    assert cfg.toe_off_fraction == pytest.approx(0.6)
    with pytest.raises(ConfigError, match="toe_off_pct"):
        # Toe-off at 60 % must lie in the merged initial swing; here that starts at 65 %.
        SchedulerConfig(boundaries_pct=(0, 10, 30, 65, 75, 87, 100), variant=SIX_STATE)


def test_default_config() -> None:
    cfg = SchedulerConfig()
    assert cfg.period_s == 1.1
    assert cfg.boundaries_pct == PERRY_BOUNDARIES_PCT
    assert cfg.variant is EIGHT_STATE
    assert cfg.hold_swing_until_heel_strike is True
    assert cfg.toe_off_fraction == pytest.approx(0.6)
    with pytest.raises(ConfigError, match="hold_swing_until_heel_strike"):
        SchedulerConfig(hold_swing_until_heel_strike=1)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="variant"):
        SchedulerConfig(variant="eight")  # type: ignore[arg-type]


# --------------------------------------------------------------------------- reset / time


@pytest.mark.parametrize("left", [0.0, 0.25, 0.5, 0.7, 0.99])
def test_reset_puts_right_leg_half_a_cycle_away(left: float) -> None:
    s = PhaseScheduler(SchedulerConfig(period_s=1.0))
    tick = s.reset(3.0, left_cycle_fraction=left)
    assert tick.time_s == 3.0
    assert tick.left_cycle_fraction == left
    assert tick.right_cycle_fraction == pytest.approx((left + 0.5) % 1.0, abs=1e-12)
    for c, name in (
        (tick.left_cycle_fraction, tick.left_sub_phase),
        (tick.right_cycle_fraction, tick.right_sub_phase),
    ):
        k = max(i for i, b in enumerate(PERRY_BOUNDARIES_PCT[:-1]) if b / 100 <= c)
        assert name == NAMES8[k]
    assert s.pop_transitions() == []
    _assert_not_both_swing(tick)


def test_reset_sets_previous_code_so_the_ca_can_predict() -> None:
    tick = PhaseScheduler(SchedulerConfig(period_s=1.0)).tick
    assert (tick.left_code, tick.right_code) == (0b0000, 0b1100)  # left IC, right PSw
    assert tick.left_predicted_code == 0b0001
    assert tick.right_predicted_code == 0b1101


@pytest.mark.parametrize("frac", [1.0, -0.1, math.nan, True, None])
def test_bad_reset_fraction(frac: object) -> None:
    with pytest.raises(ConfigError, match="left_cycle_fraction"):
        PhaseScheduler().reset(0.0, frac)  # type: ignore[arg-type]


def test_bad_times_raise() -> None:
    s = PhaseScheduler()
    s.update(1.0)
    for bad in (0.999, math.nan, math.inf, -math.inf):
        with pytest.raises(TimeStampError) as info:
            s.update(bad)
        assert isinstance(info.value, ValueError)
        assert repr(bad) in str(info.value)
    s.update(1.0)  # equal time is allowed
    with pytest.raises(TimeStampError):
        s.reset(math.nan)


# --------------------------------------------------------------------------- clock


def test_clock_transitions_at_exact_boundaries() -> None:
    # period = 100 s makes t [s] equal to the cycle percent, and c = t / 100 is computed
    # the same way as the boundary b / 100, so the comparison at t = b is exact.
    cfg = SchedulerConfig(period_s=100.0, hold_swing_until_heel_strike=False)
    s = PhaseScheduler(cfg)
    bounds = PERRY_BOUNDARIES_PCT
    for k in range(1, 8):
        b = float(bounds[k])
        before = s.update(b - 1e-9)
        assert before.left_sub_phase == NAMES8[k - 1], b
        assert before.left_phase_fraction == pytest.approx(1.0, abs=1e-9)
        at = s.update(b)
        assert at.left_sub_phase == NAMES8[k], b
        assert at.left_cycle_fraction == b / 100
        assert at.left_phase_fraction == 0.0
        _assert_not_both_swing(at)
    at = s.update(100.0)  # end of TSw wraps to IC (no hold in this config)
    assert at.left_sub_phase == "IC"
    assert at.left_cycle_fraction == 0.0
    left = [tr for tr in s.pop_transitions() if tr.leg == 0]
    assert [tr.to_code for tr in left] == [1, 2, 3, 4, 5, 6, 7, 0]
    assert all(tr.cause == "clock" and not tr.mismatch for tr in left)
    for tr, b in zip(left, bounds[1:], strict=True):
        assert tr.time_s == pytest.approx(b, abs=1e-9)


def test_clock_boundaries_with_default_period_within_tolerance() -> None:
    # With period 1.1 s the boundary times b / 100 * 1.1 are not exact floats: assert
    # the sub-phase 1 ns either side of each boundary.
    for k in range(1, 5):
        tb = PERRY_BOUNDARIES_PCT[k] / 100 * 1.1
        s = PhaseScheduler()
        assert s.update(tb - 1e-9).left_sub_phase == NAMES8[k - 1]
        assert s.update(tb + 1e-9).left_sub_phase == NAMES8[k]


def test_jump_over_several_boundaries_records_each_crossing_in_order() -> None:
    s = PhaseScheduler(SchedulerConfig(period_s=1.0))
    tick = s.update(0.55)
    assert _names(tick) == ("PSw", "TSw")
    assert tick.right_cycle_fraction == 1.0  # held at end of TSw
    records = s.pop_transitions()
    assert [(tr.leg, tr.from_code, tr.to_code) for tr in records] == [
        (0, 0b0000, 0b0001),  # 0.02
        # At 0.10 left enters MSt and right (at 60 %) ISw: simultaneous crossings are
        # ordered so that an entry into swing comes last.
        (0, 0b0001, 0b0010),  # 0.10
        (1, 0b1100, 0b1101),  # 0.10
        (1, 0b1101, 0b1110),  # 0.23
        (0, 0b0010, 0b0011),  # 0.30
        (1, 0b1110, 0b1111),  # 0.37
        (0, 0b0011, 0b0100),  # 0.50
    ]
    times = [tr.time_s for tr in records]
    assert times == sorted(times)
    assert times == pytest.approx([0.02, 0.10, 0.10, 0.23, 0.30, 0.37, 0.50], abs=1e-12)
    assert all(tr.cause == "clock" and not tr.mismatch for tr in records)
    assert all(tr.predicted_code == tr.to_code for tr in records)


def test_cycle_fraction_advances_at_one_over_period() -> None:
    s = PhaseScheduler(SchedulerConfig(period_s=2.0))
    tick = s.update(0.3)
    assert tick.left_cycle_fraction == pytest.approx(0.15)
    assert tick.left_sub_phase == "MSt"
    assert tick.left_phase_fraction == pytest.approx((0.15 - 0.10) / 0.20)
    assert tick.right_cycle_fraction == pytest.approx(0.65)
    assert tick.right_sub_phase == "ISw"


# --------------------------------------------------------------------------- events


def test_heel_strike_sets_ic_and_rule_sets_other_leg_to_psw() -> None:
    s = PhaseScheduler(SchedulerConfig(period_s=1.0))
    s.update(0.45)  # left TSt (c 0.45), right TSw (c 0.95)
    s.pop_transitions()
    tick = s.update(0.46, heel_strike=RIGHT)
    assert _names(tick) == ("PSw", "IC")
    assert tick.right_cycle_fraction == 0.0
    assert tick.left_cycle_fraction == 0.5
    assert tick.left_phase_fraction == 0.0
    ev, rule = s.pop_transitions()
    assert (ev.leg, ev.from_code, ev.to_code, ev.cause) == (1, 0b1111, 0b1000, "event")
    assert ev.predicted_code == 0b1000 and not ev.mismatch and ev.note is None
    assert (rule.leg, rule.from_code, rule.to_code, rule.cause) == (0, 0b0011, 0b0100, "rule")
    assert rule.predicted_code == 0b0100 and not rule.mismatch
    assert "right heel strike" in (rule.note or "")
    assert ev.time_s == rule.time_s == 0.46
    # The rule target is Tables 2-3: contralateral(right IC) is left PSw.
    assert s.mismatch_count == 0


def test_heel_strike_when_other_leg_already_in_psw_adds_no_rule_record() -> None:
    s = PhaseScheduler(SchedulerConfig(period_s=1.0))
    s.update(0.55)
    s.pop_transitions()
    s.update(0.56, heel_strike=RIGHT)
    (ev,) = s.pop_transitions()
    assert ev.cause == "event" and ev.to_code == 0b1000


def test_toe_off_sets_isw() -> None:
    s = PhaseScheduler(SchedulerConfig(period_s=1.0))
    s.update(0.45)
    s.update(0.46, heel_strike=RIGHT)  # left -> PSw at c = 0.5
    s.pop_transitions()
    tick = s.update(0.50, toe_off=LEFT)
    assert tick.left_sub_phase == "ISw"
    assert tick.left_cycle_fraction == 0.6
    assert tick.left_phase_fraction == 0.0
    assert not tick.left_is_stance
    (tr,) = [tr for tr in s.pop_transitions() if tr.leg == 0]
    assert (tr.leg, tr.from_code, tr.to_code, tr.cause) == (0, 0b0100, 0b0101, "event")
    assert not tr.mismatch
    # The clock runs on from the toe-off anchor.
    assert s.update(0.60).left_cycle_fraction == pytest.approx(0.7)


def test_early_heel_strike_in_msw_is_a_mismatch() -> None:
    s = PhaseScheduler(SchedulerConfig(period_s=1.0))
    s.reset(0.0, left_cycle_fraction=0.75)  # left MSw, right MSt (c 0.25)
    tick = s.update(0.01, heel_strike=LEFT)
    assert _names(tick) == ("IC", "PSw")
    ev, rule = s.pop_transitions()
    assert (ev.from_code, ev.to_code, ev.cause) == (0b0110, 0b0000, "event")
    assert ev.predicted_code == 0b0111  # the CA expected TSw
    assert ev.mismatch
    assert "heel strike" in (ev.note or "") and "TSw" in (ev.note or "")
    assert (rule.from_code, rule.to_code, rule.cause) == (0b1010, 0b1100, "rule")
    assert rule.predicted_code == 0b1011 and rule.mismatch
    assert s.mismatch_count == 2
    assert s.transition_count == 2
    # (MSw, IC) is a skip pair: the CA cannot predict the next step, and says so.
    assert tick.left_predicted_code is None
    s.update(0.05)  # left IC -> LR by the clock
    (nxt,) = s.pop_transitions()
    assert nxt.predicted_code is None and nxt.mismatch
    assert "skip" in (nxt.note or "")
    # After that clean step, (IC, LR) is valid again.
    assert s.tick.left_predicted_code == 0b0010


def test_event_without_code_change_records_nothing() -> None:
    s = PhaseScheduler(SchedulerConfig(period_s=1.0))
    tick = s.update(0.01, heel_strike=LEFT)  # already in IC; right already in PSw
    assert s.pop_transitions() == []
    assert tick.left_cycle_fraction == 0.0  # the clock is re-anchored, though


def test_hold_at_end_of_terminal_swing() -> None:
    s = PhaseScheduler(SchedulerConfig(period_s=1.0))
    s.reset(0.0, left_cycle_fraction=0.9)  # left TSw, right TSt (c 0.4)
    for t in (0.1, 0.12, 0.15):
        tick = s.update(t)
        assert tick.left_sub_phase == "TSw"
        assert tick.left_cycle_fraction == 1.0
        assert tick.left_phase_fraction == 1.0
    assert [tr.leg for tr in s.pop_transitions()] == [1]  # only right TSt -> PSw at 0.1
    tick = s.update(0.16, heel_strike=LEFT)
    assert tick.left_sub_phase == "IC"
    (tr,) = s.pop_transitions()
    assert (tr.from_code, tr.to_code, tr.mismatch) == (0b0111, 0b0000, False)


def test_without_hold_the_clock_wraps_to_ic() -> None:
    s = PhaseScheduler(SchedulerConfig(period_s=1.0, hold_swing_until_heel_strike=False))
    s.reset(0.0, left_cycle_fraction=0.9)
    tick = s.update(0.11)
    assert tick.left_sub_phase == "IC"
    assert tick.left_cycle_fraction == pytest.approx(0.01)
    wrap = [tr for tr in s.pop_transitions() if tr.leg == 0]
    assert [(tr.from_code, tr.to_code, tr.cause) for tr in wrap] == [(0b0111, 0b0000, "clock")]
    assert wrap[0].time_s == pytest.approx(0.1)


# --------------------------------------------------------------------------- priority


def test_priority_rule_holds_leg_and_records_violation() -> None:
    s = PhaseScheduler(SchedulerConfig(period_s=1.0))
    # No heel strikes: right is held in TSw from t = 0.5; at t = 0.6 left's clock wants
    # to enter ISw while right is still in swing.
    ticks = [s.update(k * 0.01) for k in range(1, 90)]
    for tick in ticks:
        _assert_not_both_swing(tick)
    tick = ticks[-1]  # t = 0.89
    assert _names(tick) == ("PSw", "TSw")
    assert tick.left_phase_fraction == 1.0
    assert tick.left_cycle_fraction == 0.6
    (v,) = s.pop_violations()
    assert (v.leg, v.kind, v.cause) == (0, "priority", "clock")
    assert (v.held_code, v.blocked_code, v.other_code) == (0b0100, 0b0101, 0b1111)
    assert v.time_s == pytest.approx(0.6)
    assert "held at end of PSw" in v.note
    assert s.violation_count == 1
    assert all(tr.to_code != 0b0101 for tr in s.pop_transitions())
    # A toe-off while the other leg swings is refused as well.
    tick = s.update(0.895, toe_off=LEFT)
    assert tick.left_sub_phase == "PSw"
    (v2,) = s.pop_violations()
    assert v2.cause == "event"
    assert s.violation_count == 2
    # Right lands: left is already in PSw (no rule record) and is released into swing.
    tick = s.update(0.9, heel_strike=RIGHT)
    assert _names(tick) == ("ISw", "IC")
    assert tick.left_cycle_fraction == 0.6
    ev, rel = s.pop_transitions()
    assert (ev.leg, ev.to_code, ev.cause) == (1, 0b1000, "event")
    assert (rel.leg, rel.from_code, rel.to_code, rel.cause) == (0, 0b0100, 0b0101, "clock")
    assert not rel.mismatch and "released" in (rel.note or "")
    assert s.update(0.95).left_cycle_fraction == pytest.approx(0.65)


def test_toe_off_from_early_stance_is_deferred_to_end_of_stance() -> None:
    s = PhaseScheduler(SchedulerConfig(period_s=1.0))
    s.reset(0.0, left_cycle_fraction=0.2)  # left MSt, right ISw (c 0.7)
    tick = s.update(0.01, toe_off=LEFT)
    assert _names(tick) == ("PSw", "ISw")
    assert tick.left_phase_fraction == 1.0
    (tr,) = s.pop_transitions()
    assert (tr.from_code, tr.to_code, tr.cause, tr.mismatch) == (0b0010, 0b0100, "event", True)
    (v,) = s.pop_violations()
    assert (v.cause, v.held_code, v.other_code) == ("event", 0b0100, 0b1101)
    # The held clock does not run.
    assert s.update(0.2).left_cycle_fraction == 0.6


def test_simultaneous_toe_offs_only_one_leg_swings() -> None:
    s = PhaseScheduler(SchedulerConfig(period_s=1.0))
    s.reset(0.0, left_cycle_fraction=0.0)  # left IC, right PSw
    tick = s.update(0.01, toe_off=(True, True))
    _assert_not_both_swing(tick)
    assert _names(tick) == ("ISw", "PSw")
    assert s.violation_count == 1


# --------------------------------------------------------------------------- six states


def test_six_state_scheduler() -> None:
    cfg = SchedulerConfig.for_variant(SIX_STATE, period_s=1.0)
    s = PhaseScheduler(cfg)
    tick = s.tick
    assert (tick.left_code, tick.right_code) == (0b0000, 0b1101)  # IC, merged ISw at 50 %
    assert tick.right_cycle_fraction == 0.5
    assert not tick.right_is_stance
    tick = s.update(0.1)
    assert tick.left_sub_phase == "MSt"
    (tr,) = [tr for tr in s.pop_transitions() if tr.leg == 0]
    assert (tr.from_code, tr.to_code, tr.mismatch) == (0b0000, 0b0010, False)
    s.update(0.45)  # left TSt, right TSw (c 0.95)
    s.pop_transitions()
    # Right heel strike: contralateral(right IC) is left's merged initial swing.
    tick = s.update(0.46, heel_strike=RIGHT)
    assert _names(tick) == ("ISw", "IC")
    assert tick.left_cycle_fraction == 0.5
    ev, rule = s.pop_transitions()
    assert (ev.leg, ev.to_code, ev.cause) == (1, 0b1000, "event")
    assert (rule.leg, rule.from_code, rule.to_code, rule.cause) == (0, 0b0011, 0b0101, "rule")
    assert not rule.mismatch
    # Toe-off inside the merged state only moves the clock to Perry's 60 %.
    tick = s.update(0.5, toe_off=LEFT)
    assert tick.left_cycle_fraction == 0.6
    assert tick.left_phase_fraction == pytest.approx(0.1 / 0.23)
    assert s.pop_transitions() == []


def test_six_state_late_heel_strike_is_a_priority_violation() -> None:
    s = PhaseScheduler(SchedulerConfig.for_variant(SIX_STATE, period_s=1.0))
    # At t = 0.5 right reaches the end of TSw (held) and left the end of TSt: with no
    # double-support state, left must wait for right's heel strike.
    tick = s.update(0.52)
    assert _names(tick) == ("TSt", "TSw")
    assert tick.left_phase_fraction == 1.0
    assert s.violation_count == 1
    tick = s.update(0.53, heel_strike=RIGHT)
    assert _names(tick) == ("ISw", "IC")
    assert tick.left_cycle_fraction == 0.5
    rule = s.pop_transitions()[-1]
    assert (rule.cause, rule.to_code) == ("rule", 0b0101)


@pytest.mark.parametrize("period", [1.0, 1.1, 0.7])
def test_six_state_free_clock_has_no_spurious_violation(period: float) -> None:
    # Without the TSw hold one leg leaves swing exactly when the other enters it; the
    # tie must not count as both legs in swing.
    cfg = SchedulerConfig.for_variant(
        SIX_STATE, period_s=period, hold_swing_until_heel_strike=False
    )
    s = PhaseScheduler(cfg)
    for k in range(1, 2000):
        _assert_not_both_swing(s.update(k * 0.004))
    assert s.violation_count == 0
    assert s.mismatch_count == 0
    times = [tr.time_s for tr in s.pop_transitions()]
    assert times == sorted(times)


# --------------------------------------------------------------------------- records / ticks


def test_tick_views_and_draining() -> None:
    s = PhaseScheduler(SchedulerConfig(period_s=1.0))
    tick = s.update(0.3)
    assert isinstance(tick.left, LegTick)
    assert tick.left == LegTick(
        tick.left_code,
        tick.left_sub_phase,
        tick.left_phase_fraction,
        tick.left_cycle_fraction,
        tick.left_predicted_code,
        tick.left_is_stance,
    )
    assert tick.leg(0) == tick.left
    assert tick.leg(1) == tick.right
    assert tick.right.code == tick.right_code
    assert tick.codes == (tick.left_code, tick.right_code)
    with pytest.raises(ValueError, match="leg"):
        tick.leg(2)
    assert s.tick is tick
    first = s.pop_transitions()
    assert first and all(isinstance(tr, Transition) for tr in first)
    assert s.pop_transitions() == []
    assert s.transition_count == len(first)
    s.reset(0.0)
    assert s.transition_count == 0


def test_constructor_rejects_non_config() -> None:
    with pytest.raises(ConfigError, match="SchedulerConfig"):
        PhaseScheduler(EIGHT_STATE)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- properties

_event = st.tuples(
    st.floats(min_value=0.0, max_value=0.2),  # dt [s]
    st.booleans(),
    st.booleans(),
    st.sampled_from([NO, NO, NO, LEFT, RIGHT, (True, True)]),  # heel strikes
    st.sampled_from([NO, NO, NO, LEFT, RIGHT, (True, True)]),  # toe-offs
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    variant=st.sampled_from([EIGHT_STATE, SIX_STATE]),
    hold=st.booleans(),
    period=st.floats(min_value=0.3, max_value=3.0),
    start=st.floats(min_value=0.0, max_value=0.999),
    events=st.lists(_event, max_size=60),
)
def test_random_event_sequences_keep_the_invariants(
    variant: GaitVariant,
    hold: bool,
    period: float,
    start: float,
    events: list[tuple[float, bool, bool, tuple[bool, bool], tuple[bool, bool]]],
) -> None:
    cfg = SchedulerConfig.for_variant(variant, period_s=period, hold_swing_until_heel_strike=hold)
    s = PhaseScheduler(cfg, time_s=10.0, left_cycle_fraction=start)
    t = 10.0
    ticks = [s.tick]
    for dt, use_hs, use_to, hs, to in events:
        t += dt
        ticks.append(s.update(t, hs if use_hs else NO, to if use_to else NO))
    last_code = {0: ticks[0].left_code, 1: ticks[0].right_code}
    records = s.pop_transitions()
    for tick in ticks:
        _assert_not_both_swing(tick)
        for leg in (0, 1):
            view = tick.leg(leg)
            assert 0.0 <= view.cycle_fraction <= 1.0
            assert 0.0 <= view.phase_fraction <= 1.0
            assert view.code in variant.index_of and view.code >> 3 == leg
            assert view.sub_phase == SubPhase(view.code & 7).name
            assert view.is_stance == SubPhase(view.code & 7).is_stance
    times = [tr.time_s for tr in records]
    assert times == sorted(times)
    for tr in records:
        assert tr.from_code == last_code[tr.leg]  # each leg's records form a chain
        assert tr.from_code != tr.to_code
        assert tr.mismatch == (tr.to_code != tr.predicted_code)
        last_code[tr.leg] = tr.to_code
    assert (last_code[0], last_code[1]) == ticks[-1].codes
    assert s.mismatch_count == sum(tr.mismatch for tr in records)
    assert s.violation_count == len(s.pop_violations())


def test_hold_stance_for_contralateral_strike() -> None:
    """With the option, pre-swing starts only at the other leg's heel strike (the rule)."""
    from ca_biped.ca.scheduler import PhaseScheduler, SchedulerConfig

    sched = PhaseScheduler(SchedulerConfig(period_s=1.0, hold_stance_for_contralateral_strike=True))
    # Right starts in PSw at 50 %; let it swing (toe-off) and hold at the end of TSw.
    tick = sched.update(0.05, toe_off=(False, True))
    assert tick.right_sub_phase == "ISw"
    tick = sched.update(0.45)
    assert tick.right_sub_phase == "TSw"
    # Left reaches the end of TSt (50 %) while right is still in the air: it waits.
    tick = sched.update(0.6)
    assert tick.left_sub_phase == "TSt"
    assert tick.left_phase_fraction == 1.0
    assert tick.right_sub_phase == "TSw"
    assert sched.violation_count == 0
    # Right heel strike: right -> IC, left -> PSw by the rule.
    sched.pop_transitions()
    tick = sched.update(0.62, heel_strike=(False, True))
    assert (tick.left_sub_phase, tick.right_sub_phase) == ("PSw", "IC")
    causes = {(int(t.leg), t.cause) for t in sched.pop_transitions()}
    assert causes == {(1, "event"), (0, "rule")}
    # Without the option the left clock walks into PSw on its own.
    free = PhaseScheduler(SchedulerConfig(period_s=1.0))
    free.update(0.05, toe_off=(False, True))
    assert free.update(0.6).left_sub_phase == "PSw"


def test_hold_stance_flag_must_be_bool() -> None:
    from ca_biped.ca.scheduler import SchedulerConfig
    from ca_biped.exceptions import ConfigError

    with pytest.raises(ConfigError, match="hold_stance_for_contralateral_strike"):
        SchedulerConfig(hold_stance_for_contralateral_strike=1)  # type: ignore[arg-type]
