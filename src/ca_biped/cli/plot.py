"""``ca-biped plot LOG --out DIR``: every figure of one rollout log, no display needed.

Draws the figures of :func:`ca_biped.figures.plots.plot_log` into ``DIR``, prints the files
written and the error-analysis table. Figures that cannot be drawn (a log too short for a
stride, a fall before the gait settled, missing data) are skipped with the reason on
stderr. Exit status: 0 when at least one figure was drawn; 2 (one line on stderr, no
traceback) when the file is not a readable rollout log or gives no figure at all, and
for bad options, checked before any figure is drawn: a ``LOG`` that is not a readable
file, a ``DIR`` that cannot be written, figures or tables already in ``DIR`` without
``--force``, a ``--dpi`` outside 150-1200 or an unknown ``--format``.

matplotlib is imported only when the command runs, so registering it costs ``ca-biped``
nothing at start-up. The output options are shared with :mod:`ca_biped.cli.report`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from ca_biped.cli.common import (
    EXIT_ERROR,
    EXIT_OK,
    add_force_argument,
    add_out_argument,
    check_input_file,
    check_output_dir,
)
from ca_biped.figures.formats import DEFAULT_DPI, FORMATS, check_dpi

__all__ = ["add_arguments", "add_output_arguments", "formats_of", "output_names", "run"]


def _dpi(text: str) -> int:
    """``--dpi``: an integer in the range :func:`~ca_biped.figures.formats.check_dpi` states."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer [dots per inch]") from None
    try:
        return check_dpi(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{exc} [dots per inch]") from None


def add_output_arguments(p: argparse.ArgumentParser) -> None:
    """``--out DIR``, ``--format FMT...``, ``--dpi N`` and ``--force``, common to ``plot``
    and ``report``."""
    add_out_argument(p, "output directory (created if needed)", metavar="DIR", required=True)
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
        type=_dpi,
        default=DEFAULT_DPI,
        help=f"raster resolution [dots per inch], 150-1200 (default {DEFAULT_DPI})",
    )
    add_force_argument(p, "overwrite figures and tables already in DIR")


def formats_of(args: argparse.Namespace) -> tuple[str, ...]:
    """The ``--format`` values, each once, in order; png when none is given."""
    return tuple(dict.fromkeys(args.formats or ["png"]))


def output_names(formats: Sequence[str]) -> list[str]:
    """Every file :func:`~ca_biped.figures.plots.plot_log` may write into its folder: each
    figure in each format, and the error tables."""
    from ca_biped.analysis.error_analysis import CSV_FILE, JSON_FILE
    from ca_biped.figures.plots import FIGURE_NAMES

    return [f"{name}.{f}" for name in FIGURE_NAMES for f in formats] + [CSV_FILE, JSON_FILE]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``ca-biped plot LOG --out DIR [--format ...] [--dpi N] [--force]``."""
    p.add_argument("log", type=Path, metavar="LOG", help="rollout log (*.mcap or *.mcap.active)")
    add_output_arguments(p)


def _err(message: str) -> None:
    print(message, file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Run ``ca-biped plot``: all figures of one log; prints the error table."""
    from ca_biped.analysis.error_analysis import format_error_table
    from ca_biped.figures.plots import plot_log

    formats = formats_of(args)
    check_input_file(args.log, "LOG")
    check_output_dir(args.out, output_names(formats), force=args.force)
    skipped: list[str] = []
    result = plot_log(args.log, args.out, formats, args.dpi, report=skipped.append)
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
