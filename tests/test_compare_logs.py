"""Tests of scripts/compare_logs.py, the behaviour check of refactorings."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import pytest

from ca_biped.run.rollout import RolloutOptions, run_rollout

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "compare_logs.py"


def _script() -> ModuleType:
    spec = importlib.util.spec_from_file_location("compare_logs", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_same_run_is_identical_and_another_is_not(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    paths = {}
    for name, slope in (("a", 0.0), ("b", 0.0), ("c", 1.0)):
        paths[name] = tmp_path / f"{name}.mcap"
        run_rollout(RolloutOptions(duration_s=1.5, slope_deg=slope, log_path=paths[name]))
    compare = _script().main
    assert compare([str(paths["a"]), str(paths["b"])]) == 0
    assert "DIFFERENT" not in capsys.readouterr().out
    assert compare([str(paths["a"]), str(paths["c"])]) == 1
    assert "/joint_states: " in capsys.readouterr().out
