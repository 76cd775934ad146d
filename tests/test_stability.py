"""Stability of the walking biped (ca_biped.studies.stability, ca_biped.cli.stability).

The generic Floquet machinery is validated on Garcia's simplest walker in test_floquet.py;
these tests run the same code path on the MuJoCo biped with the shipped default controller.
They check properties any walking default should have (a limit cycle the return map
settles on, multipliers inside the unit circle, +-4 deg slopes, a moderate push) and the
mechanics of the analysis (a deterministic map, identical results in parallel, errors).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from ca_biped.analysis.floquet import FixedPointResult
from ca_biped.control.config import load_controller_config
from ca_biped.exceptions import (
    ConfigError,
    ModelError,
    NotEnoughDataError,
    SectionNotReachedError,
)
from ca_biped.sim.model import ModelVariant
from ca_biped.studies.stability import (
    DEFAULT_PUSH_PHASES,
    SECTION_LABELS,
    FloquetEstimate,
    StrideMap,
    StrideOutcome,
    WalkerSpec,
    analyse_gait,
    empirical_floquet,
    evaluate_points,
    find_gait_fixed_point,
    gait_floquet,
    push_threshold,
    survives_push,
    sweep_slopes,
    walk_strides,
)

# Distance between successive section states at which the gait counts as settled on its
# limit cycle [m, rad, m/s, rad/s, mixed 2-norm]. A map that is smooth near its fixed point
# contracts to rounding level; 1e-6 is far below any visible stride-to-stride change.
LIMIT_CYCLE_TOL = 1e-6
# Return-map iterations allowed to get there (after 20 settling strides). With a largest
# multiplier of 0.7 the distance shrinks 1e5-fold in ~32 strides.
LIMIT_CYCLE_MAX_ITER = 60
# One perturbation size for the test's Jacobian (the command compares several).
TEST_EPS = 1e-4
STRIDES = 30
MODERATE_PUSH_N = 100.0  # forward, 0.2 s on the trunk: 20 N*s


@pytest.fixture(scope="module")
def stride_map() -> StrideMap:
    """The default walker on flat ground, settled for 20 strides."""
    return StrideMap(settle_strides=20)


@pytest.fixture(scope="module")
def settled(stride_map: StrideMap) -> FixedPointResult:
    return find_gait_fixed_point(stride_map, tol=LIMIT_CYCLE_TOL, max_iter=LIMIT_CYCLE_MAX_ITER)


# ------------------------------------------------------------------ the limit cycle


@pytest.mark.slow
def test_limit_cycle_converges(settled: FixedPointResult) -> None:
    history = settled.history
    assert settled.converged, (
        f"the distance between successive section states never fell below "
        f"{LIMIT_CYCLE_TOL} in {LIMIT_CYCLE_MAX_ITER} strides of the return map; smallest "
        f"{history.min():.3g}, last ten {np.round(history[-10:], 4).tolist()}"
    )
    assert history[-1] < LIMIT_CYCLE_TOL
    assert history[-1] < history[0]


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


def test_section_is_placed_after_the_touchdown(stride_map: StrideMap) -> None:
    tmpl = stride_map.template
    n = stride_map.controller.control_period_steps
    dt = stride_map.simulation.timestep_s
    # Detection is at the first tick whose force sample (one step old) shows contact,
    # so it comes 1 to n + 1 physics steps after the touchdown.
    assert 0.0 < tmpl.detection_delay_s <= (n + 1) * dt + 1e-12
    assert tmpl.section_state.shape == (len(SECTION_LABELS),)
    out = stride_map.evaluate(tmpl.section_state)
    assert out.interpolated
    period = stride_map.controller.config.period_s
    assert 0.5 * period < out.stride_time_s < 2.0 * period
    assert out.stride_length_m > 0.3  # it walks forward
    heel_strikes = [e for e in out.events if e[1] == 0 and e[2] == 0 and e[3] == "event"]
    assert len(heel_strikes) == 1  # exactly one left heel strike: the one that ends it


# ------------------------------------------------------------------ the map itself


def test_return_map_is_deterministic(stride_map: StrideMap) -> None:
    x = stride_map.template.section_state.copy()
    first = stride_map.evaluate(x)
    # Another stride in between leaves gains, contacts and the controller elsewhere.
    other = x.copy()
    other[SECTION_LABELS.index("root_vx")] += 0.05
    stride_map.evaluate(other)
    second = stride_map.evaluate(x)
    np.testing.assert_array_equal(first.section_state, second.section_state)
    assert first.events == second.events
    assert first.stride_time_s == second.stride_time_s


def test_parallel_evaluation_matches_serial(stride_map: StrideMap) -> None:
    x = stride_map.template.section_state
    points = [x, x + 1e-4, x - 1e-4]
    serial = evaluate_points(stride_map, points, workers=1)
    parallel = evaluate_points(stride_map, points, workers=2)
    for a, b in zip(serial, parallel, strict=True):
        assert isinstance(a, StrideOutcome) and isinstance(b, StrideOutcome)
        np.testing.assert_array_equal(a.section_state, b.section_state)
        assert a.events == b.events
    # The perturbations matter: not every point gives the same stride.
    assert not np.array_equal(serial[0].section_state, serial[1].section_state)


def test_a_fallen_stride_raises_and_gives_no_multipliers(stride_map: StrideMap) -> None:
    x = stride_map.template.section_state.copy()
    x[SECTION_LABELS.index("root_pitch_rate")] += 15.0  # a violent forward spin
    with pytest.raises(SectionNotReachedError, match="fell"):
        stride_map.evaluate(x)
    with pytest.raises(SectionNotReachedError):
        gait_floquet(stride_map, x, (TEST_EPS,), workers=1)


def test_a_section_never_reached_raises(stride_map: StrideMap) -> None:
    short = StrideMap(stride_map.spec, stride_map.template, max_stride_s=0.2)
    with pytest.raises(SectionNotReachedError, match="no left heel strike within"):
        short.evaluate(stride_map.template.section_state)


@pytest.mark.parametrize("eps", [0.0, -1e-4, float("nan"), float("inf")])
def test_bad_perturbation_sizes_raise_before_any_stride(stride_map: StrideMap, eps: float) -> None:
    with pytest.raises(ConfigError, match="perturbation sizes"):
        gait_floquet(stride_map, stride_map.template.section_state, (1e-4, eps))
    with pytest.raises(ConfigError, match="perturbation sizes"):
        analyse_gait(eps_values=(eps,))  # raises before building a walker
    with pytest.raises(ConfigError):
        gait_floquet(stride_map, stride_map.template.section_state, ())


def test_bad_section_states_and_workers_raise(stride_map: StrideMap) -> None:
    with pytest.raises(ConfigError, match="17 finite numbers"):
        stride_map.evaluate(np.zeros(16))
    with pytest.raises(ConfigError, match="17 finite numbers"):
        stride_map.evaluate(np.full(17, np.nan))
    with pytest.raises(ConfigError, match="workers"):
        evaluate_points(stride_map, [stride_map.template.section_state], workers=0)


def test_slope_outside_the_model_range_is_an_error_or_an_outcome() -> None:
    with pytest.raises(ModelError, match="out of range"):
        WalkerSpec.on_slope(25.0)
    (result,) = sweep_slopes([25.0], floquet=False)
    assert result.walk is None and result.stability is None
    assert result.error is not None and "out of range" in result.error


def test_push_arguments_are_checked() -> None:
    with pytest.raises(ConfigError, match="phase"):
        push_threshold(phase=1.0)
    with pytest.raises(ConfigError, match="direction"):
        push_threshold(direction=0)
    with pytest.raises(ConfigError, match="max_force_n"):
        push_threshold(max_force_n=-5.0)
    with pytest.raises(ValueError, match="force_n"):
        survives_push(force_n=1e5, phases=[0.0])


# ------------------------------------------------------------------ least squares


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


# ------------------------------------------------------------------ walking targets


@pytest.mark.slow
@pytest.mark.parametrize("slope_deg", [-4.0, 4.0])
def test_four_degree_slopes_are_walked_for_30_strides(slope_deg: float) -> None:
    walk = walk_strides(WalkerSpec(ModelVariant(slope_deg=slope_deg)), STRIDES)
    assert walk.walked, f"{slope_deg:+g} deg: {walk.strides} strides, then {walk.reason}"
    assert walk.strides == STRIDES
    assert walk.speed_mps > 0.3


def test_without_its_slope_gains_the_walker_falls_uphill() -> None:
    # The slope adaptation is what walks the slope above: zeroed, it falls within strides.
    cfg = load_controller_config()
    flat = cfg.replace(**{f: 0.0 for f in cfg.to_dict() if f.startswith("slope_")})
    walk = walk_strides(WalkerSpec(ModelVariant(slope_deg=4.0), flat), STRIDES)
    assert not walk.walked and walk.strides < 5, walk.reason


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


# ------------------------------------------------------------------ the command


def test_command_writes_results_and_figures(tmp_path: Path) -> None:
    from ca_biped.cli.stability import RESULTS_FILE, add_parser, run

    parser = argparse.ArgumentParser(prog="ca-biped")
    add_parser(parser.add_subparsers(dest="command"))
    out = tmp_path / "stab"
    args = parser.parse_args(
        [
            "stability",
            "--out",
            str(out),
            "--workers",
            "2",
            "--eps",
            "1e-4",
            "--settle-strides",
            "3",
            "--max-iter",
            "3",
            "--strides",
            "6",
            "--slopes",
            "0",
            "--no-pushes",
            "--no-robustness",
        ]
    )
    assert run(args) == 0
    results = json.loads((out / RESULTS_FILE).read_text())
    assert results["section_labels"] == list(SECTION_LABELS)
    flat = results["flat"]
    assert len(flat["central"]) == 1 and flat["central"][0]["eps"] == 1e-4
    assert len(flat["central"][0]["multipliers"]) == len(SECTION_LABELS)
    assert len(flat["fixed_point"]["history"]) == 3
    assert results["slopes"][0]["slope_deg"] == 0.0
    for name in ("limit_cycles.png", "multipliers.png", "convergence.png"):
        assert (out / name).stat().st_size > 1000


def test_command_rejects_bad_options(tmp_path: Path) -> None:
    from ca_biped.cli.stability import add_arguments, run

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    with pytest.raises(ConfigError, match="--eps"):
        run(parser.parse_args(["--out", str(tmp_path), "--eps", "0"]))
    with pytest.raises(ConfigError, match="--workers"):
        run(parser.parse_args(["--out", str(tmp_path), "--workers", "0"]))
