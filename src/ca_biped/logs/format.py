"""The rollout-log format: the names a writer and a reader of a log must agree on.

The profile, the format version, the topics and their schema names, and the in-progress
suffix live here, apart from :mod:`ca_biped.logs.writer` (which needs the simulator), so that
:mod:`ca_biped.logs.reader` and anything that only reads logs never imports MuJoCo.
"""

from __future__ import annotations

from pathlib import Path
from typing import Final

__all__ = [
    "ACTIVE_SUFFIX",
    "LOG_FORMAT_VERSION",
    "PROFILE",
    "TOPICS",
    "TOPIC_JOINT_STATES",
    "TOPIC_PHASE",
    "TOPIC_ROBOT_STATE",
    "TOPIC_SCENE",
    "TOPIC_TF",
    "TOPIC_TRANSITIONS",
    "active_path_for",
]

#: MCAP header profile that marks a ca-biped rollout log.
PROFILE: Final = "ca-biped"
#: Version of the log layout (channels, fields, metadata keys); bump on incompatible change.
LOG_FORMAT_VERSION: Final = 1
#: Suffix of a log that is still being written (or was never finished).
ACTIVE_SUFFIX: Final = ".active"

TOPIC_TF: Final = "/tf"
TOPIC_SCENE: Final = "/scene"
TOPIC_JOINT_STATES: Final = "/joint_states"
TOPIC_ROBOT_STATE: Final = "/robot_state"
TOPIC_PHASE: Final = "/ca/phase"
TOPIC_TRANSITIONS: Final = "/ca/transitions"
#: Topic -> schema name, in registration order.
TOPICS: Final[dict[str, str]] = {
    TOPIC_TF: "foxglove.FrameTransforms",
    TOPIC_SCENE: "foxglove.SceneUpdate",
    TOPIC_JOINT_STATES: "foxglove.JointStates",
    TOPIC_ROBOT_STATE: "ca_biped.RobotState",
    TOPIC_PHASE: "ca_biped.GaitPhase",
    TOPIC_TRANSITIONS: "ca_biped.Transition",
}


def active_path_for(path: str | Path) -> Path:
    """The in-progress name of a log: ``NAME.mcap`` -> ``NAME.mcap.active``."""
    p = Path(path)
    return p.with_name(p.name + ACTIVE_SUFFIX)
