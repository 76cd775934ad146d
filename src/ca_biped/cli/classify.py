"""``ca-biped classify``: train and score the ELM and the baselines against the CA on logs.

Builds the phase data set of the given logs (:mod:`ca_biped.analysis.dataset`), runs the
grouped-CV protocol (:mod:`ca_biped.analysis.classification`), writes the JSON report and
the figures into ``--out`` (:mod:`ca_biped.figures.classification`) and prints the summary
table (:mod:`ca_biped.analysis.classification_report`). Warnings about the data go to
stderr, one line each.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from ca_biped.analysis.classification import CLASSIFIERS, ClassifyOptions, run_classification
from ca_biped.analysis.classification_report import format_table
from ca_biped.analysis.dataset import LEG_CHOICES, build_phase_dataset, expand_log_paths
from ca_biped.analysis.model_selection import ELMGrid
from ca_biped.figures.classification import write_outputs

__all__ = ["HELP", "add_arguments", "run"]

HELP = "train and score the ELM sub-phase classifier and baselines against the CA on logs"


def _int_list(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}"
        ) from None


def _float_list(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}"
        ) from None


def _str_list(text: str) -> tuple[str, ...]:
    return tuple(v.strip() for v in text.split(",") if v.strip())


def _add_grid_arguments(p: argparse.ArgumentParser) -> None:
    grid = ELMGrid()
    p.add_argument(
        "--elm-hidden",
        type=_int_list,
        default=grid.n_hidden,
        metavar="LIST",
        help=f"ELM grid: hidden nodes (default {','.join(map(str, grid.n_hidden))})",
    )
    p.add_argument(
        "--elm-activation",
        type=_str_list,
        default=grid.activation,
        metavar="LIST",
        help=f"ELM grid: node types (default {','.join(grid.activation)})",
    )
    p.add_argument(
        "--elm-c",
        type=_float_list,
        default=grid.C,
        metavar="LIST",
        help=f"ELM grid: ridge constants (default {','.join(f'{c:g}' for c in grid.C)})",
    )


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``ca-biped classify``."""
    p.add_argument("logs", nargs="+", type=Path, metavar="LOGS", help="*.mcap logs or folders")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument(
        "--with-contacts",
        action="store_true",
        help="also report every classifier on the features plus the foot-contact flags",
    )
    p.add_argument(
        "--folds", type=int, metavar="K", help="grouped folds over rollouts (default min(5, n))"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of folds and ELMs (default 0)")
    p.add_argument(
        "--leg", choices=LEG_CHOICES, default="both", help="target leg(s) (default both, pooled)"
    )
    p.add_argument(
        "--classifiers",
        type=_str_list,
        default=CLASSIFIERS,
        metavar="LIST",
        help=f"comma-separated subset of {','.join(CLASSIFIERS)} (default all)",
    )
    _add_grid_arguments(p)
    p.add_argument(
        "--inner-folds", type=int, default=3, metavar="K", help="inner search folds (default 3)"
    )


def run(args: argparse.Namespace) -> int:
    """Run ``ca-biped classify``: data set, training and tests, report, figures, table."""
    options = ClassifyOptions(
        folds=args.folds,
        seed=args.seed,
        with_contacts=args.with_contacts,
        leg=args.leg,
        classifiers=tuple(args.classifiers),
        elm_grid=ELMGrid(
            n_hidden=tuple(args.elm_hidden),
            activation=tuple(args.elm_activation),
            C=tuple(args.elm_c),
        ),
        inner_folds=args.inner_folds,
    )
    paths = expand_log_paths(args.logs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        dataset = build_phase_dataset(paths)
        result = run_classification(dataset, options)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    written = write_outputs(result, args.out)
    print(format_table(result.report))
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0
