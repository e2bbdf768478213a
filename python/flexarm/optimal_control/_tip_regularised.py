"""The regularised (least-squares) stable inversion of a tip path (docs/theory.md §20.1).

When the decoupling matrix J M⁻¹B of the tip output is nearly singular (the De Luca arm: both
torques accelerate the tip almost along one direction), the exact inversion's zero dynamics are
not hyperbolic along the path and have no bounded solution. Instead, over the extended window
[t_0 − t_pre, t_1 + t_post], the torques minimise

    J = ½ ∫ ( |y(q) − p(t)|² / σ_y² + |u − u_r(t)|² / σ_u² ) dt,    ẋ = f(x, u),

with the arm at rest at the path's first point at the start and at its last point at the end
(x fixed at both ends), u_r the rigid arm's inverse dynamics along the rigid inverse kinematics
of the path (σ_y, σ_u the tip and torque scales). Pontryagin's conditions: f is affine in u, so
u* = u_r − σ_u² (∂f/∂u)ᵀ λ, and

    ẋ = f(x, u*),   λ̇ = −∂H/∂x (x, u*, λ),   H = ½|y − p|²/σ_y² + ½|u − u_r|²/σ_u² + λᵀ f,

a two-point boundary-value problem in (x, λ) (4N states, x given at both ends), solved by
collocation (scipy's solve_bvp) with the exact Jacobian of the right-hand side from CasADi
(mapped over the mesh). Its linearisation at rest is Hamiltonian (eigenvalues ±s_i), so the
pre- and post-actuation lengths follow from the slowest |Re s_i| as for the exact inversion; the
tip error is O(σ_y² / σ_u²) times the torque correction the flexible arm needs.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .. import _core
from ._common import PlanningError, casadi_modules


class _Hamiltonian:
    """The optimality system ż = F(z, p(t), u_r(t)) of z = (x, λ) as mapped CasADi functions."""

    def __init__(self, arm, path_fn, elbow):
        ca, fc = casadi_modules()
        self.ca, self.arm, self.path_fn, self.elbow = ca, arm, path_fn, elbow
        self.n, self.N = arm.n_links, arm.dof
        self.lengths = [arm.links[i].length for i in range(self.n)]
        self.idyn = fc.inverse_dynamics(arm)
        self.joints = [int(i) for i in arm.elastic_joints]
        self.motors = [int(arm.motor_index(i)) for i in self.joints]
        self._maps, self._refs = {}, {}

    def build(self, compiled=False):
        """The functions of (z, p, u_r, w), z = (x, μ) with the scaled costate μ = σ_y σ_u λ and
        w = (σ_y, σ_u) (one build, and one compilation, serves the whole continuation in σ_y). The
        scaling balances the two coupling blocks of the Jacobian, ∂ẋ/∂μ = −(σ_u/σ_y) B Bᵀ and
        ∂μ̇/∂x ∋ −(σ_u/σ_y) Jᵀ J, which with λ itself are σ_u² B Bᵀ and Jᵀ J / σ_y² (ten decades apart
        for the De Luca arm at σ_y = 5e-5 m: the collocation matrix's LU then met exact zero pivots)."""
        ca, fc = casadi_modules()
        arm, n, N = self.arm, self.n, self.N
        x, mu, u = ca.SX.sym("x", 2 * N), ca.SX.sym("mu", 2 * N), ca.SX.sym("u", n)
        p, ur, w = ca.SX.sym("p", 2), ca.SX.sym("ur", n), ca.SX.sym("w", 2)
        xdot = fc.dynamics(arm)(x, u)
        Bm = ca.substitute(ca.jacobian(xdot, u), u, ca.DM.zeros(n))  # ∂f/∂u (f affine in u)
        y = fc.kinematics(arm)(x[:N])[0]
        sy, su = w[0], w[1]
        lam = mu / (sy * su)
        H = 0.5 * ca.sumsqr(y - p) / sy**2 + 0.5 * ca.sumsqr(u - ur) / su**2 + ca.dot(lam, xdot)
        ustar = ur - su**2 * ca.mtimes(Bm.T, lam)
        rhs = ca.substitute(ca.vertcat(xdot, -(sy * su) * ca.gradient(H, x)), u, ustar)
        z = ca.vertcat(x, mu)
        self.F = ca.Function("tip_ls_rhs", [z, p, ur, w], [rhs])
        self.dF = ca.Function("tip_ls_jac", [z, p, ur, w], [ca.jacobian(rhs, z)])
        self.U = ca.Function("tip_ls_u", [z, p, ur, w], [ustar, y])
        if compiled:
            from ._codegen import compiled as compile_c

            self.F, self.dF, self.U = (compile_c(f) for f in (self.F, self.dF, self.U))
        self._maps = {}
        self.w = None

    def scales(self, sigma_y, sigma_u, z=None):
        """Set the scales; z (the previous solution, rows (x, μ)) rescaled in place to the same λ."""
        if z is not None and self.w is not None:
            z[2 * self.N:] *= sigma_y * sigma_u / (self.w[0] * self.w[1])
        self.w = np.array([float(sigma_y), float(sigma_u)])

    def _mapped(self, f, P):
        key = (f.name(), P)
        if key not in self._maps:
            self._maps[key] = f.map(P)
        return self._maps[key]

    def reference(self, t):
        """(p (2, P), u_r (n, P), θ_r (n, P), θ̇_r (n, P)): the path and the rigid arm's torques along it
        (the last few meshes' kept: the solver evaluates the same points many times)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        key = t.tobytes()
        if key not in self._refs:
            if len(self._refs) >= 8:
                self._refs.pop(next(iter(self._refs)))
            self._refs[key] = self._reference(t)
        return self._refs[key]

    def _reference(self, t):
        p, v, a = self.path_fn(np.atleast_1d(t))
        th, thd, thdd = _core.two_link_ik_motion(self.lengths[0], self.lengths[1], p, v, a, self.elbow)
        th, thd, thdd = (np.array(z, dtype=float).T for z in (th, thd, thdd))
        N, n, P = self.N, self.n, p.shape[0]
        q, qd, qdd = np.zeros((N, P)), np.zeros((N, P)), np.zeros((N, P))
        q[:n], qd[:n], qdd[:n] = th, thd, thdd
        if self.motors:  # the motor angles of elastic joints with their links (the springs relaxed)
            q[self.motors], qd[self.motors], qdd[self.motors] = th[self.joints], thd[self.joints], thdd[self.joints]
        g = np.asarray(self._mapped(self.idyn, P)(q, qd, qdd))
        ur = g[:n].copy()
        for i, m in zip(self.joints, self.motors):  # the motor supplies the link's torque and its rotor's
            ur[i] += g[m]
        return p.T, ur, th, thd

    def rhs(self, t, z):
        p, ur, _, _ = self.reference(t)
        return np.asarray(self._mapped(self.F, z.shape[1])(z, p, ur, self.w))

    def jac(self, t, z):
        p, ur, _, _ = self.reference(t)
        k, P = z.shape
        d = np.asarray(self._mapped(self.dF, P)(z, p, ur, self.w)).reshape(k, P, k)
        return np.transpose(d, (0, 2, 1))

    def controls(self, t, z):
        p, ur, _, _ = self.reference(t)
        u, y = self._mapped(self.U, z.shape[1])(z, p, ur, self.w)
        return np.asarray(u), np.asarray(y), p


def rest_state(ham, t):
    """The rest state (2N) with the rigid inverse kinematics of the path point at t (no gravity:
    exact; the library's presets are horizontal)."""
    _, _, th, _ = ham.reference(np.array([t]))
    x = np.zeros(2 * ham.N)
    x[:ham.n] = th[:, 0]
    x[ham.motors] = th[ham.joints, 0]
    return x


def hamiltonian_eigenvalues(ham, t, x):
    z = np.concatenate([x, np.zeros_like(x)])[:, None]
    return np.linalg.eigvals(ham.jac(np.array([t]), z)[:, :, 0])


def solve_regularised(arm, path_fn, t0, t1, elbow, sigma_y, sigma_u, pre, post, decay, tol, max_nodes, dt,
                      verbose, breaks=(), compiled=False):
    """(t, q, qd, u, tip, path, pre, post, eigenvalues, stats) of the regularised inversion."""
    from scipy.integrate import solve_bvp

    started = time.perf_counter()
    ham = _Hamiltonian(arm, path_fn, elbow)
    if sigma_u is None:  # the peak rigid torque along the path
        sigma_u = max(float(np.max(np.abs(ham.reference(np.linspace(t0, t1, 401))[1]))), 1e-6)
    ham.build(compiled)
    ham.scales(sigma_y, sigma_u)
    N = ham.N
    xs, xg = rest_state(ham, t0), rest_state(ham, t1)
    lam_s, lam_g = hamiltonian_eigenvalues(ham, t0, xs), hamiltonian_eigenvalues(ham, t1, xg)
    sig = min(np.min(np.abs(lam_s.real)), np.min(np.abs(lam_g.real)))
    if not sig > 1e-9 * max(np.max(np.abs(lam_s)), 1.0):
        raise PlanningError("the regularised inversion's optimality system has eigenvalues on the imaginary axis "
                            f"at rest (slowest |Re s| = {sig:.3g} 1/s): a mode the tip cannot observe or the torques "
                            "cannot move; add modal damping")
    # x is fixed at both ends, so any window is rest to rest; the decay length of the slowest, barely
    # seen modes can be many seconds, so the default is capped at 30 % of the path's duration
    window = min(math.log(1 / decay) / sig, 0.3 * (t1 - t0))
    pre = window if pre is None else pre
    post = window if post is None else post
    ta, tb = t0 - pre, t1 + post
    rate = float(max(np.max(np.abs(lam_s)), np.max(np.abs(lam_g))))
    nodes = int(min(max_nodes // 4, max(400, math.ceil((tb - ta) * min(rate, 2000.0)))))
    pts = [np.linspace(ta, tb, nodes)]
    for b in (ta, tb, t0, t1) + tuple(breaks):
        pts.append(np.clip(b + np.linspace(-8, 8, 81) / rate, ta, tb))
    x = np.unique(np.concatenate(pts))
    _, _, th, thd = ham.reference(x)
    y = np.zeros((4 * N, x.size))
    y[:ham.n], y[N:N + ham.n] = th, thd
    y[ham.motors], y[[N + m for m in ham.motors]] = th[ham.joints], thd[ham.joints]

    def bc(za, zb):
        return np.concatenate([za[:2 * N] - xs, zb[:2 * N] - xg])

    def bc_jac(za, zb):
        k = 4 * N
        Ja, Jb = np.zeros((k, k)), np.zeros((k, k))
        Ja[:2 * N, :2 * N] = np.eye(2 * N)
        Jb[2 * N:, :2 * N] = np.eye(2 * N)
        return Ja, Jb

    # continuation in the tip scale: from 1e-4 m (Newton converges from the rigid first guess) down to σ_y
    # by factors of at most 2 (a decade at once leaves the old mesh far from the new boundary layers)
    steps = max(0, math.ceil(math.log2(1e-4 / sigma_y) - 1e-9))
    scales = [max(sigma_y, 1e-4 / 2.0**k) for k in range(steps + 1)] if sigma_y < 1e-4 else [sigma_y]
    for s in scales:
        ham.scales(s, sigma_u, y)
        sol = solve_bvp(ham.rhs, bc, x, y, fun_jac=ham.jac, bc_jac=bc_jac, tol=tol, max_nodes=max_nodes,
                        verbose=2 if verbose else 0)
        if not sol.success:
            raise PlanningError(f"the regularised inversion's boundary-value solver failed at tip scale {s:g} m: "
                                f"{sol.message} (status {sol.status}; raise max_nodes or tol, or raise tip_scale)",
                                str(sol.status))
        x, y = sol.x, sol.y.copy()
    rate = float(np.max(np.abs(hamiltonian_eigenvalues(ham, t0, xs))))
    # the linear torque tables' O(dt²) error rings on after the path (De Luca, 1 s line: end hub rate 5.2e-6
    # rad/s at 0.1 ms, 2.1e-7 at 20 µs), so the default is finer than the fastest layers need
    dt = min(2.5e-5, 0.025 / rate) if dt is None else dt
    K = max(2, int(math.ceil((tb - ta) / dt - 1e-9)) + 1)
    t = np.linspace(ta, tb, K)
    z = sol.sol(t)
    u, tip, p = ham.controls(t, z)
    stats = {"status": int(sol.status), "message": sol.message, "nodes": int(sol.x.size),
             "max_residual": float(np.max(sol.rms_residuals)), "wall_time": time.perf_counter() - started,
             "method": "regularised", "tip_scale": sigma_y, "torque_scale": sigma_u,
             "hold": ham.reference(np.array([tb]))[1][:, 0]}  # the rigid static torque at the end's rest state
    return t, z[:N], z[N:2 * N], u, tip, p, pre, post, lam_s, stats
