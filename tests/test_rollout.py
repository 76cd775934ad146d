"""Tests of the rollout loop (ca_biped.run.rollout): options, outcomes, strides, determinism."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ca_biped.analysis.gait_events import detect_gait_events
from ca_biped.control.events import MIN_CONTACT_S
from ca_biped.control.interface import ControllerTelemetry, GaitController, PoseHoldController
from ca_biped.control.walking import CAWalkingController
from ca_biped.exceptions import ConfigError
from ca_biped.run.rollout import (
    TERMINATIONS,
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
        self.left_force: list[float] = []
        self.base_x: list[float] = []

    @property
    def control_period_steps(self) -> int:
        return self.inner.control_period_steps

    def reset(self, sim: Simulation, rng: np.random.Generator) -> None:
        self.inner.reset(sim, rng)

    def update(self, sim: Simulation) -> None:
        self.steps.append(sim.step_count)
        self.qpos.append(sim.data.qpos.copy())
        self.left_force.append(sim.foot_normal_forces()[0])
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
    """Left heel strikes and the base x there, found offline in the force trace the
    controller saw (ca_biped.analysis.gait_events), not by the rollout's stride counter."""
    t = np.array(rec.steps) * DT
    events = detect_gait_events(t, np.array(rec.left_force))
    # Online, a strike counts once it is confirmed, MIN_CONTACT_S after its touch-down;
    # offline, a touch-down that close to the end of the recording is accepted too.
    strikes = [float(v) for v in events.heel_strikes_s if v + MIN_CONTACT_S <= t[-1]]
    return strikes, [float(x) for x in np.interp(strikes, t, rec.base_x)]


def test_strides_speed_and_cadence_of_a_walking_rollout() -> None:
    rec = Recorder(CAWalkingController())
    result = run_rollout(RolloutOptions(duration_s=5.0), rec)
    times, xs = _independent_strikes(rec)
    assert len(times) >= 3, "the walking controller should take several steps in 5 s"
    assert result.strides == len(times) - 1
    window = times[-1] - times[0]
    # The counter samples after each physics step, the recorder before each update: the
    # same ticks, so the strike times agree to rounding.
    assert result.mean_speed_mps == pytest.approx((xs[-1] - xs[0]) / window, rel=1e-6)
    assert result.cadence_steps_per_min == pytest.approx(2 * result.strides / window * 60, rel=1e-6)
    assert result.distance_m == pytest.approx(rec.base_x[-1] - rec.base_x[0], abs=0.05)


def _cycles_in_forces(time_s: np.ndarray, force_n: np.ndarray) -> tuple[int, float]:
    """Gait cycles of one foot and the cadence [steps/min] by a deliberately different rule
    from the package's: a landing is the force rising above 20 % of body weight after at
    least 0.25 s below 2 % (a swing is longer, a heel rebound far shorter)."""
    weight = 70.0 * 9.81
    landings: list[float] = []
    low_since = None
    for t, f in zip(time_s, force_n, strict=True):
        if f < 0.02 * weight:
            low_since = t if low_since is None else low_since
        elif f > 0.2 * weight:
            if low_since is not None and t - low_since >= 0.25:
                landings.append(float(t))
            low_since = None
    cycles = len(landings) - 1
    return cycles, 2 * cycles / (landings[-1] - landings[0]) * 60.0


@pytest.mark.parametrize("slope_deg", [6.0, -7.0, 2.5])
def test_the_summary_counts_the_strides_in_the_log(slope_deg: float, tmp_path: Path) -> None:
    from ca_biped.logs.reader import load_log

    path = tmp_path / "walk.mcap"
    result = run_rollout(RolloutOptions(duration_s=20.0, slope_deg=slope_deg, log_path=path))
    log = load_log(path)
    cycles, cadence = _cycles_in_forces(np.asarray(log.time_s), log.foot_normal_force[:, 0])
    assert cycles >= 12, "the walker should take a dozen strides in 20 s"
    assert abs(result.strides - cycles) <= 2
    assert abs(result.cadence_steps_per_min - cadence) <= 3.0
