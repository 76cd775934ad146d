"""Floquet multipliers of the walker's return map (ca_biped.studies.gait_floquet).

The generic Floquet machinery is validated on Garcia's simplest walker in test_floquet.py;
these tests run the same code path on the MuJoCo biped with the shipped default controller.
"""

from __future__ import annotations

import numpy as np
import pytest

from ca_biped.analysis.floquet import FixedPointResult
from ca_biped.exceptions import ConfigError, NotEnoughDataError, SectionNotReachedError
from ca_biped.studies.gait_floquet import (
    FloquetEstimate,
    analyse_gait,
    empirical_floquet,
    gait_floquet,
)
from ca_biped.studies.sections import SECTION_LABELS
from ca_biped.studies.stride_map import StrideMap, find_gait_fixed_point

LIMIT_CYCLE_TOL = 1e-6  # see test_stride_map.py
LIMIT_CYCLE_MAX_ITER = 60
# One perturbation size for the test's Jacobian (the command compares several).
TEST_EPS = 1e-4


@pytest.fixture(scope="module")
def stride_map() -> StrideMap:
    """The default walker on flat ground, settled for 20 strides."""
    return StrideMap(settle_strides=20)


@pytest.fixture(scope="module")
def settled(stride_map: StrideMap) -> FixedPointResult:
    return find_gait_fixed_point(stride_map, tol=LIMIT_CYCLE_TOL, max_iter=LIMIT_CYCLE_MAX_ITER)


@pytest.fixture(scope="module")
def flat_floquet(stride_map: StrideMap, settled: FixedPointResult) -> FloquetEstimate:
    """One Floquet computation at the settled point, one perturbation size."""
    return gait_floquet(stride_map, settled.x_star, (TEST_EPS,), workers=2)


@pytest.mark.slow
def test_largest_floquet_multiplier_below_one_on_flat_ground(
    settled: FixedPointResult, flat_floquet: FloquetEstimate
) -> None:
    # The switch-consistent Jacobian: a central difference across a discrete switch of
    # the controller or the contacts measures a jump (~1/eps), not the map's slope.
    est = flat_floquet
    consistent = est.consistent[0]
    switched = [SECTION_LABELS[j] for j in est.mode_switch_columns[0]]
    assert not est.unresolved_columns[0], est.unresolved_columns
    assert consistent.max_abs < 1.0, (
        f"max |lambda| = {consistent.max_abs:.3f} at eps = {TEST_EPS} (fixed point converged: "
        f"{settled.converged}); plain central differences "
        f"{est.report.results[0].max_abs:.3f}, columns across a switch: {switched}"
    )


@pytest.mark.slow
def test_consistent_jacobian_shares_the_floquet_code_path_where_nothing_switches(
    flat_floquet: FloquetEstimate,
) -> None:
    central = flat_floquet.report.results[0].jacobian  # from ca_biped.analysis.floquet
    consistent = flat_floquet.consistent[0].jacobian
    smooth = [j for j in range(len(SECTION_LABELS)) if j not in flat_floquet.mode_switch_columns[0]]
    assert smooth, "every column straddles a switch"
    np.testing.assert_array_equal(consistent[:, smooth], central[:, smooth])
    for j in flat_floquet.mode_switch_columns[0]:
        assert not np.array_equal(consistent[:, j], central[:, j])


def test_a_fallen_stride_gives_no_multipliers(stride_map: StrideMap) -> None:
    x = stride_map.template.section_state.copy()
    x[SECTION_LABELS.index("root_pitch_rate")] += 15.0  # a violent forward spin
    with pytest.raises(SectionNotReachedError):
        gait_floquet(stride_map, x, (TEST_EPS,), workers=1)


@pytest.mark.parametrize("eps", [0.0, -1e-4, float("nan"), float("inf")])
def test_bad_perturbation_sizes_raise_before_any_stride(stride_map: StrideMap, eps: float) -> None:
    with pytest.raises(ConfigError, match="perturbation sizes"):
        gait_floquet(stride_map, stride_map.template.section_state, (1e-4, eps))
    with pytest.raises(ConfigError, match="perturbation sizes"):
        analyse_gait(eps_values=(eps,))  # raises before building a walker
    with pytest.raises(ConfigError):
        gait_floquet(stride_map, stride_map.template.section_state, ())


def test_empirical_floquet_recovers_a_known_linear_map() -> None:
    rng = np.random.default_rng(3)
    n = 4
    # Known multipliers 0.8 and a complex pair of modulus 0.5.
    rot = 0.5 * np.array([[np.cos(1.0), -np.sin(1.0)], [np.sin(1.0), np.cos(1.0)]])
    a = np.zeros((n, n))
    a[:2, :2] = rot
    a[2, 2], a[3, 3] = 0.8, -0.2
    basis = np.linalg.qr(rng.normal(size=(n, n)))[0]
    a = basis @ a @ basis.T
    x = np.zeros((2000, n))
    for k in range(1, len(x)):
        x[k] = a @ x[k - 1] + rng.normal(scale=0.01, size=n)
    lam = empirical_floquet(x + 5.0)  # an offset fixed point is removed by the fit
    np.testing.assert_allclose(np.sort(np.abs(lam))[::-1], [0.8, 0.5, 0.5, 0.2], atol=0.03)
    with pytest.raises(NotEnoughDataError):
        empirical_floquet(x[:5])
