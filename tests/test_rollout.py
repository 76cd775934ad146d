"""Tests of the rollout loop (ca_biped.run.rollout): options, outcomes, strides, determinism."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ca_biped.analysis.gait_events import detect_gait_events
from ca_biped.analysis.gait_metrics import EVENT_DEBOUNCE_S
from ca_biped.control.interface import ControllerTelemetry, GaitController, PoseHoldController
from ca_biped.exceptions import ConfigError
from ca_biped.run.rollout import (
    HEEL_STRIKE_DEBOUNCE_S,
    TERMINATIONS,
    HeelStrikeDetector,
    RolloutOptions,
    RolloutResult,
    make_controller,
    run_rollout,
)
from ca_biped.sim.simulation import Push, Simulation

DT = 0.001  # the model's physics step [s]


class Recorder:
    """Wraps a controller and records what the simulation looked like at every update."""

    def __init__(self, inner: GaitController) -> None:
        self.inner = inner
        self.steps: list[int] = []
        self.qpos: list[np.ndarray] = []
        self.left_contact: list[bool] = []
        self.base_x: list[float] = []

    @property
    def control_period_steps(self) -> int:
        return self.inner.control_period_steps

    def reset(self, sim: Simulation, rng: np.random.Generator) -> None:
        self.inner.reset(sim, rng)

    def update(self, sim: Simulation) -> None:
        self.steps.append(sim.step_count)
        self.qpos.append(sim.data.qpos.copy())
        self.left_contact.append(bool(sim.foot_contacts().in_contact[0]))
        self.base_x.append(sim.base_state().x_m)
        self.inner.update(sim)

    def telemetry(self) -> ControllerTelemetry:
        return self.inner.telemetry()

    def pop_transitions(self) -> list[Any]:
        return self.inner.pop_transitions()

    def config_dict(self) -> dict[str, Any]:
        return self.inner.config_dict()


class Limp(PoseHoldController):
    """No motor torque at all: the walker collapses."""

    def reset(self, sim: Simulation, rng: np.random.Generator) -> None:
        sim.reset()
        sim.set_pd_gains(np.zeros(6), np.zeros(6))
        sim.set_ctrl(np.zeros(6))


class NanAt(PoseHoldController):
    """Holds the pose, then commands NaN torques at a given step (MuJoCo flags BADCTRL)."""

    def __init__(self, step: int) -> None:
        super().__init__()
        self.bad_step = step

    def update(self, sim: Simulation) -> None:
        super().update(sim)
        if sim.step_count >= self.bad_step:
            sim.set_ctrl(np.full(6, np.nan))


class Broken(PoseHoldController):
    def update(self, sim: Simulation) -> None:
        if sim.step_count >= 100:
            raise RuntimeError("controller bug")
        super().update(sim)


# ----------------------------------------------------------------------------- options


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"duration_s": -1.0}, "duration_s"),
        ({"duration_s": 0.0}, "duration_s"),
        ({"duration_s": math.nan}, "duration_s"),
        ({"duration_s": math.inf}, "duration_s"),
        ({"duration_s": "5"}, "duration_s"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"seed": True}, "seed"),
        ({"slope_deg": math.nan}, "slope_deg"),
        ({"slope_deg": 45.0}, "slope_deg"),
        ({"push": (100.0, 1.0, 0.2)}, "push"),
        ({"speed_class": "Sprint"}, "speed_class"),
        ({"controller_config": "config.json"}, "controller_config"),
        ({"controller_config": Path("/nonexistent/config.json")}, "not found"),
        ({"log_rate_hz": -10.0}, "log_rate_hz"),
        ({"log_rate_hz": math.nan}, "log_rate_hz"),
        ({"log_path": "x.mcap"}, "log_path"),
        ({"log_path": Path("x.mcap.active")}, "active"),
    ],
)
def test_bad_options_raise_config_error_naming_the_field(kwargs: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        RolloutOptions(**kwargs)


def test_config_error_is_a_value_error() -> None:
    with pytest.raises(ValueError):
        RolloutOptions(duration_s=-1.0)


def test_default_options_are_valid() -> None:
    options = RolloutOptions()
    assert options.duration_s == 20.0
    assert options.log_rate_hz == 100.0
    assert options.speed_class == "Free"
    assert not options.full_rate


@pytest.mark.parametrize(
    ("rate", "expected"),
    [(None, 1), (0, 1), (0.0, 1), (250.0, 1), (125.0, 2), (100.0, 3), (50.0, 5), (1.0, 250)],
)
def test_log_interval_is_the_nearest_whole_number_of_control_ticks(
    rate: float | None, expected: int
) -> None:
    # 4 physics steps of 1 ms: a 250 Hz controller.
    assert RolloutOptions(log_rate_hz=rate).log_interval_ticks(4, DT) == expected


def test_log_interval_is_exact_when_the_rates_divide() -> None:
    assert RolloutOptions(log_rate_hz=100.0).log_interval_ticks(5, DT) == 2
    assert RolloutOptions(log_rate_hz=100.0).log_interval_ticks(1, DT) == 10


def test_log_rate_above_control_rate_is_rejected() -> None:
    with pytest.raises(ConfigError, match="exceeds the control rate"):
        RolloutOptions(log_rate_hz=300.0).log_interval_ticks(4, DT)


def test_make_controller_returns_a_gait_controller() -> None:
    assert isinstance(make_controller(RolloutOptions()), GaitController)


# ----------------------------------------------------------------------------- detector


def test_heel_strike_detector_counts_touch_downs_after_real_lift_offs() -> None:
    det = HeelStrikeDetector(debounce_s=0.05, in_contact=True)
    # (time, contact): lift at 0.10, touch at 0.30 (strike, confirmed at 0.35), bounce
    # 0.36-0.38 (ignored), lift at 0.60, touch at 0.649 (flight too short: ignored), lift
    # 0.70, touch 0.80 (strike, confirmed at 0.85).
    trace = [
        (0.00, True),
        (0.10, False),
        (0.30, True),
        (0.35, True),
        (0.36, False),
        (0.38, True),
        (0.60, False),
        (0.649, True),
        (0.70, False),
        (0.80, True),
        (0.85, True),
        (0.90, True),
    ]
    confirmed = [t for t, c in trace if det.update(t, c)]
    assert confirmed == [0.35, 0.85]
    assert det.strike_times == [0.30, 0.80]


def test_heel_strike_detector_ignores_heel_rebounds() -> None:
    """A rigid heel can bounce: a short contact, then a long flight, then the real landing."""
    det = HeelStrikeDetector(debounce_s=0.08, in_contact=True)
    trace = [(0.0, True), (0.5, False), (1.0, True), (1.03, False), (1.2, True), (1.3, True)]
    for t, c in trace:
        det.update(t, c)
    assert det.strike_times == [1.2]  # the short touch at 1.0 was a rebound or a scuff


def test_heel_strike_detector_does_not_count_the_initial_contact() -> None:
    det = HeelStrikeDetector(in_contact=False)
    # Starting in the air, the first touch-down has no known lift-off: not a strike.
    assert not det.update(0.0, True)
    assert not det.update(0.2, False)
    assert not det.update(0.2 + HEEL_STRIKE_DEBOUNCE_S, True)
    assert det.update(0.2 + 2 * HEEL_STRIKE_DEBOUNCE_S, True)
    assert det.strike_times == [0.2 + HEEL_STRIKE_DEBOUNCE_S]


def test_heel_strike_detector_rejects_bad_debounce() -> None:
    with pytest.raises(ValueError, match="debounce"):
        HeelStrikeDetector(debounce_s=-0.1)


# ----------------------------------------------------------------------------- outcomes


def test_standing_rollout_completes_without_log() -> None:
    result = run_rollout(RolloutOptions(duration_s=1.0))
    assert isinstance(result, RolloutResult)
    assert result.termination == "completed"
    assert result.termination in TERMINATIONS
    assert not result.fell
    assert result.duration_s == pytest.approx(1.0, abs=1e-9)
    assert result.strides == 0
    assert result.cadence_steps_per_min == 0.0
    assert result.log_path is None
    assert result.log_bytes == 0
    # Without two heel strikes the speed is distance over duration.
    assert result.mean_speed_mps == pytest.approx(result.distance_m / result.duration_s)


def test_a_limp_walker_falls_and_that_is_a_normal_result() -> None:
    result = run_rollout(RolloutOptions(duration_s=3.0), Limp())
    assert result.termination == "fell"
    assert result.fell
    assert result.duration_s < 3.0
    assert "hip height" in result.reason or "pitch" in result.reason or "floor" in result.reason


def test_divergence_ends_the_rollout_with_termination_diverged() -> None:
    result = run_rollout(RolloutOptions(duration_s=1.0), NanAt(step=200))
    assert result.termination == "diverged"
    assert not result.fell
    assert "diverged" in result.reason
    assert result.duration_s < 1.0


def test_other_exceptions_propagate_and_leave_no_log(tmp_path: Path) -> None:
    log = tmp_path / "broken.mcap"
    with pytest.raises(RuntimeError, match="controller bug"):
        run_rollout(RolloutOptions(duration_s=1.0, log_path=log), Broken())
    assert not log.exists()
    assert list(tmp_path.iterdir()) == []


def test_should_stop_is_polled_every_tick_and_interrupts() -> None:
    polls = 0

    def stop_after_50() -> bool:
        nonlocal polls
        polls += 1
        return polls > 50

    result = run_rollout(RolloutOptions(duration_s=5.0), should_stop=stop_after_50)
    assert result.termination == "interrupted"
    assert not result.fell
    # 50 ticks of 4 physics steps ran before the stop.
    assert result.duration_s == pytest.approx(50 * 4 * DT)


def test_progress_reports_simulation_time_up_to_the_duration() -> None:
    calls: list[tuple[float, float]] = []
    run_rollout(RolloutOptions(duration_s=1.0), progress=lambda t, d: calls.append((t, d)))
    assert len(calls) > 10
    times = [t for t, _ in calls]
    assert times == sorted(times)
    assert calls[-1] == (pytest.approx(1.0), 1.0)


def test_same_options_give_the_same_result() -> None:
    options = RolloutOptions(duration_s=1.0, push=Push(150.0, 0.3, 0.1))
    assert run_rollout(options) == run_rollout(options)


def test_push_changes_the_trajectory() -> None:
    still = run_rollout(RolloutOptions(duration_s=1.0))
    pushed = run_rollout(RolloutOptions(duration_s=1.0, push=Push(300.0, 0.2, 0.1)))
    assert pushed.distance_m != still.distance_m


def test_logging_does_not_change_the_physics(tmp_path: Path) -> None:
    plain = Recorder(PoseHoldController())
    run_rollout(RolloutOptions(duration_s=1.0, push=Push(200.0, 0.2, 0.1)), plain)
    logged = Recorder(PoseHoldController())
    options = RolloutOptions(
        duration_s=1.0, push=Push(200.0, 0.2, 0.1), log_path=tmp_path / "a.mcap"
    )
    run_rollout(options, logged)
    assert plain.steps == logged.steps
    for a, b in zip(plain.qpos, logged.qpos, strict=True):
        assert np.array_equal(a, b)


def test_duration_is_reached_exactly_when_not_a_multiple_of_the_period() -> None:
    result = run_rollout(RolloutOptions(duration_s=0.0103))  # 10 steps, period 4 steps
    assert result.duration_s == pytest.approx(0.010)  # 4 + 4 + 2 physics steps


# ----------------------------------------------------------------------------- strides


def _independent_strikes(rec: Recorder) -> tuple[list[float], list[float]]:
    """Left heel strikes from the recorded contact trace, by the offline event detector
    (episode merging in ca_biped.analysis.gait_events), not by the rollout's incremental one."""
    t = np.array(rec.steps) * DT
    contact = np.array(rec.left_contact, dtype=float)
    events = detect_gait_events(t, contact, threshold_n=0.5, min_duration_s=EVENT_DEBOUNCE_S)
    # A strike needs a lift-off before it; the foot's first landing after the start (or
    # the start in stance) is not one.
    first_lift = events.toe_offs_s[0]
    # The rollout dates a strike at the first sample in contact (no interpolation) and
    # remembers x there; it confirms a strike EVENT_DEBOUNCE_S later, so a touch-down too
    # close to the end of the recording is not (yet) a strike.
    end = t[-1]
    idx = [
        int(np.searchsorted(t, v))
        for v in events.heel_strikes_s
        if first_lift < v and v + EVENT_DEBOUNCE_S <= end
    ]
    return [float(t[i]) for i in idx], [float(rec.base_x[i]) for i in idx]


def test_strides_speed_and_cadence_of_a_walking_rollout() -> None:
    controller_module = pytest.importorskip(
        "ca_biped.control.walking", reason="strides need the walking controller"
    )
    rec = Recorder(controller_module.CAWalkingController())
    result = run_rollout(RolloutOptions(duration_s=5.0), rec)
    times, xs = _independent_strikes(rec)
    assert len(times) >= 3, "the walking controller should take several steps in 5 s"
    assert result.strides == len(times) - 1
    window = times[-1] - times[0]
    assert result.mean_speed_mps == pytest.approx((xs[-1] - xs[0]) / window)
    assert result.cadence_steps_per_min == pytest.approx(2 * result.strides / window * 60)
    assert result.distance_m == pytest.approx(rec.base_x[-1] - rec.base_x[0], abs=0.05)
