"""Tests of the checked name-to-id lookups (ca_biped.sim.names)."""

from __future__ import annotations

import mujoco
import pytest

from ca_biped import constants as C
from ca_biped.exceptions import ModelError
from ca_biped.sim.model import build_model
from ca_biped.sim.names import element_id, element_ids, element_names


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_model()


def test_every_name_the_package_uses_is_found(model: mujoco.MjModel) -> None:
    joints = element_ids(model, mujoco.mjtObj.mjOBJ_JOINT, C.JOINT_NAMES)
    assert [model.joint(j).name for j in joints] == list(C.JOINT_NAMES)
    assert model.geom(element_id(model, mujoco.mjtObj.mjOBJ_GEOM, C.FLOOR_GEOM)).name == "floor"


def test_a_missing_name_raises_and_lists_the_valid_ones(model: mujoco.MjModel) -> None:
    with pytest.raises(
        ModelError, match=r"unknown sensor 'left_grf'; sensors are: .*left_foot_grf"
    ):
        element_id(model, mujoco.mjtObj.mjOBJ_SENSOR, "left_grf")


def test_names_are_listed_in_id_order(model: mujoco.MjModel) -> None:
    names = element_names(model, mujoco.mjtObj.mjOBJ_ACTUATOR)
    assert names == C.ACTUATOR_NAMES
