"""The one home of the simulation settings' defaults: :class:`flexarm.SimulationOptions`.

Entry points (``simulate``, ``simulate_batch``, ``track``, ``sweep``, the model file's
``[simulation]`` table, the CLI) take every setting with the sentinel :data:`DEFAULT` and read
the value from the bound C++ settings object, where each default and check is defined once.
"""
from __future__ import annotations

import operator
from typing import Any

import numpy as np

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
    method a name, rtol, atol, rho_inf numbers, check_stability and clip_torques bools. The range checks are the
    settings object's own (done in C++).

    With ``tolerance`` among the settings (and ``dt`` the fixed step or None), the mode is chosen
    too: a dt is the fixed-step mode (tolerance 0; output_dt refused); no dt is the tolerance mode
    (tolerance :data:`flexarm._core.default_tolerance` unless given; record_every refused;
    method ``"auto"`` unless given). dt and tolerance together are refused. ``dt`` is not returned."""
    for name in ("method", "tolerance", "output_dt"):
        if name in given and given[name] is None:
            given[name] = DEFAULT
    mode = "tolerance" in given
    if mode:
        dt = given.pop("dt", None)
        raw = dict(given)
    s = resolve(**given)
    if "record_every" in s:
        try:
            s["record_every"] = operator.index(s["record_every"])
            if not 1 <= s["record_every"] < 2**31:
                raise TypeError
        except TypeError:
            raise ValueError(f"record_every = {s['record_every']!r} is invalid: expected a whole number from 1 to "
                             "2**31 - 1") from None
    if "method" in s and not isinstance(s["method"], str):
        raise ValueError(f"method = {s['method']!r} is invalid: expected one of {', '.join(map(repr, method_names()))}")
    for name in ("rtol", "atol", "rho_inf"):
        if name in s:
            try:
                s[name] = float(s[name])
            except (TypeError, ValueError):
                raise ValueError(f"{name} = {s[name]!r} is invalid: expected a number") from None
    if "tangent" in s and s["tangent"] not in ("exact", "modified"):
        raise ValueError(f"tangent = {s['tangent']!r} is invalid: expected 'exact' (the default) or 'modified'")
    if "check_stability" in s:
        s["check_stability"] = bool(s["check_stability"])
    if "clip_torques" in s:
        if not isinstance(s["clip_torques"], (bool, np.bool_)):
            raise ValueError(f"clip_torques = {s['clip_torques']!r} is invalid: expected True or False")
        s["clip_torques"] = bool(s["clip_torques"])
    for name in ("angle_floor", "length_floor", "torque_floor"):
        if name in s:
            s[name] = _positive(name, s[name])
    for name in ("monitor_interval", "max_steps", "threads"):
        if name in s:
            s[name] = _whole(name, s[name])
    if mode:
        _tolerance_mode(s, raw, dt)
    return s


def _tolerance_mode(s: dict, raw: dict, dt) -> None:
    """Sets s["tolerance"], s["output_dt"] (0, 0 in the fixed-step mode) and, in the tolerance mode
    without a method, s["method"] = "auto"; raw holds the settings as given (DEFAULT: left out)."""
    tolerance, output_dt = raw["tolerance"], raw.get("output_dt", DEFAULT)
    if dt is not None and tolerance is not DEFAULT:
        raise ValueError(f"dt = {dt!r} and tolerance = {tolerance!r} are both given: pass dt for a fixed step "
                         "or tolerance for an accuracy target (the step is then chosen), not both")
    if dt is not None:
        if output_dt is not DEFAULT:
            raise ValueError(f"output_dt = {output_dt!r} is only used with a tolerance: with a fixed dt the "
                             "output spacing is record_every * dt")
        s["tolerance"], s["output_dt"] = 0.0, 0.0
        return
    if s.get("record_every", 1) != 1:
        raise ValueError(f"record_every = {s['record_every']!r} is only used with a fixed dt: with a tolerance the "
                         "output spacing is output_dt")
    tol = _core.default_tolerance if tolerance is DEFAULT else tolerance
    try:
        tol = float(tol)
    except (TypeError, ValueError):
        tol = float("nan")
    if not tol > 0.0:
        raise ValueError(f"tolerance = {tolerance!r} is invalid: expected a relative accuracy in "
                         f"[{_core.minimum_tolerance:g}, 1), e.g. 1e-3 (0.1 % of each signal's range)")
    s["tolerance"] = tol
    s["output_dt"] = 0.0 if output_dt is DEFAULT else _positive("output_dt", output_dt)
    if raw.get("method", DEFAULT) is DEFAULT:
        s["method"] = "auto"


def _positive(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = float("nan")
    if not v > 0.0:
        raise ValueError(f"{name} = {value!r} is invalid: expected a number > 0")
    return v


def _whole(name: str, value) -> int:
    low, top = (1, 2**62) if name == "max_steps" else (0, 2**31 - 1)  # the core's long and int
    try:
        v = operator.index(value)
    except TypeError:
        v = -1
    if not low <= v <= top:
        raise ValueError(f"{name} = {value!r} is invalid: expected a whole number from {low} to {top}")
    return v
