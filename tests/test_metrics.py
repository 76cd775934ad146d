"""Tests of ca_biped.analysis.metrics: accuracy, macro-F1, per-class scores, confusion."""

from __future__ import annotations

import numpy as np
import pytest

from ca_biped.analysis.metrics import score_labels
from ca_biped.exceptions import NotEnoughDataError


def test_scores_are_consistent_and_match_scikit_learn() -> None:
    metrics = pytest.importorskip("sklearn.metrics", reason="cross-check needs scikit-learn")
    rng = np.random.default_rng(0)
    truth = rng.integers(0, 7, 500)  # class 7 never true ...
    predicted = np.where(rng.uniform(size=500) < 0.7, truth, rng.integers(0, 8, 500))
    scores = score_labels(truth, predicted)
    assert scores.accuracy == pytest.approx(np.trace(scores.confusion) / scores.confusion.sum())
    assert scores.confusion.sum() == scores.n == 500
    assert scores.macro_f1 == pytest.approx(metrics.f1_score(truth, predicted, average="macro"))
    np.testing.assert_allclose(
        scores.recall[:7],
        metrics.recall_score(truth, predicted, labels=list(range(7)), average=None),
    )
    assert np.isnan(scores.recall[7])  # ... so its recall is undefined
    with pytest.raises(ValueError, match="label -1"):
        score_labels([0, -1], [0, 1])


def test_hand_counted_confusion_and_a_class_in_neither_is_left_out() -> None:
    truth = [0, 0, 1, 1, 2]
    predicted = [0, 1, 1, 1, 0]
    scores = score_labels(truth, predicted)
    np.testing.assert_array_equal(scores.confusion[:3, :3], [[1, 1, 0], [0, 2, 0], [1, 0, 0]])
    assert scores.confusion.sum() == 5 and scores.confusion.shape == (8, 8)
    assert scores.accuracy == pytest.approx(3 / 5)
    # F1 per class: 2 TP / (support + predicted): 2/4, 4/5, 0/1; classes 3..7 are in neither.
    assert scores.f1_classes == (0, 1, 2)
    assert scores.macro_f1 == pytest.approx((0.5 + 0.8 + 0.0) / 3)
    assert np.isnan(scores.precision[2]) and scores.recall[2] == 0.0  # never predicted
    assert np.isnan(scores.f1[3])
    described = scores.to_dict()
    assert described["per_phase"]["MSt"]["recall"] == 0.0
    assert described["per_phase"]["TSt"]["f1"] is None  # NaN becomes null
    assert described["macro_f1_classes"] == ["IC", "LR", "MSt"]
    assert score_labels([0, 1], [1, 1], n_classes=2).to_dict()["labels"] == ["0", "1"]


def test_bad_label_arrays_are_named() -> None:
    with pytest.raises(ValueError, match="1-D of one shape"):
        score_labels([0, 1], [0])
    with pytest.raises(ValueError, match=r"predicted holds the label 8; valid: 0\.\.7"):
        score_labels([0], [8])
    with pytest.raises(NotEnoughDataError, match="no samples"):
        score_labels([], [])
