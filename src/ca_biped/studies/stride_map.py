"""The Poincare return map of the walker at the left heel strike, and its fixed point.

The section and its coordinates are defined in :mod:`ca_biped.studies.sections`.

Restart (what :class:`StrideMap` does for a state ``x``): write back the physics state of
the template heel-strike tick (time, ctrl, warm start, actuator gains) with the template's
forward position and ``x`` for the other coordinates, restore the controller snapshot
taken at that tick, and run the controller's update once more at the same instant so the
first control period already reacts to ``x`` (it records no new event: the heel strike
is already in the snapshot). Then the walk runs through the one stepping loop
(:func:`~ca_biped.run.loop.run_loop`, the one fall check included) until the next left
heel strike.

Quantisation at the section, and what is done about it
------------------------------------------------------
The controller sees the heel strike only at a control tick (every 4 ms), from the force
sensed one physics step (1 ms) earlier. Reading the section state at the detection tick
would make the map jump by up to 4 ms of motion, in the middle of the impact, whenever a
perturbation moves the touchdown across a tick. The force itself is no better clock: on
MuJoCo's soft contact it jumps from 0 to hundreds of newtons in the first physics step of
contact, so interpolating the force threshold between two samples always lands at the
start of that step. Instead the touchdown instant ``t_td`` is interpolated linearly in the
*clearance* of the left foot (the lower of its heel and toe spheres above the floor
plane), which varies smoothly until contact. The restart, however, has to happen at a
tick (the controller only acts there), and a restart exactly at the touchdown would let
every central difference in height straddle the contact's activation step. So the
section is placed a fixed delay after the touchdown: ``tau*``, the delay between
touchdown and detection tick of the template stride. The restart state is a tick state
``tau*`` after its touchdown, and the map's output is the state at ``t_td + tau*`` of the
next stride, linearly interpolated between the two 1 ms physics states around it. For the
fixed point the two coincide; a perturbation that moves the next touchdown by ``dt`` moves
the output time with it, so the output no longer jumps by whole ticks. What remains
non-smooth is inside the simulator and the controller: the contact activates at whole
physics steps (1 ms), and every other event of the stride (right heel strike, both
toe-offs) still takes effect at a tick.

Each stride therefore records its discrete course: the CA transitions with the control
tick at which the controller acted on them, and the physics steps at which contact spheres
started or stopped penetrating the floor (:class:`StrideOutcome`). Strides with the same
course lie on the same smooth piece of the map (:mod:`ca_biped.studies.gait_floquet` uses
this).

Parallelism: :func:`evaluate_points` spreads strides over a pool from
:func:`ca_biped.studies.parallel.make_pool`; every worker builds its own walker from the
picklable :class:`~ca_biped.studies.walker.WalkerSpec` and :class:`SectionTemplate`, and
the map restores everything it depends on before each stride, so results are identical
for any number of workers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Final, NamedTuple

import mujoco
import numpy as np
import numpy.typing as npt

from ca_biped import constants as C
from ca_biped.analysis.floquet import FixedPointResult, find_fixed_point
from ca_biped.control.interface import GaitController
from ca_biped.control.walking import CAWalkingController, ControllerSnapshot
from ca_biped.exceptions import ConfigError, ModelError, SectionNotReachedError
from ca_biped.run.loop import BaseObserver, LoopOutcome, run_loop
from ca_biped.sim.simulation import Simulation
from ca_biped.studies.parallel import make_pool, validate_workers
from ca_biped.studies.resume import ResumedController, StopRun
from ca_biped.studies.sections import (
    SECTION_LABELS,
    SectionCoordinates,
    is_left_heel_strike,
)
from ca_biped.studies.walker import WalkerSpec, check_int, check_positive

__all__ = [
    "SectionTemplate",
    "StrideMap",
    "StrideOutcome",
    "evaluate_points",
    "find_gait_fixed_point",
    "iterate_map",
]

# Touchdown search window before the detection tick [physics steps]: three control
# periods cover the 1..5 ms between touchdown and detection with room to spare; a crossing
# further back is not the touchdown that the controller reacted to.
_TOUCHDOWN_WINDOW_STEPS: Final = 12
#: Contact spheres in the order of every clearance array and contact mask bit here.
SPHERE_ORDER: Final = (C.HEEL_GEOMS[0], C.TOE_GEOMS[0], C.HEEL_GEOMS[1], C.TOE_GEOMS[1])

Event = tuple[int, int, int, str]  # (control tick from the restart, leg, to_code, cause)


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
    controller_snapshot: ControllerSnapshot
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
            (physics steps from the restart; mask bits in :data:`SPHERE_ORDER`: left heel,
            left toe, right heel, right toe): when the simulator switched contacts.
        interpolated: Whether the touchdown was found in the foot clearance (else the
            output is the detection tick's state).
    """

    section_state: np.ndarray
    stride_time_s: float
    stride_length_m: float
    events: tuple[Event, ...]
    contacts: tuple[tuple[int, int], ...]
    interpolated: bool


class _Detection(NamedTuple):
    step: int  # state index of the detection tick in the stride buffers
    touchdown: float | None  # interpolated touchdown [state index units], None if not found
    events: tuple[Event, ...]
    contacts: tuple[tuple[int, int], ...]


class ContactSpheres:
    """Heights of the four contact spheres above the floor plane [m], in
    :data:`SPHERE_ORDER` (left heel, left toe, right heel, right toe).

    The floor is static, so its plane is read once.
    """

    def __init__(self, sim: Simulation) -> None:
        m = sim.model
        ids = [int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g)) for g in SPHERE_ORDER]
        if min(ids) < 0:
            raise ModelError(f"the model lacks a contact sphere; expected {SPHERE_ORDER}")
        sim.forward()
        self._sim = sim
        self._ids = np.array(ids)
        self._radii = m.geom_size[ids, 0].copy()
        self._normal = sim.floor_normal().copy()
        self._offset = float(sim.data.geom_xpos[sim.floor_geom_id] @ self._normal)

    def clearances_m(self) -> np.ndarray:
        """The four clearances, for the poses MuJoCo last computed (after ``mj_step``,
        those of the start of that step)."""
        pos = self._sim.data.geom_xpos[self._ids]
        return pos @ self._normal - self._offset - self._radii

    @staticmethod
    def left_foot_m(clearances: np.ndarray) -> float:
        """The left foot's clearance: the lower of its heel and toe [m]."""
        return float(min(clearances[0], clearances[1]))

    @staticmethod
    def mask(clearances: np.ndarray) -> int:
        """Bit k set when sphere k (:data:`SPHERE_ORDER`) penetrates the floor."""
        return sum(1 << k for k in range(4) if clearances[k] < 0.0)


class _SectionReached(StopRun):
    """The left heel strike was detected at this tick."""


class _StrideTooLong(StopRun):
    """A tick passed the stride's time budget without a left heel strike."""


class _StrideRecorder(BaseObserver):
    """Records every physics state of a stride into a :class:`StrideMap`'s buffers.

    Run at the physics rate (:class:`~ca_biped.studies.resume.ResumedController` with
    ``every_physics_step``): row ``i`` of the map's buffers is the state ``i`` physics steps
    after the start, clearance ``i`` the left foot's clearance in that state.

    Args:
        smap: The map whose buffers, coordinates and spheres to use.
        start: Index of the first state (already recorded when > 0).
        events: List to append the CA transitions to, or None to discard them.
        limit_steps: Raise :class:`_StrideTooLong` at the first tick at or past this many
            steps; None for no limit.
        stop_at_section: Raise :class:`_SectionReached` at the left heel strike.
    """

    def __init__(
        self,
        smap: StrideMap,
        start: int,
        events: list[Event] | None,
        limit_steps: int | None,
        stop_at_section: bool,
    ) -> None:
        self._map = smap
        self._n = smap.controller.control_period_steps
        self.i = start
        self.events = events
        self.contacts: list[tuple[int, int]] = []
        self._mask = -1
        self._limit = limit_steps
        self._stop = stop_at_section

    def on_start(self, sim: Simulation, controller: GaitController) -> None:
        if self.i == 0:
            self._map._coords.read_row(sim, self._map._rows[0])

    def on_control(
        self, sim: Simulation, controller: GaitController, transitions: list[Any]
    ) -> None:
        hit = False
        for tr in transitions:
            if self.events is not None:
                self.events.append((self.i // self._n, int(tr.leg), int(tr.to_code), tr.cause))
            hit = hit or is_left_heel_strike(tr)
        if hit and self._stop:
            raise _SectionReached
        i = self.i
        if self._limit is not None and i > 0 and i % self._n == 0 and i >= self._limit:
            raise _StrideTooLong

    def on_step(self, sim: Simulation, controller: GaitController) -> None:
        smap = self._map
        h = smap._spheres.clearances_m()
        smap._clearance[self.i] = ContactSpheres.left_foot_m(h)
        # Which spheres penetrate: MuJoCo activates a contact at whole steps, so a
        # perturbation that moves an activation by a step is a jump.
        now = ContactSpheres.mask(h)
        if now != self._mask:
            self.contacts.append((self.i, now))
            self._mask = now
        self.i += 1
        smap._coords.read_row(sim, smap._rows[self.i])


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
        check_int("settle_strides", settle_strides)
        self._sim, self._ctrl = self._spec.build()
        period = self._ctrl.config.period_s
        self._max_stride_s = (
            2.5 * period
            if max_stride_s is None
            else check_positive("max_stride_s", max_stride_s, "s")
        )
        self._dt = self._sim.timestep_s
        self._n = self._ctrl.control_period_steps
        self._coords = SectionCoordinates(self._sim)
        self._spheres = ContactSpheres(self._sim)
        cap = round(self._max_stride_s / self._dt) + 4 * self._n + _TOUCHDOWN_WINDOW_STEPS
        self._rows = np.empty((cap + 2, self._coords.row_size))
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

    @property
    def spheres(self) -> ContactSpheres:
        """The contact spheres whose clearances time the touchdown."""
        return self._spheres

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
        det = self._run_to_heel_strike(self._max_stride_s, self._restart(state))
        if det.touchdown is None:
            # No clean touchdown in the window (e.g. the foot was already down and the
            # controller saw a re-contact): fall back to the tick state.
            row = self._rows[det.step].copy()
            at = float(det.step)
        else:
            at = det.touchdown + tmpl.detection_delay_s / self._dt
            k = math.floor(at)
            self._extend_to(k + 1, det.step)
            frac = at - k
            row = (1.0 - frac) * self._rows[k] + frac * self._rows[k + 1]
        # The restart is tau* after its own touchdown, and the output tau* after the next
        # one, so the time between the two touchdowns is the output's time.
        return StrideOutcome(
            self._coords.from_row(row),
            at * self._dt,
            float(row[0] - tmpl.base_x_m),
            det.events,
            det.contacts,
            det.touchdown is not None,
        )

    # ----------------------------------------------------------------- internals
    def _restart(self, x: np.ndarray) -> list[Event]:
        sim, ctrl, tmpl = self._sim, self._ctrl, self._template
        # The gains in the model are whatever the last stride left; the physics after
        # set_state (actuator forces) depends on them, so put the template's back first.
        sim.model.actuator_biasprm[:] = tmpl.actuator_biasprm
        sim.set_push(None)
        sim.set_state(tmpl.physics_state)
        self._coords.write(sim, x, tmpl.base_x_m)
        sim.forward()
        ctrl.restore(tmpl.controller_snapshot)
        ctrl.update(sim)
        return [(0, int(tr.leg), int(tr.to_code), tr.cause) for tr in ctrl.pop_transitions()]

    def _loop(self, recorder: _StrideRecorder, steps: int, stop_on_fall: bool) -> LoopOutcome:
        """The one loop at the physics rate, from a tick the controller has acted on."""
        driver = ResumedController(self._ctrl, every_physics_step=True)
        return run_loop(
            self._sim, driver, observers=(recorder,), steps=steps, stop_on_fall=stop_on_fall
        )

    def _run_to_heel_strike(self, max_s: float, events: list[Event] | None = None) -> _Detection:
        """Run from the current (updated) tick to the next left heel strike, recording."""
        limit = round(max_s / self._dt)
        rec = _StrideRecorder(self, 0, [] if events is None else events, limit, True)
        try:
            outcome = self._loop(rec, limit + self._n + 1, stop_on_fall=True)
        except _SectionReached:
            assert rec.events is not None
            touchdown = self._find_touchdown(rec.i)
            return _Detection(rec.i, touchdown, tuple(rec.events), tuple(rec.contacts))
        except _StrideTooLong:
            raise SectionNotReachedError(
                f"no left heel strike within {max_s:.3f} s of the restart"
            ) from None
        if outcome.fell:
            raise SectionNotReachedError(
                f"the walker fell {outcome.steps * self._dt:.3f} s after the restart: "
                f"{outcome.reason}"
            )
        if outcome.termination == "diverged":
            raise SectionNotReachedError(f"the simulation diverged: {outcome.reason}")
        raise SectionNotReachedError(f"no left heel strike within {max_s:.3f} s of the restart")

    def _find_touchdown(self, index: int) -> float | None:
        """Interpolated last downward zero of the clearance before state ``index``."""
        h = self._clearance
        for k in range(index - 1, max(0, index - _TOUCHDOWN_WINDOW_STEPS), -1):
            if h[k - 1] > 0.0 >= h[k]:
                return (k - 1) + h[k - 1] / (h[k - 1] - h[k])
        return None

    def _extend_to(self, index: int, start: int) -> None:
        """Keep walking (whole control periods) until state ``index`` is recorded.

        No fall check: the states wanted are within a few ms after a heel strike.
        """
        if index <= start:
            return
        periods = -(-(index - start) // self._n)
        rec = _StrideRecorder(self, start, None, None, False)
        outcome = self._loop(rec, periods * self._n, stop_on_fall=False)
        if outcome.termination == "diverged":
            raise SectionNotReachedError(f"the simulation diverged: {outcome.reason}")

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
            section_state=self._coords.from_row(row),
            time_s=sim.time_s,
        )


# ============================================================================ parallel

_WORKER_MAP: StrideMap | None = None


def _init_map_worker(spec: WalkerSpec, template: SectionTemplate, max_stride_s: float) -> None:
    global _WORKER_MAP
    _WORKER_MAP = StrideMap(spec, template, max_stride_s=max_stride_s)


def _evaluate_one(smap: StrideMap, x: np.ndarray) -> StrideOutcome | SectionNotReachedError:
    try:
        return smap.evaluate(x)
    except SectionNotReachedError as exc:
        return exc


def _evaluate_in_worker(x: np.ndarray) -> StrideOutcome | SectionNotReachedError:
    assert _WORKER_MAP is not None, "worker not initialised"
    return _evaluate_one(_WORKER_MAP, x)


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
    workers = validate_workers(workers)
    xs = [np.asarray(p, dtype=float) for p in points]
    if workers <= 1 or len(xs) <= 1:
        return [_evaluate_one(stride_map, x) for x in xs]
    args = (stride_map.spec, stride_map.template, stride_map.max_stride_s)
    n = min(workers, len(xs))
    with make_pool(n, _init_map_worker, args) as pool:
        # Contiguous chunks: a worker's strides then share its caches.
        return list(pool.map(_evaluate_in_worker, xs, chunksize=max(1, len(xs) // (4 * n))))


# ============================================================================ fixed point


def iterate_map(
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
    iterates the restart map itself (:func:`ca_biped.analysis.floquet.find_fixed_point`,
    method ``"iterate"``), so the fixed point is one of the map that is differentiated,
    not of a rollout whose tick grid drifts against the stride.

    Args:
        stride_map: The return map.
        x0: Start; the template's section state when None.
        tol: Stop when ``||P(x) - x||_2 < tol`` (mixed units: m, rad, m/s, rad/s).
        max_iter: Map applications at most.

    Returns:
        The :class:`~ca_biped.analysis.floquet.FixedPointResult`; its ``history`` is the
        distance between successive section states. When it did not converge
        (``converged`` False), ``x_star`` is the iterate with the smallest distance to its
        successor, and ``residual`` that distance.

    Raises:
        ConfigError: Bad ``x0``, ``tol`` or ``max_iter``.
        SectionNotReachedError: A stride fell.
    """
    return iterate_map(stride_map, x0, tol, max_iter)[0]
