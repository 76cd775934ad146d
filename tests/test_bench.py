"""The benchmark command's quick mode produces every figure (never asserts a timing)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from ca_biped.cli import main


def test_quick_bench_produces_every_figure(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--json", str(out)]) == 0
    results = json.loads(out.read_text())
    for key in ("bare", "closed_loop", "logged_default", "logged_full", "reader"):
        assert key in results, key
    for key in ("closed_loop", "logged_default", "logged_full"):
        entry = results[key]
        assert entry["steps_per_s"] > 0 and math.isfinite(entry["ratio"])
    for key in ("logged_default", "logged_full"):
        assert results[key]["mb_per_sim_minute"] > 0
    assert results["real_time_factor"] > 0
    assert results["reader"]["messages_per_s"] > 0
    assert {"cpu", "cores", "python", "mujoco", "numpy"} <= set(results["machine"])
    table = capsys.readouterr().out
    assert "| closed loop, no logging |" in table
