"""Checkpoints of a sweep: finished rows in a Parquet or NPZ file, and resuming from it.

Each row is keyed by ``case_id`` (a hash of the variant's full model, inputs
and settings) and by the metric names it was computed with. Files are written
atomically (a temporary file, then rename), at most every
``checkpoint_interval`` seconds and always on the way out. Parquet needs
pyarrow; without it the checkpoint is written as NPZ beside the requested
path, with a warning.
"""

from __future__ import annotations

import json
import math
import os
import time
import warnings
from os import PathLike
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd

from .addressing import _plain_value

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

def _missing(value: Any) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def _load_run(path: Path, mode: str):
    if mode == "track":
        from ..tracking import TrackingResult

        return TrackingResult.from_npz(path)
    from ..simulation import Trajectory

    return Trajectory.load(path)


# ---------------------------------------------------------------------------
# Resume
# ---------------------------------------------------------------------------


def _trajectory_dir(ck_path: Path | None, trajectories: bool) -> Path | None:
    """Where the runs of a checkpointed sweep with trajectories=True are saved."""
    return ck_path.with_name(ck_path.name + ".trajectories") if (ck_path and trajectories) else None


def _reusable(rec: Mapping, wanted: set, metric_names: list[str], retry_failed: bool,
              traj_dir: Path | None) -> bool:
    """Whether a stored row answers a case of this sweep (same case, metrics, and its run saved if needed)."""
    cid = rec.get("case_id")
    if cid not in wanted or not set(metric_names) <= set(json.loads(rec.get("metrics") or "[]")):
        return False
    failed = not _missing(rec.get("error"))
    if failed and retry_failed:
        return False
    if traj_dir is not None and not failed and not (traj_dir / f"{cid}.npz").exists():
        return False
    return True


def _resume(ck_path: Path | None, cases: list, metric_names: list[str], retry_failed: bool,
            traj_dir: Path | None) -> tuple[pd.DataFrame, dict[str, dict]]:
    """(the stored checkpoint table, {case_id: stored row} of the cases it already answers)."""
    stored = pd.DataFrame()
    done: dict[str, dict] = {}
    if ck_path is None or not ck_path.exists():
        return stored, done
    stored = read_checkpoint(ck_path)
    wanted = {cid for cid, _ in cases}
    for rec in stored.to_dict("records"):
        if _reusable(rec, wanted, metric_names, retry_failed, traj_dir):
            done[rec.get("case_id")] = rec
    return stored, done


def _pending(cases: list, done: Mapping) -> list:
    """The cases still to run: not in the checkpoint, each case_id once."""
    todo = []
    seen = set()
    for cid, doc in cases:
        if cid in done or cid in seen:
            continue
        seen.add(cid)
        todo.append((cid, doc))
    return todo


# ---------------------------------------------------------------------------
# The rows as they finish
# ---------------------------------------------------------------------------


class _Results:
    """The rows of the finished chunks: kept for the table, and written to the checkpoint.

    path: the checkpoint file (None: none); stored: its previous rows;
    traj_dir: where runs are saved (None: not saved); params_of: {case_id:
    varied values}; param_columns, metric_tag: the columns of a record.
    """

    def __init__(self, path: Path | None, stored: pd.DataFrame, traj_dir: Path | None, interval: float,
                 params_of: Mapping[str, Mapping], param_columns: list[str], metric_tag: str):
        self.rows: dict[str, dict] = {}
        self._path, self._stored, self._traj_dir, self._interval = path, stored, traj_dir, interval
        self._params_of, self._param_columns, self._metric_tag = params_of, param_columns, metric_tag
        self._new_records: list[dict] = []
        self._last_write = time.monotonic()

    def _record(self, row: dict) -> dict:
        rec = {"case_id": row["case_id"]}
        rec.update({k: self._params_of[row["case_id"]].get(k) for k in self._param_columns})
        rec.update(row["values"])
        for name, vec in row["vectors"].items():
            rec[name] = json.dumps(vec)
        rec["error"] = row["error"]
        rec["metrics"] = self._metric_tag
        return rec

    def _save_run(self, row: dict) -> None:
        run = row["trajectory"]
        if self._traj_dir is not None and run is not None:
            self._traj_dir.mkdir(parents=True, exist_ok=True)
            target = self._traj_dir / f"{row['case_id']}.npz"
            run.save(target) if hasattr(run, "save") else run.to_npz(target)

    def accept(self, rows: list[dict], keep: bool = True) -> None:
        """Take finished rows; `keep` False: for this table only (not checkpointed, runs not saved)."""
        for row in rows:
            self.rows[row["case_id"]] = row
            if keep:
                self._new_records.append(self._record(row))
                self._save_run(row)

    def write(self, force: bool = False) -> None:
        """Write the checkpoint (the stored rows updated with the new ones), at most every `interval` s."""
        if self._path is None or not self._new_records:
            return
        if not force and time.monotonic() - self._last_write < self._interval:
            return
        fresh = pd.DataFrame(self._new_records)
        stored = self._stored
        table = fresh if stored.empty else pd.concat(
            [stored[~stored["case_id"].isin(set(fresh["case_id"]))], fresh], ignore_index=True)
        _write_table(table, self._path)
        self._last_write = time.monotonic()
