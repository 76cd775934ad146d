"""Extreme Learning Machine (ELM) estimators and the least-squares baseline.

An ELM is a single-hidden-layer feed-forward network whose hidden layer is drawn at
random and never trained; only the linear output layer is fitted, in closed form
(Huang, Zhu & Siew 2004, "Extreme learning machine: a new learning scheme of
feedforward neural networks", IJCNN; Huang, Zhu & Siew 2006, Neurocomputing 70).
For ``n`` samples ``X`` (``n x d``) and ``L`` hidden nodes:

* hidden output ``H = g(X W + b)`` (``n x L``), with random input weights ``W``
  (``d x L``) and biases ``b`` (``L``);
* output weights ``beta`` (``L x m``) solving ``H beta = T`` (Eq. 3 of Semwal, Gaud &
  Nandi), where ``T`` (``n x m``) holds the targets.

With a finite regularisation constant ``C`` the ridge solution of Huang, Zhou, Ding &
Zhang (2012, "Extreme learning machine for regression and multiclass classification",
IEEE Trans. SMC-B 42(2), Eqs. 32 and 38) is used::

    beta = (H^T H + I/C)^-1 H^T T        if n >= L   (an L x L system)
    beta = H^T (H H^T + I/C)^-1 T        if n <  L   (an n x n system)

Both are the same vector (the push-through identity), the minimiser of
``||H beta - T||^2 + ||beta||^2 / C``, i.e. the least-squares solution of the stacked
system ``[H; I/sqrt(C)] beta = [T; 0]``. The symmetric positive-definite system is
solved by a Cholesky factorisation, never by forming an inverse. ``C=None`` (or
``inf``) gives the plain minimum-norm Moore-Penrose solution ``beta = H^+ T`` of the
original ELM, computed by an SVD-based least-squares solve.

Hidden nodes (``activation``):

* ``"sigmoid"``, ``"tanh"``, ``"relu"``: additive nodes ``g(w_j . x + b_j)``. The input
  weights are drawn from ``U(-a, a)`` with ``a = sqrt(3 / d)`` and the biases from
  ``U(-1, 1)``. With that ``a`` each ``w_j . x`` has unit variance when the ``d``
  features are standardised (zero mean, unit variance, uncorrelated), so the nodes
  work in the non-linear but unsaturated part of ``g`` whatever the number of
  features. (For ``d = 3`` this is Huang's original ``U(-1, 1)``.)
* ``"rbf"``: Gaussian nodes ``exp(-b_j ||x - a_j||^2)`` as in the RBF case of the ELM
  (Huang & Siew 2004, "Extreme learning machine: RBF network case", ICARCV), where
  centres and impact factors are random rather than tuned. Here the centres ``a_j``
  are training samples drawn at random (without replacement when ``n >= L``), so
  that every node sees data even in many dimensions, and the impact factors are
  ``b_j = u_j / d`` with ``u_j ~ U(0.1, 1)``: for standardised features the squared
  distance between two samples is about ``2 d``, so ``b_j ||x - a_j||^2`` is of order
  one and the nodes are neither flat nor needle-like. The range is this module's
  choice, not a value from the papers. For ``"rbf"`` the learned attribute
  ``input_weights_`` holds the centres (one per column) and ``biases_`` the impact
  factors ``b_j`` [1/feature-unit^2].

The estimators do not scale their inputs: put a
``sklearn.preprocessing.StandardScaler`` (or an equivalent) in front of them.

The estimators follow scikit-learn's estimator contract by duck typing (``get_params``,
``set_params``, ``__sklearn_tags__``, learned attributes ending in ``_``, validation in
``fit``) and pass ``sklearn.utils.estimator_checks.check_estimator``, but this module
never imports scikit-learn at import time and works without it. ``__sklearn_tags__``
imports ``sklearn.utils`` lazily: only scikit-learn itself calls it.
"""

from __future__ import annotations

import inspect
import math
import numbers
import sys
import warnings
from typing import Any, ClassVar, Final

import numpy as np
import numpy.typing as npt
import scipy.linalg
import scipy.sparse
from scipy.special import expit

from ca_biped.exceptions import CaBipedError

__all__ = [
    "ACTIVATIONS",
    "DataConversionWarning",
    "ELMClassifier",
    "ELMRegressor",
    "LeastSquaresClassifier",
    "NotFittedError",
    "solve_output_weights",
]

#: Hidden-node types accepted by ``activation``.
ACTIVATIONS: Final[tuple[str, ...]] = ("sigmoid", "tanh", "relu", "rbf")

# Range of u_j in the RBF impact factor b_j = u_j / n_features (see module docstring).
_RBF_IMPACT_RANGE: Final[tuple[float, float]] = (0.1, 1.0)


class NotFittedError(CaBipedError, ValueError, AttributeError):
    """A prediction method was called on an estimator that has not been fitted.

    It derives from both ``ValueError`` and ``AttributeError``, like scikit-learn's
    ``sklearn.exceptions.NotFittedError``. When ``sklearn.exceptions`` has been
    imported in the running process, the error actually raised is a subclass of both
    this class and scikit-learn's, so ``except`` clauses written for either catch it.
    """


class DataConversionWarning(UserWarning):
    """The target was given in a shape that had to be converted (a column vector ``y``).

    When ``sklearn.exceptions`` has been imported, the warning issued is a subclass of
    both this class and scikit-learn's ``DataConversionWarning``, so filters for either
    apply.
    """


# Subclasses deriving from both our class and scikit-learn's namesake, built on first use.
_sklearn_compatible_classes: dict[str, type] = {}


def _sklearn_compatible(ours: type, module_name: str) -> type:
    """Return ``ours``, or a subclass that is also scikit-learn's class of the same name.

    scikit-learn's checks match exceptions by ``issubclass`` against its own
    ``NotFittedError`` and filter warnings by its own ``DataConversionWarning``, which we
    cannot name without importing scikit-learn. So only when the process has already
    imported ``module_name`` (anyone who can catch or filter that class has) do we use a
    class deriving from both; otherwise plain ours.
    """
    module = sys.modules.get(module_name)
    if module is None:
        return ours
    theirs = getattr(module, ours.__name__, None)
    if not isinstance(theirs, type):
        return ours
    name = f"SklearnCompatible{ours.__name__}"
    cls = _sklearn_compatible_classes.get(name)
    if cls is None:
        cls = type(
            name,
            (ours, theirs),
            {"__module__": __name__, "__doc__": f"{ours.__name__} that is also sklearn's."},
        )
        # A module attribute, so that pickle (e.g. joblib workers sending an error back
        # to the parent process) can find the class by name.
        globals()[name] = cls
        _sklearn_compatible_classes[name] = cls
    return cls


# ---------------------------------------------------------------------------------
# Input validation (scikit-learn-style messages, without scikit-learn)
# ---------------------------------------------------------------------------------


def _validate_X(
    X: npt.ArrayLike, estimator_name: str, n_features_expected: int | None = None
) -> np.ndarray:
    """Return ``X`` as a finite 2-D float64 array, or raise naming the problem."""
    if X is None:
        raise ValueError(f"{estimator_name} needs a 2D array X, got None")
    if scipy.sparse.issparse(X):
        raise TypeError(
            f"{estimator_name} does not support sparse input X; pass a dense array "
            "(for example X.toarray())"
        )
    array = np.asarray(X)
    if np.iscomplexobj(array):
        raise ValueError(f"Complex data not supported: X has dtype {array.dtype}")
    # For dtype=object this raises TypeError("float() argument must be a string or a
    # real number, not ...") on non-numeric entries, which is the right error.
    array = array.astype(np.float64, copy=False)
    if array.ndim != 2:
        hint = ""
        if array.ndim == 1:
            hint = (
                " Reshape your data with array.reshape(-1, 1) if it has a single feature "
                "or array.reshape(1, -1) if it is a single sample."
            )
        raise ValueError(
            f"Expected 2D array X of shape (n_samples, n_features), got {array.ndim}D "
            f"array of shape {array.shape} instead.{hint}"
        )
    n_samples, n_features = array.shape
    if n_samples < 1:
        raise ValueError(
            f"Found array with 0 sample(s) (shape={array.shape}) while a minimum of 1 "
            f"is required by {estimator_name}."
        )
    if n_features < 1:
        raise ValueError(
            f"Found array with 0 feature(s) (shape={array.shape}) while a minimum of 1 "
            f"is required by {estimator_name}."
        )
    if n_features_expected is not None and n_features != n_features_expected:
        raise ValueError(
            f"X has {n_features} features, but {estimator_name} is expecting "
            f"{n_features_expected} features as input."
        )
    _require_finite(array, "X", estimator_name)
    return array


def _require_finite(array: np.ndarray, name: str, estimator_name: str) -> None:
    """Raise ValueError if ``array`` holds NaN or +-inf, saying which and where."""
    finite = np.isfinite(array)
    if finite.all():
        return
    bad = np.argwhere(~finite)
    first = tuple(int(i) for i in bad[0])
    kind = "NaN" if np.isnan(array).any() else "infinity (inf)"
    raise ValueError(
        f"Input {name} contains {kind}: {len(bad)} non-finite entries, the first at "
        f"index {first}; {estimator_name} needs finite values (impute or drop them)."
    )


def _as_target_array(y: npt.ArrayLike, n_samples: int, estimator_name: str) -> np.ndarray:
    """Common checks on a target: present, not complex, one row per sample of X."""
    if y is None:
        raise ValueError(f"{estimator_name} requires y to be passed, but the target y is None.")
    if scipy.sparse.issparse(y):
        raise TypeError(f"{estimator_name} does not support a sparse target y")
    array = np.asarray(y)
    if np.iscomplexobj(array):
        raise ValueError(f"Complex data not supported: y has dtype {array.dtype}")
    if array.ndim == 0 or array.shape[0] != n_samples:
        raise ValueError(
            f"X has {n_samples} samples but y has shape {array.shape}; they need one "
            "target per sample"
        )
    return array


def _validate_class_labels(
    y: npt.ArrayLike, n_samples: int, estimator_name: str
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(classes, class_index_per_sample)`` for a 1-D discrete target."""
    labels = _as_target_array(y, n_samples, estimator_name)
    if labels.ndim == 2 and labels.shape[1] == 1:
        warnings.warn(
            "A column-vector y was passed when a 1d array was expected; "
            f"{estimator_name} flattened it to shape ({n_samples},). Pass y.ravel() "
            "to avoid this warning.",
            _sklearn_compatible(DataConversionWarning, "sklearn.exceptions"),
            stacklevel=3,
        )
        labels = labels.ravel()
    if labels.ndim != 1:
        raise ValueError(
            f"y should be a 1d array of class labels, got an array of shape "
            f"{labels.shape}; {estimator_name} does not support multi-output targets"
        )
    if labels.dtype.kind == "f":
        _require_finite(labels, "y", estimator_name)
        if np.any(labels != np.round(labels)):
            example = labels[labels != np.round(labels)][0]
            raise ValueError(
                f"Unknown label type: continuous target (e.g. {example!r}); "
                f"{estimator_name} needs discrete class labels"
            )
    try:
        classes, class_index = np.unique(labels, return_inverse=True)
    except TypeError as exc:
        raise ValueError(
            f"Unknown label type: y mixes labels that cannot be ordered ({exc})"
        ) from exc
    if classes.size < 2:
        raise ValueError(
            f"{estimator_name} needs at least 2 classes to train, but y has "
            f"{classes.size} class ({classes[0]!r})"
        )
    return classes, class_index.ravel()


def _validate_regression_target(
    y: npt.ArrayLike, n_samples: int, estimator_name: str
) -> np.ndarray:
    """Return a finite float64 target of shape ``(n,)`` or ``(n, n_outputs)``."""
    target = _as_target_array(y, n_samples, estimator_name).astype(np.float64, copy=False)
    if target.ndim not in (1, 2) or (target.ndim == 2 and target.shape[1] < 1):
        raise ValueError(
            f"y should have shape (n_samples,) or (n_samples, n_outputs), got {target.shape}"
        )
    _require_finite(target, "y", estimator_name)
    return target


def _validate_hyperparameters(n_hidden: object, activation: object, C: object) -> None:
    """Check the ELM hyper-parameters; raise ValueError naming the bad one."""
    if (
        isinstance(n_hidden, bool)
        or not isinstance(n_hidden, numbers.Integral)
        or int(n_hidden) < 1
    ):
        raise ValueError(f"n_hidden must be a positive int, got {n_hidden!r}")
    if not isinstance(activation, str) or activation not in ACTIVATIONS:
        valid = ", ".join(repr(a) for a in ACTIVATIONS)
        raise ValueError(f"activation must be one of {valid}; got {activation!r}")
    if C is not None and (
        isinstance(C, bool)
        or not isinstance(C, numbers.Real)
        or math.isnan(float(C))
        or float(C) <= 0.0
    ):
        raise ValueError(f"C must be a positive number, inf or None (no ridge term), got {C!r}")


def _validate_random_state(random_state: object) -> None:
    """Raise ValueError unless ``random_state`` is one of the accepted kinds."""
    if random_state is None or isinstance(
        random_state, (np.random.Generator, np.random.RandomState)
    ):
        return
    if (
        isinstance(random_state, numbers.Integral)
        and not isinstance(random_state, bool)
        and int(random_state) >= 0
    ):
        return
    raise ValueError(
        "random_state must be None, a non-negative int, a numpy.random.Generator or a "
        f"numpy.random.RandomState; got {random_state!r}"
    )


def _make_rng(random_state: object) -> np.random.Generator:
    """Turn ``random_state`` into a Generator (see the estimators' docstrings)."""
    _validate_random_state(random_state)
    if isinstance(random_state, np.random.Generator):
        return random_state
    if isinstance(random_state, np.random.RandomState):
        # One draw from the legacy generator seeds ours, so successive fits with the
        # same RandomState object differ, as they do for scikit-learn estimators.
        return np.random.default_rng(int(random_state.randint(0, 2**31 - 1)))
    if isinstance(random_state, numbers.Integral):
        return np.random.default_rng(int(random_state))
    return np.random.default_rng()  # None: fresh OS entropy


# ---------------------------------------------------------------------------------
# The ELM engine
# ---------------------------------------------------------------------------------


def solve_output_weights(
    hidden: npt.ArrayLike, targets: npt.ArrayLike, C: float | None
) -> np.ndarray:
    """Solve ``H beta = T`` for the ELM output weights ``beta``.

    Args:
        hidden: Hidden-layer output ``H``, shape ``(n_samples, n_hidden)``.
        targets: Targets ``T``, shape ``(n_samples,)`` or ``(n_samples, n_outputs)``.
        C: Ridge constant of Huang et al. (2012). ``None`` or ``inf`` gives the
            minimum-norm least-squares solution ``H^+ T``.

    Returns:
        ``beta`` with shape ``(n_hidden,)`` or ``(n_hidden, n_outputs)`` (following
        the shape of ``targets``) minimising ``||H beta - T||^2 + ||beta||^2 / C``.
        For ``n_samples >= n_hidden`` the ``n_hidden``-square normal equations are
        Cholesky-factorised, otherwise the ``n_samples``-square dual system
        ``(H H^T + I/C) alpha = T``, ``beta = H^T alpha``. Should the factorisation
        fail because ``1/C`` is below rounding level relative to ``H^T H``, the same
        minimiser is computed from the stacked system ``[H; I/sqrt(C)] beta = [T; 0]``
        by a least-squares solve instead.
    """
    H = np.asarray(hidden, dtype=np.float64)
    T = np.asarray(targets, dtype=np.float64)
    if H.ndim != 2 or T.ndim not in (1, 2) or T.shape[0] != H.shape[0]:
        raise ValueError(
            f"hidden must be (n_samples, n_hidden) and targets (n_samples[, n_outputs]) "
            f"with the same n_samples; got {H.shape} and {T.shape}"
        )
    if C is not None and not (float(C) > 0.0):
        raise ValueError(f"C must be a positive number, inf or None, got {C!r}")
    if C is None or math.isinf(float(C)):
        beta, *_ = np.linalg.lstsq(H, T, rcond=None)
        return beta
    n_samples, n_hidden = H.shape
    ridge = 1.0 / float(C)
    try:
        if n_samples >= n_hidden:
            gram = H.T @ H
            gram[np.diag_indices_from(gram)] += ridge
            factor = scipy.linalg.cho_factor(gram, lower=True, check_finite=False)
            return scipy.linalg.cho_solve(factor, H.T @ T, check_finite=False)
        gram = H @ H.T
        gram[np.diag_indices_from(gram)] += ridge
        factor = scipy.linalg.cho_factor(gram, lower=True, check_finite=False)
        return H.T @ scipy.linalg.cho_solve(factor, T, check_finite=False)
    except np.linalg.LinAlgError:
        stacked_h = np.vstack([H, math.sqrt(ridge) * np.eye(n_hidden)])
        zeros = np.zeros((n_hidden, *T.shape[1:]))
        beta, *_ = np.linalg.lstsq(stacked_h, np.concatenate([T, zeros]), rcond=None)
        return beta


def _draw_hidden_layer(
    X: np.ndarray, n_hidden: int, activation: str, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Draw ``(input_weights, biases)``; for ``"rbf"`` these are centres and impacts."""
    n_samples, n_features = X.shape
    if activation == "rbf":
        rows = rng.choice(n_samples, size=n_hidden, replace=n_samples < n_hidden)
        centres = X[rows].T.copy()
        low, high = _RBF_IMPACT_RANGE
        impacts = rng.uniform(low, high, size=n_hidden) / n_features
        return centres, impacts
    scale = math.sqrt(3.0 / n_features)
    weights = rng.uniform(-scale, scale, size=(n_features, n_hidden))
    biases = rng.uniform(-1.0, 1.0, size=n_hidden)
    return weights, biases


def _hidden_output(
    X: np.ndarray, weights: np.ndarray, biases: np.ndarray, activation: str
) -> np.ndarray:
    """Hidden-layer output ``H`` (``n_samples x n_hidden``)."""
    if activation == "rbf":
        # ||x - a||^2 = ||x||^2 - 2 x.a + ||a||^2, clipped since rounding can make the
        # expansion slightly negative for x close to a centre.
        sq_dist = (
            np.einsum("ij,ij->i", X, X)[:, None]
            - 2.0 * (X @ weights)
            + np.einsum("ij,ij->j", weights, weights)[None, :]
        )
        np.maximum(sq_dist, 0.0, out=sq_dist)
        return np.exp(-sq_dist * biases)
    pre_activation = X @ weights + biases
    if activation == "sigmoid":
        return expit(pre_activation)
    if activation == "tanh":
        return np.tanh(pre_activation)
    return np.maximum(pre_activation, 0.0)


def _one_hot_pm1(class_index: np.ndarray, n_classes: int) -> np.ndarray:
    """Targets coded +1 for the sample's class and -1 for every other class."""
    targets = np.full((class_index.size, n_classes), -1.0)
    targets[np.arange(class_index.size), class_index] = 1.0
    return targets


def _softmax(scores: np.ndarray) -> np.ndarray:
    """Row-wise softmax, shifted by the row maximum so that exp cannot overflow."""
    shifted = np.exp(scores - scores.max(axis=1, keepdims=True))
    return shifted / shifted.sum(axis=1, keepdims=True)


# ---------------------------------------------------------------------------------
# Estimators
# ---------------------------------------------------------------------------------


class _Estimator:
    """Parameter handling shared by the estimators (scikit-learn's contract)."""

    # Read by scikit-learn < 1.6, which identified classifiers by this attribute.
    _estimator_type: ClassVar[str]

    @classmethod
    def _parameter_names(cls) -> list[str]:
        signature = inspect.signature(cls.__init__)
        return [name for name in signature.parameters if name != "self"]

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """Return the constructor parameters by name (``deep`` is accepted and unused:
        there are no nested estimators)."""
        return {name: getattr(self, name) for name in self._parameter_names()}

    def set_params(self, **params: Any) -> _Estimator:
        """Set constructor parameters by name; they are validated by the next ``fit``."""
        valid = self._parameter_names()
        for name, value in params.items():
            if name not in valid:
                raise ValueError(
                    f"Invalid parameter {name!r} for estimator {type(self).__name__}; "
                    f"valid parameters are {valid}"
                )
            setattr(self, name, value)
        return self

    def __repr__(self) -> str:
        args = ", ".join(f"{name}={value!r}" for name, value in self.get_params().items())
        return f"{type(self).__name__}({args})"

    def __sklearn_is_fitted__(self) -> bool:
        return hasattr(self, "n_features_in_")

    def _check_fitted(self, method: str) -> None:
        if not self.__sklearn_is_fitted__():
            raise _sklearn_compatible(NotFittedError, "sklearn.exceptions")(
                f"This {type(self).__name__} instance is not fitted yet: call 'fit' "
                f"with training data before '{method}'."
            )


class _ClassifierScoring:
    """Accuracy score and softmax probabilities on top of ``_decision_scores``."""

    classes_: np.ndarray

    def _decision_scores(self, X: npt.ArrayLike, method: str) -> np.ndarray:
        raise NotImplementedError

    def decision_function(self, X: npt.ArrayLike) -> np.ndarray:
        """Per-class output scores, shape ``(n_samples, n_classes)``.

        With two classes, shape ``(n_samples,)``: the score of ``classes_[1]`` minus
        that of ``classes_[0]``, positive where ``classes_[1]`` is predicted
        (scikit-learn's convention).
        """
        scores = self._decision_scores(X, "decision_function")
        if scores.shape[1] == 2:
            return scores[:, 1] - scores[:, 0]
        return scores

    def predict_proba(self, X: npt.ArrayLike) -> np.ndarray:
        """Softmax of the output scores, shape ``(n_samples, n_classes)``.

        The rows sum to one and their argmax is ``predict``'s class, but the values
        are not calibrated probabilities: the outputs are least-squares fits of the
        +1/-1 targets, so a confident sample gets only about ``e^2/(e^2 + 1) = 0.88``
        with two classes. Calibrate them (e.g. ``CalibratedClassifierCV``) if
        probabilities are needed.
        """
        return _softmax(self._decision_scores(X, "predict_proba"))

    def predict(self, X: npt.ArrayLike) -> np.ndarray:
        """Class label of the largest output score, shape ``(n_samples,)``."""
        scores = self._decision_scores(X, "predict")
        return self.classes_[np.argmax(scores, axis=1)]

    def score(self, X: npt.ArrayLike, y: npt.ArrayLike) -> float:
        """Accuracy: the fraction of samples whose predicted class equals ``y``."""
        predicted = self.predict(X)
        truth = np.asarray(y)
        if truth.ndim == 2 and truth.shape[1] == 1:
            truth = truth.ravel()
        if truth.shape != predicted.shape:
            raise ValueError(
                f"y has shape {truth.shape} but X gives {predicted.shape[0]} predictions"
            )
        return float(np.mean(predicted == truth))

    @staticmethod
    def _classifier_tags() -> Any:
        from sklearn.utils import ClassifierTags, Tags, TargetTags  # only sklearn calls

        return Tags(
            estimator_type="classifier",
            target_tags=TargetTags(required=True),
            classifier_tags=ClassifierTags(),
        )


class _BaseELM(_Estimator):
    """Hidden-layer construction shared by ELMClassifier and ELMRegressor."""

    n_hidden: int
    activation: str
    C: float | None
    random_state: int | np.random.Generator | np.random.RandomState | None
    input_weights_: np.ndarray
    biases_: np.ndarray
    output_weights_: np.ndarray
    n_features_in_: int

    def _validate_for_fit(self, X: npt.ArrayLike) -> np.ndarray:
        """Check the hyper-parameters and ``X`` before anything is drawn or stored."""
        _validate_hyperparameters(self.n_hidden, self.activation, self.C)
        _validate_random_state(self.random_state)
        return _validate_X(X, type(self).__name__)

    def _fit_network(self, X: np.ndarray, targets: np.ndarray) -> None:
        """Draw the hidden layer, solve for ``beta``, then store the learned attributes.

        Everything that can fail is done before the first attribute is set, so a
        failed ``fit`` leaves a previously fitted model consistent.
        """
        rng = _make_rng(self.random_state)
        weights, biases = _draw_hidden_layer(X, int(self.n_hidden), self.activation, rng)
        hidden = _hidden_output(X, weights, biases, self.activation)
        output_weights = solve_output_weights(hidden, targets, self.C)
        self.input_weights_ = weights
        self.biases_ = biases
        self.output_weights_ = output_weights
        self.n_features_in_ = X.shape[1]

    def compute_hidden_layer(self, X: npt.ArrayLike) -> np.ndarray:
        """Hidden-layer output ``H = g(X W + b)`` of the fitted network.

        Args:
            X: Samples, shape ``(n_samples, n_features_in_)``.

        Returns:
            ``H`` with shape ``(n_samples, n_hidden)``.
        """
        self._check_fitted("compute_hidden_layer")
        X_checked = _validate_X(X, type(self).__name__, self.n_features_in_)
        return _hidden_output(X_checked, self.input_weights_, self.biases_, self.activation)


class ELMClassifier(_ClassifierScoring, _BaseELM):
    """Extreme Learning Machine classifier (Huang et al. 2006, 2012).

    Args:
        n_hidden: Number of hidden nodes ``L`` (a positive int).
        activation: Hidden-node type, one of ``"sigmoid"``, ``"tanh"``, ``"relu"``,
            ``"rbf"`` (see the module docstring for how the nodes are drawn).
        C: Ridge constant of Huang et al. (2012), ``beta`` minimises
            ``||H beta - T||^2 + ||beta||^2 / C``. ``None`` or ``inf``: plain
            Moore-Penrose solution.
        random_state: Source of the hidden layer. ``None``: fresh OS entropy at each
            fit. An int: a new ``numpy.random.default_rng(seed)`` per fit, so fits are
            reproducible. A ``numpy.random.Generator``: used as is and not copied, so
            each fit draws from it and advances it, and two fits with the same
            Generator object give different networks (scikit-learn treats a
            ``RandomState`` instance the same way); the object itself is never
            replaced or re-seeded. A ``numpy.random.RandomState``: one integer drawn
            from it seeds the fit.

    Targets are coded one-hot with +1 for the sample's class and -1 for the others,
    as in Huang et al. (2012): the symmetric coding centres the targets, matching the
    margin view of ELM as a least-squares SVM with labels +-1, so that the ridge term
    shrinks the outputs towards "undecided" (0) rather than towards "not this class".
    ``predict`` takes the class with the largest output.

    Attributes (after ``fit``):
        classes_: Sorted class labels, shape ``(n_classes,)``.
        n_features_in_: Number of input features.
        input_weights_: ``W``, shape ``(n_features_in_, n_hidden)`` (RBF: centres).
        biases_: ``b``, shape ``(n_hidden,)`` (RBF: impact factors).
        output_weights_: ``beta``, shape ``(n_hidden, n_classes)``.
    """

    _estimator_type: ClassVar[str] = "classifier"

    def __init__(
        self,
        n_hidden: int = 200,
        activation: str = "sigmoid",
        C: float | None = 1e3,
        random_state: int | np.random.Generator | np.random.RandomState | None = None,
    ) -> None:
        self.n_hidden = n_hidden
        self.activation = activation
        self.C = C
        self.random_state = random_state

    def fit(self, X: npt.ArrayLike, y: npt.ArrayLike) -> ELMClassifier:
        """Draw the hidden layer and solve for the output weights; return self."""
        X_checked = self._validate_for_fit(X)
        classes, class_index = _validate_class_labels(y, X_checked.shape[0], type(self).__name__)
        self._fit_network(X_checked, _one_hot_pm1(class_index, classes.size))
        self.classes_ = classes
        return self

    def _decision_scores(self, X: npt.ArrayLike, method: str) -> np.ndarray:
        self._check_fitted(method)
        X_checked = _validate_X(X, type(self).__name__, self.n_features_in_)
        hidden = _hidden_output(X_checked, self.input_weights_, self.biases_, self.activation)
        return hidden @ self.output_weights_

    def __sklearn_tags__(self) -> Any:
        return self._classifier_tags()


class ELMRegressor(_BaseELM):
    """Extreme Learning Machine regressor; same engine and parameters as ELMClassifier.

    Single- and multi-output: ``predict`` returns shape ``(n_samples,)`` after fitting a
    1-D ``y`` and ``(n_samples, n_outputs)`` after a 2-D one. See ``ELMClassifier``
    for ``n_hidden``, ``activation``, ``C`` and ``random_state``.

    Attributes (after ``fit``):
        n_features_in_, input_weights_, biases_: as for ELMClassifier.
        output_weights_: ``beta``, shape ``(n_hidden,)`` or ``(n_hidden, n_outputs)``.
    """

    _estimator_type: ClassVar[str] = "regressor"

    def __init__(
        self,
        n_hidden: int = 200,
        activation: str = "sigmoid",
        C: float | None = 1e3,
        random_state: int | np.random.Generator | np.random.RandomState | None = None,
    ) -> None:
        self.n_hidden = n_hidden
        self.activation = activation
        self.C = C
        self.random_state = random_state

    def fit(self, X: npt.ArrayLike, y: npt.ArrayLike) -> ELMRegressor:
        """Draw the hidden layer and solve for the output weights; return self."""
        X_checked = self._validate_for_fit(X)
        targets = _validate_regression_target(y, X_checked.shape[0], type(self).__name__)
        self._fit_network(X_checked, targets)
        return self

    def predict(self, X: npt.ArrayLike) -> np.ndarray:
        """Network output ``H beta``, shape ``(n_samples,)`` or ``(n_samples, n_outputs)``."""
        self._check_fitted("predict")
        return self.compute_hidden_layer(X) @ self.output_weights_

    def score(self, X: npt.ArrayLike, y: npt.ArrayLike) -> float:
        """Coefficient of determination R^2, averaged uniformly over the outputs."""
        predicted = self.predict(X)
        truth = np.asarray(y, dtype=np.float64)
        if truth.size != predicted.size:
            raise ValueError(
                f"y has shape {truth.shape} but X gives predictions of shape {predicted.shape}"
            )
        truth = truth.reshape(predicted.shape)
        residual = np.sum((truth - predicted) ** 2, axis=0)
        total = np.sum((truth - truth.mean(axis=0)) ** 2, axis=0)
        # A constant target has no variance to explain: R^2 is 1 if it is hit exactly
        # and 0 otherwise (scikit-learn's convention).
        safe_total = np.where(total > 0.0, total, 1.0)
        r2 = np.where(total > 0.0, 1.0 - residual / safe_total, (residual == 0.0) * 1.0)
        return float(np.mean(r2))

    def __sklearn_tags__(self) -> Any:
        from sklearn.utils import RegressorTags, Tags, TargetTags  # only sklearn calls

        return Tags(
            estimator_type="regressor",
            target_tags=TargetTags(required=True, multi_output=True, single_output=True),
            regressor_tags=RegressorTags(),
        )


class LeastSquaresClassifier(_ClassifierScoring, _Estimator):
    """The "linear regression" baseline of Semwal, Gaud & Nandi: least squares on
    one-hot targets.

    Fits ``[X, 1] [coef_; intercept_] = T`` by minimum-norm least squares, with the
    same +1/-1 one-hot coding of ``T`` as ELMClassifier, and predicts the class with
    the largest linear output. It has no hyper-parameters.

    Attributes (after ``fit``):
        classes_: Sorted class labels, shape ``(n_classes,)``.
        n_features_in_: Number of input features.
        coef_: Weights, shape ``(n_features_in_, n_classes)``.
        intercept_: Offsets, shape ``(n_classes,)``.
    """

    _estimator_type: ClassVar[str] = "classifier"
    coef_: np.ndarray
    intercept_: np.ndarray
    n_features_in_: int

    def __init__(self) -> None:
        pass

    def fit(self, X: npt.ArrayLike, y: npt.ArrayLike) -> LeastSquaresClassifier:
        """Solve the least-squares problem for the linear outputs; return self."""
        X_checked = _validate_X(X, type(self).__name__)
        classes, class_index = _validate_class_labels(y, X_checked.shape[0], type(self).__name__)
        design = np.hstack([X_checked, np.ones((X_checked.shape[0], 1))])
        solution, *_ = np.linalg.lstsq(design, _one_hot_pm1(class_index, classes.size), rcond=None)
        self.coef_ = solution[:-1]
        self.intercept_ = solution[-1]
        self.classes_ = classes
        self.n_features_in_ = X_checked.shape[1]
        return self

    def _decision_scores(self, X: npt.ArrayLike, method: str) -> np.ndarray:
        self._check_fitted(method)
        X_checked = _validate_X(X, type(self).__name__, self.n_features_in_)
        return X_checked @ self.coef_ + self.intercept_

    def __sklearn_tags__(self) -> Any:
        return self._classifier_tags()
