"""Shared pieces of the optimal-control tools: the CasADi import, the interval map, static states.

x = (q, q̇) (2N), u = the n joint torques (docs/theory.md §2); the arm's own
equations come from :mod:`flexarm.casadi` (the operation tape of the C++ pass).
"""

from __future__ import annotations


import numpy as np

from .. import _core
from .._checks import positive_number, whole_number


class PlanningError(RuntimeError):
    """An optimal-control problem that has no (found) solution: infeasible limits, a duration
    shorter than the minimum time, or the solver's failure. ``status`` is the solver's return
    status (e.g. IPOPT's ``Infeasible_Problem_Detected``), or None for a request refused before
    solving."""

    def __init__(self, message: str, status: str | None = None, stats: dict | None = None):
        super().__init__(message)
        self.status = status
        self.stats = stats or {}


def casadi_modules():
    """(casadi, flexarm.casadi), or an ImportError naming the extra."""
    try:
        import casadi as ca
    except ImportError as exc:
        raise ImportError("optimal control needs CasADi, an optional dependency: pip install 'flexarm[casadi]'") from exc
    from .. import casadi as fc

    return ca, fc


def check_arm(arm) -> None:
    if not isinstance(arm, _core.Arm):
        raise ValueError(f"arm = {type(arm).__name__} is invalid: expected a flexarm.Arm")


def positive_int(name: str, value, minimum: int = 1) -> int:
    return whole_number(name, value, minimum)


def positive_float(name: str, value, allow_none: bool = False):
    return positive_number(name, value, allow_none=allow_none)


def per_joint(name: str, value, n: int, unit: str, allow_inf: bool = False) -> np.ndarray:
    """One positive value per joint (a single number applies to every joint)."""
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} is invalid: expected one number or {n} numbers [{unit}]") from None
    ok = arr > 0 if allow_inf else (arr > 0) & np.isfinite(arr)
    if np.any(np.isnan(arr)) or not np.all(ok):
        raise ValueError(f"{name} = {value!r} is invalid: expected positive{'' if allow_inf else ' finite'} values [{unit}]")
    return arr


def hub_angles(name: str, value, n: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} is invalid: expected {n} finite joint angles [rad]") from None
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} = {value!r} is invalid: expected {n} finite joint angles [rad]")
    return arr


def static_state(arm, theta: np.ndarray):
    """(x_static (2N), u_static (n)): the arm at rest with hub angles theta, the modal coordinates
    at their static deflection (K δ + G_δ(q) = 0) and the torques that hold it (u = G_θ(q)).

    With elastic joints (docs/theory.md §21) the motor angles are unknowns too: the joint spring
    holds the link (k (q_m − θ) = G_θ on the link's row) and the torque is the motor row's.
    Newton on those rows of the inverse dynamics at q̇ = q̈ = 0 (exact for no gravity: δ = 0).
    """
    n, N = arm.n_links, arm.dof
    q = np.zeros(N)
    q[:n] = theta
    motors = [int(arm.motor_index(i)) for i in arm.elastic_joints]
    q[motors] = q[list(arm.elastic_joints)]
    free = [k for k in range(n, N)]  # modal coordinates and motor angles
    rows = list(range(n, int(arm.link_dof))) + [int(i) for i in arm.elastic_joints]  # unactuated rows
    zero = np.zeros(N)
    inputs = [int(arm.input_index(i)) for i in range(n)]
    for _ in range(50):
        g = np.asarray(arm.inverse_dynamics(q, zero, zero), dtype=float)
        r = g[rows]
        if N == n or np.max(np.abs(r)) < 1e-13 * (1.0 + np.max(np.abs(g))):
            break
        # ∂g/∂q by central differences of the exact inverse dynamics (small, well conditioned: K dominates)
        J = np.empty((len(rows), len(free)))
        for j, k in enumerate(free):
            e = np.zeros(N)
            e[k] = 1e-7
            J[:, j] = (np.asarray(arm.inverse_dynamics(q + e, zero, zero))[rows]
                       - np.asarray(arm.inverse_dynamics(q - e, zero, zero))[rows]) / 2e-7
        q[free] -= np.linalg.solve(J, r)
    g = np.asarray(arm.inverse_dynamics(q, zero, zero), dtype=float)
    if N > n and np.max(np.abs(g[rows])) > 1e-9 * (1.0 + np.max(np.abs(g))):
        raise PlanningError(f"no static deflection found at hub angles {theta.tolist()} (gravity too strong "
                            "for the links' stiffness?)")
    return np.concatenate([q, zero]), g[inputs].copy()


def rk4_stable_step(arm) -> float:
    """RK4's stable step for the arm's highest frequency (as arm.step checks it)."""
    return float(_core.stable_step(arm, "rk4", None))


def tip_deflections(arm, q) -> np.ndarray:
    """w_i(l_i) of every link at q (n) [m]."""
    return np.array([arm.tip_deflection(q, i) for i in range(arm.n_links)], dtype=float)
