"""``ca-biped bench``: every performance figure, each as a ratio to bare ``mj_step``.

The measurements are :mod:`ca_biped.studies.bench`; this module parses the options, reports
progress on stderr and prints the Markdown table on stdout.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Final

from ca_biped.cli.common import (
    EXIT_OK,
    add_force_argument,
    add_workers_argument,
    check_output_file,
)

__all__ = ["HELP", "add_arguments", "run"]

HELP: Final = "measure every performance figure as a ratio to bare mj_step, in one run"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``ca-biped bench``."""
    parser.add_argument("--quick", action="store_true", help="short smoke run (< 1 min)")
    parser.add_argument(
        "--json", type=Path, default=None, metavar="FILE", help="write the figures here (JSON)"
    )
    add_force_argument(parser, "overwrite an existing --json file")
    add_workers_argument(
        parser, "the parallel figures (Floquet, slope sweep) are timed with 1 and N processes"
    )


def run(args: argparse.Namespace) -> int:
    """Run ``ca-biped bench``; returns the exit status."""
    from ca_biped.studies.bench import format_table, run_benchmarks
    from ca_biped.studies.parallel import validate_workers

    validate_workers(args.workers, "--workers")
    if args.json is not None:  # before minutes of measuring
        check_output_file(args.json, "--json", force=args.force)

    def say(msg: str) -> None:
        print(f"[bench] {msg} ...", file=sys.stderr, flush=True)

    results = run_benchmarks(quick=args.quick, progress=say, workers=args.workers)
    print(format_table(results))
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=1) + "\n")
    return EXIT_OK
