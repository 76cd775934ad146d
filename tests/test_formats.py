"""Tests of ca_biped.figures.formats: the checks name what was wrong and what is valid, and
importing the module does not import matplotlib (the command line builds its options from it)."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from ca_biped.figures.formats import DEFAULT_DPI, FORMATS, check_dpi, check_formats


def test_check_formats_keeps_order_and_drops_repeats() -> None:
    assert check_formats(["SVG", "png", "svg"]) == ("svg", "png")
    assert check_formats(FORMATS) == ("png", "svg", "pdf")
    with pytest.raises(ValueError, match=r"\['gif'\]; valid: png, svg, pdf"):
        check_formats(["png", "gif"])
    with pytest.raises(ValueError, match=r"\(none\); valid: png, svg, pdf"):
        check_formats([])


@pytest.mark.parametrize("dpi", [150, DEFAULT_DPI, 1200])
def test_check_dpi_accepts_the_range(dpi: int) -> None:
    assert check_dpi(dpi) == dpi


@pytest.mark.parametrize("dpi", [149, 1201, 200.0, True, "200", None])
def test_check_dpi_rejects_the_rest(dpi: object) -> None:
    message = f"dpi = {dpi!r} is out of range; valid: an integer 150 to 1200"
    with pytest.raises(ValueError, match=re.escape(message)):
        check_dpi(dpi)


def test_importing_the_formats_does_not_import_matplotlib() -> None:
    code = (
        "import sys, ca_biped.figures.formats, ca_biped.cli.plot, ca_biped.cli.report; "
        "print('matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
