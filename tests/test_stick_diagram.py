"""Tests of the stick diagram's forward kinematics (ca_biped.figures.stick_diagram): body
points of a logged qpos come from the one Simulation, and agree with its own readings."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ca_biped.exceptions import ModelError
from ca_biped.figures.stick_diagram import _Kinematics
from ca_biped.sim.simulation import Simulation


def test_pose_points_match_the_simulation_readings(biped_model: mujoco.MjModel) -> None:
    sim = Simulation(biped_model)
    kin = _Kinematics(sim)
    standing = sim.data.qpos.copy()
    rest = kin.pose(standing)
    thigh_m = [np.linalg.norm(rest.knee[k] - rest.hip) for k in (0, 1)]
    shank_m = [np.linalg.norm(rest.ankle[k] - rest.knee[k]) for k in (0, 1)]
    base_idx = list(sim.base_qpos_indices)
    joint_idx = [i for i in range(biped_model.nq) if i not in base_idx]
    rng = np.random.default_rng(0)
    for _ in range(5):
        qpos = standing.copy()
        qpos[base_idx] += rng.uniform(-0.2, 0.2, 3)
        qpos[joint_idx] += rng.uniform(-0.3, 0.3, len(joint_idx))
        pose = kin.pose(qpos)
        # The pose is of the qpos given, read back through the simulation's own API.
        np.testing.assert_array_equal(sim.data.qpos, qpos)
        np.testing.assert_allclose(np.stack(pose.ankle), sim.foot_positions(), atol=1e-12)
        base = sim.base_state()
        np.testing.assert_allclose(pose.hip, [base.x_m, base.z_m], atol=1e-12)
        # Segments keep their lengths whatever the angles: rigid-body kinematics.
        for k in (0, 1):
            assert np.linalg.norm(pose.knee[k] - pose.hip) == pytest.approx(thigh_m[k], abs=1e-9)
            assert np.linalg.norm(pose.ankle[k] - pose.knee[k]) == pytest.approx(
                shank_m[k], abs=1e-9
            )
        assert np.linalg.norm(pose.shoulder - pose.hip) > 0.3 > rest.head_radius > 0.0


def test_a_model_without_the_named_parts_is_a_model_error() -> None:
    xml = """
    <mujoco><worldbody><body name="box"><freejoint/><geom size="0.1"/></body></worldbody></mujoco>
    """
    with pytest.raises(ModelError):
        _Kinematics(Simulation(mujoco.MjModel.from_xml_string(xml)))
