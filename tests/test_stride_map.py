"""The walker's return map at the left heel strike (ca_biped.studies.stride_map)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ca_biped import constants as C
from ca_biped.analysis.floquet import FixedPointResult
from ca_biped.exceptions import ConfigError, SectionNotReachedError
from ca_biped.run.loop import run_loop
from ca_biped.studies.sections import SECTION_LABELS
from ca_biped.studies.stride_map import (
    SPHERE_ORDER,
    ContactSpheres,
    StrideMap,
    StrideOutcome,
    evaluate_points,
    find_gait_fixed_point,
)
from ca_biped.studies.walker import WalkerSpec

# Distance between successive section states at which the gait counts as settled on its
# limit cycle [m, rad, m/s, rad/s, mixed 2-norm]: far below any visible change.
LIMIT_CYCLE_TOL = 1e-6
# Return-map iterations allowed to get there (after 20 settling strides).
LIMIT_CYCLE_MAX_ITER = 60


@pytest.fixture(scope="module")
def stride_map() -> StrideMap:
    """The default walker on flat ground, settled for 20 strides."""
    return StrideMap(settle_strides=20)


def _sphere_heights(smap: StrideMap) -> dict[str, float]:
    """Heights above the floor plane of each contact sphere's bottom [m], by name."""
    sim = smap.simulation
    m, d = sim.model, sim.data
    normal = d.geom_xmat[sim.floor_geom_id].reshape(3, 3)[:, 2]
    origin = d.geom_xpos[sim.floor_geom_id]
    out = {}
    for name in (*C.HEEL_GEOMS, *C.TOE_GEOMS):
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
        out[name] = float((d.geom_xpos[g] - origin) @ normal - m.geom_size[g, 0])
    return out


@pytest.mark.slow
def test_limit_cycle_converges(stride_map: StrideMap) -> None:
    settled: FixedPointResult = find_gait_fixed_point(
        stride_map, tol=LIMIT_CYCLE_TOL, max_iter=LIMIT_CYCLE_MAX_ITER
    )
    history = settled.history
    assert settled.converged, (
        f"the distance between successive section states never fell below "
        f"{LIMIT_CYCLE_TOL} in {LIMIT_CYCLE_MAX_ITER} strides of the return map; smallest "
        f"{history.min():.3g}, last ten {np.round(history[-10:], 4).tolist()}"
    )
    assert history[-1] < LIMIT_CYCLE_TOL < history[0]


def test_left_foot_clearance_uses_the_left_heel_and_toe(stride_map: StrideMap) -> None:
    # Regression: the spheres were once reordered to [left heel, right heel, left toe,
    # right toe] while the left clearance was read from the first two entries.
    sim = stride_map.simulation
    sim.set_state(stride_map.template.physics_state)
    sim.forward()
    # At the left heel strike the left toe is still up and the right heel already up.
    heights = _sphere_heights(stride_map)
    h = stride_map.spheres.clearances_m()
    np.testing.assert_allclose(h, [heights[n] for n in SPHERE_ORDER], atol=1e-9)
    assert SPHERE_ORDER == ("left_heel", "left_toe", "right_heel", "right_toe")
    left = min(heights["left_heel"], heights["left_toe"])
    assert stride_map.spheres.left_foot_m(h) == pytest.approx(left, abs=1e-9)


def test_left_foot_clearance_ignores_the_right_foot() -> None:
    # In left mid-swing (80 % of the cycle after the start's left heel strike) the left
    # foot is in the air and the right foot on the floor: the left clearance must be the
    # left foot's height, not the right heel's.
    spec = WalkerSpec()
    sim, ctrl = spec.build()
    ctrl.reset(sim, spec.rng())
    run_loop(sim, ctrl, 0.8 * ctrl.config.period_s)
    spheres = ContactSpheres(sim)
    h = spheres.clearances_m()
    left = spheres.left_foot_m(h)
    assert left == pytest.approx(min(h[0], h[1]))
    assert left > 0.0, h  # the swing foot clears the floor
    assert max(h[2], h[3]) < 0.0, h  # the flat stance foot's heel and toe press into it


def test_contact_masks_name_the_spheres(stride_map: StrideMap) -> None:
    out = stride_map.evaluate(stride_map.template.section_state)
    masks = {mask for _, mask in out.contacts}
    # A stride has left single support (left heel and toe down, right foot up) and right
    # single support; in SPHERE_ORDER bits those are 0b0011 and 0b1100.
    assert 0b0011 in masks, sorted(masks)
    assert 0b1100 in masks, sorted(masks)


def test_section_is_placed_after_the_touchdown(stride_map: StrideMap) -> None:
    tmpl = stride_map.template
    n = stride_map.controller.control_period_steps
    dt = stride_map.simulation.timestep_s
    # Detection is at the first tick whose force sample (one step old) shows contact,
    # so it comes 1 to n + 1 physics steps after the touchdown.
    assert 0.0 < tmpl.detection_delay_s <= (n + 1) * dt + 1e-12
    assert tmpl.section_state.shape == (len(SECTION_LABELS),)
    out = stride_map.evaluate(tmpl.section_state)
    assert out.interpolated
    period = stride_map.controller.config.period_s
    assert 0.5 * period < out.stride_time_s < 2.0 * period
    assert out.stride_length_m > 0.3  # it walks forward
    heel_strikes = [e for e in out.events if e[1] == 0 and e[2] == 0 and e[3] == "event"]
    assert len(heel_strikes) == 1  # exactly one left heel strike: the one that ends it


def test_return_map_is_deterministic(stride_map: StrideMap) -> None:
    x = stride_map.template.section_state.copy()
    first = stride_map.evaluate(x)
    # Another stride in between leaves gains, contacts and the controller elsewhere.
    other = x.copy()
    other[SECTION_LABELS.index("root_vx")] += 0.05
    stride_map.evaluate(other)
    second = stride_map.evaluate(x)
    np.testing.assert_array_equal(first.section_state, second.section_state)
    assert first.events == second.events
    assert first.stride_time_s == second.stride_time_s


def test_parallel_evaluation_matches_serial(stride_map: StrideMap) -> None:
    x = stride_map.template.section_state
    points = [x, x + 1e-4, x - 1e-4]
    serial = evaluate_points(stride_map, points, workers=1)
    parallel = evaluate_points(stride_map, points, workers=2)
    for a, b in zip(serial, parallel, strict=True):
        assert isinstance(a, StrideOutcome) and isinstance(b, StrideOutcome)
        np.testing.assert_array_equal(a.section_state, b.section_state)
        assert a.events == b.events
    # The perturbations matter: not every point gives the same stride.
    assert not np.array_equal(serial[0].section_state, serial[1].section_state)


def test_a_fallen_stride_raises(stride_map: StrideMap) -> None:
    x = stride_map.template.section_state.copy()
    x[SECTION_LABELS.index("root_pitch_rate")] += 15.0  # a violent forward spin
    with pytest.raises(SectionNotReachedError, match="fell"):
        stride_map.evaluate(x)


def test_a_section_never_reached_raises(stride_map: StrideMap) -> None:
    short = StrideMap(stride_map.spec, stride_map.template, max_stride_s=0.2)
    with pytest.raises(SectionNotReachedError, match="no left heel strike within"):
        short.evaluate(stride_map.template.section_state)


def test_bad_section_states_and_workers_raise(stride_map: StrideMap) -> None:
    with pytest.raises(ConfigError, match="17 finite numbers"):
        stride_map.evaluate(np.zeros(16))
    with pytest.raises(ConfigError, match="17 finite numbers"):
        stride_map.evaluate(np.full(17, np.nan))
    with pytest.raises(ConfigError, match="workers"):
        evaluate_points(stride_map, [stride_map.template.section_state], workers=0)


def test_the_template_is_a_left_heel_strike(stride_map: StrideMap) -> None:
    # The snapshot's last scheduler transition is the section's heel strike.
    tick = stride_map.template.controller_snapshot.tick
    assert tick is not None and tick.left_code == 0 and tick.left_cycle_fraction == 0.0
