"""What the ``ca-biped`` subcommands share: exit statuses and the common arguments.

Every subcommand that writes a file, draws random numbers, runs processes or may overwrite
something spells the option the same way, through these helpers: ``--out``, ``--seed``,
``--workers`` (default: the cores this process may use) and ``--force``.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Final

from ca_biped.logs.targets import is_regular, kind_of, lexists
from ca_biped.studies.parallel import default_workers

__all__ = [
    "EXIT_ABORTED",
    "EXIT_DIVERGED",
    "EXIT_ERROR",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "add_force_argument",
    "add_out_argument",
    "add_seed_argument",
    "add_workers_argument",
    "check_output_file",
    "integer",
    "number",
]

EXIT_OK: Final = 0
#: A rollout's simulation diverged.
EXIT_DIVERGED: Final = 1
#: Bad options, unwritable output, an existing file without ``--force``.
EXIT_ERROR: Final = 2
#: Interrupted twice (128 + SIGINT, the shell's convention).
EXIT_ABORTED: Final = 130
#: A rollout ended cleanly by SIGINT or SIGTERM, its log finished: 128 + the signal number,
#: the shell's convention, so a script can tell it from a completed run.
EXIT_INTERRUPTED: Final = {"SIGINT": 130, "SIGTERM": 143}


def add_out_argument(
    parser: argparse.ArgumentParser,
    help: str,
    *,
    metavar: str = "FILE",
    required: bool = False,
) -> None:
    """``--out PATH`` (a :class:`~pathlib.Path`; ``None`` when not given and not required)."""
    parser.add_argument("--out", type=Path, metavar=metavar, required=required, help=help)


def add_seed_argument(
    parser: argparse.ArgumentParser,
    default: int = 0,
    help: str | None = None,
) -> None:
    """``--seed N``, an integer (default ``default``)."""
    parser.add_argument(
        "--seed",
        type=int,
        default=default,
        help=help if help is not None else f"random seed, >= 0 (default {default})",
    )


def add_workers_argument(parser: argparse.ArgumentParser, help: str = "processes") -> None:
    """``--workers N``, processes to use (default: the cores this process may run on).

    The help says the default. The value is checked where it is used
    (:func:`ca_biped.studies.parallel.validate_workers` names the valid range).
    """
    workers = default_workers()
    parser.add_argument(
        "--workers",
        type=int,
        default=workers,
        metavar="N",
        help=f"{help} (default: the {workers} usable cores)",
    )


def add_force_argument(
    parser: argparse.ArgumentParser, help: str = "overwrite an existing file"
) -> None:
    """``--force``: overwrite what ``--out`` names."""
    parser.add_argument("--force", action="store_true", help=help)


def number(unit: str, low: float, high: float, *, low_open: bool = False) -> Callable[[str], float]:
    """An argparse ``type=``: a finite float in ``[low, high]`` (``(low, high]`` with
    ``low_open``); the error names the unit and the valid range."""
    low_word = f"greater than {low:g}" if low_open else f"{low:g}"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number [{unit}]") from None
        inside = (value > low if low_open else value >= low) and value <= high
        if not (math.isfinite(value) and inside):
            raise argparse.ArgumentTypeError(
                f"{text} is out of range; valid: {low_word} to {high:g} {unit}"
            )
        return value

    parse.__name__ = "number"  # argparse names the type in its messages
    return parse


def integer(low: int, high: int | None = None) -> Callable[[str], int]:
    """An argparse ``type=``: an int in ``[low, high]`` (no upper bound when None)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < low or (high is not None and value > high):
            valid = f">= {low}" if high is None else f"{low} to {high}"
            raise argparse.ArgumentTypeError(f"{value} is out of range; valid: {valid}")
        return value

    parse.__name__ = "integer"
    return parse


def check_output_file(path: Path, option: str = "--out", *, force: bool = False) -> None:
    """Check, before any work, that a result file can be written at ``path``.

    Raises:
        FileExistsError: ``path`` exists and is not a regular file, or exists without
            ``force``.
        FileNotFoundError: Its folder does not exist.
        PermissionError: Its folder is not writable.
    """
    if lexists(path) and not is_regular(path):
        raise FileExistsError(f"{option} {path} exists and is {kind_of(path)}, not a file")
    if path.exists() and not force:
        raise FileExistsError(f"{option} {path} exists (overwrite it with --force)")
    folder = path.parent
    if not folder.is_dir():
        raise FileNotFoundError(f"{option} {path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise PermissionError(f"{option} {path}: the folder {folder} is not writable")
