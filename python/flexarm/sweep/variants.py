"""The variants of a sweep: the base model dict, its run mode, and one full model dict per variant.

A variant is ``{key: value}`` (keys as :mod:`flexarm.sweep.addressing` reads
them); its case is ``(case_id, doc)``: the base document with the values set,
keyed by a hash of the whole document and the run mode.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
from os import PathLike
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from .. import _core
from ..model_file import ModelFile, arm_to_dict, load_model, read_model_dict
from .addressing import _plain_value, _set_parameter
from .inputs import _torque_specs, _trajectory_spec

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
        return _grid(variations)
    if isinstance(variations, (str, bytes)) or not isinstance(variations, Sequence):
        raise ValueError(f"variations = {variations!r} is invalid: expected a dict of lists (a grid), "
                         "a list of dicts or a DataFrame")
    out = []
    for i, v in enumerate(variations):
        if not isinstance(v, Mapping):
            raise ValueError(f"variations[{i}] = {v!r} is invalid: expected a dict {{key: value}}")
        out.append({str(k): _plain_value(x) for k, x in v.items()})
    return out

def _grid(variations: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """The cartesian product of the value lists, the last key varying fastest."""
    keys = list(variations)
    values = []
    for k in keys:
        v = variations[k]
        if isinstance(v, (str, bytes)) or not isinstance(v, (Sequence, np.ndarray, range, pd.Series)):
            raise ValueError(f"variations[{k!r}] = {v!r} is invalid: a grid needs a list of values per key "
                             "(give a list of dicts for explicit variants)")
        values.append([_plain_value(x) for x in (v.tolist() if hasattr(v, "tolist") else v)])
    return [dict(zip(keys, combo)) for combo in itertools.product(*values)]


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


def _run_settings(doc0: Mapping, explicit: Mapping[str, Any]) -> dict:
    """The base's [simulation] table overridden by the settings given to sweep() (None: not given)."""
    sim0 = dict(doc0.get("simulation") or {})
    if explicit.get("dt") is not None:  # a fixed step given replaces the model's accuracy target
        sim0.pop("tolerance", None)
        sim0.pop("output_dt", None)
    if explicit.get("tolerance") is not None:  # and an accuracy target the model's step and its output thinning
        sim0.pop("dt", None)
        sim0.pop("record_every", None)
    for k, v in explicit.items():
        if v is not None:
            sim0[k] = _plain_value(np.asarray(v, dtype=float)) if k in ("q0", "qd0") else _plain_value(v)
    return sim0


def _set_inputs(doc0: dict, sim0: dict, torques, joint_trajectory, t_end, needs_run: bool) -> str:
    """Put the inputs of the runs into the base document; → the mode "track", "simulate" or "none"."""
    if joint_trajectory is not None:
        if torques is not None:
            raise ValueError("torques and joint_trajectory: give one (torques are simulated, a joint "
                             "trajectory is tracked by inverse dynamics)")
        if t_end is None:  # a model file's t_end is for its torques; the motion sets its own end
            sim0.pop("t_end", None)
        doc0["trajectory"] = _trajectory_spec(joint_trajectory)
        doc0.pop("torques", None)
        return "track"
    if not needs_run:
        return "none"
    n_links = len(doc0["links"])
    if torques is not None:
        doc0["torques"] = _torque_specs(torques, n_links, sim0)
    elif not doc0.get("torques"):
        raise ValueError("torques is missing: the metrics need a run; give torques (one per joint), "
                         "a joint_trajectory, a model file with [[torques]], or only frequency metrics")
    return "simulate"


def _prepare_base(doc0: dict, sim0: dict, torques, joint_trajectory, t_end, needs_run: bool) -> str:
    """The base document of every variant (in place: inputs and run settings); → the run mode."""
    mode = _set_inputs(doc0, sim0, torques, joint_trajectory, t_end, needs_run)
    if sim0:
        doc0["simulation"] = sim0
    else:
        doc0.pop("simulation", None)
    if mode == "none":
        doc0.pop("torques", None)
        doc0.pop("simulation", None)
    return mode


def _case_id(doc: Mapping) -> str:
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:20]


def _case(doc0: Mapping, variant: Mapping[str, Any], mode: str) -> tuple[str, dict]:
    """(case_id, model dict) of one variant; raises ValueError for a key that addresses nothing."""
    doc = copy.deepcopy(doc0)
    for key, value in variant.items():
        _set_parameter(doc, key, value)
    sim = doc.get("simulation")
    if isinstance(sim, dict):  # a varied step replaces the model's accuracy target, and the reverse
        varied = {k.removeprefix("simulation.") for k in variant}  # "dt" is "simulation.dt", ...
        if "dt" in varied:
            sim.pop("tolerance", None)
            sim.pop("output_dt", None)
        elif "tolerance" in varied:
            sim.pop("dt", None)
            if "record_every" not in varied:  # the output thinning of the step replaced
                sim.pop("record_every", None)
    if mode == "none":
        doc.pop("simulation", None)
    else:
        # no dt: the tolerance mode (tolerance 1e-3 unless given)
        for k in () if mode == "track" else ("t_end",):
            if (doc.get("simulation") or {}).get(k) is None:
                raise ValueError(f"{k} is missing: give {k}= (or vary it, or use a model file with "
                                 f"[simulation] {k})")
    return _case_id({"mode": mode, "doc": doc}), doc


def _cases(doc0: Mapping, variants: list[dict], mode: str) -> list[tuple[str, dict]]:
    return [_case(doc0, v, mode) for v in variants]
