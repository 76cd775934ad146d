"""Output formats and resolution of the figures, and their checks.

Kept apart from :mod:`ca_biped.figures.style` because the command line needs them to
build its options, and importing them must not import matplotlib (``ca-biped`` would pay
for it at every start).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

__all__ = ["DEFAULT_DPI", "FORMATS", "check_dpi", "check_formats"]

#: Figure file formats every writer here accepts.
FORMATS: Final = ("png", "svg", "pdf")
#: Resolution of raster output [dots per inch]; print journals ask for 150-300.
DEFAULT_DPI: Final = 200
_DPI_RANGE: Final = (150, 1200)  # [dots per inch]


def check_dpi(dpi: object) -> int:
    """``dpi`` if it is an integer in 150..1200 [dots per inch].

    Raises:
        ValueError: Anything else, naming the valid range.
    """
    low, high = _DPI_RANGE
    if isinstance(dpi, bool) or not isinstance(dpi, int) or not low <= dpi <= high:
        raise ValueError(f"dpi = {dpi!r} is out of range; valid: an integer {low} to {high}")
    return dpi


def check_formats(formats: Sequence[str]) -> tuple[str, ...]:
    """The formats, lower-cased, each once, in the given order.

    Raises:
        ValueError: None given, or one not in :data:`FORMATS`.
    """
    out = tuple(dict.fromkeys(str(f).lower() for f in formats))
    bad = [f for f in out if f not in FORMATS]
    if not out or bad:
        raise ValueError(f"unknown figure format(s) {bad or '(none)'}; valid: {', '.join(FORMATS)}")
    return out
