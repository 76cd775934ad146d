"""Tests of ca_biped.analysis.elm: the ELM estimators and the least-squares baseline."""

from __future__ import annotations

import pickle
import subprocess
import sys
import textwrap
import warnings
from collections.abc import Iterator

import numpy as np
import pytest

from ca_biped.analysis.elm import (
    ACTIVATIONS,
    DataConversionWarning,
    ELMClassifier,
    ELMRegressor,
    LeastSquaresClassifier,
    NotFittedError,
    solve_output_weights,
)
from ca_biped.exceptions import CaBipedError


@pytest.fixture(autouse=True, scope="module")
def single_blas_thread() -> Iterator[None]:
    """Run this module's many small matrix products on one BLAS thread.

    On a shared two-core machine multi-threaded BLAS makes these tiny products up to
    30 times slower (threads spin waiting for each other), not faster.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # threadpoolctl comes with scikit-learn; without it, no limit
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def make_separable(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Two classes split by the line x0 - 0.7 x1 + 0.3 = 0 with a margin of 0.4/|w|."""
    X = rng.uniform(-2.0, 2.0, size=(4 * n, 2))
    margin = X @ np.array([1.0, -0.7]) + 0.3
    keep = np.abs(margin) > 0.4
    X, margin = X[keep][:n], margin[keep][:n]
    assert X.shape[0] == n
    return X, np.where(margin > 0.0, "swing", "stance")


def stacked_ridge_solution(H: np.ndarray, T: np.ndarray, C: float) -> np.ndarray:
    """Ridge solution as ordinary least squares of [H; I/sqrt(C)] beta = [T; 0]."""
    n_hidden = H.shape[1]
    A = np.vstack([H, np.eye(n_hidden) / np.sqrt(C)])
    b = np.concatenate([T, np.zeros((n_hidden, *T.shape[1:]))])
    return np.linalg.lstsq(A, b, rcond=None)[0]


# ---------------------------------------------------------------------------------
# Accuracy on toy problems
# ---------------------------------------------------------------------------------


@pytest.mark.parametrize("activation", ACTIVATIONS)
def test_separable_problem_is_solved_perfectly(activation: str) -> None:
    rng = np.random.default_rng(1)
    X_train, y_train = make_separable(200, rng)
    X_test, y_test = make_separable(500, rng)
    model = ELMClassifier(n_hidden=100, activation=activation, C=1e3, random_state=3)
    assert model.fit(X_train, y_train) is model
    assert model.score(X_train, y_train) == 1.0
    assert model.score(X_test, y_test) == 1.0
    assert set(model.classes_) == {"stance", "swing"}


def test_least_squares_baseline_solves_separable_problem() -> None:
    rng = np.random.default_rng(2)
    X_train, y_train = make_separable(200, rng)
    X_test, y_test = make_separable(500, rng)
    model = LeastSquaresClassifier().fit(X_train, y_train)
    assert model.score(X_train, y_train) == 1.0
    assert model.score(X_test, y_test) == 1.0
    # The decision boundary is the separating line: coefficients are parallel to it.
    normal = model.coef_[:, 1] - model.coef_[:, 0]
    cosine = normal @ np.array([1.0, -0.7]) / np.linalg.norm(normal) / np.hypot(1.0, 0.7)
    assert abs(cosine) > 0.95


def test_least_squares_matches_normal_equations() -> None:
    rng = np.random.default_rng(3)
    X = rng.normal(size=(60, 3))
    y = rng.integers(0, 3, size=60)
    model = LeastSquaresClassifier().fit(X, y)
    design = np.hstack([X, np.ones((60, 1))])
    T = np.where(y[:, None] == np.arange(3)[None, :], 1.0, -1.0)
    expected = np.linalg.solve(design.T @ design, design.T @ T)
    np.testing.assert_allclose(model.coef_, expected[:-1], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(model.intercept_, expected[-1], rtol=1e-10, atol=1e-12)


def test_regression_recovers_sine() -> None:
    rng = np.random.default_rng(4)
    x_train = rng.uniform(-3.0, 3.0, size=(300, 1))
    x_test = np.linspace(-3.0, 3.0, 1001)[:, None]
    truth = np.sin(x_test[:, 0])

    # Noise-free samples: the fit is an interpolant, RMSE below 2e-3.
    exact = ELMRegressor(n_hidden=60, C=1e6, random_state=0)
    exact.fit(x_train, np.sin(x_train[:, 0]))
    prediction = exact.predict(x_test)
    assert prediction.shape == (1001,)
    assert np.sqrt(np.mean((prediction - truth) ** 2)) < 2e-3

    # Noisy samples (sigma = 0.1): the fit averages the noise out, RMSE to the true
    # function below 0.03, a third of the noise level.
    noisy = ELMRegressor(n_hidden=60, C=1e3, random_state=0)
    noisy.fit(x_train, np.sin(x_train[:, 0]) + rng.normal(0.0, 0.1, size=300))
    assert np.sqrt(np.mean((noisy.predict(x_test) - truth) ** 2)) < 0.03
    assert noisy.score(x_test, truth) > 0.99


@pytest.mark.parametrize("activation", ACTIVATIONS)
def test_each_activation_fits_a_smooth_function(activation: str) -> None:
    x = np.linspace(-3.0, 3.0, 200)[:, None]
    model = ELMRegressor(n_hidden=80, activation=activation, C=1e6, random_state=5)
    model.fit(x, np.sin(x[:, 0]))
    assert np.sqrt(np.mean((model.predict(x) - np.sin(x[:, 0])) ** 2)) < 0.05


def test_multi_output_regression_keeps_output_shape() -> None:
    x = np.linspace(-3.0, 3.0, 200)[:, None]
    targets = np.column_stack([np.sin(x[:, 0]), np.cos(x[:, 0])])
    model = ELMRegressor(n_hidden=60, C=1e6, random_state=1).fit(x, targets)
    assert model.output_weights_.shape == (60, 2)
    prediction = model.predict(x)
    assert prediction.shape == (200, 2)
    assert np.max(np.abs(prediction - targets)) < 0.01


# ---------------------------------------------------------------------------------
# The solver
# ---------------------------------------------------------------------------------


@pytest.mark.parametrize(("n_samples", "n_hidden"), [(150, 40), (30, 90)])
def test_ridge_solution_equals_stacked_least_squares(n_samples: int, n_hidden: int) -> None:
    """Both branches (n >= L: primal, n < L: dual) give the stacked-system solution."""
    rng = np.random.default_rng(6)
    X = rng.normal(size=(n_samples, 3))
    y = np.sin(X[:, 0]) + X[:, 1] * X[:, 2]
    C = 10.0
    model = ELMRegressor(n_hidden=n_hidden, activation="tanh", C=C, random_state=7).fit(X, y)
    H = model.compute_hidden_layer(X)
    assert H.shape == (n_samples, n_hidden)
    expected = stacked_ridge_solution(H, y, C)
    error = np.linalg.norm(model.output_weights_ - expected) / np.linalg.norm(expected)
    assert error < 1e-8
    # Multi-column targets through the public solver, same equivalence.
    T = np.column_stack([y, -2.0 * y + 1.0])
    beta = solve_output_weights(H, T, C)
    expected_2d = stacked_ridge_solution(H, T, C)
    assert np.linalg.norm(beta - expected_2d) / np.linalg.norm(expected_2d) < 1e-8
    # The ridge term really acts: the unregularised solution is a different vector.
    assert np.linalg.norm(solve_output_weights(H, y, None) - expected) > 1e-3


@pytest.mark.parametrize("C", [None, np.inf])
def test_unregularised_solution_is_moore_penrose(C: float | None) -> None:
    rng = np.random.default_rng(8)
    H = rng.normal(size=(20, 50))  # under-determined: infinitely many exact solutions
    T = rng.normal(size=(20, 2))
    beta = solve_output_weights(H, T, C)
    np.testing.assert_allclose(beta, np.linalg.pinv(H) @ T, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(H @ beta, T, atol=1e-9)


def test_solver_falls_back_when_cholesky_fails() -> None:
    # Rank-1 H with a ridge far below rounding level: H^T H + I/C is not numerically
    # positive definite, the stacked least-squares path must still give a finite
    # minimiser close to the minimum-norm solution.
    H = np.outer(np.arange(1.0, 41.0), np.ones(30))
    T = np.arange(1.0, 41.0)
    beta = solve_output_weights(H, T, 1e300)
    assert np.all(np.isfinite(beta))
    np.testing.assert_allclose(H @ beta, T, rtol=1e-6)


def test_solver_rejects_bad_shapes_and_c() -> None:
    with pytest.raises(ValueError, match="same n_samples"):
        solve_output_weights(np.ones((5, 3)), np.ones(4), 1.0)
    with pytest.raises(ValueError, match="C must be"):
        solve_output_weights(np.ones((5, 3)), np.ones(5), -1.0)


# ---------------------------------------------------------------------------------
# Randomness
# ---------------------------------------------------------------------------------


@pytest.mark.parametrize("activation", ACTIVATIONS)
def test_same_seed_same_network_different_seed_different_network(activation: str) -> None:
    rng = np.random.default_rng(9)
    X = rng.normal(size=(80, 4))
    y = rng.integers(0, 3, size=80)
    a = ELMClassifier(n_hidden=30, activation=activation, random_state=11).fit(X, y)
    b = ELMClassifier(n_hidden=30, activation=activation, random_state=11).fit(X, y)
    c = ELMClassifier(n_hidden=30, activation=activation, random_state=12).fit(X, y)
    np.testing.assert_array_equal(a.input_weights_, b.input_weights_)
    np.testing.assert_array_equal(a.biases_, b.biases_)
    np.testing.assert_array_equal(a.output_weights_, b.output_weights_)
    np.testing.assert_array_equal(a.decision_function(X), b.decision_function(X))
    assert not np.array_equal(a.input_weights_, c.input_weights_)
    assert not np.array_equal(a.biases_, c.biases_)
    # Refitting with an int seed is reproducible too.
    np.testing.assert_array_equal(a.fit(X, y).input_weights_, b.input_weights_)


def test_generator_random_state_is_used_in_place() -> None:
    X = np.random.default_rng(10).normal(size=(40, 3))
    y = np.sin(X[:, 0])
    generator = np.random.default_rng(123)
    model = ELMRegressor(n_hidden=20, random_state=generator)
    first = model.fit(X, y).input_weights_.copy()
    assert model.random_state is generator  # not copied, not replaced
    second = model.fit(X, y).input_weights_.copy()
    assert not np.array_equal(first, second)  # the Generator advanced between fits
    # A fresh Generator with the same seed reproduces the first fit.
    replay = ELMRegressor(n_hidden=20, random_state=np.random.default_rng(123)).fit(X, y)
    np.testing.assert_array_equal(replay.input_weights_, first)


def test_weight_scale_suits_standardised_inputs() -> None:
    rng = np.random.default_rng(13)
    X = rng.normal(size=(4000, 25))  # standardised features
    model = ELMClassifier(n_hidden=300, random_state=0).fit(X, rng.integers(0, 2, 4000))
    pre_activation = X @ model.input_weights_
    # Unit variance per node (weights U(-a, a), a = sqrt(3/d)), whatever d is.
    assert 0.85 < np.std(pre_activation) < 1.15
    assert np.all(np.abs(model.biases_) <= 1.0)


def test_rbf_nodes_are_centred_on_training_samples() -> None:
    rng = np.random.default_rng(14)
    X = rng.normal(size=(50, 3))
    model = ELMClassifier(n_hidden=20, activation="rbf", random_state=0)
    model.fit(X, rng.integers(0, 2, 50))
    centres = model.input_weights_.T
    distances = np.linalg.norm(centres[:, None, :] - X[None, :, :], axis=2)
    assert np.all(distances.min(axis=1) == 0.0)
    assert len({tuple(c) for c in centres}) == 20  # without replacement when n >= L
    assert np.all(model.biases_ > 0.0)
    np.testing.assert_allclose(model.compute_hidden_layer(centres).diagonal(), 1.0)


# ---------------------------------------------------------------------------------
# Contract and errors
# ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"n_hidden": 0}, "n_hidden must be a positive int"),
        ({"n_hidden": 2.5}, "n_hidden must be a positive int"),
        ({"n_hidden": True}, "n_hidden must be a positive int"),
        ({"activation": "softplus"}, "activation must be one of 'sigmoid', 'tanh'"),
        ({"activation": None}, "activation must be one of"),
        ({"C": 0.0}, "C must be a positive number"),
        ({"C": -1.0}, "C must be a positive number"),
        ({"C": float("nan")}, "C must be a positive number"),
        ({"C": "big"}, "C must be a positive number"),
        ({"random_state": -1}, "random_state must be"),
        ({"random_state": "seed"}, "random_state must be"),
    ],
)
@pytest.mark.parametrize("estimator_class", [ELMClassifier, ELMRegressor])
def test_bad_parameters_raise_in_fit(
    estimator_class: type, params: dict[str, object], match: str
) -> None:
    model = estimator_class(**params)  # construction never validates
    X = np.random.default_rng(0).normal(size=(10, 2))
    with pytest.raises(ValueError, match=match):
        model.fit(X, np.arange(10) % 2)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("estimator_class", [ELMClassifier, ELMRegressor, LeastSquaresClassifier])
def test_non_finite_inputs_raise(estimator_class: type, bad: float) -> None:
    rng = np.random.default_rng(0)
    X = rng.normal(size=(20, 3))
    y = np.arange(20) % 2
    X_bad = X.copy()
    X_bad[4, 1] = bad
    word = "NaN" if np.isnan(bad) else "infinity"
    with pytest.raises(ValueError, match=rf"Input X contains {word}.*index \(4, 1\)"):
        estimator_class().fit(X_bad, y)
    model = estimator_class().fit(X, y)
    with pytest.raises(ValueError, match=f"Input X contains {word}"):
        model.predict(X_bad)


def test_input_errors_name_the_problem() -> None:
    X = np.random.default_rng(0).normal(size=(20, 3))
    y = np.arange(20) % 2
    model = ELMClassifier(n_hidden=10, random_state=0)
    with pytest.raises(ValueError, match="Unknown label type: continuous"):
        model.fit(X, np.linspace(0.0, 1.0, 20))
    with pytest.raises(ValueError, match="at least 2 classes"):
        model.fit(X, np.zeros(20))
    with pytest.raises(ValueError, match="20 samples but y has shape"):
        model.fit(X, y[:-1])
    with pytest.raises(ValueError, match="Reshape your data"):
        model.fit(X[:, 0], y)
    with pytest.raises(ValueError, match="requires y to be passed"):
        model.fit(X, None)
    with pytest.raises(ValueError, match=r"0 sample\(s\)"):
        model.fit(np.empty((0, 3)), [])
    model.fit(X, y)
    with pytest.raises(ValueError, match="X has 2 features, but ELMClassifier is expecting 3"):
        model.predict(X[:, :2])
    with pytest.warns(DataConversionWarning, match="column-vector y"):
        model.fit(X, y[:, None])


@pytest.mark.parametrize("estimator_class", [ELMClassifier, ELMRegressor, LeastSquaresClassifier])
def test_predict_before_fit_raises_not_fitted(estimator_class: type) -> None:
    model = estimator_class()
    with pytest.raises(NotFittedError, match="not fitted yet") as info:
        model.predict(np.zeros((2, 2)))
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, AttributeError)
    assert isinstance(info.value, CaBipedError)


def test_get_set_params_and_repr() -> None:
    model = ELMClassifier(n_hidden=50, activation="tanh", C=None, random_state=4)
    assert model.get_params() == {
        "n_hidden": 50,
        "activation": "tanh",
        "C": None,
        "random_state": 4,
    }
    assert model.set_params(n_hidden=7, C=2.0) is model
    assert (model.n_hidden, model.C) == (7, 2.0)
    with pytest.raises(ValueError, match="Invalid parameter 'hidden'"):
        model.set_params(hidden=3)
    assert repr(model) == ("ELMClassifier(n_hidden=7, activation='tanh', C=2.0, random_state=4)")
    assert LeastSquaresClassifier().get_params() == {}
    # __init__ stores parameters only: no learned attribute before fit.
    assert not [name for name in vars(ELMClassifier()) if name.endswith("_")]


def test_probabilities_and_decision_function_agree_with_predict() -> None:
    rng = np.random.default_rng(15)
    centres = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]])
    labels = rng.integers(0, 3, size=300)
    X = centres[labels] + rng.normal(scale=0.5, size=(300, 2))
    model = ELMClassifier(n_hidden=50, random_state=0).fit(X, labels)
    proba = model.predict_proba(X)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    assert np.all((proba > 0.0) & (proba < 1.0))
    np.testing.assert_array_equal(model.classes_[proba.argmax(axis=1)], model.predict(X))
    np.testing.assert_array_equal(model.decision_function(X).argmax(axis=1), proba.argmax(1))
    assert model.score(X, labels) > 0.95

    binary = labels < 2
    model.fit(X[binary], labels[binary])
    decision = model.decision_function(X[binary])
    assert decision.shape == (int(binary.sum()),)
    np.testing.assert_array_equal((decision > 0).astype(int), model.predict(X[binary]))


def test_fitted_model_survives_pickling() -> None:
    rng = np.random.default_rng(16)
    X, y = rng.normal(size=(40, 3)), rng.integers(0, 2, 40)
    model = ELMClassifier(n_hidden=25, activation="rbf", random_state=0).fit(X, y)
    restored = pickle.loads(pickle.dumps(model))
    np.testing.assert_array_equal(restored.predict_proba(X), model.predict_proba(X))


def test_module_works_without_sklearn() -> None:
    """In a process where sklearn cannot be imported: import, fit, predict, errors."""
    code = textwrap.dedent(
        """
        import sys
        sys.modules["sklearn"] = None  # makes any `import sklearn...` fail
        import numpy as np
        from ca_biped.analysis import elm
        X = np.random.default_rng(0).normal(size=(30, 2))
        y = (X[:, 0] > 0).astype(int)
        model = elm.ELMClassifier(n_hidden=20, random_state=0).fit(X, y)
        assert model.score(X, y) > 0.9
        assert elm.LeastSquaresClassifier().fit(X, y).score(X, y) > 0.9
        assert elm.ELMRegressor(n_hidden=20, random_state=0).fit(X, X[:, 0]).score(X, X[:, 0]) > 0.9
        try:
            elm.ELMClassifier().predict(X)
        except elm.NotFittedError as exc:
            assert type(exc) is elm.NotFittedError, type(exc)
        else:
            raise AssertionError("no NotFittedError")
        assert sys.modules["sklearn"] is None
        print("ok")
        """
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"


# ---------------------------------------------------------------------------------
# scikit-learn interoperability
# ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "estimator",
    [
        ELMClassifier(),
        ELMClassifier(activation="rbf", C=None),
        ELMRegressor(),
        ELMRegressor(activation="relu"),
        LeastSquaresClassifier(),
    ],
    ids=repr,
)
def test_passes_sklearn_check_estimator(estimator: object) -> None:
    pytest.importorskip("sklearn")
    from sklearn.utils.estimator_checks import check_estimator

    with warnings.catch_warnings():
        # Expected: "does not inherit from BaseEstimator" and skips for missing pandas.
        warnings.simplefilter("ignore", UserWarning)
        results = check_estimator(estimator, on_fail="raise")
    statuses = {result["check_name"]: result["status"] for result in results}
    assert "failed" not in statuses.values()
    # The checks that matter most to us did run.
    for name in (
        "check_estimators_unfitted",
        "check_fit_idempotent",
        "check_estimators_nan_inf",
        "check_n_features_in_after_fitting",
    ):
        assert statuses[name] == "passed"


def test_not_fitted_error_is_sklearns_when_sklearn_is_loaded() -> None:
    exceptions = pytest.importorskip("sklearn.exceptions")
    from sklearn.utils.validation import check_is_fitted

    model = ELMClassifier()
    with pytest.raises(exceptions.NotFittedError) as info:
        model.predict_proba(np.zeros((1, 2)))
    assert isinstance(info.value, NotFittedError)
    with pytest.raises(exceptions.NotFittedError):
        check_is_fitted(model)
    restored = pickle.loads(pickle.dumps(info.value))
    assert type(restored) is type(info.value)


def test_pipeline_with_group_cross_validation() -> None:
    pytest.importorskip("sklearn")
    from sklearn.base import clone, is_classifier
    from sklearn.model_selection import GroupKFold, cross_val_score
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    # Five "rollouts" (groups) of a 3-class problem on badly scaled features.
    rng = np.random.default_rng(17)
    labels = rng.integers(0, 3, size=500)
    centres = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 1.0], [0.0, 2.0, -1.0]])
    X = (centres[labels] + rng.normal(scale=0.4, size=(500, 3))) * [1e3, 1e-2, 5.0]
    groups = np.repeat(np.arange(5), 100)

    pipeline = make_pipeline(StandardScaler(), ELMClassifier(n_hidden=60, random_state=0))
    assert is_classifier(pipeline)
    scores = cross_val_score(pipeline, X, labels, groups=groups, cv=GroupKFold(n_splits=5))
    assert scores.shape == (5,)
    assert scores.min() > 0.95
    baseline = make_pipeline(StandardScaler(), LeastSquaresClassifier())
    assert cross_val_score(baseline, X, labels, groups=groups, cv=GroupKFold(5)).min() > 0.9
    cloned = clone(pipeline)
    assert cloned.get_params()["elmclassifier__n_hidden"] == 60
