"""Tests of the MCAP writer (ca_biped.logs.writer) and the schemas (ca_biped.logs.schemas).

The file structure is checked with the ``mcap`` package's own reader, independently of
ca_biped's loader; every JSON message is validated against its JSON Schema with the tiny
validator below (types, required fields, bounds, enums/consts, patterns, array lengths),
and every protobuf message is parsed by Google's ``protobuf`` package from the descriptor
set stored in the file (as Foxglove does), with no byte left unknown.
"""

from __future__ import annotations

import io
import itertools
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import orjson
import pytest
from mcap.reader import make_reader
from support.fake_ca import SUB_PHASES, FakeCA, FakeTransition
from support.proto import message_class, to_plain, unknown_field_count

from ca_biped.control.interface import PoseHoldController
from ca_biped.exceptions import ConfigError
from ca_biped.logs import protobuf as P
from ca_biped.logs import schemas as S
from ca_biped.logs.format import DISPLAY_TOPICS, MESSAGE_ENCODINGS, SCHEMA_ENCODINGS
from ca_biped.logs.writer import (
    PROFILE,
    TOPICS,
    RolloutLogWriter,
    active_path_for,
    encode_metadata,
)
from ca_biped.run.rollout import RolloutOptions, run_rollout
from ca_biped.sim.model import default_model_path, model_sha256
from ca_biped.sim.simulation import Simulation

NS_PER_STEP = 1_000_000

# ----------------------------------------------------------------------------- validator

_JSON_TYPES = {
    "object": dict,
    "array": list,
    "string": str,
    "boolean": bool,
    "null": type(None),
}


def _is_type(value: Any, name: str) -> bool:
    if name == "integer":
        return isinstance(value, int) and not isinstance(value, bool)
    if name == "number":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    return isinstance(value, _JSON_TYPES[name])


def validate(value: Any, schema: dict[str, Any], path: str = "$") -> list[str]:
    """Errors of ``value`` against a JSON Schema subset (what our schemas use)."""
    errors: list[str] = []
    if "oneOf" in schema:
        matches = [s for s in schema["oneOf"] if not validate(value, s, path)]
        if len(matches) != 1:
            errors.append(f"{path}: {value!r} matches {len(matches)} of the oneOf options")
        return errors
    if "const" in schema and value != schema["const"]:
        errors.append(f"{path}: {value!r} != const {schema['const']!r}")
    types = schema.get("type")
    if types is not None:
        names = [types] if isinstance(types, str) else types
        if not any(_is_type(value, n) for n in names):
            return [f"{path}: {value!r} is not of type {names}"]
    if "enum" in schema and value not in schema["enum"]:
        errors.append(f"{path}: {value!r} not in {schema['enum']}")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if not math.isfinite(value):
            errors.append(f"{path}: non-finite number")
        if "minimum" in schema and value < schema["minimum"]:
            errors.append(f"{path}: {value} < minimum {schema['minimum']}")
        if "maximum" in schema and value > schema["maximum"]:
            errors.append(f"{path}: {value} > maximum {schema['maximum']}")
    if isinstance(value, str) and "pattern" in schema and not re.search(schema["pattern"], value):
        errors.append(f"{path}: {value!r} does not match {schema['pattern']}")
    if isinstance(value, dict):
        for key in schema.get("required", []):
            if key not in value:
                errors.append(f"{path}: missing required field {key!r}")
        props = schema.get("properties", {})
        for key, item in value.items():
            if key in props:
                errors += validate(item, props[key], f"{path}.{key}")
            elif schema.get("additionalProperties") is False:
                errors.append(f"{path}: unexpected field {key!r}")
    if isinstance(value, list):
        if "minItems" in schema and len(value) < schema["minItems"]:
            errors.append(f"{path}: fewer than {schema['minItems']} items")
        if "maxItems" in schema and len(value) > schema["maxItems"]:
            errors.append(f"{path}: more than {schema['maxItems']} items")
        for i, item in enumerate(value):
            errors += validate(item, schema.get("items", {}), f"{path}[{i}]")
    return errors


def test_the_validator_catches_errors() -> None:
    schema = S.SCHEMAS["ca_biped.GaitPhase"]
    leg = {
        "code": 1,
        "bits": "0001",
        "sub_phase": "LR",
        "predicted_code": 2,
        "predicted_bits": "0010",
        "phase_fraction": 0.5,
        "cycle_fraction": 0.05,
    }
    good = {"timestamp": {"sec": 1, "nsec": 2}, "left": leg, "right": dict(leg, code=9)}
    assert validate(good, schema) == []
    bad = orjson.loads(orjson.dumps(good))
    del bad["right"]["cycle_fraction"]
    bad["timestamp"]["nsec"] = 1_000_000_000
    bad["left"]["bits"] = "12"
    errors = validate(bad, schema)
    assert len(errors) == 3, errors


# ----------------------------------------------------------------------------- helpers


def _rollout(path: Path, controller: Any = None, **kwargs: Any) -> Path:
    options = RolloutOptions(duration_s=kwargs.pop("duration_s", 1.5), log_path=path, **kwargs)
    run_rollout(options, controller)
    return path


@pytest.fixture(scope="module")
def ca_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _rollout(tmp_path_factory.mktemp("ca") / "ca.mcap", FakeCA(), duration_s=2.5)


def _messages(path: Path) -> dict[str, list[tuple[Any, Any]]]:
    """Every message of every topic in file order, decoded by its channel's encoding: JSON
    by orjson, protobuf by Google's package (from the schema in the file) to plain dicts."""
    out: dict[str, list[tuple[Any, Any]]] = {t: [] for t in TOPICS}
    classes: dict[int, Any] = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            if channel.message_encoding == "json":
                payload = orjson.loads(message.data)
            else:
                assert channel.message_encoding == "protobuf" and schema is not None
                if schema.id not in classes:
                    classes[schema.id] = message_class(schema.name, schema.data)
                parsed = classes[schema.id].FromString(message.data)
                assert unknown_field_count(parsed) == 0, channel.topic
                payload = to_plain(parsed)
            out[channel.topic].append((message, payload))
    return out


# ----------------------------------------------------------------------------- schemas


def test_schema_names_are_foxglove_and_project_names() -> None:
    assert set(S.SCHEMAS) == {"foxglove.SceneUpdate", "ca_biped.GaitPhase", "ca_biped.Transition"}
    assert TOPICS == {
        "/tf": "foxglove.FrameTransforms",
        "/scene": "foxglove.SceneUpdate",
        "/joint_states": "foxglove.JointStates",
        "/robot_state": "ca_biped.RobotState",
        "/ca/phase": "ca_biped.GaitPhase",
        "/ca/transitions": "ca_biped.Transition",
    }
    # The state channels (every sample or display sample) are protobuf, the rest JSON.
    protobuf = {t for t, e in MESSAGE_ENCODINGS.items() if e == "protobuf"}
    assert protobuf == {"/tf", "/joint_states", "/robot_state"}
    assert {TOPICS[t] for t in protobuf} <= set(P.MESSAGES)
    assert {TOPICS[t] for t in set(TOPICS) - protobuf} == set(S.SCHEMAS)
    assert set(DISPLAY_TOPICS) == {"/tf", "/joint_states"}


def _walk(schema: dict[str, Any]) -> list[dict[str, Any]]:
    out = [schema]
    for sub in schema.get("properties", {}).values():
        out += _walk(sub)
    if "items" in schema:
        out += _walk(schema["items"])
    return out


@pytest.mark.parametrize("name", sorted(S.SCHEMAS))
def test_schemas_are_well_formed(name: str) -> None:
    for node in _walk(S.SCHEMAS[name]):
        if node.get("type") == "object":
            assert set(node["required"]) <= set(node["properties"]), node.get("title")
    assert orjson.loads(S.schema_bytes(name)) == S.SCHEMAS[name]


def test_foxglove_field_names() -> None:
    # (The protobuf Foxglove types are checked in tests/test_log_protobuf.py.)
    entity = S.SCENE_UPDATE["properties"]["entities"]["items"]["properties"]
    for field in (
        "frame_id",
        "id",
        "lifetime",
        "frame_locked",
        "cubes",
        "spheres",
        "cylinders",
        "arrows",
        "metadata",
    ):
        assert field in entity
    cylinder = entity["cylinders"]["items"]["properties"]
    assert {"pose", "size", "bottom_scale", "top_scale", "color"} == set(cylinder)
    # Enums are encoded as integers, bytes as base64 strings.
    deletion = S.SCENE_UPDATE["properties"]["deletions"]["items"]["properties"]["type"]
    assert [o["const"] for o in deletion["oneOf"]] == [0, 1]
    data = entity["models"]["items"]["properties"]["data"]
    assert data == {
        "type": "string",
        "contentEncoding": "base64",
        "description": data["description"],
    }
    time_schema = entity["timestamp"]
    assert time_schema["required"] == ["sec", "nsec"]


def test_unknown_schema_name() -> None:
    with pytest.raises(KeyError, match="known"):
        S.schema_bytes("foxglove.Nope")


# ----------------------------------------------------------------------------- structure


def test_file_structure_through_the_mcap_reader(tmp_path: Path) -> None:
    path = _rollout(tmp_path / "s.mcap", PoseHoldController(), duration_s=2.5)
    with open(path, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        assert summary is not None
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = {a.name: a for a in reader.iter_attachments()}
    assert header.profile == PROFILE
    assert "ca-biped/" in header.library
    assert not re.search(r"\d{4}-\d\d-\d\d|\d\d:\d\d", header.library)  # no timestamps
    assert {s.name for s in summary.schemas.values()} == set(TOPICS.values())
    channels = {c.topic: c for c in summary.channels.values()}
    assert set(channels) == set(TOPICS)
    for topic, channel in channels.items():
        schema = summary.schemas[channel.schema_id]
        assert channel.message_encoding == MESSAGE_ENCODINGS[topic]
        assert schema.encoding == SCHEMA_ENCODINGS[channel.message_encoding]
        assert schema.name == TOPICS[topic]
        if schema.encoding == "protobuf":
            assert schema.data == P.file_descriptor_set(schema.name)
        else:
            assert orjson.loads(schema.data) == S.SCHEMAS[schema.name]
    # 2.5 s at 250 Hz control, every 3rd tick: ticks 0, 3, ..., 624 -> 209 samples; the
    # display topics (50 Hz requested: every 2nd sample) with samples 0, 2, ..., 208.
    stats = summary.statistics
    counts = {
        channels_topic: stats.channel_message_counts.get(c.id, 0)
        for channels_topic, c in channels.items()
    }
    n_samples = len(range(0, 625, 3))
    assert counts["/robot_state"] == n_samples
    assert counts["/tf"] == counts["/joint_states"] == len(range(0, n_samples, 2))
    assert counts["/scene"] == 2  # at 0 s and 2 s
    assert counts["/ca/phase"] == counts["/ca/transitions"] == 0  # no CA in PoseHold
    assert stats.message_count == sum(counts.values())
    assert stats.message_start_time == 0
    # Chunks: closed about once per simulated second, each with message indexes.
    assert 3 <= len(summary.chunk_indexes) <= 4
    assert stats.chunk_count == len(summary.chunk_indexes)
    for chunk in summary.chunk_indexes:
        assert chunk.compression == "lz4"
        assert chunk.message_index_offsets
        assert chunk.message_end_time - chunk.message_start_time <= 1_000_000_000
    assert {m.name for m in summary.metadata_indexes} == {"run", "result"}
    assert {a.name for a in summary.attachment_indexes} == {"biped.xml", "controller_config.json"}
    for att in attachments.values():
        assert att.log_time == 0 and att.create_time == 0
    assert attachments["biped.xml"].data == default_model_path().read_bytes()
    assert attachments["biped.xml"].media_type == "application/xml"
    assert orjson.loads(attachments["controller_config.json"].data) == (
        PoseHoldController().config_dict()
    )
    run = {k: orjson.loads(v) for k, v in metadata["run"].items()}
    assert run["model_sha256"] == model_sha256(default_model_path())
    assert run["seed"] == 0 and run["slope_deg"] == 0.0 and run["push"] is None
    assert run["speed_class"] == "Free"
    assert run["joint_order"] == list(Simulation().joint_names)
    assert run["qpos_order"][:3] == ["root_x", "root_z", "root_pitch"]
    assert {"ca_biped", "mujoco", "python", "numpy"} <= set(run["versions"])
    assert run["units"]["angle"] == "rad"
    assert run["log_interval_ticks"] == 3
    assert run["log_rate_hz"] == pytest.approx(250 / 3)
    assert run["display_interval_samples"] == 2
    assert run["display_rate_hz"] == pytest.approx(250 / 3 / 2)
    assert run["log_format"] == 2
    assert run["message_encodings"] == MESSAGE_ENCODINGS
    assert "git_revision" in run
    result = {k: orjson.loads(v) for k, v in metadata["result"].items()}
    assert result["termination"] == "completed"
    assert result["strides"] == 0
    assert result["duration_s"] == pytest.approx(2.5)


def test_every_message_matches_its_schema(tmp_path: Path, ca_log: Path) -> None:
    seen = set()
    for path in (_rollout(tmp_path / "v.mcap", duration_s=2.1, slope_deg=5.0), ca_log):
        # _messages parses the protobuf channels with Google's package (no unknown bytes).
        for topic, items in _messages(path).items():
            if items:
                seen.add(topic)
            if MESSAGE_ENCODINGS[topic] != "json":
                continue
            schema = S.SCHEMAS[TOPICS[topic]]
            for _, payload in items:
                errors = validate(payload, schema)
                assert errors == [], (topic, errors[:5])
    assert seen == set(TOPICS)


def test_protobuf_messages_are_what_googles_serialiser_writes(ca_log: Path) -> None:
    """Every scalar of /robot_state and /joint_states has explicit presence, so Google's
    serialiser must give back the exact bytes (a check of tags, lengths and order)."""
    with open(ca_log, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(
            topics=["/robot_state", "/joint_states"]
        ):
            assert schema is not None
            parsed = message_class(schema.name, schema.data).FromString(message.data)
            assert parsed.SerializeToString() == message.data, channel.topic


def test_times_are_simulation_time_in_integer_ns_and_sequences_count_up(ca_log: Path) -> None:
    for topic, items in _messages(ca_log).items():
        sequences = [m.sequence for m, _ in items]
        assert sequences == list(range(len(items))), topic
        for message, payload in items:
            assert message.log_time == message.publish_time
            assert message.log_time % NS_PER_STEP == 0  # whole physics steps
            stamps = []
            if "timestamp" in payload:
                stamps.append(payload["timestamp"])
            for key in ("transforms", "entities"):
                stamps += [item["timestamp"] for item in payload.get(key, [])]
            for ts in stamps:
                assert ts["sec"] * 1_000_000_000 + ts["nsec"] == message.log_time, topic
            if topic == "/robot_state":
                assert payload["step"] * NS_PER_STEP == message.log_time


def test_identical_runs_give_byte_identical_files(tmp_path: Path) -> None:
    a = _rollout(tmp_path / "a.mcap", FakeCA(), duration_s=1.2, slope_deg=3.0)
    b = _rollout(tmp_path / "b.mcap", FakeCA(), duration_s=1.2, slope_deg=3.0)
    assert a.read_bytes() == b.read_bytes()
    c = _rollout(tmp_path / "c.mcap", FakeCA(), duration_s=1.2, slope_deg=3.0, seed=1)
    assert c.read_bytes() != a.read_bytes()  # the seed is recorded


def test_tf_carries_body_poses_with_foxglove_quaternion_order(tmp_path: Path) -> None:
    poses: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    class Spy(PoseHoldController):
        def update(self, sim: Simulation) -> None:
            super().update(sim)
            poses[sim.step_count] = (sim.data.xpos.copy(), sim.data.xquat.copy())

    path = _rollout(tmp_path / "tf.mcap", Spy(), duration_s=0.5, slope_deg=-4.0)
    sim = Simulation()
    names = [sim.model.body(i).name for i in range(1, sim.model.nbody)]
    items = _messages(path)["/tf"]
    assert items
    for message, payload in items:
        xpos, xquat = poses[message.log_time // NS_PER_STEP]
        transforms = payload["transforms"]
        assert [t["child_frame_id"] for t in transforms] == names
        assert all(t["parent_frame_id"] == "world" for t in transforms)
        for body, t in enumerate(transforms, start=1):
            r, p = t["rotation"], t["translation"]
            # Exact float64 (protobuf), in Foxglove's x, y, z, w fields.
            assert [p["x"], p["y"], p["z"]] == xpos[body].tolist()
            assert [r["w"], r["x"], r["y"], r["z"]] == xquat[body].tolist()


def test_joint_states_name_the_six_joints(tmp_path: Path) -> None:
    """And repeat the state sample they go with."""
    path = _rollout(tmp_path / "js.mcap", duration_s=0.2)
    names = list(Simulation().joint_names)
    messages = _messages(path)
    states = {m.log_time: p for m, p in messages["/robot_state"]}
    assert messages["/joint_states"]
    for message, payload in messages["/joint_states"]:
        assert [j["name"] for j in payload["joints"]] == names
        joints = states[message.log_time]["joints"]  # a display sample is a state sample
        assert [j["position"] for j in payload["joints"]] == joints["position"]
        assert [j["velocity"] for j in payload["joints"]] == joints["velocity"]
        assert [j["effort"] for j in payload["joints"]] == joints["torque"]


@pytest.mark.sim
@pytest.mark.parametrize(
    ("display_rate_hz", "every"),
    [(None, 1), (0.0, 1), (100.0, 1), (50.0, 2), (30.0, 3), (10.0, 8)],
)
def test_the_display_topics_follow_the_display_rate(
    tmp_path: Path, display_rate_hz: float | None, every: int
) -> None:
    """/tf and /joint_states go with every ``every``-th state sample (the first included);
    /robot_state keeps every sample at the log rate (83.3 Hz: every 3rd 4 ms tick)."""
    path = _rollout(tmp_path / "d.mcap", duration_s=1.0, display_rate_hz=display_rate_hz)
    messages = _messages(path)
    state_times = [m.log_time for m, _ in messages["/robot_state"]]
    assert len(state_times) == len(range(0, 250, 3))
    for topic in DISPLAY_TOPICS:
        assert [m.log_time for m, _ in messages[topic]] == state_times[::every], topic
    with open(path, "rb") as f:
        run = {
            k: orjson.loads(v)
            for m in make_reader(f).iter_metadata()
            for k, v in m.metadata.items()
            if m.name == "run"
        }
    assert run["display_interval_samples"] == every
    assert run["display_rate_hz"] == pytest.approx(250 / 3 / every)
    assert run["config"]["display_rate_hz"] == (display_rate_hz or None)


def test_the_display_interval_is_the_nearest_whole_number_of_samples() -> None:
    default = RolloutOptions()
    assert default.display_rate_hz == 50.0
    assert default.display_interval_samples(250 / 3) == 2  # 83.3 / 50 = 1.67 -> 41.7 Hz
    assert default.display_interval_samples(250.0) == 5  # full rate -> 50 Hz
    assert default.display_interval_samples(20.0) == 1  # never slower than the log rate
    assert RolloutOptions(display_rate_hz=30.0).display_interval_samples(250 / 3) == 3
    assert RolloutOptions(display_rate_hz=None).display_interval_samples(250.0) == 1
    for bad in (-1.0, math.nan, math.inf, "fast"):
        with pytest.raises(ConfigError, match="display_rate_hz"):
            RolloutOptions(display_rate_hz=bad)  # type: ignore[arg-type]


@pytest.mark.sim
def test_a_simulated_minute_at_the_default_rates_stays_small(tmp_path: Path) -> None:
    """Log format 1 (all JSON, everything at 83 Hz) took 4.3 MB per simulated minute; the
    target is 5 MB. Extrapolated from 10 s (the fixed part, metadata and the model XML,
    counts six times, so this overestimates)."""
    path = _rollout(tmp_path / "m.mcap", duration_s=10.0)
    mb_per_minute = path.stat().st_size / 1e6 * 6
    assert mb_per_minute <= 4.0


def test_the_writer_checks_the_display_interval(tmp_path: Path) -> None:
    sim = Simulation()
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="display_interval_samples"):
            RolloutLogWriter(tmp_path / "x.mcap", sim, display_interval_samples=bad)  # type: ignore[arg-type]
    assert list(tmp_path.iterdir()) == []


def test_scene_draws_every_geom_and_a_tilted_floor(tmp_path: Path) -> None:
    slope = 8.0
    path = _rollout(tmp_path / "scene.mcap", duration_s=0.1, slope_deg=slope)
    (_, scene), *_ = _messages(path)["/scene"]
    entities = {e["id"]: e for e in scene["entities"]}
    floor = entities["floor"]
    assert floor["frame_id"] == "world" and not floor["frame_locked"]
    (slab,) = floor["cubes"]
    q = slab["pose"]["orientation"]
    # A rotation about y by -slope (uphill ahead): q = (0, sin(-a/2), 0, cos(-a/2)).
    assert q["x"] == pytest.approx(0.0, abs=1e-12) and q["z"] == pytest.approx(0.0, abs=1e-12)
    assert 2 * math.atan2(q["y"], q["w"]) == pytest.approx(-math.radians(slope))
    # The slab's top face is the floor plane: its centre is half a thickness below it.
    pos = slab["pose"]["position"]
    normal = (-math.sin(math.radians(slope)), math.cos(math.radians(slope)))
    height = normal[0] * pos["x"] + normal[1] * pos["z"]
    assert height == pytest.approx(-slab["size"]["z"] / 2)
    trunk = entities["trunk"]
    assert trunk["frame_id"] == "trunk" and trunk["frame_locked"]
    # trunk: pelvis and torso capsules (cylinder + 2 spheres each) and the head sphere.
    assert len(trunk["cylinders"]) == 2 and len(trunk["spheres"]) == 5
    foot = entities["left_foot"]
    assert len(foot["cubes"]) == 1 and len(foot["spheres"]) == 2  # box, heel and toe
    cube = foot["cubes"][0]["size"]
    assert (cube["x"], cube["y"], cube["z"]) == pytest.approx((0.266, 0.09, 0.04))
    thigh_cyl = entities["left_thigh"]["cylinders"][0]
    assert thigh_cyl["size"]["z"] == pytest.approx(0.42875)  # capsule length
    assert thigh_cyl["pose"]["position"]["z"] == pytest.approx(-0.42875 / 2)


def test_phase_messages_on_every_code_change_and_transitions(ca_log: Path) -> None:
    messages = _messages(ca_log)
    phases = [p for _, p in messages["/ca/phase"]]
    transitions = [p for _, p in messages["/ca/transitions"]]
    # Codes change every 25 ticks (0.1 s): at ticks 25, 50, ... of 625, plus the first tick.
    assert len(transitions) == 24
    assert len(phases) == 1 + len(transitions)
    codes = [p["left"]["code"] for p in phases]
    assert all(a != b for a, b in itertools.pairwise(codes))
    for p in phases:
        for side in ("left", "right"):
            leg = p[side]
            assert leg["bits"] == format(leg["code"], "04b")
            assert leg["predicted_bits"] == format(leg["predicted_code"], "04b")
        assert p["left"]["sub_phase"] == SUB_PHASES[p["left"]["code"]]
    first = transitions[0]
    assert first["leg"] == "left"  # the IntEnum leg is written by name
    assert first["cause"] == "clock"
    assert first["from_code"] == 0 and first["to_code"] == 1
    assert first["time_s"] == pytest.approx(0.1)
    nulls = [t for t in transitions if t["predicted_code"] is None]
    assert nulls and all(t["mismatch"] and t["note"] == "no prediction" for t in nulls)
    # Phase messages are timed with their transitions.
    phase_times = {m.log_time for m, _ in messages["/ca/phase"]}
    assert {m.log_time for m, _ in messages["/ca/transitions"]} <= phase_times


# ----------------------------------------------------------------------------- file safety


def test_active_file_until_finish(tmp_path: Path) -> None:
    path = tmp_path / "w.mcap"
    sim = Simulation()
    with RolloutLogWriter(path, sim) as writer:
        writer.start({"note": "test"})
        writer.log_state(sim, PoseHoldController().telemetry())
        writer.flush()
        assert writer.active_path == active_path_for(path) == tmp_path / "w.mcap.active"
        assert writer.active_path.exists() and not path.exists()
        size = writer.finish({"termination": "completed"})
    assert path.exists() and not active_path_for(path).exists()
    assert size == path.stat().st_size
    with open(path, "rb") as f:
        assert make_reader(f).get_summary() is not None


def test_abort_and_exceptions_remove_the_partial_file(tmp_path: Path) -> None:
    sim = Simulation()
    writer = RolloutLogWriter(tmp_path / "a.mcap", sim)
    writer.start({})
    writer.abort()
    writer.abort()  # idempotent
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(KeyError), RolloutLogWriter(tmp_path / "b.mcap", sim) as w:
        w.start({})
        raise KeyError("boom")
    assert list(tmp_path.iterdir()) == []


def test_leaving_without_finish_keeps_the_active_file_for_salvage(tmp_path: Path) -> None:
    sim = Simulation()
    with RolloutLogWriter(tmp_path / "u.mcap", sim) as w:
        w.start({})
        w.log_state(sim, PoseHoldController().telemetry())
    assert [p.name for p in tmp_path.iterdir()] == ["u.mcap.active"]


def test_existing_files_are_never_overwritten_without_permission(tmp_path: Path) -> None:
    sim = Simulation()
    path = tmp_path / "x.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(FileExistsError, match="exists"):
        RolloutLogWriter(path, sim)
    assert path.read_bytes() == b"precious"
    path.unlink()
    stale = active_path_for(path)
    stale.write_bytes(b"partial")
    with pytest.raises(FileExistsError, match="partial"):
        RolloutLogWriter(tmp_path / "x.mcap", sim, overwrite=False)
    with RolloutLogWriter(path, sim, overwrite=True) as w:
        w.start({})
        w.finish({})
    assert path.read_bytes()[:8] == b"\x89MCAP0\r\n"
    assert not stale.exists()


def test_unwritable_directory_is_an_os_error_and_leaves_nothing(tmp_path: Path) -> None:
    not_a_dir = tmp_path / "file"
    not_a_dir.write_text("x")
    with pytest.raises(OSError):
        RolloutLogWriter(not_a_dir / "x.mcap", Simulation())
    with pytest.raises(OSError):
        RolloutLogWriter(tmp_path / "missing" / "x.mcap", Simulation())
    assert [p.name for p in tmp_path.iterdir()] == ["file"]


def test_writer_checks_its_arguments_and_state(tmp_path: Path) -> None:
    sim = Simulation()
    with pytest.raises(ValueError, match="flush_interval_s"):
        RolloutLogWriter(tmp_path / "a.mcap", sim, flush_interval_s=0.0)
    w = RolloutLogWriter(tmp_path / "b.mcap", sim)
    with pytest.raises(RuntimeError, match="needs it started"):
        w.log_scene(0)
    w.start({})
    with pytest.raises(ValueError, match="different Simulation"):
        w.log_state(Simulation(), PoseHoldController().telemetry())
    with pytest.raises(ValueError, match="leg"):
        w.log_transitions(0, [FakeTransition(0.0, 7, 0, 1, "clock", 1, False, None)])  # type: ignore[arg-type]
    w.abort()


def test_metadata_values_are_json_text_with_sorted_keys() -> None:
    encoded = encode_metadata({"b": {"z": 1, "a": [1.5, None]}, "a": "text", "c": np.int64(3)})
    assert list(encoded) == ["a", "b", "c"]
    assert encoded == {"a": '"text"', "b": '{"a":[1.5,null],"z":1}', "c": "3"}


def test_floats_round_trip_exactly_through_the_json(tmp_path: Path) -> None:
    values = [0.1, 1 / 3, -2.2250738585072014e-308, 1e300, math.pi, 5e-324]
    assert orjson.loads(orjson.dumps(values)) == values
    buf = io.BytesIO(orjson.dumps({"qpos": values}))
    assert orjson.loads(buf.getvalue())["qpos"] == values
