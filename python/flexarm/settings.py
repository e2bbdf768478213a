"""The one home of the simulation settings' defaults: :class:`flexarm.SimulationOptions`.

Entry points (``simulate``, ``simulate_batch``, ``track``, ``sweep``, the model file's
``[simulation]`` table, the CLI) take every setting with the sentinel :data:`DEFAULT` and read
the value from the bound C++ settings object, where each default and check is defined once.
"""
from __future__ import annotations

from typing import Any

from . import _core

__all__ = ["DEFAULT", "SimulationOptions", "default", "method_names", "resolve"]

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
