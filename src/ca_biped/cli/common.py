"""What the ``ca-biped`` subcommands share: exit statuses and the common arguments.

Every subcommand that writes a file, draws random numbers, runs processes or may overwrite
something spells the option the same way, through these helpers: ``--out``, ``--seed``,
``--workers`` (default: the cores this process may use) and ``--force``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Final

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
