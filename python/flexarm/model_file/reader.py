"""Reading a model document: one method per section, each checked against the schema.

:func:`read_model_dict` validates a whole document and returns it normalised
(defaults filled in); the sections are read in the order of the file: the
arm-wide keys, ``[[links]]``, ``[[hubs]]``, ``[payload]``, ``[[torques]]``,
``[simulation]``.
"""

from __future__ import annotations

from typing import Any, Mapping

from .schema import (
    DEFAULT_MODES,
    HUB_FIELDS,
    JOINT_FIELDS,
    LINK_FIELDS,
    PAYLOAD_FIELDS,
    SECTION_FIELDS,
    SIMULATION_FIELDS,
    TOP_FIELDS,
    TORQUE_TYPES,
)
from .validation import _Checker, _type_name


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
        t = self.table(key, raw)
        d = self.fields(key, t, HUB_FIELDS)
        if "joint" in t:  # an elastic joint (docs/theory.md §21)
            d["joint"] = self.fields(f"{key}.joint", self.table(f"{key}.joint", t["joint"]), JOINT_FIELDS)
            if d["joint"]["rotor"] not in ("reduced", "complete"):
                self.fail(f"{key}.joint.rotor", f"got {d['joint']['rotor']!r}", "'reduced' or 'complete'")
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
        if "tolerance" in d and not d["tolerance"] < 1.0:
            self.fail("simulation.tolerance", f"= {d['tolerance']!r}",
                      "a fraction of each signal's range below 1, e.g. 1e-3")
        return d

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
