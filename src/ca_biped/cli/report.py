"""``ca-biped report LOG... --out DIR``: figures of several logs and one report page.

Draws the figures of each log into ``DIR/<log name>/`` and writes ``DIR/report.md`` and
``DIR/report.html`` (:func:`ca_biped.figures.report.build_report`). Skipped figures and
unreadable logs are reported on stderr, one line each. Exit status: 0 when every log gave
at least one figure; 2 (one line on stderr, no traceback) otherwise; the page is written
either way.

matplotlib is imported only when the command runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ca_biped.cli.common import EXIT_ERROR, EXIT_OK
from ca_biped.cli.plot import add_output_arguments, formats_of

__all__ = ["add_arguments", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``ca-biped report LOGS... --out DIR [--format ...] [--title T]``."""
    p.add_argument("logs", type=Path, nargs="+", metavar="LOG", help="rollout logs")
    add_output_arguments(p)
    p.add_argument("--title", default="ca-biped rollout report", help="title of the page")


def _err(message: str) -> None:
    print(message, file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Run ``ca-biped report``."""
    from ca_biped.figures.report import build_report

    lines: list[str] = []
    files = build_report(
        args.logs, args.out, formats_of(args), args.dpi, args.title, report=lines.append
    )
    for line in lines:
        _err(f"ca-biped report: {line}")
    drawn = sum(r.result.n_drawn for r in files.logs if r.result is not None)
    print(f"report: {files.markdown}, {files.html} ({drawn} figures from {len(files.logs)} logs)")
    if not files.ok:
        bad = [str(r.log_path) for r in files.logs if r.result is None or not r.result.n_drawn]
        _err(f"ca-biped report: error: no figure from {len(bad)} log(s): {', '.join(bad)}")
        return EXIT_ERROR
    return EXIT_OK
