"""Grouped splits over rollouts and the ELM's hyper-parameter search.

Samples are grouped by rollout (one group per log file). :func:`group_k_fold` never puts
samples of one rollout in both the training and the test part of a split: consecutive
samples of one walk are nearly identical, so a split inside a rollout would score
memory, not generalisation. :func:`select_elm_hyperparameters` runs the same grouped
cross-validation inside the training rollouts of an outer split, so the test rollouts are
never looked at when the ELM's ``n_hidden``, ``activation`` and ``C`` are chosen.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Any, Final, NamedTuple

import numpy as np
import numpy.typing as npt

from ca_biped.analysis.preprocessing import fit_standardiser
from ca_biped.exceptions import ConfigError, NotEnoughDataError

# ca_biped.analysis.elm (scipy) is imported where used: the ``ca-biped`` command line
# imports this module for its argument parser, and every command would pay for it.

__all__ = [
    "FALLBACK_ELM",
    "ELMGrid",
    "ELMSelection",
    "GridPoint",
    "Split",
    "derived_seed",
    "group_k_fold",
    "select_elm_hyperparameters",
]


# ----------------------------------------------------------------------------- splits


class Split(NamedTuple):
    """One fold of a grouped cross-validation."""

    train_index: np.ndarray  # row indices of the training part
    test_index: np.ndarray  # row indices of the test part
    test_groups: tuple[int, ...]  # the groups (rollouts) held out


def group_k_fold(groups: npt.ArrayLike, n_splits: int, seed: int | None = None) -> list[Split]:
    """K-fold cross-validation over groups: each group is tested exactly once.

    Groups are assigned to folds largest first, each to the fold with the fewest samples
    so far (lowest fold index on ties), which balances the folds' sizes; ``seed``
    shuffles the order of equally large groups. No group ever appears in both the
    training and the test part of a split.

    Args:
        groups: (n,) group label of every sample (any hashable, sortable values).
        n_splits: Number of folds, 2 <= n_splits <= number of groups.
        seed: Seed of the tie-breaking shuffle; None keeps the sorted group order.

    Raises:
        NotEnoughDataError: Fewer than two groups (nothing can be held out).
        ConfigError: ``n_splits`` out of range.
    """
    labels = np.asarray(groups)
    if labels.ndim != 1:
        raise ValueError(f"groups must be 1-D, got shape {labels.shape}")
    unique, inverse, counts = np.unique(labels, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    if unique.size < 2:
        raise NotEnoughDataError(
            f"grouped cross-validation needs at least 2 groups (rollouts), got {unique.size}: "
            "with a single rollout no held-out rollout is possible"
        )
    if (
        isinstance(n_splits, bool)
        or not isinstance(n_splits, (int, np.integer))
        or not 2 <= n_splits <= unique.size
    ):
        raise ConfigError(
            f"n_splits = {n_splits!r} is out of range; valid: an integer from 2 to the number "
            f"of groups ({unique.size})"
        )
    order = np.arange(unique.size)
    if seed is not None:
        order = np.random.default_rng(seed).permutation(unique.size)
    # Stable sort by size, largest first: equal sizes keep the (shuffled) order.
    order = order[np.argsort(-counts[order], kind="stable")]
    load = np.zeros(n_splits, dtype=np.int64)
    fold_of_group = np.empty(unique.size, dtype=np.int64)
    for g in order:
        fold = int(np.argmin(load))
        fold_of_group[g] = fold
        load[fold] += counts[g]
    fold_of_sample = fold_of_group[inverse]
    splits = []
    for fold in range(n_splits):
        test = fold_of_sample == fold
        held_out = tuple(unique[fold_of_group == fold].tolist())
        splits.append(Split(np.flatnonzero(~test), np.flatnonzero(test), held_out))
    return splits


def derived_seed(seed: int, *parts: int) -> int:
    """A reproducible seed for one sub-task (fold, classifier) of a run."""
    return int(np.random.SeedSequence([seed, *parts]).generate_state(1)[0])


# ----------------------------------------------------------------------------- ELM search


@dataclass(frozen=True)
class ELMGrid:
    """Candidate ELM hyper-parameters (the full product is searched).

    Attributes:
        n_hidden: Hidden-node counts (positive ints).
        activation: Node types, from :data:`~ca_biped.analysis.elm.ACTIVATIONS`.
        C: Ridge constants (positive numbers, dimensionless).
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
FALLBACK_ELM: Final[dict[str, Any]] = {"n_hidden": 200, "activation": "sigmoid", "C": 1e3}


class GridPoint(NamedTuple):
    """Inner cross-validation result of one candidate."""

    params: dict[str, Any]
    mean_accuracy: float
    std_accuracy: float
    mean_fit_s: float  # mean training time over the inner folds [s]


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


def _score_candidate(
    params: dict[str, Any],
    features: np.ndarray,
    labels: np.ndarray,
    splits: list[Split],
    seed: int,
) -> GridPoint | None:
    """Inner-CV accuracy of one candidate; None if no inner fold had two classes."""
    from ca_biped.analysis.elm import ELMClassifier

    accuracies, fit_times = [], []
    for i, split in enumerate(splits):
        train, test = split.train_index, split.test_index
        if np.unique(labels[train]).size < 2:
            continue
        scaler = fit_standardiser(features[train])
        model = ELMClassifier(**params, random_state=derived_seed(seed, i))
        start = time.perf_counter()
        model.fit(scaler.transform(features[train]), labels[train])
        fit_times.append(time.perf_counter() - start)
        accuracies.append(model.score(scaler.transform(features[test]), labels[test]))
    if not accuracies:
        return None
    return GridPoint(
        params,
        float(np.mean(accuracies)),
        float(np.std(accuracies)),
        float(np.mean(fit_times)),
    )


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
    features = np.asarray(X, dtype=np.float64)
    labels = np.asarray(y)
    group_labels = np.asarray(groups)
    n_groups = int(np.unique(group_labels).size)
    if n_groups < 2:
        return ELMSelection(
            dict(FALLBACK_ELM),
            (),
            0,
            f"only {n_groups} training rollout: no inner cross-validation possible, so the "
            f"fallback parameters {FALLBACK_ELM} were used",
        )
    k = min(int(inner_folds), n_groups)
    splits = group_k_fold(group_labels, k, seed=seed)
    scored = [_score_candidate(p, features, labels, splits, seed) for p in grid.candidates()]
    points = [p for p in scored if p is not None]
    if not points:
        return ELMSelection(
            dict(FALLBACK_ELM),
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
