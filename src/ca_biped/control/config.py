"""The walking controller's parameters: one frozen, validated config, stored as JSON.

The tuned defaults ship as ``ca_biped/data/controller_default.json`` (written by
``ca-biped tune``, :mod:`ca_biped.cli.tune`); :func:`load_controller_config` with no
argument reads them.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from ca_biped.control.reference import SPEED_CLASSES
from ca_biped.exceptions import ConfigError

__all__ = [
    "DEFAULT_CONFIG_FILE",
    "ControllerConfig",
    "load_controller_config",
    "save_controller_config",
]

DEFAULT_CONFIG_FILE = "controller_default.json"

# Fields that may be None (meaning: use the related field's value).
_OPTIONAL = ("kp_loading_knee", "kd_loading_knee", "kp_pushoff_ankle", "kd_pushoff_ankle")
# Fields that must be > 0, and fields that must be >= 0; all other floats just finite.
_POSITIVE = ("period_s", "target_speed_mps")
_NON_NEGATIVE = (
    "kp_trunk",
    "kd_trunk",
    "kp_stance_knee",
    "kd_stance_knee",
    "kp_stance_ankle",
    "kd_stance_ankle",
    "kp_loading_knee",
    "kd_loading_knee",
    "kp_pushoff_ankle",
    "kd_pushoff_ankle",
    "kp_swing_hip",
    "kd_swing_hip",
    "kp_swing_knee",
    "kd_swing_knee",
    "kp_swing_ankle",
    "kd_swing_ankle",
    "heel_strike_min_cycle",
)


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
        c = self.control_period_steps
        if isinstance(c, bool) or not isinstance(c, int) or not 1 <= c <= 50:
            raise ConfigError(f"control_period_steps must be an integer 1..50, got {c!r}")
        n = self.toe_off_ticks
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 25:
            raise ConfigError(f"toe_off_ticks must be an integer 1..25, got {n!r}")
        for f in dataclasses.fields(self):
            if f.name in (
                "speed_class",
                "control_period_steps",
                "toe_off_ticks",
                "initial_speed_mps",
            ):
                continue
            if f.name in _OPTIONAL and getattr(self, f.name) is None:
                continue
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"{f.name} must be a finite number, got {v!r}")
            if f.name in _POSITIVE and v <= 0:
                raise ConfigError(f"{f.name} must be > 0, got {v!r}")
            if f.name in _NON_NEGATIVE and v < 0:
                raise ConfigError(f"{f.name} must be >= 0, got {v!r}")
        if not 0.5 <= self.heel_strike_min_cycle < 1.0:
            raise ConfigError(
                f"heel_strike_min_cycle must be in [0.5, 1), got {self.heel_strike_min_cycle!r}"
            )
        v0 = self.initial_speed_mps
        if v0 is not None and (
            isinstance(v0, bool) or not isinstance(v0, (int, float)) or not math.isfinite(v0)
        ):
            raise ConfigError(f"initial_speed_mps must be a finite number or None, got {v0!r}")
        if abs(self.trunk_pitch_rad) > 0.5:
            raise ConfigError(
                f"trunk_pitch_rad must be within +-0.5 rad, got {self.trunk_pitch_rad!r}"
            )
        if self.period_s > 5.0:
            raise ConfigError(f"period_s must be <= 5 s, got {self.period_s!r}")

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
    def from_dict(cls, values: dict[str, Any]) -> ControllerConfig:
        """Build from a mapping; unknown keys raise ConfigError listing the valid ones."""
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise ConfigError(f"unknown controller config fields {unknown}; valid: {names}")
        return cls(**values)

    def replace(self, **changes: Any) -> ControllerConfig:
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)


def load_controller_config(path: str | Path | None = None) -> ControllerConfig:
    """Read a config JSON file; the shipped tuned default when ``path`` is None.

    Raises:
        ConfigError: The file is missing, not JSON, or has invalid fields (named).
    """
    if path is None:
        text = (resources.files("ca_biped") / "data" / DEFAULT_CONFIG_FILE).read_text("utf-8")
        where = f"<package>/data/{DEFAULT_CONFIG_FILE}"
    else:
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
        where = str(p)
    try:
        values = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{where} is not valid JSON: {exc}") from exc
    if (
        isinstance(values, dict)
        and "controller" in values
        and isinstance(values["controller"], dict)
    ):
        values = values["controller"]  # a tuning output file: {"controller": {...}, ...}
    if not isinstance(values, dict):
        raise ConfigError(f"{where} must hold a JSON object of config fields")
    try:
        return ControllerConfig.from_dict(values)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from exc
    except TypeError as exc:
        raise ConfigError(f"{where}: {exc}") from exc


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
