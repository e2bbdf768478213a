"""The metrics of a sweep: what each run is reduced to (definitions in :mod:`flexarm.sweep`).

Built-in metrics are named (``"peak_tip_deflection"``, ``"settling_time[1]"``,
``"free_frequencies"`` …); a callable ``f(run) -> float`` is a metric too.
Frequency metrics read the variant's arm and need no run.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any, Mapping

import numpy as np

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


def _parse_metric(name: str) -> tuple[str, int | None]:
    m = re.fullmatch(r"\s*([a-z_]+)\s*(?:\[\s*(\d+)\s*\])?\s*", name)
    if not m or m.group(1) not in METRICS:
        raise ValueError(f"metrics: {name!r} is not a metric; expected a callable f(run) -> float or one of "
                         + ", ".join(METRICS) + " (optionally with [i])")
    return m.group(1), (int(m.group(2)) if m.group(2) is not None else None)


def _metric_item(m) -> tuple[str, Any]:
    """One entry of a metrics list → (column name, name string or callable)."""
    if isinstance(m, str):
        return m.replace(" ", ""), m
    if callable(m):
        name = getattr(m, "__name__", None)
        if not name or name == "<lambda>":
            raise ValueError(f"metrics: {m!r} has no usable name; pass metrics as a dict "
                             "{'column name': callable}")
        return name, m
    raise ValueError(f"metrics: {m!r} is invalid: expected a metric name or a callable f(run) -> float")


def _metric_items(metrics) -> list[tuple[str, Any]]:
    """The metrics argument of sweep() → [(column name, spec)], not yet checked."""
    if metrics is None:
        metrics = list(_DEFAULT_METRICS)
    if isinstance(metrics, str) or callable(metrics):
        metrics = [metrics]
    if not isinstance(metrics, Mapping):
        return [_metric_item(m) for m in metrics]
    items: list[tuple[str, Any]] = []
    for name, m in metrics.items():
        if not isinstance(name, str) or not name:
            raise ValueError(f"metrics: key {name!r} is invalid: expected a column name")
        items.append((name, m))
    return items


def _normalise_metrics(metrics, n_links: int) -> list[tuple[str, Any]]:
    """→ [(column name, 'builtin[i]' string or callable)], checked."""
    items = _metric_items(metrics)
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


def _needs_run(metric_items) -> bool:
    """Whether any metric reads a run (the frequency metrics do not)."""
    return any(callable(m) or _parse_metric(m)[0] in _RUN_METRICS for _, m in metric_items)


def _is_vector_metric(spec) -> bool:
    """A frequency metric without [k]: one column per frequency."""
    return isinstance(spec, str) and _parse_metric(spec)[0] in _FREQUENCY_METRICS and _parse_metric(spec)[1] is None


def _metric_identity(metric_items, input_end, settling_tolerance, settling_fraction) -> tuple[dict, list[str]]:
    """(settings of the run metrics, the metric names a checkpoint row is keyed by)."""
    metric_names = sorted(name for name, _ in metric_items)
    settings = {"input_end": input_end, "settling_tolerance": settling_tolerance,
                "settling_fraction": float(settling_fraction)}
    if input_end is not None or settling_tolerance is not None or settling_fraction != 0.02:
        # the settings change what the metric columns mean: part of the row's identity in a checkpoint
        metric_names = metric_names + [json.dumps(settings, sort_keys=True)]
    return settings, metric_names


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
    return _settling_time(t, s, after, t_u, settings)


def _settling_time(t: np.ndarray, s: np.ndarray, after: np.ndarray, t_u: float, settings: Mapping) -> float:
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


def _frequency_metrics(arm, metrics, values: dict, vectors: dict) -> None:
    """The frequency metrics of one variant into values {column: float} and vectors {column: [floats]}."""
    for column, spec in metrics:
        if isinstance(spec, str):
            base, index = _parse_metric(spec)
            if base in _FREQUENCY_METRICS:
                f = [float(x) for x in arm.natural_frequencies(joints=_FREQUENCY_METRICS[base])]
                if index is None:
                    vectors[column] = f
                else:
                    values[column] = f[index] if index < len(f) else math.nan


def _callable_metric(column: str, f, run) -> float:
    value = f(run)
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"metric {column!r} returned {value!r}: expected a number") from None


def _run_metrics(run, t_u: float, metrics, settings: Mapping) -> dict:
    """{column: float} of the metrics that read the run (built-in and callables)."""
    values: dict[str, float] = {}
    for column, spec in metrics:
        if isinstance(spec, str):
            base, index = _parse_metric(spec)
            if base in _RUN_METRICS:
                values[column] = _run_metric(base, index, run, t_u, settings)
        else:
            values[column] = _callable_metric(column, spec, run)
    return values
