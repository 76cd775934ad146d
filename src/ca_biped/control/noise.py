"""What a seed draws: the initial-state perturbation and the optional sensor and motor noise.

A rollout's ``--seed`` seeds ``np.random.default_rng(seed)``, which the controller's
``reset`` receives. :class:`Perturbation` says how large the random parts are, each as a
scale of the nominal sizes below (0 turns a part off, 1 is the nominal size). Both are off
by default (see "Why off by default" below); ``ca-biped rollout --init-noise 1`` and
``--noise 1`` turn them on.

* **Initial state** (``initial_scale``): each joint angle and rate, the trunk pitch and the
  forward speed of the start are offset by independent draws, uniform in +- the nominal
  size times the scale. The walker is still put down resting on its lowest foot point.
  Nominal sizes: joint angles +-0.57 deg (0.01 rad), joint rates +-0.1 rad/s, trunk pitch
  +-0.57 deg (0.01 rad; the trunk leans, the thighs keep their angle to the world), forward
  speed +-0.05 m/s. The joint offsets are a tenth of the smallest between-subject standard
  deviation of the shipped normative curves (Schwartz et al. 2008, ``Free`` speed: hip
  5.4-6.8 deg, knee 5.5-8.7 deg, ankle 3.7-9.5 deg), so the start is a different but
  plausible moment of the same gait.
* **Noise** (``noise_scale``): at every control tick, Gaussian noise with
  the nominal standard deviations times the scale on what the controller measures of the
  trunk (an IMU: pitch 0.29 deg = 0.005 rad, pitch rate 0.02 rad/s, forward velocity
  0.02 m/s) and on each motor's torque (2 N*m, about 1 % of the motors' 200-250 N*m
  range). The joint encoders are taken as exact: the servo's PD runs inside the motor
  model (MuJoCo's affine actuator bias), as on a real servo drive.

Why off by default: the tuned walker's start is not yet robust to them. On flat ground
50 of 50 seeds walk 8 s at ``initial_scale`` 1, but on slopes drawn uniformly from -8 to
+8 deg (seeds 1000-1059, 10 s each) 8 of 60 fell at scale 1, 6 at 0.5 and 3 at 0.25 (two
of those within the first 3 s), against 3 of 60 unperturbed (all after 7 s); the extra
falls are all downhill and within the first 3 s. Robustness to
these perturbations is the gauntlet's business (issue 16); until then a seed only changes
a walk when a perturbation is asked for.

Draw order is fixed (all initial offsets at reset, in the order listed; then, per tick,
the IMU triple and the six torques), so the same seed gives the same bytes, and a scale of
0 gives exactly the unperturbed values (each draw is multiplied by 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

from ca_biped.exceptions import ConfigError

__all__ = [
    "INITIAL_JOINT_ANGLE_RAD",
    "INITIAL_JOINT_RATE_RADPS",
    "INITIAL_SPEED_MPS",
    "INITIAL_TRUNK_PITCH_RAD",
    "MAX_SCALE",
    "NOISE_PITCH_RAD",
    "NOISE_PITCH_RATE_RADPS",
    "NOISE_SPEED_MPS",
    "NOISE_TORQUE_NM",
    "Perturbation",
    "check_scale",
]

#: Half-widths of the uniform initial offsets at scale 1.
INITIAL_JOINT_ANGLE_RAD: Final = 0.01
INITIAL_JOINT_RATE_RADPS: Final = 0.1
INITIAL_TRUNK_PITCH_RAD: Final = 0.01
INITIAL_SPEED_MPS: Final = 0.05
#: Standard deviations of the per-tick noise at scale 1.
NOISE_PITCH_RAD: Final = 0.005
NOISE_PITCH_RATE_RADPS: Final = 0.02
NOISE_SPEED_MPS: Final = 0.02
NOISE_TORQUE_NM: Final = 2.0
#: Largest scale accepted (10 x nominal is far beyond what the walker survives).
MAX_SCALE: Final = 10.0


def check_scale(name: str, value: object) -> float:
    """``value`` as a float scale in [0, MAX_SCALE]; a ConfigError naming ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name} must be a number, got {value!r}; valid: 0 to {MAX_SCALE:g}")
    if not (math.isfinite(value) and 0.0 <= value <= MAX_SCALE):
        raise ConfigError(
            f"{name} = {value!r} is out of range; valid: 0 (off) to {MAX_SCALE:g} "
            "(times the nominal sizes)"
        )
    return float(value)


@dataclass(frozen=True)
class Perturbation:
    """Sizes of what the seed draws, as multiples of this module's nominal sizes.

    Attributes:
        initial_scale: Scale of the initial-state offsets, 0 to :data:`MAX_SCALE`
            (default 0: the start is exactly the reference state).
        noise_scale: Scale of the per-tick IMU and motor-torque noise, 0 to
            :data:`MAX_SCALE` (default 0: no noise).
    """

    initial_scale: float = 0.0
    noise_scale: float = 0.0

    def __post_init__(self) -> None:
        check_scale("initial_scale", self.initial_scale)
        check_scale("noise_scale", self.noise_scale)

    @property
    def noisy(self) -> bool:
        """Whether the controller draws noise at every tick."""
        return self.noise_scale > 0.0

    def to_dict(self) -> dict[str, float]:
        """Plain-JSON form, with the nominal sizes it scales (for log metadata)."""
        return {
            "initial_scale": self.initial_scale,
            "noise_scale": self.noise_scale,
            "initial_joint_angle_rad": INITIAL_JOINT_ANGLE_RAD,
            "initial_joint_rate_radps": INITIAL_JOINT_RATE_RADPS,
            "initial_trunk_pitch_rad": INITIAL_TRUNK_PITCH_RAD,
            "initial_speed_mps": INITIAL_SPEED_MPS,
            "noise_pitch_rad": NOISE_PITCH_RAD,
            "noise_pitch_rate_radps": NOISE_PITCH_RATE_RADPS,
            "noise_speed_mps": NOISE_SPEED_MPS,
            "noise_torque_nm": NOISE_TORQUE_NM,
        }
