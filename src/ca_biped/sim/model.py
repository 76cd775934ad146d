"""Finding the MJCF model and composing its variants (terrain slope, segment scaling).

Variants are composed with :mod:`dm_control.mjcf`, which edits the parsed element tree
and hands MuJoCo a self-contained XML string, so the shipped ``biped.xml`` stays the single
source of the body.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import mujoco

from ca_biped.constants import MAX_ABS_SLOPE_DEG, SEGMENT_BODIES
from ca_biped.exceptions import ModelError

__all__ = ["ModelVariant", "build_model", "default_model_path", "model_sha256"]

_MODEL_FILE = "biped.xml"


def default_model_path() -> Path:
    """Path of the default biped model.

    In a development checkout this is ``models/biped.xml`` at the repository root; in an
    installed package it is the copy shipped inside ``ca_biped/models`` (a test keeps the
    two files byte-identical).
    """
    checkout = Path(__file__).resolve().parents[3] / "models" / _MODEL_FILE
    if checkout.is_file():
        return checkout
    shipped = resources.files("ca_biped") / "models" / _MODEL_FILE
    return Path(str(shipped))


def model_sha256(path: str | Path) -> str:
    """SHA-256 hex digest of a model file's bytes (for run metadata)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclass(frozen=True)
class ModelVariant:
    """A variant of the biped model.

    Attributes:
        slope_deg: Terrain inclination [deg], uphill in the walking direction (+x) positive.
        mass_scale: Per-segment mass multipliers (keys ``hat``, ``thigh``, ``shank``, ``foot``).
        length_scale: Per-segment length multipliers (keys ``thigh``, ``shank``).
    """

    slope_deg: float = 0.0
    mass_scale: dict[str, float] = field(default_factory=dict)
    length_scale: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        s = self.slope_deg
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not math.isfinite(s):
            raise ModelError(f"slope_deg must be a finite number of degrees, got {s!r}")
        if abs(s) > MAX_ABS_SLOPE_DEG:
            raise ModelError(
                f"slope_deg = {s} is out of range; valid: -{MAX_ABS_SLOPE_DEG} to "
                f"+{MAX_ABS_SLOPE_DEG} deg"
            )
        _check_scales("mass_scale", self.mass_scale, ("hat", *SEGMENT_BODIES))
        _check_scales("length_scale", self.length_scale, ("thigh", "shank"))

    @property
    def is_default(self) -> bool:
        """True when the variant changes nothing."""
        return (
            self.slope_deg == 0.0
            and all(v == 1.0 for v in self.mass_scale.values())
            and all(v == 1.0 for v in self.length_scale.values())
        )


def _check_scales(name: str, scales: dict[str, float], valid: tuple[str, ...]) -> None:
    for key, value in scales.items():
        if key not in valid:
            raise ModelError(f"{name} has unknown segment {key!r}; valid segments: {valid}")
        if not isinstance(value, (int, float)) or not math.isfinite(value) or not 0.5 <= value <= 2:
            raise ModelError(f"{name}[{key!r}] = {value!r} is out of range; valid: 0.5 to 2.0")


def _check_loads(path: Path) -> None:
    """Raise ModelError naming the path and MuJoCo's message if the file does not compile."""
    if not path.is_file():
        raise ModelError(f"model file not found: {path}")
    try:
        mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:  # MuJoCo reports parse and compile errors as ValueError
        raise ModelError(f"could not load model {path}: {exc}") from exc


def build_model(
    path: str | Path | None = None, variant: ModelVariant | None = None
) -> mujoco.MjModel:
    """Compile the biped model, optionally as a variant.

    Args:
        path: MJCF file; the default model when None.
        variant: Slope and segment scaling; the file as written when None.

    Raises:
        ModelError: The file is missing or malformed (the message names the path and carries
            MuJoCo's message, which gives the line), or lacks an element a variant needs.
    """
    model_path = Path(path) if path is not None else default_model_path()
    _check_loads(model_path)
    if variant is None or variant.is_default:
        return mujoco.MjModel.from_xml_path(str(model_path))

    # ca-biped never renders through dm_control; without this, importing it probes for an
    # OpenGL display and warns on headless machines.
    os.environ.setdefault("MUJOCO_GL", "disable")
    from dm_control import mjcf  # imported lazily: only variants need it

    root = mjcf.from_path(str(model_path))
    floor = root.find("geom", "floor")
    if floor is None:
        raise ModelError(f"{model_path}: a slope variant needs a geom named 'floor'")
    # Rotating the plane about -y by the slope lifts it ahead of the walker (+x): uphill.
    floor.euler = [0.0, -math.radians(variant.slope_deg), 0.0]
    for segment, scale in variant.mass_scale.items():
        names = ("trunk",) if segment == "hat" else SEGMENT_BODIES[segment]
        for name in names:
            inertial = root.find("body", name).inertial
            inertial.mass = inertial.mass * scale
            inertial.diaginertia = [v * scale for v in inertial.diaginertia]
    for segment, scale in variant.length_scale.items():
        _scale_segment_length(root, segment, scale)
    try:
        return mujoco.MjModel.from_xml_string(root.to_xml_string())
    except ValueError as exc:
        raise ModelError(f"variant {variant} of {model_path} does not compile: {exc}") from exc


def _scale_segment_length(root: object, segment: str, scale: float) -> None:
    """Stretch a thigh or shank: the child body, the COM offset and the capsule.

    The trunk is raised by the added length so that the standing pose keeps the feet on
    the floor.
    """
    child = {"thigh": "shank", "shank": "foot"}[segment]
    rise_m = 0.0
    for side in ("left", "right"):
        body = root.find("body", f"{side}_{segment}")  # type: ignore[attr-defined]
        body.inertial.pos = [v * scale for v in body.inertial.pos]
        # Inertia about the COM of a rod scales with length squared (and mass, unchanged).
        body.inertial.diaginertia = [v * scale**2 for v in body.inertial.diaginertia]
        geom = root.find("geom", f"{side}_{segment}_geom")  # type: ignore[attr-defined]
        geom.fromto = [v * scale for v in geom.fromto]
        child_body = root.find("body", f"{side}_{child}")  # type: ignore[attr-defined]
        rise_m = -float(child_body.pos[2]) * (scale - 1.0)
        child_body.pos = [v * scale for v in child_body.pos]
    trunk = root.find("body", "trunk")  # type: ignore[attr-defined]
    trunk.pos = [trunk.pos[0], trunk.pos[1], trunk.pos[2] + rise_m]
