"""Model files: an arm described in TOML, as a dict, or by a preset name.

A model file holds the parameters of MODEL.md §1 (links, hubs, payload,
gravity, modes, damping, tip-body overrides) and, optionally, the torque input
and simulation settings of a run. The schema is defined once, in
:data:`SCHEMA` below; the reader validates against it and every error is a
:class:`ModelFileError` naming the file, the key (``links[1].flexural_rigidity``)
and what was expected. No physics here: a rectangular ``section`` is turned
into ρ and EI by the C++ ``Link.rectangular``.

Example (all SI units)::

    name = "my-arm"
    gravity = [0.0, 0.0]          # m/s², in the plane of motion

    [[links]]
    length = 0.5                  # m
    mass_per_length = 0.2         # kg/m
    flexural_rigidity = 1.0       # N m²
    modes = 2
    damping_ratio = 0.01          # one value, or a list of `modes` values

    [[links]]
    length = 0.4
    modes = 2
    section = { width = 0.04, depth = 0.02, youngs_modulus = 200e9, density = 7800 }

    [[hubs]]                      # one per link (may be omitted: massless hubs)
    inertia = 0.1                 # kg m²

    [[hubs]]
    mass = 1.0
    inertia = 0.1

    [payload]
    mass = 0.1
    inertia = 0.0005

    [[torques]]                   # optional: the inputs of `flexarm simulate`,
    type = "bang-bang"            # one table per joint
    amplitude = 0.1               # N m
    switch_time = 0.5             # s
    end_time = 1.0                # s

    [[torques]]
    type = "constant"
    value = 0.0

    [simulation]                  # optional
    t_end = 2.0
    dt = 1e-4
    method = "rk4"
"""

from __future__ import annotations

import copy
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

__all__ = [
    "ModelFileError",
    "ModelFile",
    "SCHEMA",
    "arm_from_dict",
    "arm_to_dict",
    "arm_to_toml",
    "dumps_toml",
    "load_arm",
    "load_model",
    "make_torque",
    "make_torques",
    "model_from_dict",
    "parse_torque_option",
    "read_model_dict",
    "TORQUE_TYPES",
]


class ModelFileError(ValueError):
    """A model file (or dict) that does not follow the schema.

    ``str(err)`` is one line: ``<source>: <key>: <problem>; expected <what>``.
    ``err.source``, ``err.key`` and ``err.expected`` hold the parts.
    """

    def __init__(self, source: str, key: str, problem: str, expected: str = ""):
        self.source = source
        self.key = key
        self.problem = problem
        self.expected = expected
        where = f"{source}: {key}: " if key else f"{source}: "
        text = where + problem + (f"; expected {expected}" if expected else "")
        super().__init__(text)


# ---------------------------------------------------------------------------
# The schema: each key once, with its unit, default and check.
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Field:
    kind: str  # "positive", "non_negative", "count", "str", "vector2", "ratio", "table", "float_list"
    unit: str = ""
    default: Any = None
    required: bool = False
    doc: str = ""


LINK_FIELDS: dict[str, Field] = {
    "length": Field("positive", "m", required=True, doc="link length l"),
    "mass_per_length": Field("positive", "kg/m", doc="ρ (or give `section`)"),
    "flexural_rigidity": Field("positive", "N m²", doc="EI (or give `section`)"),
    "modes": Field("count", "", doc="number of assumed modes, 0 = rigid (default: top-level `modes`, else 2)"),
    "damping_ratio": Field("ratio", "", default=0.0, doc="modal damping ζ: one value or a list of `modes` values"),
    "tip_mass": Field("non_negative", "kg", doc="override of the tip mass M_L the mode shapes see"),
    "tip_inertia": Field("non_negative", "kg m²", doc="override of the tip inertia J_L the mode shapes see"),
    "section": Field("table", "", doc="rectangular solid section {width, depth, youngs_modulus, density}"),
}
SECTION_FIELDS: dict[str, Field] = {
    "width": Field("positive", "m", required=True),
    "depth": Field("positive", "m", required=True, doc="dimension in the bending direction"),
    "youngs_modulus": Field("positive", "Pa", required=True),
    "density": Field("positive", "kg/m³", required=True),
}
HUB_FIELDS: dict[str, Field] = {
    "mass": Field("non_negative", "kg", default=0.0),
    "inertia": Field("non_negative", "kg m²", default=0.0),
    "friction": Field("non_negative", "N m s/rad", default=0.0),
}
PAYLOAD_FIELDS: dict[str, Field] = {
    "mass": Field("non_negative", "kg", default=0.0),
    "inertia": Field("non_negative", "kg m²", default=0.0),
}
SIMULATION_FIELDS: dict[str, Field] = {
    "t_end": Field("positive", "s", doc="end time"),
    "dt": Field("positive", "s", doc="time step (fixed-step methods) or output interval"),
    "method": Field("str", "", doc="integrator name, as flexarm.simulate's `method`"),
    "q0": Field("float_list", "", doc="initial q, length arm.dof"),
    "qd0": Field("float_list", "", doc="initial q̇, length arm.dof"),
    "record_every": Field("int", "", doc="record every k-th step (>= 1)"),
    "rtol": Field("positive", "", doc="relative tolerance of dopri5"),
    "atol": Field("positive", "", doc="absolute tolerance of dopri5"),
}
TOP_FIELDS: dict[str, Field] = {
    "name": Field("str"),
    "description": Field("str"),
    "gravity": Field("vector2", "m/s²", default=(0.0, 0.0)),
    "modes": Field("count", "", doc="default mode count for links that do not set `modes`"),
    "links": Field("table", required=True, doc="array of link tables [[links]]"),
    "hubs": Field("table", doc="array of hub tables [[hubs]], one per link"),
    "payload": Field("table"),
    "torques": Field("table", doc="array of torque tables [[torques]], one per joint"),
    "simulation": Field("table"),
}
SCHEMA = {
    "top": TOP_FIELDS,
    "links": LINK_FIELDS,
    "links.section": SECTION_FIELDS,
    "hubs": HUB_FIELDS,
    "payload": PAYLOAD_FIELDS,
    "simulation": SIMULATION_FIELDS,
}
DEFAULT_MODES = 2
MAX_MODES = 60  # flexarm::max_modes_per_link

# Torque inputs, one per joint (cpp/include/flexarm/torque_inputs.hpp): the
# name in files and on the command line → (class in flexarm, its parameters
# with their kinds; a parameter without a default is required).
TORQUE_TYPES: dict[str, tuple[str, dict[str, Field]]] = {
    "constant": ("Constant", {"value": Field("number", "N m", required=True)}),
    "step": ("Step", {"amplitude": Field("number", "N m", required=True),
                      "time": Field("number", "s", default=0.0)}),
    "bang-bang": ("BangBang", {"amplitude": Field("number", "N m", required=True),
                               "switch_time": Field("non_negative", "s", required=True),
                               "end_time": Field("non_negative", "s", required=True),
                               "start_time": Field("non_negative", "s", default=0.0)}),
    "sine": ("Sine", {"amplitude": Field("number", "N m", required=True),
                      "frequency_hz": Field("non_negative", "Hz", required=True),
                      "phase": Field("number", "rad", default=0.0),
                      "offset": Field("number", "N m", default=0.0)}),
    "table": ("Table", {"times": Field("float_list", "s", required=True),
                        "values": Field("float_list", "N m", required=True)}),
    "joint-pd": ("JointPD", {"kp": Field("non_negative", "N m/rad", required=True),
                             "kd": Field("non_negative", "N m s/rad", default=0.0),
                             "target": Field("number", "rad", default=0.0),
                             "feedforward": Field("table", "", doc="a torque profile table (not joint-pd)"),
                             "joint": Field("int", "", doc="joint index read by the controller (default: its own)")}),
}


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _type_name(v: Any) -> str:
    if isinstance(v, bool):
        return f"a boolean ({str(v).lower()})"
    if isinstance(v, str):
        return f"a string ({v!r})"
    if isinstance(v, dict):
        return "a table"
    if isinstance(v, list):
        return "an array"
    return f"{type(v).__name__} {v!r}"


class _Reader:
    """Validates one document against the schema; `source` names it in errors."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, problem: str, expected: str = "") -> None:
        raise ModelFileError(self.source, key, problem, expected)

    def table(self, key: str, value: Any) -> dict:
        if not isinstance(value, Mapping):
            self.fail(key, f"got {_type_name(value)}", "a table")
        return dict(value)

    def check_keys(self, key: str, table: Mapping, fields: Mapping[str, Field]) -> None:
        for k in table:
            if k not in fields:
                prefix = f"{key}.{k}" if key else k
                self.fail(prefix, "unknown key", "one of " + ", ".join(fields))
        for k, f in fields.items():
            if f.required and k not in table:
                self.fail(f"{key}.{k}" if key else k, "missing", self.describe(f))

    @staticmethod
    def describe(f: Field) -> str:
        unit = f" [{f.unit}]" if f.unit else ""
        return {
            "number": "a finite number" + unit,
            "int": "a whole number >= 0",
            "positive": "a positive number" + unit,
            "non_negative": "a number >= 0" + unit,
            "count": f"a whole number from 0 to {MAX_MODES}",
            "str": "a string",
            "vector2": "an array of 2 numbers" + unit,
            "ratio": "a number >= 0 or an array of numbers >= 0",
            "float_list": "an array of numbers",
            "table": "a table",
        }[f.kind]

    def value(self, key: str, v: Any, f: Field) -> Any:
        expected = self.describe(f)
        kind = f.kind
        if kind in ("positive", "non_negative"):
            if not _is_number(v):
                self.fail(key, f"got {_type_name(v)}", expected)
            x = float(v)
            if not math.isfinite(x) or (kind == "positive" and x <= 0) or (kind == "non_negative" and x < 0):
                self.fail(key, f"got {x!r}", expected)
            return x
        if kind == "number":
            if not _is_number(v) or not math.isfinite(float(v)):
                self.fail(key, f"got {_type_name(v)}", expected)
            return float(v)
        if kind == "int":
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                self.fail(key, f"got {_type_name(v)}", expected)
            return int(v)
        if kind == "count":
            if isinstance(v, float) and v.is_integer():
                v = int(v)
            if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v <= MAX_MODES:
                self.fail(key, f"got {_type_name(v)}", expected)
            return int(v)
        if kind == "str":
            if not isinstance(v, str):
                self.fail(key, f"got {_type_name(v)}", expected)
            return v
        if kind == "vector2":
            if not isinstance(v, (list, tuple)) or len(v) != 2 or not all(_is_number(x) for x in v):
                self.fail(key, f"got {_type_name(v)}", expected)
            out = [float(x) for x in v]
            if not all(math.isfinite(x) for x in out):
                self.fail(key, f"got {out!r}", "finite numbers")
            return out
        if kind == "ratio":
            items = v if isinstance(v, (list, tuple)) else [v]
            for j, x in enumerate(items):
                k = f"{key}[{j}]" if isinstance(v, (list, tuple)) else key
                if not _is_number(x) or not math.isfinite(float(x)) or float(x) < 0:
                    self.fail(k, f"got {_type_name(x)}", "a number >= 0")
            return [float(x) for x in v] if isinstance(v, (list, tuple)) else float(v)
        if kind == "float_list":
            if not isinstance(v, (list, tuple)):
                self.fail(key, f"got {_type_name(v)}", expected)
            for j, x in enumerate(v):
                if not _is_number(x) or not math.isfinite(float(x)):
                    self.fail(f"{key}[{j}]", f"got {_type_name(x)}", "a finite number")
            return [float(x) for x in v]
        raise AssertionError(kind)

    def fields(self, key: str, table: Mapping, fields: Mapping[str, Field], skip=()) -> dict:
        self.check_keys(key, table, fields)
        out = {}
        for k, f in fields.items():
            if k in skip or f.kind == "table":
                continue
            if k in table:
                out[k] = self.value(f"{key}.{k}" if key else k, table[k], f)
            elif f.default is not None:
                out[k] = list(f.default) if isinstance(f.default, tuple) else f.default
        return out

    # -- sections ------------------------------------------------------------

    def link(self, key: str, raw: Any, default_modes: int) -> dict:
        t = self.table(key, raw)
        d = self.fields(key, t, LINK_FIELDS)
        d.setdefault("modes", default_modes)
        if "section" in t:
            sec = self.table(f"{key}.section", t["section"])
            s = self.fields(f"{key}.section", sec, SECTION_FIELDS)
            for k in ("mass_per_length", "flexural_rigidity"):
                if k in d:
                    self.fail(f"{key}.{k}", "given together with `section`",
                              "either `section` or mass_per_length and flexural_rigidity")
            d["section"] = s
        else:
            for k in ("mass_per_length", "flexural_rigidity"):
                if k not in d:
                    self.fail(f"{key}.{k}", "missing",
                              f"{self.describe(LINK_FIELDS[k])} (or a `section` table)")
        dr = d.get("damping_ratio", 0.0)
        if isinstance(dr, list) and len(dr) not in (1, d["modes"]):
            self.fail(f"{key}.damping_ratio", f"got {len(dr)} values",
                      f"one value or modes = {d['modes']} values")
        return d

    def document(self, raw: Any) -> dict:
        top = self.table("", raw) if not isinstance(raw, Mapping) else dict(raw)
        d = self.fields("", top, TOP_FIELDS)
        default_modes = d.pop("modes", DEFAULT_MODES)
        links = top["links"]
        if not isinstance(links, list) or not links:
            got = "an empty array" if isinstance(links, list) else _type_name(links)
            self.fail("links", f"got {got}", "a non-empty array of tables [[links]]")
        d["links"] = [self.link(f"links[{i}]", l, default_modes) for i, l in enumerate(links)]
        n = len(d["links"])
        if "hubs" in top:
            hubs = top["hubs"]
            if not isinstance(hubs, list):
                self.fail("hubs", f"got {_type_name(hubs)}", f"an array of {n} tables [[hubs]]")
            if len(hubs) != n:
                self.fail("hubs", f"got {len(hubs)} hubs for {n} links", f"one [[hubs]] table per link ({n})")
            d["hubs"] = [self.fields(f"hubs[{i}]", self.table(f"hubs[{i}]", h), HUB_FIELDS)
                         for i, h in enumerate(hubs)]
        else:
            d["hubs"] = [self.fields(f"hubs[{i}]", {}, HUB_FIELDS) for i in range(n)]
        d["payload"] = self.fields("payload", self.table("payload", top.get("payload", {})), PAYLOAD_FIELDS)
        if "torques" in top:
            tq = top["torques"]
            if not isinstance(tq, list) or len(tq) != n:
                got = f"{len(tq)} tables" if isinstance(tq, list) else _type_name(tq)
                self.fail("torques", f"got {got} for {n} joints", f"one [[torques]] table per joint ({n})")
            d["torques"] = [self.torque(f"torques[{i}]", t) for i, t in enumerate(tq)]
        if "simulation" in top:
            d["simulation"] = self.fields("simulation", self.table("simulation", top["simulation"]),
                                          SIMULATION_FIELDS)
        return d

    def torque(self, key: str, raw: Any, allow_pd: bool = True) -> dict:
        t = self.table(key, raw)
        names = [k for k in TORQUE_TYPES if allow_pd or k != "joint-pd"]
        if "type" not in t:
            self.fail(f"{key}.type", "missing", "one of " + ", ".join(names))
        kind = t["type"]
        if kind not in names:
            self.fail(f"{key}.type", f"got {_type_name(kind)}", "one of " + ", ".join(names))
        params = TORQUE_TYPES[kind][1]
        body = {k: v for k, v in t.items() if k != "type"}
        for k in body:
            if k not in params:
                self.fail(f"{key}.{k}", f"unknown parameter of {kind}", "one of " + ", ".join(params))
        out = {"type": kind}
        out.update(self.fields(key, body, params))
        if kind == "bang-bang" and not out["start_time"] <= out["switch_time"] <= out["end_time"]:
            self.fail(f"{key}.switch_time", "start_time <= switch_time <= end_time does not hold",
                      "start_time <= switch_time <= end_time")
        if kind == "table":
            times, values = out["times"], out["values"]
            if not times or len(times) != len(values):
                self.fail(f"{key}.values", f"{len(values)} values for {len(times)} times",
                          "as many values as times (at least one)")
            if any(b <= a for a, b in zip(times, times[1:])):
                self.fail(f"{key}.times", "not strictly increasing", "strictly increasing times")
        if kind == "joint-pd" and "feedforward" in body:
            out["feedforward"] = self.torque(f"{key}.feedforward", body["feedforward"], allow_pd=False)
        return out


# ---------------------------------------------------------------------------
# Public functions
# ---------------------------------------------------------------------------


def read_model_dict(d: Mapping, source: str = "<dict>") -> dict:
    """Validate a model dict and return it normalised (defaults filled in).

    Raises :class:`ModelFileError` naming ``source`` and the key.
    """
    return _Reader(source).document(d)


def _arm_class():
    import flexarm

    return flexarm.Arm


def _build_arm(d: dict, source: str):
    """Arm from a normalised dict (output of read_model_dict)."""
    from . import _core

    links = []
    for i, ld in enumerate(d["links"]):
        key = f"links[{i}]"
        try:
            if "section" in ld:
                s = ld["section"]
                bar = _core.Link.rectangular(ld["length"], s["width"], s["depth"], s["youngs_modulus"],
                                             s["density"], ld["modes"])
                rho, ei = bar.mass_per_length, bar.flexural_rigidity
            else:
                rho, ei = ld["mass_per_length"], ld["flexural_rigidity"]
            links.append(_core.Link(ld["length"], rho, ei, ld["modes"], ld.get("damping_ratio", 0.0),
                                    ld.get("tip_mass"), ld.get("tip_inertia")))
        except ValueError as err:  # the core's check, with the file's key in front
            raise ModelFileError(source, key, str(err)) from err
    hubs = [_core.Hub(h["mass"], h["inertia"], h["friction"]) for h in d["hubs"]]
    payload = _core.Payload(d["payload"]["mass"], d["payload"]["inertia"])
    try:
        return _arm_class()(links, hubs, payload, tuple(d["gravity"]))
    except ValueError as err:
        raise ModelFileError(source, "", str(err)) from err


def arm_from_dict(d: Mapping, source: str = "<dict>"):
    """Build an :class:`flexarm.Arm` from a model dict (the schema of this module).

    Torque and simulation entries, if present, are validated and ignored; use
    :func:`model_from_dict` to keep them.
    """
    return _build_arm(read_model_dict(d, source), source)


def _plain(x: Any) -> Any:
    return float(x)


def arm_to_dict(arm) -> dict:
    """The model dict of an arm: ``arm_from_dict(arm_to_dict(arm))`` rebuilds it.

    Links are written with ρ and EI (a `section` is not remembered); tip-body
    overrides only when the link has them.
    """
    links = []
    for link in arm.links:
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
        links.append(ld)
    hubs = [{"mass": _plain(h.mass), "inertia": _plain(h.inertia), "friction": _plain(h.friction)}
            for h in arm.hubs]
    p = arm.payload
    return {
        "gravity": [float(g) for g in arm.gravity],
        "links": links,
        "hubs": hubs,
        "payload": {"mass": _plain(p.mass), "inertia": _plain(p.inertia)},
    }


@dataclass
class ModelFile:
    """A loaded model: the arm plus the optional run settings of the file.

    ``torques``: the ``[[torques]]`` tables of the file (one
    ``{"type": ..., **parameters}`` per joint) or None; ``simulation``: dict
    with any of t_end, dt, method, q0, qd0;
    ``data``: the normalised dict (writable back with :meth:`to_toml`).
    """

    arm: Any
    name: str
    source: str
    description: str = ""
    torques: list[dict] | None = None
    simulation: dict = field(default_factory=dict)
    data: dict = field(default_factory=dict)

    def make_torques(self):
        """The torque input objects of the file's ``[[torques]]`` (None if absent)."""
        if self.torques is None:
            return None
        return make_torques(self.torques, self.source)

    def to_dict(self) -> dict:
        return copy.deepcopy(self.data)

    def to_toml(self, path: str | Path | None = None) -> str:
        text = dumps_toml(self.data)
        if path is not None:
            Path(path).write_text(text, encoding="utf-8")
        return text


def model_from_dict(d: Mapping, source: str = "<dict>", name: str | None = None) -> ModelFile:
    norm = read_model_dict(d, source)
    arm = _build_arm(norm, source)
    return ModelFile(
        arm=arm,
        name=norm.get("name") or name or Path(source).stem,
        source=source,
        description=norm.get("description", ""),
        torques=norm.get("torques"),
        simulation=dict(norm.get("simulation", {})),
        data=norm,
    )


def _read_toml(path: Path) -> dict:
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise ModelFileError(str(path), "", "no such file", "a path to a .toml model file or a preset name") from None
    except tomllib.TOMLDecodeError as err:
        raise ModelFileError(str(path), "", f"not valid TOML ({err})", "a TOML model file") from err


def load_model(path_or_preset: str | Path) -> ModelFile:
    """Load a model file, or a built-in preset by name (see ``flexarm presets``)."""
    from .presets import list_presets, preset_path

    p = Path(path_or_preset)
    if p.is_file():
        return model_from_dict(_read_toml(p), str(p))
    name = str(path_or_preset)
    if name in list_presets():
        pp = preset_path(name)
        return model_from_dict(_read_toml(pp), f"preset {name} ({pp.name})", name=name)
    raise ModelFileError(
        name, "", "no such file or preset",
        "a path to a .toml model file or one of the presets: " + ", ".join(list_presets()))


def load_arm(path: str | Path):
    """The :class:`flexarm.Arm` of a model file or preset."""
    return load_model(path).arm


def arm_to_toml(arm, path: str | Path | None = None) -> str:
    """TOML text of an arm (written to ``path`` too when given)."""
    text = dumps_toml(arm_to_dict(arm))
    if path is not None:
        Path(path).write_text(text, encoding="utf-8")
    return text


# ---------------------------------------------------------------------------
# Torque profiles from their table
# ---------------------------------------------------------------------------


def make_torque(spec: Mapping, source: str = "<torque>", key: str = "torques[0]"):
    """Torque input object from ``{"type": name, **parameters}`` (see :data:`TORQUE_TYPES`).

    The entries are checked here (errors name ``key``), then passed as
    keywords to the class in :mod:`flexarm` (``BangBang``, ``Step``, ...).
    """
    import flexarm

    spec = _Reader(source).torque(key, spec)
    return _torque_object(flexarm, spec, source, key)


def _torque_object(flexarm, spec: dict, source: str, key: str):
    cls_name = TORQUE_TYPES[spec["type"]][0]
    cls = getattr(flexarm, cls_name, None)
    if cls is None:
        raise ModelFileError(source, f"{key}.type", f"flexarm.{cls_name} is not available in this build",
                             "a flexarm with the simulation module")
    params = {k: v for k, v in spec.items() if k != "type"}
    if "feedforward" in params:
        params["feedforward"] = _torque_object(flexarm, params["feedforward"], source, f"{key}.feedforward")
    try:
        return cls(**params)
    except (TypeError, ValueError) as err:
        raise ModelFileError(source, key, f"{spec['type']}: {err}",
                             f"the parameters of flexarm.{cls_name}") from err


def make_torques(specs, source: str = "<torques>") -> list:
    """Torque input objects, one per joint, from a list of torque tables."""
    return [make_torque(t, source, f"torques[{i}]") for i, t in enumerate(specs)]


def parse_torque_option(text: str, source: str = "--torque", key: str = "torques[0]") -> dict:
    """Parse the CLI form ``TYPE[:key=value,key=value,...]`` into a torque table.

    Values are TOML values, e.g. ``bang-bang:amplitude=0.1,switch_time=0.5,end_time=1``
    or ``table:times=[0,1],values=[0,0.2]``. An inline table
    ``{type="step", amplitude=0.1}`` is accepted too.
    """
    text = text.strip()
    if text.startswith("{"):
        body = text
    else:
        kind, _, rest = text.partition(":")
        body = "{type = " + _toml_string(kind.strip()) + (", " + rest if rest.strip() else "") + "}"
    try:
        spec = tomllib.loads("t = " + body)["t"]
    except tomllib.TOMLDecodeError as err:
        raise ModelFileError(source, "", f"cannot parse {text!r} ({err})",
                             "TYPE:key=value,... with TOML values, e.g. "
                             "bang-bang:amplitude=0.1,switch_time=0.5,end_time=1") from err
    return _Reader(source).torque(key, spec)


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
