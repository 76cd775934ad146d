"""The walking controller: the CA scheduler picks each leg's sub-phase, joints track the
human reference of that sub-phase with PD, and SIMBICON-style feedback keeps balance.

Each control tick:

1. Foot events from the contact sensing, with the package's one contact threshold
   (:data:`~ca_biped.constants.CONTACT_THRESHOLD_N`): a foot that touches down late in its
   cycle (``heel_strike_min_cycle``) is a heel strike, a pre-swing foot unloaded for
   ``toe_off_ticks`` ticks is a toe-off. The controller acts on these at once, gated by the
   CA phase (a bounce right after a landing falls early in the cycle and is ignored);
   :mod:`ca_biped.control.events` confirms the same landings 0.1 s later for every count and
   analysis (a test checks that both name the same landings, within one tick).
2. The :class:`~ca_biped.ca.scheduler.PhaseScheduler` advances each leg's CA state by its clock
   and the events, and gives the sub-phase and the phase-local time.
3. Each joint's target is the sub-phase's fitted reference (:mod:`ca_biped.control.reference`).
4. Balance, after Yin, Loken & van de Panne (2007), "SIMBICON: simple biped locomotion
   control", ACM Trans. Graph. 26(3):
   * the hip of the leg in IC..TSt (the "stance" leg: half a cycle from the other, by the
     CA rule) regulates trunk pitch in the world frame; its torque is the trunk PD torque
     minus the other hip's torque, since both hips act on the trunk;
   * the other leg's thigh tracks its reference in the world frame, shifted in swing by
     foot-placement feedback ``c_d * d + c_v * (v - v_target)`` (d: COM ahead of the stance
     ankle [m], v: COM forward velocity [m/s]).
5. Noise (optional, :mod:`ca_biped.control.noise`): the trunk measurements and the motor
   torques get Gaussian noise drawn from the generator ``reset`` received.
6. Slopes: in double support the floor's slope gamma is estimated from where the feet
   touch (:meth:`CAWalkingController._estimate_slope`), and the swing-thigh target, trunk
   lean, push-off ankle angle and stiffness, stance and swing knee targets and the target
   speed shift by their ``slope_*`` gains times gamma (no effect on level ground, where
   the estimate is zero to rounding).

The PD laws run inside MuJoCo at the physics rate (the motors' affine bias, see
:meth:`ca_biped.sim.simulation.Simulation.set_pd_gains`); this class sets gains, targets and
feed-forward torques once per control tick. For a servo with gains (kp, kd), target q*,
target rate qd* and feed-forward tau_ff, the motor input is
``ctrl = kp * q* + kd * qd* + tau_ff``, so the motor applies
``kp (q* - q) + kd (qd* - qd) + tau_ff``, clamped to its torque limit.

World-frame servo on a hip joint: with trunk pitch phi (forward lean +) and thigh angle
alpha from the vertical (foot forward +), hip flexion is ``q = alpha + phi``. A thigh
target alpha* becomes ``q* = alpha* + phi``. Trunk control through the stance hip uses
``phi = q - alpha_stance``: ``kp_t (phi* - phi) - kd_t phi_dot`` equals a servo on q with
``q* = phi* + alpha_stance`` and ``qd* = alpha_dot_stance``.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from ca_biped.ca.rules import EIGHT_STATE, SubPhase, sub_phase_of
from ca_biped.ca.scheduler import (
    PhaseScheduler,
    SchedulerConfig,
    SchedulerSnapshot,
    SchedulerTick,
)
from ca_biped.control import noise
from ca_biped.control.config import ControllerConfig, load_controller_config
from ca_biped.control.interface import ControllerTelemetry, LegPhase
from ca_biped.control.noise import Perturbation
from ca_biped.control.reference import ReferenceTrajectories, load_reference
from ca_biped.exceptions import ControllerStateError
from ca_biped.sim.simulation import Simulation

__all__ = ["CAWalkingController", "ControllerSnapshot"]

_HIP, _KNEE, _ANKLE = 0, 1, 2  # joint offsets within a leg's three joints
# The sub-phases the control law branches on, as plain ints: the hot path compares the
# scheduler's codes, and int comparisons cost less than enum attribute lookups.
_LR: Final = int(SubPhase.LR)
_TST: Final = int(SubPhase.TSt)
_PSW: Final = int(SubPhase.PSw)
_ISW: Final = int(SubPhase.ISw)
# Slope estimation: least horizontal distance between the touching feet [m], steepest
# slope believed [rad].
_MIN_STEP_M = 0.1
_MAX_SLOPE_RAD = 0.35


@dataclass(frozen=True)
class ControllerSnapshot:
    """Everything a :class:`CAWalkingController` remembers between ticks."""

    scheduler: SchedulerSnapshot
    tick: SchedulerTick | None
    prev_contact: tuple[bool, bool]  # each foot loaded at the last tick
    unloaded_ticks: tuple[int, int]  # consecutive ticks each foot has been unloaded
    stance_leg: int  # 0 left, 1 right: the leg whose hip holds the trunk
    slope_rad: float  # the slope estimate [rad]
    target: tuple[float, ...]  # joint targets of the last tick [rad]
    error: tuple[float, ...]  # reference minus measured at the last tick [rad]
    rng_state: Mapping[str, Any] | None = None  # the noise generator's state (noise on only)


class CAWalkingController:
    """CA-scheduled, reference-tracking, SIMBICON-balanced walking controller.

    Args:
        config: Controller parameters; the shipped tuned default when None.
        perturbation: What :meth:`reset`'s generator draws (:mod:`ca_biped.control.noise`):
            the initial-state offsets and the per-tick IMU and torque noise; the default
            draws neither (the start is the reference state, no noise).
    """

    def __init__(
        self, config: ControllerConfig | None = None, perturbation: Perturbation | None = None
    ) -> None:
        self._cfg = config if config is not None else load_controller_config()
        if perturbation is not None and not isinstance(perturbation, Perturbation):
            raise TypeError(f"perturbation must be a Perturbation, got {perturbation!r}")
        self._perturbation = perturbation if perturbation is not None else Perturbation()
        self._rng: np.random.Generator | None = None
        cfg = self._cfg
        self._ref: ReferenceTrajectories = load_reference(cfg.speed_class)
        self._scheduler = PhaseScheduler(
            SchedulerConfig(
                period_s=cfg.period_s,
                variant=EIGHT_STATE,
                hold_stance_for_contralateral_strike=True,
            )
        )
        self._trunk_target = cfg.trunk_pitch_rad
        self._slope_rad = 0.0
        self._inv_period = 1.0 / cfg.period_s
        self._pelvis_tilt = self._ref.pelvis_tilt_rad
        self._target = np.zeros(6)
        self._error = np.zeros(6)
        self._gain_key: tuple[int, int, int] | None = None
        self._kp_list = [0.0] * 6
        self._kd_list = [0.0] * 6
        self._prev_contact = [True, True]
        self._unloaded_ticks = [0, 0]
        self._stance_leg = 0
        self._tick: SchedulerTick | None = None
        self._legs: tuple[LegPhase, LegPhase] | None = None

    # ------------------------------------------------------------------ interface
    @property
    def config(self) -> ControllerConfig:
        """The controller's parameters."""
        return self._cfg

    @property
    def control_period_steps(self) -> int:
        return self._cfg.control_period_steps

    @property
    def scheduler(self) -> PhaseScheduler:
        """The CA phase scheduler (read its counters and ticks; do not drive it)."""
        return self._scheduler

    @property
    def reference(self) -> ReferenceTrajectories:
        """The reference trajectories tracked."""
        return self._ref

    @property
    def slope_estimate_rad(self) -> float:
        """The current estimate of the floor's slope [rad], uphill positive."""
        return self._slope_rad

    @property
    def last_error(self) -> np.ndarray:
        """Reference minus measured joint angles at the last update [rad] (live, no copy)."""
        return self._error

    @property
    def perturbation(self) -> Perturbation:
        """What the seed draws (initial offsets, per-tick noise)."""
        return self._perturbation

    def config_dict(self) -> dict[str, Any]:
        return {
            "controller": "ca_walking",
            **self._cfg.to_dict(),
            "perturbation": self._perturbation.to_dict(),
        }

    def pop_transitions(self) -> list[Any]:
        return self._scheduler.pop_transitions()

    def telemetry(self) -> ControllerTelemetry:
        tick = self._tick
        legs = None
        if tick is not None:
            legs = (
                LegPhase(
                    tick.left_code,
                    tick.left_sub_phase,
                    tick.left_predicted_code,
                    tick.left_phase_fraction,
                    tick.left_cycle_fraction,
                ),
                LegPhase(
                    tick.right_code,
                    tick.right_sub_phase,
                    tick.right_predicted_code,
                    tick.right_phase_fraction,
                    tick.right_cycle_fraction,
                ),
            )
        return ControllerTelemetry(self._target.copy(), self._error.copy(), legs)

    # ------------------------------------------------------------------ snapshots
    def snapshot(self) -> ControllerSnapshot:
        """Everything the controller remembers between ticks.

        With :meth:`ca_biped.sim.simulation.Simulation.get_state` and the model's
        ``actuator_biasprm`` (the PD gains live in the model, and the actuator forces that
        ``set_state`` recomputes, which the next tick reads, depend on them) this makes a
        rollout restartable from any tick, which the stability analysis needs.
        """
        return ControllerSnapshot(
            scheduler=self._scheduler.snapshot(),
            tick=self._tick,
            prev_contact=(self._prev_contact[0], self._prev_contact[1]),
            unloaded_ticks=(self._unloaded_ticks[0], self._unloaded_ticks[1]),
            stance_leg=self._stance_leg,
            slope_rad=self._slope_rad,
            target=tuple(float(v) for v in self._target),
            error=tuple(float(v) for v in self._error),
            rng_state=None if self._rng is None else copy.deepcopy(self._rng.bit_generator.state),
        )

    def restore(self, snapshot: ControllerSnapshot) -> None:
        """Return to a :meth:`snapshot` (the snapshot itself is not consumed).

        Raises:
            TypeError: ``snapshot`` is not a :class:`ControllerSnapshot`.
        """
        if not isinstance(snapshot, ControllerSnapshot):
            raise TypeError(f"expected a ControllerSnapshot, got {type(snapshot).__name__}")
        self._scheduler.restore(snapshot.scheduler)
        self._tick = snapshot.tick
        self._prev_contact = list(snapshot.prev_contact)
        self._unloaded_ticks = list(snapshot.unloaded_ticks)
        self._stance_leg = snapshot.stance_leg
        self._slope_rad = snapshot.slope_rad
        self._target = np.array(snapshot.target)
        self._error = np.array(snapshot.error)
        if self._rng is not None and snapshot.rng_state is not None:
            self._rng.bit_generator.state = copy.deepcopy(snapshot.rng_state)
        # The PD gains live in the model, not in the physics state: rewrite them at the
        # next update.
        self._gain_key = None

    # ------------------------------------------------------------------ reset
    def reset(self, sim: Simulation, rng: np.random.Generator) -> None:
        """Start mid-gait: left heel strike (IC), right at the start of pre-swing.

        The joints take the reference angles and rates of those phases, the trunk its pitch
        target, the hips the configured initial forward speed; then ``rng`` offsets each of
        them (:class:`~ca_biped.control.noise.Perturbation`; none at ``initial_scale`` 0).
        The walker rests on its lowest foot point. With noise on, ``rng`` is kept and
        draws the per-tick noise.
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {rng!r}")
        cfg = self._cfg
        pert = self._perturbation
        sim.reset()
        tick = self._scheduler.reset(0.0, left_cycle_fraction=0.0)
        q = np.zeros(6)
        qd = np.zeros(6)
        for leg, c in ((0, tick.left_cycle_fraction), (1, tick.right_cycle_fraction)):
            angles, rates = self._ref.evaluate_cycle(np.array([c]))
            q[3 * leg : 3 * leg + 3] = angles[:, 0]
            # Human thigh angle in the world, seen from this model's trunk pitch.
            q[3 * leg + _HIP] += self._trunk_target - self._ref.pelvis_tilt_rad
            qd[3 * leg : 3 * leg + 3] = rates[:, 0] * self._inv_period
        # The walker starts standing on the floor it is put on: the slope estimate starts
        # from the floor's normal, the legs are turned with the floor (joint angles relative
        # to it as on level ground; the trunk keeps its world-frame pitch) and the initial
        # velocity is along the floor. From then on the estimate comes from the feet in
        # double support (see _estimate_slope).
        normal = sim.floor_normal()
        gamma = math.atan2(-float(normal[0]), float(normal[2]))
        self._slope_rad = gamma
        q[_HIP] += gamma
        q[3 + _HIP] += gamma
        v0 = cfg.initial_speed
        pitch = self._trunk_target
        s0 = pert.initial_scale
        q += s0 * noise.INITIAL_JOINT_ANGLE_RAD * rng.uniform(-1.0, 1.0, 6)
        qd += s0 * noise.INITIAL_JOINT_RATE_RADPS * rng.uniform(-1.0, 1.0, 6)
        # The trunk leans, the legs keep their angles to the world (hip = thigh + pitch).
        lean = s0 * noise.INITIAL_TRUNK_PITCH_RAD * float(rng.uniform(-1.0, 1.0))
        pitch += lean
        q[_HIP] += lean
        q[3 + _HIP] += lean
        v0 += s0 * noise.INITIAL_SPEED_MPS * float(rng.uniform(-1.0, 1.0))
        self._rng = rng if pert.noisy else None
        sim.set_pose(
            q,
            base_pitch_rad=pitch,
            joint_velocities_radps=qd,
            base_velocity=(v0 * math.cos(gamma), v0 * math.sin(gamma), 0.0),
        )
        self._prev_contact = [True, True]
        self._unloaded_ticks = [0, 0]
        self._stance_leg = 0
        self._tick = tick
        self._gain_key = None
        self.update(sim)

    # ------------------------------------------------------------------ control
    def update(self, sim: Simulation) -> None:
        """One control tick: events -> CA scheduler -> references -> servo commands.

        Written in plain Python floats: at six joints, numpy's per-call overhead costs
        more than the arithmetic.
        """
        tick = self._advance_ca(sim)
        left_sub = sub_phase_of(tick.left_code)
        right_sub = sub_phase_of(tick.right_code)
        # Which leg is "stance" for trunk control: the one in IC..TSt.
        if left_sub < _PSW <= right_sub:
            stance = 0
        elif right_sub < _PSW <= left_sub:
            stance = 1
        else:
            stance = self._stance_leg
        self._stance_leg = stance
        subs = (left_sub, right_sub)
        phi, phi_dot, vx = sim.base_pitch_rate_vx()
        rng = self._rng
        if rng is not None:  # IMU noise (see ca_biped.control.noise)
            scale = self._perturbation.noise_scale
            e_phi, e_rate, e_vx = rng.standard_normal(3)
            phi += scale * noise.NOISE_PITCH_RAD * float(e_phi)
            phi_dot += scale * noise.NOISE_PITCH_RATE_RADPS * float(e_rate)
            vx += scale * noise.NOISE_SPEED_MPS * float(e_vx)
        target, rate = self._reference_targets(tick, subs, vx)
        k, ff_stance_hip = self._balance_hips(sim, target, rate, stance, subs, (phi, phi_dot, vx))
        # Gains change only when a leg changes between stance and swing or the stance leg
        # swaps; rewrite the model's bias parameters only then.
        key = (stance, _gain_class(left_sub), _gain_class(right_sub))
        if key != self._gain_key:
            self._gain_key = key
            kp, kd = self._gains_for(stance, subs)
            self._kp_list, self._kd_list = kp, kd
            sim.set_pd_gains(kp, kd)
        kp = self._kp_list
        kd = self._kd_list
        ctrl = [kp[i] * target[i] + kd[i] * rate[i] for i in range(6)]
        ctrl[k] += ff_stance_hip
        if rng is not None:  # motor torque noise [N*m] (the actuators' gain is 1)
            sigma = self._perturbation.noise_scale * noise.NOISE_TORQUE_NM
            for i, e in enumerate(rng.standard_normal(6)):
                ctrl[i] += sigma * float(e)
        sim.set_ctrl(ctrl)
        err = self._error
        err[:] = target
        err -= sim.joint_angles_view
        self._target[:] = target

    def _advance_ca(self, sim: Simulation) -> SchedulerTick:
        """Foot events from the contact flags, gated by the CA phase; the scheduler's tick."""
        cfg = self._cfg
        left_fz, right_fz = sim.foot_normal_forces()
        threshold = sim.contact_threshold_n
        prev_tick = self._tick
        if prev_tick is None:
            raise ControllerStateError("update() before reset(): reset the controller first")
        prev_contact = self._prev_contact
        min_cycle = cfg.heel_strike_min_cycle
        left_now = left_fz > threshold
        right_now = right_fz > threshold
        hs_l = left_now and not prev_contact[0] and prev_tick.left_cycle_fraction >= min_cycle
        hs_r = right_now and not prev_contact[1] and prev_tick.right_cycle_fraction >= min_cycle
        unloaded = self._unloaded_ticks
        unloaded[0] = 0 if left_now else unloaded[0] + 1
        unloaded[1] = 0 if right_now else unloaded[1] + 1
        need = cfg.toe_off_ticks
        to_l = unloaded[0] == need and sub_phase_of(prev_tick.left_code) == _PSW
        to_r = unloaded[1] == need and sub_phase_of(prev_tick.right_code) == _PSW
        prev_contact[0] = left_now
        prev_contact[1] = right_now
        tick = self._scheduler.update(sim.time_s, (hs_l, hs_r), (to_l, to_r))
        self._tick = tick
        if left_now and right_now:
            self._estimate_slope(sim)
        return tick

    def _reference_targets(
        self, tick: SchedulerTick, subs: tuple[int, int], vx: float
    ) -> tuple[list[float], list[float]]:
        """Each joint's reference angle [rad] and rate [rad/s] for its sub-phase, with the
        sub-phase offsets (swing ankle and knee, push-off ankle, stance knee)."""
        cfg = self._cfg
        gamma = self._slope_rad
        ev = self._ref.evaluate_floats
        inv_period = self._inv_period
        hl, kl, al, dhl, dkl, dal = ev(subs[0], tick.left_phase_fraction)
        hr, kr, ar, dhr, dkr, dar = ev(subs[1], tick.right_phase_fraction)
        target = [hl, kl, al, hr, kr, ar]
        rate = [
            dhl * inv_period,
            dkl * inv_period,
            dal * inv_period,
            dhr * inv_period,
            dkr * inv_period,
            dar * inv_period,
        ]
        target_speed = cfg.target_speed_mps + cfg.slope_speed_gain * gamma
        stance_knee_offset = cfg.stance_knee_offset_rad + cfg.slope_stance_knee_gain * gamma
        swing_knee_offset = cfg.slope_swing_knee_gain * gamma
        for leg in (0, 1):
            sub = subs[leg]
            i = 3 * leg
            if sub > _PSW:
                target[i + _ANKLE] += cfg.swing_ankle_offset_rad
                target[i + _KNEE] += swing_knee_offset
            elif sub >= _TST:
                shortfall = target_speed - vx
                push = cfg.pushoff_ankle_offset_rad - cfg.slope_pushoff_gain * gamma
                if shortfall > 0.0:
                    push -= cfg.pushoff_speed_gain * shortfall
                target[i + _ANKLE] += push
            if sub < _PSW:
                target[i + _KNEE] += stance_knee_offset
        return target, rate

    def _balance_hips(
        self,
        sim: Simulation,
        target: list[float],
        rate: list[float],
        stance: int,
        subs: tuple[int, int],
        trunk: tuple[float, float, float],
    ) -> tuple[int, float]:
        """SIMBICON hips, in place on ``target``/``rate``: the swing hip's world-frame thigh
        target with foot-placement feedback, the stance hip's trunk servo. ``trunk`` is
        (pitch [rad], pitch rate [rad/s], forward velocity [m/s]). Returns the stance hip's
        joint index and its feed-forward torque [N*m] (minus the swing hip's torque)."""
        cfg = self._cfg
        gamma = self._slope_rad
        phi, phi_dot, vx = trunk
        swing = 1 - stance
        j = 3 * swing + _HIP
        # The data's hip flexion is against a pelvis tilted forward by pelvis_tilt_rad, so
        # the human thigh's angle from the vertical is hip - tilt.
        thigh_target = target[j] - self._pelvis_tilt + cfg.thigh_offset_rad
        thigh_target += cfg.slope_thigh_gain * gamma
        if subs[swing] >= _ISW:
            d = sim.com_x() - sim.foot_x(stance)
            # Trunk frame velocity stands in for the COM's: the trunk carries 68 % of the
            # mass and reading it costs nothing.
            target_speed = cfg.target_speed_mps + cfg.slope_speed_gain * gamma
            thigh_target += cfg.c_d * d + cfg.c_v * (vx - target_speed)
            thigh_target += cfg.swing_hip_offset_rad
        target[j] = thigh_target + phi
        rate[j] += phi_dot
        # Stance hip: trunk pitch in the world frame, minus the swing hip's torque.
        k = 3 * stance + _HIP
        alpha = float(sim.joint_angles_view[k]) - phi
        target[k] = self._trunk_target + cfg.slope_trunk_gain * gamma + alpha
        rate[k] = float(sim.joint_velocities_view[k]) - phi_dot
        return k, -sim.actuator_force(j)

    def _estimate_slope(self, sim: Simulation) -> None:
        """Update the slope estimate in double support from where the feet touch.

        One contact sphere of each foot touches the floor and all spheres have one radius,
        so the line through the two touching centres (corrected for the soft contact's
        penetration, :meth:`~ca_biped.sim.simulation.Simulation.touching_sphere_centres`) runs
        parallel to the floor: its angle is the local slope (uphill +), what a rigid foot's
        leg kinematics would measure. Feet closer than :data:`_MIN_STEP_M` or a slope
        steeper than :data:`_MAX_SLOPE_RAD` give no update. The estimate is a function of
        the current state, so a restart from a perturbed state re-derives it.
        """
        left, right = sim.touching_sphere_centres()
        if left is None or right is None:
            return
        back, front = (left, right) if left[0] <= right[0] else (right, left)
        dx = front[0] - back[0]
        if dx < _MIN_STEP_M:
            return
        slope = math.atan2(front[1] - back[1], dx)
        if abs(slope) <= _MAX_SLOPE_RAD and slope != self._slope_rad:
            self._slope_rad = slope
            if self._cfg.slope_pushoff_stiffness_gain != 0.0:
                self._gain_key = None  # the push-off stiffness depends on the slope

    def _gains_for(self, stance: int, subs: tuple[int, int]) -> tuple[list[float], list[float]]:
        cfg = self._cfg
        kp = [0.0] * 6
        kd = [0.0] * 6
        for leg in (0, 1):
            i = 3 * leg
            if subs[leg] <= _PSW:
                if subs[leg] <= _LR:
                    kp[i + _KNEE], kd[i + _KNEE] = cfg.loading_knee_gains
                else:
                    kp[i + _KNEE], kd[i + _KNEE] = cfg.kp_stance_knee, cfg.kd_stance_knee
                if subs[leg] >= _TST:
                    kp_push, kd_push = cfg.pushoff_ankle_gains
                    scale = max(0.0, 1.0 + cfg.slope_pushoff_stiffness_gain * self._slope_rad)
                    kp[i + _ANKLE], kd[i + _ANKLE] = kp_push * scale, kd_push
                else:
                    kp[i + _ANKLE], kd[i + _ANKLE] = cfg.kp_stance_ankle, cfg.kd_stance_ankle
            else:
                kp[i + _KNEE], kd[i + _KNEE] = cfg.kp_swing_knee, cfg.kd_swing_knee
                kp[i + _ANKLE], kd[i + _ANKLE] = cfg.kp_swing_ankle, cfg.kd_swing_ankle
        kp[3 * stance + _HIP], kd[3 * stance + _HIP] = cfg.kp_trunk, cfg.kd_trunk
        swing = 1 - stance
        kp[3 * swing + _HIP], kd[3 * swing + _HIP] = cfg.kp_swing_hip, cfg.kd_swing_hip
        return kp, kd


def _gain_class(sub_phase: int) -> int:
    """0: IC and LR (loading knee), 1: MSt, 2: TSt and PSw (push-off ankle), 3: swing."""
    if sub_phase <= _LR:
        return 0
    if sub_phase < _TST:
        return 1
    return 2 if sub_phase <= _PSW else 3
