"""The walker a study runs: model variant, controller parameters and seed, buildable anywhere.

A :class:`WalkerSpec` is small and picklable, so a worker process builds an identical
simulation and controller from it (:mod:`ca_biped.studies.parallel`) instead of receiving
MuJoCo objects, which do not pickle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ca_biped.control.config import ControllerConfig
from ca_biped.control.noise import Perturbation
from ca_biped.control.walking import CAWalkingController
from ca_biped.exceptions import ConfigError
from ca_biped.sim.model import ModelVariant
from ca_biped.sim.simulation import Simulation

__all__ = ["WalkerSpec", "check_int", "check_positive"]


def check_int(name: str, value: object, minimum: int = 1) -> int:
    """``value`` as an int >= ``minimum``; a :class:`ConfigError` naming ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return value


def check_positive(name: str, value: object, unit: str) -> float:
    """``value`` as a finite float > 0 [``unit``]; a :class:`ConfigError` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name} must be a number [{unit}], got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{name} must be finite and > 0 [{unit}], got {value!r}")
    return float(value)


@dataclass(frozen=True)
class WalkerSpec:
    """Everything needed to build an identical walker in any process (picklable).

    Attributes:
        variant: Terrain slope and segment scaling of the model.
        controller: Controller parameters; the shipped default when None.
        seed: Seed of the generator handed to ``controller.reset``; it draws what
            ``perturbation`` asks for (nothing by default).
        perturbation: Initial-state offsets and per-tick noise
            (:mod:`ca_biped.control.noise`); none by default.
    """

    variant: ModelVariant = field(default_factory=ModelVariant)
    controller: ControllerConfig | None = None
    seed: int = 0
    perturbation: Perturbation = field(default_factory=Perturbation)

    def __post_init__(self) -> None:
        if not isinstance(self.variant, ModelVariant):
            raise ConfigError(f"variant must be a ModelVariant, got {self.variant!r}")
        if self.controller is not None and not isinstance(self.controller, ControllerConfig):
            raise ConfigError(
                f"controller must be a ControllerConfig or None, got {self.controller!r}"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"seed must be an integer >= 0, got {self.seed!r}")
        if not isinstance(self.perturbation, Perturbation):
            raise ConfigError(f"perturbation must be a Perturbation, got {self.perturbation!r}")

    @classmethod
    def on_slope(cls, slope_deg: float, controller: ControllerConfig | None = None) -> WalkerSpec:
        """The default body on a slope [deg], uphill positive.

        Raises:
            ModelError: The slope is outside the model's valid range.
        """
        return cls(ModelVariant(slope_deg=slope_deg), controller)

    def build(self) -> tuple[Simulation, CAWalkingController]:
        """A new simulation and controller (not yet reset)."""
        sim = Simulation.from_file(variant=self.variant)
        return sim, CAWalkingController(self.controller, self.perturbation)

    def rng(self) -> np.random.Generator:
        """The generator for ``controller.reset``."""
        return np.random.default_rng(self.seed)
