"""Slope and body-variant sweeps (ca_biped.studies.sweeps)."""

from __future__ import annotations

import pytest

from ca_biped.exceptions import ConfigError, ModelError
from ca_biped.studies.sweeps import parameter_variants, sweep_slopes
from ca_biped.studies.walker import WalkerSpec


def test_slope_outside_the_model_range_is_an_error_or_an_outcome() -> None:
    with pytest.raises(ModelError, match="out of range"):
        WalkerSpec.on_slope(25.0)
    (result,) = sweep_slopes([25.0], floquet=False)
    assert result.walk is None and result.stability is None
    assert result.error is not None and "out of range" in result.error


def test_a_sweep_keeps_the_order_of_its_slopes_in_parallel() -> None:
    lines: list[str] = []
    results = sweep_slopes(
        [0.0, 25.0, 2.0], strides=3, floquet=False, workers=2, progress=lines.append
    )
    assert [r.slope_deg for r in results] == [0.0, 25.0, 2.0]
    assert results[1].walk is None
    for r in (results[0], results[2]):
        assert r.walk is not None and r.walk.walked and r.walk.strides == 3, r
    assert len(lines) == 2 and all(line.startswith(("1/2 ", "2/2 ")) for line in lines)


def test_parameter_variants_scale_each_segment_both_ways() -> None:
    variants = dict(parameter_variants(0.2))
    assert variants["mass hat +20%"].mass_scale == {"hat": 1.2}
    assert variants["length thigh -20%"].length_scale == {"thigh": 0.8}
    with pytest.raises(ConfigError, match="delta"):
        parameter_variants(0.0)
