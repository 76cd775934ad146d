"""The ``ca-biped stability`` command (ca_biped.cli.stability).

The analysis it runs is tested module by module: test_stride_map.py, test_gait_floquet.py,
test_walks.py, test_pushes.py and test_sweeps.py.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from ca_biped.exceptions import ConfigError
from ca_biped.studies.sections import SECTION_LABELS

# ------------------------------------------------------------------ the command


def test_command_writes_results_and_figures(tmp_path: Path) -> None:
    from ca_biped.cli.stability import RESULTS_FILE, add_parser, run

    parser = argparse.ArgumentParser(prog="ca-biped")
    add_parser(parser.add_subparsers(dest="command"))
    out = tmp_path / "stab"
    args = parser.parse_args(
        [
            "stability",
            "--out",
            str(out),
            "--workers",
            "2",
            "--eps",
            "1e-4",
            "--settle-strides",
            "3",
            "--max-iter",
            "3",
            "--strides",
            "6",
            "--slopes",
            "0",
            "--no-pushes",
            "--no-robustness",
        ]
    )
    assert run(args) == 0
    results = json.loads((out / RESULTS_FILE).read_text())
    assert results["section_labels"] == list(SECTION_LABELS)
    flat = results["flat"]
    assert len(flat["central"]) == 1 and flat["central"][0]["eps"] == 1e-4
    assert len(flat["central"][0]["multipliers"]) == len(SECTION_LABELS)
    assert len(flat["fixed_point"]["history"]) == 3
    assert results["slopes"][0]["slope_deg"] == 0.0
    for name in ("limit_cycles.png", "multipliers.png", "convergence.png"):
        assert (out / name).stat().st_size > 1000


def test_command_rejects_bad_options(tmp_path: Path) -> None:
    from ca_biped.cli.stability import add_arguments, run

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    with pytest.raises(ConfigError, match="--eps"):
        run(parser.parse_args(["--out", str(tmp_path), "--eps", "0"]))
    with pytest.raises(ConfigError, match="--workers"):
        run(parser.parse_args(["--out", str(tmp_path), "--workers", "0"]))
