"""Gait sub-phase classification from joint kinematics: the ELM against the CA, and baselines.

After Semwal, Gaud & Nandi, "Human Gait State Prediction Using Cellular Automata and
Classification Using ELM": an Extreme Learning Machine
(:class:`~ca_biped.analysis.elm.ELMClassifier`) learns a leg's gait sub-phase (8 classes,
IC..TSw) from the joint angles and angular velocities, and its labels on held-out rollouts
are scored against the CA's prediction.
The data set is :mod:`ca_biped.analysis.dataset` (both legs pooled, features mirrored so that
the labelled leg comes first; contact flags optional and reported separately).

Protocol
--------
* Grouped K-fold cross-validation over rollouts (:func:`~ca_biped.analysis.dataset.group_k_fold`):
  each rollout is held out exactly once and never shares a split with its own samples, so
  every sample gets exactly one held-out prediction per classifier; the pooled confusion
  matrix over all folds is the headline, the per-fold scores give the spread.
* Features are standardised with the mean and standard deviation of the training part
  only (:func:`fit_standardiser`).
* The ELM's ``n_hidden``, ``activation`` and ``C`` are chosen per outer fold by a grid
  (:class:`ELMGrid`) scored by an inner grouped cross-validation on the training rollouts
  only (:func:`select_elm_hyperparameters`); test rollouts are never looked at.
* Baselines on identical splits and features: the paper's linear regression
  (:class:`~ca_biped.analysis.elm.LeastSquaresClassifier`, least squares on one-hot targets), and,
  when scikit-learn is installed (the optional ``baselines`` extra), an RBF-kernel SVM
  (``sklearn.svm.SVC`` with its default ``C = 1`` and ``gamma = "scale"``, not tuned) and a
  multinomial logistic regression. Without scikit-learn those two are skipped with a
  warning and the rest runs.
* Scores: the classifiers (trained on the CA labels) against the CA labels ("ELM vs CA",
  the paper's comparison) and against the event-based ground truth from the foot forces
  ("ELM vs events"); the CA itself against the event-based truth ("CA vs events": is the
  CA's phase what the body is doing?); and an ELM trained on the event labels against
  them (can the kinematics tell the body's phase at all?). Accuracy, macro-F1,
  per-phase precision / recall / F1 and confusion matrices (rows: truth, columns:
  prediction), training and prediction times (``time.perf_counter``; BLAS limited to one
  thread when ``threadpoolctl`` is available, as libsvm is single-threaded).

Nothing is dropped to flatter a score: a class missing from a fold's training part is
reported, and its test samples stay in and count as errors; rollouts that share
identical samples (which would leak between training and test) are reported.
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import math
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final, NamedTuple

import numpy as np
import numpy.typing as npt
import orjson

from ca_biped import __version__
from ca_biped.analysis.dataset import (
    LEG_CHOICES,
    N_PHASES,
    PHASE_NAMES,
    PhaseDataset,
    Split,
    build_phase_dataset,
    expand_log_paths,
    group_k_fold,
)
from ca_biped.exceptions import ConfigError, NotEnoughDataError

# ca_biped.analysis.elm (scipy) and matplotlib are imported where used: the ``ca-biped`` command
# line imports this module for its argument parser, and every command would pay for them.

__all__ = [
    "CLASSIFIERS",
    "CLASSIFIER_LABELS",
    "PAPER_ACCURACY",
    "REPORT_NAME",
    "SWEEP_HIDDEN",
    "TARGET_ACCURACY",
    "TARGET_MACRO_F1",
    "TARGET_SPEEDUP",
    "ClassificationResult",
    "ClassifyOptions",
    "ClassifyWarning",
    "ELMGrid",
    "ELMSelection",
    "GridPoint",
    "LabelScores",
    "Standardiser",
    "add_classify_arguments",
    "fit_standardiser",
    "format_table",
    "run_classification",
    "run_classify_command",
    "score_labels",
    "select_elm_hyperparameters",
    "write_outputs",
]

#: Classifiers trained on the CA labels, in report order.
CLASSIFIERS: Final[tuple[str, ...]] = ("elm", "svm", "linear", "logistic")
#: Display names (``elm_events``: the ELM trained on the event-based labels).
CLASSIFIER_LABELS: Final[dict[str, str]] = {
    "elm": "ELM",
    "svm": "SVM (RBF)",
    "linear": "Linear regression",
    "logistic": "Logistic regression",
    "elm_events": "ELM trained on events",
}
_NEEDS_SKLEARN: Final = frozenset({"svm", "logistic"})
#: The accuracy the brief quotes for the paper's Fig. 2, drawn as a line in the bar chart.
PAPER_ACCURACY: Final = 0.60
#: Targets of the issue: ELM vs CA on held-out rollouts, kinematic features only ...
TARGET_ACCURACY: Final = 0.95
TARGET_MACRO_F1: Final = 0.93
#: ... and ELM training at least this many times faster than the RBF SVM.
TARGET_SPEEDUP: Final = 20.0
#: The JSON report written by :func:`write_outputs`.
REPORT_NAME: Final = "classify_report.json"
_REPORT_SCHEMA: Final = "ca-biped/classify-report/1"
_FEATURE_SETS: Final = (("kinematic", False), ("kinematic+contacts", True))


class ClassifyWarning(UserWarning):
    """Something that limits what a classification score means (see the report)."""


# ----------------------------------------------------------------------------- preprocessing


class Standardiser(NamedTuple):
    """Per-feature affine map to zero mean and unit variance, fitted on training data."""

    mean: np.ndarray
    scale: np.ndarray

    def transform(self, X: npt.ArrayLike) -> np.ndarray:
        """``(X - mean) / scale``."""
        return (np.asarray(X, dtype=np.float64) - self.mean) / self.scale


def fit_standardiser(X: npt.ArrayLike) -> Standardiser:
    """Mean and standard deviation of each column of ``X`` (n, d).

    A constant column (standard deviation 0, e.g. a contact flag that never changes in the
    training rollouts) gets scale 1: it is then 0 after centring and carries no weight,
    instead of dividing by zero.

    Raises:
        NotEnoughDataError: No rows.
        ValueError: Non-finite values.
    """
    array = np.asarray(X, dtype=np.float64)
    if array.ndim != 2 or array.shape[0] == 0:
        raise NotEnoughDataError(f"need a non-empty 2-D training set, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError("training features contain NaN or inf; drop those samples first")
    mean = array.mean(axis=0)
    scale = array.std(axis=0)
    return Standardiser(mean, np.where(scale > 0.0, scale, 1.0))


# ----------------------------------------------------------------------------- metrics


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
        """JSON-ready form (NaN as null), with per-phase entries by name."""
        per_phase = {
            name: {
                "precision": _finite_or_none(self.precision[k]),
                "recall": _finite_or_none(self.recall[k]),
                "f1": _finite_or_none(self.f1[k]),
                "support": int(self.support[k]),
            }
            for k, name in enumerate(PHASE_NAMES)
        }
        return {
            "n": self.n,
            "accuracy": _finite_or_none(self.accuracy),
            "macro_f1": _finite_or_none(self.macro_f1),
            "macro_f1_classes": [PHASE_NAMES[k] for k in self.f1_classes],
            "per_phase": per_phase,
            "labels": list(PHASE_NAMES),
            "confusion": self.confusion.tolist(),
        }


def _finite_or_none(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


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
    t = t.astype(np.int64)
    p = p.astype(np.int64)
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


# ----------------------------------------------------------------------------- ELM selection


@dataclass(frozen=True)
class ELMGrid:
    """Candidate ELM hyper-parameters (the full product is searched).

    Attributes:
        n_hidden: Hidden-node counts (positive ints).
        activation: Node types, from :data:`~ca_biped.analysis.elm.ACTIVATIONS`.
        C: Ridge constants (positive numbers).
        tolerance: Candidates whose inner-CV accuracy is within this of the best
            (absolute, as a fraction) count as tied; the tie goes to the fewest hidden
            nodes, the cheapest model to train and to run. 0 picks the best strictly.
    """

    n_hidden: tuple[int, ...] = (100, 200, 400, 800)
    activation: tuple[str, ...] = ("sigmoid", "rbf")
    C: tuple[float, ...] = (1e2, 1e4)
    tolerance: float = 0.002

    def __post_init__(self) -> None:
        from ca_biped.analysis.elm import ACTIVATIONS

        if not self.n_hidden or any(
            isinstance(h, bool) or not isinstance(h, (int, np.integer)) or h < 1
            for h in self.n_hidden
        ):
            raise ConfigError(f"n_hidden must be positive integers, got {self.n_hidden!r}")
        if not self.activation or any(a not in ACTIVATIONS for a in self.activation):
            raise ConfigError(
                f"activation must be some of {', '.join(ACTIVATIONS)}; got {self.activation!r}"
            )
        if not self.C or any(
            isinstance(c, bool)
            or not isinstance(c, (int, float, np.floating))
            or not (c > 0)
            or math.isnan(c)
            for c in self.C
        ):
            raise ConfigError(f"C must be positive numbers, got {self.C!r}")
        if not (math.isfinite(self.tolerance) and 0.0 <= self.tolerance < 1.0):
            raise ConfigError(f"tolerance = {self.tolerance!r} is out of range; valid: 0 <= t < 1")

    def candidates(self) -> list[dict[str, Any]]:
        """Every combination, as ``ELMClassifier`` keyword arguments."""
        return [
            {"n_hidden": int(h), "activation": a, "C": float(c)}
            for h, a, c in itertools.product(self.n_hidden, self.activation, self.C)
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "n_hidden": [int(h) for h in self.n_hidden],
            "activation": list(self.activation),
            "C": [float(c) for c in self.C],
            "tolerance": self.tolerance,
        }


#: Used when the training part has a single rollout (no inner cross-validation possible).
_FALLBACK_ELM: Final[dict[str, Any]] = {"n_hidden": 200, "activation": "sigmoid", "C": 1e3}


class GridPoint(NamedTuple):
    """Inner cross-validation result of one candidate."""

    params: dict[str, Any]
    mean_accuracy: float
    std_accuracy: float
    mean_fit_s: float


class ELMSelection(NamedTuple):
    """The chosen ELM hyper-parameters and the evidence."""

    chosen: dict[str, Any]
    points: tuple[GridPoint, ...]
    inner_folds: int  # 0: no search was possible (fallback parameters)
    note: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "chosen": self.chosen,
            "inner_folds": self.inner_folds,
            "note": self.note,
            "grid": [p._asdict() for p in self.points],
        }


def select_elm_hyperparameters(
    X: npt.ArrayLike,
    y: npt.ArrayLike,
    groups: npt.ArrayLike,
    grid: ELMGrid,
    *,
    inner_folds: int = 3,
    seed: int = 0,
) -> ELMSelection:
    """Choose ELM hyper-parameters by grouped cross-validation on these rows only.

    Pass only the training rollouts of an outer split: the inner folds hold out whole
    training rollouts in turn, standardising on the inner training part. The score is
    the accuracy; candidates within ``grid.tolerance`` of the best are tied and the tie
    goes to the fewest hidden nodes (then the higher accuracy).

    Args:
        X: (n, d) raw (unstandardised) features.
        y: (n,) labels.
        groups: (n,) rollout of each row.
        grid: The candidates.
        inner_folds: Folds of the inner cross-validation (reduced to the number of
            rollouts if there are fewer).
        seed: Seed of the ELMs' hidden layers and of the fold assignment.

    Returns:
        The selection. With a single rollout no inner fold is possible: the fallback
        parameters are returned and ``note`` says so.
    """
    from ca_biped.analysis.elm import ELMClassifier

    features = np.asarray(X, dtype=np.float64)
    labels = np.asarray(y)
    group_labels = np.asarray(groups)
    n_groups = int(np.unique(group_labels).size)
    if n_groups < 2:
        return ELMSelection(
            dict(_FALLBACK_ELM),
            (),
            0,
            f"only {n_groups} training rollout: no inner cross-validation possible, so the "
            f"fallback parameters {_FALLBACK_ELM} were used",
        )
    k = min(int(inner_folds), n_groups)
    splits = group_k_fold(group_labels, k, seed=seed)
    points = []
    for params in grid.candidates():
        accuracies, fit_times = [], []
        for i, split in enumerate(splits):
            train, test = split.train_index, split.test_index
            if np.unique(labels[train]).size < 2:
                continue
            scaler = fit_standardiser(features[train])
            model = ELMClassifier(**params, random_state=_derived_seed(seed, i))
            start = time.perf_counter()
            model.fit(scaler.transform(features[train]), labels[train])
            fit_times.append(time.perf_counter() - start)
            accuracies.append(model.score(scaler.transform(features[test]), labels[test]))
        if accuracies:
            points.append(
                GridPoint(
                    params,
                    float(np.mean(accuracies)),
                    float(np.std(accuracies)),
                    float(np.mean(fit_times)),
                )
            )
    if not points:
        return ELMSelection(
            dict(_FALLBACK_ELM),
            (),
            0,
            "no inner fold had two classes to train on: fallback parameters used",
        )
    best = max(p.mean_accuracy for p in points)
    tied = [p for p in points if p.mean_accuracy >= best - grid.tolerance]
    chosen = min(tied, key=lambda p: (p.params["n_hidden"], -p.mean_accuracy))
    note = (
        f"best inner-CV accuracy {best:.4f}; chosen {chosen.params} with "
        f"{chosen.mean_accuracy:.4f} (fewest hidden nodes within {grid.tolerance:g})"
    )
    return ELMSelection(dict(chosen.params), tuple(points), k, note)


def _derived_seed(seed: int, *parts: int) -> int:
    """A reproducible seed for one sub-task (fold, classifier) of a run."""
    return int(np.random.SeedSequence([seed, *parts]).generate_state(1)[0])


# ----------------------------------------------------------------------------- options


@dataclass(frozen=True)
class ClassifyOptions:
    """How :func:`run_classification` trains and tests.

    Attributes:
        folds: Outer folds (held-out rollout groups), 2 .. number of rollouts; None:
            ``min(5, number of rollouts)``.
        seed: Seed of the fold assignment and the ELMs' hidden layers.
        with_contacts: Also run every classifier on the features plus the contact flags
            (reported as a separate feature set; the kinematic set always runs).
        leg: ``"both"`` (pooled, default), ``"left"`` or ``"right"``.
        classifiers: Which of :data:`CLASSIFIERS` to run.
        elm_grid: ELM candidates for the inner search.
        inner_folds: Folds of the inner search, >= 2.
        train_on_events: Also train an ELM on the event-based labels (scored against
            them), with the hyper-parameters chosen for the CA labels.
        speed_sweep: On the first fold of the kinematic set, also time the ELM over
            :data:`SWEEP_HIDDEN` hidden nodes against the SVM (speed/accuracy trade-off).
    """

    folds: int | None = None
    seed: int = 0
    with_contacts: bool = False
    leg: str = "both"
    classifiers: tuple[str, ...] = CLASSIFIERS
    elm_grid: ELMGrid = field(default_factory=ELMGrid)
    inner_folds: int = 3
    train_on_events: bool = True
    speed_sweep: bool = True

    def __post_init__(self) -> None:
        if self.folds is not None and (
            isinstance(self.folds, bool) or not isinstance(self.folds, int) or self.folds < 2
        ):
            raise ConfigError(f"folds must be an integer >= 2 or None, got {self.folds!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"seed must be an integer >= 0, got {self.seed!r}")
        if self.leg not in LEG_CHOICES:
            raise ConfigError(f"leg must be one of {', '.join(LEG_CHOICES)}; got {self.leg!r}")
        if not self.classifiers or any(c not in CLASSIFIERS for c in self.classifiers):
            raise ConfigError(
                f"classifiers must be some of {', '.join(CLASSIFIERS)}; got {self.classifiers!r}"
            )
        if len(set(self.classifiers)) != len(self.classifiers):
            raise ConfigError(f"classifiers lists one twice: {self.classifiers!r}")
        if not isinstance(self.elm_grid, ELMGrid):
            raise ConfigError(f"elm_grid must be an ELMGrid, got {self.elm_grid!r}")
        if (
            isinstance(self.inner_folds, bool)
            or not isinstance(self.inner_folds, int)
            or self.inner_folds < 2
        ):
            raise ConfigError(f"inner_folds must be an integer >= 2, got {self.inner_folds!r}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "folds": self.folds,
            "seed": self.seed,
            "with_contacts": self.with_contacts,
            "leg": self.leg,
            "classifiers": list(self.classifiers),
            "elm_grid": self.elm_grid.to_dict(),
            "inner_folds": self.inner_folds,
            "train_on_events": self.train_on_events,
            "speed_sweep": self.speed_sweep,
        }


class ClassificationResult(NamedTuple):
    """Everything :func:`run_classification` produced.

    Attributes:
        report: JSON-ready report (what :func:`write_outputs` saves).
        predictions: feature set -> classifier -> (n,) held-out predicted codes (-1
            where a classifier made none, e.g. ``elm_events`` on unlabelled samples).
        dataset: The data set the predictions index (after the leg selection).
        splits: The outer folds.
    """

    report: dict[str, Any]
    predictions: dict[str, dict[str, np.ndarray]]
    dataset: PhaseDataset
    splits: list[Split]


# ----------------------------------------------------------------------------- training


def _load_sklearn() -> tuple[Any, Any] | str:
    """(SVC, LogisticRegression), or the reason scikit-learn is unusable."""
    try:
        from sklearn.linear_model import LogisticRegression
        from sklearn.svm import SVC
    except ImportError as exc:
        return f"scikit-learn is not importable ({exc})"
    return SVC, LogisticRegression


@contextlib.contextmanager
def _single_blas_thread() -> Iterator[bool]:
    """Limit BLAS/OpenMP pools to one thread if threadpoolctl is available."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield False
        return
    with threadpool_limits(limits=1):
        yield True


def _factories(
    names: Sequence[str], sklearn: tuple[Any, Any] | None
) -> dict[str, Callable[[dict[str, Any] | None, int], Any]]:
    """Constructors ``make(elm_params, seed)`` of the classifiers to run."""
    from ca_biped.analysis.elm import ELMClassifier, LeastSquaresClassifier

    def make_elm(params: dict[str, Any] | None, seed: int) -> Any:
        return ELMClassifier(**(params or _FALLBACK_ELM), random_state=seed)

    def make_linear(params: dict[str, Any] | None, seed: int) -> Any:
        return LeastSquaresClassifier()

    def make_svm(params: dict[str, Any] | None, seed: int) -> Any:
        assert sklearn is not None
        return sklearn[0](kernel="rbf", C=1.0, gamma="scale")

    def make_logistic(params: dict[str, Any] | None, seed: int) -> Any:
        assert sklearn is not None
        return sklearn[1](max_iter=2000)

    available: dict[str, Callable[[dict[str, Any] | None, int], Any]] = {
        "elm": make_elm,
        "linear": make_linear,
    }
    if sklearn is not None:
        available |= {"svm": make_svm, "logistic": make_logistic}
    return {name: available[name] for name in names if name in available}


class _Timed(NamedTuple):
    predicted: np.ndarray
    fit_s: float
    predict_s: float


def _fit_predict(
    model: Any, X_train: np.ndarray, y_train: np.ndarray, X_test: np.ndarray
) -> _Timed:
    start = time.perf_counter()
    model.fit(X_train, y_train)
    fit_s = time.perf_counter() - start
    start = time.perf_counter()
    predicted = np.asarray(model.predict(X_test), dtype=np.int64)
    return _Timed(predicted, fit_s, time.perf_counter() - start)


def _rollout_name(dataset: PhaseDataset, group: int) -> str:
    return Path(dataset.rollouts[group].path).name


def _note(notes: list[str], message: str) -> None:
    notes.append(message)
    warnings.warn(message, ClassifyWarning, stacklevel=3)


def run_classification(
    dataset: PhaseDataset, options: ClassifyOptions | None = None
) -> ClassificationResult:
    """Train and test every classifier on grouped folds of ``dataset``; score them.

    Raises:
        NotEnoughDataError: No samples, or fewer than two rollouts (nothing to hold out),
            or a fold whose training part has fewer than two classes.
        ConfigError: More folds than rollouts, or bad options.
    """
    options = options or ClassifyOptions()
    data = dataset.select_leg(options.leg)
    if data.n_samples == 0:
        raise NotEnoughDataError(f"the data set has no samples for leg {options.leg!r}")
    present_groups = np.unique(data.group)
    if present_groups.size < 2:
        only = ", ".join(_rollout_name(data, int(g)) for g in present_groups)
        raise NotEnoughDataError(
            f"need at least 2 rollouts to hold one out, got {present_groups.size} ({only}); "
            "give more logs (e.g. from `ca-biped dataset`)"
        )
    n_folds = options.folds if options.folds is not None else min(5, int(present_groups.size))
    if n_folds > present_groups.size:
        raise ConfigError(
            f"folds = {n_folds} is more than the {present_groups.size} rollouts; valid: 2 to "
            f"{present_groups.size}"
        )
    splits = group_k_fold(data.group, n_folds, seed=options.seed)
    notes: list[str] = list(data.warnings)
    y_ca = data.ca_label

    class_counts = np.bincount(y_ca, minlength=N_PHASES)
    absent = [PHASE_NAMES[k] for k in range(N_PHASES) if class_counts[k] == 0]
    if absent:
        _note(
            notes,
            f"the CA labels never show {', '.join(absent)} in these rollouts: those classes "
            "are left out of the macro averages",
        )
    sklearn = _load_sklearn()
    names = list(options.classifiers)
    if isinstance(sklearn, str):
        skipped = [n for n in names if n in _NEEDS_SKLEARN]
        if skipped:
            _note(
                notes,
                f"{sklearn}: skipped the {', '.join(CLASSIFIER_LABELS[n] for n in skipped)} "
                "baseline(s); install the 'baselines' extra for them",
            )
        names = [n for n in names if n not in _NEEDS_SKLEARN]
        factories = _factories(names, None)
    else:
        factories = _factories(names, sklearn)

    fold_info = []
    for k, split in enumerate(splits):
        train_classes = set(np.unique(y_ca[split.train_index]).tolist())
        test_classes, test_counts = np.unique(y_ca[split.test_index], return_counts=True)
        held = [_rollout_name(data, g) for g in split.test_groups]
        missing = {
            PHASE_NAMES[c]: int(n)
            for c, n in zip(test_classes.tolist(), test_counts.tolist(), strict=True)
            if c not in train_classes
        }
        if missing:
            listed = ", ".join(f"{name} ({n} test samples)" for name, n in missing.items())
            _note(
                notes,
                f"fold {k} (held out: {', '.join(held)}): class(es) {listed} missing from the "
                "training rollouts; no classifier can predict them, and they count as errors",
            )
        if len(train_classes) < 2:
            raise NotEnoughDataError(
                f"fold {k}: the training rollouts hold a single CA class "
                f"({PHASE_NAMES[next(iter(train_classes))]}); nothing to learn"
            )
        fold_info.append(
            {
                "fold": k,
                "test_rollouts": held,
                "train_rollouts": sorted(
                    _rollout_name(data, int(g)) for g in np.unique(data.group[split.train_index])
                ),
                "n_train": int(split.train_index.size),
                "n_test": int(split.test_index.size),
                "classes_missing_from_training": missing,
            }
        )

    feature_sets = [fs for fs in _FEATURE_SETS if not fs[1] or options.with_contacts]
    predictions: dict[str, dict[str, np.ndarray]] = {}
    feature_reports: dict[str, Any] = {}
    with _single_blas_thread() as single_thread:
        for fs_name, with_contacts in feature_sets:
            run = _run_feature_set(
                data,
                data.features(with_contacts),
                splits,
                factories,
                options,
                sweep=options.speed_sweep and not with_contacts,
                notes=notes,
                label=fs_name,
            )
            predictions[fs_name] = run.predictions
            feature_reports[fs_name] = {
                "features": list(data.feature_names(with_contacts)),
                "elm_selection": run.selections,
                "speed_sweep": run.sweep,
                "classifiers": {
                    name: _classifier_report(name, pred, run.timing[name], data, splits)
                    for name, pred in run.predictions.items()
                },
            }

    report = {
        "schema": _REPORT_SCHEMA,
        "ca_biped_version": __version__,
        "created_unix_s": time.time(),
        "options": options.to_dict() | {"folds_used": n_folds},
        "target": {
            "leg": options.leg,
            "description": _target_description(options.leg),
            "classes": list(PHASE_NAMES),
        },
        "timing": {
            "clock": "time.perf_counter",
            "blas_threads": 1 if single_thread else "library default",
            "svm": "sklearn.svm.SVC(kernel='rbf', C=1.0, gamma='scale'), untuned",
        },
        "dataset": _dataset_report(data),
        "folds": fold_info,
        "ca_vs_events": _ca_vs_events(data),
        "feature_sets": feature_reports,
        "paper_accuracy": PAPER_ACCURACY,
        "warnings": notes,
    }
    report["targets"] = _targets(report)
    return ClassificationResult(report, predictions, data, splits)


class _FeatureSetRun(NamedTuple):
    predictions: dict[str, np.ndarray]
    timing: dict[str, list[dict[str, float]]]
    selections: list[dict[str, Any]]
    sweep: dict[str, Any] | None


def _run_feature_set(
    data: PhaseDataset,
    X: np.ndarray,
    splits: list[Split],
    factories: dict[str, Callable[[dict[str, Any] | None, int], Any]],
    options: ClassifyOptions,
    *,
    sweep: bool,
    notes: list[str],
    label: str,
) -> _FeatureSetRun:
    """Train and test every classifier on every fold of one feature set."""
    from ca_biped.analysis.elm import ELMClassifier

    y_ca, y_event = data.ca_label, data.event_label
    preds = {name: np.full(data.n_samples, -1, dtype=np.int64) for name in factories}
    timing: dict[str, list[dict[str, float]]] = {name: [] for name in factories}
    selections: list[dict[str, Any]] = []
    sweep_report = None
    train_events = options.train_on_events and "elm" in factories
    if train_events:
        preds["elm_events"] = np.full(data.n_samples, -1, dtype=np.int64)
        timing["elm_events"] = []
    for k, split in enumerate(splits):
        train, test = split.train_index, split.test_index
        scaler = fit_standardiser(X[train])
        X_train, X_test = scaler.transform(X[train]), scaler.transform(X[test])
        params = None
        search_s = 0.0
        if "elm" in factories:
            start = time.perf_counter()
            selection = select_elm_hyperparameters(
                X[train],
                y_ca[train],
                data.group[train],
                options.elm_grid,
                inner_folds=options.inner_folds,
                seed=_derived_seed(options.seed, k, 1),
            )
            search_s = time.perf_counter() - start
            if selection.inner_folds == 0:
                _note(notes, f"{label}, fold {k}: {selection.note}")
            selections.append(selection.to_dict() | {"fold": k, "search_s": search_s})
            params = selection.chosen
        fold_results: dict[str, _Timed] = {}
        for name, make in factories.items():
            model = make(params, _derived_seed(options.seed, k, 2))
            timed = _fit_predict(model, X_train, y_ca[train], X_test)
            fold_results[name] = timed
            preds[name][test] = timed.predicted
            entry = {"fold": k, "fit_s": timed.fit_s, "predict_s": timed.predict_s}
            if name == "elm":
                entry["search_s"] = search_s
            timing[name].append(entry)
        if sweep and k == 0 and params is not None:
            sweep_report = _speed_sweep(
                X_train,
                y_ca[train],
                X_test,
                y_ca[test],
                params,
                fold_results.get("svm"),
                seed=_derived_seed(options.seed, k, 4),
            )
        if train_events:
            on_train = y_event[train] >= 0
            on_test = y_event[test] >= 0
            if np.unique(y_event[train][on_train]).size < 2 or not on_test.any():
                _note(
                    notes,
                    f"{label}, fold {k}: too few event-labelled samples to train or test the "
                    "ELM on the event labels",
                )
                continue
            model = ELMClassifier(
                **(params or _FALLBACK_ELM), random_state=_derived_seed(options.seed, k, 3)
            )
            timed = _fit_predict(
                model, X_train[on_train], y_event[train][on_train], X_test[on_test]
            )
            preds["elm_events"][test[on_test]] = timed.predicted
            timing["elm_events"].append(
                {"fold": k, "fit_s": timed.fit_s, "predict_s": timed.predict_s}
            )
    return _FeatureSetRun(preds, timing, selections, sweep_report)


#: Hidden-node counts of the speed/accuracy sweep.
SWEEP_HIDDEN: Final[tuple[int, ...]] = (25, 50, 100, 200, 400, 800, 1600)


def _speed_sweep(
    X_train: np.ndarray,
    y_train: np.ndarray,
    X_test: np.ndarray,
    y_test: np.ndarray,
    params: dict[str, Any],
    svm: _Timed | None,
    *,
    seed: int,
) -> dict[str, Any]:
    """ELM training time and held-out accuracy over ``n_hidden`` on one fold.

    The other hyper-parameters are the fold's chosen ones. Shows where the ELM's training
    time and accuracy meet the SVM's (whose numbers are from the same fold and features).
    """
    from ca_biped.analysis.elm import ELMClassifier

    points = []
    for n_hidden in SWEEP_HIDDEN:
        model = ELMClassifier(**(params | {"n_hidden": n_hidden}), random_state=seed)
        timed = _fit_predict(model, X_train, y_train, X_test)
        points.append(
            {
                "n_hidden": n_hidden,
                "fit_s": timed.fit_s,
                "predict_s": timed.predict_s,
                "accuracy": float(np.mean(timed.predicted == y_test)),
            }
        )
    return {
        "fold": 0,
        "activation": params["activation"],
        "C": params["C"],
        "elm": points,
        "svm": None
        if svm is None
        else {
            "fit_s": svm.fit_s,
            "predict_s": svm.predict_s,
            "accuracy": float(np.mean(svm.predicted == y_test)),
        },
    }


def _target_description(leg: str) -> str:
    if leg == "both":
        return (
            "sub-phase (8 classes) of a leg from both legs' hip, knee and ankle angles and "
            "velocities, mirrored so that the labelled leg comes first; both legs' samples "
            "pooled (the gait is symmetric: twice the data, one classifier)"
        )
    return (
        f"sub-phase (8 classes) of the {leg} leg from both legs' hip, knee and ankle angles "
        f"and velocities, the {leg} leg first"
    )


def _scores_or_none(truth: np.ndarray, predicted: np.ndarray) -> dict[str, Any] | None:
    return None if truth.size == 0 else score_labels(truth, predicted).to_dict()


def _classifier_report(
    name: str,
    predicted: np.ndarray,
    timing: list[dict[str, float]],
    data: PhaseDataset,
    splits: list[Split],
) -> dict[str, Any]:
    """Scores of one classifier's held-out predictions (pooled, per fold, per rollout)."""
    made = predicted >= 0
    labelled = data.event_label >= 0
    out: dict[str, Any] = {"label": CLASSIFIER_LABELS[name]}
    if name == "elm_events":
        out["trained_on"] = "event-based labels"
        out["vs_events"] = _scores_or_none(data.event_label[made], predicted[made])
        out["vs_ca"] = None
    else:
        out["trained_on"] = "CA labels"
        out["vs_ca"] = _scores_or_none(data.ca_label[made], predicted[made])
        both = made & labelled
        out["vs_events"] = _scores_or_none(data.event_label[both], predicted[both])
        completed = np.isin(
            data.group,
            [g for g, r in enumerate(data.rollouts) if r.termination == "completed"],
        )
        out["vs_ca_completed_rollouts"] = _scores_or_none(
            data.ca_label[made & completed], predicted[made & completed]
        )
        out["vs_ca_per_leg"] = {
            side: _scores_or_none(
                data.ca_label[made & (data.leg == k)], predicted[made & (data.leg == k)]
            )
            for k, side in enumerate(("left", "right"))
        }
    truth = data.event_label if name == "elm_events" else data.ca_label
    per_fold = []
    for k, split in enumerate(splits):
        rows = split.test_index[made[split.test_index]]
        entry: dict[str, Any] = {"fold": k, "n_test": int(rows.size)}
        if rows.size:
            scores = score_labels(truth[rows], predicted[rows])
            entry |= {"accuracy": scores.accuracy, "macro_f1": scores.macro_f1}
        per_fold.append(entry)
    for entry in timing:
        # fit_s, predict_s and, for the ELM, search_s (its inner hyper-parameter search).
        per_fold[int(entry["fold"])] |= {k: v for k, v in entry.items() if k != "fold"}
    out["per_fold"] = per_fold
    accuracies = [f["accuracy"] for f in per_fold if "accuracy" in f]
    out["fold_accuracy_mean"] = float(np.mean(accuracies)) if accuracies else None
    out["fold_accuracy_std"] = float(np.std(accuracies)) if accuracies else None
    fits = [t["fit_s"] for t in timing]
    out["fit_s_median"] = float(np.median(fits)) if fits else None
    out["predict_s_median"] = float(np.median([t["predict_s"] for t in timing])) if fits else None
    per_rollout = []
    for g, info in enumerate(data.rollouts):
        rows = np.flatnonzero((data.group == g) & made)
        if rows.size:
            per_rollout.append(
                {
                    "rollout": Path(info.path).name,
                    "termination": info.termination,
                    "n": int(rows.size),
                    "accuracy": float(np.mean(predicted[rows] == truth[rows])),
                }
            )
    out["per_rollout"] = per_rollout
    return out


def _dataset_report(data: PhaseDataset) -> dict[str, Any]:
    present = set(np.unique(data.group).tolist())
    return {
        "n_samples": data.n_samples,
        "n_rollouts": len(present),
        "ca_class_counts": dict(
            zip(PHASE_NAMES, np.bincount(data.ca_label, minlength=N_PHASES).tolist(), strict=True)
        ),
        "event_labelled": int(np.count_nonzero(data.event_label >= 0)),
        "event_unlabelled_dropped": data.event_unlabelled,
        "rollouts": [r.to_dict() for g, r in enumerate(data.rollouts) if g in present],
        "fell": [Path(r.path).name for g, r in enumerate(data.rollouts) if g in present and r.fell],
    }


def _ca_vs_events(data: PhaseDataset) -> dict[str, Any]:
    labelled = data.event_label >= 0
    return {
        "all": _scores_or_none(data.event_label[labelled], data.ca_label[labelled]),
        "per_leg": {
            side: _scores_or_none(
                data.event_label[labelled & (data.leg == k)],
                data.ca_label[labelled & (data.leg == k)],
            )
            for k, side in enumerate(("left", "right"))
        },
        "note": "truth: event-based labels; prediction: the CA's logged sub-phase",
    }


def _targets(report: dict[str, Any]) -> dict[str, Any]:
    classifiers = report["feature_sets"]["kinematic"]["classifiers"]
    out: dict[str, Any] = {}
    elm = classifiers.get("elm")
    if elm is not None and elm["vs_ca"] is not None:
        accuracy = elm["vs_ca"]["accuracy"]
        macro_f1 = elm["vs_ca"]["macro_f1"]
        out["elm_vs_ca_accuracy"] = {
            "value": accuracy,
            "target": TARGET_ACCURACY,
            "met": accuracy is not None and accuracy >= TARGET_ACCURACY,
        }
        out["elm_vs_ca_macro_f1"] = {
            "value": macro_f1,
            "target": TARGET_MACRO_F1,
            "met": macro_f1 is not None and macro_f1 >= TARGET_MACRO_F1,
        }
    svm = classifiers.get("svm")
    if elm is not None and svm is not None:
        ratios = [
            s["fit_s"] / e["fit_s"]
            for e, s in zip(elm["per_fold"], svm["per_fold"], strict=True)
            if e.get("fit_s") and s.get("fit_s") is not None
        ]
        speedup = float(np.median(ratios)) if ratios else None
        elm_acc = elm["vs_ca"]["accuracy"]
        svm_acc = svm["vs_ca"]["accuracy"]
        out["elm_training_speedup_over_svm"] = {
            "value": speedup,
            "per_fold": ratios,
            "target": TARGET_SPEEDUP,
            "elm_accuracy": elm_acc,
            "svm_accuracy": svm_acc,
            "met": speedup is not None and speedup >= TARGET_SPEEDUP and elm_acc >= svm_acc,
        }
    return out


# ----------------------------------------------------------------------------- outputs


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON-serialisable: {type(value).__name__}")


def _slug(feature_set: str) -> str:
    return feature_set.replace("+", "_")


def _draw_confusion(ax: Any, confusion: np.ndarray, title: str, truth: str, predicted: str) -> None:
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


def _save_figure(fig: Any, path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=120)
    return path


def _confusion_figure(panels: list[tuple[str, dict[str, Any], str, str]], path: Path) -> Path:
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


def write_outputs(result: ClassificationResult, out_dir: str | Path) -> list[Path]:
    """Write the JSON report and the figures into ``out_dir`` (created if needed).

    Files: :data:`REPORT_NAME`; ``confusion_<feature set>.png`` (each classifier vs the
    CA); ``confusion_events_<feature set>.png`` (CA, ELM and the event-trained ELM vs the
    event-based labels); ``fig2_accuracy.png`` (the paper's Fig. 2 bar chart);
    ``elm_speed_accuracy.png`` (the speed sweep, when it ran).

    Returns:
        The files written.
    """
    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    report = result.report
    written = []
    path = folder / REPORT_NAME
    path.write_bytes(
        orjson.dumps(
            report, default=_json_default, option=orjson.OPT_INDENT_2 | orjson.OPT_SERIALIZE_NUMPY
        )
    )
    written.append(path)
    for fs, fs_report in report["feature_sets"].items():
        classifiers = fs_report["classifiers"]
        panels = [
            (CLASSIFIER_LABELS[n], classifiers[n]["vs_ca"], "CA label", "predicted")
            for n in CLASSIFIERS
            if n in classifiers and classifiers[n]["vs_ca"] is not None
        ]
        if panels:
            written.append(_confusion_figure(panels, folder / f"confusion_{_slug(fs)}.png"))
        event_panels = []
        if report["ca_vs_events"]["all"] is not None:
            event_panels.append(("CA", report["ca_vs_events"]["all"], "event label", "CA label"))
        for n in ("elm", "elm_events"):
            if n in classifiers and classifiers[n]["vs_events"] is not None:
                event_panels.append(
                    (CLASSIFIER_LABELS[n], classifiers[n]["vs_events"], "event label", "predicted")
                )
        if event_panels:
            written.append(
                _confusion_figure(event_panels, folder / f"confusion_events_{_slug(fs)}.png")
            )
    written.append(_accuracy_figure(report, folder / "fig2_accuracy.png"))
    sweep = report["feature_sets"]["kinematic"].get("speed_sweep")
    if sweep is not None:
        written.append(_sweep_figure(sweep, folder / "elm_speed_accuracy.png"))
    return written


def _pct(scores: dict[str, Any] | None, key: str = "accuracy") -> str:
    if scores is None or scores.get(key) is None:
        return "-"
    return f"{100.0 * scores[key]:.1f}" if key == "accuracy" else f"{scores[key]:.3f}"


def format_table(report: dict[str, Any]) -> str:
    """A short plain-text summary of a report."""
    data = report["dataset"]
    lines = [
        f"{data['n_rollouts']} rollouts ({len(data['fell'])} fell), {data['n_samples']} samples "
        f"(leg: {report['target']['leg']}), {report['options']['folds_used']} grouped folds; "
        f"{data['event_unlabelled_dropped']} samples outside complete strides left out of the "
        "event scores",
    ]
    header = (
        f"{'features':<19} {'classifier':<22} {'acc CA':>7} {'F1 CA':>6} {'acc ev':>7} "
        f"{'F1 ev':>6} {'fit [s]':>8} {'pred [s]':>8}"
    )
    lines += [header, "-" * len(header)]
    for fs, fs_report in report["feature_sets"].items():
        for c in fs_report["classifiers"].values():
            fit = "-" if c["fit_s_median"] is None else f"{c['fit_s_median']:.3f}"
            predict = "-" if c["predict_s_median"] is None else f"{c['predict_s_median']:.3f}"
            lines.append(
                f"{fs:<19} {c['label']:<22} {_pct(c['vs_ca']):>7} "
                f"{_pct(c['vs_ca'], 'macro_f1'):>6} {_pct(c['vs_events']):>7} "
                f"{_pct(c['vs_events'], 'macro_f1'):>6} {fit:>8} {predict:>8}"
            )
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


# ----------------------------------------------------------------------------- command line


def _int_list(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}"
        ) from None


def _float_list(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}"
        ) from None


def _str_list(text: str) -> tuple[str, ...]:
    return tuple(v.strip() for v in text.split(",") if v.strip())


def add_classify_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``ca-biped classify``."""
    grid = ELMGrid()
    p.add_argument("logs", nargs="+", type=Path, metavar="LOGS", help="*.mcap logs or folders")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument(
        "--with-contacts",
        action="store_true",
        help="also report every classifier on the features plus the foot-contact flags",
    )
    p.add_argument(
        "--folds", type=int, metavar="K", help="grouped folds over rollouts (default min(5, n))"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of folds and ELMs (default 0)")
    p.add_argument(
        "--leg", choices=LEG_CHOICES, default="both", help="target leg(s) (default both, pooled)"
    )
    p.add_argument(
        "--classifiers",
        type=_str_list,
        default=CLASSIFIERS,
        metavar="LIST",
        help=f"comma-separated subset of {','.join(CLASSIFIERS)} (default all)",
    )
    p.add_argument(
        "--elm-hidden",
        type=_int_list,
        default=grid.n_hidden,
        metavar="LIST",
        help=f"ELM grid: hidden nodes (default {','.join(map(str, grid.n_hidden))})",
    )
    p.add_argument(
        "--elm-activation",
        type=_str_list,
        default=grid.activation,
        metavar="LIST",
        help=f"ELM grid: node types (default {','.join(grid.activation)})",
    )
    p.add_argument(
        "--elm-c",
        type=_float_list,
        default=grid.C,
        metavar="LIST",
        help=f"ELM grid: ridge constants (default {','.join(f'{c:g}' for c in grid.C)})",
    )
    p.add_argument(
        "--inner-folds", type=int, default=3, metavar="K", help="inner search folds (default 3)"
    )


def run_classify_command(args: argparse.Namespace) -> int:
    """Run ``ca-biped classify``: data set, training and tests, report, figures, table."""
    options = ClassifyOptions(
        folds=args.folds,
        seed=args.seed,
        with_contacts=args.with_contacts,
        leg=args.leg,
        classifiers=tuple(args.classifiers),
        elm_grid=ELMGrid(
            n_hidden=tuple(args.elm_hidden),
            activation=tuple(args.elm_activation),
            C=tuple(args.elm_c),
        ),
        inner_folds=args.inner_folds,
    )
    paths = expand_log_paths(args.logs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        dataset = build_phase_dataset(paths)
        result = run_classification(dataset, options)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    written = write_outputs(result, args.out)
    print(format_table(result.report))
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0
