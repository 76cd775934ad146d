"""Shared fixtures: the model is compiled once per test session."""

from __future__ import annotations

import mujoco
import pytest

from ca_biped.sim.model import build_model


@pytest.fixture(scope="session")
def biped_model() -> mujoco.MjModel:
    """The default biped model, compiled once."""
    return build_model()
