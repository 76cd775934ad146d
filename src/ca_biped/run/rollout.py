"""One rollout: build the simulation and controller, run the loop, log, summarise.

The stepping is :func:`ca_biped.run.loop.run_loop`; this module adds the observers a rollout
needs (the MCAP log writer at the log rate, the stride counter, progress) and the options,
result and metadata around it. Falling is a normal outcome, reported in
:class:`RolloutResult`; so are interruption and divergence. Any other exception propagates
(and the partial log is removed).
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
from ca_biped.control.config import load_controller_config
from ca_biped.control.interface import GaitController
from ca_biped.control.noise import Perturbation, check_scale
from ca_biped.control.reference import SPEED_CLASSES
from ca_biped.control.walking import CAWalkingController
from ca_biped.exceptions import ConfigError
from ca_biped.logs.writer import RolloutLogWriter
from ca_biped.run.loop import TERMINATIONS, BaseObserver, LoopOutcome, Observer, run_loop
from ca_biped.run.strides import StrideCounter
from ca_biped.sim.model import default_model_path, model_sha256
from ca_biped.sim.simulation import Push, Simulation

__all__ = [
    "SPEED_CLASSES",
    "TERMINATIONS",
    "RolloutOptions",
    "RolloutResult",
    "make_controller",
    "run_rollout",
]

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
            an int >= 0. It draws the initial-state offsets and the noise that
            ``init_noise`` and ``noise`` ask for (:mod:`ca_biped.control.noise`); with both
            0 (the default) it changes nothing.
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
        display_rate_hz: Rate of the viewing-only topics ``/tf`` and ``/joint_states`` [Hz]
            (what Foxglove's 3D panel animates; every analysis reads ``/robot_state``, which
            keeps the log rate). They go with every ``m``-th state sample, ``m`` the nearest
            integer to the log rate / ``display_rate_hz`` (halves round up, ``m >= 1``): the
            default 50 Hz gives every 2nd sample at the default log rate (41.7 Hz) and 50 Hz
            at full rate. ``None`` or 0, or a rate at or above the log rate, means with
            every sample. The effective rate is the log's ``run`` metadata
            ``display_rate_hz``.
        log_path: Log file (``*.mcap``), or None for no log.
        overwrite: Replace an existing log file.
        init_noise: Scale of the initial-state perturbation, 0 (off, default) to
            :data:`~ca_biped.control.noise.MAX_SCALE` times its nominal sizes.
        noise: Scale of the per-tick IMU and motor-torque noise, 0 (off, default) to
            :data:`~ca_biped.control.noise.MAX_SCALE` times its nominal sizes.
    """

    duration_s: float = 20.0
    seed: int = 0
    slope_deg: float = 0.0
    push: Push | None = None
    speed_class: str = "Free"
    controller_config: Path | None = None
    log_rate_hz: float | None = 100.0
    display_rate_hz: float | None = 50.0
    log_path: Path | None = None
    overwrite: bool = False
    init_noise: float = 0.0
    noise: float = 0.0

    def __post_init__(self) -> None:
        duration = _check_number("duration_s", self.duration_s, "s")
        if not 0 < duration <= C.MAX_ROLLOUT_DURATION_S:
            raise ConfigError(
                f"duration_s = {duration!r} is out of range; valid: > 0 up to "
                f"{C.MAX_ROLLOUT_DURATION_S:g} s"
            )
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
        if self.push is not None and self.push.start_s >= duration:
            raise ConfigError(
                f"the push starts at {self.push.start_s:g} s, when the {duration:g} s rollout "
                f"is over; valid push start times: 0 to below {duration:g} s"
            )
        if self.speed_class not in SPEED_CLASSES:
            raise ConfigError(
                f"speed_class {self.speed_class!r} is unknown; valid: {', '.join(SPEED_CLASSES)}"
            )
        check_scale("init_noise", self.init_noise)
        check_scale("noise", self.noise)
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
        if self.display_rate_hz is not None:
            rate = _check_number("display_rate_hz", self.display_rate_hz, "Hz")
            if rate < 0:
                raise ConfigError(
                    f"display_rate_hz = {rate!r} is out of range; valid: > 0 Hz, or 0/None "
                    "for every logged sample"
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

    def display_interval_samples(self, log_rate_hz: float) -> int:
        """State samples between ``/tf`` and ``/joint_states`` messages (see
        ``display_rate_hz``), for an effective log rate ``log_rate_hz`` [Hz]."""
        if not self.display_rate_hz:
            return 1
        return max(1, math.floor(log_rate_hz / self.display_rate_hz + 0.5))

    @property
    def perturbation(self) -> Perturbation:
        """What the seed draws (:mod:`ca_biped.control.noise`)."""
        return Perturbation(initial_scale=self.init_noise, noise_scale=self.noise)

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
            "display_rate_hz": float(self.display_rate_hz or 0.0) or None,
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


def make_controller(options: RolloutOptions) -> GaitController:
    """The walking controller for these options.

    Its parameters come from ``options.controller_config`` (the shipped tuned default when
    None); ``options.speed_class`` selects the reference trajectories;
    ``options.perturbation`` says what the seed draws.
    """
    config = load_controller_config(options.controller_config)
    if config.speed_class != options.speed_class:
        config = config.replace(speed_class=options.speed_class)
    return CAWalkingController(config, options.perturbation)


@functools.lru_cache(maxsize=1)
def _git_revision() -> str | None:
    """HEAD of the checkout the package runs from, or None (installed package, no git)."""
    root = Path(__file__).resolve().parents[3]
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
    log_rate_hz = 1.0 / (interval_ticks * period * sim.timestep_s)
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
        "log_rate_hz": log_rate_hz,
        "display_rate_hz": log_rate_hz / options.display_interval_samples(log_rate_hz),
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
        log_rate_hz = 1.0 / (interval * period * sim.timestep_s)
        writer = RolloutLogWriter(
            options.log_path,
            sim,
            overwrite=options.overwrite,
            display_interval_samples=options.display_interval_samples(log_rate_hz),
        )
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


class _LogObserver(BaseObserver):
    """Logs the state every ``interval``-th tick, CA changes and transitions at every tick."""

    def __init__(self, writer: RolloutLogWriter, interval: int) -> None:
        self._writer = writer
        self._interval = interval
        self._tick = 0

    def on_control(
        self, sim: Simulation, controller: GaitController, transitions: list[Any]
    ) -> None:
        sample = self._tick % self._interval == 0
        # A leg's CA code changes only together with a transition record, so the telemetry
        # (a copy per call) is fetched at sample ticks and transition ticks only; a change is
        # then never missed and never logged late.
        if sample or transitions:
            self._writer.log_tick(sim, controller.telemetry(), transitions, sample=sample)

    def on_step(self, sim: Simulation, controller: GaitController) -> None:
        self._tick += 1


class _ProgressObserver(BaseObserver):
    """Calls ``progress(sim_time_s, duration_s)`` about :data:`_PROGRESS_STEPS` times."""

    def __init__(
        self, progress: Callable[[float, float], None], duration_s: float, every: int
    ) -> None:
        self._progress = progress
        self._duration = duration_s
        self._every = every
        self._tick = 0
        self._start = 0

    def on_start(self, sim: Simulation, controller: GaitController) -> None:
        self._start = sim.step_count

    def on_step(self, sim: Simulation, controller: GaitController) -> None:
        self._tick += 1
        if self._tick % self._every == 0:
            self._progress((sim.step_count - self._start) * sim.timestep_s, self._duration)

    def on_end(self, sim: Simulation, outcome: LoopOutcome) -> None:
        self._progress(outcome.duration_s, self._duration)


def _loop(
    sim: Simulation,
    controller: GaitController,
    options: RolloutOptions,
    writer: RolloutLogWriter | None,
    interval: int,
    progress: Callable[[float, float], None] | None,
    should_stop: Callable[[], bool] | None,
) -> RolloutResult:
    period = int(controller.control_period_steps)
    budget = max(1, round(options.duration_s / sim.timestep_s))
    strides = StrideCounter()
    observers: list[Observer] = [strides]
    if writer is not None:
        observers.append(_LogObserver(writer, interval))
    if progress is not None:
        every = max(1, budget // (period * _PROGRESS_STEPS))
        observers.append(_ProgressObserver(progress, options.duration_s, every))
    x_start = sim.base_state().x_m
    outcome = run_loop(sim, controller, observers=observers, steps=budget, should_stop=should_stop)
    reason = outcome.reason
    if outcome.termination == "completed":
        reason = f"ran the full {options.duration_s:g} s"
    distance = outcome.last_x_m - x_start
    summary = strides.summary(fallback_distance_m=distance, duration_s=outcome.duration_s)
    return RolloutResult(
        strides=summary.strides,
        distance_m=distance,
        mean_speed_mps=summary.mean_speed_mps,
        duration_s=outcome.duration_s,
        fell=outcome.fell,
        termination=outcome.termination,
        reason=reason,
        log_path=None,
        log_bytes=0,
        cadence_steps_per_min=summary.cadence_steps_per_min,
    )
