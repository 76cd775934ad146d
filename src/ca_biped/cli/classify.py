"""``ca-biped classify``: train and score the ELM and the baselines against the CA on logs.

Builds the phase data set of the given logs (:mod:`ca_biped.analysis.dataset`), runs the
grouped-CV protocol (:mod:`ca_biped.analysis.classification`), writes the JSON report and
the figures into ``--out`` (:mod:`ca_biped.figures.classification`) and prints the summary
table (:mod:`ca_biped.analysis.classification_report`). Warnings about the data go to
stderr, one line each.

Every option is checked before any log is read: the lists of the ELM grid and the
classifiers item by item, ``--folds`` against the number of logs, each log (a readable
file, given once), and ``--out`` (writable; no earlier result there without ``--force``).
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Final, TypeVar

from ca_biped.analysis.classification import CLASSIFIERS, ClassifyOptions, run_classification
from ca_biped.analysis.classification_report import REPORT_NAME, format_table
from ca_biped.analysis.dataset import LEG_CHOICES, build_phase_dataset, expand_log_paths
from ca_biped.analysis.elm import ACTIVATIONS
from ca_biped.analysis.model_selection import ELMGrid
from ca_biped.cli.common import (
    add_force_argument,
    add_seed_argument,
    check_input_file,
    check_output_dir,
    integer,
)
from ca_biped.exceptions import ConfigError
from ca_biped.figures.classification import write_outputs

__all__ = ["HELP", "add_arguments", "run"]

HELP = "train and score the ELM sub-phase classifier and baselines against the CA on logs"

#: Most hidden nodes of one ELM candidate. The hidden-layer matrix is samples x nodes
#: float64: for the default 12-rollout set (about 48,000 samples) 5000 nodes is ~2 GB.
MAX_HIDDEN: Final = 5000

# What write_outputs may write into --out (ca_biped.figures.classification.write_figures
# names its figures after the feature sets "kinematic" and "kinematic+contacts").
_OUTPUT_FIGURES: Final = (
    "confusion_kinematic.png",
    "confusion_events_kinematic.png",
    "confusion_kinematic_contacts.png",
    "confusion_events_kinematic_contacts.png",
    "fig2_accuracy.png",
    "elm_speed_accuracy.png",
)

_T = TypeVar("_T")


def _list_of(item: Callable[[str], _T], *, unique: bool = False) -> Callable[[str], tuple[_T, ...]]:
    """An argparse ``type=``: comma-separated values, each parsed (and range-checked) by
    ``item``; at least one; with ``unique``, none twice."""

    def parse(text: str) -> tuple[_T, ...]:
        words = [w.strip() for w in text.split(",") if w.strip()]
        if not words:
            raise argparse.ArgumentTypeError(f"{text!r} lists no value")
        values = tuple(item(w) for w in words)
        if unique and len(set(values)) != len(values):
            raise argparse.ArgumentTypeError(f"{text!r} lists a value twice")
        return values

    parse.__name__ = "list"
    return parse


def _one_of(choices: Sequence[str]) -> Callable[[str], str]:
    def parse(text: str) -> str:
        if text not in choices:
            raise argparse.ArgumentTypeError(f"{text!r} is unknown; valid: {', '.join(choices)}")
        return text

    return parse


def _ridge_constant(text: str) -> float:
    """An ELM ridge constant C: a number > 0, or inf (no ridge term); dimensionless."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if math.isnan(value) or value <= 0:
        raise argparse.ArgumentTypeError(
            f"{text} is out of range; valid: greater than 0, or inf for no ridge term "
            "(dimensionless)"
        )
    return value


def _add_grid_arguments(p: argparse.ArgumentParser) -> None:
    grid = ELMGrid()
    p.add_argument(
        "--elm-hidden",
        type=_list_of(integer(1, MAX_HIDDEN, "nodes")),
        default=grid.n_hidden,
        metavar="LIST",
        help=f"ELM grid: hidden nodes, each 1 to {MAX_HIDDEN} "
        f"(default {','.join(map(str, grid.n_hidden))})",
    )
    p.add_argument(
        "--elm-activation",
        type=_list_of(_one_of(ACTIVATIONS)),
        default=grid.activation,
        metavar="LIST",
        help=f"ELM grid: node types, some of {','.join(ACTIVATIONS)} "
        f"(default {','.join(grid.activation)})",
    )
    p.add_argument(
        "--elm-c",
        type=_list_of(_ridge_constant),
        default=grid.C,
        metavar="LIST",
        help="ELM grid: ridge constants, dimensionless, each > 0 or inf "
        f"(default {','.join(f'{c:g}' for c in grid.C)})",
    )


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``ca-biped classify``."""
    p.add_argument(
        "logs",
        nargs="+",
        type=Path,
        metavar="LOGS",
        help="*.mcap logs or folders of them, each log once",
    )
    p.add_argument(
        "--out", type=Path, required=True, metavar="DIR", help="output folder (created if needed)"
    )
    add_force_argument(p, "overwrite an earlier report and figures in DIR")
    p.add_argument(
        "--with-contacts",
        action="store_true",
        help="also report every classifier on the features plus the foot-contact flags",
    )
    p.add_argument(
        "--folds",
        type=integer(2, unit="folds"),
        metavar="K",
        help="grouped folds over rollouts, 2 to the number of logs (default min(5, logs))",
    )
    add_seed_argument(p, help="seed of folds and ELMs, >= 0 (default 0)", checked=True)
    p.add_argument(
        "--leg", choices=LEG_CHOICES, default="both", help="target leg(s) (default both, pooled)"
    )
    p.add_argument(
        "--classifiers",
        type=_list_of(_one_of(CLASSIFIERS), unique=True),
        default=CLASSIFIERS,
        metavar="LIST",
        help=f"comma-separated subset of {','.join(CLASSIFIERS)} (default all)",
    )
    _add_grid_arguments(p)
    p.add_argument(
        "--inner-folds",
        type=integer(2, unit="folds"),
        default=3,
        metavar="K",
        help="inner search folds, >= 2, fewer when fewer training rollouts (default 3)",
    )


def _check_logs(paths: Sequence[Path], folds: int | None) -> None:
    """Each log a readable file, given once; ``folds`` at most the number of logs."""
    seen: dict[Path, Path] = {}
    for path in paths:
        check_input_file(path, "LOGS")
        key = path.resolve()
        if key in seen:  # one rollout in two groups would be tested on its own data
            also = "" if str(seen[key]) == str(path) else f" (as {seen[key]} and {path})"
            raise ConfigError(f"LOGS names {path} twice{also}; give each log once")
        seen[key] = path
    if folds is not None and folds > len(paths):
        raise ConfigError(
            f"--folds {folds} is out of range; valid: 2 to {len(paths)} folds "
            f"(one rollout per log, {len(paths)} logs given)"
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
    _check_logs(paths, args.folds)
    check_output_dir(args.out, [REPORT_NAME, *_OUTPUT_FIGURES], force=args.force)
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
