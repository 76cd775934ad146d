"""One rollout: build the simulation and controller, run the control loop, log, summarise.

The loop, per control tick (every ``controller.control_period_steps`` physics steps):

1. stop if the walker has fallen, the duration is reached or ``should_stop()`` says so;
2. ``controller.update(sim)``, drain ``controller.pop_transitions()``;
3. when logging: :meth:`~ca_biped.mcap_log.RolloutLogWriter.log_tick` (state at the log
   rate, CA phase changes and transitions at every tick);
4. ``sim.step(period)``; a :class:`~ca_biped.exceptions.SimulationDivergedError` ends the
   rollout with termination ``"diverged"``;
5. heel-strike detection on the new contact state.

Falling is a normal outcome, reported in :class:`RolloutResult`; so are interruption and
divergence. Any other exception propagates (and the partial log is removed).

Without logging, the loop adds only scalar reads of ``MjData`` to the controller's own cost:
no numpy allocation per tick, no telemetry, no centre-of-mass velocity.
"""

from __future__ import annotations

import functools
import math
import platform
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any, Final, NamedTuple

import mujoco
import numpy as np
import orjson

from ca_biped import __version__
from ca_biped import constants as C
from ca_biped.control_interface import GaitController
from ca_biped.controller import CAWalkingController
from ca_biped.controller_config import load_controller_config
from ca_biped.exceptions import ConfigError, SimulationDivergedError
from ca_biped.gait_metrics import EVENT_DEBOUNCE_S
from ca_biped.mcap_log import RolloutLogWriter
from ca_biped.model import default_model_path, model_sha256
from ca_biped.reference import SPEED_CLASSES
from ca_biped.simulation import Push, Simulation

__all__ = [
    "FALL_HIP_HEIGHT_M",
    "FALL_PITCH_RAD",
    "HEEL_STRIKE_DEBOUNCE_S",
    "SPEED_CLASSES",
    "TERMINATIONS",
    "HeelStrikeDetector",
    "RolloutOptions",
    "RolloutResult",
    "make_controller",
    "run_rollout",
]

#: How a rollout can end.
TERMINATIONS: Final = ("completed", "fell", "interrupted", "diverged")
#: Fall criteria: hips lower than this above the floor [m], or the trunk pitched further
#: than this [rad] (both from constants, shared with ca_biped.recording), or a geom other
#: than a foot's touching the floor.
FALL_HIP_HEIGHT_M: Final = C.FALL_HIP_HEIGHT_M
FALL_PITCH_RAD: Final = C.FALL_PITCH_RAD
#: A heel strike counts only after the foot was off the ground this long [s] (contact chatter
#: and small bounces after touch-down are not new steps).
HEEL_STRIKE_DEBOUNCE_S: Final = EVENT_DEBOUNCE_S  # same as the offline gait metrics [s]

# Contacts of non-foot geoms are only searched when the walker is already low or leaning:
# with the hips >= 0.8 m above the floor and |pitch| <= 0.5 rad the trunk capsule and the
# head of the shipped model are at least 0.6 m clear of it, so nothing is missed.
_CONTACT_SCAN_HIP_HEIGHT_M: Final = 0.8
_CONTACT_SCAN_PITCH_RAD: Final = 0.5
_PROGRESS_STEPS: Final = 200  # progress callbacks per rollout
_NOT_IN_LOG: Final = ("log_path", "log_bytes")  # unknown until the file is finished


def _check_number(name: str, value: object, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name} must be a number [{unit}], got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{name} = {value!r} is not finite; give a finite number [{unit}]")
    return float(value)


@dataclass(frozen=True)
class RolloutOptions:
    """What to simulate and where to log it.

    Attributes:
        duration_s: Simulated time to run [s], > 0.
        seed: Seed of the controller's random generator (``np.random.default_rng(seed)``),
            an int >= 0.
        slope_deg: Terrain slope [deg], uphill positive, within +-``MAX_ABS_SLOPE_DEG``.
        push: A push on the trunk, or None.
        speed_class: One of :data:`SPEED_CLASSES`.
        controller_config: Controller configuration file, or None for the defaults.
        log_rate_hz: Rate of the state channels [Hz]. ``None`` or 0 means *full rate*,
            which is every control tick: telemetry only exists at control ticks, so that is
            the finest rate there is. Otherwise the state is logged every ``k``-th control
            tick, ``k`` the nearest integer to control rate / ``log_rate_hz`` (halves round
            up, ``k >= 1``): sampling stays uniform, at the achievable rate nearest the
            request (100 Hz on a 250 Hz controller: every 3rd tick, 83.3 Hz; on a 200, 500
            or 1000 Hz controller exactly 100 Hz). The effective rate is the log's ``run``
            metadata ``log_rate_hz``. A rate above the control rate is an error.
        log_path: Log file (``*.mcap``), or None for no log.
        overwrite: Replace an existing log file.
    """

    duration_s: float = 20.0
    seed: int = 0
    slope_deg: float = 0.0
    push: Push | None = None
    speed_class: str = "Free"
    controller_config: Path | None = None
    log_rate_hz: float | None = 100.0
    log_path: Path | None = None
    overwrite: bool = False

    def __post_init__(self) -> None:
        duration = _check_number("duration_s", self.duration_s, "s")
        if duration <= 0:
            raise ConfigError(f"duration_s = {duration!r} is out of range; valid: > 0 s")
        seed = self.seed
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ConfigError(f"seed must be an integer >= 0, got {seed!r}")
        slope = _check_number("slope_deg", self.slope_deg, "deg")
        if abs(slope) > C.MAX_ABS_SLOPE_DEG:
            raise ConfigError(
                f"slope_deg = {slope!r} is out of range; valid: -{C.MAX_ABS_SLOPE_DEG} to "
                f"+{C.MAX_ABS_SLOPE_DEG} deg"
            )
        if self.push is not None and not isinstance(self.push, Push):
            raise ConfigError(f"push must be a Push or None, got {self.push!r}")
        if self.speed_class not in SPEED_CLASSES:
            raise ConfigError(
                f"speed_class {self.speed_class!r} is unknown; valid: {', '.join(SPEED_CLASSES)}"
            )
        for name in ("controller_config", "log_path"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, Path):
                raise ConfigError(f"{name} must be a pathlib.Path or None, got {value!r}")
        if self.controller_config is not None and not self.controller_config.is_file():
            raise ConfigError(f"controller config file not found: {self.controller_config}")
        if self.log_rate_hz is not None:
            rate = _check_number("log_rate_hz", self.log_rate_hz, "Hz")
            if rate < 0:
                raise ConfigError(
                    f"log_rate_hz = {rate!r} is out of range; valid: > 0 Hz, or 0/None for "
                    "every control tick"
                )
        if self.log_path is not None and self.log_path.name.endswith(".active"):
            raise ConfigError(
                f"log_path {self.log_path} ends in '.active', the suffix of unfinished logs"
            )

    @property
    def full_rate(self) -> bool:
        """True when the state is logged at every control tick."""
        return self.log_rate_hz is None or self.log_rate_hz == 0

    def log_interval_ticks(self, control_period_steps: int, timestep_s: float) -> int:
        """Control ticks between logged samples (see ``log_rate_hz``).

        Raises:
            ConfigError: ``log_rate_hz`` exceeds the control rate.
        """
        if self.full_rate:
            return 1
        assert self.log_rate_hz is not None
        control_rate_hz = 1.0 / (control_period_steps * timestep_s)
        ratio = control_rate_hz / self.log_rate_hz
        if ratio < 1.0 - 1e-9:
            raise ConfigError(
                f"log_rate_hz = {self.log_rate_hz!r} exceeds the control rate "
                f"{control_rate_hz:g} Hz; valid: up to {control_rate_hz:g} Hz, or 0/None "
                "for every control tick"
            )
        return max(1, math.floor(ratio + 0.5))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (file names only: paths differ between machines)."""
        push = self.push
        return {
            "duration_s": float(self.duration_s),
            "seed": int(self.seed),
            "slope_deg": float(self.slope_deg),
            "push": None
            if push is None
            else {"force_n": push.force_n, "start_s": push.start_s, "duration_s": push.duration_s},
            "speed_class": self.speed_class,
            "controller_config": None
            if self.controller_config is None
            else self.controller_config.name,
            "log_rate_hz": None if self.full_rate else float(self.log_rate_hz or 0.0),
        }


class RolloutResult(NamedTuple):
    """Outcome of a rollout."""

    strides: int  # completed gait cycles of the left leg (left heel strike to heel strike)
    distance_m: float  # base x travelled over the whole rollout [m]
    mean_speed_mps: float  # see run_rollout [m/s]
    duration_s: float  # simulated time actually run [s]
    fell: bool
    termination: str  # one of TERMINATIONS
    reason: str  # why it ended (fall criterion, divergence message, ...)
    log_path: Path | None  # the finished log, or None
    log_bytes: int  # its size [bytes], 0 without a log
    cadence_steps_per_min: float  # steps (either foot) per minute; 0 without two strikes


class HeelStrikeDetector:
    """Heel strikes of one foot from its contact flag, incrementally.

    Contact and flight episodes shorter than ``debounce_s`` do not count: a strike is the
    start of a contact that lasts at least ``debounce_s`` and follows a flight of at least
    ``debounce_s`` since the last sustained contact. So contact chatter, a toe scuff in late
    swing and the rebound of a rigid heel never make extra steps. This is the episode rule
    of :func:`ca_biped.gait_events.detect_gait_events`, applied online: a strike is confirmed
    ``debounce_s`` after its touch-down and dated at the touch-down.

    Args:
        debounce_s: Minimum duration of a contact or flight episode that counts [s].
        in_contact: Initial contact state. The first landing of a foot that starts in the
            air has no lift-off before it and is not a strike.
    """

    def __init__(self, debounce_s: float = HEEL_STRIKE_DEBOUNCE_S, in_contact: bool = True):
        if not (math.isfinite(debounce_s) and debounce_s >= 0):
            raise ValueError(f"debounce_s must be finite and >= 0 [s], got {debounce_s!r}")
        self._debounce = float(debounce_s) - 1e-12
        self._in_contact = bool(in_contact)
        self._touch = -math.inf if in_contact else math.inf  # start of the current contact
        self._lift_off: float | None = None  # end of the last sustained contact
        self._counted = False  # a strike was confirmed since that lift-off
        self._candidate: tuple[float, float] | None = None  # (touch time, x) to confirm
        self.strike_times: list[float] = []
        self.strike_x: list[float] = []

    def update(self, time_s: float, in_contact: bool, x_m: float = math.nan) -> bool:
        """Feed one sample (and the forward position to remember at strikes [m]); returns
        True when a strike is confirmed (it is dated at its touch-down)."""
        if in_contact != self._in_contact:
            self._in_contact = in_contact
            if in_contact:
                self._touch = time_s
                if (
                    self._lift_off is not None
                    and not self._counted
                    and time_s - self._lift_off >= self._debounce
                ):
                    self._candidate = (time_s, x_m)
            else:
                if time_s - self._touch >= self._debounce:
                    self._lift_off = time_s
                    self._counted = False
                self._candidate = None
        if (
            in_contact
            and self._candidate is not None
            and time_s - self._candidate[0] >= self._debounce
        ):
            t, x = self._candidate
            self._candidate = None
            self._counted = True
            self.strike_times.append(t)
            self.strike_x.append(x)
            return True
        return False


def make_controller(options: RolloutOptions) -> GaitController:
    """The walking controller for these options.

    Its parameters come from ``options.controller_config`` (the shipped tuned default when
    None); ``options.speed_class`` selects the reference trajectories.
    """
    config = load_controller_config(options.controller_config)
    if config.speed_class != options.speed_class:
        config = config.replace(speed_class=options.speed_class)
    return CAWalkingController(config)


@functools.lru_cache(maxsize=1)
def _git_revision() -> str | None:
    """HEAD of the checkout the package runs from, or None (installed package, no git)."""
    root = Path(__file__).resolve().parents[2]
    if not ((root / ".git").exists() and (root / "pyproject.toml").is_file()):
        return None
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    revision = out.stdout.strip()
    return revision or None


def _versions() -> dict[str, str]:
    def dist(name: str) -> str:
        try:
            return importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            return "unknown"

    return {
        "ca_biped": __version__,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "mcap": dist("mcap"),
        "orjson": dist("orjson"),
    }


def _run_metadata(
    options: RolloutOptions, sim: Simulation, controller: GaitController, interval_ticks: int
) -> dict[str, Any]:
    model_file = default_model_path()
    period = controller.control_period_steps
    return {
        "config": options.to_dict(),
        "seed": int(options.seed),
        "slope_deg": float(options.slope_deg),
        "push": options.to_dict()["push"],
        "speed_class": options.speed_class,
        "duration_s": float(options.duration_s),
        "controller": controller.config_dict(),
        "control_period_steps": int(period),
        "log_interval_ticks": int(interval_ticks),
        "log_rate_hz": 1.0 / (interval_ticks * period * sim.timestep_s),
        "model_file": model_file.name,
        "model_sha256": model_sha256(model_file),
        "git_revision": _git_revision(),
        "versions": _versions(),
    }


def _attachments(
    options: RolloutOptions, controller: GaitController
) -> list[tuple[str, str, bytes]]:
    config = orjson.dumps(
        controller.config_dict(), option=orjson.OPT_SORT_KEYS | orjson.OPT_INDENT_2
    )
    out = [
        (default_model_path().name, "application/xml", default_model_path().read_bytes()),
        ("controller_config.json", "application/json", config),
    ]
    if options.controller_config is not None:
        out.append(
            (
                f"config_file/{options.controller_config.name}",
                "application/octet-stream",
                options.controller_config.read_bytes(),
            )
        )
    return out


class _FallCheck:
    """Cheap per-tick fall test (scalar reads; contacts scanned only when low or leaning)."""

    def __init__(self, sim: Simulation) -> None:
        m, d = sim.model, sim.data
        self._d = d
        self._qpos = d.qpos  # a view made once: MjData attribute access builds a new array

        def joint(name: str) -> int:
            return int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name))

        self.x_index, self._iz, self._ip = (
            int(m.jnt_qposadr[joint(n)]) for n in C.BASE_JOINT_NAMES
        )
        trunk = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, C.TRUNK_BODY))
        self._z0 = float(m.body_pos[trunk, 2])
        floor = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, C.FLOOR_GEOM))
        normal = sim.floor_normal()
        origin = d.geom_xpos[floor]
        # Vertical height above the (static) floor plane: (n.(p - p0)) / n_z.
        self._nx = float(normal[0] / normal[2])
        self._c = float((normal @ origin) / normal[2])
        self._floor = floor
        foot_bodies = {
            int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)) for n in C.FOOT_BODIES
        }
        self._foot_geoms = {g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in foot_bodies}
        self._model = m

    def hip_height_m(self) -> float:
        q = self._qpos
        x = float(q[self.x_index])
        z = float(q[self._iz]) + self._z0
        return z + self._nx * x - self._c

    def __call__(self) -> str | None:
        """A description of the fall, or None when the walker is up."""
        h = self.hip_height_m()
        pitch = float(self._qpos[self._ip])
        if h < FALL_HIP_HEIGHT_M:
            return f"hip height {h:.3f} m below {FALL_HIP_HEIGHT_M} m"
        if abs(pitch) > FALL_PITCH_RAD:
            return f"trunk pitch {pitch:.3f} rad beyond +-{FALL_PITCH_RAD} rad"
        if h < _CONTACT_SCAN_HIP_HEIGHT_M or abs(pitch) > _CONTACT_SCAN_PITCH_RAD:
            d = self._d
            for i in range(d.ncon):
                g1, g2 = (int(g) for g in d.contact.geom[i])
                other = g2 if g1 == self._floor else g1 if g2 == self._floor else None
                if other is not None and other not in self._foot_geoms:
                    name = self._model.geom(other).name or f"geom {other}"
                    return f"{name} touched the floor"
        return None


def run_rollout(
    options: RolloutOptions,
    controller: GaitController | None = None,
    *,
    progress: Callable[[float, float], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> RolloutResult:
    """Run one rollout and, if ``options.log_path`` is set, log it.

    Args:
        options: What to run.
        controller: The controller; ``make_controller(options)`` when None.
        progress: Called as ``progress(sim_time_s, duration_s)`` about 200 times.
        should_stop: Polled every control tick; returning True ends the rollout cleanly
            (termination ``"interrupted"``, finished log). This is how SIGINT is handled.

    Returns:
        The result. ``strides`` counts completed left gait cycles; ``distance_m`` is the base
        x travelled; ``mean_speed_mps`` is the base x travelled between the first and the
        last left heel strike divided by the time between them (steady walking, excluding
        the start) when there are at least two strikes, otherwise distance / duration;
        ``cadence_steps_per_min`` is ``2 * strides`` steps over that same time window.

    Raises:
        ConfigError: Bad options (e.g. a log rate above the control rate).
        FileExistsError, OSError: The log file exists (without ``overwrite``) or cannot be
            written.
    """
    sim = Simulation.from_file(slope_deg=options.slope_deg)
    if controller is None:
        controller = make_controller(options)
    controller.reset(sim, np.random.default_rng(int(options.seed)))
    sim.set_push(options.push)
    period = int(controller.control_period_steps)
    if period < 1:
        raise ConfigError(f"control_period_steps must be >= 1, got {period}")
    interval = options.log_interval_ticks(period, sim.timestep_s)
    writer = None
    if options.log_path is not None:
        writer = RolloutLogWriter(options.log_path, sim, overwrite=options.overwrite)
    try:
        if writer is not None:
            writer.start(
                _run_metadata(options, sim, controller, interval),
                _attachments(options, controller),
                step=sim.step_count,
            )
        outcome = _loop(sim, controller, options, writer, interval, progress, should_stop)
        log_bytes = 0
        if writer is not None:
            result = {k: v for k, v in outcome._asdict().items() if k not in _NOT_IN_LOG}
            log_bytes = writer.finish(result | {"steps": sim.step_count})
        return outcome._replace(
            log_path=None if writer is None else writer.path, log_bytes=log_bytes
        )
    except BaseException:
        if writer is not None:
            writer.abort()
        raise


def _loop(
    sim: Simulation,
    controller: GaitController,
    options: RolloutOptions,
    writer: RolloutLogWriter | None,
    interval: int,
    progress: Callable[[float, float], None] | None,
    should_stop: Callable[[], bool] | None,
) -> RolloutResult:
    dt = sim.timestep_s
    period = int(controller.control_period_steps)
    start_step = sim.step_count
    total_steps = start_step + max(1, round(options.duration_s / dt))
    progress_every = max(1, (total_steps - start_step) // (period * _PROGRESS_STEPS))
    fall_check = _FallCheck(sim)
    d = sim.data
    # Vertical ground reaction on the feet as two scalars (Simulation.foot_contacts
    # allocates arrays).
    forces = sim.foot_normal_forces
    threshold = sim.contact_threshold_n
    left = HeelStrikeDetector(in_contact=forces()[0] > threshold)
    qpos = d.qpos
    ix = fall_check.x_index  # qpos index of the base's forward position
    x_start = float(qpos[ix])
    termination, reason = "completed", f"ran the full {options.duration_s:g} s"
    tick = 0
    while True:
        fall = fall_check()
        if fall is not None:
            termination, reason = "fell", fall
            break
        step = sim.step_count
        if step >= total_steps:
            break
        if should_stop is not None and should_stop():
            termination, reason = "interrupted", f"stop requested at t = {step * dt:.3f} s"
            break
        controller.update(sim)
        transitions = controller.pop_transitions()
        if writer is not None:
            sample = tick % interval == 0
            # A leg's CA code changes only together with a transition record, so the
            # telemetry (a copy per call) is fetched at sample ticks and transition ticks
            # only; a change is then never missed and never logged late.
            if sample or transitions:
                writer.log_tick(sim, controller.telemetry(), transitions, sample=sample)
        x_before = qpos[ix]
        try:
            sim.step(min(period, total_steps - step))
        except SimulationDivergedError as exc:
            termination, reason = "diverged", str(exc)
            x_end = float(x_before)  # MuJoCo has reset the data by now
            break
        tick += 1
        t = sim.step_count * dt
        left.update(t, forces()[0] > threshold, float(qpos[ix]))
        if progress is not None and tick % progress_every == 0:
            progress((sim.step_count - start_step) * dt, options.duration_s)
    duration = (sim.step_count - start_step) * dt
    if progress is not None:
        progress(duration, options.duration_s)
    if termination != "diverged":
        x_end = float(qpos[ix])
    distance = x_end - x_start
    strikes = left.strike_times
    strides = max(0, len(strikes) - 1)
    if strides >= 1:
        window = strikes[-1] - strikes[0]
        speed = (left.strike_x[-1] - left.strike_x[0]) / window
        cadence = 2 * strides / window * 60.0
    else:
        speed = distance / duration if duration > 0 else 0.0
        cadence = 0.0
    return RolloutResult(
        strides=strides,
        distance_m=distance,
        mean_speed_mps=speed,
        duration_s=duration,
        fell=termination == "fell",
        termination=termination,
        reason=reason,
        log_path=None,
        log_bytes=0,
        cadence_steps_per_min=cadence,
    )
