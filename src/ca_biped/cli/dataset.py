"""``ca-biped dataset``: run a varied set of training rollouts in parallel processes.

Plans the rollouts (:func:`ca_biped.studies.training_set.plan_training_set`), runs them
over ``--workers`` processes (:func:`ca_biped.studies.training_set.make_training_set`),
prints one line per finished rollout and a summary naming the manifest and the next
command. ``--jobs`` is a deprecated alias of ``--workers``.

Every option is checked before the first rollout: the numbers by the parser (each error
names the option, its unit and valid range), ``--workers``, and every planned log and the
manifest in ``--out`` (writable; an existing log is replaced only with ``--force``, and
what is not a regular file or a running rollout's log never).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final

from ca_biped.cli.common import (
    add_force_argument,
    add_noise_arguments,
    add_out_argument,
    add_seed_argument,
    add_workers_argument,
    check_output_dir,
    integer,
    number,
)
from ca_biped.constants import MAX_ABS_SLOPE_DEG, MAX_ROLLOUT_DURATION_S
from ca_biped.logs.targets import check_log_target
from ca_biped.studies.parallel import validate_workers
from ca_biped.studies.training_set import (
    MANIFEST_NAME,
    TrainingRun,
    make_training_set,
    plan_training_set,
)

__all__ = ["HELP", "add_arguments", "run"]

HELP = "run a varied set of training rollouts (slopes, pushes) in parallel processes"

#: Most rollouts of one set: a plan is built whole before the first rollout runs, and
#: 1000 rollouts of the default 20 s are already hours of simulation on a few cores.
MAX_COUNT: Final = 1000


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

    add_out_argument(p, "folder for the logs (created if needed)", metavar="DIR", required=True)
    p.add_argument(
        "--count",
        type=integer(1, MAX_COUNT, "rollouts"),
        default=12,
        metavar="N",
        help=f"rollouts, 1 to {MAX_COUNT} (default 12)",
    )
    p.add_argument(
        "--duration",
        type=number("s", 0.0, MAX_ROLLOUT_DURATION_S, low_open=True),
        default=20.0,
        metavar="S",
        help=f"each rollout [s], > 0 up to {MAX_ROLLOUT_DURATION_S:g} (default 20)",
    )
    add_seed_argument(
        p,
        help=(
            "seed of the plan, >= 0 (default 0); rollout i is seeded SEED + i, which draws "
            "its --init-noise and --noise"
        ),
        checked=True,
    )
    add_noise_arguments(p)
    p.add_argument(
        "--max-slope",
        type=number("deg", 0.0, MAX_ABS_SLOPE_DEG),
        default=4.0,
        metavar="DEG",
        help=f"slopes are spread over [-DEG, DEG] [deg], 0 to {MAX_ABS_SLOPE_DEG:g} (default 4)",
    )
    p.add_argument(
        "--speed-class",
        action="append",
        choices=SPEED_CLASSES,
        dest="speed_classes",
        metavar="CLASS",
        help=f"speed class, repeatable, used in turn (default Free; {', '.join(SPEED_CLASSES)})",
    )
    add_workers_argument(p, "processes for the rollouts, >= 1")
    p.add_argument(
        "--jobs",
        type=int,
        dest="workers",
        action=_DeprecatedJobs,
        metavar="N",
        help="deprecated alias of --workers",
    )
    add_force_argument(p, "overwrite existing logs and manifest")


def _check_targets(args: argparse.Namespace, logs: Sequence[Path]) -> None:
    """Before any rollout: ``--out`` can take the manifest and every planned log."""
    check_output_dir(args.out, [MANIFEST_NAME], force=args.force)
    for log in logs:
        try:
            check_log_target(log, overwrite=args.force)
        except FileExistsError as exc:
            raise FileExistsError(f"--out {args.out}: {exc}") from None


def _print_run(run: TrainingRun) -> None:
    push = "no push" if run.push is None else f"push {run.push['force_n']:+g} N"
    print(
        f"{Path(run.path).name}: {run.termination}, {run.strides} strides, "
        f"{run.duration_s:.1f} s, slope {run.slope_deg:+.2f} deg, {push}",
        flush=True,
    )


def run(args: argparse.Namespace) -> int:
    """Run ``ca-biped dataset``: plan, run in parallel, print one line per rollout."""
    validate_workers(args.workers, "--workers")
    plan = plan_training_set(
        args.out,
        args.count,
        duration_s=args.duration,
        seed=args.seed,
        max_slope_deg=args.max_slope,
        speed_classes=tuple(args.speed_classes or ("Free",)),
        overwrite=args.force,
        init_noise=args.init_noise,
        noise=args.noise,
    )
    _check_targets(args, [o.log_path for o in plan if o.log_path is not None])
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
