"""Scores of predicted against true gait sub-phase labels: accuracy, macro-F1, confusion.

Rows of every confusion matrix are the truth, columns the prediction (scikit-learn's
convention). A class absent from both truth and prediction says nothing about a
classifier, so it is left out of the macro average instead of counting as F1 = 0 or 1.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from ca_biped.analysis.dataset import N_PHASES, PHASE_NAMES
from ca_biped.exceptions import NotEnoughDataError

__all__ = ["LabelScores", "score_labels"]


class LabelScores(NamedTuple):
    """Agreement of predicted with true sub-phase labels.

    Attributes:
        n: Number of scored samples.
        accuracy: Fraction of samples predicted right (the confusion trace / n).
        macro_f1: Mean of the per-class F1 over ``f1_classes``.
        f1_classes: Classes that occur in the truth or the prediction (the classes the
            macro average runs over; a class absent from both says nothing).
        precision, recall, f1: (8,) per class; precision is NaN for a class never
            predicted, recall NaN for a class never true, F1 NaN for a class in neither.
        support: (8,) true samples per class.
        confusion: (8, 8) counts, rows: truth, columns: prediction.
    """

    n: int
    accuracy: float
    macro_f1: float
    f1_classes: tuple[int, ...]
    precision: np.ndarray
    recall: np.ndarray
    f1: np.ndarray
    support: np.ndarray
    confusion: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (NaN as null), with per-phase entries by name.

        With other than the 8 sub-phase classes the classes are named by their code.
        """
        names = _class_names(self.confusion.shape[0])
        per_phase = {
            name: {
                "precision": _finite_or_none(self.precision[k]),
                "recall": _finite_or_none(self.recall[k]),
                "f1": _finite_or_none(self.f1[k]),
                "support": int(self.support[k]),
            }
            for k, name in enumerate(names)
        }
        return {
            "n": self.n,
            "accuracy": _finite_or_none(self.accuracy),
            "macro_f1": _finite_or_none(self.macro_f1),
            "macro_f1_classes": [names[k] for k in self.f1_classes],
            "per_phase": per_phase,
            "labels": list(names),
            "confusion": self.confusion.tolist(),
        }


def _class_names(n_classes: int) -> tuple[str, ...]:
    if n_classes == N_PHASES:
        return PHASE_NAMES
    return tuple(str(k) for k in range(n_classes))


def _finite_or_none(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _checked_labels(
    truth: npt.ArrayLike, predicted: npt.ArrayLike, n_classes: int
) -> tuple[np.ndarray, np.ndarray]:
    """Both label arrays as int64, after checking shapes and ranges."""
    t = np.asarray(truth)
    p = np.asarray(predicted)
    if t.shape != p.shape or t.ndim != 1:
        raise ValueError(f"truth and predicted must be 1-D of one shape, got {t.shape}, {p.shape}")
    if t.size == 0:
        raise NotEnoughDataError("no samples to score")
    for name, labels in (("truth", t), ("predicted", p)):
        if np.any((labels < 0) | (labels >= n_classes)):
            bad = labels[(labels < 0) | (labels >= n_classes)][0].item()
            raise ValueError(
                f"{name} holds the label {bad!r}; valid: 0..{n_classes - 1} (remove "
                "unlabelled samples before scoring)"
            )
    return t.astype(np.int64), p.astype(np.int64)


def score_labels(
    truth: npt.ArrayLike, predicted: npt.ArrayLike, n_classes: int = N_PHASES
) -> LabelScores:
    """Accuracy, macro-F1, per-class precision / recall / F1 and the confusion matrix.

    Args:
        truth: (n,) true class codes 0..n_classes-1.
        predicted: (n,) predicted class codes 0..n_classes-1.
        n_classes: Number of classes.

    Raises:
        ValueError: Shapes differ, or codes out of range (e.g. -1 "unlabelled" samples,
            which must be removed before scoring).
        NotEnoughDataError: No samples.
    """
    t, p = _checked_labels(truth, predicted, n_classes)
    confusion = np.zeros((n_classes, n_classes), dtype=np.int64)
    np.add.at(confusion, (t, p), 1)
    tp = np.diag(confusion).astype(np.float64)
    support = confusion.sum(axis=1)
    predicted_count = confusion.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        precision = np.where(predicted_count > 0, tp / predicted_count, np.nan)
        recall = np.where(support > 0, tp / support, np.nan)
        denominator = support + predicted_count  # 2 TP + FP + FN
        f1 = np.where(denominator > 0, 2.0 * tp / denominator, np.nan)
    present = np.flatnonzero(denominator > 0)
    return LabelScores(
        n=int(t.size),
        accuracy=float(tp.sum() / t.size),
        macro_f1=float(np.mean(f1[present])),
        f1_classes=tuple(int(k) for k in present),
        precision=precision,
        recall=recall,
        f1=f1,
        support=support,
        confusion=confusion,
    )
