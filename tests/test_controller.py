"""The walking controller on the unpropped biped: it walks, and the CA stays consistent."""

from __future__ import annotations

import itertools
import math

import mujoco
import numpy as np
import pytest

from ca_biped.analysis.gait_events import detect_gait_events
from ca_biped.ca.rules import SubPhase, contralateral, sub_phase_of
from ca_biped.ca.scheduler import Cause
from ca_biped.control.config import load_controller_config
from ca_biped.control.walking import CAWalkingController
from ca_biped.run.recorder import WalkRecord, record_walk
from ca_biped.sim.model import ModelVariant
from ca_biped.sim.simulation import Simulation

STRIDES = 100


def _assert_not_propped(sim: Simulation) -> None:
    m = sim.model
    np.testing.assert_array_equal(m.opt.gravity, [0.0, 0.0, -9.81])
    assert m.neq == 0  # no welds or other equality constraints
    base_types = [int(m.jnt_type[j]) for j in range(3)]
    assert base_types == [
        mujoco.mjtJoint.mjJNT_SLIDE,
        mujoco.mjtJoint.mjJNT_SLIDE,
        mujoco.mjtJoint.mjJNT_HINGE,
    ]
    assert not np.any(m.jnt_limited[:3])  # the floating base is free
    assert not np.any(sim.data.xfrc_applied) and not np.any(sim.data.qfrc_applied)


@pytest.fixture(scope="module")
def long_walk() -> tuple[Simulation, CAWalkingController, WalkRecord]:
    """The default controller on flat ground for about STRIDES + 5 strides."""
    sim = Simulation()
    controller = CAWalkingController(load_controller_config())
    duration = (STRIDES + 5) * controller.config.period_s * 1.1
    record = record_walk(sim, controller, duration)
    _assert_not_propped(sim)
    return sim, controller, record


def test_default_controller_walks_100_strides(
    long_walk: tuple[Simulation, CAWalkingController, WalkRecord],
) -> None:
    _, _, rec = long_walk
    assert not rec.fell, rec.reason
    left = detect_gait_events(rec.time_s, rec.foot_normal_n[:, 0])
    assert len(left.heel_strikes_s) - 1 >= STRIDES
    # It walks forward, not in place: at least 0.5 m per stride on average.
    assert rec.base[-1, 0] - rec.base[0, 0] > 0.5 * STRIDES


def test_scheduler_sees_heel_strikes_on_alternating_legs(
    long_walk: tuple[Simulation, CAWalkingController, WalkRecord],
) -> None:
    _, _, rec = long_walk
    legs = [int(tr.leg) for tr in rec.transitions if tr.cause == "event" and tr.to_code & 7 == 0]
    assert len(legs) > 2 * STRIDES
    assert all(a != b for a, b in itertools.pairwise(legs))


def test_force_heel_strikes_alternate_between_legs(
    long_walk: tuple[Simulation, CAWalkingController, WalkRecord],
) -> None:
    _, _, rec = long_walk
    events = [detect_gait_events(rec.time_s, rec.foot_normal_n[:, leg]) for leg in (0, 1)]
    times = np.concatenate([e.heel_strikes_s for e in events])
    legs = np.concatenate([np.full(len(e.heel_strikes_s), i) for i, e in enumerate(events)])
    order = legs[np.argsort(times)]
    assert len(order) > 2 * STRIDES
    assert np.all(np.diff(order) != 0), "two heel strikes of the same leg in a row"


def test_ca_half_cycle_relation_holds_at_every_heel_strike(
    long_walk: tuple[Simulation, CAWalkingController, WalkRecord],
) -> None:
    _, _, rec = long_walk
    strikes = [
        tr
        for tr in rec.transitions
        if tr.cause is Cause.EVENT and sub_phase_of(tr.to_code) == SubPhase.IC
    ]
    assert len(strikes) > 2 * STRIDES
    for tr in strikes:
        # Samples are taken after each tick's physics steps: the first one later than the
        # strike holds the codes that tick produced.
        k = int(np.searchsorted(rec.time_s, tr.time_s, side="right"))
        own, other = rec.codes[k, int(tr.leg)], rec.codes[k, 1 - int(tr.leg)]
        assert own == tr.to_code
        # The contralateral rule (Tables 2-3): X in IC <-> the other leg in PSw.
        assert other == contralateral(tr.to_code), (tr, own, other)


def test_never_both_legs_in_swing(
    long_walk: tuple[Simulation, CAWalkingController, WalkRecord],
) -> None:
    _, _, rec = long_walk
    swing = (rec.codes & 7) >= SubPhase.ISw
    assert not np.any(swing[:, 0] & swing[:, 1])


def test_double_support_exists(
    long_walk: tuple[Simulation, CAWalkingController, WalkRecord],
) -> None:
    """The CA's half-cycle offset gives double support: left LR alongside right PSw."""
    _, _, rec = long_walk
    in_contact = rec.foot_normal_n > 20.0
    both = np.mean(in_contact[:, 0] & in_contact[:, 1])
    assert both > 0.05


def test_restarts_from_a_snapshot_are_bit_identical() -> None:
    """Physics state + controller snapshot determine the future (what stability needs).

    A restart recomputes MuJoCo's derived quantities for the restored state, while an
    uninterrupted run reads them one physics step old, so a restart is compared with
    another restart, not with the uninterrupted run.
    """
    sim = Simulation()
    controller = CAWalkingController(load_controller_config())
    record_walk(sim, controller, 3.0)
    physics = sim.get_state()
    memory = controller.snapshot()
    # The PD gains live in the model; set_state recomputes the actuator forces (which the
    # next tick reads) with whatever gains are there, so they are part of the restart.
    gains = sim.model.actuator_biasprm.copy()
    record_walk(sim, controller, 1.0, reset=False)  # wander off, then come back twice
    sim.model.actuator_biasprm[:] = gains
    sim.set_state(physics)
    controller.restore(memory)
    first = record_walk(sim, controller, 2.0, reset=False)
    sim.model.actuator_biasprm[:] = gains
    sim.set_state(physics)
    controller.restore(memory)
    again = record_walk(sim, controller, 2.0, reset=False)
    np.testing.assert_array_equal(first.joint_angles_rad, again.joint_angles_rad)
    np.testing.assert_array_equal(first.base, again.base)


# ------------------------------------------------------------------ slopes


@pytest.mark.parametrize("slope_deg", [-3.0, 3.0])
def test_slope_estimate_from_the_feet_follows_the_floor(slope_deg: float) -> None:
    """The estimate starts from the floor the walker stands on, then comes from the feet
    in double support: a wrong value set in single support is corrected at the next
    double support."""
    sim = Simulation.from_file(variant=ModelVariant(slope_deg=slope_deg))
    controller = CAWalkingController(load_controller_config())
    controller.reset(sim, np.random.default_rng(0))
    assert controller.slope_estimate_rad == pytest.approx(math.radians(slope_deg), abs=1e-9)
    record = record_walk(sim, controller, 3.0, reset=False)
    assert not record.fell, record.reason
    assert math.degrees(controller.slope_estimate_rad) == pytest.approx(slope_deg, abs=0.01)
    n = controller.control_period_steps
    while all(sim.foot_contacts().in_contact):  # on to single support
        controller.update(sim)
        sim.step(n)
    controller._slope_rad = 0.0  # a wrong estimate that the feet must correct
    while not all(sim.foot_contacts().in_contact):
        controller.update(sim)
        sim.step(n)
    controller.update(sim)  # the first double-support tick
    assert math.degrees(controller.slope_estimate_rad) == pytest.approx(slope_deg, abs=0.01)


def test_slope_estimate_on_level_ground_stays_near_zero(
    long_walk: tuple[Simulation, CAWalkingController, WalkRecord],
) -> None:
    _, controller, _ = long_walk
    assert abs(math.degrees(controller.slope_estimate_rad)) < 0.01


def test_start_on_a_slope_turns_the_legs_with_the_floor() -> None:
    level = Simulation()
    sloped = Simulation.from_file(variant=ModelVariant(slope_deg=5.0))
    for sim in (level, sloped):
        CAWalkingController(load_controller_config()).reset(sim, np.random.default_rng(0))
    gamma = math.radians(5.0)
    dq = sloped.joint_angles_view - level.joint_angles_view
    np.testing.assert_allclose(dq, [gamma, 0, 0, gamma, 0, 0], atol=1e-12)
    b0, b1 = level.base_state(), sloped.base_state()
    assert b1.pitch_rad == pytest.approx(b0.pitch_rad)  # the trunk keeps its world pitch
    assert b1.vz_mps / b1.vx_mps == pytest.approx(math.tan(gamma))
    assert math.hypot(b1.vx_mps, b1.vz_mps) == pytest.approx(b0.vx_mps)


def test_every_confirmed_heel_strike_is_a_ca_heel_strike_of_that_tick(
    long_walk: tuple[Simulation, CAWalkingController, WalkRecord],
) -> None:
    """The controller reacts to the raw touch-down gated by its CA phase; the package's
    event definition confirms it later. Both must name the same landings."""
    sim, controller, rec = long_walk
    tick_s = controller.control_period_steps * sim.timestep_s
    for leg in (0, 1):
        confirmed = detect_gait_events(rec.time_s, rec.foot_normal_n[:, leg]).heel_strikes_s
        ca = np.array(
            [
                tr.time_s
                for tr in rec.transitions
                if int(tr.leg) == leg
                and tr.cause is Cause.EVENT
                and sub_phase_of(tr.to_code) == SubPhase.IC
            ]
        )
        assert ca.size >= STRIDES
        # Each confirmed landing after the start has a CA heel strike within one tick
        # (the force trace is sampled once per tick), and vice versa.
        later = confirmed[confirmed > 1.0]
        gap = np.min(np.abs(later[:, None] - ca[None, :]), axis=1)
        assert np.max(gap) <= tick_s + 1e-9
        assert abs(ca[ca > 1.0].size - later.size) <= 1
