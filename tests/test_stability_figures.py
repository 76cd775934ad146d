"""Figures of the stability study (ca_biped.figures.stability_figures)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ca_biped.figures.stability_figures import (
    LimitCycle,
    MultiplierSet,
    PushPoint,
    plot_convergence,
    plot_limit_cycles,
    plot_multipliers,
    plot_push_basin,
)


def test_every_figure_is_written_from_plain_numbers(tmp_path: Path) -> None:
    t = np.linspace(0.0, 2.0 * np.pi, 50)
    cycles = [LimitCycle(s, f"{s:+g} deg", 0.3 * np.sin(t), 2.0 * np.cos(t)) for s in (-2, 0, 2)]
    pushes = [
        PushPoint(p, d, math.nan if p == 0.5 else 100.0 + 50 * p)
        for p in (0.0, 0.5)
        for d in (1, -1)
    ]
    lam = np.array([0.25 + 0.1j, 0.25 - 0.1j, 2.5])  # one outside the view
    paths = [
        plot_limit_cycles(tmp_path / "a.png", cycles),
        plot_limit_cycles(tmp_path / "b.png", []),  # nothing walked: axes only
        plot_push_basin(tmp_path / "c.png", pushes, 0.2),
        plot_multipliers(tmp_path / "d.png", [MultiplierSet(1e-4, lam, lam * 0.5)], lam),
        plot_convergence(tmp_path / "e.png", np.logspace(0, -7, 11)),
    ]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 1000
