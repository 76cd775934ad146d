"""The benchmark command's quick mode produces every figure (never asserts a timing)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from ca_biped.cli.main import main


def test_quick_bench_produces_every_figure(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--json", str(out), "--workers", "2"]) == 0
    results = json.loads(out.read_text())
    for key in ("bare", "closed_loop", "logged_default", "logged_full", "reader"):
        assert key in results, key
    for key in ("closed_loop", "logged_default", "logged_full"):
        entry = results[key]
        assert entry["steps_per_s"] > 0 and math.isfinite(entry["ratio"])
    for key in ("logged_default", "logged_full"):
        assert results[key]["mb_per_sim_minute"] > 0
    assert results["real_time_factor"] > 0
    # The logging overhead at the default rate: a number from paired runs, never asserted
    # against its target here (timings on a shared machine).
    overhead = results["logging_overhead"]
    assert isinstance(overhead, float) and math.isfinite(overhead)
    assert results["targets"]["logging_overhead_max"] == 0.25
    pairs = results["logging_overhead_pairs"]
    assert pairs["pairs"] >= 1 and pairs["logged_steps_per_s"] > 0
    assert results["reader"]["messages_per_s"] > 0
    assert {"cpu", "cores", "python", "mujoco", "numpy"} <= set(results["machine"])
    names = [c["name"] for c in results["classifiers"]]
    assert any(n.startswith("ELM") for n in names) and any("linear" in n for n in names)
    for c in results["classifiers"]:
        assert c["train_s"] > 0 and 0.0 <= c["accuracy"] <= 1.0
    workers = sorted(e["workers"] for e in results["stability"])
    assert workers == [1, 1, 2, 2]
    assert all(e["seconds"] > 0 for e in results["stability"])
    table = capsys.readouterr().out
    assert "| closed loop, no logging |" in table
    assert "| logging overhead, default rate" in table and "<= 25 % |" in table
