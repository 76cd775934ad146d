"""Push recovery (ca_biped.studies.pushes)."""

from __future__ import annotations

import pytest

from ca_biped.exceptions import ConfigError
from ca_biped.studies.pushes import DEFAULT_PUSH_PHASES, push_threshold, survives_push

MODERATE_PUSH_N = 100.0  # forward, 0.2 s on the trunk: 20 N*s


def test_push_arguments_are_checked() -> None:
    with pytest.raises(ConfigError, match="phase"):
        push_threshold(phase=1.0)
    with pytest.raises(ConfigError, match="direction"):
        push_threshold(direction=0)
    with pytest.raises(ConfigError, match="max_force_n"):
        push_threshold(max_force_n=-5.0)
    with pytest.raises(ValueError, match="force_n"):
        survives_push(force_n=1e5, phases=[0.0])


@pytest.mark.slow
def test_moderate_forward_push_is_recovered_at_every_point_of_the_cycle() -> None:
    survived = survives_push(force_n=MODERATE_PUSH_N, phases=DEFAULT_PUSH_PHASES)
    phases = DEFAULT_PUSH_PHASES
    failed = [f"{100 * p:g} %" for p, ok in zip(phases, survived, strict=True) if not ok]
    assert not failed, f"a {MODERATE_PUSH_N:g} N, 0.2 s forward push was not recovered at {failed}"


@pytest.mark.slow
def test_push_bisection_brackets_the_survival_boundary() -> None:
    found = push_threshold(phase=0.25, direction=1, max_force_n=800.0, iterations=3)
    assert found.trials == 2 + 3
    if found.saturated:
        assert found.max_force_n == 800.0 and survives_push(force_n=800.0, phases=[0.25]) == [True]
        return
    assert 0.0 <= found.max_force_n < found.upper_n <= 800.0
    assert found.upper_n - found.max_force_n == pytest.approx(800.0 / 2**3)
    assert found.impulse_ns == pytest.approx(0.2 * found.max_force_n)
    # Both ends of the bracket reproduce: the lower survived, the upper did not.
    assert survives_push(force_n=found.max_force_n, phases=[0.25]) == [True]
    assert survives_push(force_n=found.upper_n, phases=[0.25]) == [False]


def test_a_push_far_beyond_the_walker_is_not_survived() -> None:
    # The check can fail: 3000 N for 0.2 s (600 N*s) knocks the walker over.
    assert survives_push(force_n=3000.0, phases=[0.25], settle_strides=3) == [False]
