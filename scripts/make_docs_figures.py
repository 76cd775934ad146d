#!/usr/bin/env python3
"""Regenerate the README figures ``docs/phase_portrait.png`` and ``docs/human_comparison.png``.

Runs the default rollout (the walking controller, seed 0, flat ground, ``Free`` speed
class) for 60 s into a temporary directory, then draws the hip/knee phase portraits and
the comparison with the human reference from its log (:mod:`ca_biped.figures.plots`), and prints
the error-analysis table. One command, from the repository root::

    .venv/bin/python scripts/make_docs_figures.py

Options: ``--duration S`` (default 60), ``--out DIR`` (default ``docs``), ``--dpi N``
(default 200). The rollout is deterministic, so the figures only change when the
controller, the model or the plotting code does.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from ca_biped.analysis.error_analysis import analyse_errors, format_error_table
from ca_biped.figures.formats import DEFAULT_DPI
from ca_biped.figures.human_comparison import plot_human_comparison
from ca_biped.figures.phase_portrait import plot_phase_portraits
from ca_biped.figures.style import save_figure
from ca_biped.logs.reader import load_log
from ca_biped.run.rollout import RolloutOptions, run_rollout

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated time [s]")
    parser.add_argument("--out", type=Path, default=ROOT / "docs", help="output directory")
    parser.add_argument("--dpi", type=int, default=DEFAULT_DPI, help="PNG resolution [dpi]")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="ca_biped_docs_") as tmp:
        log_path = Path(tmp) / "default_rollout.mcap"
        result = run_rollout(RolloutOptions(duration_s=args.duration, log_path=log_path))
        print(
            f"rollout: {result.termination}, {result.strides} strides, "
            f"{result.mean_speed_mps:.3f} m/s, t = {result.duration_s:.1f} s"
        )
        if result.fell:
            print(
                f"the default rollout fell ({result.reason}); figures not updated", file=sys.stderr
            )
            return 1
        log = load_log(log_path)
        figures = {
            "phase_portrait.png": plot_phase_portraits(log),
            "human_comparison.png": plot_human_comparison(log),
        }
        for name, fig in figures.items():
            print(f"wrote {save_figure(fig, args.out / name, dpi=args.dpi)}")
        print(format_error_table(analyse_errors(log)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
