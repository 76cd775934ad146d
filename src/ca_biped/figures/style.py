"""The look shared by every figure: matplotlib settings, colours, legends, titles, saving.

Figures are built with the object-oriented API (no ``pyplot``), so they never need a
display, never change the global backend and are not kept alive by a figure manager;
:func:`plot_style` applies :data:`STYLE_RC` only while a figure is built or saved.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Final

import matplotlib as mpl
import numpy as np
import numpy.typing as npt
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ca_biped.ca.rules import SUB_PHASE_MASK, SubPhase
from ca_biped.figures.formats import DEFAULT_DPI, FORMATS, check_dpi
from ca_biped.logs.reader import RolloutLog

__all__ = [
    "LEG_COLOURS",
    "LEG_DARK_COLOURS",
    "NO_PHASE_COLOUR",
    "STYLE_RC",
    "SUB_PHASE_COLOURS",
    "SUB_PHASE_NAMES",
    "log_title",
    "logged_sub_phases",
    "new_figure",
    "phase_colour",
    "phase_handles",
    "phase_text_colour",
    "plot_style",
    "save_figure",
]

#: Matplotlib settings shared by every figure (used through :func:`plot_style`).
STYLE_RC: Final[dict[str, Any]] = {
    "font.family": "DejaVu Sans",
    "font.size": 10.0,
    "axes.titlesize": 11.0,
    "axes.titleweight": "bold",
    "axes.labelsize": 10.0,
    "xtick.labelsize": 9.0,
    "ytick.labelsize": 9.0,
    "legend.fontsize": 9.0,
    "legend.frameon": False,
    "axes.grid": True,
    "grid.color": "0.85",
    "grid.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.axisbelow": True,
    "lines.linewidth": 1.5,
    "lines.solid_capstyle": "round",
    "figure.dpi": 100.0,
    "savefig.dpi": DEFAULT_DPI,
    "savefig.facecolor": "white",
    "figure.facecolor": "white",
    # Embed TrueType in PDFs: Type 3 fonts are rejected by many journals.
    "pdf.fonttype": 42,
    "svg.fonttype": "path",
}

#: Leg colours, the RGB of the model's left (blue) and right (orange) leg geoms.
LEG_COLOURS: Final[dict[str, tuple[float, float, float]]] = {
    "left": (0.3, 0.6, 0.9),
    "right": (0.9, 0.45, 0.3),
}
#: Darker versions for thin lines and text, which need more contrast on white.
LEG_DARK_COLOURS: Final[dict[str, tuple[float, float, float]]] = {
    "left": (0.12, 0.38, 0.68),
    "right": (0.75, 0.30, 0.12),
}
SUB_PHASE_NAMES: Final = tuple(p.name for p in SubPhase)
#: One fixed colour per Perry sub-phase (index = 3-bit code): stance warm, swing cool, in
#: gait-cycle order, so neighbouring sub-phases have neighbouring hues.
SUB_PHASE_COLOURS: Final = (
    "#a50026",  # IC
    "#e8602c",  # LR
    "#f9a73e",  # MSt
    "#d8b400",  # TSt
    "#8fbf3f",  # PSw
    "#1a9850",  # ISw
    "#2b83ba",  # MSw
    "#5e4fa2",  # TSw
)
#: Colour of samples without a CA code.
NO_PHASE_COLOUR: Final = "0.45"
# Sub-phases whose colour is dark enough to need white text on it: IC, ISw, MSw, TSw.
_DARK_PHASES: Final = frozenset({0, 5, 6, 7})


@contextmanager
def plot_style() -> Iterator[None]:
    """Context in which figures get the package's style (:data:`STYLE_RC`)."""
    with mpl.rc_context(dict(STYLE_RC)):  # type: ignore[arg-type]  # keys checked by mpl
        yield


def new_figure(width_in: float, height_in: float) -> Figure:
    """A figure of the given size [inch] with the constrained layout engine."""
    return Figure(figsize=(width_in, height_in), layout="constrained")


def save_figure(
    fig: Figure, path: str | Path, fmt: str | None = None, dpi: int = DEFAULT_DPI
) -> Path:
    """Write a figure as PNG, SVG or PDF.

    Args:
        fig: The figure.
        path: Output file; its suffix gives the format unless ``fmt`` is given.
        fmt: ``"png"``, ``"svg"`` or ``"pdf"``.
        dpi: Raster resolution [dots per inch], 150..1200 (also the PDF/SVG image DPI).

    Returns:
        The written path.

    Raises:
        ValueError: Unknown format or a resolution out of range.
    """
    p = Path(path)
    kind = (fmt or p.suffix.lstrip(".")).lower()
    if kind not in FORMATS:
        raise ValueError(f"unknown figure format {kind!r}; valid: {', '.join(FORMATS)}")
    check_dpi(dpi)
    # No creation dates in vector output, so regenerated figures are byte-identical.
    metadata = {"png": None, "svg": {"Date": None}, "pdf": {"CreationDate": None}}[kind]
    with plot_style():
        fig.savefig(p, format=kind, dpi=dpi, metadata=metadata)
    return p


def logged_sub_phases(code: npt.ArrayLike) -> np.ndarray:
    """Sub-phase 0..7 of logged CA codes; -1 where there is no code (a negative code)."""
    c = np.asarray(code, dtype=np.int64)
    return np.where(c >= 0, c & SUB_PHASE_MASK, -1)


def phase_colour(sub: int) -> str:
    """Colour of a sub-phase 0..7; :data:`NO_PHASE_COLOUR` for anything else."""
    return SUB_PHASE_COLOURS[sub] if 0 <= sub < 8 else NO_PHASE_COLOUR


def phase_text_colour(sub: int) -> str:
    """Colour of text written on a sub-phase's colour: white on the dark ones."""
    return "white" if sub in _DARK_PHASES else "black"


def phase_handles() -> list[Patch]:
    """Legend entries of the eight sub-phases, in gait-cycle order."""
    return [
        Patch(facecolor=SUB_PHASE_COLOURS[k], edgecolor="none", label=f"{name}")
        for k, name in enumerate(SUB_PHASE_NAMES)
    ]


def log_title(log: RolloutLog) -> str:
    """One line naming the log and its run: file, speed class, slope, push, termination."""
    run = log.run
    parts = [log.path.name]
    if run.get("speed_class"):
        parts.append(f"speed class {run['speed_class']}")
    slope = run.get("slope_deg")
    if slope not in (None, 0, 0.0):
        parts.append(f"slope {slope:g} deg")
    push = run.get("push")
    if isinstance(push, dict):
        parts.append(f"push {push.get('force_n', 0):g} N at {push.get('start_s', 0):g} s")
    parts.append(log.termination)
    return " | ".join(parts)
