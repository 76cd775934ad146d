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
* Grouped K-fold cross-validation over rollouts
  (:func:`~ca_biped.analysis.model_selection.group_k_fold`): each rollout is held out
  exactly once and never shares a split with its own samples, so every sample gets exactly
  one held-out prediction per classifier; the pooled confusion matrix over all folds is
  the headline, the per-fold scores give the spread.
* Features are standardised with the mean and standard deviation of the training part
  only (:func:`~ca_biped.analysis.preprocessing.fit_standardiser`).
* The ELM's ``n_hidden``, ``activation`` and ``C`` are chosen per outer fold by a grid
  (:class:`~ca_biped.analysis.model_selection.ELMGrid`) scored by an inner grouped
  cross-validation on the training rollouts only
  (:func:`~ca_biped.analysis.model_selection.select_elm_hyperparameters`); test rollouts
  are never looked at.
* Baselines on identical splits and features: the paper's linear regression
  (:class:`~ca_biped.analysis.elm.LeastSquaresClassifier`, least squares on one-hot targets), and,
  when scikit-learn is installed (the optional ``baselines`` extra), an RBF-kernel SVM
  (``sklearn.svm.SVC`` with its default ``C = 1`` and ``gamma = "scale"``, not tuned) and a
  multinomial logistic regression. Without scikit-learn those two are skipped with a
  warning and the rest runs.
* Scores (:mod:`ca_biped.analysis.metrics`): the classifiers (trained on the CA labels)
  against the CA labels ("ELM vs CA", the paper's comparison) and against the event-based
  ground truth from the foot forces ("ELM vs events"); the CA itself against the
  event-based truth ("CA vs events": is the CA's phase what the body is doing?); and an
  ELM trained on the event labels against them (can the kinematics tell the body's phase
  at all?). Accuracy, macro-F1, per-phase precision / recall / F1 and confusion matrices
  (rows: truth, columns: prediction), training and prediction times
  (``time.perf_counter``; BLAS limited to one thread when ``threadpoolctl`` is available,
  as libsvm is single-threaded).

Nothing is dropped to flatter a score: a class missing from a fold's training part is
reported, and its test samples stay in and count as errors; rollouts that share
identical samples (which would leak between training and test) are reported.

The result's report is a JSON-ready dict; :mod:`ca_biped.analysis.classification_report`
writes and summarises it, :mod:`ca_biped.figures.classification` draws it.
"""

from __future__ import annotations

import contextlib
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final, NamedTuple

import numpy as np

from ca_biped import __version__
from ca_biped.analysis.dataset import LEG_CHOICES, N_PHASES, PHASE_NAMES, PhaseDataset
from ca_biped.analysis.metrics import score_labels
from ca_biped.analysis.model_selection import (
    FALLBACK_ELM,
    ELMGrid,
    Split,
    derived_seed,
    group_k_fold,
    select_elm_hyperparameters,
)
from ca_biped.analysis.preprocessing import fit_standardiser
from ca_biped.exceptions import ConfigError, NotEnoughDataError

# ca_biped.analysis.elm (scipy) and scikit-learn are imported where used: the ``ca-biped``
# command line imports this module for its argument parser, and every command would pay.

__all__ = [
    "CLASSIFIERS",
    "CLASSIFIER_LABELS",
    "PAPER_ACCURACY",
    "REPORT_SCHEMA",
    "SWEEP_HIDDEN",
    "TARGET_ACCURACY",
    "TARGET_MACRO_F1",
    "TARGET_SPEEDUP",
    "ClassificationResult",
    "ClassifyOptions",
    "ClassifyWarning",
    "run_classification",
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
#: Targets: ELM vs CA on held-out rollouts, kinematic features only ...
TARGET_ACCURACY: Final = 0.95
TARGET_MACRO_F1: Final = 0.93
#: ... and ELM training at least this many times faster than the RBF SVM.
TARGET_SPEEDUP: Final = 20.0
#: Hidden-node counts of the speed/accuracy sweep.
SWEEP_HIDDEN: Final[tuple[int, ...]] = (25, 50, 100, 200, 400, 800, 1600)
#: Identifies the layout of the report dict (and of the JSON file written from it).
REPORT_SCHEMA: Final = "ca-biped/classify-report/1"
_FEATURE_SETS: Final = (("kinematic", False), ("kinematic+contacts", True))
_LEG_NAMES: Final = ("left", "right")

#: ``make(elm_params, seed)``: a new, unfitted classifier.
_Factory = Callable[[dict[str, Any] | None, int], Any]


class ClassifyWarning(UserWarning):
    """Something that limits what a classification score means (see the report)."""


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
        report: JSON-ready report (what
            :func:`~ca_biped.analysis.classification_report.write_report` saves).
        predictions: feature set -> classifier -> (n,) held-out predicted codes (-1
            where a classifier made none, e.g. ``elm_events`` on unlabelled samples).
        dataset: The data set the predictions index (after the leg selection).
        splits: The outer folds.
    """

    report: dict[str, Any]
    predictions: dict[str, dict[str, np.ndarray]]
    dataset: PhaseDataset
    splits: list[Split]


# ----------------------------------------------------------------------------- classifiers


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


def _factories(names: Sequence[str], sklearn: tuple[Any, Any] | None) -> dict[str, _Factory]:
    """Constructors ``make(elm_params, seed)`` of the classifiers to run."""
    from ca_biped.analysis.elm import ELMClassifier, LeastSquaresClassifier

    def make_elm(params: dict[str, Any] | None, seed: int) -> Any:
        return ELMClassifier(**(params or FALLBACK_ELM), random_state=seed)

    def make_linear(params: dict[str, Any] | None, seed: int) -> Any:
        return LeastSquaresClassifier()

    def make_svm(params: dict[str, Any] | None, seed: int) -> Any:
        assert sklearn is not None
        return sklearn[0](kernel="rbf", C=1.0, gamma="scale")

    def make_logistic(params: dict[str, Any] | None, seed: int) -> Any:
        assert sklearn is not None
        return sklearn[1](max_iter=2000)

    available: dict[str, _Factory] = {"elm": make_elm, "linear": make_linear}
    if sklearn is not None:
        available |= {"svm": make_svm, "logistic": make_logistic}
    return {name: available[name] for name in names if name in available}


def _available_factories(names: Sequence[str], notes: list[str]) -> dict[str, _Factory]:
    """Factories of ``names``; the scikit-learn baselines are skipped (noted) without it."""
    sklearn = _load_sklearn()
    if not isinstance(sklearn, str):
        return _factories(names, sklearn)
    skipped = [n for n in names if n in _NEEDS_SKLEARN]
    if skipped:
        _note(
            notes,
            f"{sklearn}: skipped the {', '.join(CLASSIFIER_LABELS[n] for n in skipped)} "
            "baseline(s); install the 'baselines' extra for them",
        )
    return _factories([n for n in names if n not in _NEEDS_SKLEARN], None)


class _Timed(NamedTuple):
    predicted: np.ndarray
    fit_s: float  # [s]
    predict_s: float  # [s]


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


# ----------------------------------------------------------------------------- protocol


def _outer_splits(data: PhaseDataset, options: ClassifyOptions) -> tuple[list[Split], int]:
    """The outer grouped folds and their number; raises if no rollout can be held out."""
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
    return group_k_fold(data.group, n_folds, seed=options.seed), n_folds


def _fold_info(data: PhaseDataset, k: int, split: Split, notes: list[str]) -> dict[str, Any]:
    """What fold ``k`` holds out and trains on; notes classes missing from its training."""
    y_ca = data.ca_label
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
    return {
        "fold": k,
        "test_rollouts": held,
        "train_rollouts": sorted(
            _rollout_name(data, int(g)) for g in np.unique(data.group[split.train_index])
        ),
        "n_train": int(split.train_index.size),
        "n_test": int(split.test_index.size),
        "classes_missing_from_training": missing,
    }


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
    splits, n_folds = _outer_splits(data, options)
    notes: list[str] = list(data.warnings)
    class_counts = np.bincount(data.ca_label, minlength=N_PHASES)
    absent = [PHASE_NAMES[k] for k in range(N_PHASES) if class_counts[k] == 0]
    if absent:
        _note(
            notes,
            f"the CA labels never show {', '.join(absent)} in these rollouts: those classes "
            "are left out of the macro averages",
        )
    factories = _available_factories(list(options.classifiers), notes)
    fold_info = [_fold_info(data, k, split, notes) for k, split in enumerate(splits)]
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
        "schema": REPORT_SCHEMA,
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


# ----------------------------------------------------------------------------- one feature set


class _FeatureSetRun(NamedTuple):
    predictions: dict[str, np.ndarray]
    timing: dict[str, list[dict[str, float]]]
    selections: list[dict[str, Any]]
    sweep: dict[str, Any] | None


def _select_for_fold(
    data: PhaseDataset,
    X: np.ndarray,
    split: Split,
    k: int,
    options: ClassifyOptions,
    out: _FeatureSetRun,
    notes: list[str],
    label: str,
) -> tuple[dict[str, Any], float]:
    """The ELM's parameters for fold ``k`` (inner search on its training part) and the
    search time [s]; the selection is appended to ``out.selections``."""
    train = split.train_index
    start = time.perf_counter()
    selection = select_elm_hyperparameters(
        X[train],
        data.ca_label[train],
        data.group[train],
        options.elm_grid,
        inner_folds=options.inner_folds,
        seed=derived_seed(options.seed, k, 1),
    )
    search_s = time.perf_counter() - start
    if selection.inner_folds == 0:
        _note(notes, f"{label}, fold {k}: {selection.note}")
    out.selections.append(selection.to_dict() | {"fold": k, "search_s": search_s})
    return selection.chosen, search_s


def _train_on_events(
    data: PhaseDataset,
    scaled: tuple[np.ndarray, np.ndarray],
    split: Split,
    k: int,
    params: dict[str, Any] | None,
    options: ClassifyOptions,
    out: _FeatureSetRun,
    notes: list[str],
    label: str,
) -> None:
    """Fit an ELM on fold ``k``'s event-labelled training rows; predict the labelled test rows."""
    from ca_biped.analysis.elm import ELMClassifier

    X_train, X_test = scaled
    train, test = split.train_index, split.test_index
    y_event = data.event_label
    on_train = y_event[train] >= 0
    on_test = y_event[test] >= 0
    if np.unique(y_event[train][on_train]).size < 2 or not on_test.any():
        _note(
            notes,
            f"{label}, fold {k}: too few event-labelled samples to train or test the "
            "ELM on the event labels",
        )
        return
    model = ELMClassifier(**(params or FALLBACK_ELM), random_state=derived_seed(options.seed, k, 3))
    timed = _fit_predict(model, X_train[on_train], y_event[train][on_train], X_test[on_test])
    out.predictions["elm_events"][test[on_test]] = timed.predicted
    out.timing["elm_events"].append({"fold": k, "fit_s": timed.fit_s, "predict_s": timed.predict_s})


def _run_feature_set(
    data: PhaseDataset,
    X: np.ndarray,
    splits: list[Split],
    factories: dict[str, _Factory],
    options: ClassifyOptions,
    *,
    sweep: bool,
    notes: list[str],
    label: str,
) -> _FeatureSetRun:
    """Train and test every classifier on every fold of one feature set."""
    y_ca = data.ca_label
    names = list(factories)
    train_events = options.train_on_events and "elm" in factories
    if train_events:
        names.append("elm_events")
    out = _FeatureSetRun(
        predictions={name: np.full(data.n_samples, -1, dtype=np.int64) for name in names},
        timing={name: [] for name in names},
        selections=[],
        sweep=None,
    )
    sweep_report = None
    for k, split in enumerate(splits):
        train, test = split.train_index, split.test_index
        scaler = fit_standardiser(X[train])
        X_train, X_test = scaler.transform(X[train]), scaler.transform(X[test])
        params, search_s = None, 0.0
        if "elm" in factories:
            params, search_s = _select_for_fold(data, X, split, k, options, out, notes, label)
        fold_results: dict[str, _Timed] = {}
        for name, make in factories.items():
            model = make(params, derived_seed(options.seed, k, 2))
            timed = _fit_predict(model, X_train, y_ca[train], X_test)
            fold_results[name] = timed
            out.predictions[name][test] = timed.predicted
            entry = {"fold": k, "fit_s": timed.fit_s, "predict_s": timed.predict_s}
            if name == "elm":
                entry["search_s"] = search_s
            out.timing[name].append(entry)
        if sweep and k == 0 and params is not None:
            sweep_report = _speed_sweep(
                (X_train, y_ca[train]),
                (X_test, y_ca[test]),
                params,
                fold_results.get("svm"),
                seed=derived_seed(options.seed, k, 4),
            )
        if train_events:
            scaled = (X_train, X_test)
            _train_on_events(data, scaled, split, k, params, options, out, notes, label)
    return out._replace(sweep=sweep_report)


def _speed_sweep(
    train: tuple[np.ndarray, np.ndarray],
    test: tuple[np.ndarray, np.ndarray],
    params: dict[str, Any],
    svm: _Timed | None,
    *,
    seed: int,
) -> dict[str, Any]:
    """ELM training time and held-out accuracy over ``n_hidden`` on one fold.

    ``train`` and ``test`` are (standardised features, labels). The other
    hyper-parameters are the fold's chosen ones. Shows where the ELM's training time and
    accuracy meet the SVM's (whose numbers are from the same fold and features).
    """
    from ca_biped.analysis.elm import ELMClassifier

    (X_train, y_train), (X_test, y_test) = train, test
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


# ----------------------------------------------------------------------------- scores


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


def _pooled_scores(name: str, predicted: np.ndarray, data: PhaseDataset) -> dict[str, Any]:
    """Scores of all held-out predictions of one classifier, pooled over the folds."""
    made = predicted >= 0
    if name == "elm_events":
        return {
            "trained_on": "event-based labels",
            "vs_events": _scores_or_none(data.event_label[made], predicted[made]),
            "vs_ca": None,
        }
    both = made & (data.event_label >= 0)
    completed = np.isin(
        data.group,
        [g for g, r in enumerate(data.rollouts) if r.termination == "completed"],
    )
    return {
        "trained_on": "CA labels",
        "vs_ca": _scores_or_none(data.ca_label[made], predicted[made]),
        "vs_events": _scores_or_none(data.event_label[both], predicted[both]),
        "vs_ca_completed_rollouts": _scores_or_none(
            data.ca_label[made & completed], predicted[made & completed]
        ),
        "vs_ca_per_leg": {
            side: _scores_or_none(
                data.ca_label[made & (data.leg == k)], predicted[made & (data.leg == k)]
            )
            for k, side in enumerate(_LEG_NAMES)
        },
    }


def _per_fold_scores(
    truth: np.ndarray,
    predicted: np.ndarray,
    timing: list[dict[str, float]],
    splits: list[Split],
) -> list[dict[str, Any]]:
    """Accuracy, macro-F1 and times of each fold's held-out predictions."""
    made = predicted >= 0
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
    return per_fold


def _per_rollout_accuracy(
    truth: np.ndarray, predicted: np.ndarray, data: PhaseDataset
) -> list[dict[str, Any]]:
    made = predicted >= 0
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
    return per_rollout


def _classifier_report(
    name: str,
    predicted: np.ndarray,
    timing: list[dict[str, float]],
    data: PhaseDataset,
    splits: list[Split],
) -> dict[str, Any]:
    """Scores of one classifier's held-out predictions (pooled, per fold, per rollout)."""
    out: dict[str, Any] = {"label": CLASSIFIER_LABELS[name]}
    out |= _pooled_scores(name, predicted, data)
    truth = data.event_label if name == "elm_events" else data.ca_label
    per_fold = _per_fold_scores(truth, predicted, timing, splits)
    out["per_fold"] = per_fold
    accuracies = [f["accuracy"] for f in per_fold if "accuracy" in f]
    out["fold_accuracy_mean"] = float(np.mean(accuracies)) if accuracies else None
    out["fold_accuracy_std"] = float(np.std(accuracies)) if accuracies else None
    fits = [t["fit_s"] for t in timing]
    out["fit_s_median"] = float(np.median(fits)) if fits else None
    out["predict_s_median"] = float(np.median([t["predict_s"] for t in timing])) if fits else None
    out["per_rollout"] = _per_rollout_accuracy(truth, predicted, data)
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
            for k, side in enumerate(_LEG_NAMES)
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
