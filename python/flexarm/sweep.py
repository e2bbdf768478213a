"""Parameter sweeps: many variants of one arm, simulated and reduced to metrics.

:func:`sweep` builds one *variant* per combination of parameter values, runs
each (a simulation under joint torques, or flexible inverse dynamics along a
prescribed joint motion), reduces every run to a few numbers (the metrics) and
returns a :class:`pandas.DataFrame` with one row per variant.

Parameters are addressed by name on the dictionary form of the model (the
schema of :mod:`flexarm.model_file`): ``"payload.mass"``,
``"links[1].flexural_rigidity"``, ``"hubs[0].inertia"``, ``"gravity[1]"``,
``"modes"`` (every link) or ``"links[1].modes"``, the torque inputs
``"torques[0].amplitude"``, ``"torques[1].switch_time"``, the run settings
``"dt"``, ``"t_end"``, ``"method"`` (aliases of ``"simulation.dt"`` …), and
for tracking sweeps the joint motion ``"trajectory.duration"``,
``"trajectory.end[1]"``.

Work is split into chunks of variants. The local backend (default) runs each
chunk as one :func:`flexarm.simulate_batch` call on the C++ thread pool (every
core, GIL released); the Dask backend (``client=`` a
:class:`distributed.Client`) submits the chunks to the cluster, where each
worker rebuilds the arms from their dictionaries and runs the same chunk
function, so both backends give bit-identical numbers. No physics here: the
arms, the integration and the frequencies all come from the C++ core.

Metrics (``metrics=``; names with an optional ``[i]`` selecting link or joint
``i``; all in SI units). ``t_u`` is the *end of the input*: for a simulation
the latest breakpoint of the torque profiles (``BangBang.end_time``,
``Step.time``, the last time of a ``Table``, the feed-forward of a
``JointPD``; 0 for ``Constant`` and ``Sine``), for tracking the end time of
the joint trajectory; ``input_end=`` overrides it. ``w_i(t)`` is the tip
deflection of link i, ``s(t) = max_i |w_i(t)|`` (or ``|w_i(t)|`` with
``[i]``).

- ``peak_tip_deflection[i]``: ``max_t s(t)`` over the whole run [m].
- ``residual_vibration[i]``: ``max s(t)`` over the samples with ``t >= t_u``
  [m] (NaN when the run ends before ``t_u``).
- ``settling_time[i]``: the smallest ``T >= 0`` such that ``s(t) <= tol`` at
  every sample with ``t >= t_u + T`` [s], with ``tol = settling_tolerance``
  [m] if given, else ``settling_fraction`` (default 0.02) times the peak tip
  deflection of the same signal; measured on the sample grid (``T`` is a
  sample time minus ``t_u``). NaN when the last sample still exceeds ``tol``
  (not settled within the run).
- ``peak_torque[i]``: ``max_t |τ_i(t)|`` [N m] (without ``[i]``: over all joints).
- ``dominant_frequency[i]``: the frequency [Hz] of the highest peak of the
  amplitude spectrum of ``w_i(t) − mean`` over ``t >= t_u`` (Hann window,
  zero-padded to 8× the next power of two, Gaussian interpolation of the
  peak; link i = the last link without ``[i]``). NaN with fewer than 16
  residual samples or a zero signal.
- ``final_hub_angle[i]``: ``θ_i(t_end)`` [rad] (without ``[i]``: joint 0).
- ``locked_frequencies[k]`` / ``free_frequencies[k]``: the natural
  frequencies [Hz] of the variant in the straight configuration q = 0, joints
  locked / free (:meth:`flexarm.Arm.natural_frequencies`), ascending; without
  ``[k]`` one column per frequency (NaN where a variant has fewer). These need
  no run: a sweep whose metrics are all frequencies simulates nothing.
- a callable ``f(run) -> float`` (``run`` a :class:`flexarm.Trajectory`, with
  ``run.arm`` the variant's arm), named by its ``__name__`` or by the key of a
  ``metrics`` dict.

Failures: a variant whose value is invalid (a negative mass), whose step is
above the stability limit, whose state diverges, or whose metric raises, gets
the message in its ``error`` column and NaN metrics; the sweep goes on. A key
that addresses nothing (``"payload.mas"``, ``"links[5].length"``) or an
unknown metric raises :class:`ValueError` naming it before anything runs.

Checkpoints (``checkpoint="sweep.parquet"`` or ``".npz"``): finished chunks are
written to the file as they complete (at most every ``checkpoint_interval``
seconds, always on the way out, also on Ctrl-C); each row is keyed by
``case_id``, a hash of the variant's full model, inputs and settings. A rerun
with the same file skips the variants already there (including failed ones,
unless ``retry_failed=True``); failures of the machinery itself (a Dask worker
lost) are not written, so a rerun retries them. Parquet needs pyarrow (the
``parquet`` extra); without it the checkpoint is written as NPZ beside the
requested path, with a warning.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import os
import re
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from os import PathLike
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from . import _core
from .model_file import (
    HUB_FIELDS,
    LINK_FIELDS,
    PAYLOAD_FIELDS,
    SECTION_FIELDS,
    SIMULATION_FIELDS,
    TOP_FIELDS,
    TORQUE_TYPES,
    ModelFile,
    arm_to_dict,
    load_model,
    model_from_dict,
    read_model_dict,
)

__all__ = ["sweep", "expand_variations", "read_checkpoint", "METRICS"]

#: Built-in metrics: name → one-line description (see the module docstring).
METRICS: dict[str, str] = {
    "peak_tip_deflection": "max over the run of |w_i(l_i)| [m] (max over links, or link [i])",
    "residual_vibration": "max |w_i(l_i)| after the end of the input t_u [m]",
    "settling_time": "time after t_u until |w_i(l_i)| stays within the tolerance [s] (NaN: not settled)",
    "peak_torque": "max over the run of |tau_i| [N m] (max over joints, or joint [i])",
    "dominant_frequency": "peak of the spectrum of the residual tip deflection [Hz] (last link, or link [i])",
    "final_hub_angle": "joint angle at t_end [rad] (joint 0, or joint [i])",
    "locked_frequencies": "natural frequencies at q = 0, joints locked [Hz] (all, or the k-th)",
    "free_frequencies": "natural frequencies at q = 0, joints free [Hz] (all, or the k-th)",
}
_RUN_METRICS = {"peak_tip_deflection", "residual_vibration", "settling_time", "peak_torque",
                "dominant_frequency", "final_hub_angle"}
_FREQUENCY_METRICS = {"locked_frequencies": "locked", "free_frequencies": "free"}
_DEFAULT_METRICS = ("peak_tip_deflection", "residual_vibration", "settling_time", "peak_torque",
                    "dominant_frequency")

# Bare names accepted for the settings of the run, stored under "simulation".
_SIMULATION_ALIASES = tuple(SIMULATION_FIELDS)

# The joint motion of a tracking sweep, as a table: type → its fields.
_TRAJECTORY_TYPES: dict[str, tuple[str, ...]] = {
    "rest-to-rest": ("start", "end", "duration", "profile", "start_time"),
    "via-points": ("times", "points", "profile"),
    "knots": ("times", "positions", "velocities", "accelerations", "interpolation"),
}
_TRAJECTORY_COMMON = ("type", "initial_modes")

_KEY_TOKEN = re.compile(r"\s*([A-Za-z_][A-Za-z0-9_]*)((?:\[\s*-?\d+\s*\])*)\s*$")
_INDEX = re.compile(r"\[\s*(-?\d+)\s*\]")


# ---------------------------------------------------------------------------
# Parameter addressing on the model dict
# ---------------------------------------------------------------------------


def _parse_key(key: str) -> list[str | int]:
    """'links[1].flexural_rigidity' → ['links', 1, 'flexural_rigidity']."""
    if not isinstance(key, str) or not key.strip():
        raise ValueError(f"variations key {key!r} is invalid: expected a name such as 'payload.mass' "
                         "or 'links[1].flexural_rigidity'")
    path: list[str | int] = []
    for part in key.split("."):
        m = _KEY_TOKEN.match(part)
        if not m:
            raise ValueError(f"variations key {key!r} is invalid: cannot read {part!r}; expected "
                             "name or name[index] parts joined by '.', e.g. 'links[1].modes'")
        path.append(m.group(1))
        path.extend(int(i) for i in _INDEX.findall(m.group(2)))
    return path


def _fields_of(path: list[str | int], node: Mapping) -> Iterable[str] | None:
    """Field names the schema allows in the table at `path` (None: any existing key only)."""
    names = [p for p in path if isinstance(p, str)]
    if not names:
        return tuple(TOP_FIELDS) + ("trajectory",)
    head = names[0]
    if head == "links":
        return tuple(SECTION_FIELDS) if names[-1] == "section" else tuple(LINK_FIELDS)
    if head == "hubs":
        return tuple(HUB_FIELDS)
    if head == "payload":
        return tuple(PAYLOAD_FIELDS)
    if head == "simulation":
        return tuple(SIMULATION_FIELDS)
    if head == "torques":
        kind = node.get("type")
        if kind in TORQUE_TYPES:
            return ("type",) + tuple(TORQUE_TYPES[kind][1])
        return None
    if head == "trajectory":
        kind = node.get("type")
        return _TRAJECTORY_COMMON + _TRAJECTORY_TYPES.get(kind, ())
    return None


def _plain_value(value: Any) -> Any:
    """NumPy scalars and arrays, tuples → plain Python values (JSON-able, hashable as text)."""
    if isinstance(value, np.ndarray):
        return [_plain_value(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain_value(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain_value(v) for k, v in value.items()}
    return value


def _set_parameter(doc: dict, key: str, value: Any) -> None:
    """Set the parameter `key` of the variant dict `doc` (in place).

    Raises ValueError naming `key` when it addresses nothing in `doc` or its
    schema; the value itself is checked later, when the variant is built.
    """
    value = _plain_value(value)
    path = _parse_key(key)
    if path[0] in _SIMULATION_ALIASES:
        path = ["simulation"] + path
        doc.setdefault("simulation", {})
    if path == ["modes"]:  # every link
        for link in doc["links"]:
            link["modes"] = value
        return
    node: Any = doc
    where = ""
    for depth, step in enumerate(path):
        last = depth == len(path) - 1
        if isinstance(step, int):
            if not isinstance(node, list):
                raise ValueError(f"variations key {key!r} is invalid: {where or 'the model'} is not a list")
            if not -len(node) <= step < len(node):
                raise ValueError(f"variations key {key!r} is invalid: {where} has {len(node)} entries "
                                 f"(indices 0..{len(node) - 1})")
            if last:
                node[step] = value
                return
            node = node[step]
            where = f"{where}[{step}]"
        else:
            if isinstance(node, list):
                raise ValueError(f"variations key {key!r} is invalid: {where} is a list; index it, "
                                 f"e.g. '{where}[0].{step}'")
            if not isinstance(node, dict):
                raise ValueError(f"variations key {key!r} is invalid: {where} = {node!r} has no fields")
            if step not in node:
                allowed = _fields_of(path[:depth], node)
                if allowed is None or step not in allowed or not last:
                    if allowed is None or step not in allowed:
                        known = sorted(set(node) | set(allowed or ()))
                        raise ValueError(f"variations key {key!r} is invalid: "
                                         f"{where or 'the model'} has no field {step!r}; "
                                         f"expected one of {', '.join(known)}")
                    raise ValueError(f"variations key {key!r} is invalid: {where or 'the model'} "
                                     f"has no {step!r} to index into")
            if last:
                node[step] = value
                return
            node = node[step]
            where = f"{where}.{step}" if where else step


def expand_variations(variations: Mapping[str, Sequence[Any]] | Sequence[Mapping[str, Any]] | pd.DataFrame | None
                      ) -> list[dict[str, Any]]:
    """The variants of a sweep, each a dict ``{key: value}``.

    A dict of lists is a grid: the cartesian product of the lists, the last key
    varying fastest. A list of dicts, or a DataFrame (one variant per row), is
    taken as is. None or ``{}`` is the base alone.
    """
    if variations is None:
        return [{}]
    if isinstance(variations, pd.DataFrame):
        return [{str(k): _plain_value(v) for k, v in row.items()} for row in variations.to_dict("records")]
    if isinstance(variations, Mapping):
        keys = list(variations)
        values = []
        for k in keys:
            v = variations[k]
            if isinstance(v, (str, bytes)) or not isinstance(v, (Sequence, np.ndarray, range, pd.Series)):
                raise ValueError(f"variations[{k!r}] = {v!r} is invalid: a grid needs a list of values per key "
                                 "(give a list of dicts for explicit variants)")
            values.append([_plain_value(x) for x in (v.tolist() if hasattr(v, "tolist") else v)])
        return [dict(zip(keys, combo)) for combo in itertools.product(*values)]
    if isinstance(variations, (str, bytes)) or not isinstance(variations, Sequence):
        raise ValueError(f"variations = {variations!r} is invalid: expected a dict of lists (a grid), "
                         "a list of dicts or a DataFrame")
    out = []
    for i, v in enumerate(variations):
        if not isinstance(v, Mapping):
            raise ValueError(f"variations[{i}] = {v!r} is invalid: expected a dict {{key: value}}")
        out.append({str(k): _plain_value(x) for k, x in v.items()})
    return out


# ---------------------------------------------------------------------------
# Torque inputs and joint motions as tables
# ---------------------------------------------------------------------------


def _torque_spec(entry: Any, key: str, t_end: float | None, dt: float | None, record_every: int) -> dict:
    """One joint's torque input as a torque table of the model-file schema."""
    if isinstance(entry, Mapping):
        return _plain_value(dict(entry))
    if isinstance(entry, (int, float, np.number)) and not isinstance(entry, bool):
        return {"type": "constant", "value": float(entry)}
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
    if isinstance(entry, (list, np.ndarray)):
        values = np.asarray(entry, dtype=float)
        if values.ndim == 1 and t_end is not None and dt is not None:
            times = _core.output_times(float(t_end), float(dt), int(record_every))
            if values.shape[0] == times.shape[0]:
                # simulate() interpolates sampled torques linearly between the output times: the same Table.
                return {"type": "table", "times": _plain_value(times), "values": _plain_value(values)}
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


# ---------------------------------------------------------------------------
# Metrics
# ---------------------------------------------------------------------------


def _parse_metric(name: str) -> tuple[str, int | None]:
    m = re.fullmatch(r"\s*([a-z_]+)\s*(?:\[\s*(\d+)\s*\])?\s*", name)
    if not m or m.group(1) not in METRICS:
        raise ValueError(f"metrics: {name!r} is not a metric; expected a callable f(run) -> float or one of "
                         + ", ".join(METRICS) + " (optionally with [i])")
    return m.group(1), (int(m.group(2)) if m.group(2) is not None else None)


def _normalise_metrics(metrics, n_links: int) -> list[tuple[str, Any]]:
    """→ [(column name, 'builtin[i]' string or callable)], checked."""
    if metrics is None:
        metrics = list(_DEFAULT_METRICS)
    if isinstance(metrics, str) or callable(metrics):
        metrics = [metrics]
    items: list[tuple[str, Any]] = []
    if isinstance(metrics, Mapping):
        for name, m in metrics.items():
            if not isinstance(name, str) or not name:
                raise ValueError(f"metrics: key {name!r} is invalid: expected a column name")
            items.append((name, m))
    else:
        for m in metrics:
            if isinstance(m, str):
                items.append((m.replace(" ", ""), m))
            elif callable(m):
                name = getattr(m, "__name__", None)
                if not name or name == "<lambda>":
                    raise ValueError(f"metrics: {m!r} has no usable name; pass metrics as a dict "
                                     "{'column name': callable}")
                items.append((name, m))
            else:
                raise ValueError(f"metrics: {m!r} is invalid: expected a metric name or a callable f(run) -> float")
    seen = set()
    for name, m in items:
        if name in seen:
            raise ValueError(f"metrics: {name!r} appears twice")
        seen.add(name)
        if isinstance(m, str):
            base, index = _parse_metric(m)
            if index is not None and base in _RUN_METRICS and index >= n_links:
                raise ValueError(f"metrics: {m!r} is invalid: the arm has {n_links} links/joints "
                                 f"(indices 0..{n_links - 1})")
        elif not callable(m):
            raise ValueError(f"metrics[{name!r}] = {m!r} is invalid: expected a metric name or a callable")
    return items


def _input_end_of_torques(torque_objects) -> float:
    ends = [max(list(t.breakpoints), default=0.0) for t in torque_objects]
    return float(max(ends, default=0.0))


def _deflection_signal(w: np.ndarray, link: int | None) -> np.ndarray:
    if w.ndim != 2 or w.shape[1] == 0:
        return np.zeros(w.shape[0])
    return np.abs(w[:, link]) if link is not None else np.max(np.abs(w), axis=1)


def _dominant_frequency(t: np.ndarray, y: np.ndarray) -> float:
    if y.shape[0] < 16:
        return math.nan
    spacing = np.diff(t)
    h = float(np.median(spacing))
    if not h > 0 or np.max(np.abs(spacing - h)) > 1e-6 * h + 1e-12:
        raise ValueError("dominant_frequency needs uniformly spaced samples after the input ends")
    y = y - y.mean()
    if not np.any(y):
        return math.nan
    n = y.shape[0]
    nfft = 8 * (1 << int(math.ceil(math.log2(n))))
    amplitude = np.abs(np.fft.rfft(y * np.hanning(n), nfft))
    k = 1 + int(np.argmax(amplitude[1:]))
    offset = 0.0
    if 1 <= k < amplitude.shape[0] - 1 and amplitude[k - 1] > 0 and amplitude[k + 1] > 0:
        a, b, c = np.log(amplitude[k - 1]), np.log(amplitude[k]), np.log(amplitude[k + 1])
        denominator = a - 2 * b + c
        if denominator < 0:
            offset = 0.5 * (a - c) / denominator
    return float((k + offset) / (nfft * h))


def _run_metric(base: str, index: int | None, run, t_u: float, settings: Mapping) -> float:
    t = np.asarray(run.t, dtype=float)
    if base == "peak_torque":
        tau = np.abs(np.asarray(run.tau, dtype=float))
        return float(np.max(tau[:, index] if index is not None else tau)) if tau.size else math.nan
    if base == "final_hub_angle":
        return float(np.asarray(run.q)[-1, 0 if index is None else index])
    w = np.asarray(run.tip_deflections, dtype=float)
    if base == "dominant_frequency":
        link = w.shape[1] - 1 if index is None else index
        after = t >= t_u - 1e-12
        return _dominant_frequency(t[after], w[after, link]) if w.shape[1] else math.nan
    s = _deflection_signal(w, index)
    if base == "peak_tip_deflection":
        return float(np.max(s))
    after = np.nonzero(t >= t_u - 1e-12)[0]
    if after.size == 0:
        return math.nan
    if base == "residual_vibration":
        return float(np.max(s[after]))
    # settling_time
    tol = settings.get("settling_tolerance")
    if tol is None:
        tol = settings.get("settling_fraction", 0.02) * float(np.max(s))
    over = after[s[after] > tol]
    if over.size == 0:
        return 0.0
    last = int(over[-1])
    if last == t.shape[0] - 1:
        return math.nan
    return float(t[last + 1] - t_u)


# ---------------------------------------------------------------------------
# One chunk: the unit of work of both backends
# ---------------------------------------------------------------------------


def _error_text(err: BaseException) -> str:
    text = str(err) or type(err).__name__
    return text if isinstance(err, ValueError) else f"{type(err).__name__}: {text}"


def _simulate_group(arms, torques_list, settings: Mapping, threads) -> list:
    """Run a group of cases with the same run settings; → Trajectory or the error message, per case."""
    import flexarm

    simulate_batch = getattr(flexarm, "simulate_batch", None)
    common = dict(t_end=settings["t_end"], dt=settings["dt"], q0=settings.get("q0"), qd0=settings.get("qd0"),
                  method=settings.get("method", "rk4"), record_every=settings.get("record_every", 1),
                  rtol=settings.get("rtol", 1e-8), atol=settings.get("atol", 1e-10),
                  rho_inf=settings.get("rho_inf", 0.8))
    if simulate_batch is not None:
        try:
            results = simulate_batch(arms, torques_list, threads=threads, errors="return", **common)
        except ValueError as err:  # settings shared by the group (a varied dt = -1 ...): each case fails
            return [_error_text(err)] * len(arms)
        return [r if isinstance(r, flexarm.Trajectory) else _error_text_of_result(r) for r in results]
    out = []
    for arm, torques in zip(arms, torques_list):
        try:
            out.append(flexarm.simulate(arm, torques, **common))
        except (ValueError, RuntimeError, ArithmeticError) as err:
            out.append(_error_text(err))
    return out


def _error_text_of_result(r) -> str:
    message = getattr(r, "message", None)
    return str(message if message is not None else r)


def _track_one(arm, spec: Mapping, settings: Mapping):
    from .tracking import track

    jt = _build_trajectory(spec)
    method = settings.get("method", "rk4")
    implicit = method in ("generalized_alpha", "genalpha", "generalized-alpha")
    result = track(arm, jt, settings["dt"], record_every=int(settings.get("record_every", 1)),
                   t_end=settings.get("t_end"), initial_modes=spec.get("initial_modes", "static"),
                   method="generalized_alpha" if implicit else "rk4", rho_inf=settings.get("rho_inf", 0.8))
    return result, jt.end_time


def _run_chunk(task: Mapping) -> list[dict]:
    """Build, run and reduce the variants of one chunk (on this process or a Dask worker).

    task: {"cases": [(case_id, doc)], "metrics": [(column, spec)], "mode": "simulate" | "track" | "none",
    "threads", "keep_trajectories", "settings": {input_end, settling_tolerance, settling_fraction}}.
    Returns one dict per case: case_id, values {column: float}, vectors {name: [floats]}, error, trajectory.
    """
    from .arm import Arm  # noqa: F401  (the Arm class model_file builds)

    metrics = task["metrics"]
    mode = task["mode"]
    settings = task["settings"]
    rows = []
    built = []  # (row, arm, torque objects or trajectory spec, run settings)
    for case_id, doc in task["cases"]:
        row = {"case_id": case_id, "values": {}, "vectors": {}, "error": None, "trajectory": None}
        rows.append(row)
        model = {k: v for k, v in doc.items() if k != "trajectory"}
        try:
            built_model = model_from_dict(model, source=f"variant {case_id}")
            arm, run_settings = built_model.arm, dict(built_model.simulation)
            if settings.get("rho_inf") is not None:  # generalized_alpha's rho_inf (not a model-file field)
                run_settings["rho_inf"] = settings["rho_inf"]
            for column, spec in metrics:
                if isinstance(spec, str):
                    base, index = _parse_metric(spec)
                    if base in _FREQUENCY_METRICS:
                        f = [float(x) for x in arm.natural_frequencies(joints=_FREQUENCY_METRICS[base])]
                        if index is None:
                            row["vectors"][column] = f
                        else:
                            row["values"][column] = f[index] if index < len(f) else math.nan
            if mode == "simulate":
                inputs = built_model.make_torques()
                built.append((row, arm, inputs, run_settings))
            elif mode == "track":
                built.append((row, arm, doc["trajectory"], run_settings))
        except Exception as err:  # the variant's own problem: reported in its row
            row["error"] = _error_text(err)

    runs: dict[int, Any] = {}
    if mode == "simulate":
        groups: dict[str, list[int]] = {}
        for k, (_, _, _, rs) in enumerate(built):
            groups.setdefault(json.dumps(rs, sort_keys=True), []).append(k)
        for members in groups.values():
            rs = built[members[0]][3]
            results = _simulate_group([built[k][1] for k in members], [built[k][2] for k in members], rs,
                                      task.get("threads"))
            for k, r in zip(members, results):
                runs[k] = r
    elif mode == "track":
        def one(k):
            _, arm, spec, rs = built[k]
            try:
                return _track_one(arm, spec, rs)
            except (ValueError, RuntimeError, ArithmeticError) as err:
                return _error_text(err)

        workers = task.get("threads") or os.cpu_count() or 1
        with ThreadPoolExecutor(max_workers=max(1, min(workers, len(built) or 1))) as pool:
            for k, r in enumerate(pool.map(one, range(len(built)))):
                runs[k] = r

    for k, (row, arm, inputs, rs) in enumerate(built):
        r = runs[k]
        if isinstance(r, str):
            row["error"] = r
            continue
        if mode == "track":
            r, t_u = r
        else:
            t_u = _input_end_of_torques(inputs)
        if settings.get("input_end") is not None:
            t_u = float(settings["input_end"])
        try:
            for column, spec in metrics:
                if isinstance(spec, str):
                    base, index = _parse_metric(spec)
                    if base in _RUN_METRICS:
                        row["values"][column] = _run_metric(base, index, r, t_u, settings)
                else:
                    value = spec(r)
                    try:
                        row["values"][column] = float(value)
                    except (TypeError, ValueError):
                        raise ValueError(f"metric {column!r} returned {value!r}: expected a number") from None
        except Exception as err:
            row["error"] = f"metric: {_error_text(err)}"
            row["values"] = {}
            row["vectors"] = {}
        if task.get("keep_trajectories"):
            row["trajectory"] = r
    return rows


# ---------------------------------------------------------------------------
# Checkpoint files
# ---------------------------------------------------------------------------


def _parquet_available() -> bool:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return False
    return True


def _checkpoint_path(path) -> Path:
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".parquet", ".npz"):
        raise ValueError(f"checkpoint = '{path}' is invalid: expected a file name ending in .parquet or .npz")
    if suffix == ".parquet" and not _parquet_available():
        fallback = path.with_suffix(".npz")
        warnings.warn(f"pyarrow is not installed (pip install flexarm[parquet]): writing the checkpoint "
                      f"as {fallback} instead of {path}", RuntimeWarning, stacklevel=3)
        return fallback
    return path


def _json_column(values) -> np.ndarray:
    return np.array([json.dumps(_plain_value(v)) for v in values], dtype=str)


def _write_table(table: pd.DataFrame, path: Path) -> None:
    """Write atomically (a temporary file, then rename): an interruption leaves the previous file."""
    tmp = path.with_name(path.name + ".tmp")
    if path.suffix.lower() == ".parquet":
        out = table.copy()
        for c in out.columns:
            if out[c].dtype.kind not in "fiub":
                out[c] = pd.Series([json.dumps(_plain_value(v)) for v in out[c]], dtype=object, index=out.index)
        out.attrs = {}
        out.to_parquet(tmp, index=False)
    else:
        arrays = {"__columns__": np.array(list(table.columns), dtype=str)}
        for i, c in enumerate(table.columns):
            col = table[c]
            if col.dtype.kind in "fiub":
                arrays[f"n{i}"] = col.to_numpy()
            else:
                arrays[f"j{i}"] = _json_column(col)
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
    os.replace(tmp, path)


def read_checkpoint(path: str | PathLike[str]) -> pd.DataFrame:
    """The rows of a sweep checkpoint file (.parquet or .npz), one per finished variant.

    Columns: case_id, the varied parameters, the metric columns, error and
    ``metrics`` (the metric names the row was computed with).
    """
    path = Path(path)
    if path.suffix.lower() == ".parquet":
        table = pd.read_parquet(path)
        for c in table.columns:
            if table[c].dtype.kind not in "fiub":
                table[c] = pd.Series([json.loads(v) if isinstance(v, str) else v for v in table[c]],
                                     dtype=object, index=table.index)
        return table
    if path.suffix.lower() != ".npz":
        raise ValueError(f"path = '{path}' is invalid: expected a .parquet or .npz sweep checkpoint")
    with np.load(path, allow_pickle=False) as f:
        columns = [str(c) for c in f["__columns__"]]
        data = {}
        for i, c in enumerate(columns):
            if f"n{i}" in f.files:
                data[c] = f[f"n{i}"]
            else:
                data[c] = pd.Series([json.loads(str(v)) for v in f[f"j{i}"]], dtype=object)
    return pd.DataFrame(data, columns=columns)


# ---------------------------------------------------------------------------
# The sweep
# ---------------------------------------------------------------------------


def _base_document(base) -> dict:
    """The model dict of `base` (an Arm, a model dict, a ModelFile, a path or a preset name)."""
    if isinstance(base, ModelFile):
        return copy.deepcopy(base.data)
    if isinstance(base, Mapping):
        return read_model_dict(copy.deepcopy(dict(base)), source="base")
    if isinstance(base, (str, PathLike)):
        return copy.deepcopy(load_model(base).data)
    if isinstance(base, _core.Arm):
        return arm_to_dict(base)
    raise ValueError(f"base = {base!r} is invalid: expected a flexarm.Arm, a model dict, a ModelFile, "
                     "a model file path or a preset name")


def _missing(value: Any) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def _load_run(path: Path, mode: str):
    if mode == "track":
        from .tracking import TrackingResult

        return TrackingResult.from_npz(path)
    from .simulation import Trajectory

    return Trajectory.load(path)


def _case_id(doc: Mapping) -> str:
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:20]


def _progress_bar(total: int, initial: int, enabled: bool):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, desc="sweep", unit="case", dynamic_ncols=True)


def sweep(
    base,
    variations: Mapping[str, Sequence[Any]] | Sequence[Mapping[str, Any]] | pd.DataFrame | None = None,
    torques: Any = None,
    t_end: float | None = None,
    dt: float | None = None,
    metrics: Sequence[str | Callable] | Mapping[str, str | Callable] | None = None,
    *,
    joint_trajectory: Any = None,
    q0=None,
    qd0=None,
    method: str | None = None,
    record_every: int | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    rho_inf: float | None = None,
    input_end: float | None = None,
    settling_tolerance: float | None = None,
    settling_fraction: float = 0.02,
    trajectories: bool = False,
    client=None,
    chunk_size: int | None = None,
    threads: int | None = None,
    checkpoint: str | PathLike[str] | None = None,
    checkpoint_interval: float = 5.0,
    retry_failed: bool = False,
    progress: bool = True,
) -> pd.DataFrame:
    """Run every variant of `base` given by `variations` and reduce each to metrics.

    base: the arm — a :class:`flexarm.Arm`, a model dict, a
        :class:`flexarm.ModelFile`, a model file path or a preset name
        (``"deluca-siciliano-1991"``); a file's ``[[torques]]`` and
        ``[simulation]`` are the defaults of `torques`, `t_end`, `dt`, `method`.
    variations: a dict ``{key: [values]}`` (the grid of all combinations, the
        last key fastest), a list of dicts ``{key: value}`` or a DataFrame
        (one variant per row); keys address the model dict as described in
        :mod:`flexarm.sweep` (``"payload.mass"``, ``"links[1].modes"``,
        ``"modes"``, ``"torques[0].amplitude"``, ``"dt"``, ``"trajectory.duration"``).
    torques: one torque input per joint (profiles, numbers, torque table dicts
        ``{"type": "bang-bang", "amplitude": ...}``, arrays at the output
        times); not a Python callable.
    t_end, dt [s]: duration and step of each run (as :func:`flexarm.simulate`);
        q0, qd0, method, record_every, rtol, atol, rho_inf likewise (method
        ``"generalized_alpha"`` also applies to tracking sweeps; any other
        method tracks with RK4).
    metrics: names of built-in metrics (:data:`METRICS`, optionally ``[i]``)
        and callables ``f(run) -> float``, or a dict ``{column: name or
        callable}``. Default: peak_tip_deflection, residual_vibration,
        settling_time, peak_torque, dominant_frequency.
    joint_trajectory: instead of torques, a prescribed joint motion (a
        :class:`flexarm.JointTrajectory` or a table such as ``{"type":
        "rest-to-rest", "start": [0, 0], "end": [1, 0.5], "duration": 1.0}``)
        followed by flexible inverse dynamics (:func:`flexarm.track`); the
        metrics then read the tracking result (torques τ, tip deflections).
    input_end: t_u [s] of the residual metrics (default: from the inputs).
    settling_tolerance [m] / settling_fraction: the band of ``settling_time``.
    trajectories: also return each run in a ``trajectory`` column (and, with a
        checkpoint, save them as ``<checkpoint>.trajectories/<case_id>.npz``).
    client: a :class:`distributed.Client` to run the chunks on (default: this
        process, the C++ thread pool).
    chunk_size: variants per chunk (default: 4 per thread locally; about 4
        chunks per Dask worker thread, at most 64 variants each).
    threads: C++ threads per chunk (default: every core locally, 1 per Dask task).
    checkpoint: a ``.parquet`` or ``.npz`` file written as chunks finish and
        read back to skip finished variants.
    progress: show a tqdm progress bar.

    Returns a DataFrame with one row per variant, in the order of
    `variations`: the varied keys, the metric columns (vector metrics as
    ``name[k]``), ``error`` (None, or why that variant failed) and ``case_id``.
    """
    doc0 = _base_document(base)
    n_links = len(doc0["links"])
    sim0 = dict(doc0.get("simulation") or {})
    explicit = {"t_end": t_end, "dt": dt, "q0": q0, "qd0": qd0, "method": method, "record_every": record_every,
                "rtol": rtol, "atol": atol}
    for k, v in explicit.items():
        if v is not None:
            sim0[k] = _plain_value(np.asarray(v, dtype=float)) if k in ("q0", "qd0") else _plain_value(v)
    metric_items = _normalise_metrics(metrics, n_links)
    needs_run = any(callable(m) or _parse_metric(m)[0] in _RUN_METRICS for _, m in metric_items) or trajectories

    if joint_trajectory is not None:
        if torques is not None:
            raise ValueError("torques and joint_trajectory: give one (torques are simulated, a joint "
                             "trajectory is tracked by inverse dynamics)")
        mode = "track"
        if t_end is None:  # a model file's t_end is for its torques; the motion sets its own end
            sim0.pop("t_end", None)
        doc0["trajectory"] = _trajectory_spec(joint_trajectory)
        doc0.pop("torques", None)
    elif needs_run:
        mode = "simulate"
        if torques is not None:
            doc0["torques"] = _torque_specs(torques, n_links, sim0.get("t_end"), sim0.get("dt"),
                                            int(sim0.get("record_every", 1)))
        elif not doc0.get("torques"):
            raise ValueError("torques is missing: the metrics need a run; give torques (one per joint), "
                             "a joint_trajectory, a model file with [[torques]], or only frequency metrics")
    else:
        mode = "none"
    if sim0:
        doc0["simulation"] = sim0
    else:
        doc0.pop("simulation", None)
    if mode == "none":
        doc0.pop("torques", None)
        doc0.pop("simulation", None)

    variants = expand_variations(variations)
    cases = []
    for v in variants:
        doc = copy.deepcopy(doc0)
        for key, value in v.items():
            _set_parameter(doc, key, value)
        if mode == "none":
            doc.pop("simulation", None)
        else:
            for k in ("dt",) if mode == "track" else ("t_end", "dt"):
                if (doc.get("simulation") or {}).get(k) is None:
                    raise ValueError(f"{k} is missing: give {k}= (or vary it, or use a model file with "
                                     f"[simulation] {k})")
        cases.append((_case_id({"mode": mode, "doc": doc}), doc))
    param_columns = list(dict.fromkeys(k for v in variants for k in v))
    metric_names = sorted(name for name, _ in metric_items)
    settings = {"input_end": input_end, "settling_tolerance": settling_tolerance,
                "settling_fraction": float(settling_fraction), "rho_inf": None if rho_inf is None else float(rho_inf)}
    if input_end is not None or settling_tolerance is not None or settling_fraction != 0.02:
        # the settings change what the metric columns mean: part of the row's identity in a checkpoint
        metric_names = metric_names + [json.dumps(settings, sort_keys=True)]
    metric_tag = json.dumps(metric_names)

    # -- resume ---------------------------------------------------------------
    ck_path = _checkpoint_path(checkpoint) if checkpoint is not None else None
    traj_dir = ck_path.with_name(ck_path.name + ".trajectories") if (ck_path and trajectories) else None
    stored = pd.DataFrame()
    done: dict[str, dict] = {}
    if ck_path is not None and ck_path.exists():
        stored = read_checkpoint(ck_path)
        wanted = {cid for cid, _ in cases}
        for rec in stored.to_dict("records"):
            cid = rec.get("case_id")
            if cid not in wanted or not set(metric_names) <= set(json.loads(rec.get("metrics") or "[]")):
                continue
            failed = not _missing(rec.get("error"))
            if failed and retry_failed:
                continue
            if trajectories and not failed and not (traj_dir / f"{cid}.npz").exists():
                continue
            done[cid] = rec

    results: dict[str, dict] = {}
    todo = []
    seen = set()
    for cid, doc in cases:
        if cid in done or cid in seen:
            continue
        seen.add(cid)
        todo.append((cid, doc))

    new_records: list[dict] = []
    params_of = {cid: v for (cid, _), v in zip(cases, variants)}

    def record(row: dict) -> dict:
        rec = {"case_id": row["case_id"]}
        rec.update({k: params_of[row["case_id"]].get(k) for k in param_columns})
        rec.update(row["values"])
        for name, vec in row["vectors"].items():
            rec[name] = json.dumps(vec)
        rec["error"] = row["error"]
        rec["metrics"] = metric_tag
        return rec

    last_write = [time.monotonic()]

    def write_checkpoint(force: bool = False) -> None:
        if ck_path is None or not new_records:
            return
        if not force and time.monotonic() - last_write[0] < checkpoint_interval:
            return
        fresh = pd.DataFrame(new_records)
        table = fresh if stored.empty else pd.concat(
            [stored[~stored["case_id"].isin(set(fresh["case_id"]))], fresh], ignore_index=True)
        _write_table(table, ck_path)
        last_write[0] = time.monotonic()

    def accept(rows: list[dict], keep: bool = True) -> None:
        for row in rows:
            results[row["case_id"]] = row
            if keep:
                new_records.append(record(row))
                run = row["trajectory"]
                if traj_dir is not None and run is not None:
                    traj_dir.mkdir(parents=True, exist_ok=True)
                    target = traj_dir / f"{row['case_id']}.npz"
                    run.save(target) if hasattr(run, "save") else run.to_npz(target)

    task_common = {"metrics": metric_items, "mode": mode, "settings": settings,
                   "keep_trajectories": bool(trajectories)}
    bar = _progress_bar(len(cases), len(cases) - len(todo), progress)
    try:
        if client is None:
            size = chunk_size or max(1, 4 * (threads or os.cpu_count() or 1))
            for start in range(0, len(todo), size):
                chunk = todo[start:start + size]
                accept(_run_chunk({**task_common, "cases": chunk, "threads": threads}))
                write_checkpoint()
                if bar is not None:
                    bar.update(len(chunk))
        elif todo:
            from distributed import as_completed

            total_threads = max(1, sum(client.nthreads().values()))
            size = chunk_size or max(1, min(64, math.ceil(len(todo) / (4 * total_threads))))
            chunks = [todo[s:s + size] for s in range(0, len(todo), size)]
            tasks = [{**task_common, "cases": c, "threads": threads or 1} for c in chunks]
            futures = client.map(_run_chunk, tasks, pure=False)
            index_of = {f.key: i for i, f in enumerate(futures)}
            try:
                for future in as_completed(futures):
                    chunk = chunks[index_of[future.key]]
                    try:
                        rows = future.result()
                    except Exception as err:  # the machinery failed (worker lost ...): not checkpointed
                        rows = [{"case_id": cid, "values": {}, "vectors": {}, "trajectory": None,
                                 "error": f"chunk failed on the cluster: {_error_text(err)}"} for cid, _ in chunk]
                        accept(rows, keep=False)
                    else:
                        accept(rows)
                    write_checkpoint()
                    if bar is not None:
                        bar.update(len(chunk))
            except BaseException:
                client.cancel(futures)
                raise
    finally:
        write_checkpoint(force=True)
        if bar is not None:
            bar.close()

    # -- the table ------------------------------------------------------------
    records = []
    vector_len: dict[str, int] = {}
    for (cid, _), v in zip(cases, variants):
        rec = {k: v.get(k) for k in param_columns}
        values, vectors, error, traj = {}, {}, None, None
        if cid in results:
            row = results[cid]
            values, vectors, error, traj = row["values"], row["vectors"], row["error"], row["trajectory"]
        else:
            saved = done[cid]
            error = None if _missing(saved.get("error")) else saved["error"]
            for column, spec in metric_items:
                if isinstance(spec, str) and _parse_metric(spec)[0] in _FREQUENCY_METRICS and \
                        _parse_metric(spec)[1] is None:
                    raw = saved.get(column)
                    vectors[column] = json.loads(raw) if isinstance(raw, str) else []
                elif column in saved and error is None:
                    values[column] = float(saved[column])
            if trajectories and error is None:
                traj = _load_run(traj_dir / f"{cid}.npz", mode)
        for column, spec in metric_items:
            if column in vectors:
                vector_len[column] = max(vector_len.get(column, 0), len(vectors[column]))
        rec["_values"], rec["_vectors"] = values, vectors
        rec["error"], rec["case_id"] = error, cid
        if trajectories:
            rec["trajectory"] = traj
        records.append(rec)

    columns = list(param_columns)
    for column, spec in metric_items:
        if isinstance(spec, str) and _parse_metric(spec)[0] in _FREQUENCY_METRICS and _parse_metric(spec)[1] is None:
            columns += [f"{column}[{k}]" for k in range(vector_len.get(column, 0))]
        else:
            columns.append(column)
    rows_out = []
    for rec in records:
        out = {k: rec[k] for k in param_columns}
        for column, spec in metric_items:
            if column in vector_len:
                vec = rec["_vectors"].get(column, [])
                for k in range(vector_len[column]):
                    out[f"{column}[{k}]"] = vec[k] if k < len(vec) else math.nan
            elif column not in rec["_vectors"]:
                out[column] = rec["_values"].get(column, math.nan)
        out["error"] = rec["error"]
        out["case_id"] = rec["case_id"]
        if trajectories:
            out["trajectory"] = rec["trajectory"]
        rows_out.append(out)
    tail = ["error", "case_id"] + (["trajectory"] if trajectories else [])
    table = pd.DataFrame(rows_out, columns=columns + tail)
    for column in columns[len(param_columns):]:
        table[column] = table[column].astype(float)
    table["error"] = table["error"].astype(object).where(table["error"].notna(), None)
    return table
