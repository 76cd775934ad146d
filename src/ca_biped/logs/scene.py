"""The ``/scene`` channel of a rollout log: the walker's shapes and the floor, for Foxglove.

Every geom is drawn in its body's frame (``frame_locked`` entities that follow ``/tf``), with
Foxglove's primitives: spheres, boxes, cylinders, and a capsule as a cylinder with a sphere
at each end. MuJoCo's infinite floor plane becomes a long thin slab whose top face is the
plane (tilted with the terrain). Meshes and height fields are not drawn. The messages are
``foxglove.SceneUpdate`` JSON (:mod:`ca_biped.logs.schemas`); the writer publishes them at
the start and every few simulated seconds, so a viewer that seeks finds them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Final

import mujoco
import numpy as np

__all__ = ["scene_entities"]

_FLOOR_LENGTH_M: Final = 200.0  # drawn floor: from 30 m behind the origin to 170 m ahead
_FLOOR_BEHIND_M: Final = 30.0
_FLOOR_WIDTH_M: Final = 3.0
_FLOOR_THICKNESS_M: Final = 0.02
_FLOOR_RGBA: Final = (0.55, 0.6, 0.65, 1.0)
_ZERO_DURATION: Final = {"sec": 0, "nsec": 0}


def _vec(v: Sequence[float]) -> dict[str, float]:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def _quat(q_wxyz: Sequence[float]) -> dict[str, float]:
    # MuJoCo quaternions are (w, x, y, z); Foxglove's are (x, y, z, w).
    return {
        "x": float(q_wxyz[1]),
        "y": float(q_wxyz[2]),
        "z": float(q_wxyz[3]),
        "w": float(q_wxyz[0]),
    }


def _color(rgba: Sequence[float]) -> dict[str, float]:
    return {"r": float(rgba[0]), "g": float(rgba[1]), "b": float(rgba[2]), "a": float(rgba[3])}


def _pose(pos: Sequence[float], quat_wxyz: Sequence[float]) -> dict[str, Any]:
    return {"position": _vec(pos), "orientation": _quat(quat_wxyz)}


def _rotate(quat_wxyz: np.ndarray, vec: Sequence[float]) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vec, dtype=np.float64), quat_wxyz)
    return out


def _primitive(
    kind: str,
    pos: Sequence[float],
    quat: Sequence[float],
    size: Sequence[float],
    rgba: Sequence[float],
) -> tuple[str, dict[str, Any]]:
    prim: dict[str, Any] = {"pose": _pose(pos, quat), "size": _vec(size)}
    if kind == "cylinders":
        prim["bottom_scale"] = 1.0
        prim["top_scale"] = 1.0
    prim["color"] = _color(rgba)
    return kind, prim


def scene_entities(m: mujoco.MjModel) -> list[dict[str, Any]]:
    """The entities of ``/scene`` (without timestamps): every geom in its body's frame, and
    the floor plane as a long thin slab whose top face is the plane."""
    per_body: dict[int, dict[str, list[dict[str, Any]]]] = {}
    floor_entity: dict[str, Any] | None = None
    for g in range(m.ngeom):
        gtype = int(m.geom_type[g])
        body = int(m.geom_bodyid[g])
        pos = m.geom_pos[g].copy()
        quat = m.geom_quat[g].copy()
        size = m.geom_size[g]
        matid = int(m.geom_matid[g])
        rgba = m.mat_rgba[matid] if matid >= 0 else m.geom_rgba[g]
        prims: list[tuple[str, dict[str, Any]]] = []
        if gtype == mujoco.mjtGeom.mjGEOM_PLANE:
            # A plane is infinite; draw a long thin slab whose top face is the plane.
            centre = pos + _rotate(
                quat, (_FLOOR_LENGTH_M / 2 - _FLOOR_BEHIND_M, 0.0, -_FLOOR_THICKNESS_M / 2)
            )
            dims = (_FLOOR_LENGTH_M, _FLOOR_WIDTH_M, _FLOOR_THICKNESS_M)
            floor_entity = _entity(
                "world" if body == 0 else m.body(body).name,
                m.geom(g).name or f"geom{g}",
                [_primitive("cubes", centre, quat, dims, _FLOOR_RGBA)],
                frame_locked=body != 0,
            )
            continue
        if gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
            prims.append(_primitive("spheres", pos, quat, [2 * size[0]] * 3, rgba))
        elif gtype == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
            prims.append(_primitive("spheres", pos, quat, 2 * size[:3], rgba))
        elif gtype == mujoco.mjtGeom.mjGEOM_BOX:
            prims.append(_primitive("cubes", pos, quat, 2 * size[:3], rgba))
        elif gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
            dims = (2 * size[0], 2 * size[0], 2 * size[1])
            prims.append(_primitive("cylinders", pos, quat, dims, rgba))
        elif gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
            # Foxglove has no capsule: a cylinder plus a sphere at each end.
            r, half = float(size[0]), float(size[1])
            prims.append(_primitive("cylinders", pos, quat, (2 * r, 2 * r, 2 * half), rgba))
            for sign in (-1.0, 1.0):
                end = pos + _rotate(quat, (0.0, 0.0, sign * half))
                prims.append(_primitive("spheres", end, quat, (2 * r,) * 3, rgba))
        else:  # meshes and height fields are not drawn
            continue
        bucket = per_body.setdefault(body, {})
        for kind, prim in prims:
            bucket.setdefault(kind, []).append(prim)
    entities = []
    if floor_entity is not None:
        entities.append(floor_entity)
    for body in sorted(per_body):
        name = "world" if body == 0 else m.body(body).name
        prims = [(k, p) for k, ps in per_body[body].items() for p in ps]
        entities.append(_entity(name, name, prims, frame_locked=body != 0))
    return entities


def _entity(
    frame_id: str, entity_id: str, prims: list[tuple[str, dict[str, Any]]], frame_locked: bool
) -> dict[str, Any]:
    entity: dict[str, Any] = {
        "frame_id": frame_id,
        "id": entity_id,
        "lifetime": _ZERO_DURATION,
        "frame_locked": frame_locked,
        "metadata": [],
    }
    for kind in (
        "arrows",
        "cubes",
        "spheres",
        "cylinders",
        "lines",
        "triangles",
        "texts",
        "models",
    ):
        entity[kind] = [p for k, p in prims if k == kind]
    return entity
