"""The controller config: validation names the field, JSON round trip, shipped default."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from ca_biped.control.config import (
    FIELD_RANGES,
    ControllerConfig,
    default_controller_config,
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


# ---------------------------------------------------------------- issue 14, finding 5
def test_an_empty_file_is_the_shipped_default(tmp_path: Path) -> None:
    # Before: {} was completed from the untuned class defaults (falls at 0.64 s).
    path = tmp_path / "empty.json"
    path.write_text("{}")
    assert load_controller_config(path) == default_controller_config()
    assert load_controller_config(path) != ControllerConfig()


def test_a_partial_file_overlays_the_shipped_default(tmp_path: Path) -> None:
    path = tmp_path / "partial.json"
    path.write_text(json.dumps({"kp_trunk": 900.0, "speed_class": "Fast"}))
    cfg = load_controller_config(path)
    assert cfg == default_controller_config().replace(kp_trunk=900.0, speed_class="Fast")
    # A tuning output's "controller" member is read the same way.
    path.write_text(json.dumps({"controller": {"c_v": 0.4}, "tuning": {"seed": 1}}))
    assert load_controller_config(path) == default_controller_config().replace(c_v=0.4)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("kp_trunk", 1e308),
        ("kd_trunk", 5e3),
        ("period_s", 10.0),
        ("target_speed_mps", 40.0),
        ("c_d", -1.0),
        ("c_v", 100.0),
        ("swing_hip_offset_rad", 3.0),
        ("slope_speed_gain", 1e6),
        ("initial_speed_mps", -0.5),
        ("kp_pushoff_ankle", 1e9),
        ("heel_strike_min_cycle", 1.0),
        ("toe_off_ticks", 2.5),
    ],
)
def test_absurd_values_are_refused_with_their_range(
    tmp_path: Path, field: str, value: object
) -> None:
    low, high, unit = FIELD_RANGES[field]
    path = tmp_path / "absurd.json"
    path.write_text(json.dumps({field: value}))
    with pytest.raises(ConfigError, match=field) as caught:
        load_controller_config(path)
    message = str(caught.value)
    assert str(path) in message
    assert f"{low:g} to {high:g}" in message and unit in message


def test_every_numeric_field_has_a_range_holding_the_shipped_default() -> None:
    cfg = default_controller_config()
    numeric = [n for n in ControllerConfig.field_names() if n != "speed_class"]
    assert sorted(FIELD_RANGES) == sorted(numeric)
    for name, (low, high, _unit) in FIELD_RANGES.items():
        value = getattr(cfg, name)
        assert value is None or low <= value <= high, name


def test_from_dict_names_the_missing_fields() -> None:
    values = default_controller_config().to_dict()
    del values["kp_trunk"], values["c_d"]
    with pytest.raises(ConfigError, match=r"\['kp_trunk', 'c_d'\]"):
        ControllerConfig.from_dict(values)


def test_replace_refuses_unknown_fields() -> None:
    with pytest.raises(ConfigError, match="kp_trunkk"):
        default_controller_config().replace(kp_trunkk=1.0)


def test_the_tuning_searches_inside_the_valid_ranges() -> None:
    from ca_biped.studies.tuning import SLOPE_BOUNDS, TUNED_BOUNDS

    for name, (lo, hi) in {**TUNED_BOUNDS, **SLOPE_BOUNDS}.items():
        low, high, _unit = FIELD_RANGES[name]
        assert low <= lo < hi <= high, name
