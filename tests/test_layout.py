"""The package layout: every subpackage has its place in the import contract, and the
modules that must not load MuJoCo do not, when really imported (import-linter checks the
same statically; `make test` runs it)."""

from __future__ import annotations

import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import ca_biped

ROOT = Path(__file__).resolve().parents[1]
BASE_MODULES = {"constants", "exceptions"}  # importable by every layer


def _contracts() -> dict[str, dict]:
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11 (the package supports 3.10)
    config = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))
    return {c["id"]: c for c in config["tool"]["importlinter"]["contracts"]}


def test_every_subpackage_is_a_layer_and_every_module_is_placed() -> None:
    layers = _contracts()["layers"]["layers"]
    found = {m.name for m in pkgutil.iter_modules(ca_biped.__path__)}
    packages = {m.name for m in pkgutil.iter_modules(ca_biped.__path__) if m.ispkg}
    packages -= {"data", "models"}  # package data, no code
    assert packages == set(layers), f"subpackages {sorted(packages)} vs layers {layers}"
    assert found - packages - {"data", "models"} == BASE_MODULES


@pytest.mark.parametrize(
    ("module", "forbidden"),
    [
        ("ca_biped.ca.rules", ("numpy", "mujoco")),
        ("ca_biped.ca.scheduler", ("numpy", "mujoco")),
        ("ca_biped.logs.reader", ("mujoco", "ca_biped.sim")),
        ("ca_biped.logs.format", ("mujoco", "numpy")),
    ],
)
def test_pure_modules_load_without_the_simulator(module: str, forbidden: tuple[str, ...]) -> None:
    code = (
        f"import sys, {module}\n"
        f"loaded = [m for m in {forbidden!r} if m in sys.modules]\n"
        "print(','.join(loaded))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert out.stdout.strip() == "", f"{module} loaded {out.stdout.strip()}"
