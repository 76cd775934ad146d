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
    "DISPLAY_TOPICS",
    "LOG_FORMAT_VERSION",
    "MESSAGE_ENCODINGS",
    "PROFILE",
    "READABLE_FORMAT_VERSIONS",
    "SCHEMA_ENCODINGS",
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
#: Version of the log layout (channels, encodings, fields, metadata keys); bump on
#: incompatible change. 1: every channel JSON, the state topics at every sample. 2:
#: ``/robot_state``, ``/tf`` and ``/joint_states`` in protobuf, the last two at the display
#: rate.
LOG_FORMAT_VERSION: Final = 2
#: The versions :mod:`ca_biped.logs.reader` reads.
READABLE_FORMAT_VERSIONS: Final = (1, 2)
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
#: Topic -> message encoding of its channel. The state channels, written at every sample or
#: display sample, are protobuf (:mod:`ca_biped.logs.protobuf`: cheap to write and read,
#: float64 exact); the rest, written a few times per second at most, JSON.
MESSAGE_ENCODINGS: Final[dict[str, str]] = {
    TOPIC_TF: "protobuf",
    TOPIC_SCENE: "json",
    TOPIC_JOINT_STATES: "protobuf",
    TOPIC_ROBOT_STATE: "protobuf",
    TOPIC_PHASE: "json",
    TOPIC_TRANSITIONS: "json",
}
#: Message encoding -> encoding of its schema records (MCAP's well-known names).
SCHEMA_ENCODINGS: Final[dict[str, str]] = {"json": "jsonschema", "protobuf": "protobuf"}
#: Viewing-only topics, published on every ``display_interval_samples``-th state sample.
DISPLAY_TOPICS: Final = (TOPIC_TF, TOPIC_JOINT_STATES)


def active_path_for(path: str | Path) -> Path:
    """The in-progress name of a log: ``NAME.mcap`` -> ``NAME.mcap.active``."""
    p = Path(path)
    return p.with_name(p.name + ACTIVE_SUFFIX)
