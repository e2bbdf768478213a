"""Trajectories and their named signals (hub angles, rates, tip deflections, torques), with summary statistics."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

# ---------------------------------------------------------------------------
# Trajectories: anything with t, q, qd (and tau) arrays
# ---------------------------------------------------------------------------


@dataclass
class TrajectoryData:
    """Plain arrays of a run: t (K,), q (K, N), qd (K, N), tau (K, n) or None."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray | None = None
    source: Any = None


_ALIASES = {"t": ("t", "time", "times"), "q": ("q",), "qd": ("qd", "q_dot", "qdot"),
            "tau": ("tau", "torque", "torques")}


def _lookup(obj: Any, name: str):
    for key in _ALIASES[name]:
        if isinstance(obj, Mapping) or hasattr(obj, "files"):  # dict or np.load(...) archive
            try:
                return obj[key]
            except (KeyError, IndexError):
                continue
        elif hasattr(obj, key):
            value = getattr(obj, key)
            return value() if callable(value) else value
    return None


def as_trajectory(traj: Any) -> TrajectoryData:
    """View a :class:`flexarm.Trajectory`, a dict or an ``.npz`` archive as arrays.

    Needs ``t`` (K,), ``q`` (K, N) and ``qd`` (K, N); ``tau`` (K, n) is optional.
    """
    if isinstance(traj, TrajectoryData):
        return traj
    t, q, qd, tau = (_lookup(traj, k) for k in ("t", "q", "qd", "tau"))
    if t is None or q is None or qd is None:
        raise ValueError("trajectory: expected an object or mapping with arrays t (K,), q (K, N) and qd (K, N)")
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.atleast_2d(np.asarray(q, dtype=float))
    qd = np.atleast_2d(np.asarray(qd, dtype=float))
    if q.shape[0] != t.size or qd.shape != q.shape:
        raise ValueError(f"trajectory: q {q.shape} and qd {qd.shape} must both be (len(t) = {t.size}, N)")
    if tau is not None:
        tau = np.atleast_2d(np.asarray(tau, dtype=float))
        if tau.shape[0] != t.size:
            raise ValueError(f"trajectory: tau {tau.shape} must have len(t) = {t.size} rows")
    return TrajectoryData(t, q, qd, tau, traj)


def _per_sample(fn, q: np.ndarray, *more: np.ndarray) -> np.ndarray:
    return np.array([fn(*row) for row in zip(q, *more)])


def _recorded(tr: TrajectoryData, name: str, shape: tuple[int, int]) -> np.ndarray | None:
    """An array the simulation already recorded (flexarm.Trajectory.<name>), if it fits."""
    src = tr.source
    if src is None:
        return None
    try:
        value = src[name] if isinstance(src, Mapping) or hasattr(src, "files") else getattr(src, name, None)
    except (KeyError, IndexError):
        return None
    if value is None or callable(value):
        return None
    value = np.asarray(value, dtype=float)
    return value if value.shape == shape else None


def tip_deflections(arm, traj) -> np.ndarray:
    """w_i(l_i) of every link along a trajectory [m], shape (K, n) (docs/theory.md §6)."""
    tr = as_trajectory(traj)
    rec = _recorded(tr, "tip_deflections", (tr.t.size, arm.n_links))
    if rec is not None:
        return rec
    return np.column_stack([_per_sample(lambda q, i=i: arm.tip_deflection(q, i), tr.q)
                            for i in range(arm.n_links)])


def end_effector_path(arm, traj) -> np.ndarray:
    """End-effector position p_n(l_n) along a trajectory [m], shape (K, 2)."""
    tr = as_trajectory(traj)
    rec = _recorded(tr, "end_effector", (tr.t.size, 2))
    if rec is not None:
        return rec
    return _per_sample(lambda q: np.asarray(arm.end_effector(q)), tr.q).reshape(-1, 2)


def energies(arm, traj) -> np.ndarray:
    """(kinetic, potential) energy along a trajectory [J], shape (K, 2)."""
    tr = as_trajectory(traj)
    rec = _recorded(tr, "energy", (tr.t.size, 2))
    if rec is not None:
        return rec
    return _per_sample(lambda q, qd: np.asarray(arm.energy(q, qd), dtype=float), tr.q, tr.qd).reshape(-1, 2)


# ---------------------------------------------------------------------------
# Named signals of a trajectory
# ---------------------------------------------------------------------------

_SIGNAL_RE = re.compile(r"^(theta|theta_dot|tip|tau|q|qd)\[(\d+)\]$")
_MOTOR_RE = re.compile(r"^(q_m|q_m_dot|torsion)\[(\d+)\]$")


def _elastic_joints(tr: TrajectoryData, arm) -> dict[int, tuple[int, float]]:
    """{joint: (index of q_m in q, stiffness k)} of the elastic joints (from the arm, else the
    trajectory's metadata); empty for rigid joints."""
    if arm is not None:
        return {int(i): (int(arm.motor_index(i)), float(arm.hubs[i].joint.stiffness)) for i in arm.elastic_joints}
    meta = getattr(tr.source, "metadata", None) or {}
    ids, ks = meta.get("elastic_joints", []), meta.get("joint_stiffness", [])
    N = tr.q.shape[1]
    return {int(i): (N - len(ids) + c, float(k)) for c, (i, k) in enumerate(zip(ids, ks))}


def _motor_signal(tr: TrajectoryData, name: str, arm) -> tuple[np.ndarray, str, str]:
    m = _MOTOR_RE.match(name)
    kind, i = m.group(1), int(m.group(2))
    joints = _elastic_joints(tr, arm)
    if i not in joints:
        raise ValueError(f"signal = {name!r}: joint {i} is not elastic; expected one of the elastic joints "
                         f"{sorted(joints) or '(none: every joint is rigid)'}")
    k_m, k = joints[i]
    if kind == "q_m":
        return tr.q[:, k_m], f"q_m{i}", "rad"
    if kind == "q_m_dot":
        return tr.qd[:, k_m], f"q̇_m{i}", "rad/s"
    return k * (tr.q[:, k_m] - tr.q[:, i]), f"joint torsion {i}", "N m"


def signal_names(arm) -> list[str]:
    """Names accepted by :func:`get_signal` for this arm (0-based indices).

    ``theta[i]`` hub angle, ``theta_dot[i]`` hub velocity, ``tip[i]`` tip
    deflection of link i, ``tau[i]`` joint torque, ``q[k]`` / ``qd[k]`` any
    generalised coordinate, ``ee_x`` / ``ee_y`` end effector, ``energy`` T + U; for each
    elastic joint i (docs/theory.md §21) also ``q_m[i]`` motor angle, ``q_m_dot[i]`` motor rate
    and ``torsion[i]`` joint-spring torque k (q_m − θ).
    """
    n, dof = arm.n_links, arm.dof
    motors = [f"{kind}[{i}]" for kind in ("q_m", "q_m_dot", "torsion") for i in arm.elastic_joints]
    names = [f"theta[{i}]" for i in range(n)] + [f"theta_dot[{i}]" for i in range(n)]
    names += [f"tip[{i}]" for i in range(n)] + [f"tau[{i}]" for i in range(n)]
    names += [f"q[{k}]" for k in range(dof)] + [f"qd[{k}]" for k in range(dof)]
    return names + ["ee_x", "ee_y", "energy"] + motors


def get_signal(traj, name: str, arm=None) -> tuple[np.ndarray, str, str]:
    """(values (K,), label, unit) of a named signal (see :func:`signal_names`)."""
    tr = as_trajectory(traj)
    if _MOTOR_RE.match(name):
        return _motor_signal(tr, name, arm)
    m = _SIGNAL_RE.match(name)
    need_arm = name in ("ee_x", "ee_y", "energy") or (m is not None and m.group(1) == "tip")
    if need_arm and arm is None:
        raise ValueError(f"signal = {name!r} needs the arm: pass arm=")
    if m:
        kind, k = m.group(1), int(m.group(2))
        limit = {"theta": tr.q.shape[1], "theta_dot": tr.q.shape[1], "q": tr.q.shape[1],
                 "qd": tr.q.shape[1], "tip": None, "tau": None}[kind]
        if arm is not None and kind in ("theta", "theta_dot", "tip", "tau"):
            limit = arm.n_links
        elif kind in ("theta", "theta_dot"):  # the joints: as many as torques (q also holds the modes)
            joints = tr.tau.shape[1] if tr.tau is not None else (getattr(tr, "metadata", None) or {}).get("n_links")
            if joints is None:
                raise ValueError(f"signal = {name!r}: which columns of q are joint angles needs the arm: pass arm=")
            limit = int(joints)
        if kind == "tau":
            if tr.tau is None:
                raise ValueError(f"signal = {name!r}: this trajectory has no torques (tau)")
            limit = tr.tau.shape[1]
        if limit is not None and k >= limit:
            raise ValueError(f"signal = {name!r}: index {k} out of range; expected 0 to {limit - 1}")
        if kind == "theta":
            return tr.q[:, k], f"θ{k}", "rad"
        if kind == "theta_dot":
            return tr.qd[:, k], f"θ̇{k}", "rad/s"
        if kind == "q":
            return tr.q[:, k], f"q[{k}]", "rad" if arm is not None and k < arm.n_links else ""
        if kind == "qd":
            return tr.qd[:, k], f"q̇[{k}]", "rad/s" if arm is not None and k < arm.n_links else ""
        if kind == "tau":
            return tr.tau[:, k], f"τ{k}", "N m"
        return tip_deflections(arm, tr)[:, k], f"tip deflection {k}", "m"
    if name in ("ee_x", "ee_y"):
        path = end_effector_path(arm, tr)
        return path[:, 0 if name == "ee_x" else 1], f"end effector {name[-1]}", "m"
    if name == "energy":
        return energies(arm, tr).sum(axis=1), "T + U", "J"
    raise ValueError(f"signal = {name!r} is unknown: expected theta[i], theta_dot[i], tip[i], tau[i], "
                     "q[k], qd[k], ee_x, ee_y, energy, or q_m[i], q_m_dot[i], torsion[i] of an elastic joint i")



# ---------------------------------------------------------------------------
# Summary statistics and table formatting
# ---------------------------------------------------------------------------


def accuracy_line(traj) -> str | None:
    """One line on a tolerance-driven run's accuracy: the estimate, the method and the steps."""
    est = getattr(traj, "error_estimate", None)
    if not est:
        return None
    worst = max(est, key=est.get)
    meta = traj.metadata
    return (f"# accuracy: estimated error at most {est[worst]:.2g} of the range ({worst}; tolerance "
            f"{meta['tolerance']:g}), {meta['method']} at dt = {meta['dt']:.3g} s, {meta['steps']} steps "
            f"({meta['total_steps']} over {len(meta['run_steps'])} runs with the {meta['error_estimator']} estimate)")


def summary_statistics(traj, arm=None, signals: Sequence[str] | None = None) -> pd.DataFrame:
    """min / max / mean / RMS / final value of each signal of a trajectory.

    signals: names of :func:`get_signal` (default: hub angles, hub velocities,
    torques, and with the arm, tip deflections and the end effector).
    """
    tr = as_trajectory(traj)
    if signals is None:
        n = arm.n_links if arm is not None else (tr.tau.shape[1] if tr.tau is not None else tr.q.shape[1])
        signals = [f"theta[{i}]" for i in range(n)] + [f"theta_dot[{i}]" for i in range(n)]
        if tr.tau is not None:
            signals += [f"tau[{i}]" for i in range(tr.tau.shape[1])]
        if arm is not None:
            signals += [f"tip[{i}]" for i in range(n)] + ["ee_x", "ee_y"]
        signals += [f"{kind}[{i}]" for kind in ("q_m", "torsion") for i in _elastic_joints(tr, arm)]
    rows = []
    for s in signals:
        y, label, unit = get_signal(tr, s, arm)
        rows.append({"signal": s, "unit": unit, "min": float(np.min(y)), "max": float(np.max(y)),
                     "mean": float(np.mean(y)), "rms": float(np.sqrt(np.mean(y * y))), "final": float(y[-1])})
    columns = ["signal", "unit", "min", "max", "mean", "rms", "final"]
    estimate = getattr(traj, "error_estimate", None)
    if estimate:  # a tolerance-driven run: its estimated error per signal (relative to the range)
        names = {"tip": "tip_deflection", "ee_x": "end_effector_x", "ee_y": "end_effector_y"}
        for row in rows:
            base, _, index = row["signal"].partition("[")
            key = names.get(base, base) + ("[" + index if index else "")
            row["error_estimate"] = float(estimate.get(key, np.nan))
        columns.append("error_estimate")
    return pd.DataFrame(rows, columns=columns)
