"""Name-to-index lookups in a compiled model, checked: the one place that turns an MJCF
name into a MuJoCo id.

``mujoco.mj_name2id`` returns -1 for a missing name, which, used as an index, silently reads
the last element of an array; every lookup in the package goes through :func:`element_id`,
which raises instead and lists the names that exist.
"""

from __future__ import annotations

import mujoco

from ca_biped.exceptions import ModelError

__all__ = ["element_id", "element_ids", "element_names"]

# mjtObj -> (count attribute of MjModel, accessor of one element by index)
_COUNTS = {
    mujoco.mjtObj.mjOBJ_BODY: "nbody",
    mujoco.mjtObj.mjOBJ_JOINT: "njnt",
    mujoco.mjtObj.mjOBJ_GEOM: "ngeom",
    mujoco.mjtObj.mjOBJ_SITE: "nsite",
    mujoco.mjtObj.mjOBJ_ACTUATOR: "nu",
    mujoco.mjtObj.mjOBJ_SENSOR: "nsensor",
    mujoco.mjtObj.mjOBJ_KEY: "nkey",
}


def _kind(obj: mujoco.mjtObj) -> str:
    return obj.name.removeprefix("mjOBJ_").lower()


def element_names(model: mujoco.MjModel, obj: mujoco.mjtObj) -> tuple[str, ...]:
    """The names of every element of one kind, in id order ('' for unnamed ones)."""
    count = getattr(model, _COUNTS[obj]) if obj in _COUNTS else 0
    return tuple(mujoco.mj_id2name(model, obj, i) or "" for i in range(count))


def element_id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    """The id of the element ``name`` of kind ``obj``.

    Raises:
        ModelError: No such element; the message lists the names of that kind.
    """
    i = int(mujoco.mj_name2id(model, obj, name))
    if i < 0:
        known = ", ".join(n for n in element_names(model, obj) if n) or "none"
        raise ModelError(f"unknown {_kind(obj)} {name!r}; {_kind(obj)}s are: {known}")
    return i


def element_ids(
    model: mujoco.MjModel, obj: mujoco.mjtObj, names: tuple[str, ...]
) -> tuple[int, ...]:
    """:func:`element_id` of several names, in order."""
    return tuple(element_id(model, obj, n) for n in names)
