"""Tests of ca_biped.analysis.model_selection: grouped K-fold and the ELM's grid search."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ca_biped.analysis.model_selection import ELMGrid, group_k_fold, select_elm_hyperparameters
from ca_biped.exceptions import ConfigError, NotEnoughDataError


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.integers(0, 9), min_size=2, max_size=80).filter(lambda g: len(set(g)) >= 2),
    st.integers(2, 10),
    st.one_of(st.none(), st.integers(0, 1000)),
)
def test_grouped_splits_never_share_a_rollout(
    groups: list[int], n_splits: int, seed: int | None
) -> None:
    labels = np.array(groups)
    n_groups = len(set(groups))
    if n_splits > n_groups:
        with pytest.raises(ConfigError, match="n_splits"):
            group_k_fold(labels, n_splits, seed=seed)
        return
    splits = group_k_fold(labels, n_splits, seed=seed)
    assert len(splits) == n_splits
    tested = np.concatenate([s.test_index for s in splits])
    assert sorted(tested.tolist()) == list(range(labels.size))  # each sample tested once
    for split in splits:
        assert split.test_index.size > 0
        assert not set(labels[split.train_index]) & set(labels[split.test_index])
        assert set(labels[split.test_index]) == set(split.test_groups)
        assert split.train_index.size + split.test_index.size == labels.size


def test_grouped_splits_need_two_rollouts() -> None:
    with pytest.raises(NotEnoughDataError, match="single rollout"):
        group_k_fold(np.zeros(10), 2)


def test_selection_prefers_fewest_hidden_nodes_among_ties() -> None:
    rng = np.random.default_rng(1)
    X = rng.normal(size=(300, 2))
    y = (X[:, 0] > 0).astype(int) + 2 * (X[:, 0] > 5)  # separable by one feature
    X[:, 0] *= 10.0  # well separated: every candidate is right
    groups = np.repeat([0, 1, 2], 100)
    grid = ELMGrid(n_hidden=(60, 20, 40), activation=("sigmoid",), C=(1e3,), tolerance=0.01)
    chosen = select_elm_hyperparameters(X, y, groups, grid, inner_folds=3)
    assert chosen.inner_folds == 3 and len(chosen.points) == 3
    assert chosen.chosen["n_hidden"] == 20
    single = select_elm_hyperparameters(X, y, np.zeros(300), grid)
    assert single.inner_folds == 0 and "no inner cross-validation" in single.note


def test_folds_are_balanced_and_reproducible() -> None:
    # Sizes 40, 30, 20, 10: largest first, each to the lightest fold -> {40, 10} and {30, 20}.
    groups = np.repeat([0, 1, 2, 3], [40, 30, 20, 10])
    splits = group_k_fold(groups, 2)
    assert [s.test_groups for s in splits] == [(0, 3), (1, 2)]
    assert [s.test_index.size for s in splits] == [50, 50]
    again = group_k_fold(groups, 2, seed=5)
    assert [s.test_groups for s in group_k_fold(groups, 2, seed=5)] == [
        s.test_groups for s in again
    ]


def test_grid_candidates_and_bad_grids() -> None:
    grid = ELMGrid(n_hidden=(10, 20), activation=("sigmoid", "rbf"), C=(1.0,))
    assert len(grid.candidates()) == 4
    assert {"n_hidden": 20, "activation": "rbf", "C": 1.0} in grid.candidates()
    with pytest.raises(ConfigError, match="activation"):
        ELMGrid(activation=("softplus",))
    with pytest.raises(ConfigError, match="n_hidden"):
        ELMGrid(n_hidden=(0,))
    with pytest.raises(ConfigError, match="C must be positive"):
        ELMGrid(C=(float("nan"),))
    with pytest.raises(ConfigError, match="tolerance"):
        ELMGrid(tolerance=1.0)
