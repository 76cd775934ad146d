"""Walking N strides from the initial state (ca_biped.studies.walks)."""

from __future__ import annotations

import numpy as np
import pytest

from ca_biped.control.config import load_controller_config
from ca_biped.exceptions import ConfigError
from ca_biped.sim.model import ModelVariant
from ca_biped.studies.sections import SECTION_LABELS
from ca_biped.studies.walker import WalkerSpec
from ca_biped.studies.walks import walk_strides

STRIDES = 30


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


def test_a_walk_stops_at_its_last_stride_and_records_each_section() -> None:
    walk = walk_strides(strides=6, keep_strides=2)
    assert walk.walked and walk.strides == 6 and walk.reason == "completed"
    assert walk.section_states.shape == (6, len(SECTION_LABELS))
    assert np.all(np.isfinite(walk.section_states))
    # The walk ends at the sixth heel strike: about six controller periods in.
    period = load_controller_config().period_s
    assert 5.0 * period < walk.duration_s < 7.5 * period
    assert len(walk.hip_angle_rad) == len(walk.hip_rate_radps) > 0


def test_bad_stride_counts_raise() -> None:
    with pytest.raises(ConfigError, match="strides"):
        walk_strides(strides=0)
    with pytest.raises(ConfigError, match="keep_strides"):
        walk_strides(strides=3, keep_strides=0)
