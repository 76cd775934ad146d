#!/usr/bin/env python3
"""
Diagnose the left/right asymmetry of the walk (issue 15): a period-2 (limping) orbit.

1. Mirrored start: the default start (left IC, right PSw) against its mirror image (right
   IC, left PSw). If the model and controller are symmetric, the mirrored start must give
   the mirrored gait, and it does: the asymmetry follows the starting leg.
2. Blends at the section: from the settled gait take the state at a left heel strike (xL)
   and at the next right heel strike (xR), mirror xR into a left-heel-strike state M xR,
   and restart from xL + s (M xR - xL). s = 0.5 is close to the symmetric gait; the
   printed step-time alternation (even minus odd steps) grows from there when the
   symmetric orbit is unstable (a flip: the step-to-step map has a multiplier below -1).

Usage: ``python scripts/limp_probe.py [--config FILE]`` (diagnostic; reads private
simulation data to blend states).
"""

import argparse

import numpy as np

from ca_biped.analysis.gait_events import detect_gait_events, stride_table
from ca_biped.control.config import load_controller_config
from ca_biped.control.walking import CAWalkingController
from ca_biped.run.recorder import record_walk
from ca_biped.sim.simulation import Simulation

ap = argparse.ArgumentParser()
ap.add_argument("--config", default=None)
ap.add_argument("--blends", default="0,0.25,0.5,0.75,1")
args = ap.parse_args()
cfg = load_controller_config(args.config)


class Mirrored(CAWalkingController):
    """Start with the right leg at IC and the left at PSw (a mirror image of reset)."""

    def reset(self, sim, rng):
        from ca_biped.control.walking import _HIP

        cfg = self._cfg
        sim.reset()
        tick = self._scheduler.reset(0.0, left_cycle_fraction=0.5)
        q = np.zeros(6)
        qd = np.zeros(6)
        for leg, c in ((0, tick.left_cycle_fraction), (1, tick.right_cycle_fraction)):
            angles, rates = self._ref.evaluate_cycle(np.array([c]))
            q[3 * leg : 3 * leg + 3] = angles[:, 0]
            q[3 * leg + _HIP] += self._trunk_target - self._ref.pelvis_tilt_rad
            qd[3 * leg : 3 * leg + 3] = rates[:, 0] * self._inv_period
        self._slope_rad = 0.0
        v0 = cfg.initial_speed
        sim.set_pose(
            q,
            base_pitch_rad=self._trunk_target,
            joint_velocities_radps=qd,
            base_velocity=(v0, 0.0, 0.0),
        )
        self._prev_contact = [True, True]
        self._unloaded_ticks = [0, 0]
        self._stance_leg = 1
        self._tick = tick
        self._gain_key = None
        self.update(sim)


def summarize(rec, label):
    t = rec.time_s
    out = []
    ev = [detect_gait_events(t, rec.foot_normal_n[:, k]) for k in (0, 1)]
    for k in (0, 1):
        tb = stride_table(ev[k])
        s = tb.stance_share[3:]
        s = s[np.isfinite(s)]
        out.append((100 * s.mean(), 100 * s[-20:].mean(), tb.duration_s[3:].mean()))
    # step times: L hs -> next R hs
    hl = ev[0].heel_strikes_s
    hr = ev[1].heel_strikes_s
    step_lr = [hr[hr > a][0] - a for a in hl[3:-1] if np.any(hr > a)]
    step_rl = [hl[hl > a][0] - a for a in hr[3:-1] if np.any(hl > a)]
    print(
        f"{label}: fell={rec.fell} stanceL={out[0][0]:.1f} (last20 {out[0][1]:.1f}) "
        f"stanceR={out[1][0]:.1f} (last20 {out[1][1]:.1f}) "
        f"stride {out[0][2]:.3f}/{out[1][2]:.3f} "
        f"step L->R {np.mean(step_lr):.3f} R->L {np.mean(step_rl):.3f}"
    )
    # per-stride stance shares first 12
    for k in (0, 1):
        tb = stride_table(ev[k])
        print("  ", "LR"[k], np.round(100 * tb.stance_share[:14], 1))


print("1. mirrored start (60 s each)")
summarize(record_walk(Simulation(), CAWalkingController(cfg), 60.0), "default start (left IC)")
summarize(record_walk(Simulation(), Mirrored(cfg), 60.0), "mirrored start (right IC)")
print("2. blends of xL and M xR at the left heel strike")
PERM = np.array([0, 1, 2, 6, 7, 8, 3, 4, 5])  # swap legs in qpos / qvel
sim = Simulation()
ctl = CAWalkingController(cfg)
ctl.reset(sim, np.random.default_rng(0))
d = sim._data
m = sim._model


def run_until(leg, min_t):
    while True:
        ctl.update(sim)
        tr = ctl.pop_transitions()
        hit = any(t.cause == "event" and t.to_code == 8 * leg for t in tr)
        if hit and sim.time_s >= min_t:
            return
        sim.step(cfg.control_period_steps)


run_until(0, 30.0)
tl = sim.time_s
ql = d.qpos.copy()
vl = d.qvel.copy()
snapl = ctl.snapshot()
statel = sim.get_state()
biasl = m.actuator_biasprm.copy()
sim.step(cfg.control_period_steps)
run_until(1, 0.0)
qr = d.qpos.copy()
vr = d.qvel.copy()
tr = sim.time_s
print(f"step L->R {tr - tl:.3f} s")
qrm = qr[PERM].copy()
vrm = vr[PERM].copy()
qrm[0] = ql[0]
print("xL  q", np.round(ql[1:], 3), "v", np.round(vl, 3))
print("MxR q", np.round(qrm[1:], 3), "v", np.round(vrm, 3))


def walk_from(s, dur=40.0):
    sim.set_state(statel)
    m.actuator_biasprm[:] = biasl
    d.qpos[:] = ql + s * (qrm - ql)
    d.qvel[:] = vl + s * (vrm - vl)
    ctl.restore(snapl)
    t = []
    f = []
    ctl.update(sim)
    ctl.pop_transitions()
    t0 = sim.time_s
    while sim.time_s < t0 + dur:
        sim.step(cfg.control_period_steps)
        t.append(sim.time_s)
        f.append(sim.foot_normal_forces())
        z = d.qpos[1] + 0.9275
        if z < 0.55:
            return None
        ctl.update(sim)
        ctl.pop_transitions()
    t = np.array(t)
    f = np.array(f)
    ev = [detect_gait_events(t, f[:, k]) for k in (0, 1)]
    hl = ev[0].heel_strikes_s
    hr = ev[1].heel_strikes_s
    steps = np.sort(np.r_[t0, hl, hr])
    dt = np.diff(steps)
    return dt, [100 * stride_table(e).stance_share for e in ev]


for s in [float(a) for a in args.blends.split(",")]:
    r = walk_from(s)
    if r is None:
        print(f"s={s}: fell")
        continue
    dt, ss = r
    asym = dt[0::2][:12] - dt[1::2][:12]
    print(
        f"s={s:.2f}: step-time alternation (even - odd) [ms] first strides:",
        np.round(1000 * asym, 1),
    )
    print(f"        final stance L {np.nanmean(ss[0][-10:]):.1f} R {np.nanmean(ss[1][-10:]):.1f}")
