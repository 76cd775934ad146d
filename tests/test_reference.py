"""Reference trajectories: the shipped fits reproduce the table and are C1 at every boundary."""

from __future__ import annotations

import numpy as np
import pytest

from ca_biped.control.reference import (
    JOINTS,
    SPEED_CLASSES,
    fit_reference,
    load_normative,
    load_reference,
)

ANGLE_TOL_RAD = 1e-9  # continuity of angle at a boundary [rad]
RATE_TOL = 1e-6  # continuity of d(angle)/d(cycle fraction) [rad per cycle]


@pytest.mark.parametrize("speed_class", SPEED_CLASSES)
def test_fits_reproduce_the_table_within_one_degree(speed_class: str) -> None:
    ref = load_reference(speed_class)
    table = load_normative(speed_class)
    values, _ = ref.evaluate_cycle(table.cycle_pct / 100.0)
    for i, joint in enumerate(JOINTS):
        rmse_deg = np.degrees(np.sqrt(np.mean((values[i] - table.mean_rad[joint]) ** 2)))
        assert rmse_deg < 1.0, (speed_class, joint, rmse_deg)


@pytest.mark.parametrize("speed_class", SPEED_CLASSES)
def test_fits_are_continuous_in_angle_and_velocity(speed_class: str) -> None:
    ref = load_reference(speed_class)
    n = len(ref.boundaries_pct) - 1
    for k in range(n):
        nxt = (k + 1) % n  # the last sub-phase wraps to the first (100 % -> 0 %)
        end_value, end_rate = ref.evaluate(k, 1.0)
        start_value, start_rate = ref.evaluate(nxt, 0.0)
        np.testing.assert_allclose(end_value, start_value, atol=ANGLE_TOL_RAD)
        np.testing.assert_allclose(end_rate, start_rate, atol=RATE_TOL)


def test_rate_is_the_derivative() -> None:
    ref = load_reference("Free")
    c = np.linspace(0.01, 0.99, 97)
    h = 1e-6
    _, rate = ref.evaluate_cycle(c)
    up, _ = ref.evaluate_cycle(c + h)
    down, _ = ref.evaluate_cycle(c - h)
    np.testing.assert_allclose(rate, (up - down) / (2 * h), atol=1e-4)


def test_shipped_fits_match_a_fresh_fit() -> None:
    fresh = fit_reference("Free")
    shipped = load_reference("Free")
    for i, joint in enumerate(JOINTS):
        np.testing.assert_allclose(shipped.coefficients[i], fresh[joint], atol=1e-12)


def test_point_and_vector_evaluation_agree() -> None:
    ref = load_reference("Fast")
    bounds = np.array(ref.boundaries_pct) / 100
    for k in range(8):
        s = 0.37
        value, rate = ref.evaluate(k, s)
        c = bounds[k] + s * (bounds[k + 1] - bounds[k])
        v2, r2 = ref.evaluate_cycle(np.array([c]))
        np.testing.assert_allclose(value, v2[:, 0], atol=1e-12)
        np.testing.assert_allclose(rate, r2[:, 0], atol=1e-9)


def test_unknown_speed_class() -> None:
    with pytest.raises(ValueError, match="VerySlow, Slow, Free"):
        load_reference("Brisk")


def test_float_evaluation_matches_numpy() -> None:
    ref = load_reference("Free")
    for k in range(8):
        for s in (0.0, 0.25, 0.5, 1.0):
            values, rates = ref.evaluate(k, s)
            fast = ref.evaluate_floats(k, s)
            np.testing.assert_allclose(fast[:3], values, atol=1e-12)
            np.testing.assert_allclose(fast[3:], rates, atol=1e-9)
