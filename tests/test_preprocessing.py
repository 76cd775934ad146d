"""Tests of ca_biped.analysis.preprocessing: standardisation fitted on training rows."""

from __future__ import annotations

import numpy as np
import pytest

from ca_biped.analysis.preprocessing import fit_standardiser
from ca_biped.exceptions import NotEnoughDataError


def test_standardiser_handles_constant_columns() -> None:
    X = np.array([[1.0, 5.0], [3.0, 5.0]])
    scaler = fit_standardiser(X)
    np.testing.assert_allclose(scaler.transform(X), [[-1.0, 0.0], [1.0, 0.0]])


def test_the_fitted_map_is_applied_unchanged_to_new_rows() -> None:
    rng = np.random.default_rng(2)
    train = rng.normal(3.0, 2.0, size=(400, 3))
    scaler = fit_standardiser(train)
    scaled = scaler.transform(train)
    np.testing.assert_allclose(scaled.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(scaled.std(axis=0), 1.0, rtol=1e-12)
    test = np.array([[3.0, 3.0, 3.0]])
    np.testing.assert_allclose(scaler.transform(test), (test - train.mean(0)) / train.std(0))


def test_empty_or_non_finite_training_data_is_refused() -> None:
    with pytest.raises(NotEnoughDataError, match="non-empty 2-D"):
        fit_standardiser(np.zeros((0, 3)))
    with pytest.raises(ValueError, match="NaN or inf"):
        fit_standardiser([[0.0, np.nan], [1.0, 2.0]])
