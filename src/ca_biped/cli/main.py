"""The ``ca-biped`` command line.

Each subcommand is one :class:`Subcommand` entry in :data:`SUBCOMMANDS`: a function that adds
its arguments to an ``argparse`` sub-parser and a function that runs it and returns the exit
status, in a module of its own (``ca_biped.cli.rollout``, ``ca_biped.cli.bench``, ...; shared
options and the exit statuses are in :mod:`ca_biped.cli.common`). To add a subcommand, write
those two functions and append an entry. This module holds only the top-level parser, the
table and :func:`main`.

Exit status: 0 on success (for ``rollout``: completed, fallen or interrupted rollouts),
1 when a rollout's simulation diverged, 2 for errors (bad options, unwritable output, an
existing log without ``--force``), reported as one line on stderr without a traceback,
130 when interrupted twice (the partial log is removed).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import NamedTuple

from ca_biped import __version__
from ca_biped.cli import bench as _bench_cli  # bench; the simulator only when run
from ca_biped.cli import classify as _classify_cli  # classify; heavy imports only when run
from ca_biped.cli import dataset as _dataset_cli  # dataset; heavy imports only when run
from ca_biped.cli import plot as _plot_cli  # plot; matplotlib only when run
from ca_biped.cli import report as _report_cli  # report; matplotlib only when run
from ca_biped.cli import rollout as _rollout_cli  # rollout; the simulator only when run
from ca_biped.cli import stability as _stability_cli  # stability
from ca_biped.cli import tune as _tuning_cli  # tune; scipy and the simulator only when run
from ca_biped.cli.common import EXIT_ABORTED, EXIT_ERROR
from ca_biped.exceptions import CaBipedError

__all__ = ["SUBCOMMANDS", "Subcommand", "main"]


class Subcommand(NamedTuple):
    """One ``ca-biped`` subcommand."""

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


#: The subcommands, in ``--help`` order.
SUBCOMMANDS: list[Subcommand] = [
    Subcommand("rollout", _rollout_cli.HELP, _rollout_cli.add_arguments, _rollout_cli.run),
    Subcommand(
        "plot",
        "draw the figures of one rollout log (no display needed)",
        _plot_cli.add_arguments,
        _plot_cli.run,
    ),
    Subcommand(
        "report",
        "figures of several rollout logs and one Markdown/HTML report page",
        _report_cli.add_arguments,
        _report_cli.run,
    ),
    Subcommand(
        "classify",
        "train and score the ELM sub-phase classifier and baselines against the CA on logs",
        _classify_cli.add_arguments,
        _classify_cli.run,
    ),
    Subcommand(
        "dataset",
        "run a varied set of training rollouts (slopes, pushes) in parallel processes",
        _dataset_cli.add_arguments,
        _dataset_cli.run,
    ),
    Subcommand(
        "stability",
        _stability_cli.HELP,
        _stability_cli.add_arguments,
        _stability_cli.run,
    ),
    Subcommand(
        "tune",
        "search the walking controller's parameters (differential evolution), write a config",
        _tuning_cli.add_arguments,
        _tuning_cli.run,
    ),
    Subcommand("bench", _bench_cli.HELP, _bench_cli.add_arguments, _bench_cli.run),
]


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ca-biped",
        description="Cellular-automaton gait-phase control of a planar MuJoCo biped.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in SUBCOMMANDS:
        p = sub.add_parser(command.name, help=command.help, description=command.help)
        command.add_arguments(p)
        p.set_defaults(_command=command)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``ca-biped`` with ``argv`` (default: ``sys.argv[1:]``); returns the exit status."""
    parser = _build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version and usage errors
        return exc.code if isinstance(exc.code, int) else EXIT_ERROR
    command: Subcommand | None = getattr(args, "_command", None)
    if command is None:
        parser.print_usage(sys.stderr)
        print("ca-biped: error: a COMMAND is required", file=sys.stderr)
        return EXIT_ERROR
    try:
        return command.run(args)
    except (CaBipedError, ValueError, OSError) as exc:
        print(f"ca-biped {command.name}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"ca-biped {command.name}: aborted", file=sys.stderr)
        return EXIT_ABORTED


if __name__ == "__main__":
    sys.exit(main())
