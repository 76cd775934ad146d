"""Tests of the generic return-map / Floquet machinery (ca_biped.analysis.floquet).

The key validation runs the generic code path on Garcia's simplest walker
(Garcia, Chatterjee, Ruina & Coleman 1998) and compares with the published
fixed point and multipliers; the linear-map tests check exactness where the
answer is known in closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support.simplest_walker import (
    GARCIA_GAMMA,
    GARCIA_MAX_ABS_MULTIPLIER,
    GARCIA_MULTIPLIERS,
    GARCIA_THETA_DOT_STAR,
    GARCIA_THETA_STAR,
    SimplestWalker,
)

from ca_biped.analysis.floquet import (
    estimate_floquet,
    find_fixed_point,
    floquet_analysis,
    floquet_multipliers,
    gait_sensitivity_norm,
    jacobian_central_difference,
)
from ca_biped.exceptions import CaBipedError, ConfigError, SectionNotReachedError

# Tolerance on |P(x) - x| for the walker's fixed point [rad, rad/s]. The integrator
# runs at rtol = atol = 1e-12, so the map itself is good to ~1e-12.
WALKER_FIXED_POINT_TOL = 1e-10
# Perturbation sizes for the smooth ODE model: above the ~1e-12 map noise, small
# enough that the O(eps^2) truncation error stays below ~1e-4.
WALKER_EPS_VALUES = (1e-6, 1e-5, 1e-4)
# Allowed spread of max|lambda| across WALKER_EPS_VALUES.
WALKER_EPS_AGREEMENT = 1e-4


@pytest.fixture(scope="module")
def walker() -> SimplestWalker:
    return SimplestWalker(gamma=GARCIA_GAMMA)


@pytest.fixture(scope="module")
def settled(walker: SimplestWalker):
    """The stable gait found by letting the walker settle from a rough guess."""
    return find_fixed_point(
        walker.return_map, [0.2, -0.2], tol=WALKER_FIXED_POINT_TOL, max_iter=200
    )


# ---------------------------------------------------------------- Garcia validation


def test_garcia_fixed_point_matches_published_gait(settled) -> None:
    assert settled.converged
    theta, theta_dot = settled.x_star
    # The paper quotes these to four decimals.
    assert theta == pytest.approx(GARCIA_THETA_STAR, abs=1e-4)
    assert theta_dot == pytest.approx(GARCIA_THETA_DOT_STAR, abs=1e-4)


def test_garcia_max_multiplier_through_generic_path(walker: SimplestWalker, settled) -> None:
    report = floquet_analysis(walker.return_map, settled.x_star, eps_values=WALKER_EPS_VALUES)
    assert abs(report.max_abs - GARCIA_MAX_ABS_MULTIPLIER) < 1e-3
    assert report.is_stable
    for result in report.results:
        assert abs(result.max_abs - GARCIA_MAX_ABS_MULTIPLIER) < 1e-3
        # The two multipliers of the reduced map are the published conjugate pair.
        np.testing.assert_allclose(result.multipliers, GARCIA_MULTIPLIERS, atol=1e-3)


def test_garcia_multipliers_agree_across_perturbation_sizes(
    walker: SimplestWalker, settled
) -> None:
    report = floquet_analysis(walker.return_map, settled.x_star, eps_values=WALKER_EPS_VALUES)
    assert report.max_abs_spread < WALKER_EPS_AGREEMENT
    assert report.agrees_within(WALKER_EPS_AGREEMENT)
    reference = report.results[0].multipliers
    for result in report.results[1:]:
        np.testing.assert_allclose(result.multipliers, reference, atol=WALKER_EPS_AGREEMENT)
        np.testing.assert_allclose(result.eps, np.full(2, result.eps[0]))


def test_garcia_fixed_point_iteration_converges(settled) -> None:
    history = settled.history
    assert settled.converged
    assert settled.residual < WALKER_FIXED_POINT_TOL
    assert history[-1] == settled.residual
    assert history[-1] < 1e-7 * history[0]
    assert settled.iterations == history.size == settled.map_evaluations
    # Successive distances fall linearly at the rate of the largest multiplier (the
    # complex pair makes them oscillate, so compare a least-squares slope of log).
    k = np.arange(history.size)
    rate = math.exp(np.polyfit(k, np.log(history), 1)[0])
    assert rate == pytest.approx(GARCIA_MAX_ABS_MULTIPLIER, abs=0.05)


def test_garcia_section_with_phi_dot_has_zero_third_multiplier(
    walker: SimplestWalker, settled
) -> None:
    theta, theta_dot = settled.x_star
    x3 = np.array([theta, theta_dot, (1.0 - math.cos(2.0 * theta)) * theta_dot])
    np.testing.assert_allclose(walker.return_map_garcia(x3), x3, atol=1e-9)
    result = estimate_floquet(walker.return_map_garcia, x3, 1e-5)
    assert result.max_abs == pytest.approx(GARCIA_MAX_ABS_MULTIPLIER, abs=1e-3)
    np.testing.assert_allclose(result.multipliers[:2], GARCIA_MULTIPLIERS, atol=1e-3)
    assert abs(result.multipliers[2]) < 1e-6


def test_newton_finds_the_unstable_short_period_gait(walker: SimplestWalker, settled) -> None:
    short = find_fixed_point(
        walker.return_map, [0.19, -0.2], tol=1e-12, max_iter=20, method="newton"
    )
    assert short.converged
    assert short.residual < 1e-12
    assert short.iterations <= 8
    assert short.map_evaluations == short.iterations + 4 * (short.iterations - 1)
    assert np.linalg.norm(short.x_star - settled.x_star) > 1e-3
    result = estimate_floquet(walker.return_map, short.x_star, 1e-6)
    assert not result.is_stable
    assert result.max_abs > 1.0
    long_time = walker.simulate_step(walker.section_to_state(settled.x_star)).step_time
    short_time = walker.simulate_step(walker.section_to_state(short.x_star)).step_time
    assert short_time < long_time


def test_newton_refines_the_settled_gait(walker: SimplestWalker, settled) -> None:
    refined = find_fixed_point(walker.return_map, settled.x_star, tol=1e-13, method="newton")
    assert refined.converged
    assert refined.residual < 1e-13
    np.testing.assert_allclose(refined.x_star, settled.x_star, atol=1e-9)


@pytest.mark.parametrize(
    ("section", "why"),
    [
        ((0.2, -0.5), "fell"),  # too fast: the swing leg cannot catch the fall forward
        ((0.3, -0.1), "fell"),  # too slow: the hip never vaults over, falls backward
        ((0.2, 0.1), "no forward step"),  # stance leg rotating backward
    ],
)
def test_walker_failure_raises_section_not_reached(
    walker: SimplestWalker, section: tuple[float, float], why: str
) -> None:
    with pytest.raises(SectionNotReachedError, match=why):
        walker.return_map(section)


def test_fixed_point_search_propagates_a_fall(walker: SimplestWalker) -> None:
    # From this start the walker manages one step, then falls during the second.
    walker.return_map([0.1, -0.1])
    with pytest.raises(SectionNotReachedError, match="fell"):
        find_fixed_point(walker.return_map, [0.1, -0.1], tol=1e-10)


# ------------------------------------------------------------------- linear maps


def _affine_map(A: np.ndarray, c: np.ndarray):
    return lambda x: A @ x + c


def _matrix_with_eigenvalues() -> tuple[np.ndarray, np.ndarray]:
    """A real 4x4 matrix with eigenvalues 0.9, -0.5 and 0.3 +/- 0.4i (similarity transform)."""
    block = np.zeros((4, 4))
    block[0, 0] = 0.9
    block[1, 1] = -0.5
    block[2:, 2:] = [[0.3, 0.4], [-0.4, 0.3]]
    rng = np.random.default_rng(8)
    V = rng.normal(size=(4, 4)) + 4.0 * np.eye(4)
    expected = np.array([0.9, 0.3 + 0.4j, 0.3 - 0.4j, -0.5])
    return V @ block @ np.linalg.inv(V), expected


@pytest.mark.parametrize("eps", [1e-6, 1e-3, 0.5, np.array([1e-4, 2e-3, 3e-2, 0.1])])
def test_jacobian_of_linear_map_is_exact(eps) -> None:
    A, _ = _matrix_with_eigenvalues()
    c = np.array([0.1, -0.2, 0.3, 0.0])
    jac = jacobian_central_difference(_affine_map(A, c), np.array([1.0, -2.0, 0.5, 3.0]), eps)
    np.testing.assert_allclose(jac, A, atol=1e-9)


def test_multipliers_of_linear_map_equal_known_eigenvalues() -> None:
    A, expected = _matrix_with_eigenvalues()
    c = np.array([0.1, -0.2, 0.3, 0.0])
    x_star = np.linalg.solve(np.eye(4) - A, c)
    report = floquet_analysis(_affine_map(A, c), x_star)
    for result in report.results:
        np.testing.assert_allclose(result.multipliers, expected, atol=1e-9)
        assert result.max_abs == pytest.approx(0.9, abs=1e-9)
        assert result.is_stable
    assert report.max_abs_spread < 1e-9
    assert [r.eps[0] for r in report.results] == [1e-4, 3e-4, 1e-3]


@settings(max_examples=25, deadline=None)
@given(
    entries=st.lists(
        st.floats(min_value=-2.0, max_value=2.0, allow_nan=False), min_size=9, max_size=9
    ),
    eps=st.floats(min_value=1e-5, max_value=1.0),
)
def test_jacobian_of_random_linear_map(entries: list[float], eps: float) -> None:
    A = np.array(entries).reshape(3, 3)
    jac = jacobian_central_difference(lambda x: A @ x, np.array([0.3, -1.0, 2.0]), eps)
    np.testing.assert_allclose(jac, A, atol=1e-8)


def test_fixed_point_of_affine_map() -> None:
    A, _ = _matrix_with_eigenvalues()
    c = np.array([0.1, -0.2, 0.3, 0.0])
    exact = np.linalg.solve(np.eye(4) - A, c)
    settled = find_fixed_point(_affine_map(A, c), np.zeros(4), tol=1e-12, max_iter=1000)
    assert settled.converged
    np.testing.assert_allclose(settled.x_star, exact, atol=1e-10)
    # Newton is exact on an affine map (a large eps keeps FD rounding out of the
    # Jacobian): one step, then the residual check.
    newton = find_fixed_point(
        _affine_map(A, c), np.zeros(4), tol=1e-12, method="newton", jacobian_eps=0.1
    )
    assert newton.converged
    assert newton.iterations == 2
    np.testing.assert_allclose(newton.x_star, exact, atol=1e-12)


def test_unstable_affine_map_does_not_settle() -> None:
    A = np.diag([1.5, 0.2])
    result = find_fixed_point(
        _affine_map(A, np.array([1.0, 0.0])), np.zeros(2), tol=1e-10, max_iter=30
    )
    assert not result.converged
    assert result.iterations == 30
    assert result.history[-1] > result.history[0]
    assert result.residual == result.history[-1]
    # The reported point is the one whose residual was measured.
    np.testing.assert_allclose(
        np.linalg.norm(A @ result.x_star + np.array([1.0, 0.0]) - result.x_star),
        result.residual,
    )


def test_multipliers_sorted_by_decreasing_magnitude() -> None:
    lam = floquet_multipliers(np.diag([0.1, -0.9, 0.5]))
    np.testing.assert_allclose(lam, [-0.9, 0.5, 0.1])
    pair = floquet_multipliers([[0.0, -0.5], [0.5, 0.0]])
    assert pair[0].imag > 0 > pair[1].imag


# ------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "eps", [0.0, -1e-4, math.nan, math.inf, np.array([1e-4, 0.0]), np.array([1e-4, np.nan])]
)
def test_bad_eps_is_rejected(eps) -> None:
    with pytest.raises(ValueError, match="eps"):
        jacobian_central_difference(lambda x: x, np.zeros(2), eps)
    with pytest.raises(ConfigError, match="eps"):
        estimate_floquet(lambda x: x, np.zeros(2), eps)
    with pytest.raises(ConfigError, match="eps"):
        floquet_analysis(lambda x: x, np.zeros(2), eps_values=(1e-4, eps))


def test_bad_eps_shape_and_bad_state_are_rejected() -> None:
    with pytest.raises(ConfigError, match="eps"):
        jacobian_central_difference(lambda x: x, np.zeros(2), np.array([1e-4, 1e-4, 1e-4]))
    with pytest.raises(ConfigError, match="x_star"):
        jacobian_central_difference(lambda x: x, np.array([0.0, math.nan]), 1e-4)
    with pytest.raises(ConfigError, match="x_star"):
        jacobian_central_difference(lambda x: x, np.zeros((2, 2)), 1e-4)
    with pytest.raises(ConfigError, match="eps_values"):
        floquet_analysis(lambda x: x, np.zeros(2), eps_values=())
    with pytest.raises(ConfigError, match="shape"):
        jacobian_central_difference(lambda x: x[:1], np.zeros(2), 1e-4)
    with pytest.raises(ConfigError, match="square"):
        floquet_multipliers(np.zeros((2, 3)))


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"tol": 0.0}, "tol"),
        ({"tol": math.nan}, "tol"),
        ({"max_iter": 0}, "max_iter"),
        ({"max_iter": 2.5}, "max_iter"),
        ({"method": "bisect"}, "method"),
        ({"method": "newton", "jacobian_eps": -1.0}, "eps"),
    ],
)
def test_bad_fixed_point_options_are_rejected(kwargs, word: str) -> None:
    with pytest.raises(ConfigError, match=word):
        find_fixed_point(lambda x: 0.5 * x, np.ones(2), **kwargs)


def test_failing_return_map_propagates_and_gives_no_multipliers() -> None:
    calls: list[np.ndarray] = []

    def fails_when_pushed_forward(x: np.ndarray) -> np.ndarray:
        calls.append(x)
        if x[0] > 0.0:
            raise SectionNotReachedError("fell before heel strike")
        return 0.5 * x

    x_star = np.zeros(2)
    for call in (
        lambda: jacobian_central_difference(fails_when_pushed_forward, x_star, 1e-4),
        lambda: estimate_floquet(fails_when_pushed_forward, x_star, 1e-4),
        lambda: floquet_analysis(fails_when_pushed_forward, x_star),
        lambda: find_fixed_point(fails_when_pushed_forward, np.ones(2), tol=1e-8),
    ):
        with pytest.raises(SectionNotReachedError):
            call()
    assert calls  # the map was really evaluated, and its failure was not swallowed
    assert issubclass(SectionNotReachedError, CaBipedError)


def test_non_finite_map_output_counts_as_not_reaching_the_section() -> None:
    with pytest.raises(SectionNotReachedError, match="non-finite"):
        jacobian_central_difference(
            lambda x: np.full(2, np.nan) if x[1] < 0 else x, np.zeros(2), 1e-4
        )


def test_map_cannot_corrupt_the_base_point() -> None:
    def in_place(x: np.ndarray) -> np.ndarray:
        x *= 2.0
        return x

    x_star = np.array([1.0, 2.0])
    jac = jacobian_central_difference(in_place, x_star, 1e-3)
    np.testing.assert_allclose(jac, 2.0 * np.eye(2), atol=1e-9)
    np.testing.assert_array_equal(x_star, [1.0, 2.0])


# ------------------------------------------------------- gait sensitivity norm


def test_gait_sensitivity_norm_scalar_closed_form() -> None:
    a, b, c, d = 0.6, 0.3, 2.0, 0.1
    expected = math.sqrt(d**2 + (c * b) ** 2 / (1.0 - a**2))
    assert gait_sensitivity_norm([[a]], [b], [c], [[d]]) == pytest.approx(expected, rel=1e-12)


def test_gait_sensitivity_norm_equals_impulse_response_energy() -> None:
    A, _ = _matrix_with_eigenvalues()
    B = np.array([0.2, -0.1, 0.4, 0.05])
    C = np.array([[1.0, 0.0, 0.5, 0.0], [0.0, 2.0, 0.0, -1.0]])
    D = np.array([[0.3], [0.0]])
    # Simulate the unit impulse: g_0 = D, g_k = C A^(k-1) B for k >= 1.
    energy = float(np.sum(D**2))
    x = B.copy()
    for _ in range(2000):
        energy += float(np.sum((C @ x) ** 2))
        x = A @ x
    assert gait_sensitivity_norm(A, B, C, D) == pytest.approx(math.sqrt(energy), rel=1e-9)


def test_gait_sensitivity_norm_of_unstable_gait_is_infinite() -> None:
    assert gait_sensitivity_norm(np.diag([1.2, 0.1]), [1.0, 0.0], [1.0, 1.0]) == math.inf
    with pytest.raises(ConfigError, match="disturbance_input"):
        gait_sensitivity_norm(np.eye(2) * 0.5, [1.0, 0.0, 0.0], [1.0, 1.0])
