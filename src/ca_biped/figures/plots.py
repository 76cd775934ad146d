"""Every figure of a rollout log, drawn in one call: :func:`plot_log`.

The figures follow Semwal, Gaud & Nandi, "Human Gait State Prediction Using Cellular
Automata and Classification Using ELM", one module each:

* :mod:`~ca_biped.figures.phase_portrait` - hip and knee angle against angular velocity
  (Fig. 6);
* :mod:`~ca_biped.figures.stick_diagram` - the planar body at regular intervals over a
  stride (Fig. 3);
* :mod:`~ca_biped.figures.human_comparison` - hip, knee and ankle over the normalised gait
  cycle against the normative band of Schwartz, Rozumalski & Trost (2008) (Fig. 5);
* :mod:`~ca_biped.figures.ground_reaction` - each foot's vertical ground reaction over stance
  in body weights against the human double-hump target ranges (issue 15);
* :mod:`~ca_biped.figures.error_chart` - RMSE, MAE, Pearson r and Spearman rho per joint
  (Section 4); the numbers and their tables are :mod:`ca_biped.analysis.error_analysis`;
* :mod:`~ca_biped.figures.ca_timeline` - both legs' CA codes over time with the transition
  causes (Figs. 1 and 4).

Gait cycles come from the feet's contact forces exactly as in
:mod:`ca_biped.analysis.gait_metrics` (:mod:`ca_biped.analysis.gait_cycles`: same events, same
resampling, same leading strides left out), so the figures and the gait measures report the
same numbers.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Final, NamedTuple

import numpy as np
from matplotlib.figure import Figure

from ca_biped.analysis.error_analysis import ErrorAnalysis, analyse_errors, write_error_tables
from ca_biped.analysis.gait_cycles import GaitCycles, log_gait_cycles, log_gait_metrics
from ca_biped.analysis.gait_metrics import GaitMetrics
from ca_biped.exceptions import CaBipedError, LogFormatError, ModelError, NotEnoughDataError
from ca_biped.figures.ca_timeline import plot_ca_timeline
from ca_biped.figures.error_chart import plot_error_analysis
from ca_biped.figures.formats import DEFAULT_DPI, check_dpi, check_formats
from ca_biped.figures.ground_reaction import plot_ground_reaction
from ca_biped.figures.human_comparison import plot_human_comparison
from ca_biped.figures.phase_portrait import plot_phase_portraits
from ca_biped.figures.stick_diagram import plot_stick_diagram
from ca_biped.figures.style import log_title, save_figure
from ca_biped.logs.reader import RolloutLog, load_log

__all__ = ["FIGURE_NAMES", "PlotResult", "plot_log"]

#: Names of the figures :func:`plot_log` draws, in order (file stems of the outputs).
FIGURE_NAMES: Final = (
    "phase_portrait",
    "stick_diagram",
    "human_comparison",
    "ground_reaction",
    "error_analysis",
    "ca_timeline",
)


class PlotResult(NamedTuple):
    """What :func:`plot_log` wrote for one log."""

    log_path: Path
    out_dir: Path
    figures: dict[str, tuple[Path, ...]]  # figure name -> files (one per format)
    skipped: dict[str, str]  # figure name -> why it was not drawn
    tables: tuple[Path, ...]  # error_analysis.csv and .json, if computed
    error_analysis: ErrorAnalysis | None
    metrics: GaitMetrics | None
    notes: tuple[str, ...]  # warnings raised while loading (e.g. a salvaged log)
    log: RolloutLog

    @property
    def n_drawn(self) -> int:
        """Number of figures drawn."""
        return len(self.figures)

    def describe_skipped(self) -> str:
        """The skip reasons, each once, with the figures it applies to."""
        by_reason: dict[str, list[str]] = {}
        for name, reason in self.skipped.items():
            by_reason.setdefault(reason, []).append(name)
        return "; ".join(f"{reason} ({', '.join(names)})" for reason, names in by_reason.items())


class _Inputs(NamedTuple):
    """What the figures of a log are drawn from, each with why it is missing if it is."""

    cycles: GaitCycles | None
    cycles_error: str
    metrics: GaitMetrics | None
    analysis: ErrorAnalysis | None
    metrics_error: str  # why there are no metrics, hence no error analysis

    def need_cycles(self) -> GaitCycles:
        if self.cycles is None:
            raise NotEnoughDataError(self.cycles_error)
        return self.cycles

    def need_metrics(self) -> GaitMetrics:
        if self.metrics is None:
            raise NotEnoughDataError(self.metrics_error)
        return self.metrics

    def need_analysis(self) -> ErrorAnalysis:
        if self.analysis is None:
            raise NotEnoughDataError(self.metrics_error)
        return self.analysis


def _load(log: RolloutLog | str | Path) -> tuple[RolloutLog, list[str]]:
    """The loaded log and the warnings raised while loading it."""
    if isinstance(log, RolloutLog):
        return log, []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        loaded = load_log(log)
    return loaded, [str(w.message) for w in caught]


def _inputs(log: RolloutLog) -> _Inputs:
    try:
        cycles: GaitCycles | None = log_gait_cycles(log)
    except (NotEnoughDataError, ValueError) as exc:
        cycles, cycles_error = None, str(exc)
    else:
        cycles_error = ""
    try:
        metrics = log_gait_metrics(log)
    except (NotEnoughDataError, ValueError) as exc:
        return _Inputs(cycles, cycles_error, None, None, str(exc))
    return _Inputs(cycles, cycles_error, metrics, analyse_errors(log, metrics), "")


def _draw(draw: Callable[[], Figure]) -> Figure | str:
    """The figure ``draw`` makes, or why it could not be drawn."""
    try:
        return draw()
    except (NotEnoughDataError, ModelError, LogFormatError) as exc:
        return str(exc)
    except (CaBipedError, ValueError, IndexError, KeyError, np.linalg.LinAlgError) as exc:
        # Data the figure did not expect: skip it with the reason rather than stop the
        # other figures (this is a batch tool over logs of failed runs, too).
        return f"could not draw it ({type(exc).__name__}: {exc})"


def plot_log(
    log: RolloutLog | str | Path,
    out_dir: str | Path,
    formats: Sequence[str] = ("png",),
    dpi: int = DEFAULT_DPI,
    report: Callable[[str], None] | None = None,
) -> PlotResult:
    """Draw every figure that the log allows into ``out_dir`` (created if needed).

    Figures are written as ``<name>.<format>`` (:data:`FIGURE_NAMES`); the error table as
    ``error_analysis.csv`` and ``.json``. A figure that cannot be drawn (a log too short for
    a stride, a fall before the gait settled, a missing channel) is skipped and its reason
    recorded in :attr:`PlotResult.skipped` and passed to ``report``.

    Args:
        log: A loaded log or a log file.
        out_dir: Output directory.
        formats: Any of :data:`ca_biped.figures.formats.FORMATS`.
        dpi: Raster resolution [dots per inch].
        report: Called with a one-line message per skipped figure (e.g. print to stderr).

    Raises:
        LogFormatError: The file cannot be read as a rollout log.
        ValueError: Unknown format or bad dpi.
    """
    fmts = check_formats(formats)
    check_dpi(dpi)
    loaded, notes = _load(log)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    say = report or (lambda _msg: None)
    inputs = _inputs(loaded)
    tables = () if inputs.analysis is None else write_error_tables(inputs.analysis, out)
    drawers: dict[str, Callable[[], Figure]] = {
        "phase_portrait": lambda: plot_phase_portraits(loaded, inputs.need_cycles()),
        "stick_diagram": lambda: plot_stick_diagram(loaded, cycles=inputs.need_cycles()),
        "human_comparison": lambda: plot_human_comparison(loaded, inputs.need_metrics()),
        "ground_reaction": lambda: plot_ground_reaction(loaded),
        "error_analysis": lambda: plot_error_analysis(inputs.need_analysis(), log_title(loaded)),
        "ca_timeline": lambda: plot_ca_timeline(loaded),
    }
    figures: dict[str, tuple[Path, ...]] = {}
    skipped: dict[str, str] = {}
    for name in FIGURE_NAMES:
        drawn = _draw(drawers[name])
        if isinstance(drawn, str):
            skipped[name] = drawn
            say(f"{loaded.path}: {name} skipped: {drawn}")
        else:
            figures[name] = tuple(save_figure(drawn, out / f"{name}.{f}", f, dpi) for f in fmts)
    return PlotResult(
        loaded.path,
        out,
        figures,
        skipped,
        tables,
        inputs.analysis,
        inputs.metrics,
        tuple(notes),
        loaded,
    )
