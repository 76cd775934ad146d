"""The simulation core: state access, determinism, slope, push, divergence and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ca_biped.control.interface import PoseHoldController
from ca_biped.exceptions import SimulationDivergedError
from ca_biped.sim.simulation import Push, Simulation


def _stand(sim: Simulation, seconds: float, push: Push | None = None) -> None:
    controller = PoseHoldController()
    controller.reset(sim, np.random.default_rng(0))
    sim.set_push(push)
    for _ in range(round(seconds / (sim.timestep_s * controller.control_period_steps))):
        controller.update(sim)
        sim.step(controller.control_period_steps)


def test_standing_is_supported_by_both_feet() -> None:
    sim = Simulation()
    _stand(sim, 1.0)
    contacts = sim.foot_contacts()
    assert np.all(contacts.in_contact)
    # The feet carry the body weight, split roughly evenly [N].
    assert contacts.normal_n.sum() == pytest.approx(sim.total_mass_kg * 9.81, rel=0.02)
    assert sim.base_state().z_m > 0.9


def test_same_inputs_give_bit_identical_states() -> None:
    states = []
    for _ in range(2):
        sim = Simulation()
        _stand(sim, 0.5, Push(80.0, 0.1, 0.2))
        states.append(sim.get_state())
    assert np.array_equal(states[0], states[1])


def test_state_restore_reproduces_the_future() -> None:
    sim = Simulation()
    _stand(sim, 0.2)
    saved = sim.get_state()
    sim.step(300)
    first = sim.get_state()
    sim.set_state(saved)
    sim.step(300)
    assert np.array_equal(first, sim.get_state())


def test_bad_state_shape() -> None:
    with pytest.raises(ValueError, match="shape"):
        Simulation().set_state(np.zeros(3))


@pytest.mark.parametrize("slope_deg", [-8.0, 4.0, 12.5])
def test_slope_tilts_the_ground_normal(slope_deg: float) -> None:
    sim = Simulation.from_file(slope_deg=slope_deg)
    normal = sim.floor_normal()
    angle = math.degrees(math.acos(normal[2]))
    assert angle == pytest.approx(abs(slope_deg), abs=1e-9)
    # Uphill (positive) slopes lean the normal back, against the walking direction (+x).
    assert np.sign(-normal[0]) == np.sign(slope_deg)
    # Read back from the normal through atan2, so exact only to rounding (12.5 -> 12.4999...).
    assert sim.slope_deg == pytest.approx(slope_deg, abs=1e-9)


def test_sloped_floor_supports_the_standing_walker() -> None:
    sim = Simulation.from_file(slope_deg=4.0)
    sim.set_pose(np.zeros(6))
    sim.forward()
    # Placed with its lowest sphere on the tilted plane: rests ~1 mm deep, no flight.
    assert sim.data.ncon >= 1
    depth = sim.data.contact.dist[: sim.data.ncon]
    assert np.all((depth > -2e-3) & (depth < 0.0))


def test_touching_sphere_centres_of_a_standing_walker() -> None:
    sim = Simulation()
    _stand(sim, 1.0)
    left, right = sim.touching_sphere_centres()
    assert left is not None and right is not None
    radius = float(sim.model.geom_size[sim.model.geom("left_heel").id, 0])
    # Heel centres (the heel is reported when both spheres of a foot touch), raised by the
    # millimetre or so the soft contact lets them sink: one radius above the floor.
    for centre, name in ((left, "left_heel"), (right, "right_heel")):
        assert centre[0] == pytest.approx(float(sim.data.geom(name).xpos[0]))
        assert float(sim.data.geom(name).xpos[2]) < radius - 1e-4  # it does sink
        assert centre[1] == pytest.approx(radius, abs=1e-9)
    # In the air, no foot touches.
    sim.set_pose(np.zeros(6), base_z_m=2.0)
    assert sim.touching_sphere_centres() == (None, None)


def test_push_changes_momentum_by_impulse() -> None:
    """A push on the airborne walker changes the whole body's momentum by F * T.

    In the air, the push is the only horizontal external force, so the change of the
    system's horizontal momentum must equal the impulse (the joints pass part of it from
    the trunk to the legs, so the whole body is the honest control volume).
    """
    sim = Simulation()
    sim.set_pose(np.zeros(6), base_z_m=3.0)
    push = Push(force_n=150.0, start_s=0.05, duration_s=0.2)
    sim.set_push(push)
    sim.forward()
    p0 = sim.linear_momentum()[0]
    sim.step(round(0.4 / sim.timestep_s))
    assert sim.data.ncon == 0
    sim.forward()
    dp = sim.linear_momentum()[0] - p0
    assert dp == pytest.approx(push.impulse_ns, rel=0.02)


def test_push_moves_a_standing_walker_forward() -> None:
    base = Simulation()
    _stand(base, 0.6)
    pushed = Simulation()
    _stand(pushed, 0.6, Push(120.0, 0.1, 0.2))
    assert pushed.base_state().vx_mps > base.base_state().vx_mps + 0.05


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"force_n": math.nan, "start_s": 0.0, "duration_s": 0.2}, "force_n"),
        ({"force_n": 1e6, "start_s": 0.0, "duration_s": 0.2}, "force_n"),
        ({"force_n": 10.0, "start_s": -1.0, "duration_s": 0.2}, "start_s"),
        ({"force_n": 10.0, "start_s": 0.0, "duration_s": 0.0}, "duration_s"),
        ({"force_n": 10.0, "start_s": 0.0, "duration_s": math.inf}, "duration_s"),
        ({"force_n": 10.0, "start_s": 0.0, "duration_s": -0.1}, "duration_s"),
    ],
)
def test_bad_push(kwargs: dict[str, float], field: str) -> None:
    with pytest.raises(ValueError, match=field):
        Push(**kwargs)


def test_unknown_joint_lists_valid_names() -> None:
    sim = Simulation()
    with pytest.raises(ValueError, match="left_hip, left_knee"):
        sim.joint_angle("left_hipp")


def test_named_joint_access() -> None:
    sim = Simulation()
    q = np.array([0.1, 0.2, 0.3, -0.1, -0.2, -0.3])
    sim.set_pose(q, base_z_m=1.2)
    assert sim.joint_angle("right_knee") == pytest.approx(-0.2)
    assert np.array_equal(sim.joint_angles(), q)
    assert sim.base_state().z_m == pytest.approx(1.2)


def test_divergence_raises_with_time_and_cause() -> None:
    sim = Simulation()
    sim.step(10)
    sim.data.qvel[4] = math.nan
    with pytest.raises(SimulationDivergedError, match=r"t = 0\.01\d* s") as info:
        sim.step(1)
    assert "velocity" in info.value.cause


def test_non_finite_control_raises() -> None:
    sim = Simulation()
    sim.set_ctrl(np.full(6, math.nan))
    with pytest.raises(SimulationDivergedError, match="control"):
        sim.step(2)
