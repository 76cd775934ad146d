"""``ca-biped plot LOG --out DIR``: every figure of one rollout log, no display needed.

Draws the figures of :func:`ca_biped.figures.plots.plot_log` into ``DIR``, prints the files
written and the error-analysis table. Figures that cannot be drawn (a log too short for a
stride, a fall before the gait settled, missing data) are skipped with the reason on
stderr. Exit status: 0 when at least one figure was drawn; 2 (one line on stderr, no
traceback) when the file is not a readable rollout log or gives no figure at all.

matplotlib is imported only when the command runs, so registering it costs ``ca-biped``
nothing at start-up. The output options are shared with :mod:`ca_biped.cli.report`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ca_biped.cli.common import EXIT_ERROR, EXIT_OK, add_out_argument
from ca_biped.figures.formats import DEFAULT_DPI, FORMATS

__all__ = ["add_arguments", "add_output_arguments", "formats_of", "run"]


def add_output_arguments(p: argparse.ArgumentParser) -> None:
    """``--out DIR``, ``--format FMT...`` and ``--dpi N``, common to ``plot`` and ``report``."""
    add_out_argument(p, "output directory", metavar="DIR", required=True)
    p.add_argument(
        "--format",
        dest="formats",
        action="extend",
        nargs="+",
        choices=FORMATS,
        metavar="FMT",
        help="figure format(s): png, svg, pdf (default png; several allowed)",
    )
    p.add_argument(
        "--dpi",
        type=int,
        default=DEFAULT_DPI,
        help=f"raster resolution [dots per inch], 150-1200 (default {DEFAULT_DPI})",
    )


def formats_of(args: argparse.Namespace) -> tuple[str, ...]:
    """The ``--format`` values, each once, in order; png when none is given."""
    return tuple(dict.fromkeys(args.formats or ["png"]))


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``ca-biped plot LOG --out DIR [--format ...] [--dpi N]``."""
    p.add_argument("log", type=Path, metavar="LOG", help="rollout log (*.mcap or *.mcap.active)")
    add_output_arguments(p)


def _err(message: str) -> None:
    print(message, file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Run ``ca-biped plot``: all figures of one log; prints the error table."""
    from ca_biped.analysis.error_analysis import format_error_table
    from ca_biped.figures.plots import plot_log

    skipped: list[str] = []
    result = plot_log(args.log, args.out, formats_of(args), args.dpi, report=skipped.append)
    if result.n_drawn == 0:
        _err(
            f"ca-biped plot: error: no figure could be drawn from {args.log}: "
            f"{result.describe_skipped()}"
        )
        return EXIT_ERROR
    for note in result.notes:
        _err(f"ca-biped plot: note: {note}")
    for line in skipped:
        _err(f"ca-biped plot: {line}")
    for name, files in result.figures.items():
        print(f"{name}: {', '.join(str(f) for f in files)}")
    if result.error_analysis is not None:
        print(format_error_table(result.error_analysis))
        print(f"tables: {', '.join(str(t) for t in result.tables)}")
    print(
        f"{result.n_drawn} of {result.n_drawn + len(result.skipped)} figures drawn into {args.out}"
    )
    return EXIT_OK
