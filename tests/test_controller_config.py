"""The controller config: validation names the field, JSON round trip, shipped default."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from ca_biped.control.config import (
    ControllerConfig,
    load_controller_config,
    save_controller_config,
)
from ca_biped.exceptions import ConfigError


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("kp_trunk", -1.0),
        ("kd_swing_knee", -0.5),
        ("period_s", 0.0),
        ("period_s", -1.1),
        ("period_s", math.nan),
        ("target_speed_mps", math.inf),
        ("c_v", math.nan),
        ("speed_class", "Brisk"),
        ("control_period_steps", 0),
        ("control_period_steps", 2.5),
        ("heel_strike_min_cycle", 1.2),
        ("initial_speed_mps", math.nan),
    ],
)
def test_invalid_fields_name_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        ControllerConfig(**{field: value})  # type: ignore[arg-type]


def test_round_trip(tmp_path: Path) -> None:
    cfg = ControllerConfig(kp_trunk=1234.5, speed_class="Fast", initial_speed_mps=0.9)
    path = save_controller_config(cfg, tmp_path / "c.json", {"note": "test"})
    assert load_controller_config(path) == cfg


def test_unknown_field_lists_valid(tmp_path: Path) -> None:
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"kp_trunkk": 1.0}))
    with pytest.raises(ConfigError, match="kp_trunkk"):
        load_controller_config(path)


def test_bad_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_controller_config(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ConfigError, match="not valid JSON"):
        load_controller_config(bad)


def test_shipped_default_loads() -> None:
    cfg = load_controller_config()
    assert isinstance(cfg, ControllerConfig)
    assert cfg.speed_class == "Free"


def test_pushoff_gains_default_to_stance_gains() -> None:
    cfg = ControllerConfig(kp_stance_ankle=321.0, kd_stance_ankle=12.0)
    assert cfg.pushoff_ankle_gains == (321.0, 12.0)
    cfg = cfg.replace(kp_pushoff_ankle=500.0, kd_pushoff_ankle=30.0)
    assert cfg.pushoff_ankle_gains == (500.0, 30.0)
    with pytest.raises(ValueError, match="kp_pushoff_ankle"):
        ControllerConfig(kp_pushoff_ankle=-1.0)
