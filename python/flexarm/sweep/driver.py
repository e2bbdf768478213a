"""sweep(): the variants of an arm, run and reduced to a table of metrics.

It composes the pieces of this package: the base document and its variants
(:mod:`.variants`), the metrics (:mod:`.metrics`), the resume and checkpoint
(:mod:`.checkpoint`), the execution back ends (:mod:`.backends`) and the
result table (:mod:`.table`). The behaviour is described in :mod:`flexarm.sweep`.
"""

from __future__ import annotations

import functools
import json
from os import PathLike
from typing import Any, Callable, Mapping, Sequence

import pandas as pd

from ..model_file.reader import read_simulation
from .backends import _run_chunks
from .checkpoint import _checkpoint_path, _pending, _Results, _resume, _trajectory_dir
from .metrics import _metric_identity, _needs_run, _normalise_metrics
from .table import _result_table
from .variants import _base_document, _cases, _prepare_base, _run_settings, expand_variations


def _progress_bar(total: int, initial: int, enabled: bool):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, desc="sweep", unit="case", dynamic_ncols=True)


def _chunk_done(results: _Results, bar, chunk: list, rows: list[dict], keep: bool) -> None:
    """A chunk has finished: take its rows, write the checkpoint when due, advance the bar."""
    results.accept(rows, keep)
    results.write()
    if bar is not None:
        bar.update(len(chunk))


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
    tangent: str | None = None,
    tolerance: float | None = None,
    output_dt: float | None = None,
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
    torques: one torque input per joint (profiles, also ``Table(hold=True)`` and
        :class:`flexarm.Shaped`; :class:`flexarm.JointPD` with an angle, a profile
        or a :class:`flexarm.JointTrajectory` as target; numbers; torque table dicts
        ``{"type": "bang-bang", "amplitude": ...}``; arrays at the output times of
        the base's settings, as for :func:`flexarm.simulate`: those of dt and
        record_every, or in the tolerance mode those of output_dt); not a Python callable.
    t_end, dt [s]: duration and step of each run (as :func:`flexarm.simulate`); tolerance,
        output_dt: the tolerance mode instead of dt (the default when neither the arguments nor the
        model give a dt: tolerance 1e-3, docs/theory.md §11.1); a tolerance given (or varied) replaces
        the model's dt and record_every, a dt its tolerance and output_dt (as ``flexarm simulate``);
        q0, qd0, method, record_every, rtol, atol, rho_inf, tangent likewise (method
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
    explicit = {"t_end": t_end, "dt": dt, "q0": q0, "qd0": qd0, "method": method, "record_every": record_every,
                "rtol": rtol, "atol": atol, "rho_inf": rho_inf, "tangent": tangent, "tolerance": tolerance, "output_dt": output_dt}
    doc0 = _base_document(base)
    sim0 = _run_settings(doc0, explicit)
    metric_items = _normalise_metrics(metrics, len(doc0["links"]))
    needs_run = _needs_run(metric_items) or trajectories
    mode = _prepare_base(doc0, sim0, torques, joint_trajectory, t_end, needs_run)
    if "simulation" in doc0:  # the run settings of every variant: refused before any run when bad
        read_simulation(doc0["simulation"], "sweep settings")

    variants = expand_variations(variations)
    cases = _cases(doc0, variants, mode)
    param_columns = list(dict.fromkeys(k for v in variants for k in v))
    settings, metric_names = _metric_identity(metric_items, input_end, settling_tolerance, settling_fraction)

    ck_path = _checkpoint_path(checkpoint) if checkpoint is not None else None
    traj_dir = _trajectory_dir(ck_path, trajectories)
    stored, done = _resume(ck_path, cases, metric_names, retry_failed, traj_dir)
    todo = _pending(cases, done)
    params_of = {cid: v for (cid, _), v in zip(cases, variants)}
    results = _Results(ck_path, stored, traj_dir, checkpoint_interval, params_of, param_columns,
                       json.dumps(metric_names))

    task_common = {"metrics": metric_items, "mode": mode, "settings": settings,
                   "keep_trajectories": bool(trajectories)}
    bar = _progress_bar(len(cases), len(cases) - len(todo), progress)
    try:
        _run_chunks(client, todo, task_common, chunk_size, threads,
                    functools.partial(_chunk_done, results, bar))
    finally:
        results.write(force=True)
        if bar is not None:
            bar.close()
    table = _result_table(cases, variants, param_columns, metric_items, results.rows, done, trajectories,
                          traj_dir, mode)
    table.attrs["swept_keys"] = list(param_columns)  # for flexarm.sweep_to_xarray
    return table
