"""The inputs of a sweep's runs as tables: torque inputs and joint motions.

The variants travel as model dicts (to worker threads and Dask processes), so
every input is written in the table form of :mod:`flexarm.model_file`
(``{"type": "bang-bang", "amplitude": ...}``) and rebuilt where it runs.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from .. import _core
from .addressing import _TRAJECTORY_COMMON, _TRAJECTORY_TYPES, _plain_value

def _profile_spec(entry: Any, key: str, t_end: float | None, dt: float | None, record_every: int) -> dict | None:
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
        return {"type": "table", "times": _plain_value(entry.times), "values": _plain_value(entry.values)}
    if isinstance(entry, _core.JointPD):
        spec = {"type": "joint-pd", "kp": entry.kp, "kd": entry.kd, "target": entry.target}
        if entry.feedforward is not None:
            spec["feedforward"] = _torque_spec(entry.feedforward, f"{key}.feedforward", t_end, dt, record_every)
        if entry.joint is not None:
            spec["joint"] = int(entry.joint)
        return spec
    return None


def _sampled_spec(entry: Any, t_end: float | None, dt: float | None, record_every: int) -> dict | None:
    """Torques sampled at the output times as a table (None: not such an array)."""
    if isinstance(entry, (list, np.ndarray)):
        values = np.asarray(entry, dtype=float)
        if values.ndim == 1 and t_end is not None and dt is not None:
            times = _core.output_times(float(t_end), float(dt), int(record_every))
            if values.shape[0] == times.shape[0]:
                # simulate() interpolates sampled torques linearly between the output times: the same Table.
                return {"type": "table", "times": _plain_value(times), "values": _plain_value(values)}
    return None


def _torque_spec(entry: Any, key: str, t_end: float | None, dt: float | None, record_every: int) -> dict:
    """One joint's torque input as a torque table of the model-file schema."""
    if isinstance(entry, Mapping):
        return _plain_value(dict(entry))
    if isinstance(entry, (int, float, np.number)) and not isinstance(entry, bool):
        return {"type": "constant", "value": float(entry)}
    spec = _profile_spec(entry, key, t_end, dt, record_every)
    if spec is None:
        spec = _sampled_spec(entry, t_end, dt, record_every)
    if spec is not None:
        return spec
    if callable(entry):
        raise ValueError(f"{key} is a Python callable: a sweep needs torque inputs that can be named and sent "
                         "to worker threads and processes (Constant, Step, BangBang, Sine, Table, JointPD, "
                         "a number, a torque table dict or an array at the output times)")
    raise ValueError(f"{key} = {entry!r} is invalid: expected a number, a profile (Constant, Step, BangBang, "
                     "Sine, Table, JointPD), a torque table dict or an array of torques at the output times")


def _torque_specs(torques: Any, n_links: int, t_end, dt, record_every) -> list[dict]:
    if isinstance(torques, np.ndarray) and torques.ndim == 2:
        return [_torque_spec(torques[:, j], f"torques[{j}]", t_end, dt, record_every) for j in range(torques.shape[1])]
    if callable(torques) and not isinstance(torques, (list, tuple)) and not hasattr(torques, "breakpoints"):
        raise ValueError("torques is a Python callable f(t, q, qd): a sweep needs torque inputs that can be "
                         "named and sent to worker threads and processes; give one profile per joint")
    if isinstance(torques, (str, bytes, Mapping)) or not isinstance(torques, (Sequence, np.ndarray)):
        raise ValueError(f"torques = {torques!r} is invalid: expected a list with one entry per joint ({n_links})")
    if len(torques) != n_links:
        raise ValueError(f"torques has {len(torques)} entries: expected one per joint ({n_links})")
    return [_torque_spec(e, f"torques[{i}]", t_end, dt, record_every) for i, e in enumerate(torques)]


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


def _build_trajectory(spec: Mapping):
    kind = spec.get("type")
    fields = _TRAJECTORY_TYPES.get(kind)
    if fields is None:
        raise ValueError(f"trajectory.type = {kind!r} is invalid: expected one of " + ", ".join(_TRAJECTORY_TYPES))
    unknown = sorted(set(spec) - set(fields) - set(_TRAJECTORY_COMMON))
    if unknown:
        raise ValueError(f"trajectory.{unknown[0]} is not a field of a {kind} joint trajectory; expected "
                         + ", ".join(fields))
    args = {k: spec[k] for k in fields if k in spec}
    if kind == "rest-to-rest":
        return _core.JointTrajectory.rest_to_rest(**args)
    if kind == "via-points":
        return _core.JointTrajectory.via_points(**args)
    return _core.JointTrajectory(**args)

