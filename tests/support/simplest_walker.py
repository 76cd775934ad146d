"""Garcia's simplest walking model, as a reference return map for the Floquet tests.

Garcia, Chatterjee, Ruina & Coleman, "The simplest walking model: stability,
complexity, and scaling", J. Biomech. Eng. 120:281-288, 1998. A point-mass hip M
on two massless legs of length l with point feet of mass m, m/M -> 0, walking down
a slope gamma. Time is rescaled by sqrt(l/g), so the model has a single parameter.

Coordinates: ``theta`` is the stance-leg angle from the slope normal [rad],
``phi`` the angle between the legs [rad]; the state is
``(theta, theta', phi, phi')`` with rates in [rad per rescaled time unit].

Swing phase (Garcia 1998, in the m/M -> 0 limit)::

    theta'' = sin(theta - gamma)
    phi''   = sin(phi) (theta'^2 - cos(theta - gamma)) + sin(theta - gamma)

Heel strike when ``phi - 2 theta = 0`` with ``theta < 0``; the passage of the swing
foot through the ground near mid-stance (foot scuffing) is ignored, as in the paper.
The transition swaps the legs and conserves angular momentum about the impact point::

    theta+  = -theta-,                      phi+  = -2 theta-
    theta'+ = cos(2 theta-) theta'-,        phi'+ = cos(2 theta-) (1 - cos(2 theta-)) theta'-

The Poincare section is just after heel strike. There ``phi = 2 theta`` and
``phi' = (1 - cos 2 theta) theta'`` (because cos(2 theta-) = cos(2 theta+)), so the
section state reduces to ``(theta, theta')`` (:meth:`SimplestWalker.return_map`).
Garcia's own section coordinates ``(theta, theta', phi')`` are also provided
(:meth:`SimplestWalker.return_map_garcia`); their extra multiplier is 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from scipy.integrate import solve_ivp

from ca_biped.exceptions import ConfigError, SectionNotReachedError

__all__ = [
    "GARCIA_GAMMA",
    "GARCIA_MAX_ABS_MULTIPLIER",
    "GARCIA_MULTIPLIERS",
    "GARCIA_THETA_DOT_STAR",
    "GARCIA_THETA_STAR",
    "SimplestWalker",
    "StepResult",
]

# Published values for the stable (long-period) gait, Garcia et al. 1998, at gamma = 0.009.
GARCIA_GAMMA = 0.009
"""Slope of the published example [rad]."""
GARCIA_THETA_STAR = 0.2003
"""Stance angle just after heel strike on the stable gait [rad]."""
GARCIA_THETA_DOT_STAR = -0.1998
"""Stance angular rate just after heel strike on the stable gait [rad/rescaled time]."""
GARCIA_MULTIPLIERS = (complex(-0.190, 0.558), complex(-0.190, -0.558))
"""Non-zero eigenvalues of the linearised step-to-step map of the stable gait."""
GARCIA_MAX_ABS_MULTIPLIER = 0.589
"""Their magnitude, the spectral radius of the step-to-step map."""

_FALL_ANGLE = 0.5 * math.pi  # |theta| beyond this: the hip is below the slope, the walker fell


class StepResult(NamedTuple):
    """One step of the walker from a full state to the next heel strike.

    Attributes:
        before_strike: Full state just before heel strike ``(theta, theta', phi, phi')``.
        after_strike: Full state just after heel strike (legs swapped).
        step_time: Duration of the step [rescaled time, units of sqrt(l/g)].
    """

    before_strike: np.ndarray
    after_strike: np.ndarray
    step_time: float


@dataclass(frozen=True)
class SimplestWalker:
    """The simplest walker on slope ``gamma`` with its step-to-step maps.

    Attributes:
        gamma: Slope angle [rad], in [0, pi/4).
        rtol: Relative tolerance of the ODE integrator (DOP853).
        atol: Absolute tolerance of the ODE integrator.
        max_step_time: Give up (SectionNotReachedError) if no heel strike happens
            within this time [rescaled time]; a nominal step takes about 3.9.
    """

    gamma: float = GARCIA_GAMMA
    rtol: float = 1e-12
    atol: float = 1e-12
    max_step_time: float = 20.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.gamma) and 0.0 <= self.gamma < 0.25 * math.pi):
            raise ConfigError(f"gamma must be in [0, pi/4) rad, got {self.gamma!r}")
        for name in ("rtol", "atol", "max_step_time"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"{name} must be finite and > 0, got {value!r}")

    def compute_derivatives(self, _t: float, state: np.ndarray) -> np.ndarray:
        """Right-hand side of the swing-phase equations for ``state``."""
        theta, theta_dot, phi, phi_dot = state
        gravity = math.sin(theta - self.gamma)
        phi_ddot = math.sin(phi) * (theta_dot**2 - math.cos(theta - self.gamma)) + gravity
        return np.array([theta_dot, gravity, phi_dot, phi_ddot])

    @staticmethod
    def apply_heel_strike(state: npt.ArrayLike) -> np.ndarray:
        """Map the state just before heel strike to the state just after it."""
        theta, theta_dot, _phi, _phi_dot = np.asarray(state, dtype=float)
        c = math.cos(2.0 * theta)
        return np.array([-theta, c * theta_dot, -2.0 * theta, c * (1.0 - c) * theta_dot])

    @staticmethod
    def section_to_state(section: npt.ArrayLike) -> np.ndarray:
        """Full post-strike state from the reduced section state ``(theta, theta')``."""
        theta, theta_dot = _as_vector(section, 2, "section")
        return np.array([theta, theta_dot, 2.0 * theta, (1.0 - math.cos(2.0 * theta)) * theta_dot])

    def simulate_step(self, state: npt.ArrayLike) -> StepResult:
        """Integrate from a post-strike state to the next (non-scuffing) heel strike.

        The heel-strike function ``h = phi - 2 theta`` is zero at the start, grows,
        falls through zero when the swing foot scuffs near mid-stance, and rises
        back through zero at heel strike. The step is therefore integrated in two
        legs: up to the downward (scuff) crossing, then up to the upward crossing.
        Using the crossing directions avoids re-detecting the root at the start.

        Raises:
            SectionNotReachedError: The walker fell or no heel strike happened
                within ``max_step_time``, or the strike is not a forward one.
        """
        y0 = _as_vector(state, 4, "state")
        clearance = y0[2] - 2.0 * y0[0]
        clearance_rate = y0[3] - 2.0 * y0[1]
        if abs(clearance) < 1e-9 and clearance_rate <= 0.0:
            # Starting on the strike surface and moving into it: the swing foot would
            # go straight through the ground (stance leg not rotating forward), and
            # the first leg below would mistake t = 0 for the scuff crossing.
            raise SectionNotReachedError(
                f"no forward step from state {y0.tolist()}: phi' - 2 theta' = "
                f"{clearance_rate:.6g} must be > 0 (theta' < 0 on the reduced section)"
            )
        t_scuff, y_scuff = self._integrate_to_crossing(0.0, y0, direction=-1.0)
        t_strike, y_strike = self._integrate_to_crossing(t_scuff, y_scuff, direction=1.0)
        if not y_strike[0] < 0.0:
            raise SectionNotReachedError(
                f"heel strike at theta = {y_strike[0]:.6g} rad is not a forward step "
                "(theta < 0 required)"
            )
        return StepResult(y_strike, self.apply_heel_strike(y_strike), t_strike)

    def return_map(self, section: npt.ArrayLike) -> np.ndarray:
        """Step-to-step map on the reduced section ``(theta, theta')`` after heel strike."""
        after = self.simulate_step(self.section_to_state(section)).after_strike
        return after[:2].copy()

    def return_map_garcia(self, section: npt.ArrayLike) -> np.ndarray:
        """Step-to-step map on Garcia's section ``(theta, theta', phi')`` with phi = 2 theta."""
        theta, theta_dot, phi_dot = _as_vector(section, 3, "section")
        after = self.simulate_step(np.array([theta, theta_dot, 2.0 * theta, phi_dot])).after_strike
        return after[[0, 1, 3]].copy()

    def _integrate_to_crossing(
        self, t0: float, y0: np.ndarray, direction: float
    ) -> tuple[float, np.ndarray]:
        """Integrate until ``phi - 2 theta`` crosses zero in ``direction``; fail on a fall."""

        def strike(_t: float, y: np.ndarray) -> float:
            return float(y[2] - 2.0 * y[0])

        def fall(_t: float, y: np.ndarray) -> float:
            return _FALL_ANGLE - abs(float(y[0]))

        strike.terminal = True  # type: ignore[attr-defined]
        strike.direction = direction  # type: ignore[attr-defined]
        fall.terminal = True  # type: ignore[attr-defined]
        fall.direction = -1.0  # type: ignore[attr-defined]
        sol = solve_ivp(
            self.compute_derivatives,
            (t0, self.max_step_time),
            y0,
            method="DOP853",
            rtol=self.rtol,
            atol=self.atol,
            events=(strike, fall),
        )
        if sol.status == -1:
            raise SectionNotReachedError(f"integration failed: {sol.message}")
        if sol.t_events[1].size:
            raise SectionNotReachedError(
                f"walker fell (|theta| reached pi/2) at t = {sol.t_events[1][0]:.4g}"
            )
        if not sol.t_events[0].size:
            raise SectionNotReachedError(
                f"no heel strike within max_step_time = {self.max_step_time} from state "
                f"{y0.tolist()}"
            )
        return float(sol.t_events[0][0]), np.array(sol.y_events[0][0], dtype=float)


def _as_vector(x: npt.ArrayLike, n: int, name: str) -> np.ndarray:
    arr = np.array(x, dtype=float)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be a finite array of shape ({n},), got {arr!r}")
    return arr
