"""The labelled exports behind :mod:`flexarm.labelled` (layout: that module's docstring).

Below :mod:`flexarm.simulation` and :mod:`flexarm.tracking`, whose ``to_xarray``/``to_pandas``
methods call it: nothing here imports their classes (a Dataset is read back into the fields of a
Trajectory, which :meth:`flexarm.Trajectory.from_xarray` builds).
"""

from __future__ import annotations

import json
from typing import Any, Sequence

import numpy as np
import pandas as pd

__all__ = ["trajectory_to_xarray", "trajectory_fields_from_xarray", "trajectory_to_pandas", "tracking_to_xarray",
           "tracking_to_pandas", "sweep_to_xarray", "require_xarray"]

DELTA_UNIT = "kg^(1/2) m"


def require_xarray():
    """The xarray module, or an ImportError that says how to install it."""
    try:
        import xarray
    except ImportError as err:
        raise ImportError("this export needs xarray, an optional dependency of flexarm: "
                          "pip install 'flexarm[xarray]'") from err
    return xarray


# ---------------------------------------------------------------------------
# Helpers: mode counts, splitting q, attributes
# ---------------------------------------------------------------------------


def _mode_counts(n_links: int, dof: int, metadata: dict, arm=None, mode_counts=None) -> list[int]:
    dof -= len(metadata.get("elastic_joints", []))  # the motor coordinates come after the modal ones
    if hasattr(mode_counts, "mode_count") and hasattr(mode_counts, "n_links"):  # to_xarray(arm): its counts
        arm, mode_counts = mode_counts, None
    if mode_counts is None:
        mode_counts = metadata.get("mode_counts")
    if mode_counts is None and arm is not None:
        mode_counts = [int(arm.mode_count(i)) for i in range(arm.n_links)]
    if mode_counts is None and dof == n_links:
        mode_counts = [0] * n_links
    if mode_counts is None:
        raise ValueError(f"mode_counts: unknown for this result ({dof - n_links} modal coordinates over "
                         f"{n_links} links); pass mode_counts=[modes of link 0, …]")
    try:
        counts = [int(m) for m in mode_counts]
    except (TypeError, ValueError):
        raise ValueError(f"mode_counts = {mode_counts!r} is invalid: expected the modes of each link, e.g. [2, 2], "
                         "or the arm") from None
    if len(counts) != n_links or any(m < 0 for m in counts) or n_links + sum(counts) != dof:
        raise ValueError(f"mode_counts = {counts}: expected {n_links} counts >= 0 summing to "
                         f"dof − n_links = {dof - n_links}")
    return counts


def _mode_width(counts: Sequence[int]) -> int:
    """The length of the ``mode`` dimension: the largest mode count, and at least 1. An all-rigid
    arm gets one all-NaN mode: netCDF-3 (scipy's engine, xarray's default without netCDF4) reads a
    dimension of length 0 as its record dimension and cannot open such a file again."""
    return max(1, max(counts, default=0))


def _split_modal(x: np.ndarray, n: int, counts: Sequence[int]) -> np.ndarray:
    """(K, N) → (K, n, m_max) modal part, NaN-padded."""
    m_max = _mode_width(counts)
    out = np.full((x.shape[0], n, m_max), np.nan)
    k = n
    for i, m in enumerate(counts):
        out[:, i, :m] = x[:, k:k + m]
        k += m
    return out


def _join_modal(theta: np.ndarray, delta: np.ndarray, counts: Sequence[int]) -> np.ndarray:
    parts = [theta] + [delta[:, i, :m] for i, m in enumerate(counts)]
    return np.concatenate(parts, axis=1)


def _plain(value: Any) -> Any:
    """A value netCDF can store as an attribute (str, number, list of numbers), or None to drop it."""
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)):
        return int(value)
    if isinstance(value, (int, float, str, np.integer, np.floating)):
        return value.item() if isinstance(value, np.generic) else value
    if isinstance(value, (list, tuple, np.ndarray)):
        items = list(np.asarray(value).ravel()) if isinstance(value, np.ndarray) else list(value)
        if all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) for v in items):
            return [v.item() if isinstance(v, np.generic) else v for v in items]
        if all(isinstance(v, str) for v in items):
            return "; ".join(items)
    return json.dumps(value, default=str)


def _arm_summary(counts: Sequence[int], arm=None, arm_dict: dict | None = None) -> str:
    lengths = None
    if arm is not None:
        lengths = [float(l.length) for l in arm.links]
    elif arm_dict is not None and arm_dict.get("links"):
        lengths = [float(l.get("length", np.nan)) for l in arm_dict["links"]]
    text = f"{len(counts)} links, modes {'+'.join(str(m) for m in counts)}"
    if lengths is not None:
        text += ", lengths " + ", ".join(f"{x:g}" for x in lengths) + " m"
    return text


def _run_attrs(metadata: dict, counts: Sequence[int], arm=None) -> dict[str, Any]:
    from ._core import __version__

    attrs: dict[str, Any] = {}
    arm_dict = metadata.get("arm")
    if arm_dict is None and arm is not None and hasattr(arm, "to_dict"):
        arm_dict = arm.to_dict()
    encoded: dict[str, str] = {}  # key -> how it was flattened, so that from_xarray restores it
    for key, value in metadata.items():
        if key in ("arm", "model_toml", "path", "mode_counts"):
            continue
        v = _plain(value)
        if v is None:
            continue
        attrs[key] = v
        if isinstance(v, str) and not isinstance(value, str):
            strings = isinstance(value, (list, tuple, np.ndarray)) and all(isinstance(x, str) for x in value)
            encoded[key] = "strings" if strings else "json"
    if encoded:
        attrs["encoded_attrs"] = json.dumps(encoded)
    attrs["mode_counts"] = [int(m) for m in counts]
    attrs["arm"] = _arm_summary(counts, arm, arm_dict)
    if arm_dict is not None:
        attrs["arm_model"] = json.dumps(arm_dict)
    attrs.setdefault("flexarm_version", __version__)
    return attrs


def _var(dims, data, units: str, long_name: str):
    return (dims, np.asarray(data, dtype=float), {"units": units, "long_name": long_name})


def _coords(t: np.ndarray, n: int, m_max: int) -> dict[str, Any]:
    return {"time": ("time", np.asarray(t, dtype=float), {"units": "s", "long_name": "time"}),
            "joint": ("joint", np.arange(n), {"long_name": "joint index (joint i drives link i)"}),
            "link": ("link", np.arange(n), {"long_name": "link index"}),
            "mode": ("mode", np.arange(1, m_max + 1), {"long_name": "mode number of the link (1-based)"}),
            "axis": ("axis", np.array(["x", "y"]), {"long_name": "world-frame component"})}


# ---------------------------------------------------------------------------
# Trajectory
# ---------------------------------------------------------------------------


def trajectory_to_xarray(traj, mode_counts: Sequence[int] | None = None):
    """A :class:`flexarm.Trajectory` as an :class:`xarray.Dataset` (layout: module docstring)."""
    xr = require_xarray()
    n, N = traj.n_links, traj.dof
    arm = traj.arm
    counts = _mode_counts(n, N, traj.metadata, arm, mode_counts)
    data_vars = {
        "theta": _var(("time", "joint"), traj.q[:, :n], "rad", "joint angle θ"),
        "delta": _var(("time", "link", "mode"), _split_modal(traj.q, n, counts), DELTA_UNIT,
                      "modal amplitude δ (unit-modal-mass modes, docs/theory.md §5)"),
        "theta_dot": _var(("time", "joint"), traj.qd[:, :n], "rad/s", "joint rate dθ/dt"),
        "delta_dot": _var(("time", "link", "mode"), _split_modal(traj.qd, n, counts), DELTA_UNIT + "/s",
                          "modal rate dδ/dt"),
        "tau": _var(("time", "joint"), traj.tau, "N m", "joint torque τ"),
        "kinetic_energy": _var(("time",), traj.energy[:, 0], "J", "kinetic energy T"),
        "potential_energy": _var(("time",), traj.energy[:, 1], "J", "potential energy U"),
        "end_effector": _var(("time", "axis"), traj.end_effector, "m", "end-effector position"),
        "tip_deflection": _var(("time", "link"), traj.tip_deflections, "m", "tip deflection w_i(l_i)"),
    }
    coords = _coords(traj.t, n, _mode_width(counts))
    if traj.elastic_joints:  # only with elastic joints: a rigid-joint arm's Dataset is as before
        data_vars.update(_motor_vars(traj))
        coords["motor"] = ("motor", np.asarray(traj.elastic_joints),
                           {"long_name": "joint index of each elastic joint's motor (docs/theory.md §21)"})
    return xr.Dataset(data_vars, coords=coords, attrs=_run_attrs(traj.metadata, counts, arm))


def _motor_vars(traj) -> dict[str, Any]:
    """q_m, q̇_m and the joint torsion k (q_m − θ) of the elastic joints, dimension ``motor``."""
    return {"q_m": _var(("time", "motor"), traj.motor_angles, "rad", "motor angle q_m (link side)"),
            "q_m_dot": _var(("time", "motor"), traj.motor_velocities, "rad/s", "motor rate dq_m/dt"),
            "torsion": _var(("time", "motor"), traj.joint_torsions, "N m", "joint torsion k (q_m − θ)")}


def trajectory_fields_from_xarray(ds) -> tuple:
    """The arguments of ``Trajectory(t, q, qd, tau, energy, end_effector, tip_deflections, metadata)``
    of a Dataset written by :func:`trajectory_to_xarray`."""
    missing = [v for v in ("theta", "delta", "theta_dot", "delta_dot", "tau", "kinetic_energy",
                           "potential_energy", "end_effector", "tip_deflection") if v not in ds]
    if missing or "mode_counts" not in ds.attrs:
        raise ValueError(f"dataset: not a flexarm trajectory (missing {', '.join(missing) or 'mode_counts'})")
    counts = [int(m) for m in np.atleast_1d(ds.attrs["mode_counts"])]
    order = lambda name, dims: ds[name].transpose(*dims).to_numpy()  # noqa: E731
    q = _join_modal(order("theta", ("time", "joint")), order("delta", ("time", "link", "mode")), counts)
    qd = _join_modal(order("theta_dot", ("time", "joint")), order("delta_dot", ("time", "link", "mode")), counts)
    if "q_m" in ds:  # elastic joints: the motor coordinates after the modal ones
        q = np.concatenate([q, order("q_m", ("time", "motor"))], axis=1)
        qd = np.concatenate([qd, order("q_m_dot", ("time", "motor"))], axis=1)
    energy = np.column_stack([ds["kinetic_energy"].to_numpy(), ds["potential_energy"].to_numpy()])
    metadata = {k: v for k, v in ds.attrs.items()
                if k not in ("arm", "arm_model", "flexarm_version", "encoded_attrs")}
    # dicts (the error estimate per signal, ...) were stored as JSON and lists of strings joined
    for key, how in json.loads(ds.attrs.get("encoded_attrs", "{}")).items():
        if key in metadata:
            metadata[key] = json.loads(metadata[key]) if how == "json" else metadata[key].split("; ")
    metadata["mode_counts"] = counts
    metadata["n_links"], metadata["dof"] = len(counts), q.shape[1]
    if "q_m" in ds:
        metadata["elastic_joints"] = [int(i) for i in ds["motor"].to_numpy()]
        metadata["joint_stiffness"] = [float(k) for k in np.atleast_1d(ds.attrs["joint_stiffness"])]
    if "arm_model" in ds.attrs:
        metadata["arm"] = json.loads(ds.attrs["arm_model"])
    return (ds["time"].to_numpy(), q, qd, order("tau", ("time", "joint")), energy,
            order("end_effector", ("time", "axis")), order("tip_deflection", ("time", "link")), metadata)


def _wide(t, columns: dict[str, tuple[np.ndarray, str]], attrs: dict[str, Any]) -> pd.DataFrame:
    df = pd.DataFrame({k: v for k, (v, _) in columns.items()}, index=pd.Index(np.asarray(t, float), name="time"))
    df.attrs.update(attrs)
    df.attrs["units"] = {"time": "s", **{k: u for k, (_, u) in columns.items()}}
    return df


def _q_columns(prefix_theta: str, prefix_delta: str, x: np.ndarray, n: int, counts, unit_theta: str,
               unit_delta: str) -> dict[str, tuple[np.ndarray, str]]:
    cols = {f"{prefix_theta}[{i}]": (x[:, i], unit_theta) for i in range(n)}
    k = n
    for i, m in enumerate(counts):
        for j in range(m):
            cols[f"{prefix_delta}[{i},{j + 1}]"] = (x[:, k], unit_delta)
            k += 1
    return cols


def trajectory_to_pandas(traj, mode_counts: Sequence[int] | None = None) -> pd.DataFrame:
    """A :class:`flexarm.Trajectory` as a wide DataFrame indexed by ``time`` (see the module docstring)."""
    n, N = traj.n_links, traj.dof
    arm = traj.arm
    counts = _mode_counts(n, N, traj.metadata, arm, mode_counts)
    cols = _q_columns("theta", "delta", traj.q, n, counts, "rad", DELTA_UNIT)
    cols.update(_q_columns("theta_dot", "delta_dot", traj.qd, n, counts, "rad/s", DELTA_UNIT + "/s"))
    cols.update({f"tau[{i}]": (traj.tau[:, i], "N m") for i in range(n)})
    cols["kinetic_energy"] = (traj.energy[:, 0], "J")
    cols["potential_energy"] = (traj.energy[:, 1], "J")
    cols["end_effector_x"] = (traj.end_effector[:, 0], "m")
    cols["end_effector_y"] = (traj.end_effector[:, 1], "m")
    cols.update({f"tip_deflection[{i}]": (traj.tip_deflections[:, i], "m") for i in range(n)})
    for c, i in enumerate(traj.elastic_joints):  # elastic joints only
        cols[f"q_m[{i}]"] = (traj.motor_angles[:, c], "rad")
        cols[f"q_m_dot[{i}]"] = (traj.motor_velocities[:, c], "rad/s")
        cols[f"torsion[{i}]"] = (traj.joint_torsions[:, c], "N m")
    return _wide(traj.t, cols, _run_attrs(traj.metadata, counts, arm))


# ---------------------------------------------------------------------------
# TrackingResult
# ---------------------------------------------------------------------------


def _tracking_metadata(res) -> dict[str, Any]:
    meta = {k: v for k, v in res.metadata.items()}
    for k in ("dt", "record_every", "steps", "stable_step", "static_iterations"):
        meta[k] = getattr(res, k)
    return meta


def tracking_to_xarray(res, mode_counts: Sequence[int] | None = None):
    """A :class:`flexarm.TrackingResult` as an :class:`xarray.Dataset` (layout: module docstring)."""
    xr = require_xarray()
    n, N = res.n_links, res.link_dof
    meta = _tracking_metadata(res)
    counts = _mode_counts(n, N, meta, None, mode_counts)
    split = lambda x: _split_modal(x, n, counts)  # noqa: E731
    data_vars = {
        "theta": _var(("time", "joint"), res.q[:, :n], "rad", "joint angle θ (prescribed)"),
        "delta": _var(("time", "link", "mode"), split(res.q), DELTA_UNIT,
                      "modal amplitude δ (unit-modal-mass modes, docs/theory.md §5)"),
        "theta_dot": _var(("time", "joint"), res.qd[:, :n], "rad/s", "joint rate dθ/dt"),
        "delta_dot": _var(("time", "link", "mode"), split(res.qd), DELTA_UNIT + "/s", "modal rate dδ/dt"),
        "theta_ddot": _var(("time", "joint"), res.qdd[:, :n], "rad/s^2", "joint acceleration d²θ/dt²"),
        "delta_ddot": _var(("time", "link", "mode"), split(res.qdd), DELTA_UNIT + "/s^2",
                           "modal acceleration d²δ/dt²"),
        "tau": _var(("time", "joint"), res.tau, "N m", "joint torque τ"),
        "reaction_force": _var(("time", "joint", "axis"), res.reaction_forces, "N",
                               "world-frame force at the joint on everything beyond it"),
        "tip_deflection": _var(("time", "link"), res.tip_deflections, "m", "tip deflection w_i(l_i)"),
        "end_effector": _var(("time", "axis"), res.end_effector, "m", "end-effector position"),
        "end_effector_velocity": _var(("time", "axis"), res.end_effector_velocity, "m/s", "end-effector velocity"),
        "end_effector_acceleration": _var(("time", "axis"), res.end_effector_acceleration, "m/s^2",
                                          "end-effector acceleration"),
        "commanded_end_effector": _var(("time", "axis"), res.commanded_end_effector, "m",
                                       "rigid-arm end effector at θ(t) (the commanded path)"),
        "deviation": _var(("time", "axis"), res.deviation, "m", "end effector minus the commanded path"),
        "com_position": _var(("time", "link", "axis"), res.com_position, "m", "link centre of mass"),
        "com_velocity": _var(("time", "link", "axis"), res.com_velocity, "m/s", "link centre-of-mass velocity"),
        "com_acceleration": _var(("time", "link", "axis"), res.com_acceleration, "m/s^2",
                                 "link centre-of-mass acceleration"),
    }
    coords = _coords(res.t, n, _mode_width(counts))
    if res.motor_joints:  # elastic joints (docs/theory.md §21.7)
        coords = {**coords, "motor": list(res.motor_joints)}
        data_vars["motor_angle"] = _var(("time", "motor"), res.motor_angles, "rad", "motor angle q_m (link side)")
        data_vars["link_torque"] = _var(("time", "joint"), res.link_torques, "N m",
                                        "torque on the link's hub (joint spring and damper if elastic)")
    return xr.Dataset(data_vars, coords=coords, attrs=_run_attrs(meta, counts))


def tracking_to_pandas(res, mode_counts: Sequence[int] | None = None) -> pd.DataFrame:
    """A :class:`flexarm.TrackingResult` as a wide DataFrame indexed by ``time`` (see the module docstring)."""
    n, N = res.n_links, res.link_dof
    meta = _tracking_metadata(res)
    counts = _mode_counts(n, N, meta, None, mode_counts)
    cols = _q_columns("theta", "delta", res.q, n, counts, "rad", DELTA_UNIT)
    cols.update(_q_columns("theta_dot", "delta_dot", res.qd, n, counts, "rad/s", DELTA_UNIT + "/s"))
    cols.update(_q_columns("theta_ddot", "delta_ddot", res.qdd, n, counts, "rad/s^2", DELTA_UNIT + "/s^2"))
    cols.update({f"tau[{i}]": (res.tau[:, i], "N m") for i in range(n)})
    for c, j in enumerate(res.motor_joints):  # elastic joints (docs/theory.md §21.7)
        cols[f"motor_angle[{j}]"] = (res.motor_angles[:, c], "rad")
        cols[f"link_torque[{j}]"] = (res.link_torques[:, j], "N m")
    for i in range(n):
        cols[f"reaction_force[{i}]_x"] = (res.reaction_forces[:, i, 0], "N")
        cols[f"reaction_force[{i}]_y"] = (res.reaction_forces[:, i, 1], "N")
    cols.update({f"tip_deflection[{i}]": (res.tip_deflections[:, i], "m") for i in range(n)})
    for name, arr, unit in (("end_effector", res.end_effector, "m"),
                            ("end_effector_velocity", res.end_effector_velocity, "m/s"),
                            ("end_effector_acceleration", res.end_effector_acceleration, "m/s^2"),
                            ("commanded_end_effector", res.commanded_end_effector, "m"),
                            ("deviation", res.deviation, "m")):
        cols[f"{name}_x"], cols[f"{name}_y"] = (arr[:, 0], unit), (arr[:, 1], unit)
    for name, arr, unit in (("com_position", res.com_position, "m"), ("com_velocity", res.com_velocity, "m/s"),
                            ("com_acceleration", res.com_acceleration, "m/s^2")):
        for i in range(n):
            cols[f"{name}[{i}]_x"], cols[f"{name}[{i}]_y"] = (arr[:, i, 0], unit), (arr[:, i, 1], unit)
    return _wide(res.t, cols, _run_attrs(meta, counts))


# ---------------------------------------------------------------------------
# Sweep tables
# ---------------------------------------------------------------------------


def sweep_to_xarray(table: pd.DataFrame, keys: Sequence[str] | None = None):
    """A :func:`flexarm.sweep` table as an :class:`xarray.Dataset` with one dimension per swept key.

    keys: the swept keys, in order (default ``table.attrs["swept_keys"]`` when
    the table carries it). Every other column becomes a variable over those
    dimensions (metrics as floats, ``error`` and ``case_id`` as strings; the
    ``trajectory`` objects of ``trajectories=True`` are left out). A
    combination of values absent from the table is NaN (a list of variants
    need not fill the grid). Each key's coordinate holds its values in order
    of first appearance. Raises ValueError for an unknown key or when two
    rows share the same combination of values (then the keys do not
    identify the variants: pass all of them).
    """
    xr = require_xarray()
    if keys is None:
        keys = table.attrs.get("swept_keys")
        if keys is None:
            raise ValueError("keys: this table does not say which keys were swept; "
                             "pass keys=[the varied parameter names]")
    keys = [str(k) for k in ([keys] if isinstance(keys, str) else keys)]
    if not keys:
        raise ValueError("keys: expected at least one swept key")
    unknown = [k for k in keys if k not in table.columns]
    if unknown:
        raise ValueError(f"keys {unknown}: not columns of the table; expected some of {list(table.columns)}")
    dup = table.duplicated(subset=keys, keep=False)
    if dup.any():
        first = table.loc[dup, keys].iloc[0].to_dict()
        raise ValueError(f"keys {keys}: {int(dup.sum())} rows share a combination of values (e.g. {first}); "
                         "pass every varied key")
    body = table.drop(columns=[c for c in ("trajectory",) if c in table.columns])
    for c in ("error", "case_id"):
        if c in body.columns:
            body[c] = body[c].map(lambda v: "" if v is None or (isinstance(v, float) and np.isnan(v)) else str(v))
    # Each row placed by the position of its values among each key's levels, in order of first
    # appearance. A variant of a list that leaves a key at the base's value has NaN there, which
    # is a level of its own (reindexing a MultiIndex cannot match NaN, and Dataset.from_dataframe
    # sorts the levels: a variant was lost and another put at the wrong value).
    levels = [pd.Index(pd.unique(body[k])) for k in keys]
    where = tuple(level.get_indexer(body[k]) for level, k in zip(levels, keys))
    shape = tuple(len(level) for level in levels)
    data_vars = {}
    for c in body.columns:
        if c in keys:
            continue
        if c in ("error", "case_id"):
            cells = np.full(shape, "", dtype=object)
            cells[where] = body[c].to_numpy(object)
            data_vars[c] = (keys, cells.astype(str))
            continue
        try:
            cells = np.full(shape, np.nan)
            cells[where] = body[c].to_numpy(float)
        except (TypeError, ValueError):  # a column that is not numbers: kept as objects, None where absent
            cells = np.full(shape, None, dtype=object)
            cells[where] = body[c].to_numpy(object)
        data_vars[c] = (keys, cells)
    ds = xr.Dataset(data_vars, coords={k: level.to_numpy() for k, level in zip(keys, levels)})
    ds.attrs["swept_keys"] = "; ".join(keys)
    for k, v in table.attrs.items():
        if k != "swept_keys":
            pv = _plain(v)
            if pv is not None:
                ds.attrs[str(k)] = pv
    return ds
