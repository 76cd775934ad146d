"""Feature standardisation fitted on the training part of a split only.

Fitting the mean and scale on training rows only keeps the held-out rollouts unseen: a
scaler fitted on all rows would leak the test rollouts' statistics into training.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from ca_biped.exceptions import NotEnoughDataError

__all__ = ["Standardiser", "fit_standardiser"]


class Standardiser(NamedTuple):
    """Per-feature affine map to zero mean and unit variance, fitted on training data.

    Attributes:
        mean: (d,) column means, in the features' own units ([rad], [rad/s], ...).
        scale: (d,) column standard deviations (1 for constant columns), same units.
    """

    mean: np.ndarray
    scale: np.ndarray

    def transform(self, X: npt.ArrayLike) -> np.ndarray:
        """``(X - mean) / scale`` (dimensionless)."""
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
