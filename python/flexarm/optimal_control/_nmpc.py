"""NMPC: receding-horizon control of the arm by real-time-iteration SQP (docs/optimal_control.md).

Each sample linearises the multiple-shooting problem at the previous solution shifted by one
interval (one C++ call for the whole horizon, ``Arm.linearize_horizon``: the end states and exact
sensitivities of every interval's RK4 map, docs/theory.md §14), condenses the state deviations out
(δx_{k+1} = A_k δx_k + B_k δu_k + d_k, d_k the shooting defects, δx_0 = the measured state − the
predicted one; ``condense_horizon``, O(K²) in C++) and solves one box-constrained QP in the
torques (an exact active-set method, or CasADi's qrqp / qpOASES). mode="nlp" instead iterates the
same SQP step to convergence every sample."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from .. import _core
from ._common import (casadi_modules, check_arm, hub_angles, per_joint, positive_float, positive_int,
                      rk4_stable_step, static_state, tip_deflections)


class NMPC:
    """Receding-horizon controller: minimise Σ_k |x_k − x_ref|²_Q + |u_k − u_ref|²_R + |x_K − x_ref|²_P over
    `horizon` [s] of ZOH intervals of `dt` [s], |u| ≤ torque_limit, from the measured state.

    goal: the n hub angles of the reference (x_ref the static state there, u_ref its holding torque).
    Q: (2N, 2N) or 2N diagonal weights; R: (n, n) or n. P: terminal weight (default the discrete
    Riccati solution of the linearisation at the goal). torque_limit: default the arm's limits.
    mode: "rti" (one QP per sample) or "nlp" (SQP iterated to convergence, at most max_sqp).
    qp_solver: "box" (a primal–dual active-set method on the condensed box QP, warm-started from
    the previous sample's active set; qrqp when it does not settle), "qrqp" or "qpoases" (CasADi).
    refresh: None (every interval's sensitivities recomputed every sample: exact RTI) or r (the
    first r intervals and r others in turn; the rest reuse earlier sensitivities, the defects stay
    exact, so a converged solution is still the NMPC's own).
    threads: worker threads of the horizon linearisation (1: none; 0: one per hardware thread).
    ``.control(t, x)`` → u (n); ``.solve_times`` lists the wall time of every call [s].
    """

    def __init__(self, arm, horizon: float, dt: float, Q, R, goal, P=None, torque_limit=None, mode: str = "rti",
                 substeps: int | None = None, max_sqp: int = 10, qp_solver: str = "box",
                 refresh: int | None = None, delay: bool = False, threads: int = 1):
        ca, _ = casadi_modules()
        check_arm(arm)
        self.arm, self.n, self.N = arm, arm.n_links, arm.dof
        nx, n = 2 * self.N, self.n
        self.dt = positive_float("dt", dt)
        self.K = positive_int("horizon / dt", int(round(positive_float("horizon", horizon) / self.dt)), 2)
        if mode not in ("rti", "nlp"):
            raise ValueError(f"mode = {mode!r} is invalid: expected 'rti' or 'nlp'")
        self.mode, self.max_sqp = mode, positive_int("max_sqp", max_sqp)
        self.Q, self.R = _weight("Q", Q, nx), _weight("R", R, n, definite=True)
        lim = np.asarray(arm.torque_limits, dtype=float) if torque_limit is None else torque_limit
        self.tau = per_joint("torque_limit", lim, n, "N m", allow_inf=True)
        stable = rk4_stable_step(arm)
        self.m = int(math.ceil(self.dt / (0.5 * stable))) if substeps is None else positive_int("substeps", substeps)
        if self.dt / self.m > stable:
            raise ValueError(f"substeps = {substeps!r} is invalid: dt/substeps above RK4's stable step {stable:.4g} s")
        self.x_ref, self.u_ref = static_state(arm, hub_angles("goal", goal, n))
        A, B = self._step(self.x_ref, self.u_ref)[1:]
        self.P = scipy.linalg.solve_discrete_are(A, B, self.Q, self.R) if P is None else _weight("P", P, nx)
        self.U = np.tile(self.u_ref, (self.K, 1))
        self.X = None
        self.solve_times: list[float] = []
        self.qp_iterations: list[int] = []
        self.refresh = None if refresh is None else positive_int("refresh", refresh)
        if not isinstance(delay, bool):
            raise ValueError(f"delay = {delay!r} is invalid: expected True or False")
        self.delay, self._u_now = delay, self.u_ref.copy()
        self.threads = positive_int("threads", threads, 0)
        self._jac, self._turn = None, 0
        if qp_solver not in ("box", "qrqp", "qpoases"):
            raise ValueError(f"qp_solver = {qp_solver!r} is invalid: expected 'box', 'qrqp' or 'qpoases'")
        self.qp_solver = qp_solver
        self._active = None
        Hs = ca.Sparsity.dense(n * self.K, n * self.K)
        self._qp = None if qp_solver == "box" else ca.conic("flexarm_nmpc_qp", qp_solver, {"h": Hs, "a": ca.Sparsity(0, n * self.K)},
                            {"printLevel": "none"} if qp_solver == "qpoases" else
                            {"print_iter": False, "print_header": False, "print_info": False} if qp_solver == "qrqp" else {})

    def _step(self, x, u):
        states, A, B = self.arm.rollout(x, u[None, :], self.dt, "rk4", self.m, True, False)
        return states[-1], A, B

    def _fresh(self):
        """Which intervals get new A_k, B_k this sample: all (refresh=None); otherwise the first
        `refresh` intervals and `refresh` more in turn, and any without stored ones."""
        K = self.K
        if self.refresh is None:
            return None
        r = self.refresh
        groups = max(1, -(-(K - r) // r))  # the intervals after the first r, in groups of r
        return [self._jac[k] is None or k < r or (k - r) // r == self._turn % groups for k in range(K)]

    def _linearization(self):
        """(Φ(x̄_k, ū_k) (K, 2N), A (K, 2N, 2N), B (K, 2N, n)) in one call for the horizon: exact every
        time (refresh=None); otherwise A_k, B_k of the intervals not in _fresh() are kept from earlier
        samples (shifted with the horizon), while Φ — the defects — is always evaluated exactly."""
        fresh = self._fresh()
        ends, A, B = self.arm.linearize_horizon(self.X[:-1], self.U, self.dt, "rk4", self.m,
                                                True if fresh is None else fresh, self.threads, False)
        if fresh is not None:
            for k in range(self.K):
                if fresh[k]:
                    self._jac[k] = (A[k], B[k])
                else:
                    A[k], B[k] = self._jac[k]
        return ends, A, B

    def _sqp_step(self, x):
        """One condensed QP about (self.X, self.U) from the measured x; updates both."""
        K, n = self.K, self.n
        if self.X is None:
            self.X = np.vstack([x] + [self._step(x, self.U[0])[0]] * K)
        if self.refresh is not None and self._jac is None:
            self._jac = [None] * K
        ends, A, B = self._linearization()
        if getattr(self, "_W", None) is None:
            self._W = np.stack([self.Q] * (K - 1) + [self.P])
        H, g, G, c = _core.condense_horizon(A, B, ends - self.X[1:], x - self.X[0], self._W, self.R,
                                            self.X[1:] - self.x_ref, self.U - self.u_ref)
        lb = (np.clip(-self.tau - self.U, -1e20, 1e20)).ravel()
        ub = (np.clip(self.tau - self.U, -1e20, 1e20)).ravel()
        if self._qp is None:
            du, iters, self._active = box_qp(H, g, lb, ub, self._active)
        if self._qp is not None or du is None:  # qrqp / qpOASES, or the active-set method did not settle
            sol = self._qp_fallback()(h=H, g=g, lbx=lb, ubx=ub)
            du = np.asarray(sol["x"]).ravel()
            iters = int(self._qp_fallback().stats().get("iter_count", -1) or -1)
            self._active = None
        self.U = np.clip(self.U + du.reshape(K, n), -self.tau, self.tau)
        self.X = np.vstack([x[None, :], self.X[1:] + c + np.matmul(G, du)])
        self.qp_iterations.append(iters)
        return float(np.max(np.abs(du)))

    def _qp_fallback(self):
        if self._qp is None:
            ca, _ = casadi_modules()
            self._qp = ca.conic("flexarm_nmpc_qp", "qrqp", {"h": ca.Sparsity.dense(self.n * self.K, self.n * self.K),
                                                           "a": ca.Sparsity(0, self.n * self.K)},
                                {"print_iter": False, "print_header": False, "print_info": False})
            self.qp_solver_used_fallback = True
        return self._qp

    def control(self, t: float, x) -> np.ndarray:
        """The torque to hold over the next dt from the measured state x (2N) at time t. With
        delay=True (a one-sample computation delay) the torque is for the interval after the next:
        the state is first predicted over the next dt under the torque already sent."""
        x = np.asarray(x, dtype=float).ravel()
        if x.shape != (2 * self.N,) or not np.all(np.isfinite(x)):
            raise ValueError(f"x has shape {x.shape} or is not finite: expected 2N = {2 * self.N} finite values")
        t0 = time.perf_counter()
        if self.delay:
            x = self.arm.rollout(x, self._u_now[None, :], self.dt, "rk4", self.m, False, False)[-1]
        if self.mode == "rti":
            self._sqp_step(x)
        else:
            for _ in range(self.max_sqp):
                if self._sqp_step(x) < 1e-8 * (1 + np.max(np.abs(self.U))):
                    break
        u = self.U[0].copy()
        self._u_now = u
        # warm start of the next sample: the solution shifted by one interval
        self.U = np.vstack([self.U[1:], self.U[-1:]])
        if self._active is not None:
            self._active = np.concatenate([self._active[self.n:], self._active[-self.n:]])
        if self._jac is not None:
            self._jac = self._jac[1:] + [None]
            self._turn += 1
        last = self.arm.rollout(self.X[-1], self.U[-1][None, :], self.dt, "rk4", self.m, False, False)[-1]
        self.X = np.vstack([self.X[1:], last[None, :]])
        self.solve_times.append(time.perf_counter() - t0)
        return u


def box_qp(H, g, lb, ub, active=None, max_iter: int = 50):
    """min ½ uᵀHu + gᵀu subject to lb ≤ u ≤ ub (H positive definite) by the primal–dual active-set
    method of Hintermüller, Ito and Kunisch (2002), in C++ (``flexarm/box_qp.hpp``): guess the
    variables at their bounds, solve the rest exactly (Cholesky), update the sets from u − μ (μ = Hu + g
    the gradient) until they repeat. ``active``: the previous sample's sets (−1 lower, +1 upper, 0
    free) as the first guess. Returns (u, iterations, sets), or (None, iterations, None) when the sets
    do not settle."""
    return _core.box_qp(H, g, lb, ub, active, max_iter)


def _weight(name, W, size, definite=False):
    msg = (f"{name} is invalid: expected {size} weights > 0 or a ({size}, {size}) positive definite matrix (the "
           "torque weight makes each QP strictly convex)" if definite else
           f"{name} is invalid: expected {size} weights >= 0 or a ({size}, {size}) positive semidefinite matrix")
    try:
        W = np.asarray(W, dtype=float)
        if W.ndim <= 1:
            W = np.diag(np.broadcast_to(W, (size,)))
    except (TypeError, ValueError):
        raise ValueError(msg) from None
    if W.shape != (size, size) or not np.all(np.isfinite(W)):
        raise ValueError(msg)
    low = np.min(np.linalg.eigvalsh(0.5 * (W + W.T)))
    if (low <= 1e-12 * max(1.0, np.max(np.abs(W)))) if definite else low < -1e-12:
        raise ValueError(msg)
    return 0.5 * (W + W.T)


@dataclass
class ClosedLoop:
    """A closed-loop run: t (S+1,), x (S+1, 2N), u (S, n) held over [t_k, t_k + dt), tip (S+1, n)
    deflections [m], solve_times (S,) [s]."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    tip: np.ndarray
    solve_times: np.ndarray = field(repr=False)
    hub_angles: np.ndarray = field(default=None, repr=False)
    x_estimate: np.ndarray = field(default=None, repr=False)


def closed_loop(controller, plant, t_end: float, x0=None, max_step: float | None = None, estimator=None,
                measurement_noise=None, seed: int = 0, delay: bool = False) -> ClosedLoop:
    """Run `controller` (anything with .dt and .control(t, x)) against `plant` (a flexarm.Arm, possibly
    not the controller's model) for t_end [s]: every dt the controller sees the plant's state and its
    torque is held (zero-order hold) while the plant is integrated with RK4 at a step ≤ max_step
    (default a quarter of the plant's stable step).

    estimator: an :class:`EKF`; the controller then sees its estimate from y = C x (+ Gaussian noise
    of standard deviations ``measurement_noise`` per output, from ``seed``) instead of the state.
    delay: a one-sample computation delay — the torque computed at t_k is applied on [t_{k+1},
    t_{k+2}) (the controller's ``u_ref``, or zero, on the first interval); give the controller its
    own ``delay=True`` to compensate. The result's ``x_estimate`` holds the estimates."""
    check_arm(plant)
    dt = controller.dt
    S = int(round(positive_float("t_end", t_end) / dt))
    N = plant.dof
    x = np.zeros(2 * N) if x0 is None else np.asarray(x0, dtype=float).ravel()
    h = 0.25 * rk4_stable_step(plant) if max_step is None else positive_float("max_step", max_step)
    m = int(math.ceil(dt / h))
    rng = np.random.default_rng(seed)
    sigma = None
    if estimator is not None:
        sigma = np.zeros(estimator.C.shape[0]) if measurement_noise is None else np.broadcast_to(
            np.asarray(measurement_noise, dtype=float), (estimator.C.shape[0],))
    pending = np.asarray(getattr(controller, "u_ref", np.zeros(plant.n_links)), dtype=float).copy()
    xs, us, times, est = [x], [], [], []
    u_prev = None
    for k in range(S):
        seen = x
        if estimator is not None:
            y = estimator.C @ x + sigma * rng.standard_normal(sigma.size)
            seen = estimator.update(y, u_prev)
            est.append(seen)
        t0 = time.perf_counter()
        u = np.asarray(controller.control(k * dt, seen), dtype=float)
        times.append(time.perf_counter() - t0)
        applied = pending if delay else u
        pending = u
        x = plant.rollout(x, applied[None, :], dt, "rk4", m, False, True)[-1]
        u_prev = applied
        xs.append(x)
        us.append(applied)
    X = np.array(xs)
    tip = np.array([tip_deflections(plant, xx[:N]) for xx in X])
    return ClosedLoop(t=dt * np.arange(S + 1), x=X, u=np.array(us), tip=tip, solve_times=np.array(times),
                      hub_angles=X[:, :plant.n_links], x_estimate=np.array(est) if est else None)
