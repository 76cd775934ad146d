"""Error analysis of a walk against human data (paper Section 4), and its tables.

Per joint (hip, knee, ankle), the simulated mean gait cycle is compared with the human
mean of the log's speed class (Schwartz, Rozumalski & Trost 2008): RMSE and MAE [deg],
Pearson r and Spearman rho. The numbers are those of
:func:`ca_biped.analysis.gait_metrics.compare_with_reference`; this module gathers them for
a log and writes them as CSV, JSON and an aligned plain-text table.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any, Final, NamedTuple

from ca_biped.analysis.gait_cycles import log_gait_metrics, log_speed_class
from ca_biped.analysis.gait_metrics import GaitMetrics, JointComparison
from ca_biped.control.reference import CITATION
from ca_biped.logs.reader import RolloutLog

__all__ = [
    "CSV_FILE",
    "JSON_FILE",
    "ErrorAnalysis",
    "analyse_errors",
    "format_error_table",
    "write_error_tables",
]

#: File names :func:`write_error_tables` writes into its directory.
CSV_FILE: Final = "error_analysis.csv"
JSON_FILE: Final = "error_analysis.json"

_TABLE_COLUMNS: Final = ("joint", "rmse_deg", "mae_deg", "pearson_r", "spearman_rho")


class ErrorAnalysis(NamedTuple):
    """Per-joint errors of the simulated mean cycle against the human mean (Section 4)."""

    speed_class: str
    n_cycles: int  # strides pooled into the simulated mean (both legs)
    joints: dict[str, JointComparison]  # hip, knee, ankle

    def as_rows(self) -> list[dict[str, Any]]:
        """One dict per joint: joint, rmse_deg, mae_deg, pearson_r, spearman_rho, ..."""
        return [
            {
                "joint": joint,
                "rmse_deg": c.rmse_deg,
                "mae_deg": c.mae_deg,
                "pearson_r": c.pearson_r,
                "spearman_rho": c.spearman_rho,
                "n_cycles": self.n_cycles,
                "speed_class": self.speed_class,
            }
            for joint, c in self.joints.items()
        ]


def analyse_errors(log: RolloutLog, metrics: GaitMetrics | None = None) -> ErrorAnalysis:
    """RMSE and MAE [deg], Pearson r and Spearman rho of each joint's mean cycle.

    The simulated mean cycle is that of :func:`ca_biped.analysis.gait_cycles.log_gait_metrics`
    (both legs' strides after the first :data:`~ca_biped.analysis.gait_cycles.SKIP_STRIDES`,
    resampled to 0, 2, ..., 100 %); the human mean is the log's speed class of Schwartz et
    al. (2008), on the same grid.

    Args:
        log: The rollout log.
        metrics: The log's gait metrics, if already computed.

    Raises:
        NotEnoughDataError: Too few strides for a mean cycle.
    """
    m = log_gait_metrics(log) if metrics is None else metrics
    return ErrorAnalysis(log_speed_class(log), int(m.n_cycles), dict(m.comparison))


def format_error_table(analysis: ErrorAnalysis) -> str:
    """The error table as aligned plain text (for printing)."""
    head = f"{'joint':<6} {'RMSE [deg]':>11} {'MAE [deg]':>10} {'Pearson r':>10} {'Spearman':>9}"
    lines = [
        f"error analysis vs human {analysis.speed_class} mean, {analysis.n_cycles} strides",
        head,
    ]
    for joint, c in analysis.joints.items():
        lines.append(
            f"{joint:<6} {c.rmse_deg:>11.3f} {c.mae_deg:>10.3f} {c.pearson_r:>10.4f} "
            f"{c.spearman_rho:>9.4f}"
        )
    return "\n".join(lines)


def write_error_tables(analysis: ErrorAnalysis, out_dir: str | Path) -> tuple[Path, Path]:
    """Write :data:`CSV_FILE` and :data:`JSON_FILE` into ``out_dir`` (full float precision).

    Floats are written with ``repr`` in the CSV so that reading them back gives the same
    numbers bit for bit.

    Returns:
        The CSV and JSON paths.
    """
    out = Path(out_dir)
    csv_path = out / CSV_FILE
    json_path = out / JSON_FILE
    rows = analysis.as_rows()
    with open(csv_path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})
    payload = {
        "description": (
            "Simulated mean gait cycle vs the human mean of the speed class, per joint; "
            "angles in degrees over 0, 2, ..., 100 % of the gait cycle."
        ),
        "reference": CITATION,
        "speed_class": analysis.speed_class,
        "n_cycles": analysis.n_cycles,
        "joints": {r["joint"]: {k: r[k] for k in _TABLE_COLUMNS[1:]} for r in rows},
    }
    json_path.write_text(json.dumps(payload, indent=1) + "\n", encoding="utf-8")
    return csv_path, json_path
