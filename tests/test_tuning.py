"""The tuning objectives and the search around them (``ca-biped tune``)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import pytest

from ca_biped.cli import tune as tuning_cli
from ca_biped.control.config import load_controller_config
from ca_biped.exceptions import ModelError
from ca_biped.studies.tuning import (
    SLOPE_BOUNDS,
    TUNED_BOUNDS,
    bounds_around,
    evaluate_slopes,
    evaluate_walk,
    tune_controller,
)


def test_a_walk_scores_below_any_fall() -> None:
    cfg = load_controller_config()
    walking = evaluate_walk(cfg, duration_s=8.0)
    assert not walking.fell and walking.metrics is not None
    assert 0.0 < walking.cost < 1000.0
    # No trunk control: it falls, and a fall costs more than any walk.
    falling = evaluate_walk(cfg.replace(kp_trunk=0.0, kd_trunk=0.0), duration_s=8.0)
    assert falling.fell and falling.metrics is None
    assert 1000.0 <= falling.cost <= 1100.0
    assert falling.time_s < 8.0


def test_slope_objective_counts_missing_strides() -> None:
    cfg = load_controller_config()
    level = evaluate_slopes(cfg, [0.0], strides=6)
    assert level.strides == (6,)
    assert level.cost == pytest.approx(abs(level.speeds_mps[0] - 1.2))
    # No trunk control falls within a stride or two: 10 per stride missing plus 5.
    falling = evaluate_slopes(cfg.replace(kp_trunk=0.0, kd_trunk=0.0), [0.0], strides=6)
    assert falling.strides[0] < 6
    assert falling.cost == pytest.approx(10.0 * (6 - falling.strides[0]) + 5.0)


def test_slope_objective_rejects_a_slope_outside_the_model_range() -> None:
    with pytest.raises(ModelError):
        evaluate_slopes(load_controller_config(), [80.0], strides=4)


def test_slope_terms_are_searched_and_do_nothing_on_level_ground() -> None:
    assert set(SLOPE_BOUNDS) - {"initial_speed_mps"} == {
        n for n in SLOPE_BOUNDS if n.startswith("slope_")
    }
    assert not set(SLOPE_BOUNDS) & set(TUNED_BOUNDS)
    cfg = load_controller_config()
    zeroed = cfg.replace(**{n: 0.0 for n in SLOPE_BOUNDS if n.startswith("slope_")})
    a = evaluate_walk(cfg, duration_s=6.0)
    b = evaluate_walk(zeroed, duration_s=6.0)
    # The level-ground slope estimate is zero (to rounding), so the walks agree.
    assert a.cost == pytest.approx(b.cost, rel=1e-9)
    assert a.distance_m == pytest.approx(b.distance_m, rel=1e-9)


def test_bounds_around_clip_to_the_ranges() -> None:
    cfg = load_controller_config()
    bounds = bounds_around(cfg, span=0.2)
    assert set(bounds) == set(TUNED_BOUNDS)
    for name, (lo, hi) in bounds.items():
        full_lo, full_hi = TUNED_BOUNDS[name]
        assert full_lo <= lo < hi <= full_hi
    with pytest.raises(ValueError, match="span"):
        bounds_around(cfg, span=0.0)


def test_a_short_search_returns_a_config_no_worse_than_its_start() -> None:
    cfg = load_controller_config()
    names = ("c_v", "swing_hip_offset_rad")
    bounds = {n: b for n, b in bounds_around(cfg, 0.05).items() if n in names}
    start = evaluate_walk(cfg, duration_s=4.0, robustness=False).cost
    seen: list[int] = []
    best, score = tune_controller(
        cfg,
        duration_s=4.0,
        max_iterations=1,
        population=2,
        bounds=bounds,
        robustness=False,
        callback=lambda g, c, _: seen.append(g),
    )
    assert seen == [1]
    assert math.isfinite(score.cost) and score.cost <= start + 1e-9
    for n in names:
        assert bounds[n][0] <= getattr(best, n) <= bounds[n][1]


def test_slope_search_validates_its_inputs() -> None:
    cfg = load_controller_config()
    with pytest.raises(ValueError, match="at least one slope"):
        tune_controller(cfg, slopes_deg=[])
    with pytest.raises(ValueError, match="strides"):
        tune_controller(cfg, slopes_deg=[0.0], strides=2)


def _tune_args(tmp_path: Path, *extra: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    tuning_cli.add_arguments(parser)
    return parser.parse_args(["--out", str(tmp_path / "out.json"), *extra])


def test_tune_command_refuses_to_overwrite_and_bad_strides(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "out.json").write_text("{}")
    assert tuning_cli.run(_tune_args(tmp_path)) == 2
    assert "exists" in capsys.readouterr().err
    with pytest.raises(SystemExit) as refused:  # refused by the parser, before any work
        _tune_args(tmp_path, "--force", "--slopes", "0", "--strides", "2")
    assert refused.value.code == 2
    assert "argument --strides: 2 is out of range; valid: >= 4" in capsys.readouterr().err
    assert tuning_cli.run(_tune_args(tmp_path, "--force", "--workers", "0")) == 2
    assert "--workers = 0 is out of range" in capsys.readouterr().err


def test_tune_command_writes_config_and_provenance(tmp_path: Path) -> None:
    args = _tune_args(
        tmp_path,
        "--slopes",
        "0",
        "--strides",
        "4",
        "--generations",
        "1",
        "--population",
        "1",
        "--workers",
        "1",
    )
    assert tuning_cli.run(args) == 0
    payload = json.loads((tmp_path / "out.json").read_text())
    options = payload["tuning"]["options"]
    assert options["slopes_deg"] == [0.0] and options["strides"] == 4
    assert payload["tuning"]["cost"] <= payload["tuning"]["base_cost"] + 1e-9
    # The written config loads back.
    load_controller_config(tmp_path / "out.json")


def test_push_score_adds_a_fixed_cost_per_push_not_recovered() -> None:
    from ca_biped.studies.pushes import DEFAULT_PUSH_PHASES, survives_push
    from ca_biped.studies.tuning import (
        _PUSH_RECOVERY_STRIDES,
        _PUSH_SETTLE_STRIDES,
        PUSH_FALL_COST,
        PUSH_TUNING_FORCE_N,
        _push_failures,
    )
    from ca_biped.studies.walker import WalkerSpec

    cfg = load_controller_config()
    failures = _push_failures(cfg)
    # Counted independently: every push trial of the score, one by one.
    expected = 0
    for force in (PUSH_TUNING_FORCE_N, -PUSH_TUNING_FORCE_N):
        for phase in DEFAULT_PUSH_PHASES:
            (ok,) = survives_push(
                WalkerSpec(controller=cfg),
                force,
                [phase],
                settle_strides=_PUSH_SETTLE_STRIDES,
                recovery_strides=_PUSH_RECOVERY_STRIDES,
            )
            expected += not ok
    assert failures == expected
    trials = 2 * len(DEFAULT_PUSH_PHASES)
    assert failures < trials  # the shipped walker recovers from some of them
    # Without trunk control it cannot even settle before the pushes: every push fails.
    assert _push_failures(cfg.replace(kp_trunk=0.0, kd_trunk=0.0)) == trials
    plain = evaluate_walk(cfg, duration_s=8.0)
    pushed = evaluate_walk(cfg, duration_s=8.0, pushes=True)
    assert plain.metrics is not None  # pushes are scored only for a measurable walk
    assert pushed.cost == pytest.approx(plain.cost + PUSH_FALL_COST * failures)


def test_a_parallel_search_matches_the_serial_one() -> None:
    # differential_evolution gets the map of a pool from ca_biped.studies.parallel; the
    # deferred update makes the result independent of the number of workers.
    cfg = load_controller_config()
    names = ("c_v",)
    bounds = {n: b for n, b in bounds_around(cfg, 0.05).items() if n in names}
    runs = [
        tune_controller(
            cfg,
            duration_s=2.0,
            max_iterations=1,
            population=2,
            bounds=bounds,
            robustness=False,
            workers=workers,
        )
        for workers in (2, 3)
    ]
    assert runs[0][0] == runs[1][0]
    assert runs[0][1].cost == runs[1][1].cost
