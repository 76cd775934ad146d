"""Names, file locations and anthropometric constants, in one place.

Anthropometry: Winter, D. A. (2009), *Biomechanics and Motor Control of Human Movement*,
4th ed., Table 4.1 (segment lengths as fractions of body height, masses as fractions of
body mass). The model file ``models/biped.xml`` is built from these numbers; the tests
check the compiled model against them.
"""

from __future__ import annotations

from typing import Final

# Subject.
BODY_HEIGHT_M: Final = 1.75  # m
BODY_MASS_KG: Final = 70.0  # kg
GRAVITY_MPS2: Final = 9.81  # m/s^2

# Winter (2009) Table 4.1: segment length / body height.
LENGTH_FRACTIONS: Final[dict[str, float]] = {
    "thigh": 0.245,
    "shank": 0.246,
    "foot": 0.152,
    "ankle_height": 0.039,
}
# Winter (2009) Table 4.1: segment mass / body mass (HAT = head, arms and trunk).
MASS_FRACTIONS: Final[dict[str, float]] = {
    "hat": 0.678,
    "thigh": 0.100,
    "shank": 0.0465,
    "foot": 0.0145,
}

# Leg and joint naming. Joint order is the order of the actuated qpos entries.
LEGS: Final = ("left", "right")
JOINT_KINDS: Final = ("hip", "knee", "ankle")
JOINT_NAMES: Final = (
    "left_hip",
    "left_knee",
    "left_ankle",
    "right_hip",
    "right_knee",
    "right_ankle",
)
BASE_JOINT_NAMES: Final = ("root_x", "root_z", "root_pitch")
ACTUATOR_NAMES: Final = tuple(f"{j}_motor" for j in JOINT_NAMES)
TRUNK_BODY: Final = "trunk"
FOOT_BODIES: Final = ("left_foot", "right_foot")
SEGMENT_BODIES: Final[dict[str, tuple[str, str]]] = {
    "thigh": ("left_thigh", "right_thigh"),
    "shank": ("left_shank", "right_shank"),
    "foot": ("left_foot", "right_foot"),
}
FOOT_FORCE_SENSORS: Final = ("left_foot_grf", "right_foot_grf")
FLOOR_GEOM: Final = "floor"
HEEL_GEOMS: Final = ("left_heel", "right_heel")
TOE_GEOMS: Final = ("left_toe", "right_toe")
SOLE_SITES: Final = ("left_sole", "right_sole")
STAND_KEYFRAME: Final = "stand"

# Foot-contact detection threshold on the vertical ground-reaction force [N]:
# 2 % of body weight, well above solver noise and below any loaded stance.
CONTACT_THRESHOLD_N: Final = 0.02 * BODY_MASS_KG * GRAVITY_MPS2

# Fall criteria, shared by every loop that drives the walker: hips lower than this above
# the floor (along the vertical) [m], or the trunk pitched beyond this [rad].
FALL_HIP_HEIGHT_M: Final = 0.55
FALL_PITCH_RAD: Final = 1.0

# Slope limits for a terrain variant [deg]; beyond these the planar model's friction
# (mu = 0.9, about 42 deg) and joint ranges make the question meaningless.
MAX_ABS_SLOPE_DEG: Final = 20.0
# Largest push accepted on the trunk [N] and its longest duration [s].
MAX_ABS_PUSH_N: Final = 5000.0
MAX_PUSH_DURATION_S: Final = 10.0
# Longest rollout accepted [s]: a simulated day (about half an hour of computing at the
# default rollout's real-time factor); anything longer is a typo, not an experiment.
MAX_ROLLOUT_DURATION_S: Final = 86_400.0
