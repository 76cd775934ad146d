"""What a seed draws (issue 14, finding 8): the initial-state perturbation and the noise."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ca_biped.cli.main import main
from ca_biped.control import noise
from ca_biped.control.config import load_controller_config
from ca_biped.control.noise import Perturbation
from ca_biped.control.walking import CAWalkingController
from ca_biped.exceptions import ConfigError
from ca_biped.run.recorder import record_walk
from ca_biped.run.rollout import RolloutOptions, run_rollout
from ca_biped.sim.simulation import Simulation

_WALK_S = 2.0  # a first stride and a half: long enough for trajectories to part


def _walk(perturbation: Perturbation, seed: int) -> np.ndarray:
    sim = Simulation()
    ctrl = CAWalkingController(load_controller_config(), perturbation)
    rec = record_walk(sim, ctrl, _WALK_S, rng=np.random.default_rng(seed))
    assert not rec.fell, rec.reason
    return rec.joint_angles_rad


def _start(perturbation: Perturbation, seed: int) -> tuple[np.ndarray, np.ndarray]:
    sim = Simulation()
    CAWalkingController(load_controller_config(), perturbation).reset(
        sim, np.random.default_rng(seed)
    )
    return sim.joint_angles(), sim.get_state()


@pytest.mark.parametrize(
    "perturbation",
    [Perturbation(initial_scale=1.0), Perturbation(noise_scale=1.0)],
    ids=["initial", "noise"],
)
def test_two_seeds_give_different_walks_and_one_seed_the_same(
    perturbation: Perturbation,
) -> None:
    # Before: reset discarded its generator, and seeds 11 and 12345 walked identically.
    a = _walk(perturbation, 11)
    b = _walk(perturbation, 12345)
    assert np.max(np.abs(a - b)) > 1e-3  # rad
    np.testing.assert_array_equal(_walk(perturbation, 11), a)


def test_without_perturbation_the_seed_changes_nothing() -> None:
    np.testing.assert_array_equal(_start(Perturbation(), 1)[1], _start(Perturbation(), 2)[1])


def test_initial_offsets_stay_within_their_nominal_sizes() -> None:
    reference, _ = _start(Perturbation(), 0)
    lean_max = noise.INITIAL_TRUNK_PITCH_RAD
    for seed in range(20):
        angles, _ = _start(Perturbation(initial_scale=1.0), seed)
        offset = angles - reference
        # The hips also carry the trunk lean (the thighs keep their angle to the world).
        limit = np.full(6, noise.INITIAL_JOINT_ANGLE_RAD)
        limit[[0, 3]] += lean_max
        assert np.all(np.abs(offset) <= limit + 1e-12), (seed, offset)
    halved, _ = _start(Perturbation(initial_scale=0.5), 3)
    full, _ = _start(Perturbation(initial_scale=1.0), 3)
    np.testing.assert_allclose(halved - reference, 0.5 * (full - reference), atol=1e-12)


def test_a_restored_snapshot_replays_the_same_noise() -> None:
    sim = Simulation()
    ctrl = CAWalkingController(load_controller_config(), Perturbation(noise_scale=1.0))
    ctrl.reset(sim, np.random.default_rng(5))
    period = ctrl.control_period_steps

    def walk(ticks: int) -> np.ndarray:
        for _ in range(ticks):
            sim.step(period)
            ctrl.update(sim)
        return sim.get_state()

    walk(100)
    state, snap, gains = sim.get_state(), ctrl.snapshot(), sim.model.actuator_biasprm.copy()
    first = walk(100)
    sim.model.actuator_biasprm[:] = gains
    sim.set_state(state)
    ctrl.restore(snap)
    np.testing.assert_array_equal(walk(100), first)


def test_a_noisy_log_is_byte_identical_for_one_seed(tmp_path: Path) -> None:
    def log(seed: int, name: str) -> bytes:
        options = RolloutOptions(
            duration_s=1.0,
            seed=seed,
            init_noise=1.0,
            noise=1.0,
            log_path=tmp_path / name,
        )
        result = run_rollout(options)
        assert result.log_path is not None
        return result.log_path.read_bytes()

    first = log(7, "a.mcap")
    assert log(7, "b.mcap") == first
    assert log(8, "c.mcap") != first


@pytest.mark.parametrize(
    ("changes", "name"),
    [
        ({"initial_scale": -0.1}, "initial_scale"),
        ({"initial_scale": float("nan")}, "initial_scale"),
        ({"noise_scale": 11.0}, "noise_scale"),
        ({"noise_scale": True}, "noise_scale"),
    ],
)
def test_bad_scales_are_refused(changes: dict[str, object], name: str) -> None:
    with pytest.raises(ConfigError, match=name):
        Perturbation(**changes)  # type: ignore[arg-type]
    options = {"initial_scale": "init_noise", "noise_scale": "noise"}[name]
    with pytest.raises(ConfigError, match=options):
        RolloutOptions(**{options: next(iter(changes.values()))})  # type: ignore[arg-type]


@pytest.mark.parametrize("option", ["--init-noise", "--noise"])
@pytest.mark.parametrize("value", ["-1", "nan", "11"])
def test_the_cli_refuses_bad_scales(
    option: str, value: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["rollout", option, value, "--no-log"]) == 2
    err = capsys.readouterr().err
    assert f"argument {option}" in err and "0 to 10 x the nominal sizes" in err, err
    assert "Traceback" not in err


def test_the_cli_says_when_a_seed_changes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["rollout", "--duration", "0.1", "--out", str(tmp_path / "a.mcap"), "--seed", "3"]
    assert main(argv) == 0
    assert "--seed 3 changes nothing without --init-noise or --noise" in capsys.readouterr().err
    assert main([*argv[:-2], "--seed", "3", "--init-noise", "1", "--force"]) == 0
    assert "changes nothing" not in capsys.readouterr().err


def test_a_logs_controller_attachment_reloads_as_its_config(tmp_path: Path) -> None:
    from ca_biped.logs.reader import read_attachment

    config = tmp_path / "soft.json"
    config.write_text('{"kp_trunk": 950.0}')
    result = run_rollout(
        RolloutOptions(duration_s=0.1, controller_config=config, log_path=tmp_path / "a.mcap")
    )
    assert result.log_path is not None
    again = tmp_path / "again.json"
    again.write_bytes(read_attachment(result.log_path, "controller_config.json"))
    assert load_controller_config(again) == load_controller_config(config)
    assert load_controller_config(again).kp_trunk == 950.0


def test_a_training_set_plan_passes_its_noise_to_every_rollout(tmp_path: Path) -> None:
    from ca_biped.studies.training_set import plan_training_set

    plan = plan_training_set(tmp_path, 3, init_noise=0.5, noise=2.0)
    assert [(o.init_noise, o.noise) for o in plan] == [(0.5, 2.0)] * 3
    assert len({o.seed for o in plan}) == 3
