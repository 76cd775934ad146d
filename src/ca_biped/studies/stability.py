"""Stability of the walking biped: Poincare return map, Floquet multipliers and sweeps.

The gait's stride-to-stride map is sampled at the **left heel strike**: the control tick
at which the CA scheduler records the left leg's transition to IC with cause ``"event"``.
At that tick the controller's memory is fixed by the CA rule (left in IC with ``c = 0``,
right put at the start of PSw, both clocks anchored at that instant), so the next stride
is a function of the physics state alone and the map can be restarted from any state.

Section coordinates (17 numbers, :data:`SECTION_LABELS`): every ``qpos`` entry except the
forward position and every ``qvel`` entry. The forward position is a symmetry of level
(and sloped) ground, so it is dropped; on a slope the height is taken relative to the
slope line (``root_z - x tan(slope)``), which is the quantity that translation along the
slope leaves unchanged.

Restart (what :class:`StrideMap` does for a state ``x``): write back the physics state of
the template heel-strike tick (time, ctrl, warm start, actuator gains) with the template's
forward position and ``x`` for the other coordinates, restore the controller snapshot
taken at that tick, and run the controller's update once more at the same instant so the
first control period already reacts to ``x`` (it records no new event: the heel strike
is already in the snapshot). Then the rollout runs as usual, ``step`` one control period,
``update``, until the next left heel strike.

Quantisation at the section, and what is done about it
------------------------------------------------------
The controller sees the heel strike only at a control tick (every 4 ms), from the force
sensed one physics step (1 ms) earlier. Reading the section state at the detection tick
would make the map jump by up to 4 ms of motion, in the middle of the impact, whenever a
perturbation moves the touchdown across a tick. The force itself is no better clock: on
MuJoCo's soft contact it jumps from 0 to hundreds of newtons in the first physics step of
contact, so interpolating the force threshold between two samples always lands at the
start of that step. Instead the touchdown instant ``t_td`` is interpolated linearly in the
*clearance* of the left foot (lowest heel/toe sphere above the floor plane), which varies
smoothly until contact. The restart, however, has to happen at a tick (the controller only
acts there), and a restart exactly at the touchdown would let every central difference in
height straddle the contact's activation step. So the section is placed a fixed delay
after the touchdown: ``tau*``, the delay between touchdown and detection tick of the
template stride. The restart state is a tick state ``tau*`` after its touchdown, and the
map's output is the state at ``t_td + tau*`` of the next stride, linearly interpolated
between the two 1 ms physics states around it. For the fixed point the two coincide; a
perturbation that moves the next touchdown by ``dt`` moves the output time with it, so the
output no longer jumps by whole ticks. What remains non-smooth is inside the simulator and
the controller: the contact activates at whole physics steps (1 ms), and every other event
of the stride (right heel strike, both toe-offs) still takes effect at a tick.

Each stride therefore records its discrete course: the CA transitions with the control
tick at which the controller acted on them, and the physics steps at which contact spheres
started or stopped penetrating the floor (:class:`StrideOutcome`). A perturbed stride with
the same course as the base stride lies on the same smooth piece of the map; one with a
different course straddles a switch, and its difference quotient measures a jump (it
grows like 1/eps). :func:`gait_floquet` reports both estimates: the plain central
differences of :func:`ca_biped.analysis.floquet.floquet_analysis`, and a *switch-consistent*
Jacobian that, column by column, uses only strides with the base's course (central,
else one-sided, else the perturbation divided by 10 until one side qualifies): the
Jacobian of the smooth piece containing the point.

Measured with the shipped default controller at the time of writing (flat ground, 20
settling strides, 60 map iterations): the map does not settle (successive section states
stay 0.06 to 1.7 apart: there is no period-1 gait), because the trailing foot's contact
force drops to zero for single physics steps during the other foot's impact, and when the
4 ms controller happens to sample such a step it reports a toe-off and starts swing up
to ~0.1 s early. At the iterate closest to its successor, plain central differences give
max |lambda| = 22.8, 1.73 and 68.7 for eps = 1e-4, 3e-4 and 1e-3 (they do not agree:
7, 9 and 11 of the 17 columns straddle a switch), while the switch-consistent estimate
gives 0.698, 0.696 and 0.698; the least-squares fit over the iterates gives 0.76. On a
+1 deg slope the same controller does settle (residual < 1e-6 in 10 strides); there the
switch-consistent estimate is 0.366 for every eps from 1e-6 to 1e-4, while plain central
differences give 0.366, 2.09, 2.84 and 149 for 1e-6, 1e-5, 3e-5 and 1e-4.

Parallelism
-----------
A Jacobian costs ``2 n`` strides per perturbation size, each about one second of simulated
walking. :func:`evaluate_points` spreads them over a
:class:`concurrent.futures.ProcessPoolExecutor`; every worker builds its own model,
simulation and controller from the picklable :class:`WalkerSpec` and the
:class:`SectionTemplate`, and the map restores everything it depends on before each
stride, so results are identical for any number of workers. The Floquet code path is
:func:`ca_biped.analysis.floquet.floquet_analysis` unchanged: it is run once with a recording map
to learn which states it needs, those are evaluated in parallel, and it is run again on
the cached results.

References: Hurmuzlu & Moskowitz (1986), Biol. Cybern. 54:1-11; McGeer (1990), Int. J.
Robot. Res. 9(2):62-82; Garcia, Chatterjee, Ruina & Coleman (1998), J. Biomech. Eng.
120:281-288; Dingwell & Kang (2007), J. Biomech. Eng. 129:586-593 (Floquet multipliers
of noisy strides by least squares, :func:`empirical_floquet`).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any, NamedTuple, TypeGuard, TypeVar

import mujoco
import numpy as np
import numpy.typing as npt

from ca_biped import constants as C
from ca_biped.analysis.floquet import (
    DEFAULT_EPS_VALUES,
    FixedPointResult,
    FloquetReport,
    FloquetResult,
    find_fixed_point,
    floquet_analysis,
    floquet_multipliers,
)
from ca_biped.control.config import ControllerConfig
from ca_biped.control.walking import CAWalkingController
from ca_biped.exceptions import (
    ConfigError,
    ModelError,
    SectionNotReachedError,
    SimulationDivergedError,
)
from ca_biped.sim.fall import FallCheck
from ca_biped.sim.model import ModelVariant
from ca_biped.sim.simulation import Push, Simulation

__all__ = [
    "CONSISTENT_REFINEMENTS",
    "DEFAULT_EPS_VALUES",
    "DEFAULT_PUSH_PHASES",
    "SECTION_LABELS",
    "SECTION_UNITS",
    "FloquetEstimate",
    "GaitStability",
    "Progress",
    "PushThreshold",
    "RobustnessResult",
    "SectionTemplate",
    "SlopeResult",
    "StrideMap",
    "StrideOutcome",
    "WalkResult",
    "WalkerSpec",
    "analyse_gait",
    "default_workers",
    "empirical_floquet",
    "evaluate_points",
    "find_gait_fixed_point",
    "gait_floquet",
    "parameter_variants",
    "push_recovery_basin",
    "push_threshold",
    "survives_push",
    "sweep_parameters",
    "sweep_slopes",
    "walk_strides",
]

SECTION_LABELS: tuple[str, ...] = (
    "root_z",
    "root_pitch",
    *C.JOINT_NAMES,
    "root_vx",
    "root_vz",
    "root_pitch_rate",
    *(f"{name}_rate" for name in C.JOINT_NAMES),
)
"""Names of the section coordinates, in order (``root_z`` relative to the slope line)."""

SECTION_UNITS: tuple[str, ...] = ("m", "rad", *("rad",) * 6, "m/s", "m/s", *("rad/s",) * 7)
"""Units of the section coordinates, in :data:`SECTION_LABELS` order."""

DEFAULT_PUSH_PHASES: tuple[float, ...] = tuple(k / 8 for k in range(8))
"""Push onsets as fractions of the left leg's gait cycle after its heel strike."""

_LEFT = 0
_IC = 0
# Touchdown search window before the detection tick [physics steps]: three control
# periods cover the 1..5 ms between touchdown and detection with room to spare; a crossing
# further back is not the touchdown that the controller reacted to.
_TOUCHDOWN_WINDOW_STEPS = 12
_T = TypeVar("_T")
_R = TypeVar("_R")


# ============================================================================ the walker


@dataclass(frozen=True)
class WalkerSpec:
    """Everything needed to build an identical walker in any process (picklable).

    Attributes:
        variant: Terrain slope and segment scaling of the model.
        controller: Controller parameters; the shipped default when None.
        seed: Seed of the generator handed to ``controller.reset`` (the default controller
            ignores it; it is kept so that every rollout here is explicitly seeded).
    """

    variant: ModelVariant = field(default_factory=ModelVariant)
    controller: ControllerConfig | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.variant, ModelVariant):
            raise ConfigError(f"variant must be a ModelVariant, got {self.variant!r}")
        if self.controller is not None and not isinstance(self.controller, ControllerConfig):
            raise ConfigError(
                f"controller must be a ControllerConfig or None, got {self.controller!r}"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"seed must be an integer >= 0, got {self.seed!r}")

    @classmethod
    def on_slope(cls, slope_deg: float, controller: ControllerConfig | None = None) -> WalkerSpec:
        """The default body on a slope [deg], uphill positive.

        Raises:
            ModelError: The slope is outside the model's valid range.
        """
        return cls(ModelVariant(slope_deg=slope_deg), controller)

    def build(self) -> tuple[Simulation, CAWalkingController]:
        """A new simulation and controller (not yet reset)."""
        sim = Simulation.from_file(variant=self.variant)
        return sim, CAWalkingController(self.controller)

    def rng(self) -> np.random.Generator:
        """The generator for ``controller.reset``."""
        return np.random.default_rng(self.seed)


def default_workers() -> int:
    """Cores this process may run on (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def _check_positive_int(name: str, value: object, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return value


def _check_positive(name: str, value: object, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name} must be a number [{unit}], got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{name} must be finite and > 0 [{unit}], got {value!r}")
    return float(value)


def _is_left_heel_strike(tr: Any) -> bool:
    return int(tr.leg) == _LEFT and tr.cause == "event" and (tr.to_code & 7) == _IC


# ============================================================================ the map


class SectionTemplate(NamedTuple):
    """The left-heel-strike tick a :class:`StrideMap` restarts from (picklable).

    Attributes:
        physics_state: ``mjSTATE_INTEGRATION`` state at the tick, after the controller's
            update (so ``ctrl`` is the heel-strike tick's command).
        controller_snapshot: ``CAWalkingController.snapshot()`` after that update.
        actuator_biasprm: The motors' bias parameters (the PD gains live in the model).
        base_x_m: Forward position of the hips at the tick [m]; every restart uses it.
        detection_delay_s: ``tau*``, detection tick time minus interpolated touchdown
            time of this stride [s]; the section is this long after each touchdown.
        section_state: Section coordinates at the tick (:data:`SECTION_LABELS`).
        time_s: Simulation time of the tick [s].
    """

    physics_state: np.ndarray
    controller_snapshot: dict[str, Any]
    actuator_biasprm: np.ndarray
    base_x_m: float
    detection_delay_s: float
    section_state: np.ndarray
    time_s: float


class StrideOutcome(NamedTuple):
    """One application of the return map.

    Attributes:
        section_state: The next section state (:data:`SECTION_LABELS`).
        stride_time_s: Time from the restart's touchdown to the next one [s].
        stride_length_m: Forward travel of the hips over that time [m].
        events: The CA transitions of the stride as ``(tick, leg, to_code, cause)``, in
            order, ``tick`` counting control ticks from the restart (0): the discrete
            course the controller took, and when it acted on each change.
        contacts: Changes of the set of penetrating contact spheres as ``(step, mask)``
            (physics steps from the restart; mask bits: left heel, left toe, right heel,
            right toe): when the simulator switched contacts on and off.
        interpolated: Whether the touchdown was found in the foot clearance (else the
            output is the detection tick's state).
    """

    section_state: np.ndarray
    stride_time_s: float
    stride_length_m: float
    events: tuple[tuple[int, int, int, str], ...]
    contacts: tuple[tuple[int, int], ...]
    interpolated: bool


class _Detection(NamedTuple):
    step: int  # state index of the detection tick in the stride buffers
    touchdown: float | None  # interpolated touchdown [state index units], None if not found
    events: tuple[tuple[int, int, int, str], ...]
    contacts: tuple[tuple[int, int], ...]


class StrideMap:
    """The Poincare return map of the walker at the left heel strike (a callable).

    ``StrideMap(spec)`` builds the walker, lets it settle for ``settle_strides`` strides
    from the controller's initial state and takes the last left heel strike as the restart
    template. Calling the map on a section state (shape ``(17,)``) restarts there and
    returns the section state of the next left heel strike; see the module docstring.

    Args:
        spec: The walker; the default body and controller on flat ground when None.
        template: Restart from this template instead of settling (e.g. in a worker).
        settle_strides: Strides walked before taking the template (>= 1).
        max_stride_s: A stride longer than this counts as not reaching the section [s];
            2.5 controller periods when None.

    Raises:
        SectionNotReachedError: The walker fell or stalled while settling.
        ModelError: The spec's model variant does not build.
    """

    def __init__(
        self,
        spec: WalkerSpec | None = None,
        template: SectionTemplate | None = None,
        *,
        settle_strides: int = 20,
        max_stride_s: float | None = None,
    ) -> None:
        self._spec = spec if spec is not None else WalkerSpec()
        _check_positive_int("settle_strides", settle_strides)
        self._sim, self._ctrl = self._spec.build()
        sim, m = self._sim, self._sim.model
        period = self._ctrl.config.period_s
        self._max_stride_s = (
            2.5 * period
            if max_stride_s is None
            else _check_positive("max_stride_s", max_stride_s, "s")
        )
        self._dt = sim.timestep_s
        self._n = self._ctrl.control_period_steps

        def joint(name: str) -> int:
            return int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name))

        def geom(name: str) -> int:
            return int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name))

        base = [joint(n) for n in C.BASE_JOINT_NAMES]
        legs = [joint(n) for n in C.JOINT_NAMES]
        self._ix = int(m.jnt_qposadr[base[0]])
        self._iz = int(m.jnt_qposadr[base[1]])
        # Recorded row: [x, z, pitch, six joints | nine velocities] (qpos then qvel).
        self._rec_q = np.array([m.jnt_qposadr[j] for j in (*base, *legs)])
        self._rec_v = np.array([m.jnt_dofadr[j] for j in (*base, *legs)])
        if len(self._rec_q) != m.nq or len(self._rec_v) != m.nv:
            raise ModelError(
                f"the stability analysis expects nq = nv = {len(self._rec_q)} (planar base and "
                f"six joints), the model has nq = {m.nq}, nv = {m.nv}"
            )
        self._nq = len(self._rec_q)
        self._tan = math.tan(math.radians(sim.slope_deg))
        sim.forward()
        floor = geom(C.FLOOR_GEOM)
        self._floor_n = sim.data.geom_xmat[floor].reshape(3, 3)[:, 2].copy()
        self._floor_p = sim.data.geom_xpos[floor].copy()
        # Left heel, left toe, right heel, right toe.
        spheres = [geom(g) for pair in zip(C.HEEL_GEOMS, C.TOE_GEOMS, strict=True) for g in pair]
        spheres = [spheres[0], spheres[2], spheres[1], spheres[3]]
        self._spheres = np.array(spheres)
        self._radii = m.geom_size[spheres, 0].copy()
        self._floor_offset = float(self._floor_p @ self._floor_n)
        cap = round(self._max_stride_s / self._dt) + 4 * self._n + _TOUCHDOWN_WINDOW_STEPS
        self._rows = np.empty((cap + 2, self._nq + len(self._rec_v)))
        self._clearance = np.empty(cap + 2)
        self._template = template if template is not None else self._settle(settle_strides)

    # ----------------------------------------------------------------- properties
    @property
    def spec(self) -> WalkerSpec:
        """The walker this map belongs to."""
        return self._spec

    @property
    def template(self) -> SectionTemplate:
        """The heel-strike tick every evaluation restarts from."""
        return self._template

    @property
    def simulation(self) -> Simulation:
        """The map's own simulation (its state is whatever the last stride left)."""
        return self._sim

    @property
    def controller(self) -> CAWalkingController:
        """The map's own controller."""
        return self._ctrl

    @property
    def max_stride_s(self) -> float:
        """Longest stride accepted before the section counts as not reached [s]."""
        return self._max_stride_s

    # ----------------------------------------------------------------- evaluation
    def __call__(self, x: np.ndarray) -> np.ndarray:
        """The next section state from section state ``x`` (see :meth:`evaluate`)."""
        return self.evaluate(x).section_state

    def evaluate(self, x: npt.ArrayLike) -> StrideOutcome:
        """Restart at section state ``x`` and run to the next left heel strike.

        Raises:
            ConfigError: ``x`` is not 17 finite numbers.
            SectionNotReachedError: The walker fell, diverged or took longer than
                :attr:`max_stride_s`.
        """
        state = np.asarray(x, dtype=float)
        if state.shape != (len(SECTION_LABELS),) or not np.all(np.isfinite(state)):
            raise ConfigError(
                f"a section state must be {len(SECTION_LABELS)} finite numbers "
                f"({', '.join(SECTION_LABELS)}), got shape {state.shape}"
            )
        tmpl = self._template
        events = self._restart(state)
        det = self._run_to_heel_strike(self._max_stride_s, events)
        tau_steps = tmpl.detection_delay_s / self._dt
        if det.touchdown is None:
            # No clean touchdown in the window (e.g. the foot was already down and the
            # controller saw a re-contact): fall back to the tick state.
            row = self._rows[det.step].copy()
            at = float(det.step)
            interpolated = False
        else:
            at = det.touchdown + tau_steps
            last = self._extend_to(math.floor(at) + 1, det.step)
            if last < math.floor(at) + 1:  # pragma: no cover - _extend_to guarantees it
                raise SectionNotReachedError("could not record past the section instant")
            k = math.floor(at)
            frac = at - k
            row = (1.0 - frac) * self._rows[k] + frac * self._rows[k + 1]
            interpolated = True
        # The restart is tau* after its own touchdown, and the output tau* after the next
        # one, so the time between the two touchdowns is the output's time.
        return StrideOutcome(
            self._section_from_row(row),
            at * self._dt,
            float(row[0] - tmpl.base_x_m),
            det.events,
            det.contacts,
            interpolated,
        )

    # ----------------------------------------------------------------- internals
    def _section_from_row(self, row: np.ndarray) -> np.ndarray:
        out = np.empty(len(SECTION_LABELS))
        out[0] = row[1] - self._tan * row[0]
        out[1:] = row[2:]
        return out

    def _record_row(self, i: int) -> None:
        d = self._sim.data
        row = self._rows[i]
        np.take(d.qpos, self._rec_q, out=row[: self._nq])
        np.take(d.qvel, self._rec_v, out=row[self._nq :])

    def _sphere_clearances(self) -> np.ndarray:
        """Heights of the four contact spheres above the floor plane [m] (left heel, left
        toe, right heel, right toe), for the state before the last step.

        After ``mj_step`` the body poses are those computed at the start of that step.
        """
        pos = self._sim.data.geom_xpos[self._spheres]
        return pos @ self._floor_n - self._floor_offset - self._radii

    def _restart(self, x: np.ndarray) -> list[tuple[int, int, int, str]]:
        sim, ctrl, tmpl = self._sim, self._ctrl, self._template
        d = sim.data
        # The gains in the model are whatever the last stride left; the physics after
        # set_state (actuator forces) depends on them, so put the template's back first.
        sim.model.actuator_biasprm[:] = tmpl.actuator_biasprm
        sim.set_push(None)
        sim.set_state(tmpl.physics_state)
        d.qpos[self._ix] = tmpl.base_x_m
        d.qpos[self._iz] = x[0] + self._tan * tmpl.base_x_m
        d.qpos[self._rec_q[2:]] = x[1 : self._nq - 1]
        d.qvel[self._rec_v] = x[self._nq - 1 :]
        sim.forward()
        ctrl.restore(tmpl.controller_snapshot)
        ctrl.update(sim)
        return [(0, int(tr.leg), int(tr.to_code), tr.cause) for tr in ctrl.pop_transitions()]

    def _run_to_heel_strike(
        self, max_s: float, events: list[tuple[int, int, int, str]] | None = None
    ) -> _Detection:
        """Run from the current (updated) tick to the next left heel strike, recording.

        Buffers: row ``i`` is the state ``i`` physics steps after the start, clearance
        ``i`` the left foot's clearance in that state.
        """
        sim, ctrl = self._sim, self._ctrl
        n = self._n
        events = [] if events is None else events
        contacts: list[tuple[int, int]] = []
        limit = round(max_s / self._dt)
        self._record_row(0)
        i = 0
        mask = -1
        try:
            while True:
                for _ in range(n):
                    sim.step(1)
                    h = self._sphere_clearances()
                    self._clearance[i] = min(h[0], h[1])
                    # Which spheres penetrate: MuJoCo activates a contact at whole steps,
                    # so a perturbation that moves an activation by a step is a jump.
                    now = (h[0] < 0.0) | (h[1] < 0.0) << 1 | (h[2] < 0.0) << 2 | (h[3] < 0.0) << 3
                    if now != mask:
                        contacts.append((i, int(now)))
                        mask = now
                    i += 1
                    self._record_row(i)
                down = FallCheck(sim)()
                if down is not None:
                    raise SectionNotReachedError(
                        f"the walker fell {i * self._dt:.3f} s after the restart: {down}"
                    )
                ctrl.update(sim)
                hit = False
                for tr in ctrl.pop_transitions():
                    events.append((i // n, int(tr.leg), int(tr.to_code), tr.cause))
                    hit = hit or _is_left_heel_strike(tr)
                if hit:
                    break
                if i >= limit:
                    raise SectionNotReachedError(
                        f"no left heel strike within {max_s:.3f} s of the restart"
                    )
        except SimulationDivergedError as exc:
            raise SectionNotReachedError(f"the simulation diverged: {exc}") from exc
        return _Detection(i, self._find_touchdown(i), tuple(events), tuple(contacts))

    def _find_touchdown(self, index: int) -> float | None:
        """Interpolated last downward zero of the clearance before state ``index``."""
        h = self._clearance
        for k in range(index - 1, max(0, index - _TOUCHDOWN_WINDOW_STEPS), -1):
            if h[k - 1] > 0.0 >= h[k]:
                return (k - 1) + h[k - 1] / (h[k - 1] - h[k])
        return None

    def _extend_to(self, index: int, start: int) -> int:
        """Keep walking (whole control periods) until state ``index`` is recorded."""
        sim, ctrl = self._sim, self._ctrl
        i = start
        try:
            while i < index:
                for _ in range(self._n):
                    sim.step(1)
                    i += 1
                    self._record_row(i)
                ctrl.update(sim)
                ctrl.pop_transitions()
        except SimulationDivergedError as exc:
            raise SectionNotReachedError(f"the simulation diverged: {exc}") from exc
        return i

    def _settle(self, strides: int) -> SectionTemplate:
        """Walk ``strides`` strides from the initial state; template = last heel strike."""
        sim, ctrl = self._sim, self._ctrl
        ctrl.reset(sim, self._spec.rng())
        ctrl.pop_transitions()
        det: _Detection | None = None
        # A few spare strides in case the last one has no clean touchdown to time it by.
        for k in range(strides + 5):
            det = self._run_to_heel_strike(self._max_stride_s)
            if k + 1 >= strides and det.touchdown is not None:
                break
        assert det is not None
        if det.touchdown is None:
            raise SectionNotReachedError(
                "no left heel strike with a clean touchdown (the left foot's clearance "
                f"crossing zero within {_TOUCHDOWN_WINDOW_STEPS} ms before the detection) "
                f"in {strides + 5} strides"
            )
        row = self._rows[det.step]
        return SectionTemplate(
            physics_state=sim.get_state(),
            controller_snapshot=ctrl.snapshot(),
            actuator_biasprm=sim.model.actuator_biasprm.copy(),
            base_x_m=float(row[0]),
            detection_delay_s=(det.step - det.touchdown) * self._dt,
            section_state=self._section_from_row(row),
            time_s=sim.time_s,
        )


# ============================================================================ parallel


def _pool(
    workers: int,
    initializer: Callable[..., None] | None = None,
    initargs: tuple[Any, ...] = (),
) -> ProcessPoolExecutor:
    # fork: workers inherit the imported modules (fast start); the spawn default of
    # other platforms works too since everything sent to workers is picklable.
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else None)
    return ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=initializer, initargs=initargs
    )


Progress = Callable[[str], None]
"""Receives one line per finished sweep item (e.g. to print on stderr)."""


def _map_parallel(
    func: Callable[[_T], _R],
    items: Sequence[_T],
    workers: int,
    progress: Progress | None = None,
    describe: Callable[[_R], str] = str,
) -> list[_R]:
    """``[func(i) for i in items]``, over ``workers`` processes when more than one.

    ``progress`` gets ``describe(result)`` as each item finishes (in completion order).
    """
    out: list[_R | None] = [None] * len(items)
    total = len(items)
    if workers <= 1 or total <= 1:
        for k, item in enumerate(items):
            out[k] = func(item)
            if progress is not None:
                progress(f"{k + 1}/{total} {describe(out[k])}")  # type: ignore[arg-type]
    else:
        with _pool(min(workers, total)) as pool:
            futures = {pool.submit(func, item): k for k, item in enumerate(items)}
            for done, fut in enumerate(as_completed(futures), start=1):
                out[futures[fut]] = fut.result()
                if progress is not None:
                    progress(f"{done}/{total} {describe(fut.result())}")
    return out  # type: ignore[return-value]


_WORKER_MAP: StrideMap | None = None


def _init_map_worker(spec: WalkerSpec, template: SectionTemplate, max_stride_s: float) -> None:
    global _WORKER_MAP
    _WORKER_MAP = StrideMap(spec, template, max_stride_s=max_stride_s)


def _evaluate_in_worker(x: np.ndarray) -> StrideOutcome | SectionNotReachedError:
    assert _WORKER_MAP is not None, "worker not initialised"
    try:
        return _WORKER_MAP.evaluate(x)
    except SectionNotReachedError as exc:
        return exc


def evaluate_points(
    stride_map: StrideMap, points: Sequence[npt.ArrayLike], workers: int = 1
) -> list[StrideOutcome | SectionNotReachedError]:
    """Apply the map to many section states, in parallel over ``workers`` processes.

    Each worker builds its own walker from ``stride_map.spec`` and restarts from the same
    template, so the results do not depend on ``workers``.

    Returns:
        One :class:`StrideOutcome` per point, in order, or the
        :class:`~ca_biped.exceptions.SectionNotReachedError` of a stride that failed.
    """
    workers = _check_positive_int("workers", workers)
    xs = [np.asarray(p, dtype=float) for p in points]
    if workers <= 1 or len(xs) <= 1:
        out: list[StrideOutcome | SectionNotReachedError] = []
        for x in xs:
            try:
                out.append(stride_map.evaluate(x))
            except SectionNotReachedError as exc:
                out.append(exc)
        return out
    args = (stride_map.spec, stride_map.template, stride_map.max_stride_s)
    n = min(workers, len(xs))
    with _pool(n, _init_map_worker, args) as pool:
        # Contiguous chunks: a worker's strides then share its caches.
        return list(pool.map(_evaluate_in_worker, xs, chunksize=max(1, len(xs) // (4 * n))))


# ============================================================================ analysis


def _check_eps_values(eps_values: Sequence[float]) -> tuple[float, ...]:
    sizes = tuple(eps_values)
    if not sizes:
        raise ConfigError("eps_values must contain at least one perturbation size, got none")
    for e in sizes:
        if isinstance(e, bool) or not isinstance(e, (int, float)):
            raise ConfigError(f"perturbation sizes must be numbers, got {e!r} in {sizes}")
        if not (math.isfinite(e) and e > 0.0):
            raise ConfigError(
                f"perturbation sizes must be finite and > 0 [m, rad, m/s, rad/s], got {e!r} "
                f"in {sizes}"
            )
    return tuple(float(e) for e in sizes)


def _settle_on_map(
    stride_map: StrideMap,
    x0: npt.ArrayLike | None,
    tol: float,
    max_iter: int,
    keep_going: bool = False,
) -> tuple[FixedPointResult, np.ndarray, str | None]:
    """:func:`find_gait_fixed_point` that also returns every iterate, ``(k, n)``.

    With ``keep_going``, a stride that falls ends the iteration instead of raising (when
    at least one stride completed): the result is then not converged, and the third
    item says why the iteration stopped.
    """
    start = stride_map.template.section_state if x0 is None else x0
    iterates: list[np.ndarray] = []
    outputs: list[np.ndarray] = []

    def recording_map(x: np.ndarray) -> np.ndarray:
        iterates.append(x.copy())
        y = stride_map(x)
        outputs.append(y)
        return y

    stopped = None
    try:
        fp = find_fixed_point(recording_map, start, tol=tol, max_iter=max_iter, method="iterate")
    except SectionNotReachedError as exc:
        if not keep_going or not outputs:
            raise
        stopped = f"iteration {len(iterates)} of the return map fell: {exc}"
        evaluations = len(iterates)
        iterates = iterates[: len(outputs)]  # the last input fell
        history = np.array([np.linalg.norm(y - x) for x, y in zip(iterates, outputs, strict=True)])
        fp = FixedPointResult(
            iterates[-1].copy(), float(history[-1]), len(history), False, history, evaluations
        )
    if not fp.converged:
        # The last iterate is no better than any other when the map does not settle;
        # linearise where successive section states came closest instead.
        best = int(np.argmin(fp.history))
        fp = fp._replace(x_star=iterates[best].copy(), residual=float(fp.history[best]))
    return fp, np.array(iterates), stopped


def find_gait_fixed_point(
    stride_map: StrideMap,
    x0: npt.ArrayLike | None = None,
    *,
    tol: float = 1e-6,
    max_iter: int = 60,
) -> FixedPointResult:
    """Let the gait settle on the return map: ``x_{k+1} = P(x_k)`` from the template.

    The walker has already walked ``settle_strides`` strides in :class:`StrideMap`; this
    iterates the restart map itself (:func:`ca_biped.analysis.floquet.find_fixed_point`, method
    ``"iterate"``), so the fixed point is one of the map that is differentiated, not of a
    rollout whose tick grid drifts against the stride.

    Args:
        stride_map: The return map.
        x0: Start; the template's section state when None.
        tol: Stop when ``||P(x) - x||_2 < tol`` (mixed units: m, rad, m/s, rad/s).
        max_iter: Map applications at most.

    Returns:
        The :class:`~ca_biped.analysis.floquet.FixedPointResult`; its ``history`` is the distance
        between successive section states. When it did not converge (``converged``
        False), ``x_star`` is the iterate with the smallest distance to its successor,
        and ``residual`` that distance.

    Raises:
        ConfigError: Bad ``x0``, ``tol`` or ``max_iter``.
        SectionNotReachedError: A stride fell.
    """
    return _settle_on_map(stride_map, x0, tol, max_iter)[0]


class FloquetEstimate(NamedTuple):
    """Floquet multipliers of the return map at one point, for several sizes.

    Attributes:
        report: Central differences through :func:`ca_biped.analysis.floquet.floquet_analysis`.
        base: The map applied to the point itself.
        mode_switch_columns: Per size, the section coordinates (indices into
            :data:`SECTION_LABELS`) whose + or - perturbation changed the stride's
            discrete course (CA events or their ticks, contact switching steps; see
            :class:`StrideOutcome`). There the central difference straddles a switch: it
            measures a jump, not a slope, and grows like 1/eps.
        consistent: Per size, multipliers from a Jacobian that uses, column by column,
            only strides with the base's event sequence: central where both sides
            qualify, one-sided (O(eps)) where one does, and the perturbation divided by
            10 (up to :data:`CONSISTENT_REFINEMENTS` times) where neither does. The
            Jacobian of the smooth piece of the map that contains the point.
        unresolved_columns: Per size, columns left as central differences across a
            switch even after refinement.
        wall_s: Wall time of the strides [s].
        evaluations: Strides simulated.
    """

    report: FloquetReport
    base: StrideOutcome
    mode_switch_columns: tuple[tuple[int, ...], ...]
    consistent: tuple[FloquetResult, ...]
    unresolved_columns: tuple[tuple[int, ...], ...]
    wall_s: float
    evaluations: int


CONSISTENT_REFINEMENTS = 3
"""Times a column's perturbation is divided by 10 when both of its strides switch mode."""


def _ok(o: StrideOutcome | SectionNotReachedError, base: StrideOutcome) -> TypeGuard[StrideOutcome]:
    """Same discrete course as the base stride: CA events at the same ticks, contacts
    switched at the same physics steps."""
    return isinstance(o, StrideOutcome) and o.events == base.events and o.contacts == base.contacts


def _consistent_jacobians(
    stride_map: StrideMap,
    x: np.ndarray,
    sizes: tuple[float, ...],
    base: StrideOutcome,
    pairs: list[list[list[StrideOutcome | SectionNotReachedError]]],
    workers: int,
) -> tuple[list[np.ndarray], list[np.ndarray], list[tuple[int, ...]], int]:
    """Column-wise switch-free differences; see :class:`FloquetEstimate`."""
    n = x.size
    steps = [np.full(n, e) for e in sizes]
    extra = 0
    for _ in range(CONSISTENT_REFINEMENTS):
        todo = [
            (s, j)
            for s in range(len(sizes))
            for j in range(n)
            if not (_ok(pairs[s][j][0], base) or _ok(pairs[s][j][1], base))
        ]
        if not todo:
            break
        points = []
        for s, j in todo:
            steps[s][j] /= 10.0
            for sign in (1.0, -1.0):
                p = x.copy()
                p[j] += sign * steps[s][j]
                points.append(p)
        outs = evaluate_points(stride_map, points, workers)
        extra += len(points)
        for k, (s, j) in enumerate(todo):
            pairs[s][j] = [outs[2 * k], outs[2 * k + 1]]
    jacobians, unresolved = [], []
    for s in range(len(sizes)):
        jac = np.empty((n, n))
        bad = []
        for j in range(n):
            h = steps[s][j]
            # Divide by the steps represented in floating point, as floquet does.
            up, down, width = (x[j] + h) - x[j], x[j] - (x[j] - h), (x[j] + h) - (x[j] - h)
            plus, minus = pairs[s][j]
            p_state = plus.section_state if _ok(plus, base) else None
            m_state = minus.section_state if _ok(minus, base) else None
            if p_state is not None and m_state is not None:
                jac[:, j] = (p_state - m_state) / width
            elif p_state is not None:
                jac[:, j] = (p_state - base.section_state) / up
            elif m_state is not None:
                jac[:, j] = (base.section_state - m_state) / down
            elif isinstance(plus, StrideOutcome) and isinstance(minus, StrideOutcome):
                # Both sides switch even at the smallest step: keep the central
                # difference and say so.
                bad.append(j)
                jac[:, j] = (plus.section_state - minus.section_state) / width
            else:
                raise SectionNotReachedError(
                    f"perturbed strides of {SECTION_LABELS[j]} by +-{h:g} failed"
                )
        jacobians.append(jac)
        unresolved.append(tuple(bad))
    return jacobians, steps, unresolved, extra


def gait_floquet(
    stride_map: StrideMap,
    x_star: npt.ArrayLike,
    eps_values: Sequence[float] = DEFAULT_EPS_VALUES,
    *,
    workers: int = 1,
) -> FloquetEstimate:
    """Floquet multipliers at ``x_star`` by central differences, strides in parallel.

    Runs :func:`ca_biped.analysis.floquet.floquet_analysis` twice: first on a map that only records
    the perturbed states it asks for, then (after evaluating those states and ``x_star``
    with :func:`evaluate_points`) on the cached results. The same strides also give the
    switch-consistent estimate (see :class:`FloquetEstimate`).

    Args:
        stride_map: The return map.
        x_star: The point to linearise at (the fixed point), shape ``(17,)``.
        eps_values: Perturbation sizes, the same for every coordinate [m, rad, m/s, rad/s].
        workers: Processes for the strides.

    Raises:
        ConfigError: A perturbation size is not finite and > 0, or none is given.
        SectionNotReachedError: The stride from ``x_star`` or a perturbed one fell (no
            multipliers are computed from a fallen stride).
    """
    sizes = _check_eps_values(eps_values)
    _check_positive_int("workers", workers)
    x = np.array(x_star, dtype=float)
    wanted: list[np.ndarray] = []

    def record(p: np.ndarray) -> np.ndarray:
        wanted.append(p.copy())
        return np.zeros_like(p)

    floquet_analysis(record, x, sizes)
    start = time.perf_counter()
    outcomes = evaluate_points(stride_map, [x, *wanted], workers)
    base = outcomes[0]
    if isinstance(base, SectionNotReachedError):
        raise SectionNotReachedError(f"the stride from the linearisation point failed: {base}")
    cache = {p.tobytes(): o for p, o in zip(wanted, outcomes[1:], strict=True)}

    def lookup(p: np.ndarray) -> np.ndarray:
        o = cache[p.tobytes()]
        if isinstance(o, SectionNotReachedError):
            raise SectionNotReachedError(f"a perturbed stride failed: {o}")
        return o.section_state

    report = floquet_analysis(lookup, x, sizes)
    # floquet_analysis asks, per size and column j, for x + eps e_j, then x - eps e_j.
    n = x.size
    pairs = [
        [list(outcomes[1 + 2 * (s * n + j) : 3 + 2 * (s * n + j)]) for j in range(n)]
        for s in range(len(sizes))
    ]
    switches = tuple(
        tuple(j for j in range(n) if not all(_ok(o, base) for o in pairs[s][j]))
        for s in range(len(sizes))
    )
    jacs, steps, unresolved, extra = _consistent_jacobians(
        stride_map, x, sizes, base, pairs, workers
    )
    consistent = []
    for jac, h in zip(jacs, steps, strict=True):
        lam = floquet_multipliers(jac)
        top = float(np.abs(lam[0]))
        consistent.append(FloquetResult(lam, top, h, jac, top < 1.0))
    wall = time.perf_counter() - start
    return FloquetEstimate(
        report, base, switches, tuple(consistent), tuple(unresolved), wall, len(outcomes) + extra
    )


class GaitStability(NamedTuple):
    """Fixed point and Floquet multipliers of a walker's gait (:func:`analyse_gait`).

    Attributes:
        fixed_point: The settling iteration on the return map.
        iterates: Every section state the iteration visited, ``(k, 17)``.
        floquet: The multipliers at ``fixed_point.x_star``.
        empirical: Least-squares multipliers of the iterates (:func:`empirical_floquet`),
            None when the iteration converged (the iterates then carry no spread) or was
            too short.
        eps_values: The perturbation sizes [m, rad, m/s, rad/s].
        workers: Processes used for the Jacobians.
        iteration_error: Why the settling iteration stopped early (a stride of the
            iterated map fell), else None.
    """

    fixed_point: FixedPointResult
    iterates: np.ndarray
    floquet: FloquetEstimate
    empirical: np.ndarray | None
    eps_values: tuple[float, ...]
    workers: int
    iteration_error: str | None = None

    @property
    def max_abs(self) -> float:
        """Largest switch-consistent multiplier magnitude, median over perturbation sizes.

        Where no perturbed stride switches, this is the central-difference value.
        """
        return float(np.median([r.max_abs for r in self.floquet.consistent]))

    @property
    def is_stable(self) -> bool:
        """Orbitally stable: a converged fixed point, and at every perturbation size all
        switch-consistent multipliers inside the unit circle with no column unresolved."""
        est = self.floquet
        return bool(
            self.fixed_point.converged
            and all(r.is_stable for r in est.consistent)
            and not any(est.unresolved_columns)
        )

    @property
    def map_evaluations(self) -> int:
        """Strides simulated for the fixed point and the Jacobians (settling excluded)."""
        return self.fixed_point.map_evaluations + self.floquet.evaluations


def analyse_gait(
    spec: WalkerSpec | None = None,
    *,
    eps_values: Sequence[float] = DEFAULT_EPS_VALUES,
    workers: int = 1,
    settle_strides: int = 20,
    tol: float = 1e-6,
    max_iter: int = 60,
    stride_map: StrideMap | None = None,
) -> GaitStability:
    """Settle, find the fixed point of the return map and its Floquet multipliers.

    Multipliers are computed also when the iteration did not converge, at the iterate
    closest to its successor; they then describe the map's linearisation there, not a
    periodic gait, and ``is_stable`` is False. A stride of the iteration that falls ends
    the iteration (``iteration_error``); a perturbed stride that falls raises.

    Args:
        spec: The walker (ignored when ``stride_map`` is given).
        eps_values: Perturbation sizes for the Jacobians [m, rad, m/s, rad/s].
        workers: Processes for the Jacobians.
        settle_strides: Strides walked before the first section.
        tol: Fixed-point tolerance on ``||P(x) - x||_2``.
        max_iter: Map applications for the fixed point at most.
        stride_map: Reuse an existing map (and its template).

    Raises:
        ConfigError: Bad perturbation sizes (checked before any stride is run), tol,
            max_iter or workers.
        SectionNotReachedError: The walker fell while settling, iterating or in a
            perturbed stride.
        ModelError: The spec does not build (e.g. a slope outside the valid range).
    """
    sizes = _check_eps_values(eps_values)
    _check_positive_int("workers", workers)
    smap = stride_map if stride_map is not None else StrideMap(spec, settle_strides=settle_strides)
    fp, iterates, stopped = _settle_on_map(smap, None, tol, max_iter, keep_going=True)
    estimate = gait_floquet(smap, fp.x_star, sizes, workers=workers)
    empirical = None
    if not fp.converged and len(iterates) >= iterates.shape[1] + 2:
        empirical = empirical_floquet(iterates)
    return GaitStability(fp, iterates, estimate, empirical, sizes, workers, stopped)


def empirical_floquet(section_states: npt.ArrayLike) -> np.ndarray:
    """Floquet multipliers of a sequence of stride states by least squares.

    Fits ``S_{k+1} - S_mean = J (S_k - S_mean)`` over consecutive section states and
    returns the eigenvalues of ``J`` by decreasing magnitude. This is the estimator used
    for human walking, where strides never repeat exactly (Hurmuzlu & Basdogan 1994;
    Dingwell & Kang 2007); here it complements the finite-difference multipliers when the
    walker wanders around, rather than on, a fixed point. Coordinates are scaled to unit
    variance first so that m and rad/s weigh alike (eigenvalues are unchanged by scaling).

    Args:
        section_states: ``(k, n)`` section states of ``k`` consecutive strides.

    Raises:
        NotEnoughDataError: Fewer than ``n + 2`` strides (the fit would be underdetermined).
    """
    from ca_biped.exceptions import NotEnoughDataError

    s = np.asarray(section_states, dtype=float)
    if s.ndim != 2 or s.shape[0] < s.shape[1] + 2:
        raise NotEnoughDataError(
            f"need a (k, n) array with k >= n + 2 strides, got shape {s.shape}"
        )
    centred = s - s.mean(axis=0)
    scale = centred.std(axis=0)
    scale[scale == 0.0] = 1.0
    z = centred / scale
    a, b = z[:-1], z[1:]
    # b = a J^T in the least-squares sense.
    jt = np.linalg.lstsq(a, b, rcond=None)[0]
    return floquet_multipliers(jt.T)


# ============================================================================ walking


class WalkResult(NamedTuple):
    """Outcome of :func:`walk_strides`.

    Attributes:
        walked: Completed the requested strides without falling.
        strides: Left strides completed (left heel strikes after the start).
        duration_s: Simulated time [s].
        speed_mps: Mean forward (horizontal) speed of the hips after the first two
            strides [m/s]; nan with fewer than four strides.
        reason: Why the walk ended ("completed", the fall, a stall).
        hip_angle_rad: Left hip angle over the last strides (for limit-cycle plots) [rad].
        hip_rate_radps: Left hip angular velocity over the same samples [rad/s].
        section_states: Section states at the left heel strike ticks, ``(strides, 17)``.
    """

    walked: bool
    strides: int
    duration_s: float
    speed_mps: float
    reason: str
    hip_angle_rad: np.ndarray
    hip_rate_radps: np.ndarray
    section_states: np.ndarray


def walk_strides(
    spec: WalkerSpec | None = None, strides: int = 30, *, keep_strides: int = 5
) -> WalkResult:
    """Walk from the controller's initial state until ``strides`` left strides or a fall.

    Args:
        spec: The walker; the default on flat ground when None.
        strides: Left strides (heel strike to heel strike) required (>= 1).
        keep_strides: Strides at the end whose hip trajectory is returned.

    Raises:
        ModelError: The spec does not build.
    """
    spec = spec if spec is not None else WalkerSpec()
    _check_positive_int("strides", strides)
    _check_positive_int("keep_strides", keep_strides)
    sim, ctrl = spec.build()
    ctrl.reset(sim, spec.rng())
    ctrl.pop_transitions()
    n = ctrl.control_period_steps
    limit_s = 2.5 * ctrl.config.period_s * (strides + 1)
    hip = sim.joint_index("left_hip")
    q, qd = sim.joint_angles_view, sim.joint_velocities_view
    tan = math.tan(math.radians(sim.slope_deg))
    hs_t: list[float] = []
    hs_x: list[float] = []
    hs_tick: list[int] = []
    sections: list[np.ndarray] = []
    angles: list[float] = []
    rates: list[float] = []
    reason = "completed"
    fell = False
    while len(hs_t) < strides:
        try:
            sim.step(n)
        except SimulationDivergedError as exc:
            fell, reason = True, str(exc)
            break
        down = FallCheck(sim)()
        if down is not None:
            fell, reason = True, down
            break
        ctrl.update(sim)
        angles.append(float(q[hip]))
        rates.append(float(qd[hip]))
        if any(_is_left_heel_strike(tr) for tr in ctrl.pop_transitions()):
            d = sim.data
            hs_t.append(sim.time_s)
            hs_x.append(float(d.qpos[0]))
            hs_tick.append(len(angles) - 1)
            sec = np.concatenate([[d.qpos[1] - tan * d.qpos[0]], d.qpos[2:], d.qvel])
            sections.append(sec)
        if sim.time_s > limit_s:
            reason = f"stalled: {len(hs_t)} strides in {sim.time_s:.1f} s"
            break
    walked = not fell and len(hs_t) >= strides
    speed = math.nan
    if len(hs_t) >= 4:
        speed = (hs_x[-1] - hs_x[2]) / (hs_t[-1] - hs_t[2])
    start = hs_tick[-keep_strides - 1] if len(hs_tick) > keep_strides else 0
    return WalkResult(
        walked,
        len(hs_t),
        sim.time_s,
        float(speed),
        reason,
        np.array(angles[start:]),
        np.array(rates[start:]),
        np.array(sections).reshape(-1, len(SECTION_LABELS)),
    )


# ============================================================================ pushes


class _Settled(NamedTuple):
    sim: Simulation
    ctrl: CAWalkingController
    state: np.ndarray
    snapshot: dict[str, Any]
    biasprm: np.ndarray
    time_s: float
    stride_s: float


def _settle_for_pushes(spec: WalkerSpec, settle_strides: int) -> _Settled:
    sim, ctrl = spec.build()
    ctrl.reset(sim, spec.rng())
    ctrl.pop_transitions()
    n = ctrl.control_period_steps
    limit = 2.5 * ctrl.config.period_s * (settle_strides + 1)
    times: list[float] = []
    try:
        while len(times) < settle_strides:
            sim.step(n)
            down = FallCheck(sim)()
            if down is not None:
                raise SectionNotReachedError(f"the walker fell before the push: {down}")
            ctrl.update(sim)
            if any(_is_left_heel_strike(tr) for tr in ctrl.pop_transitions()):
                times.append(sim.time_s)
            if sim.time_s > limit:
                raise SectionNotReachedError(
                    f"only {len(times)} strides in {sim.time_s:.1f} s before the push"
                )
    except SimulationDivergedError as exc:
        raise SectionNotReachedError(f"the simulation diverged before the push: {exc}") from exc
    recent = np.diff(times[-4:]) if len(times) >= 2 else np.array([ctrl.config.period_s])
    return _Settled(
        sim,
        ctrl,
        sim.get_state(),
        ctrl.snapshot(),
        sim.model.actuator_biasprm.copy(),
        sim.time_s,
        float(np.mean(recent)),
    )


def _push_trial(
    st: _Settled, force_n: float, phase: float, duration_s: float, recovery_strides: int
) -> bool:
    """Restore the settled heel strike, push at ``phase`` of the stride, recover?"""
    sim, ctrl = st.sim, st.ctrl
    sim.model.actuator_biasprm[:] = st.biasprm
    sim.set_state(st.state)
    ctrl.restore(st.snapshot)
    start = st.time_s + phase * st.stride_s
    sim.set_push(Push(force_n, start, duration_s) if force_n != 0.0 else None)
    end = start + duration_s
    n = ctrl.control_period_steps
    limit = end + 2.5 * ctrl.config.period_s * (recovery_strides + 1)
    after = 0
    try:
        while after < recovery_strides:
            sim.step(n)
            if FallCheck(sim)() is not None:
                return False
            ctrl.update(sim)
            for tr in ctrl.pop_transitions():
                if _is_left_heel_strike(tr) and sim.time_s > end:
                    after += 1
            if sim.time_s > limit:
                return False
    except SimulationDivergedError:
        return False
    finally:
        sim.set_push(None)
    return True


class PushThreshold(NamedTuple):
    """Largest push survived at one point of the gait cycle, in one direction.

    Attributes:
        phase: Push onset as a fraction of the left stride after its heel strike.
        direction: +1 forward, -1 backward.
        max_force_n: Largest force magnitude survived (bisection's lower bracket) [N];
            nan if the walker did not even survive without a push.
        impulse_ns: ``max_force_n * duration`` [N*s].
        upper_n: Smallest force magnitude seen to fail [N] (inf if none did).
        saturated: The upper search bound itself was survived.
        trials: Rollouts run.
    """

    phase: float
    direction: int
    max_force_n: float
    impulse_ns: float
    upper_n: float
    saturated: bool
    trials: int


class _PushTask(NamedTuple):
    spec: WalkerSpec
    phase: float
    direction: int
    max_force_n: float
    iterations: int
    duration_s: float
    settle_strides: int
    recovery_strides: int


def _run_push_task(task: _PushTask) -> PushThreshold:
    st = _settle_for_pushes(task.spec, task.settle_strides)

    def ok(force: float) -> bool:
        return _push_trial(
            st, task.direction * force, task.phase, task.duration_s, task.recovery_strides
        )

    trials = 1
    if not ok(0.0):
        return PushThreshold(task.phase, task.direction, math.nan, math.nan, 0.0, False, trials)
    trials += 1
    if ok(task.max_force_n):
        f = task.max_force_n
        return PushThreshold(
            task.phase, task.direction, f, f * task.duration_s, math.inf, True, trials
        )
    lo, hi = 0.0, task.max_force_n
    for _ in range(task.iterations):
        mid = 0.5 * (lo + hi)
        trials += 1
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return PushThreshold(task.phase, task.direction, lo, lo * task.duration_s, hi, False, trials)


def push_threshold(
    spec: WalkerSpec | None = None,
    phase: float = 0.0,
    direction: int = 1,
    *,
    max_force_n: float = 1000.0,
    iterations: int = 8,
    duration_s: float = 0.2,
    settle_strides: int = 10,
    recovery_strides: int = 5,
) -> PushThreshold:
    """Largest horizontal trunk push survived at one phase, by bisection on the force.

    The walker settles for ``settle_strides`` strides; every trial restores that left
    heel strike, pushes at ``phase`` of the mean stride time after it for ``duration_s``,
    and survives if ``recovery_strides`` left strides follow the push without a fall.
    Survival need not be monotonic in the force; bisection reports one boundary.

    Raises:
        ConfigError: Bad phase (outside [0, 1)), direction (not +-1), force bound,
            iterations or duration.
        SectionNotReachedError: The walker fell while settling.
    """
    task = _push_task(
        spec,
        phase,
        direction,
        max_force_n,
        iterations,
        duration_s,
        settle_strides,
        recovery_strides,
    )
    return _run_push_task(task)


def _push_task(
    spec: WalkerSpec | None,
    phase: float,
    direction: int,
    max_force_n: float,
    iterations: int,
    duration_s: float,
    settle_strides: int,
    recovery_strides: int,
) -> _PushTask:
    if not (isinstance(phase, (int, float)) and 0.0 <= phase < 1.0):
        raise ConfigError(f"push phase must be a fraction of the stride in [0, 1), got {phase!r}")
    if direction not in (1, -1):
        raise ConfigError(
            f"push direction must be +1 (forward) or -1 (backward), got {direction!r}"
        )
    max_force_n = _check_positive("max_force_n", max_force_n, "N")
    if max_force_n > C.MAX_ABS_PUSH_N:
        raise ConfigError(f"max_force_n must be <= {C.MAX_ABS_PUSH_N} N, got {max_force_n!r}")
    _check_positive_int("iterations", iterations, 0)
    duration_s = _check_positive("duration_s", duration_s, "s")
    _check_positive_int("settle_strides", settle_strides)
    _check_positive_int("recovery_strides", recovery_strides)
    return _PushTask(
        spec if spec is not None else WalkerSpec(),
        float(phase),
        int(direction),
        max_force_n,
        iterations,
        duration_s,
        settle_strides,
        recovery_strides,
    )


def push_recovery_basin(
    spec: WalkerSpec | None = None,
    *,
    phases: Sequence[float] = DEFAULT_PUSH_PHASES,
    directions: Sequence[int] = (1, -1),
    max_force_n: float = 1000.0,
    iterations: int = 8,
    duration_s: float = 0.2,
    settle_strides: int = 10,
    recovery_strides: int = 5,
    workers: int = 1,
    progress: Progress | None = None,
) -> list[PushThreshold]:
    """:func:`push_threshold` at every phase and direction, in parallel.

    ``progress`` receives a line per finished (phase, direction).

    Returns:
        One :class:`PushThreshold` per (phase, direction), phases outermost.
    """
    _check_positive_int("workers", workers)
    tasks = [
        _push_task(
            spec, p, d, max_force_n, iterations, duration_s, settle_strides, recovery_strides
        )
        for p in phases
        for d in directions
    ]
    if not tasks:
        raise ConfigError("push_recovery_basin needs at least one phase and one direction")
    return _map_parallel(_run_push_task, tasks, workers, progress, _describe_push)


def survives_push(
    spec: WalkerSpec | None = None,
    force_n: float = 100.0,
    phases: Sequence[float] = DEFAULT_PUSH_PHASES,
    *,
    duration_s: float = 0.2,
    settle_strides: int = 10,
    recovery_strides: int = 5,
) -> list[bool]:
    """Whether one push of ``force_n`` (signed, forward positive) is survived at each phase.

    Raises:
        ConfigError: Bad phase or duration.
        SectionNotReachedError: The walker fell while settling.
    """
    for p in phases:
        _push_task(spec, p, 1, 1.0, 0, duration_s, settle_strides, recovery_strides)
    Push(force_n, 0.0, duration_s)  # validates the force
    st = _settle_for_pushes(spec if spec is not None else WalkerSpec(), settle_strides)
    return [_push_trial(st, float(force_n), p, duration_s, recovery_strides) for p in phases]


# ============================================================================ sweeps


class SlopeResult(NamedTuple):
    """One slope of :func:`sweep_slopes`.

    Attributes:
        slope_deg: Terrain slope [deg], uphill positive.
        walk: The walk from the initial state (None if the model did not build).
        stability: Fixed point and multipliers (None where it does not walk, or when
            skipped or failed; then ``error`` says why).
        error: Why there is no walk or no stability result, else None.
    """

    slope_deg: float
    walk: WalkResult | None
    stability: GaitStability | None
    error: str | None


class _StabilityTask(NamedTuple):
    spec: WalkerSpec
    strides: int
    eps_values: tuple[float, ...]
    floquet: bool
    settle_strides: int
    tol: float
    max_iter: int


def _walk_and_analyse(task: _StabilityTask) -> tuple[WalkResult, GaitStability | None, str | None]:
    walk = walk_strides(task.spec, task.strides)
    if not walk.walked:
        return walk, None, f"does not walk {task.strides} strides: {walk.reason}"
    if not task.floquet:
        return walk, None, None
    try:
        stab = analyse_gait(
            task.spec,
            eps_values=task.eps_values,
            settle_strides=task.settle_strides,
            tol=task.tol,
            max_iter=task.max_iter,
        )
    except SectionNotReachedError as exc:
        return walk, None, f"no multipliers: {exc}"
    return walk, stab, None


def _describe_outcome(walk: WalkResult | None, stab: GaitStability | None, err: str | None) -> str:
    if walk is None:
        return f"error: {err}"
    text = f"walks {walk.strides} strides" if walk.walked else f"falls: {walk.reason}"
    if stab is not None:
        text += (
            f", max|lambda| {stab.floquet.report.results[0].max_abs:.3f} (switch-consistent "
            f"{stab.floquet.consistent[0].max_abs:.3f})"
        )
    elif walk.walked and err is not None:
        text += f", {err}"
    return text


def _describe_slope(r: SlopeResult) -> str:
    return f"slope {r.slope_deg:+g} deg: {_describe_outcome(r.walk, r.stability, r.error)}"


def _describe_variant(r: RobustnessResult) -> str:
    return f"{r.name}: {_describe_outcome(r.walk, r.stability, r.error)}"


def _describe_push(p: PushThreshold) -> str:
    side = "forward" if p.direction > 0 else "backward"
    return f"push {side} at {100 * p.phase:g} %: survives {p.max_force_n:.0f} N"


def _run_slope_task(task: _StabilityTask) -> SlopeResult:
    slope = task.spec.variant.slope_deg
    try:
        walk, stab, err = _walk_and_analyse(task)
    except ModelError as exc:
        return SlopeResult(slope, None, None, str(exc))
    return SlopeResult(slope, walk, stab, err)


def sweep_slopes(
    slopes_deg: Iterable[float] = range(-8, 9),
    *,
    controller: ControllerConfig | None = None,
    strides: int = 30,
    floquet: bool = True,
    eps_values: Sequence[float] = DEFAULT_EPS_VALUES,
    settle_strides: int = 20,
    tol: float = 1e-6,
    max_iter: int = 60,
    workers: int = 1,
    progress: Progress | None = None,
) -> list[SlopeResult]:
    """Walk ``strides`` strides on each slope (starting on it) and, where it walks, find
    the largest Floquet multiplier. Slopes run in parallel, one process each.

    A slope the model rejects (outside +-:data:`~ca_biped.constants.MAX_ABS_SLOPE_DEG`)
    is reported with its :class:`~ca_biped.exceptions.ModelError` message in ``error``.
    """
    _check_positive_int("workers", workers)
    tasks = []
    bad: dict[int, SlopeResult] = {}
    for k, s in enumerate(slopes_deg):
        try:
            spec = WalkerSpec(ModelVariant(slope_deg=float(s)), controller)
        except ModelError as exc:
            bad[k] = SlopeResult(float(s), None, None, str(exc))
            continue
        tasks.append(
            _StabilityTask(spec, strides, tuple(eps_values), floquet, settle_strides, tol, max_iter)
        )
    done = iter(_map_parallel(_run_slope_task, tasks, workers, progress, _describe_slope))
    return [bad[k] if k in bad else next(done) for k in range(len(tasks) + len(bad))]


class RobustnessResult(NamedTuple):
    """One model variant of :func:`sweep_parameters`.

    Attributes:
        name: E.g. ``"mass hat +10%"``.
        variant: The model variant.
        walk: The walk from the initial state.
        stability: Fixed point and multipliers (None where it does not walk or failed).
        error: Why a result is missing, else None.
    """

    name: str
    variant: ModelVariant
    walk: WalkResult | None
    stability: GaitStability | None
    error: str | None


def parameter_variants(delta: float = 0.1) -> list[tuple[str, ModelVariant]]:
    """Segment masses (each, and all together) and lengths (thigh, shank) scaled by
    ``1 +- delta``, on flat ground."""
    if not (isinstance(delta, (int, float)) and 0.0 < delta <= 0.5):
        raise ConfigError(f"delta must be a fraction in (0, 0.5], got {delta!r}")
    out: list[tuple[str, ModelVariant]] = []
    pct = round(100 * delta)
    segments = ("hat", *C.SEGMENT_BODIES)
    for sign in (1, -1):
        s = 1.0 + sign * delta
        tag = f"{'+' if sign > 0 else '-'}{pct}%"
        for seg in segments:
            out.append((f"mass {seg} {tag}", ModelVariant(mass_scale={seg: s})))
        out.append((f"mass all {tag}", ModelVariant(mass_scale=dict.fromkeys(segments, s))))
        for seg in ("thigh", "shank"):
            out.append((f"length {seg} {tag}", ModelVariant(length_scale={seg: s})))
    return out


def _run_variant_task(item: tuple[str, _StabilityTask]) -> RobustnessResult:
    name, task = item
    try:
        walk, stab, err = _walk_and_analyse(task)
    except ModelError as exc:
        return RobustnessResult(name, task.spec.variant, None, None, str(exc))
    return RobustnessResult(name, task.spec.variant, walk, stab, err)


def sweep_parameters(
    variants: Sequence[tuple[str, ModelVariant]] | None = None,
    *,
    controller: ControllerConfig | None = None,
    strides: int = 30,
    floquet: bool = True,
    eps_values: Sequence[float] = DEFAULT_EPS_VALUES,
    settle_strides: int = 20,
    tol: float = 1e-6,
    max_iter: int = 60,
    workers: int = 1,
    progress: Progress | None = None,
) -> list[RobustnessResult]:
    """Walk and analyse each model variant (default :func:`parameter_variants`), in
    parallel."""
    _check_positive_int("workers", workers)
    items = parameter_variants() if variants is None else list(variants)
    tasks = [
        (
            name,
            _StabilityTask(
                WalkerSpec(v, controller),
                strides,
                tuple(eps_values),
                floquet,
                settle_strides,
                tol,
                max_iter,
            ),
        )
        for name, v in items
    ]
    return _map_parallel(_run_variant_task, tasks, workers, progress, _describe_variant)
