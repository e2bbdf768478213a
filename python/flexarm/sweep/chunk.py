"""One chunk of variants: the unit of work of every execution back end.

:func:`_run_chunk` builds the arms of its variants from their model dicts,
runs them (one :func:`flexarm.simulate_batch` call per group of equal run
settings, or flexible inverse dynamics on a thread pool) and reduces each run
to its metrics. It runs the same on this process and on a Dask worker, so the
back ends give bit-identical numbers.
"""

from __future__ import annotations

import json
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Mapping

from ..model_file import model_from_dict
from ..settings import DEFAULT, default, method_names
from .inputs import _build_torques, _build_trajectory
from .metrics import _frequency_metrics, _input_end_of_torques, _run_metrics


def _error_text(err: BaseException) -> str:
    text = str(err) or type(err).__name__
    return text if isinstance(err, ValueError) else f"{type(err).__name__}: {text}"


def _error_text_of_result(r) -> str:
    message = getattr(r, "message", None)
    return str(message if message is not None else r)


def _new_row(case_id: str) -> dict:
    return {"case_id": case_id, "values": {}, "vectors": {}, "error": None, "trajectory": None}


# -- build -------------------------------------------------------------------


def _build_case(row: dict, doc: Mapping, metrics, mode: str) -> tuple | None:
    """Build the variant of `row` and fill its frequency metrics.

    → (row, arm, torque objects or trajectory spec, run settings) to run, or
    None when the mode runs nothing. Raises on the variant's own problems.
    """
    source = f"variant {row['case_id']}"
    # the torques are built here: their tables may be the sweep's own (flexarm.sweep.inputs)
    model = {k: v for k, v in doc.items() if k not in ("trajectory", "torques")}
    built_model = model_from_dict(model, source=source)
    arm, run_settings = built_model.arm, dict(built_model.simulation)
    torques = _build_torques(doc.get("torques"), arm.n_links, source) if mode == "simulate" else None
    _frequency_metrics(arm, metrics, row["values"], row["vectors"])
    if mode == "simulate":
        return row, arm, torques, run_settings
    if mode == "track":
        return row, arm, doc["trajectory"], run_settings
    return None


def _build_cases(cases, metrics, mode: str) -> tuple[list[dict], list[tuple]]:
    """(a row per case, the built cases to run); a variant that fails to build has its error in its row."""
    rows, built = [], []
    for case_id, doc in cases:
        row = _new_row(case_id)
        rows.append(row)
        try:
            item = _build_case(row, doc, metrics, mode)
        except Exception as err:  # the variant's own problem: reported in its row
            row["error"] = _error_text(err)
            continue
        if item is not None:
            built.append(item)
    return rows, built


# -- run ---------------------------------------------------------------------


def _simulate_group(arms, torques_list, settings: Mapping, threads) -> list:
    """Run a group of cases with the same run settings; → Trajectory or the error message, per case."""
    from ..batch import simulate_batch
    from ..simulation import Trajectory

    common = dict(t_end=settings["t_end"], dt=settings.get("dt"), q0=settings.get("q0"), qd0=settings.get("qd0"),
                  **{k: settings.get(k, DEFAULT)
                     for k in ("method", "record_every", "rtol", "atol", "rho_inf", "tangent", "tolerance", "output_dt")})
    try:
        results = simulate_batch(arms, torques_list, threads=threads, errors="return", **common)
    except ValueError as err:  # settings shared by the group (a varied dt = -1 ...): each case fails
        return [_error_text(err)] * len(arms)
    return [r if isinstance(r, Trajectory) else _error_text_of_result(r) for r in results]


def _simulate_built(built: list[tuple], threads) -> list:
    """Simulate the built cases, grouped by equal run settings; → a run or an error message per case."""
    groups: dict[str, list[int]] = {}
    for k, (_, _, _, rs) in enumerate(built):
        groups.setdefault(json.dumps(rs, sort_keys=True), []).append(k)
    runs: list[Any] = [None] * len(built)
    for members in groups.values():
        rs = built[members[0]][3]
        results = _simulate_group([built[k][1] for k in members], [built[k][2] for k in members], rs, threads)
        for k, r in zip(members, results):
            runs[k] = r
    return runs


def _track_one(arm, spec: Mapping, settings: Mapping):
    from ..tracking import track

    jt = _build_trajectory(spec)
    implicit = method_names().get(settings.get("method", default("method"))) == "generalized_alpha"
    result = track(arm, jt, settings.get("dt"), record_every=settings.get("record_every", DEFAULT),
                   t_end=settings.get("t_end"), initial_modes=spec.get("initial_modes", "static"),
                   method="generalized_alpha" if implicit else "rk4", rho_inf=settings.get("rho_inf", DEFAULT),
                   tolerance=settings.get("tolerance", DEFAULT), output_dt=settings.get("output_dt", DEFAULT))
    return result, jt.end_time


def _track_or_error(item: tuple, cancel: threading.Event | None = None):
    """(tracking result, end of the joint motion) of one built case, or the error message; a set
    `cancel` stops the run (as KeyboardInterrupt: this thread never sees the signal itself)."""
    from .. import tracking

    _, arm, spec, rs = item
    tracking.CANCEL.event = cancel
    try:
        return _track_one(arm, spec, rs)
    except (ValueError, RuntimeError, ArithmeticError) as err:
        return _error_text(err)
    finally:
        tracking.CANCEL.event = None


def _track_built(built: list[tuple], threads) -> list:
    """Track the built cases on a thread pool; → (result, t_u) or an error message per case. A
    Ctrl-C (in this, the main thread) cancels the running tracks at their next poll and the rest
    before they start, instead of waiting for them all."""
    workers = threads or os.cpu_count() or 1
    cancel = threading.Event()
    pool = ThreadPoolExecutor(max_workers=max(1, min(workers, len(built) or 1)))
    try:
        futures = [pool.submit(_track_or_error, item, cancel) for item in built]
        return [f.result() for f in futures]
    except BaseException:
        cancel.set()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    finally:
        pool.shutdown(wait=True)


# -- reduce ------------------------------------------------------------------


def _reduce(item: tuple, r, mode: str, metrics, settings: Mapping, keep_trajectory: bool) -> None:
    """The run metrics of one built case into its row (or the run's error)."""
    row, _, inputs, _ = item
    if isinstance(r, str):
        row["error"] = r
        return
    if mode == "track":
        r, t_u = r
    else:
        t_u = _input_end_of_torques(inputs)
    if settings.get("input_end") is not None:
        t_u = float(settings["input_end"])
    try:
        row["values"].update(_run_metrics(r, t_u, metrics, settings))
    except Exception as err:
        row["error"] = f"metric: {_error_text(err)}"
        row["values"] = {}
        row["vectors"] = {}
    if keep_trajectory:
        row["trajectory"] = r


def _run_chunk(task: Mapping) -> list[dict]:
    """Build, run and reduce the variants of one chunk (on this process or a Dask worker).

    task: {"cases": [(case_id, doc)], "metrics": [(column, spec)], "mode": "simulate" | "track" | "none",
    "threads", "keep_trajectories", "settings": {input_end, settling_tolerance, settling_fraction}}.
    Returns one dict per case: case_id, values {column: float}, vectors {name: [floats]}, error, trajectory.
    """
    from ..arm import Arm  # noqa: F401  (the Arm class model_file builds)

    mode = task["mode"]
    rows, built = _build_cases(task["cases"], task["metrics"], mode)
    if mode == "simulate":
        runs = _simulate_built(built, task.get("threads"))
    elif mode == "track":
        runs = _track_built(built, task.get("threads"))
    else:
        runs = []
    for item, r in zip(built, runs):
        _reduce(item, r, mode, task["metrics"], task["settings"], bool(task.get("keep_trajectories")))
    return rows
