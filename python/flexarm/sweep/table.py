"""The result table of a sweep: one row per variant, from fresh runs and checkpointed rows.

Columns: the varied keys, the metric columns (a frequency metric without
``[k]`` as one column ``name[k]`` per frequency, NaN where a variant has
fewer), ``error``, ``case_id`` and, with ``trajectories=True``, ``trajectory``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Mapping

import pandas as pd

from .checkpoint import _load_run, _missing
from .metrics import _is_vector_metric


def _saved_outcome(saved: Mapping, metric_items) -> tuple[dict, dict, str | None]:
    """(values, vectors, error) of a row read back from the checkpoint."""
    values, vectors = {}, {}
    error = None if _missing(saved.get("error")) else saved["error"]
    for column, spec in metric_items:
        if _is_vector_metric(spec):
            raw = saved.get(column)
            vectors[column] = json.loads(raw) if isinstance(raw, str) else []
        elif column in saved and error is None:
            values[column] = float(saved[column])
    return values, vectors, error


def _outcome(cid: str, results: Mapping, done: Mapping, metric_items, trajectories: bool,
             traj_dir: Path | None, mode: str) -> tuple:
    """(values, vectors, error, run) of one case: from this sweep's runs, else from the checkpoint."""
    if cid in results:
        row = results[cid]
        return row["values"], row["vectors"], row["error"], row["trajectory"]
    values, vectors, error = _saved_outcome(done[cid], metric_items)
    traj = _load_run(traj_dir / f"{cid}.npz", mode) if (trajectories and error is None) else None
    return values, vectors, error, traj


def _metric_columns(metric_items, vector_len: Mapping[str, int]) -> list[str]:
    columns = []
    for column, spec in metric_items:
        if _is_vector_metric(spec):
            columns += [f"{column}[{k}]" for k in range(vector_len.get(column, 0))]
        else:
            columns.append(column)
    return columns


def _flat_row(rec: Mapping, param_columns, metric_items, vector_len: Mapping[str, int], trajectories: bool) -> dict:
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
    return out


def _result_table(cases, variants, param_columns: list[str], metric_items, results: Mapping, done: Mapping,
                  trajectories: bool, traj_dir: Path | None, mode: str) -> pd.DataFrame:
    """The DataFrame sweep() returns, in the order of the variants."""
    records = []
    vector_len: dict[str, int] = {}
    for (cid, _), v in zip(cases, variants):
        values, vectors, error, traj = _outcome(cid, results, done, metric_items, trajectories, traj_dir, mode)
        for column, _spec in metric_items:
            if column in vectors:
                vector_len[column] = max(vector_len.get(column, 0), len(vectors[column]))
        rec = {k: v.get(k) for k in param_columns}
        rec["_values"], rec["_vectors"] = values, vectors
        rec["error"], rec["case_id"] = error, cid
        if trajectories:
            rec["trajectory"] = traj
        records.append(rec)

    columns = list(param_columns) + _metric_columns(metric_items, vector_len)
    rows_out = [_flat_row(rec, param_columns, metric_items, vector_len, trajectories) for rec in records]
    tail = ["error", "case_id"] + (["trajectory"] if trajectories else [])
    table = pd.DataFrame(rows_out, columns=columns + tail)
    for column in columns[len(param_columns):]:
        table[column] = table[column].astype(float)
    table["error"] = table["error"].astype(object).where(table["error"].notna(), None)
    return table
