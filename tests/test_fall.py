"""Tests of the one fall check (ca_biped.sim.fall)."""

from __future__ import annotations

import numpy as np
import pytest

from ca_biped.constants import FALL_HIP_HEIGHT_M, FALL_PITCH_RAD
from ca_biped.sim.fall import FallCheck
from ca_biped.sim.model import ModelVariant
from ca_biped.sim.simulation import Simulation


def test_a_standing_walker_is_up() -> None:
    sim = Simulation()
    check = FallCheck(sim)
    assert check() is None
    assert check.hip_height_m() > FALL_HIP_HEIGHT_M + 0.2


def test_low_hips_are_a_fall() -> None:
    sim = Simulation()
    sim.set_pose(np.zeros(6), base_z_m=FALL_HIP_HEIGHT_M - 0.05)
    down = FallCheck(sim)()
    assert down is not None and down.startswith("hip height")


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_pitched_trunk_is_a_fall_either_way(sign: float) -> None:
    sim = Simulation()
    # Held high, so that only the pitch rule can fire.
    sim.set_pose(np.zeros(6), base_z_m=1.0, base_pitch_rad=sign * (FALL_PITCH_RAD + 0.05))
    check = FallCheck(sim)
    assert check.hip_height_m() > FALL_HIP_HEIGHT_M
    down = check()
    assert down is not None and down.startswith("trunk pitch")


def test_only_feet_touch_the_floor_while_standing() -> None:
    """The third rule (a non-foot geom on the floor) scans MuJoCo's contacts; standing, the
    only contacts are the feet's spheres, so it stays quiet."""
    sim = Simulation()
    sim.forward()
    assert sim.data.ncon >= 2
    assert FallCheck(sim)() is None


def test_the_height_is_measured_from_a_tilted_floor() -> None:
    """On a slope the hips' height is taken above the floor below them, along the vertical."""
    flat = Simulation()
    tilted = Simulation.from_file(variant=ModelVariant(slope_deg=8.0))
    for sim in (flat, tilted):
        sim.set_pose(np.zeros(6), base_x_m=3.0)
    # set_pose rests the walker on its lowest foot point, so both stand as high above the
    # floor below them.
    assert FallCheck(tilted).hip_height_m() == pytest.approx(
        FallCheck(flat).hip_height_m(), abs=0.03
    )
