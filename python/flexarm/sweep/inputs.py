"""The inputs of a sweep's runs as tables: torque inputs and joint motions.

The variants travel as model dicts (to worker threads and Dask processes), so
every input is written in the table form of :mod:`flexarm.model_file`
(``{"type": "bang-bang", "amplitude": ...}``) and rebuilt where it runs
(:func:`_build_torques`). Two inputs of :func:`flexarm.simulate` have no
model-file table; a sweep writes them as

- a :class:`flexarm.Shaped` profile: ``{"type": "shaped", "times": [...],
  "amplitudes": [...], "base": <its profile's table>}`` (the shaper's impulses);
- a :class:`flexarm.JointPD` whose target is a time profile or a
  :class:`flexarm.JointTrajectory`: ``"target"`` is then that profile's table, or
  the joint motion's table (``{"type": "knots", ...}``, as ``joint_trajectory``).
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from .. import _core
from ..model_file import TORQUE_TYPES, make_torque
from ..model_file.schema import Field, ModelFileError
from ..model_file.validation import _Checker
from .addressing import _TRAJECTORY_COMMON, _TRAJECTORY_TYPES, _plain_value

# The fields of a "shaped" torque table (not in the model-file schema: see the module docstring).
_SHAPED_FIELDS = {"times": Field("float_list", "s", required=True),
                  "amplitudes": Field("float_list", "", required=True),
                  "base": Field("table", required=True, doc="the table of the shaped profile")}
# The torque tables a time profile may be (a JointPD's feed-forward and target, a shaped profile's base).
_PROFILE_TYPES = tuple(k for k in TORQUE_TYPES if k != "joint-pd") + ("shaped",)


def _profile_spec(entry: Any, key: str, settings: Mapping) -> dict | None:
    """The table of a torque profile object of the core (Constant, Step, ...); None for anything else."""
    if isinstance(entry, _core.Constant):
        return {"type": "constant", "value": entry.value}
    if isinstance(entry, _core.Step):
        return {"type": "step", "amplitude": entry.amplitude, "time": entry.time}
    if isinstance(entry, _core.BangBang):
        return {"type": "bang-bang", "amplitude": entry.amplitude, "switch_time": entry.switch_time,
                "end_time": entry.end_time, "start_time": entry.start_time}
    if isinstance(entry, _core.Sine):
        return {"type": "sine", "amplitude": entry.amplitude, "frequency_hz": entry.frequency_hz,
                "phase": entry.phase, "offset": entry.offset}
    if isinstance(entry, _core.Table):
        spec = {"type": "table", "times": _plain_value(entry.times), "values": _plain_value(entry.values)}
        if entry.hold:  # zero-order hold (the schema's default, linear, is left out)
            spec["hold"] = True
        return spec
    if isinstance(entry, _core.Shaped):
        return {"type": "shaped", "times": _plain_value(entry.times), "amplitudes": _plain_value(entry.amplitudes),
                "base": _torque_spec(entry.base, f"{key}.base", settings)}
    if isinstance(entry, _core.JointPD):
        spec = {"type": "joint-pd", "kp": entry.kp, "kd": entry.kd, "target": _target_spec(entry.target, key, settings)}
        if entry.feedforward is not None:
            spec["feedforward"] = _torque_spec(entry.feedforward, f"{key}.feedforward", settings)
        if entry.joint is not None:
            spec["joint"] = int(entry.joint)
        return spec
    return None


def _target_spec(target: Any, key: str, settings: Mapping) -> float | dict:
    """A JointPD's target: an angle, the table of a time profile or of a JointTrajectory."""
    if isinstance(target, _core.JointTrajectory):
        return _trajectory_spec(target)
    if isinstance(target, (int, float)):
        return float(target)
    spec = _profile_spec(target, f"{key}.target", settings)
    if spec is None:
        raise ValueError(f"{key}.target = {target!r} is invalid: expected an angle [rad], a time profile "
                         "(Constant, Step, BangBang, Sine, Table, Shaped) or a JointTrajectory")
    return spec


def _sampled_spec(entry: Any, key: str, settings: Mapping) -> dict | None:
    """Torques sampled at the output times of the runs as a table (None: not such an array).

    The output times are those of simulate() with the base's settings: every record_every-th step
    of dt, or in the tolerance mode (no dt) every output spacing (:func:`flexarm._core.output_spacing`
    of output_dt; docs/theory.md §11.1).
    """
    if not isinstance(entry, (list, np.ndarray)):
        return None
    values = np.asarray(entry, dtype=float)
    if values.ndim != 1:
        return None
    t_end = settings.get("t_end")
    if t_end is None:
        raise ValueError(f"{key} is an array of torques at the output times, which need t_end: give t_end= "
                         "(or a model file with [simulation] t_end)")
    if settings.get("dt") is not None:
        times = _core.output_times(float(t_end), float(settings["dt"]), int(settings.get("record_every", 1)))
        grid = "see flexarm.output_times(t_end, dt, record_every)"
    else:
        spacing = _core.output_spacing(float(t_end), float(settings.get("output_dt", 0.0)))
        times = _core.output_times(float(t_end), spacing)
        grid = f"the tolerance mode's output times, flexarm.output_times(t_end, {spacing!r})"
    if values.shape[0] != times.shape[0]:
        raise ValueError(f"{key} has {values.shape[0]} samples: an array of torques must have one sample per "
                         f"output time ({times.shape[0]} here: {grid})")
    # simulate() interpolates sampled torques linearly between the output times: the same Table.
    return {"type": "table", "times": _plain_value(times), "values": _plain_value(values)}


def _torque_spec(entry: Any, key: str, settings: Mapping) -> dict:
    """One joint's torque input as a torque table of the model-file schema (or of the module docstring)."""
    if isinstance(entry, Mapping):
        return _plain_value(dict(entry))
    if isinstance(entry, (int, float, np.number)) and not isinstance(entry, bool):
        return {"type": "constant", "value": float(entry)}
    spec = _profile_spec(entry, key, settings)
    if spec is None:
        spec = _sampled_spec(entry, key, settings)
    if spec is not None:
        return spec
    if callable(entry):
        raise ValueError(f"{key} is a Python callable: a sweep needs torque inputs that can be named and sent "
                         "to worker threads and processes (Constant, Step, BangBang, Sine, Table, Shaped, JointPD, "
                         "a number, a torque table dict or an array at the output times)")
    raise ValueError(f"{key} = {entry!r} is invalid: expected a number, a profile (Constant, Step, BangBang, "
                     "Sine, Table, Shaped, JointPD), a torque table dict or an array of torques at the output times")


def _torque_specs(torques: Any, n_links: int, settings: Mapping) -> list[dict]:
    """The torque tables of `torques`; settings: the base's run settings (t_end, dt, ... of sampled torques)."""
    if isinstance(torques, np.ndarray) and torques.ndim == 2:
        return [_torque_spec(torques[:, j], f"torques[{j}]", settings) for j in range(torques.shape[1])]
    if callable(torques) and not isinstance(torques, (list, tuple)) and not hasattr(torques, "breakpoints"):
        raise ValueError("torques is a Python callable f(t, q, qd): a sweep needs torque inputs that can be "
                         "named and sent to worker threads and processes; give one profile per joint")
    if isinstance(torques, (str, bytes, Mapping)) or not isinstance(torques, (Sequence, np.ndarray)):
        raise ValueError(f"torques = {torques!r} is invalid: expected a list with one entry per joint ({n_links})")
    if len(torques) != n_links:
        raise ValueError(f"torques has {len(torques)} entries: expected one per joint ({n_links})")
    return [_torque_spec(e, f"torques[{i}]", settings) for i, e in enumerate(torques)]


def _build_torques(specs: Any, n_links: int, source: str) -> list:
    """The torque objects of a variant from its torque tables (checked as a model file's; errors name the key)."""
    if not isinstance(specs, list) or len(specs) != n_links:
        got = f"{len(specs)} tables" if isinstance(specs, list) else repr(specs)
        raise ModelFileError(source, "torques", f"got {got} for {n_links} joints",
                             f"one torque table per joint ({n_links})")
    return [_build_torque(spec, source, f"torques[{i}]") for i, spec in enumerate(specs)]


def _build_torque(spec: Any, source: str, key: str, kinds: Sequence[str] | None = None):
    """One torque object from its table; kinds: the types allowed there (None: any torque input)."""
    kind = spec.get("type") if isinstance(spec, Mapping) else None
    if kinds is not None and isinstance(spec, Mapping) and kind not in kinds:
        raise ModelFileError(source, f"{key}.type", f"got {kind!r}", "one of " + ", ".join(kinds))
    if kind == "shaped":
        return _build_shaped(spec, source, key)
    if kind == "joint-pd":
        return _build_joint_pd(spec, source, key)
    return make_torque(spec, source, key)


def _build_shaped(spec: Mapping, source: str, key: str):
    checker = _Checker(source)
    body = checker.fields(key, {k: v for k, v in spec.items() if k != "type"}, _SHAPED_FIELDS)
    base = _build_torque(checker.table(f"{key}.base", spec["base"]), source, f"{key}.base", _PROFILE_TYPES)
    try:
        shaper = _core.InputShaper.from_impulses(body["times"], body["amplitudes"])
    except (TypeError, ValueError) as err:
        raise ModelFileError(source, key, f"shaped: {err}",
                             "impulse times >= 0, strictly increasing, and amplitudes summing to 1") from err
    return shaper.shape(base)


def _build_joint_pd(spec: Mapping, source: str, key: str):
    target, feedforward = spec.get("target", 0.0), spec.get("feedforward")
    # kp, kd, joint and an angle target: the schema's checks
    plain = {k: v for k, v in spec.items() if k != "feedforward" and not (k == "target" and isinstance(v, Mapping))}
    pd_ = make_torque(plain, source, key)
    if isinstance(target, Mapping):
        if target.get("type") in _TRAJECTORY_TYPES:
            target = _build_trajectory(target, f"{key}.target")
        else:
            target = _build_torque(target, source, f"{key}.target", _PROFILE_TYPES + tuple(_TRAJECTORY_TYPES))
    else:
        target = pd_.target
    if feedforward is not None:
        feedforward = _build_torque(feedforward, source, f"{key}.feedforward", _PROFILE_TYPES)
    try:
        return _core.JointPD(pd_.kp, pd_.kd, target, feedforward, pd_.joint)
    except (TypeError, ValueError) as err:
        raise ModelFileError(source, key, f"joint-pd: {err}", "the parameters of flexarm.JointPD") from err


def _trajectory_spec(jt: Any) -> dict:
    if isinstance(jt, Mapping):
        spec = _plain_value(dict(jt))
        if spec.get("type") not in _TRAJECTORY_TYPES:
            raise ValueError(f"joint_trajectory.type = {spec.get('type')!r} is invalid: expected one of "
                             + ", ".join(_TRAJECTORY_TYPES))
        return spec
    if isinstance(jt, _core.JointTrajectory):
        return {"type": "knots", "times": _plain_value(jt.times), "positions": _plain_value(jt.positions),
                "velocities": _plain_value(jt.velocities), "accelerations": _plain_value(jt.accelerations),
                "interpolation": jt.interpolation}
    raise ValueError(f"joint_trajectory = {jt!r} is invalid: expected a flexarm.JointTrajectory or a dict "
                     "{'type': 'rest-to-rest', 'start': [...], 'end': [...], 'duration': ...}")


def _build_trajectory(spec: Mapping, key: str = "trajectory"):
    """The JointTrajectory of a joint motion's table (key: its name in errors)."""
    kind = spec.get("type")
    fields = _TRAJECTORY_TYPES.get(kind)
    if fields is None:
        raise ValueError(f"{key}.type = {kind!r} is invalid: expected one of " + ", ".join(_TRAJECTORY_TYPES))
    unknown = sorted(set(spec) - set(fields) - set(_TRAJECTORY_COMMON))
    if unknown:
        raise ValueError(f"{key}.{unknown[0]} is not a field of a {kind} joint trajectory; expected "
                         + ", ".join(fields))
    args = {k: spec[k] for k in fields if k in spec}
    if kind == "rest-to-rest":
        return _core.JointTrajectory.rest_to_rest(**args)
    if kind == "via-points":
        return _core.JointTrajectory.via_points(**args)
    return _core.JointTrajectory(**args)

