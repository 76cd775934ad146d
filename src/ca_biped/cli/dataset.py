"""``ca-biped dataset``: run a varied set of training rollouts in parallel processes.

Plans the rollouts (:func:`ca_biped.studies.training_set.plan_training_set`), runs them
over ``--workers`` processes (:func:`ca_biped.studies.training_set.make_training_set`),
prints one line per finished rollout and a summary naming the manifest and the next
command. ``--jobs`` is a deprecated alias of ``--workers``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ca_biped.cli.common import add_workers_argument
from ca_biped.studies.training_set import (
    MANIFEST_NAME,
    TrainingRun,
    make_training_set,
    plan_training_set,
)

__all__ = ["HELP", "add_arguments", "run"]

HELP = "run a varied set of training rollouts (slopes, pushes) in parallel processes"


class _DeprecatedJobs(argparse.Action):
    """``--jobs N``: stores N as ``workers`` and says on stderr that it is deprecated."""

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: str | Sequence[Any] | None,
        option_string: str | None = None,
    ) -> None:
        print(
            f"ca-biped dataset: warning: {option_string} is deprecated; use --workers",
            file=sys.stderr,
        )
        setattr(namespace, self.dest, values)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``ca-biped dataset``."""
    from ca_biped.control.reference import SPEED_CLASSES

    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the logs")
    p.add_argument("--count", type=int, default=12, metavar="N", help="rollouts (default 12)")
    p.add_argument(
        "--duration", type=float, default=20.0, metavar="S", help="each rollout [s] (default 20)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the plan, >= 0 (default 0)")
    p.add_argument(
        "--max-slope",
        type=float,
        default=4.0,
        metavar="DEG",
        help="slopes are spread over [-DEG, DEG] (default 4)",
    )
    p.add_argument(
        "--speed-class",
        action="append",
        choices=SPEED_CLASSES,
        dest="speed_classes",
        metavar="CLASS",
        help=f"speed class, repeatable, used in turn (default Free; {', '.join(SPEED_CLASSES)})",
    )
    add_workers_argument(p, "processes for the rollouts")
    p.add_argument(
        "--jobs",
        type=int,
        dest="workers",
        action=_DeprecatedJobs,
        metavar="N",
        help="deprecated alias of --workers",
    )
    p.add_argument("--force", action="store_true", help="overwrite existing logs")


def _print_run(run: TrainingRun) -> None:
    push = "no push" if run.push is None else f"push {run.push['force_n']:+g} N"
    print(
        f"{Path(run.path).name}: {run.termination}, {run.strides} strides, "
        f"{run.duration_s:.1f} s, slope {run.slope_deg:+.2f} deg, {push}",
        flush=True,
    )


def run(args: argparse.Namespace) -> int:
    """Run ``ca-biped dataset``: plan, run in parallel, print one line per rollout."""
    plan = plan_training_set(
        args.out,
        args.count,
        duration_s=args.duration,
        seed=args.seed,
        max_slope_deg=args.max_slope,
        speed_classes=tuple(args.speed_classes or ("Free",)),
        overwrite=args.force,
    )
    runs = make_training_set(plan, workers=args.workers, progress=_print_run)
    outcomes: dict[str, int] = {}
    for r in runs:
        outcomes[r.termination] = outcomes.get(r.termination, 0) + 1
    summary = ", ".join(f"{n} {what}" for what, n in sorted(outcomes.items()))
    print(
        f"{len(runs)} rollouts in {args.out} ({summary}); manifest {args.out / MANIFEST_NAME}. "
        f"Next: ca-biped classify {args.out} --out {args.out / 'classify'}"
    )
    return 0
