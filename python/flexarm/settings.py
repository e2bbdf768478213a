"""The one home of the simulation settings' defaults: :class:`flexarm.SimulationOptions`.

Entry points (``simulate``, ``simulate_batch``, ``track``, ``sweep``, the model file's
``[simulation]`` table, the CLI) take every setting with the sentinel :data:`DEFAULT` and read
the value from the bound C++ settings object, where each default and check is defined once.
"""
from __future__ import annotations

import operator
from typing import Any

from . import _core

__all__ = ["DEFAULT", "SimulationOptions", "default", "method_names", "resolve", "simulation_settings"]

SimulationOptions = _core.SimulationOptions
method_names = _core.method_names


class _Default:
    """Marks a setting left to the default of :class:`flexarm.SimulationOptions`."""

    _instance = None

    def __new__(cls):
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "DEFAULT"

    def __reduce__(self):
        return (_Default, ())


DEFAULT: Any = _Default()


def default(name: str):
    """The default of setting `name` (a field of :class:`flexarm.SimulationOptions`)."""
    if name not in SimulationOptions.fields():
        raise ValueError(f"{name!r} is not a simulation setting: expected one of {SimulationOptions.fields()}")
    return getattr(SimulationOptions(), name)


def resolve(**given) -> dict:
    """`given` with every :data:`DEFAULT` (or None for a setting that has no None meaning)
    replaced by the settings object's default."""
    defaults = SimulationOptions()
    return {name: (getattr(defaults, name) if value is DEFAULT else value) for name, value in given.items()}


def simulation_settings(**given) -> dict:
    """:func:`resolve` for the run settings of simulate and simulate_batch, converted to the
    types the core takes (ValueError naming the setting otherwise): record_every a whole number,
    method a name, rtol, atol, rho_inf numbers, check_stability a bool. The range checks are the
    settings object's own (done in C++)."""
    s = resolve(**given)
    if "record_every" in s:
        try:
            s["record_every"] = operator.index(s["record_every"])
        except TypeError:
            raise ValueError(f"record_every = {s['record_every']!r} is invalid: expected a whole number >= 1") from None
    if "method" in s and not isinstance(s["method"], str):
        raise ValueError(f"method = {s['method']!r} is invalid: expected one of {', '.join(map(repr, method_names()))}")
    for name in ("rtol", "atol", "rho_inf"):
        if name in s:
            try:
                s[name] = float(s[name])
            except (TypeError, ValueError):
                raise ValueError(f"{name} = {s[name]!r} is invalid: expected a number") from None
    if "check_stability" in s:
        s["check_stability"] = bool(s["check_stability"])
    return s
