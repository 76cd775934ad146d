"""The walking controller's parameters: one frozen, validated config, stored as JSON.

The tuned defaults ship as ``ca_biped/data/controller_default.json`` (written by
``ca-biped tune``, :mod:`ca_biped.cli.tune`); :func:`load_controller_config` with no
argument reads them, and a config file that names only some fields is an overlay on them.
Every numeric field has a physical range (:data:`FIELD_RANGES`), checked on construction.

The class's own field defaults are a plain untuned starting point (the tuning's
``data/tuning_base.json`` descends from them); the walker that the README measures is the
shipped default, :func:`default_controller_config`.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Final

from ca_biped.control.reference import SPEED_CLASSES
from ca_biped.exceptions import ConfigError

__all__ = [
    "DEFAULT_CONFIG_FILE",
    "FIELD_RANGES",
    "ControllerConfig",
    "default_controller_config",
    "load_controller_config",
    "save_controller_config",
]

DEFAULT_CONFIG_FILE = "controller_default.json"

# Fields that may be None (meaning: use the related field's value).
_OPTIONAL: Final = (
    "kp_loading_knee",
    "kd_loading_knee",
    "kp_pushoff_ankle",
    "kd_pushoff_ankle",
    "initial_speed_mps",
)
_KP: Final = (0.0, 10_000.0, "N*m/rad")  # a 0.025 rad error saturates a 250 N*m motor
_KD: Final = (0.0, 1_000.0, "N*m*s/rad")
_ANGLE: Final = (-0.5, 0.5, "rad")  # +-29 deg: offsets of a joint or segment target
_SLOPE_GAIN: Final = (-5.0, 5.0, "rad/rad")

#: The valid range (low, high, unit) of every numeric field, both ends included except
#: where :class:`ControllerConfig` says otherwise. The ranges are physical: what a
#: human-sized walker driven by 200-250 N*m motors at a 1 ms physics step can use. The
#: tuning's search ranges (:mod:`ca_biped.studies.tuning`) lie inside them.
FIELD_RANGES: Final[dict[str, tuple[float, float, str]]] = {
    "period_s": (0.4, 3.0, "s"),  # human gait cycles: about 0.8 s (running pace) to 2 s
    "target_speed_mps": (0.05, 3.0, "m/s"),
    "control_period_steps": (1, 50, "physics steps"),
    "trunk_pitch_rad": _ANGLE,
    "thigh_offset_rad": _ANGLE,
    "kp_trunk": _KP,
    "kd_trunk": _KD,
    "kp_stance_knee": _KP,
    "kd_stance_knee": _KD,
    "kp_stance_ankle": _KP,
    "kd_stance_ankle": _KD,
    "kp_loading_knee": _KP,
    "kd_loading_knee": _KD,
    "kp_pushoff_ankle": _KP,
    "kd_pushoff_ankle": _KD,
    "kp_swing_hip": _KP,
    "kd_swing_hip": _KD,
    "kp_swing_knee": _KP,
    "kd_swing_knee": _KD,
    "kp_swing_ankle": _KP,
    "kd_swing_ankle": _KD,
    "c_d": (0.0, 5.0, "rad/m"),
    "c_v": (0.0, 5.0, "rad*s/m"),
    "swing_hip_offset_rad": _ANGLE,
    "stance_knee_offset_rad": _ANGLE,
    "pushoff_ankle_offset_rad": _ANGLE,
    "pushoff_speed_gain": (0.0, 2.0, "rad*s/m"),
    "swing_ankle_offset_rad": _ANGLE,
    "heel_strike_min_cycle": (0.5, 1.0, "fraction of the cycle"),
    "toe_off_ticks": (1, 25, "control ticks"),
    "initial_speed_mps": (0.0, 3.0, "m/s"),
    "slope_thigh_gain": _SLOPE_GAIN,
    "slope_trunk_gain": _SLOPE_GAIN,
    "slope_pushoff_gain": _SLOPE_GAIN,
    "slope_pushoff_stiffness_gain": (-20.0, 20.0, "1/rad"),
    "slope_stance_knee_gain": _SLOPE_GAIN,
    "slope_swing_knee_gain": _SLOPE_GAIN,
    "slope_speed_gain": (-10.0, 10.0, "m/s/rad"),
}
_INTEGER: Final = ("control_period_steps", "toe_off_ticks")
_HIGH_EXCLUDED: Final = ("heel_strike_min_cycle",)


def _check_field(name: str, value: object, low: float, high: float, unit: str) -> None:
    """Raise ConfigError naming ``name``, its unit and valid range when ``value`` is not in it."""
    integer = name in _INTEGER
    high_open = name in _HIGH_EXCLUDED
    kind = "an integer" if integer else "a finite number"
    valid = f"{low:g} to {high:g}" + (" (excluded)" if high_open else "") + f" [{unit}]"
    optional = " or null" if name in _OPTIONAL else ""
    if isinstance(value, bool) or not isinstance(value, int if integer else (int, float)):
        raise ConfigError(f"{name} must be {kind}{optional}, got {value!r}; valid: {valid}")
    inside = low <= value < high if high_open else low <= value <= high
    if not (math.isfinite(value) and inside):
        raise ConfigError(f"{name} = {value!r} is out of range; valid: {valid}")


@dataclass(frozen=True)
class ControllerConfig:
    """Parameters of :class:`ca_biped.control.walking.CAWalkingController`.

    Gains are PD gains of the motors' servo: ``kp`` [N*m/rad], ``kd`` [N*m*s/rad].
    "Stance" and "swing" refer to the CA sub-phase of the leg (IC..PSw and ISw..TSw); the
    hip of the leg in IC..TSt regulates trunk pitch (SIMBICON's stance hip), the hip of the
    other leg tracks its reference in the world frame with foot-placement feedback.

    Attributes:
        speed_class: Reference speed class of Schwartz et al. (2008).
        period_s: Nominal gait-cycle period of the CA clock [s].
        target_speed_mps: Forward speed the foot-placement feedback regulates to [m/s].
        control_period_steps: Physics steps per control tick (1 ms each).
        trunk_pitch_rad: Trunk pitch target in the world frame [rad], forward lean positive.
            The data's pelvis tilts ~12 deg forward, but the model's single head-arms-trunk
            body would carry its whole mass forward with it, so the trunk stays nearly
            upright and the hip reference is converted to a world-frame thigh angle.
        thigh_offset_rad: Added to the world-frame thigh target of the non-stance leg
            (pre-swing and swing) [rad]; positive moves that thigh forward.
        kp_trunk, kd_trunk: Trunk pitch regulation through the stance hip.
        kp_stance_knee, kd_stance_knee, kp_stance_ankle, kd_stance_ankle: Stance joints.
        kp_loading_knee, kd_loading_knee: Knee gains in IC and LR, where the human knee
            yields under the arriving body weight rather than flexing actively (a stiff knee
            that flexes before the weight arrives lifts the heel off again); None = the
            stance knee gains.
        kp_pushoff_ankle, kd_pushoff_ankle: Ankle gains in TSt and PSw, where the ankle
            lifts the heel and pushes off; None = the stance ankle gains.
        kp_swing_hip, kd_swing_hip, kp_swing_knee, kd_swing_knee, kp_swing_ankle,
            kd_swing_ankle: Swing joints (the swing-hip gains also serve the pre-swing hip).
        c_d: Foot-placement gain on the COM's horizontal offset from the stance ankle
            [rad/m] (SIMBICON's c_d).
        c_v: Foot-placement gain on the COM velocity error [rad*s/m] (SIMBICON's c_v).
        swing_hip_offset_rad: Constant added to the swing thigh's world-frame target [rad].
        stance_knee_offset_rad: Constant added to the stance knee target [rad].
        pushoff_ankle_offset_rad: Added to the ankle target in TSt and PSw [rad]
            (negative = more plantarflexion, more push-off).
        pushoff_speed_gain: Extra push-off per unit speed shortfall [rad*s/m].
        swing_ankle_offset_rad: Added to the ankle target in swing [rad] (positive =
            more dorsiflexion, more toe clearance).
        heel_strike_min_cycle: A foot contact counts as heel strike only after this
            fraction of the leg's cycle (rejects scuffs in early swing).
        toe_off_ticks: Consecutive control ticks a pre-swing foot must be unloaded before
            it counts as a toe-off (the trailing foot's force drops to zero for single
            physics steps while the other foot lands; those are not toe-offs).
        initial_speed_mps: Forward speed of the initial state [m/s]; None = target speed.
        slope_thigh_gain: Swing-thigh target change per unit of estimated slope gamma
            [rad/rad] (1 turns the leg with the floor).
        slope_trunk_gain: Trunk pitch target change per unit slope [rad/rad] (positive
            leans into an uphill slope).
        slope_pushoff_gain: Extra push-off (ankle plantarflexion in TSt and PSw) per unit
            slope [rad/rad] (positive: more push-off uphill, less downhill).
        slope_pushoff_stiffness_gain: Relative change of the push-off ankle stiffness per
            unit slope [1/rad]: ``kp_pushoff * max(0, 1 + gain * gamma)``.
        slope_stance_knee_gain: Stance knee target change per unit slope [rad/rad].
        slope_swing_knee_gain: Swing knee target change per unit slope [rad/rad].
        slope_speed_gain: Target speed change per unit slope [m/s/rad].
    """

    speed_class: str = "Free"
    period_s: float = 1.1
    target_speed_mps: float = 1.2
    control_period_steps: int = 4
    trunk_pitch_rad: float = 0.05
    thigh_offset_rad: float = 0.0
    kp_trunk: float = 1000.0
    kd_trunk: float = 100.0
    kp_stance_knee: float = 800.0
    kd_stance_knee: float = 50.0
    kp_stance_ankle: float = 400.0
    kd_stance_ankle: float = 30.0
    kp_loading_knee: float | None = None
    kd_loading_knee: float | None = None
    kp_pushoff_ankle: float | None = None
    kd_pushoff_ankle: float | None = None
    kp_swing_hip: float = 400.0
    kd_swing_hip: float = 40.0
    kp_swing_knee: float = 300.0
    kd_swing_knee: float = 20.0
    kp_swing_ankle: float = 200.0
    kd_swing_ankle: float = 15.0
    c_d: float = 0.3
    c_v: float = 0.3
    swing_hip_offset_rad: float = 0.0
    stance_knee_offset_rad: float = 0.0
    pushoff_ankle_offset_rad: float = 0.0
    pushoff_speed_gain: float = 0.0
    swing_ankle_offset_rad: float = 0.0
    heel_strike_min_cycle: float = 0.87
    toe_off_ticks: int = 3
    initial_speed_mps: float | None = None
    slope_thigh_gain: float = 0.0
    slope_trunk_gain: float = 0.0
    slope_pushoff_gain: float = 0.0
    slope_pushoff_stiffness_gain: float = 0.0
    slope_stance_knee_gain: float = 0.0
    slope_swing_knee_gain: float = 0.0
    slope_speed_gain: float = 0.0

    def __post_init__(self) -> None:
        if self.speed_class not in SPEED_CLASSES:
            raise ConfigError(
                f"speed_class {self.speed_class!r} is unknown; valid: {', '.join(SPEED_CLASSES)}"
            )
        for name, (low, high, unit) in FIELD_RANGES.items():
            value = getattr(self, name)
            if value is None and name in _OPTIONAL:
                continue
            _check_field(name, value, low, high, unit)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Every field, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @property
    def loading_knee_gains(self) -> tuple[float, float]:
        """(kp, kd) of the knee in IC and LR."""
        kp = self.kp_stance_knee if self.kp_loading_knee is None else self.kp_loading_knee
        kd = self.kd_stance_knee if self.kd_loading_knee is None else self.kd_loading_knee
        return kp, kd

    @property
    def pushoff_ankle_gains(self) -> tuple[float, float]:
        """(kp, kd) of the ankle in TSt and PSw."""
        kp = self.kp_stance_ankle if self.kp_pushoff_ankle is None else self.kp_pushoff_ankle
        kd = self.kd_stance_ankle if self.kd_pushoff_ankle is None else self.kd_pushoff_ankle
        return kp, kd

    @property
    def initial_speed(self) -> float:
        """Forward speed of the initial state [m/s]."""
        return self.target_speed_mps if self.initial_speed_mps is None else self.initial_speed_mps

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (field order as declared)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> ControllerConfig:
        """Build from a mapping that names every field (the strict form).

        Raises:
            ConfigError: A field is unknown or missing (both listed), or a value is invalid.
        """
        names = cls.field_names()
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise ConfigError(f"unknown controller config fields {unknown}; valid: {list(names)}")
        missing = [n for n in names if n not in values]
        if missing:
            raise ConfigError(
                f"controller config lacks the fields {missing} (from_dict needs all "
                f"{len(names)}; load_controller_config completes a partial file from the "
                "shipped tuned default)"
            )
        return cls(**values)

    def replace(self, **changes: Any) -> ControllerConfig:
        """A copy with some fields changed (validated; unknown fields raise ConfigError)."""
        unknown = sorted(set(changes) - set(self.field_names()))
        if unknown:
            raise ConfigError(
                f"unknown controller config fields {unknown}; valid: {list(self.field_names())}"
            )
        return dataclasses.replace(self, **changes)


@functools.lru_cache(maxsize=1)
def default_controller_config() -> ControllerConfig:
    """The shipped tuned default (``ca_biped/data/controller_default.json``)."""
    where = f"<package>/data/{DEFAULT_CONFIG_FILE}"
    try:
        text = (resources.files("ca_biped") / "data" / DEFAULT_CONFIG_FILE).read_text("utf-8")
        return ControllerConfig.from_dict(_config_object(json.loads(text), where))
    except ConfigError as exc:  # a broken installation, not a user error
        raise ConfigError(f"{where}: {exc}") from exc


def _config_object(values: Any, where: str) -> dict[str, Any]:
    """The config fields of a parsed file: the object itself, its ``"controller"`` member
    (a ``ca-biped tune`` output: ``{"controller": {...}, "tuning": {...}}``), or a rollout
    log's ``controller_config.json`` attachment (``{"controller": "ca_walking", ...fields,
    "perturbation": {...}}``: the name and the perturbation, a rollout option, are dropped)."""
    if (
        isinstance(values, dict)
        and "controller" in values
        and isinstance(values["controller"], dict)
    ):
        values = values["controller"]
    if not isinstance(values, dict):
        raise ConfigError(f"{where} must hold a JSON object of config fields")
    if values.get("controller") == "ca_walking":
        values = {k: v for k, v in values.items() if k not in ("controller", "perturbation")}
    return values


def load_controller_config(path: str | Path | None = None) -> ControllerConfig:
    """Read a config JSON file; the shipped tuned default when ``path`` is None.

    A file names any subset of the fields: it is an **overlay on the shipped tuned
    default** (:func:`default_controller_config`), so ``{}`` is the default and
    ``{"kp_trunk": 900}`` is the default with a softer trunk servo. A rollout log records
    the full resolved config in its ``run`` metadata and ``controller_config.json``
    attachment (and the file as given in ``config_file/NAME``).

    Raises:
        ConfigError: The file is missing, not UTF-8 JSON, not an object, or names an unknown
            field or an invalid value (each named, with its valid range).
    """
    if path is None:
        return default_controller_config()
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"controller config file not found: {p}")
    try:
        text = p.read_text("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"controller config {p} is not a UTF-8 text (JSON) file: {exc.reason} at byte "
            f"{exc.start}"
        ) from None
    try:
        parsed = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{p} is not valid JSON: {exc}") from exc
    values = _config_object(parsed, str(p))
    try:
        return default_controller_config().replace(**values)
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from exc


def save_controller_config(
    config: ControllerConfig, path: str | Path, extra: dict[str, Any] | None = None
) -> Path:
    """Write a config as JSON; ``extra`` (e.g. tuning provenance) goes beside it."""
    p = Path(path)
    payload: dict[str, Any] = {"controller": config.to_dict()}
    if extra:
        payload.update(extra)
    p.write_text(json.dumps(payload, indent=1) + "\n", encoding="utf-8")
    return p
