"""What the ``ca-biped`` subcommands share: exit statuses, the common arguments and checks.

Every subcommand that writes a file, draws random numbers, runs processes or may overwrite
something spells the option the same way, through these helpers: ``--out``, ``--seed``,
``--workers`` (default: the cores this process may use) and ``--force``.

Every option is checked before any work starts: numbers by :func:`number` and
:func:`integer` (``argparse`` types whose errors name the option, the unit and the valid
range), input files by :func:`check_input_file`, output locations by
:func:`check_output_file` (one file) and :func:`check_output_dir` (a folder of results).
What is not a regular file (a folder, a pipe, a device, a link) is never replaced, with or
without ``--force``.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Final

from ca_biped.control.noise import MAX_SCALE
from ca_biped.logs.targets import is_regular, kind_of, lexists
from ca_biped.studies.parallel import default_workers

__all__ = [
    "EXIT_ABORTED",
    "EXIT_DIVERGED",
    "EXIT_ERROR",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "add_force_argument",
    "add_noise_arguments",
    "add_out_argument",
    "add_seed_argument",
    "add_workers_argument",
    "check_input_file",
    "check_output_dir",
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
    *,
    checked: bool = False,
) -> None:
    """``--seed N``, an integer (default ``default``); with ``checked`` the parser refuses
    a negative one (the error names ``--seed`` and the range), else the command checks it."""
    parser.add_argument(
        "--seed",
        type=integer(0) if checked else int,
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


def add_noise_arguments(parser: argparse.ArgumentParser) -> None:
    """``--init-noise SCALE`` and ``--noise SCALE`` (:mod:`ca_biped.control.noise`), both
    0 to ``MAX_SCALE`` times the nominal sizes, default 0 (off); ``--seed`` draws them."""
    parser.add_argument(
        "--init-noise",
        type=number("x the nominal sizes", 0.0, MAX_SCALE),
        default=0.0,
        metavar="SCALE",
        help=(
            "perturb the initial state by uniform draws of up to SCALE x (0.57 deg per joint "
            "angle, 0.1 rad/s per joint rate, 0.57 deg trunk lean, 0.05 m/s speed); "
            f"0 to {MAX_SCALE:g}, default 0 (off)"
        ),
    )
    parser.add_argument(
        "--noise",
        type=number("x the nominal sizes", 0.0, MAX_SCALE),
        default=0.0,
        metavar="SCALE",
        help=(
            "Gaussian noise at every control tick, standard deviations SCALE x (trunk pitch "
            "0.29 deg, pitch rate 0.02 rad/s, forward velocity 0.02 m/s, motor torque 2 N*m); "
            f"0 to {MAX_SCALE:g}, default 0 (off)"
        ),
    )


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


def integer(low: int, high: int | None = None, unit: str = "") -> Callable[[str], int]:
    """An argparse ``type=``: an int in ``[low, high]`` (no upper bound when None); the error
    names the valid range and, when given, the unit (``"strides"``, ``"rollouts"``)."""
    unit_word = f" {unit}" if unit else ""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            of = f" number of {unit}" if unit else ""
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer{of}") from None
        if value < low or (high is not None and value > high):
            valid = f">= {low}" if high is None else f"{low} to {high}"
            raise argparse.ArgumentTypeError(f"{value} is out of range; valid: {valid}{unit_word}")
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


def _kind(path: Path) -> str:
    """What ``path`` names, in words, a regular file included."""
    return "a file" if is_regular(path) else kind_of(path)


def _check_writable(folder: Path, option: str, path: Path) -> None:
    if not os.access(folder, os.W_OK | os.X_OK):
        raise PermissionError(f"{option} {path}: the folder {folder} is not writable")


def check_output_dir(
    path: Path, names: Iterable[str] = (), option: str = "--out", *, force: bool = False
) -> None:
    """Check, before any work, that a command can write its results into the folder ``path``.

    ``path`` is an existing writable folder, or a new one (created when the results are
    written) whose nearest existing parent is a writable folder. ``names`` are the files
    the command may write there, relative to ``path`` (the folders between are created
    as needed): one that exists and is not a regular file is never replaced, with or
    without ``force``; an existing file is replaced only with ``force``.

    Raises:
        NotADirectoryError: ``path``, its nearest existing parent or a folder between it
            and a name exists and is not a folder.
        PermissionError: That folder is not writable, or (with ``force``) a file to replace
            is not.
        FileExistsError: A name exists and is not a regular file, or exists without
            ``force``.
    """
    if not lexists(path):
        above = path.parent
        while not lexists(above):  # ends at "." or the root, which exist
            above = above.parent
        if not above.is_dir():  # a link to a folder is a folder
            raise NotADirectoryError(
                f"{option} {path}: {above} is {_kind(above)}, not a folder; give a new or "
                "existing folder"
            )
        _check_writable(above, option, path)
        return  # a new folder holds nothing that could be in the way
    if not path.is_dir():
        raise NotADirectoryError(
            f"{option} {path} exists and is {_kind(path)}, not a folder; give a new or "
            "existing folder"
        )
    _check_writable(path, option, path)
    taken: list[Path] = []
    checked: set[Path] = set()
    for name in names:
        target = path / name
        if not _folders_exist(path, Path(name), option, checked):
            continue  # a folder between does not exist yet: nothing in it is taken
        if not lexists(target):
            continue
        if not is_regular(target):
            raise FileExistsError(
                f"{option} {path}: {target} exists and is {kind_of(target)}, not a file; it "
                "is never replaced (with or without --force)"
            )
        if force and not os.access(target, os.W_OK):
            raise PermissionError(f"{option} {path}: {target} is not writable")
        taken.append(target)
    if len(taken) == 1 and not force:
        raise FileExistsError(
            f"{option} {path}: {taken[0]} already exists (overwrite it with --force)"
        )
    if taken and not force:
        raise FileExistsError(
            f"{option} {path}: {taken[0]} and {len(taken) - 1} more result file(s) already "
            "exist (overwrite them with --force)"
        )


def _folders_exist(path: Path, name: Path, option: str, checked: set[Path]) -> bool:
    """Whether every folder between ``path`` and ``path / name`` exists (False as soon as one
    does not); raises if one exists and is not a writable folder."""
    for between in reversed(name.parents[:-1]):  # outermost first; parents[-1] is "."
        folder = path / between
        if folder in checked:
            continue
        if not lexists(folder):
            return False
        if not folder.is_dir():
            raise NotADirectoryError(
                f"{option} {path}: {folder} exists and is {_kind(folder)}, not a folder"
            )
        _check_writable(folder, option, path)
        checked.add(folder)
    return True


def check_input_file(path: Path, option: str) -> None:
    """Check, before any work, that ``path`` is an existing, readable regular file (or a
    link to one): a folder, a pipe or a device is refused, so reading never blocks.

    Raises:
        FileNotFoundError: Nothing (or a dangling link) has this name.
        OSError: It is not a regular file.
        PermissionError: It is not readable.
    """
    if not path.exists():
        raise FileNotFoundError(f"{option} {path}: no such file")
    if not path.is_file():
        raise OSError(f"{option} {path} is {kind_of(path)}, not a file")
    if not os.access(path, os.R_OK):
        raise PermissionError(f"{option} {path} is not readable")
