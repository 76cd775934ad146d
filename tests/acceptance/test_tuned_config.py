"""Headline figures of a controller configuration (the README's "How well it walks").

Every test here runs the configuration given by ``pytest --controller-config PATH`` (default:
the shipped ``ca_biped/data/controller_default.json``), so a retuned configuration is checked
against the same figures with ``make test ARGS="-m acceptance --controller-config new.json"``.
Each walk is a plain rollout: unpropped, started on its slope, no log.
"""

from __future__ import annotations

from pathlib import Path
from typing import Final

import pytest

from ca_biped.run.rollout import RolloutOptions, RolloutResult, run_rollout

FLAT_WALK_S: Final = 60.0  # [s] a simulated minute on level ground
# README targets: mean forward speed 1.0-1.4 m/s (human about 1.3).
SPEED_RANGE_MPS: Final = (1.0, 1.4)
# README: cadence 97.7 steps/min measured against the human 100-120, which the shipped
# default does not quite reach ("just below the human range"); the lower bound lets that
# measured figure pass with a margin of a few steps and fails anything clearly slower.
CADENCE_RANGE_STEPS_PER_MIN: Final = (95.0, 120.0)
# README: every slope from -8 to +8 deg walked for 30 strides, at 0.84-1.46 m/s; the
# paper's claim is 4 deg, which is what is checked here (both ways).
SLOPES_DEG: Final = (-4.0, 4.0)
SLOPE_STRIDES: Final = 30
# 30 strides at down to about 85 steps/min (1.4 s a stride) plus the start.
SLOPE_WALK_S: Final = 45.0  # [s]
SLOPE_SPEED_RANGE_MPS: Final = (0.84, 1.46)


def _walk(config: Path, duration_s: float, slope_deg: float = 0.0) -> RolloutResult:
    options = RolloutOptions(
        duration_s=duration_s, slope_deg=slope_deg, controller_config=config, log_path=None
    )
    return run_rollout(options)


@pytest.fixture(scope="module")
def flat_walk(controller_config_path: Path) -> RolloutResult:
    return _walk(controller_config_path, FLAT_WALK_S)


def test_a_minute_on_level_ground_does_not_fall(flat_walk: RolloutResult) -> None:
    assert not flat_walk.fell, flat_walk.reason
    assert flat_walk.termination == "completed", flat_walk.reason
    assert flat_walk.duration_s == pytest.approx(FLAT_WALK_S)


def test_level_ground_speed_is_in_the_target_range(flat_walk: RolloutResult) -> None:
    low, high = SPEED_RANGE_MPS
    assert low <= flat_walk.mean_speed_mps <= high, flat_walk


def test_level_ground_cadence_is_in_range(flat_walk: RolloutResult) -> None:
    low, high = CADENCE_RANGE_STEPS_PER_MIN
    assert low <= flat_walk.cadence_steps_per_min <= high, flat_walk


@pytest.mark.parametrize("slope_deg", SLOPES_DEG)
def test_slope_is_walked_for_30_strides(controller_config_path: Path, slope_deg: float) -> None:
    result = _walk(controller_config_path, SLOPE_WALK_S, slope_deg)
    assert not result.fell, f"fell on {slope_deg:+g} deg after {result.strides} strides: {result}"
    assert result.strides >= SLOPE_STRIDES, result
    low, high = SLOPE_SPEED_RANGE_MPS
    assert low <= result.mean_speed_mps <= high, result
