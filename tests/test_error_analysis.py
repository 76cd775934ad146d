"""Tests of ca_biped.analysis.error_analysis: its tables (CSV, JSON, text) carry the numbers
unchanged. The numbers themselves are checked against an independent computation on a real
walk in tests/test_plots.py."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from ca_biped.analysis.error_analysis import (
    CSV_FILE,
    JSON_FILE,
    ErrorAnalysis,
    format_error_table,
    write_error_tables,
)
from ca_biped.analysis.gait_metrics import JointComparison
from ca_biped.control.reference import CITATION, JOINTS


@pytest.fixture()
def analysis() -> ErrorAnalysis:
    # Values with long expansions, so that any rounding on the way shows.
    joints = {
        j: JointComparison(
            pearson_r=0.9 - k / 7, spearman_rho=0.8 + k / 11, rmse_deg=5 / (k + 3), mae_deg=1 / 3
        )
        for k, j in enumerate(JOINTS)
    }
    return ErrorAnalysis("Slow", 7, joints)


def test_tables_round_trip_bit_for_bit(analysis: ErrorAnalysis, tmp_path: Path) -> None:
    csv_path, json_path = write_error_tables(analysis, tmp_path)
    assert (csv_path.name, json_path.name) == (CSV_FILE, JSON_FILE)
    rows = list(csv.DictReader(csv_path.open(encoding="utf-8")))
    payload = json.loads(json_path.read_text(encoding="utf-8"))
    assert [r["joint"] for r in rows] == list(JOINTS) == list(payload["joints"])
    assert payload["speed_class"] == "Slow" and payload["n_cycles"] == 7
    assert payload["reference"] == CITATION
    for row in rows:
        c = analysis.joints[row["joint"]]
        assert (row["n_cycles"], row["speed_class"]) == ("7", "Slow")
        for key in ("rmse_deg", "mae_deg", "pearson_r", "spearman_rho"):
            assert float(row[key]) == getattr(c, key)  # exact: written with repr
            assert payload["joints"][row["joint"]][key] == getattr(c, key)


def test_text_table_has_one_aligned_line_per_joint(analysis: ErrorAnalysis) -> None:
    lines = format_error_table(analysis).splitlines()
    assert lines[0] == "error analysis vs human Slow mean, 7 strides"
    assert len(lines) == 2 + len(JOINTS)
    assert len({len(line) for line in lines[1:]}) == 1  # columns line up
    hip = analysis.joints["hip"]
    assert lines[2].split() == [
        "hip",
        f"{hip.rmse_deg:.3f}",
        f"{hip.mae_deg:.3f}",
        f"{hip.pearson_r:.4f}",
        f"{hip.spearman_rho:.4f}",
    ]
