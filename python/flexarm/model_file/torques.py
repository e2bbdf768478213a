"""Torque input objects from their tables, and the command-line form of a torque table."""

from __future__ import annotations

import tomllib
from typing import Mapping

from .. import _core
from .reader import _Reader
from .schema import TORQUE_TYPES, ModelFileError
from .writer import _toml_string

def make_torque(spec: Mapping, source: str = "<torque>", key: str = "torques[0]"):
    """Torque input object from ``{"type": name, **parameters}`` (see :data:`TORQUE_TYPES`).

    The entries are checked here (errors name ``key``), then passed as
    keywords to the class of the C++ core (``flexarm.BangBang``, ``flexarm.Step``, ...).
    """
    spec = _Reader(source).torque(key, spec)
    return _torque_object(spec, source, key)


def _torque_object(spec: dict, source: str, key: str):
    cls_name = TORQUE_TYPES[spec["type"]][0]
    cls = getattr(_core, cls_name)
    params = {k: v for k, v in spec.items() if k != "type"}
    if "feedforward" in params:
        params["feedforward"] = _torque_object(params["feedforward"], source, f"{key}.feedforward")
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

