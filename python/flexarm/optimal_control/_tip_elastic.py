"""The tip inversion through elastic joints (docs/theory.md §21.8): the motor side of the exact
inversion.

In the reduced rotor model the links' equations (the θ and modal rows) see an elastic joint only
through its link torque τ = k (q_m − θ) + d (q̇_m − θ̇), which takes the place of a rigid joint's
input. The exact inversion therefore runs on the same arm with its joints made rigid and gives θ,
δ and τ(t); the motor coordinate and torque follow row by row,

    q_m = θ + e,   k e + d ė = τ,   τ_m = J_m r² q̈_m + b_m q̇_m + τ,

which needs τ̇ and τ̈. They are the exact time derivatives of the inversion's torque along its
own flow: with x = (q, q̇) and ẋ = F(x, p̈) the decoupled dynamics of the tip path,

    τ = U(x, p̈),   τ̇ = U_x F + U_p̈ p⃛,   τ̈ = (τ̇)_x F + (τ̇)_p̈ p⃛ + (τ̇)_p⃛ p⁗,

as CasADi forward derivatives (jtimes) of the library's own equations: no finite differences,
and the path's jerk and snap from its C⁴ interpolant.
"""

from __future__ import annotations

import numpy as np

from .. import _core
from ._common import casadi_modules


def rigid_joint_arm(arm):
    """The arm with every joint rigid (same links, hubs, payload, gravity and geometric level)."""
    from ..arm import Arm

    hubs = [_core.Hub(h.mass, h.inertia, h.friction, h.torque_limit, None) for h in arm.hubs]
    return Arm(arm.links, hubs, arm.payload, tuple(arm.gravity), geometry=arm.geometry)


def check_reduced(arm):
    """ValueError for a complete rotor model: the rotor's coupling with its carrier's acceleration puts
    q̈_m into the links' rows, which are then no longer those of a rigid-joint arm."""
    for i in arm.elastic_joints:
        rotor = arm.hubs[i].joint.rotor
        if rotor != "reduced":
            raise ValueError(f"hubs[{i}].joint.rotor = {rotor!r} is invalid for tip_inverse_dynamics: the complete "
                             "rotor model couples the motor with its carrier's acceleration, so the links' equations "
                             "are not those of a rigid-joint arm (docs/theory.md §21.8); use rotor='reduced'")


class MotorJets:
    """(τ, τ̇, τ̈, q̈) of the link-side inversion at (q, q̇, p̈, p⃛, p⁗), mapped over time points."""

    def __init__(self, inv):
        ca, _ = casadi_modules()
        N = inv.N
        q, qd = ca.SX.sym("q", N), ca.SX.sym("qd", N)
        a, j, s = ca.SX.sym("a", 2), ca.SX.sym("j", 2), ca.SX.sym("s", 2)
        qdd, u = inv.acc(q, qd, a)
        x, F = ca.vertcat(q, qd), ca.vertcat(qd, qdd)
        u1 = ca.jtimes(u, x, F) + ca.jtimes(u, a, j)
        u2 = ca.jtimes(u1, x, F) + ca.jtimes(u1, a, j) + ca.jtimes(u1, j, s)
        self.f = ca.Function("tip_motor_jets", [q, qd, a, j, s], [u, u1, u2, qdd])
        self._maps = {}

    def __call__(self, q, qd, a, j, s):
        P = q.shape[1]
        if P not in self._maps:
            self._maps[P] = self.f.map(P)
        return [np.asarray(v) for v in self._maps[P](q, qd, a, j, s)]


def _joint_offset(t, tau, tau1, k, d):
    """e(t) of k e + d ė = τ(t) from rest (e = τ/k at t[0]) on the uniform grid t, τ the cubic Hermite
    interpolant of its samples and exact derivatives: the filter is integrated exactly over each step,
    e_{j+1} = E e_j + w · (τ_j, τ_{j+1}, h τ̇_j, h τ̇_{j+1}), E = exp(−ch), c = k/d, with the weights
    w_i = (h/d) ∫₀¹ exp(−ch(1 − x)) H_i(x) dx by composite Gauss–Legendre quadrature (exact to round-off
    for any ch); the error is the interpolant's, O(h⁴ τ⁗)."""
    from scipy.signal import lfilter

    h = (t[-1] - t[0]) / (t.size - 1)
    a = k / d * h
    panels = max(1, int(np.ceil(a / 4.0)))
    xg, wg = np.polynomial.legendre.leggauss(16)
    edges = np.linspace(0.0, 1.0, panels + 1)
    x = np.concatenate([0.5 * (lo + hi) + 0.5 * (hi - lo) * xg for lo, hi in zip(edges[:-1], edges[1:])])
    wx = np.concatenate([0.5 * (hi - lo) * wg for lo, hi in zip(edges[:-1], edges[1:])]) * np.exp(-a * (1.0 - x))
    H = np.array([2 * x**3 - 3 * x**2 + 1, -2 * x**3 + 3 * x**2, x**3 - 2 * x**2 + x, x**3 - x**2])
    w = (h / d) * (H @ wx)
    f = w[0] * tau[:-1] + w[1] * tau[1:] + w[2] * h * tau1[:-1] + w[3] * h * tau1[1:]
    E = float(np.exp(-a))
    e0 = tau[0] / k
    rest = lfilter([1.0], [1.0, -E], f, zi=[E * e0])[0]
    return np.concatenate([[e0], rest])


def motor_side(arm, inv, t, q, qd, u):
    """(q, q̇, u, τ) of the elastic arm from the link side's inversion at times t: coordinates (dof, K)
    with the motor angles, the inputs (n, K) with each elastic joint's motor torque, τ (n, K) the link
    torques (the joint torsion plus damper of an elastic joint, the input of a rigid one)."""
    jets = getattr(inv, "_motor_jets", None)
    if jets is None:
        jets = inv._motor_jets = MotorJets(inv)
    ders = inv.path(t, order=4)
    tau, tau1, tau2, qdd = jets(q, qd, ders[2].T, ders[3].T, ders[4].T)
    Q, QD = np.zeros((arm.dof, t.size)), np.zeros((arm.dof, t.size))
    Q[:inv.N], QD[:inv.N] = q, qd
    U = tau.copy()
    for i in arm.elastic_joints:
        jnt, m = arm.hubs[i].joint, arm.motor_index(i)
        k, d = jnt.stiffness, jnt.damping
        if d == 0.0:
            e, e1, e2 = tau[i] / k, tau1[i] / k, tau2[i] / k
        else:
            e = _joint_offset(t, tau[i], tau1[i], k, d)
            e1 = (tau[i] - k * e) / d
            e2 = (tau1[i] - k * e1) / d
        Q[m], QD[m] = q[i] + e, qd[i] + e1
        U[i] = jnt.reflected_inertia * (qdd[i] + e2) + jnt.motor_friction * QD[m] + tau[i]
    return Q, QD, U, tau


def link_side_torques(arm, q, qd, u):
    """τ (n, K): k (q_m − θ) + d (q̇_m − θ̇) of each elastic joint, the input u of each rigid one."""
    tau = np.array(u, dtype=float, copy=True)
    for i in arm.elastic_joints:
        jnt, m = arm.hubs[i].joint, arm.motor_index(i)
        tau[i] = jnt.stiffness * (q[m] - q[i]) + jnt.damping * (qd[m] - qd[i])
    return tau
