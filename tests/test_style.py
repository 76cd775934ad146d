"""Tests of ca_biped.figures.style: saving, the style context and the sub-phase colours."""

from __future__ import annotations

from pathlib import Path

import matplotlib as mpl
import numpy as np
import pytest
from matplotlib.figure import Figure

from ca_biped.figures.style import (
    NO_PHASE_COLOUR,
    STYLE_RC,
    SUB_PHASE_COLOURS,
    SUB_PHASE_NAMES,
    logged_sub_phases,
    new_figure,
    phase_colour,
    phase_handles,
    phase_text_colour,
    plot_style,
    save_figure,
)


def _figure() -> Figure:
    with plot_style():
        fig = new_figure(4.0, 3.0)
        ax = fig.subplots()
        ax.plot([0.0, 1.0, 2.0], [0.0, 1.0, 0.5])
    return fig


def test_save_figure_writes_each_format_reproducibly(tmp_path: Path) -> None:
    fig = _figure()
    signatures = {"png": b"\x89PNG\r\n\x1a\n", "svg": b"<?xml", "pdf": b"%PDF-"}
    for fmt, head in signatures.items():
        first = save_figure(fig, tmp_path / f"a.{fmt}", dpi=150)
        assert first.read_bytes().startswith(head)
        if fmt != "svg":  # SVG ids are salted per process unless svg.hashsalt is set
            again = save_figure(fig, tmp_path / f"b.{fmt}", dpi=150)
            assert again.read_bytes() == first.read_bytes()
    # The format argument wins over the suffix.
    out = save_figure(fig, tmp_path / "figure.dat", "pdf")
    assert out.read_bytes().startswith(b"%PDF-")
    with pytest.raises(ValueError, match="unknown figure format 'gif'; valid: png, svg, pdf"):
        save_figure(fig, tmp_path / "figure.gif")
    with pytest.raises(ValueError, match="dpi = 100 is out of range"):
        save_figure(fig, tmp_path / "figure.png", dpi=100)


def test_plot_style_applies_only_inside() -> None:
    before = mpl.rcParams["font.size"]
    with plot_style():
        assert mpl.rcParams["font.size"] == STYLE_RC["font.size"]
        assert mpl.rcParams["pdf.fonttype"] == 42
    assert mpl.rcParams["font.size"] == before


def test_sub_phases_and_their_colours() -> None:
    codes = np.array([-1, 0, 7, 8, 13, 15])  # the high bit is the leg
    np.testing.assert_array_equal(logged_sub_phases(codes), [-1, 0, 7, 0, 5, 7])
    assert [phase_colour(s) for s in (0, 7)] == [SUB_PHASE_COLOURS[0], SUB_PHASE_COLOURS[7]]
    assert phase_colour(-1) == phase_colour(8) == NO_PHASE_COLOUR
    assert [phase_text_colour(s) for s in range(8)] == [
        "white",
        "black",
        "black",
        "black",
        "black",
        "white",
        "white",
        "white",
    ]
    handles = phase_handles()
    assert [h.get_label() for h in handles] == list(SUB_PHASE_NAMES)
    assert len(set(SUB_PHASE_COLOURS)) == len(SUB_PHASE_NAMES) == 8
