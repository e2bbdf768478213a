"""plan_move: rest-to-rest moves under torque, torque-rate and tip-deflection limits
(docs/optimal_control.md).

Direct multiple shooting: K intervals of length h = T/K with the torques held
(zero-order hold), the state at every node a variable, continuity
x_{k+1} = Φ(x_k, u_k, h) with Φ `substeps` RK4 steps of the tape-replayed
dynamics; the end state is the static state at the goal (hub angles at the
goal, modal coordinates at their static deflection, every rate zero), so no
vibration remains once the goal torque is held. duration=None: T is a variable
and the objective T (minimum time); a number: T fixed and the objective the
normalised effort h Σ |u_k / τ_max|². IPOPT solves the NLP.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .. import _core
from .._checks import finite_number
from ._shooting import Shooting
from ._common import (PlanningError, casadi_modules, check_arm, hub_angles, per_joint, positive_float,
                      positive_int, rk4_stable_step, static_state, tip_deflections)


@dataclass
class MoveResult:
    """A planned move. times (K+1,) node times [s]; u (K, n) torques held on [times[k], times[k+1]);
    x (K+1, 2N) planned states at the nodes; duration T [s]; h = T/K; substeps per interval;
    x_start, x_goal (2N) and u_start, u_goal (n) the static states and their holding torques;
    stats: the solver's status, iterations, wall time, objective; minimum_time: T was free."""

    times: np.ndarray
    u: np.ndarray
    x: np.ndarray
    duration: float
    h: float
    substeps: int
    x_start: np.ndarray
    x_goal: np.ndarray
    u_start: np.ndarray
    u_goal: np.ndarray
    torque_limit: np.ndarray
    stats: dict = field(default_factory=dict)
    minimum_time: bool = False

    @property
    def torques(self) -> list:
        """One zero-order-hold :class:`flexarm.Table` per joint, usable as ``simulate`` torques:
        u[k] on [times[k], times[k+1]), the goal's holding torque from T on."""
        return [_core.Table(self.times, np.append(self.u[:, i], self.u_goal[i]), hold=True)
                for i in range(self.u.shape[1])]

    def torque_at(self, t) -> np.ndarray:
        """The held torques at times t (len(t) × n), u_start before 0 and u_goal from T on."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        k = np.searchsorted(self.times, t, side="right") - 1
        values = np.vstack([self.u, self.u_goal[None, :]])
        out = values[np.clip(k, 0, len(self.u))]
        out[t < 0] = self.u_start
        return out

    def simulate(self, arm, t_end: float | None = None, dt: float = 1e-3, method: str = "dopri5",
                 rtol: float = 1e-11, atol: float = 1e-13):
        """Re-simulate the torques with :func:`flexarm.simulate` from the start state (default DOPRI5 at
        tight tolerances, output every dt) until t_end (default 2 T)."""
        from ..simulation import simulate

        n, N = arm.n_links, arm.dof
        t_end = 2.0 * self.duration if t_end is None else float(t_end)
        return simulate(arm, self.torques, t_end, dt, q0=self.x_start[:N], qd0=self.x_start[N:], method=method,
                        rtol=rtol, atol=atol)

    def residual_vibration(self, trajectory) -> float:
        """Largest |tip deflection − its static value at the goal| [m] of a trajectory after T."""
        after = trajectory.t >= self.duration - 1e-12
        static = self.static_tip
        return float(np.max(np.abs(trajectory.tip_deflections[after] - static[None, :])))

    static_tip: np.ndarray = field(default=None, repr=False)


def _limits(arm, torque_limit):
    n = arm.n_links
    if torque_limit is None:
        torque_limit = np.asarray(arm.torque_limits if hasattr(arm, "torque_limits")
                                  else [h.torque_limit for h in arm.hubs], dtype=float)
    return per_joint("torque_limit", torque_limit, n, "N m", allow_inf=True)


def _rigid_time(arm, x0, theta_goal, tau):
    """max_i 2 √(M_ii |Δθ_i| / τ_i): each joint's bang-bang time as a rigid double integrator."""
    n, N = arm.n_links, arm.dof
    M = np.asarray(arm.mass_matrix(x0[:N]))
    d = np.abs(theta_goal - x0[:n])
    return float(np.max(2.0 * np.sqrt(np.diag(M)[:n] * d / tau)))


def _initial_guess(x0, xg, u0, ug, K, n, N):
    """Hub angles on a rigid bang-bang (smoothstep-like) profile, modal coordinates linear, torques linear."""
    s = np.linspace(0.0, 1.0, K + 1)
    shape = np.where(s < 0.5, 2 * s**2, 1 - 2 * (1 - s) ** 2)  # double integrator, switch at half time
    rate = np.where(s < 0.5, 4 * s, 4 * (1 - s))
    X = x0[None, :] + shape[:, None] * (xg - x0)[None, :]
    X[:, N:N + n] = 0.0  # rates set by the caller once T is known
    U = u0[None, :] + np.linspace(0, 1, K)[:, None] * (ug - u0)[None, :]
    return X, U, rate


def plan_move(arm, q_goal, q_start=None, duration=None, torque_limit=None, rate_limit=None,
              deflection_limit=None, intervals: int = 40, max_step: float | None = None,
              max_duration: float | None = None, regularization: float = 1e-6, tol: float = 1e-9,
              max_iter: int = 1000, verbose: bool = False, deflection_checks: int | None = None,
              deflection_refinements: int = 2) -> MoveResult:
    """Rest-to-rest move from the static arm at hub angles q_start (default straight, 0) to the static
    arm at q_goal (n hub angles [rad]), ending with no residual vibration.

    duration: None → the minimum-time move (T free); a number [s] → the minimum-effort move of that
    length. torque_limit: per-joint |u| bound [N m] (one number or n; default the arm's
    ``torque_limits``; inf allowed for a fixed duration). rate_limit: |u_{k+1} − u_k| ≤ rate · h
    [N m/s] (also from the start's and into the goal's holding torque). deflection_limit: |tip
    deflection − 0| ≤ limit [m] per link at every node and at deflection_checks − 1 points inside
    every interval (default: every RK4 substep point; 1: the nodes only). intervals: K shooting intervals.
    max_step: the longest RK4 substep [s] (default a tenth of RK4's stable step; the error of the plan against the exact dynamics falls as max_step⁴; the substeps per
    interval follow). max_duration: the upper bound of T for minimum time (default 2 × the rigid
    bang-bang time, doubled once if the solution reaches it). regularization: weight of the effort term added to T in minimum time.

    With a deflection limit the plan is re-simulated (DOPRI5, 1 ms grid); where the exact motion goes
    over the limit (by the planner's RK4 error, O(max_step⁴)) the limit imposed on the planner is
    tightened by 1.25 × the excess and the move planned again, at most deflection_refinements times.

    Raises PlanningError (with ``.status``) when the request is infeasible or IPOPT fails; ValueError
    for bad input.
    """
    args = (arm, q_goal, q_start, duration, torque_limit, rate_limit)
    rest = (intervals, max_step, max_duration, regularization, tol, max_iter, verbose, deflection_checks)
    r = _plan_move(*args, deflection_limit, *rest)
    if deflection_limit is None:
        return r
    limit = per_joint("deflection_limit", deflection_limit, arm.n_links, "m")
    imposed = limit.copy()
    for k in range(positive_int("deflection_refinements", deflection_refinements, 0) + 1):
        tr = r.simulate(arm, dt=1e-3)
        over = np.max(np.abs(tr.tip_deflections), axis=0) - limit
        r.stats.update(deflection_refinements=k, resimulated_deflection_excess=float(np.max(over)))
        if np.all(over <= 0) or k == deflection_refinements:
            return r
        imposed = imposed - 1.25 * np.maximum(over, 0.0)
        r = _plan_move(*args, imposed, *rest)


def _plan_move(arm, q_goal, q_start, duration, torque_limit, rate_limit, deflection_limit, intervals, max_step,
               max_duration, regularization, tol, max_iter, verbose, deflection_checks) -> MoveResult:
    ca, fc = casadi_modules()
    check_arm(arm)
    n, N = arm.n_links, arm.dof
    nx = 2 * N
    K = positive_int("intervals", intervals, 2)
    theta_g = hub_angles("q_goal", q_goal, n)
    theta_s = np.zeros(n) if q_start is None else hub_angles("q_start", q_start, n)
    tau = _limits(arm, torque_limit)
    T_fixed = positive_float("duration", duration, allow_none=True)
    rate = None if rate_limit is None else per_joint("rate_limit", rate_limit, n, "N m/s")
    defl = None if deflection_limit is None else per_joint("deflection_limit", deflection_limit, n, "m")
    regularization = finite_number("regularization", regularization, 0)
    tol = positive_float("tol", tol)
    max_iter = positive_int("max_iter", max_iter)
    if T_fixed is None and not np.all(np.isfinite(tau)):
        raise ValueError(f"torque_limit = {tau.tolist()} is invalid for a minimum-time move: every joint needs a "
                         "finite limit (set the arm's torque limits or pass torque_limit=...)")
    x0, u0 = static_state(arm, theta_s)
    xg, ug = static_state(arm, theta_g)
    for name, uu in (("start", u0), ("goal", ug)):
        if np.any(np.abs(uu) > tau):
            raise PlanningError(f"the {name} cannot be held: its static torques {uu.tolist()} N m exceed the "
                                f"torque limits {tau.tolist()} N m")
    if defl is not None and np.any(np.abs(tip_deflections(arm, xg[:N])) > defl):
        raise PlanningError("deflection_limit is below the static tip deflection at the goal")
    stable = rk4_stable_step(arm)
    h_sub = 0.1 * stable if max_step is None else positive_float("max_step", max_step)
    if h_sub > stable:
        raise ValueError(f"max_step = {max_step!r} is invalid: above RK4's stable step {stable:.4g} s for this arm")
    scale = np.where(np.isfinite(tau), tau, 1.0)
    if T_fixed is None:
        T_rigid = _rigid_time(arm, x0, theta_g, tau)
        T_hi = 2.0 * T_rigid + 1e-3 if max_duration is None else positive_float("max_duration", max_duration)
        T_guess = min(1.3 * T_rigid + 1e-3, T_hi)
    else:
        T_hi = T_guess = T_fixed
    m = max(1, int(math.ceil(T_hi / K / h_sub - 1e-12)))
    checks = 1
    if defl is not None:
        checks = m if deflection_checks is None else positive_int("deflection_checks", deflection_checks)
        m = checks * int(math.ceil(m / checks))
    shoot = Shooting(arm, K, m, T_fixed, checks, _deflection_function(ca, fc, arm) if checks > 1 else None)
    defects = shoot.function()
    w = ca.MX.sym("w", shoot.nw)
    X = ca.reshape(w[: nx * (K + 1)], nx, K + 1)
    U = ca.reshape(w[nx * (K + 1): nx * (K + 1) + n * K], n, K)
    Tv = w[-1] if T_fixed is None else ca.MX(T_fixed)
    h = Tv / K
    inner = np.tile(defl, K * (checks - 1)) if checks > 1 else np.zeros(0)
    g, lbg, ubg = [defects(w)], [np.r_[np.zeros(nx * K), -inner]], [np.r_[np.zeros(nx * K), inner]]
    if rate is not None:
        Ue = ca.horzcat(ca.DM(u0), U, ca.DM(ug))
        D = Ue[:, 1:] - Ue[:, :-1]
        R = ca.repmat(ca.DM(rate), 1, K + 1) * h
        g += [ca.vec(D - R), ca.vec(D + R)]
        lbg += [np.full(n * (K + 1), -np.inf), np.zeros(n * (K + 1))]
        ubg += [np.zeros(n * (K + 1)), np.full(n * (K + 1), np.inf)]
    if defl is not None:
        tip = fc.kinematics(arm).map(K - 1)(X[:N, 1:K])[1]
        g.append(ca.vec(tip))
        lim = np.tile(defl, K - 1)
        lbg.append(-lim)
        ubg.append(lim)
    Us = U / ca.repmat(ca.DM(scale), 1, K)
    effort = h * ca.sumsqr(Us)
    J = Tv + regularization * effort if T_fixed is None else effort
    nlp = {"x": w, "f": J, "g": ca.vertcat(*g)}

    # bounds: the end states fixed, torques within limits, T within (0, T_hi]
    lbX = np.full((nx, K + 1), -np.inf)
    ubX = np.full((nx, K + 1), np.inf)
    lbX[:, 0] = ubX[:, 0] = x0
    lbX[:, K] = ubX[:, K] = xg
    lbU = np.repeat(-tau[:, None], K, axis=1)
    ubU = np.repeat(tau[:, None], K, axis=1)
    lbw = [lbX.ravel(order="F"), lbU.ravel(order="F")]
    ubw = [ubX.ravel(order="F"), ubU.ravel(order="F")]
    Xg, Ug, rate_shape = _initial_guess(x0, xg, u0, ug, K, n, N)
    Xg[:, N:N + n] = rate_shape[:, None] * (theta_g - theta_s)[None, :] / T_guess
    Ug_guess = np.clip(Ug, -tau, tau)
    if T_fixed is None:
        half = K // 2
        Ug_guess[:half] = np.clip(u0 + 0.7 * tau * np.sign(theta_g - theta_s), -tau, tau)
        Ug_guess[half:] = np.clip(ug - 0.7 * tau * np.sign(theta_g - theta_s), -tau, tau)
        lbw.append([1e-3 * T_guess])
        ubw.append([T_hi])
    w0 = [Xg.ravel(), Ug_guess.ravel()] + ([[T_guess]] if T_fixed is None else [])
    what = (f"the minimum-time move to {theta_g.tolist()} rad" if T_fixed is None
            else f"the move to {theta_g.tolist()} rad in {T_fixed:g} s")
    wv, stats = _solve(ca, nlp, w0, lbw, ubw, lbg, ubg, tol, max_iter, verbose, what, T_fixed is not None)
    stats.update(substeps=m, intervals=K, deflection_checks=checks if defl is not None else 0)
    Xs, Us_, T = shoot.split(wv)
    if T_fixed is None and T > 0.999 * T_hi:
        if max_duration is None and T_hi < 16.0 * T_rigid:  # the bound was a guess: widen it
            return _plan_move(arm, q_goal, q_start, duration, torque_limit, rate_limit, deflection_limit, intervals,
                              max_step, 2.0 * T_hi, regularization, tol, max_iter, verbose, deflection_checks)
        raise PlanningError(f"the minimum-time move reached max_duration = {T_hi:.4g} s: raise max_duration",
                            "max_duration", stats)
    return MoveResult(times=np.linspace(0.0, T, K + 1), u=Us_, x=Xs, duration=T, h=T / K, substeps=m, x_start=x0,
                      x_goal=xg, u_start=u0, u_goal=ug, torque_limit=tau, stats=stats, minimum_time=T_fixed is None,
                      static_tip=tip_deflections(arm, xg[:N]))


def _deflection_function(ca, fc, arm):
    """q → (tip deflections w_i(l_i) (n), their Jacobian ∂w/∂q (n × N)), from the tape's kinematics."""
    q = ca.SX.sym("q", arm.dof)
    w = fc.kinematics(arm)(q)[1]
    return ca.Function("flexarm_tip_deflection", [q], [w, ca.jacobian(w, q)])


def _solve(ca, nlp, w0, lbw, ubw, lbg, ubg, tol, max_iter, verbose, what, fixed):
    """IPOPT on the NLP; (solution vector, stats) or PlanningError naming the status. Success is
    checked again on the constraint violation (> 1e-6 is an error)."""
    opts = {"ipopt.print_level": 5 if verbose else 0, "print_time": bool(verbose), "ipopt.tol": tol,
            "ipopt.max_iter": positive_int("max_iter", max_iter), "ipopt.sb": "yes",
            "ipopt.constr_viol_tol": 1e-10, "ipopt.bound_relax_factor": 0.0,
            "ipopt.hessian_approximation": "limited-memory", "ipopt.limited_memory_max_history": 20}
    solver = ca.nlpsol("flexarm_plan_move", "ipopt", nlp, opts)
    lbg, ubg = np.concatenate(lbg), np.concatenate(ubg)
    t0 = time.perf_counter()
    sol = solver(x0=np.concatenate([np.ravel(a) for a in w0]), lbx=np.concatenate([np.ravel(a) for a in lbw]),
                 ubx=np.concatenate([np.ravel(a) for a in ubw]), lbg=lbg, ubg=ubg)
    wall = time.perf_counter() - t0
    st = solver.stats()
    stats = {"status": st.get("return_status"), "success": bool(st.get("success")), "iterations": st.get("iter_count"),
             "wall_time": wall, "objective": float(sol["f"])}
    if not stats["success"]:
        hint = ""
        if stats["status"] in ("Infeasible_Problem_Detected", "Restoration_Failed", "Maximum_Iterations_Exceeded",
                               "Local_Infeasibility", "Error_In_Step_Computation"):
            hint = (" (the duration may be shorter than the minimum time under these limits, or the limits "
                    "contradict each other)" if fixed else
                    " (the limits may contradict each other, or max_duration / intervals are too small)")
        raise PlanningError(f"IPOPT found no solution for {what}: status {stats['status']}{hint}",
                            stats["status"], stats)
    gv = np.asarray(sol["g"]).ravel()
    viol = float(np.max(np.maximum(lbg - gv, gv - ubg), initial=0.0))
    stats["constraint_violation"] = viol
    if viol > 1e-6:
        raise PlanningError(f"IPOPT reported {stats['status']} for {what} but the constraints are violated by "
                            f"{viol:.3g}", stats["status"], stats)
    return np.asarray(sol["x"]).ravel(), stats
