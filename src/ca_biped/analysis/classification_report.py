"""The classification report as files and text: the JSON report and the summary table.

The report itself is the JSON-ready dict that
:func:`~ca_biped.analysis.classification.run_classification` returns; its figures are
drawn by :mod:`ca_biped.figures.classification`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Final

import numpy as np
import orjson

__all__ = ["REPORT_NAME", "format_table", "write_report"]

#: The JSON report written by :func:`write_report`.
REPORT_NAME: Final = "classify_report.json"


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON-serialisable: {type(value).__name__}")


def write_report(report: dict[str, Any], out_dir: str | Path) -> Path:
    """Write ``report`` as :data:`REPORT_NAME` into ``out_dir`` (created if needed).

    Returns:
        The file written.
    """
    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / REPORT_NAME
    path.write_bytes(
        orjson.dumps(
            report, default=_json_default, option=orjson.OPT_INDENT_2 | orjson.OPT_SERIALIZE_NUMPY
        )
    )
    return path


def _pct(scores: dict[str, Any] | None, key: str = "accuracy") -> str:
    if scores is None or scores.get(key) is None:
        return "-"
    return f"{100.0 * scores[key]:.1f}" if key == "accuracy" else f"{scores[key]:.3f}"


def _classifier_rows(report: dict[str, Any]) -> list[str]:
    header = (
        f"{'features':<19} {'classifier':<22} {'acc CA':>7} {'F1 CA':>6} {'acc ev':>7} "
        f"{'F1 ev':>6} {'fit [s]':>8} {'pred [s]':>8}"
    )
    lines = [header, "-" * len(header)]
    for fs, fs_report in report["feature_sets"].items():
        for c in fs_report["classifiers"].values():
            fit = "-" if c["fit_s_median"] is None else f"{c['fit_s_median']:.3f}"
            predict = "-" if c["predict_s_median"] is None else f"{c['predict_s_median']:.3f}"
            lines.append(
                f"{fs:<19} {c['label']:<22} {_pct(c['vs_ca']):>7} "
                f"{_pct(c['vs_ca'], 'macro_f1'):>6} {_pct(c['vs_events']):>7} "
                f"{_pct(c['vs_events'], 'macro_f1'):>6} {fit:>8} {predict:>8}"
            )
    return lines


def format_table(report: dict[str, Any]) -> str:
    """A short plain-text summary of a report."""
    data = report["dataset"]
    lines = [
        f"{data['n_rollouts']} rollouts ({len(data['fell'])} fell), {data['n_samples']} samples "
        f"(leg: {report['target']['leg']}), {report['options']['folds_used']} grouped folds; "
        f"{data['event_unlabelled_dropped']} samples outside complete strides left out of the "
        "event scores",
        *_classifier_rows(report),
    ]
    ca = report["ca_vs_events"]["all"]
    lines.append(
        f"CA vs events: accuracy {_pct(ca)} %, macro-F1 {_pct(ca, 'macro_f1')} "
        f"(left {_pct(report['ca_vs_events']['per_leg']['left'])} %, right "
        f"{_pct(report['ca_vs_events']['per_leg']['right'])} %)"
    )
    for fs, fs_report in report["feature_sets"].items():
        chosen = [s["chosen"] for s in fs_report["elm_selection"]]
        if chosen:
            search = float(np.median([s["search_s"] for s in fs_report["elm_selection"]]))
            lines.append(
                f"ELM hyper-parameters per fold ({fs}; inner search {search:.1f} s per fold, "
                f"not in 'fit'): {chosen}"
            )
    for key, target in report["targets"].items():
        value = target["value"]
        shown = "-" if value is None else (f"{value:.1f}x" if "speedup" in key else f"{value:.3f}")
        lines.append(
            f"target {key}: {shown} (target {target['target']:g}) "
            f"{'met' if target['met'] else 'NOT met'}"
        )
    return "\n".join(lines)
