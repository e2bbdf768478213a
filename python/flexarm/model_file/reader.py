"""Reading a model document: one method per section, each checked against the schema.

:func:`read_model_dict` validates a whole document and returns it normalised
(defaults filled in); the sections are read in the order of the file: the
arm-wide keys, ``[[links]]``, ``[[hubs]]``, ``[payload]``, ``[[torques]]``,
``[simulation]``.
"""

from __future__ import annotations

import re
from typing import Any, Mapping

from .. import _core
from .schema import (
    DEFAULT_MODES,
    HUB_FIELDS,
    JOINT_FIELDS,
    LINK_FIELDS,
    PAYLOAD_FIELDS,
    ROTOR_MODELS,
    SECTION_FIELDS,
    SIMULATION_FIELDS,
    TOP_FIELDS,
    TORQUE_TYPES,
)
from .validation import _Checker, _type_name


# The form of the core's errors: "<field> = <value> is invalid: expected <what>".
_CORE_ERROR = re.compile(r"(\w+) = (.*?) is invalid: expected (.*)", re.S)


class _Reader(_Checker):
    """Validates one document against the schema; `source` names it in errors."""

    def document(self, raw: Any) -> dict:
        top = self.table("", raw) if not isinstance(raw, Mapping) else dict(raw)
        d = self.arm_wide(top)
        default_modes = d.pop("modes", DEFAULT_MODES)
        d["links"] = self.links(top, default_modes)
        n = len(d["links"])
        d["hubs"] = self.hubs(top, n)
        d["payload"] = self.payload(top)
        if "torques" in top:
            d["torques"] = self.torques(top["torques"], n)
        if "simulation" in top:
            d["simulation"] = self.simulation(top["simulation"])
        return d

    # -- sections ------------------------------------------------------------

    def arm_wide(self, top: Mapping) -> dict:
        """The keys that apply to the whole arm (name, description, gravity, the default `modes`)."""
        return self.fields("", top, TOP_FIELDS)

    def links(self, top: Mapping, default_modes: int) -> list[dict]:
        links = top["links"]
        if not isinstance(links, list) or not links:
            got = "an empty array" if isinstance(links, list) else _type_name(links)
            self.fail("links", f"got {got}", "a non-empty array of tables [[links]]")
        return [self.link(f"links[{i}]", l, default_modes) for i, l in enumerate(links)]

    def link(self, key: str, raw: Any, default_modes: int) -> dict:
        t = self.table(key, raw)
        d = self.fields(key, t, LINK_FIELDS)
        d.setdefault("modes", default_modes)
        if "section" in t:
            d["section"] = self.section(key, t["section"], d)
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

    def section(self, key: str, raw: Any, link: Mapping) -> dict:
        """The rectangular `section` of the link at `key` (instead of its ρ and EI)."""
        sec = self.table(f"{key}.section", raw)
        s = self.fields(f"{key}.section", sec, SECTION_FIELDS)
        for k in ("mass_per_length", "flexural_rigidity"):
            if k in link:
                self.fail(f"{key}.{k}", "given together with `section`",
                          "either `section` or mass_per_length and flexural_rigidity")
        return s

    def hubs(self, top: Mapping, n: int) -> list[dict]:
        if "hubs" not in top:
            return [self.fields(f"hubs[{i}]", {}, HUB_FIELDS) for i in range(n)]
        hubs = top["hubs"]
        if not isinstance(hubs, list):
            self.fail("hubs", f"got {_type_name(hubs)}", f"an array of {n} tables [[hubs]]")
        if len(hubs) != n:
            self.fail("hubs", f"got {len(hubs)} hubs for {n} links", f"one [[hubs]] table per link ({n})")
        return [self.hub(f"hubs[{i}]", h) for i, h in enumerate(hubs)]

    def hub(self, key: str, raw: Any) -> dict:
        """One [[hubs]] table; its optional `joint` table makes the joint elastic.

        The joint sits inside its hub's table, so a joint for a hub (a link)
        that does not exist cannot be written.
        """
        t = self.table(key, raw)
        d = self.fields(key, t, HUB_FIELDS)
        if "joint" in t:
            d["joint"] = self.joint(f"{key}.joint", t["joint"])
        return d

    def joint(self, key: str, raw: Any) -> dict:
        """The elastic joint of one hub (docs/theory.md §21)."""
        d = self.fields(key, self.table(key, raw), JOINT_FIELDS)
        if d["rotor"] not in ROTOR_MODELS:
            self.fail(f"{key}.rotor", f"got {d['rotor']!r}", "'reduced' or 'complete'")
        return d

    def payload(self, top: Mapping) -> dict:
        return self.fields("payload", self.table("payload", top.get("payload", {})), PAYLOAD_FIELDS)

    def torques(self, tq: Any, n: int) -> list[dict]:
        if not isinstance(tq, list) or len(tq) != n:
            got = f"{len(tq)} tables" if isinstance(tq, list) else _type_name(tq)
            self.fail("torques", f"got {got} for {n} joints", f"one [[torques]] table per joint ({n})")
        return [self.torque(f"torques[{i}]", t) for i, t in enumerate(tq)]

    def simulation(self, raw: Any) -> dict:
        d = self.fields("simulation", self.table("simulation", raw), SIMULATION_FIELDS)
        if "dt" in d and "tolerance" in d:
            self.fail("simulation.tolerance", "given together with simulation.dt",
                      "one of them: dt for a fixed step, tolerance for an accuracy target (the step chosen)")
        self.check_settings(d)
        return d

    def check_settings(self, d: Mapping) -> None:
        """The [simulation] values through the one settings object's own checks
        (flexarm.SimulationOptions.check): an error names simulation.<field>."""
        options = _core.SimulationOptions()
        try:
            for name, value in d.items():
                if name in ("q0", "qd0"):  # their length is the arm's business (checked by simulate)
                    continue
                if name == "method" and value == "auto":
                    options.auto_method = True
                    continue
                setattr(options, name, value)
            options.check()
        except (ValueError, TypeError) as err:
            match = _CORE_ERROR.match(str(err))
            if match is None:
                self.fail("simulation", str(err))
            name, got, expected = match.groups()
            if name == "tolerance":  # a model file gives dt for a fixed step, not tolerance = 0
                expected = expected.replace("), or 0 for a fixed dt", "; for a fixed step give dt instead)")
            self.fail(f"simulation.{name}", f"got {got}", expected)

    # -- one torque table ----------------------------------------------------

    def torque(self, key: str, raw: Any, allow_pd: bool = True) -> dict:
        t = self.table(key, raw)
        kind = self.torque_type(key, t, allow_pd)
        params = TORQUE_TYPES[kind][1]
        body = {k: v for k, v in t.items() if k != "type"}
        for k in body:
            if k not in params:
                self.fail(f"{key}.{k}", f"unknown parameter of {kind}", "one of " + ", ".join(params))
        out = {"type": kind}
        out.update(self.fields(key, body, params))
        self.check_torque(key, kind, out)
        if kind == "joint-pd" and "feedforward" in body:
            out["feedforward"] = self.torque(f"{key}.feedforward", body["feedforward"], allow_pd=False)
        return out

    def torque_type(self, key: str, t: Mapping, allow_pd: bool) -> str:
        names = [k for k in TORQUE_TYPES if allow_pd or k != "joint-pd"]
        if "type" not in t:
            self.fail(f"{key}.type", "missing", "one of " + ", ".join(names))
        kind = t["type"]
        if kind not in names:
            self.fail(f"{key}.type", f"got {_type_name(kind)}", "one of " + ", ".join(names))
        return kind

    def check_torque(self, key: str, kind: str, out: Mapping) -> None:
        """The checks across the parameters of a bang-bang or a table."""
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


def read_model_dict(d: Mapping, source: str = "<dict>") -> dict:
    """Validate a model dict and return it normalised (defaults filled in).

    Raises :class:`ModelFileError` naming ``source`` and the key.
    """
    return _Reader(source).document(d)


def read_simulation(table: Mapping, source: str = "<simulation>") -> dict:
    """Validate a ``[simulation]`` table alone (the schema and ``SimulationOptions.check()``) and
    return it normalised. Raises :class:`ModelFileError` naming ``simulation.<field>``."""
    return _Reader(source).simulation(table)
