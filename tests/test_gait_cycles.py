"""Tests of ca_biped.analysis.gait_cycles: strides cut at force-based heel strikes and
normalised to the gait cycle, from synthetic force traces with known event times."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from ca_biped.analysis.gait_cycles import (
    SKIP_STRIDES,
    GaitCycles,
    extract_gait_cycles,
    log_gait_cycles,
    log_gait_metrics,
    log_speed_class,
)
from ca_biped.analysis.gait_metrics import CYCLE_PCT
from ca_biped.control.events import CONTACT_THRESHOLD_N
from ca_biped.exceptions import NotEnoughDataError
from ca_biped.logs.reader import RolloutLog, load_log
from ca_biped.run.rollout import RolloutOptions, run_rollout


def _synthetic_walk(heel_strikes: np.ndarray, stance_share: float = 0.6) -> tuple:
    """1 kHz force traces whose threshold crossings are exactly at the given times."""
    t = np.arange(0.0, heel_strikes[-1] + 0.5, 0.001)
    # Signed time to the nearest contact boundary [s]: positive in stance, linear through
    # each crossing, so the interpolated crossing is the heel strike itself.
    dist = np.full_like(t, -1.0)
    for a, b in itertools.pairwise(heel_strikes):
        toe_off = a + stance_share * (b - a)
        inside = (t >= a - 0.2) & (t < b - 0.2)
        d = np.minimum(t - a, toe_off - t)
        dist[inside] = np.maximum(dist[inside], d[inside])
    last = heel_strikes[-1]
    tail = t >= last - 0.2
    dist[tail] = np.maximum(dist[tail], t[tail] - last)
    force = np.clip(CONTACT_THRESHOLD_N + 4000.0 * dist, 0.0, 800.0)
    return t, force


def test_normalisation_puts_heel_strikes_at_0_and_100_percent() -> None:
    hs = np.array([0.40, 1.45, 2.38, 3.62, 4.70, 5.91])  # uneven strides, known times
    t, force = _synthetic_walk(hs)
    phase = np.interp(t, hs, np.arange(hs.size))  # stride index + fraction of the stride
    q = np.zeros((t.size, 6))
    q[:, 0] = t  # time itself: its normalised cycle is the stride's time grid
    q[:, 1] = np.sin(2 * np.pi * phase)
    qd = np.zeros_like(q)
    cycles = extract_gait_cycles(t, q, qd, np.stack([force, force], axis=1))
    np.testing.assert_allclose(cycles.heel_strikes_s[0], hs, atol=1e-9)
    angles = cycles.angle_cycles_rad[0]
    assert angles.shape == (hs.size - 1, 3, CYCLE_PCT.size)
    np.testing.assert_allclose(angles[:, 0, 0], hs[:-1], atol=1e-9)  # 0 % = heel strike
    np.testing.assert_allclose(angles[:, 0, -1], hs[1:], atol=1e-9)  # 100 % = the next one
    grid = hs[:-1, None] + np.diff(hs)[:, None] * CYCLE_PCT[None, :] / 100.0
    np.testing.assert_allclose(angles[:, 0, :], grid, atol=1e-9)
    # A quantity periodic in the stride comes out the same in every stride.
    expected = np.sin(2 * np.pi * CYCLE_PCT / 100.0)
    np.testing.assert_allclose(
        angles[:, 1, :], np.broadcast_to(expected, angles[:, 1].shape), atol=1e-5
    )
    assert cycles.converged(0) == slice(SKIP_STRIDES, None)


def test_extract_gait_cycles_rejects_bad_input() -> None:
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(NotEnoughDataError):
        extract_gait_cycles(t[:1], np.zeros((1, 6)), np.zeros((1, 6)), np.zeros((1, 2)))
    with pytest.raises(ValueError, match="joint_positions_rad must have shape"):
        extract_gait_cycles(t, np.zeros((11, 5)), np.zeros((11, 6)), np.zeros((11, 2)))
    with pytest.raises(ValueError, match="skip_strides"):
        extract_gait_cycles(
            t, np.zeros((11, 6)), np.zeros((11, 6)), np.zeros((11, 2)), skip_strides=-1
        )


def test_mean_stride_time_falls_back_without_two_heel_strikes() -> None:
    hs = np.array([0.40, 1.45, 2.38, 3.62])
    t, force = _synthetic_walk(hs)
    q = np.zeros((t.size, 6))
    cycles = extract_gait_cycles(t, q, q, np.stack([force, force], axis=1))
    assert cycles.mean_stride_s() == pytest.approx(np.mean(np.diff(hs)), abs=1e-9)
    empty = GaitCycles(
        (np.zeros(1), np.zeros(0)), (np.zeros((0, 3, 51)),) * 2, (np.zeros((0, 3, 51)),) * 2, 2
    )
    assert empty.mean_stride_s() == 1.2
    assert empty.n_strides(0) == 0 and empty.converged(0) == slice(0, None)


@pytest.fixture(scope="module")
def short_log(tmp_path_factory: pytest.TempPathFactory) -> RolloutLog:
    """A real log of 0.6 s: shorter than a stride."""
    path = tmp_path_factory.mktemp("gait_cycles") / "short.mcap"
    run_rollout(RolloutOptions(duration_s=0.6, log_path=path))
    return load_log(path)


def test_log_functions_say_why_a_log_is_too_short(short_log: RolloutLog) -> None:
    cycles = log_gait_cycles(short_log)
    for leg in (0, 1):  # a stride between each pair of heel strikes, at most one here
        assert cycles.n_strides(leg) == max(len(cycles.heel_strikes_s[leg]) - 1, 0) <= 1
    with pytest.raises(NotEnoughDataError, match="too few complete strides") as info:
        log_gait_metrics(short_log)
    span_s = short_log.time_s[-1] - short_log.time_s[0]
    assert f"the log covers {span_s:.2f} s and ended 'completed'" in str(info.value)
    one = dataclasses.replace(short_log, time_s=short_log.time_s[:1])
    with pytest.raises(NotEnoughDataError, match="1 state samples; need at least 2"):
        log_gait_cycles(one)


def test_log_speed_class_defaults_to_free(short_log: RolloutLog) -> None:
    assert log_speed_class(short_log) == short_log.run["speed_class"] == "Free"
    slow = dataclasses.replace(short_log, run={**short_log.run, "speed_class": "Slow"})
    assert log_speed_class(slow) == "Slow"
    for run in ({**short_log.run, "speed_class": "Sprint"}, {}):
        assert log_speed_class(dataclasses.replace(short_log, run=run)) == "Free"
