"""The Poincare section's definition (ca_biped.studies.sections)."""

from __future__ import annotations

import numpy as np
import pytest

from ca_biped.ca.rules import Leg
from ca_biped.ca.scheduler import Transition
from ca_biped.sim.model import ModelVariant
from ca_biped.sim.simulation import Simulation
from ca_biped.studies.sections import (
    SECTION_LABELS,
    SECTION_UNITS,
    SectionCoordinates,
    is_left_heel_strike,
)


def _transition(leg: Leg, to_code: int, cause: str) -> Transition:
    return Transition(0.5, leg, 7 | (int(leg) << 3), to_code, cause, to_code, False)


@pytest.mark.parametrize(
    ("leg", "to_code", "cause", "expected"),
    [
        (Leg.LEFT, 0b0000, "event", True),  # the section
        (Leg.LEFT, 0b0000, "clock", False),  # a clock wrap into IC is no heel strike
        (Leg.LEFT, 0b0000, "rule", False),
        (Leg.RIGHT, 0b1000, "event", False),  # the right heel strike
        (Leg.LEFT, 0b0101, "event", False),  # a toe-off (into ISw)
    ],
)
def test_only_the_detected_left_heel_strike_is_the_section(
    leg: Leg, to_code: int, cause: str, expected: bool
) -> None:
    assert is_left_heel_strike(_transition(leg, to_code, cause)) is expected


def test_a_str_enum_cause_compares_like_its_value() -> None:
    import enum

    class Cause(str, enum.Enum):
        EVENT = "event"

    assert is_left_heel_strike(_transition(Leg.LEFT, 0, Cause.EVENT))  # type: ignore[arg-type]


def test_labels_and_units_match() -> None:
    assert len(SECTION_LABELS) == len(SECTION_UNITS) == 17


def test_section_coordinates_round_trip_on_a_slope() -> None:
    sim = Simulation.from_file(variant=ModelVariant(slope_deg=3.0))
    coords = SectionCoordinates(sim)
    x = coords.from_sim(sim)
    ix, iz, _ = sim.base_qpos_indices
    # root_z is measured from the slope line: moving along the slope leaves it unchanged.
    tan = np.tan(np.radians(sim.slope_deg))
    sim.data.qpos[ix] += 0.4
    sim.data.qpos[iz] += 0.4 * tan
    np.testing.assert_allclose(coords.from_sim(sim), x, atol=1e-12)
    y = x + 0.01
    coords.write(sim, y, base_x_m=1.0)
    assert sim.data.qpos[ix] == 1.0
    np.testing.assert_allclose(coords.from_sim(sim), y, atol=1e-12)
    np.testing.assert_allclose(sim.joint_angles(), y[2:8], atol=1e-12)
