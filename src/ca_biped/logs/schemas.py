"""JSON Schemas of the JSON channels of a rollout log.

(The state channels ``/robot_state``, ``/tf`` and ``/joint_states`` are protobuf since log
format 2; their schemas are in :mod:`ca_biped.logs.protobuf`.) Two families live here:

* Foxglove's well-known message type ``foxglove.SceneUpdate``, written for this project
  from the field tables Foxglove publishes at https://docs.foxglove.dev/docs/sdk/schemas
  (the protobuf ones in :mod:`ca_biped.logs.protobuf` likewise). The schema *names* and
  field names are the interface that makes Foxglove's 3D panel, plot panel and
  state-transitions panel understand the data, so they must match Foxglove's exactly; the
  descriptions are ours.
* The project's own types (``ca_biped.GaitPhase``, ``ca_biped.Transition``), laid out so
  that Foxglove's panels can address every quantity by a message path (e.g.
  ``/ca/phase.left.sub_phase``).

JSON conventions (Foxglove's JSON encoding): ``time`` is ``{"sec": uint32, "nsec": uint32}``,
``duration`` is ``{"sec": int32, "nsec": uint32}``; enums are encoded as their integer value;
``bytes`` fields are base64 strings (``"contentEncoding": "base64"``); every other number is
a JSON number (float64). Schemas are plain dicts, fully inlined (no ``$ref``), so a reader
needs nothing but the schema record itself.
"""

from __future__ import annotations

from typing import Any, Final

import orjson

__all__ = [
    "GAIT_PHASE",
    "SCENE_UPDATE",
    "SCHEMAS",
    "TRANSITION",
    "schema_bytes",
]

Schema = dict[str, Any]

# ----------------------------------------------------------------------------- building blocks


def _number(description: str) -> Schema:
    return {"type": "number", "description": description}


def _integer(description: str, minimum: int | None = None, maximum: int | None = None) -> Schema:
    out: Schema = {"type": "integer", "description": description}
    if minimum is not None:
        out["minimum"] = minimum
    if maximum is not None:
        out["maximum"] = maximum
    return out


def _string(description: str) -> Schema:
    return {"type": "string", "description": description}


def _boolean(description: str) -> Schema:
    return {"type": "boolean", "description": description}


def _array(items: Schema, description: str) -> Schema:
    return {"type": "array", "items": items, "description": description}


def _object(
    title: str,
    description: str,
    properties: dict[str, Schema],
    required: tuple[str, ...] | None = None,
) -> Schema:
    """An object schema; every property is required unless ``required`` says otherwise."""
    return {
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": list(properties) if required is None else list(required),
    }


def _enum(title: str, description: str, values: tuple[tuple[str, int], ...]) -> Schema:
    # Foxglove encodes an enum in JSON as its integer value; the names are documentation.
    return {
        "title": title,
        "description": description,
        "oneOf": [{"title": name, "const": value} for name, value in values],
    }


def _time(description: str) -> Schema:
    return {
        "title": "time",
        "description": description,
        "type": "object",
        "properties": {
            "sec": _integer("whole seconds", 0, 2**32 - 1),
            "nsec": _integer("additional nanoseconds", 0, 999_999_999),
        },
        "required": ["sec", "nsec"],
    }


def _duration(description: str) -> Schema:
    return {
        "title": "duration",
        "description": description,
        "type": "object",
        "properties": {
            "sec": _integer("whole seconds (signed)", -(2**31), 2**31 - 1),
            "nsec": _integer("additional nanoseconds, positive direction", 0, 999_999_999),
        },
        "required": ["sec", "nsec"],
    }


def _vector3(description: str) -> Schema:
    return _object(
        "foxglove.Vector3",
        description,
        {"x": _number("x component"), "y": _number("y component"), "z": _number("z component")},
    )


def _point3(description: str) -> Schema:
    return _object(
        "foxglove.Point3",
        description,
        {"x": _number("x coordinate"), "y": _number("y coordinate"), "z": _number("z coordinate")},
    )


def _quaternion(description: str) -> Schema:
    return _object(
        "foxglove.Quaternion",
        description,
        {
            "x": _number("x (vector part)"),
            "y": _number("y (vector part)"),
            "z": _number("z (vector part)"),
            "w": _number("w (scalar part)"),
        },
    )


def _pose(description: str) -> Schema:
    return _object(
        "foxglove.Pose",
        description,
        {
            "position": _vector3("position of the origin"),
            "orientation": _quaternion("orientation"),
        },
    )


def _color(description: str) -> Schema:
    return _object(
        "foxglove.Color",
        description,
        {
            "r": _number("red, 0 to 1"),
            "g": _number("green, 0 to 1"),
            "b": _number("blue, 0 to 1"),
            "a": _number("alpha (opacity), 0 to 1"),
        },
    )


def _key_value_pair() -> Schema:
    return _object(
        "foxglove.KeyValuePair",
        "a key and its value",
        {"key": _string("key"), "value": _string("value")},
    )


# ----------------------------------------------------------------------------- Foxglove types


def _arrow_primitive() -> Schema:
    return _object(
        "foxglove.ArrowPrimitive",
        "an arrow; identity orientation points along +x",
        {
            "pose": _pose("tail position and arrow orientation"),
            "shaft_length": _number("shaft length [m]"),
            "shaft_diameter": _number("shaft diameter [m]"),
            "head_length": _number("head length [m]"),
            "head_diameter": _number("head diameter [m]"),
            "color": _color("arrow colour"),
        },
    )


def _cube_primitive() -> Schema:
    return _object(
        "foxglove.CubePrimitive",
        "a box",
        {
            "pose": _pose("centre and orientation of the box"),
            "size": _vector3("edge lengths along the box axes [m]"),
            "color": _color("box colour"),
        },
    )


def _sphere_primitive() -> Schema:
    return _object(
        "foxglove.SpherePrimitive",
        "a sphere or ellipsoid",
        {
            "pose": _pose("centre and orientation"),
            "size": _vector3("diameters along each axis [m]"),
            "color": _color("sphere colour"),
        },
    )


def _cylinder_primitive() -> Schema:
    return _object(
        "foxglove.CylinderPrimitive",
        "a cylinder or truncated cone; flat faces perpendicular to its z axis",
        {
            "pose": _pose("centre and orientation"),
            "size": _vector3("bounding-box size [m]"),
            "bottom_scale": _number("bottom-face diameter relative to the box, 0 to 1"),
            "top_scale": _number("top-face diameter relative to the box, 0 to 1"),
            "color": _color("cylinder colour"),
        },
    )


_LINE_TYPE = (("LINE_STRIP", 0), ("LINE_LOOP", 1), ("LINE_LIST", 2))


def _line_primitive() -> Schema:
    return _object(
        "foxglove.LinePrimitive",
        "points joined by line segments",
        {
            "type": _enum("foxglove.LineType", "how the points are joined", _LINE_TYPE),
            "pose": _pose("origin of the points"),
            "thickness": _number("line thickness"),
            "scale_invariant": _boolean("thickness in screen pixels (true) or metres (false)"),
            "points": _array(_point3("a point"), "the points"),
            "color": _color("colour of the whole line"),
            "colors": _array(_color("a point colour"), "per-point colours"),
            "indices": _array(_integer("index", 0, 2**32 - 1), "indices into points/colors"),
        },
    )


def _triangle_list_primitive() -> Schema:
    return _object(
        "foxglove.TriangleListPrimitive",
        "triangles given as consecutive vertex triples",
        {
            "pose": _pose("origin of the vertices"),
            "points": _array(_point3("a vertex"), "the vertices"),
            "color": _color("colour of the whole surface"),
            "colors": _array(_color("a vertex colour"), "per-vertex colours"),
            "indices": _array(_integer("index", 0, 2**32 - 1), "indices into points/colors"),
        },
    )


def _text_primitive() -> Schema:
    return _object(
        "foxglove.TextPrimitive",
        "a text label",
        {
            "pose": _pose("centre and orientation of the text"),
            "billboard": _boolean("always face the camera"),
            "font_size": _number("line height"),
            "scale_invariant": _boolean("font size in screen pixels (true) or metres (false)"),
            "color": _color("text colour"),
            "text": _string("the text"),
        },
    )


def _model_primitive() -> Schema:
    return _object(
        "foxglove.ModelPrimitive",
        "a 3D model from a URL or embedded data",
        {
            "pose": _pose("origin of the model"),
            "scale": _vector3("scale factor per axis"),
            "color": _color("colour used when override_color is true"),
            "override_color": _boolean("use color instead of the model's materials"),
            "url": _string("model URL"),
            "media_type": _string("media type of the embedded data"),
            "data": {
                "type": "string",
                "contentEncoding": "base64",
                "description": "embedded model bytes, base64",
            },
        },
    )


def _scene_entity() -> Schema:
    return _object(
        "foxglove.SceneEntity",
        "a visual element made of primitives sharing one frame",
        {
            "timestamp": _time("time of the entity"),
            "frame_id": _string("frame the primitives are expressed in"),
            "id": _string("identifier; replaces an earlier entity with the same id"),
            "lifetime": _duration("time after which the entity disappears; zero = never"),
            "frame_locked": _boolean("follow frame_id as it moves (true)"),
            "metadata": _array(_key_value_pair(), "user metadata"),
            "arrows": _array(_arrow_primitive(), "arrows"),
            "cubes": _array(_cube_primitive(), "boxes"),
            "spheres": _array(_sphere_primitive(), "spheres"),
            "cylinders": _array(_cylinder_primitive(), "cylinders"),
            "lines": _array(_line_primitive(), "lines"),
            "triangles": _array(_triangle_list_primitive(), "triangle lists"),
            "texts": _array(_text_primitive(), "texts"),
            "models": _array(_model_primitive(), "models"),
        },
    )


_DELETION_TYPE = (("MATCHING_ID", 0), ("ALL", 1))


def _scene_entity_deletion() -> Schema:
    return _object(
        "foxglove.SceneEntityDeletion",
        "removal of earlier entities",
        {
            "timestamp": _time("only entities older than this are removed"),
            "type": _enum("foxglove.SceneEntityDeletionType", "what to delete", _DELETION_TYPE),
            "id": _string("id of the entity to delete (MATCHING_ID)"),
        },
    )


def _scene_update() -> Schema:
    return _object(
        "foxglove.SceneUpdate",
        "an update of the entities of a 3D scene",
        {
            "deletions": _array(_scene_entity_deletion(), "entities to delete"),
            "entities": _array(_scene_entity(), "entities to add or replace"),
        },
    )


# ----------------------------------------------------------------------------- project types


def _leg_phase(leg: str) -> Schema:
    code = _integer("4-bit CA state code; high bit = leg (0 left, 1 right)", 0, 15)
    return _object(
        "ca_biped.LegPhase",
        f"the cellular automaton's state of the {leg} leg",
        {
            "code": code,
            "bits": {**_string("the code as 4 binary digits"), "pattern": "^[01]{4}$"},
            "sub_phase": _string("Perry sub-phase name (IC, LR, MSt, TSt, PSw, ISw, MSw, TSw)"),
            "predicted_code": {
                **_integer("the CA's predicted next code (null: no valid prediction)", 0, 15),
                "type": ["integer", "null"],
            },
            "predicted_bits": {
                **_string("predicted code as 4 binary digits (null: no valid prediction)"),
                "type": ["string", "null"],
                "pattern": "^[01]{4}$",
            },
            "phase_fraction": _number("progress through the current sub-phase, 0 to 1"),
            "cycle_fraction": _number("progress through the leg's gait cycle, 0 to 1"),
        },
    )


def _gait_phase() -> Schema:
    return _object(
        "ca_biped.GaitPhase",
        "both legs' CA states, published whenever either leg's code changes",
        {
            "timestamp": _time("simulation time of the control tick"),
            "left": _leg_phase("left"),
            "right": _leg_phase("right"),
        },
    )


def _transition() -> Schema:
    schema = _object(
        "ca_biped.Transition",
        "one CA state transition with its cause",
        {
            "timestamp": _time("simulation time of the control tick that produced it"),
            "time_s": _number("transition time as reported by the scheduler [s]"),
            "leg": {"type": "string", "enum": ["left", "right"], "description": "leg"},
            "from_code": _integer("code before the transition", 0, 15),
            "to_code": _integer("code after the transition", 0, 15),
            "cause": _string("what triggered the transition"),
            "predicted_code": {
                "type": ["integer", "null"],
                "description": "code the CA had predicted, if any",
            },
            "mismatch": _boolean("the transition differs from the prediction"),
            "note": {"type": ["string", "null"], "description": "free-form detail, if any"},
        },
        required=("timestamp", "time_s", "leg", "from_code", "to_code", "cause"),
    )
    # The scheduler's record type may grow fields; they are logged as they come.
    schema["additionalProperties"] = True
    return schema


SCENE_UPDATE: Final[Schema] = _scene_update()
GAIT_PHASE: Final[Schema] = _gait_phase()
TRANSITION: Final[Schema] = _transition()

#: Every schema by its exact name (the MCAP schema record's name).
SCHEMAS: Final[dict[str, Schema]] = {s["title"]: s for s in (SCENE_UPDATE, GAIT_PHASE, TRANSITION)}


def schema_bytes(name: str) -> bytes:
    """The schema's JSON text (sorted keys, so identical across runs) for an MCAP schema record.

    Raises:
        KeyError: Unknown name (the message lists the known ones).
    """
    try:
        schema = SCHEMAS[name]
    except KeyError:
        raise KeyError(f"unknown schema {name!r}; known: {', '.join(SCHEMAS)}") from None
    return orjson.dumps(schema, option=orjson.OPT_SORT_KEYS)
