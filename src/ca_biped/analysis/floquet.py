"""Poincare return maps: fixed points and Floquet multipliers of periodic gaits.

A periodic gait is a fixed point ``x*`` of its stride-to-stride (Poincare return)
map ``P: R^n -> R^n``, which takes the state on a section (e.g. just after heel
strike) to the state on the same section one stride later. Small perturbations
evolve as ``dx_{k+1} = J dx_k`` with ``J = dP/dx (x*)``; the eigenvalues of ``J``
are the Floquet multipliers, and the gait is locally (orbitally) stable when all
of them lie inside the unit circle (Hurmuzlu & Moskowitz 1986; McGeer 1990;
Garcia, Chatterjee, Ruina & Coleman 1998, J. Biomech. Eng. 120:281-288).

Nothing here knows about a particular walker: a return map is any callable that
takes a section state (1-D array) and returns the next section state, and raises
:class:`~ca_biped.exceptions.SectionNotReachedError` when the walker falls before
reaching the section. The Jacobian is estimated by central finite differences,
which is what a simulator with state save/restore (MuJoCo) affords; because the
estimate depends on the perturbation size, :func:`floquet_analysis` repeats it for
several sizes and reports how well they agree.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Literal, NamedTuple

import numpy as np
import numpy.typing as npt
import scipy.linalg

from ca_biped.exceptions import ConfigError, SectionNotReachedError

__all__ = [
    "FixedPointResult",
    "FloquetReport",
    "FloquetResult",
    "ReturnMap",
    "estimate_floquet",
    "find_fixed_point",
    "floquet_analysis",
    "floquet_multipliers",
    "gait_sensitivity_norm",
    "jacobian_central_difference",
]

ReturnMap = Callable[[np.ndarray], npt.ArrayLike]
"""A stride-to-stride map: section state (shape ``(n,)``) -> next section state."""

FixedPointMethod = Literal["iterate", "newton"]

DEFAULT_EPS_VALUES: tuple[float, ...] = (1e-4, 3e-4, 1e-3)
"""Perturbation sizes [rad, rad/s] suited to a contact simulator such as MuJoCo."""


class FixedPointResult(NamedTuple):
    """Outcome of :func:`find_fixed_point`.

    Attributes:
        x_star: Best estimate of the fixed point; its residual is known exactly.
        residual: ``||P(x_star) - x_star||_2`` (same units as the state).
        iterations: Iterations performed (map applications for ``"iterate"``,
            Newton steps plus the final residual check for ``"newton"``).
        converged: Whether ``residual < tol`` was reached within ``max_iter``.
        history: ``||P(x_k) - x_k||_2`` for every iterate ``x_k``, i.e. the distance
            between successive section states; it shrinks for a converging search.
        map_evaluations: Total calls of the return map (Newton also spends
            ``2 n`` calls per Jacobian), a cost measure for expensive simulators.
    """

    x_star: np.ndarray
    residual: float
    iterations: int
    converged: bool
    history: np.ndarray
    map_evaluations: int


class FloquetResult(NamedTuple):
    """Floquet multipliers from one finite-difference Jacobian.

    Attributes:
        multipliers: Eigenvalues of the Jacobian (complex), by decreasing magnitude.
        max_abs: Largest multiplier magnitude (the spectral radius).
        eps: Per-coordinate perturbation sizes used [state units], shape ``(n,)``.
        jacobian: The central-difference Jacobian, shape ``(n, n)``.
        is_stable: ``max_abs < 1`` (the linearised stride map is contracting).
    """

    multipliers: np.ndarray
    max_abs: float
    eps: np.ndarray
    jacobian: np.ndarray
    is_stable: bool


class FloquetReport(NamedTuple):
    """Floquet multipliers repeated over several perturbation sizes.

    Attributes:
        results: One :class:`FloquetResult` per perturbation size, in input order.
        max_abs_values: ``max_abs`` of each result, shape ``(len(results),)``.
        max_abs: Median of ``max_abs_values`` (robust to one bad size).
        max_abs_spread: ``max - min`` of ``max_abs_values``; small when the
            linearisation is trustworthy (truncation error grows with eps, noise
            of the map is amplified at small eps).
        is_stable: True only if every perturbation size gives ``max_abs < 1``.
    """

    results: tuple[FloquetResult, ...]
    max_abs_values: np.ndarray
    max_abs: float
    max_abs_spread: float
    is_stable: bool

    def agrees_within(self, tol: float) -> bool:
        """Return whether the spread of ``max_abs`` across sizes is at most ``tol``."""
        return self.max_abs_spread <= tol


def _as_state(x: npt.ArrayLike, name: str) -> np.ndarray:
    """Return ``x`` as a finite, non-empty 1-D float array (a copy) or raise ConfigError."""
    arr = np.array(x, dtype=float)
    if arr.ndim != 1 or arr.size == 0:
        raise ConfigError(f"{name} must be a non-empty 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _as_eps(eps: npt.ArrayLike, n: int) -> np.ndarray:
    """Broadcast ``eps`` (scalar or per-coordinate) to shape ``(n,)``; must be finite and > 0."""
    arr = np.asarray(eps, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    elif arr.shape != (n,):
        raise ConfigError(
            f"eps must be a scalar or have shape ({n},) like the state, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise ConfigError(f"eps must be finite and > 0 in every coordinate, got {arr.tolist()}")
    return arr


def _check_tol(tol: float) -> float:
    if not (math.isfinite(tol) and tol > 0.0):
        raise ConfigError(f"tol must be finite and > 0, got {tol!r}")
    return float(tol)


def _evaluate(return_map: ReturnMap, x: np.ndarray) -> np.ndarray:
    """Apply the map to a copy of ``x`` and check the result's shape and finiteness."""
    # A copy, so a map that works in place cannot corrupt the caller's base point.
    out = np.array(return_map(x.copy()), dtype=float)
    if out.shape != x.shape:
        raise ConfigError(
            f"return map must return a state of shape {x.shape} like its input, got {out.shape}"
        )
    if not np.all(np.isfinite(out)):
        # A non-finite section state means the map did not really reach the section.
        raise SectionNotReachedError(
            f"return map produced a non-finite state {out.tolist()} from x = {x.tolist()}"
        )
    return out


def jacobian_central_difference(
    return_map: ReturnMap, x_star: npt.ArrayLike, eps: npt.ArrayLike
) -> np.ndarray:
    """Estimate the Jacobian ``dP/dx`` of a return map by central differences.

    Column ``j`` is ``(P(x* + eps_j e_j) - P(x* - eps_j e_j)) / (2 eps_j)``; its
    truncation error is ``O(eps^2)`` and the map's own error ``delta`` (integrator
    tolerance, contact noise) enters as ``O(delta / eps)``.

    Args:
        return_map: Section state -> next section state. May raise
            :class:`~ca_biped.exceptions.SectionNotReachedError`, which propagates.
        x_star: Base point, usually the fixed point, shape ``(n,)``.
        eps: Perturbation size, scalar or per coordinate (shape ``(n,)``), in the
            state's units (e.g. [rad] for angles, [rad/s] for rates); finite, > 0.

    Returns:
        The ``(n, n)`` Jacobian estimate.

    Raises:
        ConfigError: ``eps`` not finite/positive or of the wrong shape, ``x_star``
            not a finite 1-D array, or the map returned a wrongly shaped state.
        SectionNotReachedError: A perturbed stride failed to reach the section.
    """
    x = _as_state(x_star, "x_star")
    n = x.size
    steps = _as_eps(eps, n)
    jac = np.empty((n, n))
    for j in range(n):
        x_plus = x.copy()
        x_minus = x.copy()
        x_plus[j] += steps[j]
        x_minus[j] -= steps[j]
        # Divide by the step actually represented in floating point, not 2*eps.
        width = x_plus[j] - x_minus[j]
        jac[:, j] = (_evaluate(return_map, x_plus) - _evaluate(return_map, x_minus)) / width
    return jac


def find_fixed_point(
    return_map: ReturnMap,
    x0: npt.ArrayLike,
    *,
    tol: float = 1e-10,
    max_iter: int = 100,
    method: FixedPointMethod = "iterate",
    jacobian_eps: npt.ArrayLike = 1e-6,
) -> FixedPointResult:
    """Find a fixed point ``P(x*) = x*`` of a stride-to-stride map.

    ``method="iterate"`` lets the gait settle, ``x_{k+1} = P(x_k)``, which converges
    (linearly, at the rate of the largest multiplier) only to stable gaits.
    ``method="newton"`` solves ``P(x) - x = 0`` by Newton's method with the
    central-difference Jacobian, which also finds unstable gaits and converges in
    a few steps from a good guess; to settle then refine, run ``"iterate"`` with a
    loose ``tol`` and pass its ``x_star`` to ``"newton"``.

    Args:
        return_map: Section state -> next section state (see :data:`ReturnMap`).
        x0: Initial section state, shape ``(n,)``.
        tol: Stop when ``||P(x_k) - x_k||_2 < tol`` (state units); finite, > 0.
        max_iter: Maximum number of iterations (>= 1).
        method: ``"iterate"`` or ``"newton"``.
        jacobian_eps: Perturbation size for Newton's Jacobian (scalar or per
            coordinate); ignored by ``"iterate"``.

    Returns:
        A :class:`FixedPointResult`. Non-convergence is reported through
        ``converged=False`` rather than raised, so callers can inspect ``history``.

    Raises:
        ConfigError: Bad ``x0``, ``tol``, ``max_iter``, ``method`` or ``jacobian_eps``.
        SectionNotReachedError: Propagated from the return map (the walker fell).
    """
    x = _as_state(x0, "x0")
    tol = _check_tol(tol)
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise ConfigError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    if method not in ("iterate", "newton"):
        raise ConfigError(f"method must be 'iterate' or 'newton', got {method!r}")
    steps = _as_eps(jacobian_eps, x.size) if method == "newton" else None

    history: list[float] = []
    evaluations = 0
    identity = np.eye(x.size)
    for k in range(max_iter):
        fx = _evaluate(return_map, x)
        evaluations += 1
        distance = float(np.linalg.norm(fx - x))
        history.append(distance)
        if distance < tol:
            return FixedPointResult(x, distance, k + 1, True, np.array(history), evaluations)
        if k == max_iter - 1:
            break
        if steps is None:
            x = fx
        else:
            jac = jacobian_central_difference(return_map, x, steps)
            evaluations += 2 * x.size
            # lstsq rather than solve: a multiplier at exactly 1 makes J - I singular,
            # and the minimum-norm step is then still a sensible move.
            step = np.linalg.lstsq(jac - identity, -(fx - x), rcond=None)[0]
            x = x + step
    # Return the last iterate whose residual was measured, not an unchecked successor.
    return FixedPointResult(x, history[-1], len(history), False, np.array(history), evaluations)


def floquet_multipliers(jacobian: npt.ArrayLike) -> np.ndarray:
    """Return the eigenvalues of a return-map Jacobian by decreasing magnitude.

    Ties in magnitude (complex-conjugate pairs) are ordered by decreasing real then
    imaginary part, so the ``+i`` member of a pair comes first.

    Args:
        jacobian: Square, finite matrix ``dP/dx`` at the fixed point.

    Returns:
        Complex array of shape ``(n,)``.

    Raises:
        ConfigError: The matrix is not square, empty or not finite.
    """
    jac = np.asarray(jacobian, dtype=float)
    if jac.ndim != 2 or jac.shape[0] != jac.shape[1] or jac.size == 0:
        raise ConfigError(f"jacobian must be a non-empty square matrix, got shape {jac.shape}")
    if not np.all(np.isfinite(jac)):
        raise ConfigError("jacobian must be finite, got a matrix with nan or inf entries")
    lam = np.linalg.eigvals(jac).astype(complex)
    # np.lexsort uses the last key as the primary one.
    order = np.lexsort((-lam.imag, -lam.real, -np.abs(lam)))
    return lam[order]


def estimate_floquet(
    return_map: ReturnMap, x_star: npt.ArrayLike, eps: npt.ArrayLike
) -> FloquetResult:
    """Estimate the Floquet multipliers at ``x_star`` with one perturbation size.

    Args:
        return_map: Section state -> next section state.
        x_star: The fixed point, shape ``(n,)``.
        eps: Perturbation size, scalar or per coordinate (state units), > 0.

    Returns:
        A :class:`FloquetResult`.

    Raises:
        ConfigError: Bad ``x_star`` or ``eps``.
        SectionNotReachedError: A perturbed stride failed (no multipliers computed).
    """
    x = _as_state(x_star, "x_star")
    steps = _as_eps(eps, x.size)
    jac = jacobian_central_difference(return_map, x, steps)
    lam = floquet_multipliers(jac)
    max_abs = float(np.abs(lam[0]))
    return FloquetResult(lam, max_abs, steps, jac, max_abs < 1.0)


def floquet_analysis(
    return_map: ReturnMap,
    x_star: npt.ArrayLike,
    eps_values: Sequence[npt.ArrayLike] = DEFAULT_EPS_VALUES,
) -> FloquetReport:
    """Compute Floquet multipliers for several perturbation sizes and compare them.

    Args:
        return_map: Section state -> next section state.
        x_star: The fixed point, shape ``(n,)`` (e.g. from :func:`find_fixed_point`).
        eps_values: Perturbation sizes, each a scalar or per-coordinate array
            (state units); the default suits a contact simulator. A smooth ODE
            model with tight integrator tolerances can use much smaller sizes.

    Returns:
        A :class:`FloquetReport` with one result per size and their agreement.

    Raises:
        ConfigError: ``eps_values`` empty, or a bad size or ``x_star``.
        SectionNotReachedError: Propagated from the return map.
    """
    sizes = list(eps_values)
    if not sizes:
        raise ConfigError("eps_values must contain at least one perturbation size, got none")
    x = _as_state(x_star, "x_star")
    # Validate every size before running any (possibly expensive) stride.
    checked = [_as_eps(eps, x.size) for eps in sizes]
    results = tuple(estimate_floquet(return_map, x, eps) for eps in checked)
    values = np.array([r.max_abs for r in results])
    return FloquetReport(
        results=results,
        max_abs_values=values,
        max_abs=float(np.median(values)),
        max_abs_spread=float(values.max() - values.min()),
        is_stable=all(r.is_stable for r in results),
    )


def gait_sensitivity_norm(
    jacobian: npt.ArrayLike,
    disturbance_input: npt.ArrayLike,
    indicator_output: npt.ArrayLike,
    feedthrough: npt.ArrayLike | None = None,
) -> float:
    """Gait sensitivity norm of a linearised stride map (Hobbelen & Wisse 2007).

    With ``dx_{k+1} = A dx_k + B d_k`` and gait indicators ``g_k = C dx_k + D d_k``
    (step length, step time, ...), the norm is the 2-norm of the whole indicator
    response to a unit disturbance impulse ``d_0``:
    ``sqrt(||D||_F^2 + sum_{k>=0} ||C A^k B||_F^2) = sqrt(||D||_F^2 + tr(C W C^T))``
    where ``W = A W A^T + B B^T`` (discrete Lyapunov equation). Reference:
    D. G. E. Hobbelen & M. Wisse, "A disturbance rejection measure for limit cycle
    walkers: the gait sensitivity norm", IEEE Trans. Robotics 23(6):1213-1224, 2007.

    Args:
        jacobian: ``A``, the ``(n, n)`` stride-map Jacobian at the fixed point.
        disturbance_input: ``B``, ``(n,)`` or ``(n, m)``: effect of the disturbance
            on the next section state.
        indicator_output: ``C``, ``(p, n)`` or ``(n,)`` for a single indicator.
        feedthrough: ``D``, ``(p, m)``: direct effect of the disturbance on the
            indicators of the disturbed stride; zero when omitted.

    Returns:
        The norm, or ``inf`` when ``A`` has a multiplier on or outside the unit
        circle (the response to an impulse does not decay).

    Raises:
        ConfigError: Shapes do not fit together or entries are not finite.
    """
    A = np.asarray(jacobian, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.size == 0:
        raise ConfigError(f"jacobian must be a non-empty square matrix, got shape {A.shape}")
    n = A.shape[0]
    B = np.asarray(disturbance_input, dtype=float)
    if B.ndim == 1:
        B = B[:, None]
    C = np.asarray(indicator_output, dtype=float)
    if C.ndim == 1:
        C = C[None, :]
    if B.ndim != 2 or B.shape[0] != n:
        raise ConfigError(f"disturbance_input must have shape ({n},) or ({n}, m), got {B.shape}")
    if C.ndim != 2 or C.shape[1] != n:
        raise ConfigError(f"indicator_output must have shape ({n},) or (p, {n}), got {C.shape}")
    D = (
        np.zeros((C.shape[0], B.shape[1]))
        if feedthrough is None
        else np.asarray(feedthrough, dtype=float)
    )
    if D.ndim == 1 and C.shape[0] == 1:
        D = D[None, :]
    if D.shape != (C.shape[0], B.shape[1]):
        raise ConfigError(
            f"feedthrough must have shape ({C.shape[0]}, {B.shape[1]}), got {D.shape}"
        )
    for name, mat in (
        ("jacobian", A),
        ("disturbance_input", B),
        ("indicator_output", C),
        ("feedthrough", D),
    ):
        if not np.all(np.isfinite(mat)):
            raise ConfigError(f"{name} must be finite, got nan or inf entries")
    if np.max(np.abs(np.linalg.eigvals(A))) >= 1.0:
        return math.inf
    gramian = scipy.linalg.solve_discrete_lyapunov(A, B @ B.T)
    total = float(np.trace(C @ gramian @ C.T)) + float(np.sum(D * D))
    # The Gramian is PSD in exact arithmetic; clip rounding below zero.
    return math.sqrt(max(total, 0.0))
