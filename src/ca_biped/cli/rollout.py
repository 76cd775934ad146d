"""``ca-biped rollout``: one headless walking rollout, logged to MCAP, with a one-line summary.

Exit status: 0 for a completed, fallen or interrupted rollout (SIGINT/SIGTERM end it cleanly
and keep the log), 1 when the simulation diverged, 2 for errors (see :mod:`ca_biped.cli.main`).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import Any, Final, TextIO

from ca_biped.cli.common import (
    EXIT_ABORTED,
    EXIT_DIVERGED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    add_force_argument,
    add_noise_arguments,
    add_out_argument,
    add_seed_argument,
)
from ca_biped.constants import MAX_ROLLOUT_DURATION_S
from ca_biped.exceptions import ConfigError

__all__ = ["HELP", "add_arguments", "default_log_path", "run"]

HELP: Final = "run one headless rollout and log it to MCAP"


def default_log_path(
    seed: int,
    slope_deg: float,
    speed_class: str,
    duration_s: float,
    push: tuple[float, float] | None = None,
    folder: Path = Path("logs"),
) -> Path:
    """``logs/rollout_seed{seed}_{slope}deg_{speed}_{duration}s[_push{F}N-at{t}s].mcap``."""
    name = f"rollout_seed{seed}_{slope_deg:g}deg_{speed_class}_{duration_s:g}s"
    if push is not None:
        name += f"_push{push[0]:g}N-at{push[1]:g}s"
    return folder / f"{name}.mcap"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``ca-biped rollout``."""
    p.epilog = (
        "exit status: 0 completed, or fell (a reported outcome); 1 the simulation diverged; "
        "2 bad options or an output that cannot be written; 130 interrupted by SIGINT, 143 by "
        "SIGTERM (the log is finished, its result says 'interrupted'); 130 also when a second "
        "signal aborts the run (the partial log stays as NAME.mcap.active)"
    )
    from ca_biped.run.rollout import SPEED_CLASSES

    p.add_argument(
        "--duration",
        type=float,
        default=20.0,
        metavar="S",
        help=f"simulated time [s], up to {MAX_ROLLOUT_DURATION_S:g} (default 20)",
    )
    add_seed_argument(
        p,
        help=(
            "random seed, >= 0 (default 0); it draws what --init-noise and --noise ask for, "
            "and changes nothing without them"
        ),
    )
    add_noise_arguments(p)
    p.add_argument(
        "--slope",
        type=float,
        default=0.0,
        metavar="DEG",
        help="terrain slope [deg], uphill positive (default 0)",
    )
    p.add_argument(
        "--push-force",
        type=float,
        metavar="N",
        help="horizontal push on the trunk [N], forward positive",
    )
    p.add_argument("--push-time", type=float, metavar="S", help="push start time [s]")
    p.add_argument(
        "--push-duration",
        type=float,
        default=0.2,
        metavar="S",
        help="push duration [s] (default 0.2)",
    )
    p.add_argument(
        "--speed-class",
        choices=SPEED_CLASSES,
        default="Free",
        help="walking-speed class (default Free)",
    )
    p.add_argument(
        "--config",
        type=Path,
        metavar="FILE",
        help=(
            "controller configuration (JSON); the fields it names replace those of the "
            "shipped tuned default, the others keep their tuned values"
        ),
    )
    add_out_argument(p, "log file (default logs/rollout_seed{seed}_{slope}deg_....mcap)")
    rate = p.add_mutually_exclusive_group()
    rate.add_argument(
        "--log-rate",
        type=float,
        default=100.0,
        metavar="HZ",
        help=(
            "rate of the state channels [Hz], rounded to every k-th control tick (k the "
            "nearest integer to control rate / HZ); default 100, which on the 250 Hz "
            "controller logs every 3rd tick: 83.3 Hz is used"
        ),
    )
    rate.add_argument(
        "--full-rate", action="store_true", help="log the state at every control tick"
    )
    p.add_argument(
        "--display-rate",
        type=float,
        default=50.0,
        metavar="HZ",
        help=(
            "rate of the viewing-only topics /tf and /joint_states [Hz], rounded to every "
            "m-th state sample; default 50, which at the default log rate is every 2nd sample "
            "(41.7 Hz); 0 = with every sample. /robot_state always keeps the log rate"
        ),
    )
    add_force_argument(p, "overwrite an existing log")
    p.add_argument("--no-log", action="store_true", help="do not write a log")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")


class _StopFlag:
    """Set by SIGINT/SIGTERM; polled by the rollout. A second signal aborts."""

    def __init__(self) -> None:
        self.signalled: str | None = None

    def __call__(self) -> bool:
        return self.signalled is not None

    def handle(self, signum: int, frame: FrameType | None) -> None:
        if self.signalled is not None:
            raise KeyboardInterrupt
        self.signalled = signal.Signals(signum).name


@contextmanager
def _stop_on_signals(flag: _StopFlag) -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread():
        yield  # signal handlers can only be installed from the main thread
        return
    previous = {s: signal.signal(s, flag.handle) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


class _ProgressBar:
    """A one-line progress bar on a terminal, redrawn when the percentage changes."""

    def __init__(self, stream: TextIO, width: int = 30) -> None:
        self._stream = stream
        self._width = width
        self._last = -1
        self._drawn = False

    def __call__(self, time_s: float, duration_s: float) -> None:
        frac = min(1.0, max(0.0, time_s / duration_s)) if duration_s > 0 else 1.0
        percent = int(100 * frac)
        if percent == self._last:
            return
        self._last = percent
        filled = int(self._width * frac)
        bar = "#" * filled + "." * (self._width - filled)
        self._stream.write(f"\r[{bar}] {percent:3d}%  t = {time_s:7.2f} s")
        self._stream.flush()
        self._drawn = True

    def close(self) -> None:
        if self._drawn:
            self._stream.write("\n")
            self._stream.flush()


def _format_size(n_bytes: int) -> str:
    if n_bytes < 1000:
        return f"{n_bytes} B"
    if n_bytes < 1_000_000:
        return f"{n_bytes / 1e3:.1f} kB"
    return f"{n_bytes / 1e6:.2f} MB"


def _summary_line(result: Any) -> str:
    if result.fell:
        outcome = f"fell ({result.reason})"
    elif result.termination == "completed":
        outcome = "did not fall"
    else:
        outcome = f"{result.termination} ({result.reason})"
    log = (
        "no log"
        if result.log_path is None
        else (f"log {result.log_path} ({_format_size(result.log_bytes)})")
    )
    return (
        f"{result.termination}: {result.strides} strides, distance {result.distance_m:.3f} m, "
        f"mean speed {result.mean_speed_mps:.3f} m/s, cadence "
        f"{result.cadence_steps_per_min:.1f} steps/min, {outcome}, "
        f"t = {result.duration_s:.3f} s; {log}"
    )


def run(args: argparse.Namespace) -> int:
    """Run ``ca-biped rollout``; returns the exit status (1 when the simulation diverged)."""
    from ca_biped.logs.targets import check_log_target
    from ca_biped.run.rollout import RolloutOptions, run_rollout
    from ca_biped.sim.simulation import Push

    if (args.push_force is None) != (args.push_time is None):
        given = "--push-force" if args.push_time is None else "--push-time"
        needed = "--push-time" if args.push_time is None else "--push-force"
        raise ConfigError(f"{given} needs {needed} as well (a push has a force and a start time)")
    push = None
    if args.push_force is not None:
        push = Push(args.push_force, args.push_time, args.push_duration)
    if args.no_log and args.out is not None:
        raise ConfigError("--no-log and --out exclude each other")
    log_path: Path | None = None
    if not args.no_log:
        if args.out is not None:
            log_path = args.out
        else:
            log_path = default_log_path(
                args.seed,
                args.slope,
                args.speed_class,
                args.duration,
                None if push is None else (push.force_n, push.start_s),
            )
    options = RolloutOptions(
        duration_s=args.duration,
        seed=args.seed,
        slope_deg=args.slope,
        push=push,
        speed_class=args.speed_class,
        controller_config=args.config,
        init_noise=args.init_noise,
        noise=args.noise,
        log_rate_hz=None if args.full_rate else args.log_rate,
        display_rate_hz=args.display_rate,
        log_path=log_path,
        overwrite=args.force,
    )
    if log_path is not None:
        check_log_target(log_path, overwrite=args.force)
        if args.out is None:
            log_path.parent.mkdir(parents=True, exist_ok=True)
        elif not log_path.parent.is_dir():
            raise FileNotFoundError(f"output directory {log_path.parent} does not exist")
    if args.seed != 0 and args.init_noise == 0 and args.noise == 0 and not args.quiet:
        print(
            f"ca-biped rollout: note: --seed {args.seed} changes nothing without --init-noise "
            "or --noise (only the log's name and metadata)",
            file=sys.stderr,
        )
    flag = _StopFlag()
    bar = None if args.quiet or not sys.stderr.isatty() else _ProgressBar(sys.stderr)
    try:
        with _stop_on_signals(flag):
            result = run_rollout(options, progress=bar, should_stop=flag)
    finally:
        if bar is not None:
            bar.close()
    if not args.quiet:
        print(_summary_line(result))
    if result.termination == "diverged":
        return EXIT_DIVERGED
    if result.termination == "interrupted" and flag.signalled is not None:
        return EXIT_INTERRUPTED.get(flag.signalled, EXIT_ABORTED)
    return EXIT_OK
