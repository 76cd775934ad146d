"""Tests of ca_biped.studies.training_set: the rollout plan and running it.

The rollouts themselves run in tests/test_classify.py (its module fixture calls
``ca-biped dataset``); here only what needs no walk.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from ca_biped.exceptions import CaBipedError, ConfigError
from ca_biped.studies.training_set import MANIFEST_NAME, make_training_set, plan_training_set


def test_plan_spreads_slopes_and_pushes(tmp_path: Path) -> None:
    plan = plan_training_set(tmp_path, 12, duration_s=20.0, seed=3)
    slopes = np.array([o.slope_deg for o in plan])
    # One slope per stratum of [-4, 4]: all distinct and covering the range.
    strata = np.floor((slopes + 4.0) / (8.0 / 12)).astype(int)
    assert sorted(strata.tolist()) == list(range(12))
    pushes = [o.push for o in plan if o.push is not None]
    assert len(pushes) == 6
    for push in pushes:
        assert 50.0 <= abs(push.force_n) <= 100.0
        assert 5.0 <= push.start_s <= 15.0 and push.duration_s == 0.2
    assert len({o.log_path for o in plan}) == 12
    assert [o.seed for o in plan] == list(range(3, 15))
    again = plan_training_set(tmp_path, 12, duration_s=20.0, seed=3)
    assert [o.to_dict() for o in again] == [o.to_dict() for o in plan]
    other = plan_training_set(tmp_path, 12, duration_s=20.0, seed=4)
    assert [o.slope_deg for o in other] != slopes.tolist()
    with pytest.raises(ConfigError, match="count"):
        plan_training_set(tmp_path, 0)
    with pytest.raises(ConfigError, match="speed class 'Jogging'"):
        plan_training_set(tmp_path, 2, speed_classes=("Jogging",))


@pytest.mark.parametrize("workers", [1, 2])
def test_every_failed_rollout_is_named_and_the_manifest_is_written(
    tmp_path: Path, workers: int
) -> None:
    broken = tmp_path / "broken_config.json"
    broken.write_text("{ not JSON")  # exists, so the plan is valid; fails when a rollout loads it
    plan = [
        dataclasses.replace(o, controller_config=broken)
        for o in plan_training_set(tmp_path / "logs", 2, duration_s=1.0)
    ]
    with pytest.raises(CaBipedError, match=r"2 rollout\(s\) failed") as caught:
        make_training_set(plan, workers=workers)
    for options in plan:
        assert str(options.log_path) in str(caught.value)
    manifest = json.loads((tmp_path / "logs" / MANIFEST_NAME).read_text())
    assert manifest["rollouts"] == [] and len(manifest["failed"]) == 2


def test_bad_runs_are_refused_before_any_rollout(tmp_path: Path) -> None:
    plan = plan_training_set(tmp_path, 2, duration_s=1.0)
    with pytest.raises(ConfigError, match="workers = 0 is out of range"):
        make_training_set(plan, workers=0)
    with pytest.raises(ConfigError, match="plan is empty"):
        make_training_set([], workers=1)
    assert plan[1].log_path is not None
    plan[1].log_path.write_bytes(b"")
    with pytest.raises(FileExistsError, match="already exists"):
        make_training_set(plan, workers=1)
    assert not (tmp_path / MANIFEST_NAME).exists()  # nothing ran
