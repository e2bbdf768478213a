"""Parameter addressing on the model dict of a sweep variant.

A key names one value of the dictionary form of the model (the schema of
:mod:`flexarm.model_file`, plus the ``trajectory`` table of tracking sweeps):
``"payload.mass"``, ``"links[1].flexural_rigidity"``, ``"modes"`` (every
link), ``"hubs[1].joint.stiffness"`` (an elastic joint's parameter),
``"torques[0].amplitude"``, ``"dt"`` (alias of ``"simulation.dt"``) …
"""

from __future__ import annotations

import re
from typing import Any, Iterable, Mapping

import numpy as np

from ..model_file import (
    HUB_FIELDS,
    JOINT_FIELDS,
    LINK_FIELDS,
    PAYLOAD_FIELDS,
    SECTION_FIELDS,
    SIMULATION_FIELDS,
    TOP_FIELDS,
    TORQUE_TYPES,
)

# Bare names accepted for the settings of the run, stored under "simulation".
_SIMULATION_ALIASES = tuple(SIMULATION_FIELDS)

# The joint motion of a tracking sweep, as a table: type → its fields.
_TRAJECTORY_TYPES: dict[str, tuple[str, ...]] = {
    "rest-to-rest": ("start", "end", "duration", "profile", "start_time"),
    "via-points": ("times", "points", "profile"),
    "knots": ("times", "positions", "velocities", "accelerations", "interpolation"),
}
_TRAJECTORY_COMMON = ("type", "initial_modes")

_KEY_TOKEN = re.compile(r"\s*([A-Za-z_][A-Za-z0-9_]*)((?:\[\s*-?\d+\s*\])*)\s*$")
_INDEX = re.compile(r"\[\s*(-?\d+)\s*\]")


def _plain_value(value: Any) -> Any:
    """NumPy scalars and arrays, tuples → plain Python values (JSON-able, hashable as text)."""
    if isinstance(value, np.ndarray):
        return [_plain_value(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain_value(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain_value(v) for k, v in value.items()}
    return value


def _parse_key(key: str) -> list[str | int]:
    """'links[1].flexural_rigidity' → ['links', 1, 'flexural_rigidity']."""
    if not isinstance(key, str) or not key.strip():
        raise ValueError(f"variations key {key!r} is invalid: expected a name such as 'payload.mass' "
                         "or 'links[1].flexural_rigidity'")
    path: list[str | int] = []
    for part in key.split("."):
        m = _KEY_TOKEN.match(part)
        if not m:
            raise ValueError(f"variations key {key!r} is invalid: cannot read {part!r}; expected "
                             "name or name[index] parts joined by '.', e.g. 'links[1].modes'")
        path.append(m.group(1))
        path.extend(int(i) for i in _INDEX.findall(m.group(2)))
    return path


def _fields_of(path: list[str | int], node: Mapping) -> Iterable[str] | None:
    """Field names the schema allows in the table at `path` (None: any existing key only)."""
    names = [p for p in path if isinstance(p, str)]
    if not names:
        return tuple(TOP_FIELDS) + ("trajectory",)
    head = names[0]
    if head == "links":
        return tuple(SECTION_FIELDS) if names[-1] == "section" else tuple(LINK_FIELDS)
    if head == "hubs":
        return tuple(JOINT_FIELDS) if names[-1] == "joint" else tuple(HUB_FIELDS)
    if head == "payload":
        return tuple(PAYLOAD_FIELDS)
    if head == "simulation":
        return tuple(SIMULATION_FIELDS)
    if head == "torques":
        kind = node.get("type")
        if kind in TORQUE_TYPES:
            return ("type",) + tuple(TORQUE_TYPES[kind][1])
        return None
    if head == "trajectory":
        kind = node.get("type")
        return _TRAJECTORY_COMMON + _TRAJECTORY_TYPES.get(kind, ())
    return None


def _check_index(key: str, node: Any, step: int, where: str) -> None:
    """`node[step]` exists (node a list), else ValueError naming `key`."""
    if not isinstance(node, list):
        raise ValueError(f"variations key {key!r} is invalid: {where or 'the model'} is not a list")
    if not -len(node) <= step < len(node):
        raise ValueError(f"variations key {key!r} is invalid: {where} has {len(node)} entries "
                         f"(indices 0..{len(node) - 1})")


def _check_field(key: str, node: Any, step: str, where: str, parent: list[str | int], last: bool) -> None:
    """`node[step]` exists, or may be created (a schema field, at the end of the key), else ValueError."""
    if isinstance(node, list):
        raise ValueError(f"variations key {key!r} is invalid: {where} is a list; index it, "
                         f"e.g. '{where}[0].{step}'")
    if not isinstance(node, dict):
        raise ValueError(f"variations key {key!r} is invalid: {where} = {node!r} has no fields")
    if step in node:
        return
    allowed = _fields_of(parent, node)
    if allowed is None or step not in allowed:
        known = sorted(set(node) | set(allowed or ()))
        raise ValueError(f"variations key {key!r} is invalid: {where or 'the model'} has no field {step!r}; "
                         f"expected one of {', '.join(known)}")
    if not last:
        hint = (": that joint is rigid; give the base arm an elastic joint there (Hub(joint=ElasticJoint(...)), "
                "or a `joint` table in the model file)") if step == "joint" else ""
        raise ValueError(f"variations key {key!r} is invalid: {where or 'the model'} "
                         f"has no {step!r} to index into{hint}")


def _child_name(where: str, step: str | int) -> str:
    if isinstance(step, int):
        return f"{where}[{step}]"
    return f"{where}.{step}" if where else step


def _set_parameter(doc: dict, key: str, value: Any) -> None:
    """Set the parameter `key` of the variant dict `doc` (in place).

    Raises ValueError naming `key` when it addresses nothing in `doc` or its
    schema; the value itself is checked later, when the variant is built.
    """
    value = _plain_value(value)
    path = _parse_key(key)
    if path[0] in _SIMULATION_ALIASES:
        path = ["simulation"] + path
        doc.setdefault("simulation", {})
    if path == ["modes"]:  # every link
        for link in doc["links"]:
            link["modes"] = value
        return
    # The geometric level has two spellings (docs/theory.md §19): setting one replaces the other.
    if path in (["geometry"], ["geometric_stiffening"]):
        doc.pop("geometric_stiffening" if path == ["geometry"] else "geometry", None)
        doc[path[0]] = value
        return
    node: Any = doc
    where = ""
    for depth, step in enumerate(path):
        last = depth == len(path) - 1
        if isinstance(step, int):
            _check_index(key, node, step, where)
        else:
            _check_field(key, node, step, where, path[:depth], last)
        if last:
            node[step] = value
            return
        node = node[step]
        where = _child_name(where, step)
