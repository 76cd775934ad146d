"""Figures of a classification report: confusion matrices, the paper's Fig. 2, the speed sweep.

Every function draws from the JSON-ready report of
:func:`~ca_biped.analysis.classification.run_classification` (not from the classifiers),
so a saved ``classify_report.json`` can be drawn again without retraining.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ca_biped.analysis.classification import (
    CLASSIFIER_LABELS,
    CLASSIFIERS,
    PAPER_ACCURACY,
    TARGET_SPEEDUP,
    ClassificationResult,
)
from ca_biped.analysis.classification_report import write_report
from ca_biped.analysis.dataset import N_PHASES, PHASE_NAMES

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

# matplotlib is imported where used: the ``ca-biped`` command line imports this module when
# it starts, and every command would pay for it.

__all__ = ["write_figures", "write_outputs"]

#: One confusion panel: title, scores (``LabelScores.to_dict()``), truth and prediction names.
_Panel = tuple[str, dict[str, Any], str, str]


def _slug(feature_set: str) -> str:
    return feature_set.replace("+", "_")


def _draw_confusion(
    ax: Axes, confusion: np.ndarray, title: str, truth: str, predicted: str
) -> None:
    """Row-normalised colours (recall per true class) with the counts written in."""
    counts = np.asarray(confusion, dtype=np.float64)
    rows = counts.sum(axis=1, keepdims=True)
    share = np.divide(counts, rows, out=np.zeros_like(counts), where=rows > 0)
    ax.imshow(share, vmin=0.0, vmax=1.0, cmap="Blues")
    ticks = np.arange(N_PHASES)
    ax.set_xticks(ticks, PHASE_NAMES, fontsize=7, rotation=45)
    ax.set_yticks(ticks, PHASE_NAMES, fontsize=7)
    ax.set_xlabel(predicted, fontsize=8)
    ax.set_ylabel(truth, fontsize=8)
    ax.set_title(title, fontsize=9)
    for i, j in itertools.product(range(N_PHASES), range(N_PHASES)):
        if counts[i, j]:
            ax.text(
                j,
                i,
                f"{int(counts[i, j])}",
                ha="center",
                va="center",
                fontsize=5,
                color="white" if share[i, j] > 0.5 else "black",
            )


def _save_figure(fig: Figure, path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=120)
    return path


def _confusion_figure(panels: list[_Panel], path: Path) -> Path:
    from matplotlib.figure import Figure

    columns = 2 if len(panels) == 4 else min(3, len(panels))
    rows = math.ceil(len(panels) / columns)
    fig = Figure(figsize=(4.0 * columns, 3.8 * rows), layout="constrained")
    axes = fig.subplots(rows, columns, squeeze=False)
    for ax, (title, scores, truth, predicted) in zip(axes.flat, panels, strict=False):
        _draw_confusion(
            ax,
            np.asarray(scores["confusion"]),
            f"{title}\nacc {100 * scores['accuracy']:.1f} %, macro-F1 {scores['macro_f1']:.3f}",
            truth,
            predicted,
        )
    for ax in list(axes.flat)[len(panels) :]:
        ax.set_axis_off()
    return _save_figure(fig, path)


def _mark_paper_accuracy(ax: Axes) -> None:
    ax.axhline(100.0 * PAPER_ACCURACY, color="tab:red", linestyle="--", linewidth=1.2)
    ax.annotate(
        f"paper: {100 * PAPER_ACCURACY:.0f} %",
        (0.0, 100.0 * PAPER_ACCURACY),
        xycoords=("axes fraction", "data"),
        xytext=(4, 3),
        textcoords="offset points",
        color="tab:red",
        fontsize=8,
        bbox={"facecolor": "white", "edgecolor": "none", "pad": 1.0},
    )


def _accuracy_figure(report: dict[str, Any], path: Path) -> Path:
    """The paper's Fig. 2: held-out accuracy against the CA per classifier."""
    from matplotlib.figure import Figure

    feature_sets = list(report["feature_sets"])
    first = report["feature_sets"][feature_sets[0]]["classifiers"]
    names = [n for n in CLASSIFIERS if n in first]
    fig = Figure(figsize=(2.0 + 1.2 * len(names) * len(feature_sets) ** 0.5, 4.2))
    fig.set_layout_engine("constrained")
    ax = fig.subplots()
    width = 0.8 / len(feature_sets)
    x = np.arange(len(names))
    for i, fs in enumerate(feature_sets):
        classifiers = report["feature_sets"][fs]["classifiers"]
        values = np.array([100.0 * classifiers[n]["vs_ca"]["accuracy"] for n in names])
        spread = np.array([100.0 * (classifiers[n]["fold_accuracy_std"] or 0.0) for n in names])
        offset = (i - (len(feature_sets) - 1) / 2) * width
        ax.bar(x + offset, values, width, yerr=spread, capsize=3, label=fs)
        for xi, value, sd in zip(x + offset, values, spread, strict=True):
            ax.annotate(
                f"{value:.1f}",
                (xi, value + sd),
                xytext=(0, 2),
                textcoords="offset points",
                ha="center",
                fontsize=7,
            )
    _mark_paper_accuracy(ax)
    ax.set_xticks(x, [CLASSIFIER_LABELS[n] for n in names], fontsize=8)
    ax.set_ylim(0.0, 108.0)
    ax.set_ylabel("held-out accuracy vs CA [%]")
    ax.set_title(
        "Gait sub-phase classification, held-out rollouts\n"
        "(bars: all folds pooled; whiskers: SD over folds)",
        fontsize=9,
    )
    ax.legend(fontsize=7, loc="lower right", framealpha=0.9)
    return _save_figure(fig, path)


def _sweep_figure(sweep: dict[str, Any], path: Path) -> Path:
    """ELM held-out accuracy against training time over n_hidden, with the SVM's point."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0, 3.6))
    fig.set_layout_engine("constrained")
    ax = fig.subplots()
    fit = [p["fit_s"] for p in sweep["elm"]]
    accuracy = [100.0 * p["accuracy"] for p in sweep["elm"]]
    ax.plot(fit, accuracy, "o-", label=f"ELM ({sweep['activation']}, C = {sweep['C']:g})")
    for p, xi, yi in zip(sweep["elm"], fit, accuracy, strict=True):
        ax.annotate(
            str(p["n_hidden"]), (xi, yi), xytext=(3, -9), textcoords="offset points", fontsize=7
        )
    if sweep["svm"] is not None:
        svm = sweep["svm"]
        ax.plot([svm["fit_s"]], [100.0 * svm["accuracy"]], "s", color="tab:red", label="SVM (RBF)")
        ax.axvline(
            svm["fit_s"] / TARGET_SPEEDUP,
            color="tab:gray",
            linestyle=":",
            linewidth=1,
            label=f"SVM time / {TARGET_SPEEDUP:g}",
        )
    ax.set_xscale("log")
    ax.set_xlabel("training time [s] (labels: hidden nodes)")
    ax.set_ylabel("held-out accuracy vs CA [%]")
    ax.set_title(f"Speed/accuracy on fold {sweep['fold']} (kinematic features)", fontsize=9)
    ax.legend(fontsize=7)
    return _save_figure(fig, path)


def _event_panels(report: dict[str, Any], classifiers: dict[str, Any]) -> list[_Panel]:
    """CA, ELM and the event-trained ELM against the event-based labels."""
    panels: list[_Panel] = []
    if report["ca_vs_events"]["all"] is not None:
        panels.append(("CA", report["ca_vs_events"]["all"], "event label", "CA label"))
    for n in ("elm", "elm_events"):
        if n in classifiers and classifiers[n]["vs_events"] is not None:
            panels.append(
                (CLASSIFIER_LABELS[n], classifiers[n]["vs_events"], "event label", "predicted")
            )
    return panels


def write_figures(report: dict[str, Any], out_dir: str | Path) -> list[Path]:
    """Draw the figures of ``report`` into ``out_dir`` (created if needed).

    Files: ``confusion_<feature set>.png`` (each classifier vs the CA);
    ``confusion_events_<feature set>.png`` (CA, ELM and the event-trained ELM vs the
    event-based labels); ``fig2_accuracy.png`` (the paper's Fig. 2 bar chart);
    ``elm_speed_accuracy.png`` (the speed sweep, when it ran).

    Returns:
        The files written.
    """
    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for fs, fs_report in report["feature_sets"].items():
        classifiers = fs_report["classifiers"]
        panels = [
            (CLASSIFIER_LABELS[n], classifiers[n]["vs_ca"], "CA label", "predicted")
            for n in CLASSIFIERS
            if n in classifiers and classifiers[n]["vs_ca"] is not None
        ]
        if panels:
            written.append(_confusion_figure(panels, folder / f"confusion_{_slug(fs)}.png"))
        event_panels = _event_panels(report, classifiers)
        if event_panels:
            written.append(
                _confusion_figure(event_panels, folder / f"confusion_events_{_slug(fs)}.png")
            )
    written.append(_accuracy_figure(report, folder / "fig2_accuracy.png"))
    sweep = report["feature_sets"]["kinematic"].get("speed_sweep")
    if sweep is not None:
        written.append(_sweep_figure(sweep, folder / "elm_speed_accuracy.png"))
    return written


def write_outputs(result: ClassificationResult, out_dir: str | Path) -> list[Path]:
    """Write the JSON report (:func:`~ca_biped.analysis.classification_report.write_report`)
    and then the figures (:func:`write_figures`) into ``out_dir``.

    Returns:
        The files written, the report first.
    """
    return [write_report(result.report, out_dir), *write_figures(result.report, out_dir)]
