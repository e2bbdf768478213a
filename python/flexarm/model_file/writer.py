"""Writing models: an arm as a model dict, and dicts as TOML text.

:func:`arm_to_dict` writes one function per section (the arm-wide keys,
``[[links]]``, ``[[hubs]]``, ``[payload]``); :func:`dumps_toml` is a small
TOML writer (tomllib only reads).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, Mapping


def _plain(x: Any) -> Any:
    return float(x)


def _arm_wide_to_dict(arm) -> dict:
    """The keys that apply to the whole arm (the reader's `arm_wide`)."""
    return {"gravity": [float(g) for g in arm.gravity], "geometry": str(arm.geometry)}


def _link_to_dict(link) -> dict:
    ld: dict[str, Any] = {
        "length": _plain(link.length),
        "mass_per_length": _plain(link.mass_per_length),
        "flexural_rigidity": _plain(link.flexural_rigidity),
        "modes": int(link.modes),
    }
    dr = [float(z) for z in link.damping_ratio]
    ld["damping_ratio"] = dr[0] if len(dr) == 1 else (dr if dr else 0.0)
    if link.tip_mass is not None:
        ld["tip_mass"] = _plain(link.tip_mass)
    if link.tip_inertia is not None:
        ld["tip_inertia"] = _plain(link.tip_inertia)
    return ld


def _hub_to_dict(hub) -> dict:
    d = {"mass": _plain(hub.mass), "inertia": _plain(hub.inertia), "friction": _plain(hub.friction)}
    if math.isfinite(hub.torque_limit):  # absent means no limit
        d["torque_limit"] = _plain(hub.torque_limit)
    if hub.joint is not None:
        d["joint"] = _joint_to_dict(hub.joint)
    return d


def _joint_to_dict(j) -> dict:
    """The `joint` table of an elastic joint (every key written, so the file says what it holds)."""
    return {"stiffness": _plain(j.stiffness), "rotor_inertia": _plain(j.rotor_inertia),
            "gear_ratio": _plain(j.gear_ratio), "damping": _plain(j.damping),
            "motor_friction": _plain(j.motor_friction), "rotor": str(j.rotor)}


def _payload_to_dict(payload) -> dict:
    return {"mass": _plain(payload.mass), "inertia": _plain(payload.inertia)}


def arm_to_dict(arm) -> dict:
    """The model dict of an arm: ``arm_from_dict(arm_to_dict(arm))`` rebuilds it.

    Links are written with ρ and EI (a `section` is not remembered); tip-body
    overrides only when the link has them.
    """
    d = _arm_wide_to_dict(arm)
    d["links"] = [_link_to_dict(link) for link in arm.links]
    d["hubs"] = [_hub_to_dict(h) for h in arm.hubs]
    d["payload"] = _payload_to_dict(arm.payload)
    return d


def arm_to_toml(arm, path: str | Path | None = None) -> str:
    """TOML text of an arm (written to ``path`` too when given)."""
    return _write_text(dumps_toml(arm_to_dict(arm)), path)


def _write_text(text: str, path: str | Path | None) -> str:
    if path is not None:
        Path(path).write_text(text, encoding="utf-8")
    return text


# ---------------------------------------------------------------------------
# TOML writer (tomllib only reads). Covers what model dicts contain: strings,
# booleans, integers, floats, arrays of those, tables and arrays of tables.
# ---------------------------------------------------------------------------

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _toml_key(k: str) -> str:
    return k if _BARE_KEY.fullmatch(k) else _toml_string(k)


def _toml_string(s: str) -> str:
    out = ['"']
    for ch in s:
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif ch == "\r":
            out.append("\\r")
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _toml_value(v: Any, key: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        r = repr(v)
        return r if any(c in r for c in ".en") else r + ".0"
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x, key) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x, key)}" for k, x in v.items()) + "}"
    try:  # NumPy scalars and arrays
        import numpy as np

        if isinstance(v, np.generic):
            return _toml_value(v.item(), key)
        if isinstance(v, np.ndarray):
            return _toml_value(v.tolist(), key)
    except ImportError:  # pragma: no cover
        pass
    raise TypeError(f"dumps_toml: {key} has a value of type {type(v).__name__}; "
                    "expected str, bool, int, float, list or dict")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, (list, tuple)) and len(v) > 0 and all(isinstance(x, Mapping) for x in v)


def _emit_table(lines: list[str], path: list[str], table: Mapping, header: str | None) -> None:
    if header is not None:
        if lines:
            lines.append("")
        lines.append(header)
    nested = []
    for k, v in table.items():
        if isinstance(v, Mapping) or _is_table_array(v):
            nested.append((k, v))
        else:
            lines.append(f"{_toml_key(k)} = {_toml_value(v, '.'.join(path + [k]))}")
    for k, v in nested:
        sub = path + [k]
        dotted = ".".join(_toml_key(p) for p in sub)
        if isinstance(v, Mapping):
            _emit_table(lines, sub, v, f"[{dotted}]")
        else:
            for item in v:
                _emit_table(lines, sub, item, f"[[{dotted}]]")


def dumps_toml(d: Mapping) -> str:
    """TOML text of a dict (keys in insertion order; ``tomllib.loads`` reads it back equal)."""
    lines: list[str] = []
    _emit_table(lines, [], d, None)
    return "\n".join(lines) + "\n"
