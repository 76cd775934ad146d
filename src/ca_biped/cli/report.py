"""``ca-biped report LOG... --out DIR``: figures of several logs and one report page.

Draws the figures of each log into ``DIR/<log name>/`` and writes ``DIR/report.md`` and
``DIR/report.html`` (:func:`ca_biped.figures.report.build_report`). A log's sub-directory
is named after its file, made safe (:func:`ca_biped.figures.report.figure_dir_names`): it
always lies inside ``DIR`` and never takes the page's own names.

Before any figure is drawn, every option is checked: each ``LOG`` must be an existing,
readable file, ``DIR`` must be writable, and no file the report would write may exist
there unless ``--force`` is given (what is not a regular file is never replaced). Skipped
figures and logs that turn out unreadable are reported on stderr, one line each.

Exit status: 0 when every log gave at least one figure; 2 (one line on stderr, no
traceback) otherwise. The page is written when at least one log could be read (it names
the others and why); when none could be read, nothing is written.

matplotlib is imported only when the command runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ca_biped.cli.common import EXIT_ERROR, EXIT_OK, check_input_file, check_output_dir
from ca_biped.cli.plot import add_output_arguments, formats_of, output_names

__all__ = ["add_arguments", "run"]

_DEFAULT_TITLE = "ca-biped rollout report"


def _title(text: str) -> str:
    """``--title``: one line of text (it is the page's heading and the HTML title)."""
    if not text.strip() or any(not c.isprintable() for c in text):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a title; valid: one line of printable text"
        )
    return text


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``ca-biped report LOGS... --out DIR [--format ...] [--title T]``."""
    p.add_argument("logs", type=Path, nargs="+", metavar="LOG", help="rollout logs")
    add_output_arguments(p)
    p.add_argument(
        "--title",
        type=_title,
        default=_DEFAULT_TITLE,
        help=f"title of the page, one line (default {_DEFAULT_TITLE!r})",
    )


def _err(message: str) -> None:
    print(message, file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Run ``ca-biped report``."""
    from ca_biped.figures.report import REPORT_FILES, build_report, figure_dir_names

    formats = formats_of(args)
    for log in args.logs:
        check_input_file(log, "LOG")
    per_log = output_names(formats)
    names = [
        *REPORT_FILES,
        *(f"{folder}/{name}" for folder in figure_dir_names(args.logs) for name in per_log),
    ]
    check_output_dir(args.out, names, force=args.force)
    lines: list[str] = []
    files = build_report(
        args.logs, args.out, formats, args.dpi, args.title, report=lines.append
    )  # raises, having written nothing, when no log can be read
    for line in lines:
        _err(f"ca-biped report: {line}")
    drawn = sum(r.result.n_drawn for r in files.logs if r.result is not None)
    print(f"report: {files.markdown}, {files.html} ({drawn} figures from {len(files.logs)} logs)")
    if not files.ok:
        bad = [str(r.log_path) for r in files.logs if r.result is None or not r.result.n_drawn]
        _err(f"ca-biped report: error: no figure from {len(bad)} log(s): {', '.join(bad)}")
        return EXIT_ERROR
    return EXIT_OK
