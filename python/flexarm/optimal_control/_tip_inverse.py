"""tip_inverse_dynamics: the joint torques that put the *deflected* end effector on a path
(docs/optimal_control.md, docs/theory.md §20).

Stable inversion as a two-point boundary-value problem. With the tip position y(q) = p(t) as the
output (two joints, two coordinates), the hub angles follow from the modal coordinates δ by the
deflected arm's inverse kinematics, θ = θ(δ, t), their rates from J_θ θ̇ = ṗ − J_δ δ̇, and the
accelerations and torques from the linear system

    q̈ = a(q, q̇) + M⁻¹B u,   J q̈ + J̇ q̇ = p̈        (N + 2 equations, q̈ and u unknown).

What remains is the zero dynamics ż = f(t, z) of z = (δ, δ̇). Their linearisation at rest has
eigenvalues in both half planes (the non-minimum-phase zeros of a tip output), so integrating
forward diverges. The bounded solution is fixed by boundary conditions at both ends of an extended
window [t_0 − t_pre, t_1 + t_post] (the tip held at the path's end points outside [t_0, t_1]):
at the start, the state has no component along the stable (decaying) eigenvectors of the
equilibrium; at the end, none along the unstable ones. The torques thus begin before the path
(pre-actuation) and go on after it (post-actuation); both lengths follow from the slowest
decay rate of the zero dynamics, ln(1/ε)/σ_min. The BVP is solved by collocation
(scipy.integrate.solve_bvp, 4th order, mesh refined to the tolerance), the right-hand side
evaluated for all mesh points at once by mapped CasADi functions of the library's own
equations (flexarm.casadi).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .. import _core
from ._common import PlanningError, casadi_modules, check_arm, positive_float, positive_int
from ._tip_elastic import check_reduced, link_side_torques, motor_side, rigid_joint_arm
from ._tip_paths import _Bump, _path_function


@dataclass
class TipInverseResult:
    """Torques for which the deflected tip follows the path. Times are path times: t (K,) from
    t_start = path start − pre_actuation to t_end = path end + post_actuation. u (K, n) torques,
    q, qd (K, N) the planned coordinates and rates, tip (K, 2) the planned end effector, path (K, 2)
    the path (held at its end points outside it), tip_error (K,) |tip − path| of the plan;
    x0 (2N) the state at t_start (the re-simulation starts there); eigenvalues: the zero dynamics'
    at the start; stats: the solver's status, nodes, residual and wall time; hold (n): the torque
    that holds the arm at rest at the end (the torque tables step to it at t_end). With elastic
    joints q, qd include the motor coordinates, u holds the motor torques and link_torques (K, n)
    the torques the joints pass to the links (None without elastic joints)."""

    t: np.ndarray
    u: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tip: np.ndarray
    path: np.ndarray
    tip_error: np.ndarray
    path_start: float
    path_end: float
    pre_actuation: float
    post_actuation: float
    x0: np.ndarray
    eigenvalues: np.ndarray
    stats: dict = field(default_factory=dict)
    hold: np.ndarray = None
    link_torques: np.ndarray = None

    @property
    def t_start(self) -> float:
        return float(self.t[0])

    @property
    def t_end(self) -> float:
        return float(self.t[-1])

    @property
    def torques(self) -> list:
        """One :class:`flexarm.Table` per joint (linear between the samples, spacing of t), in
        *simulation* time s = t − t_start (simulate starts at s = 0). After t_end they hold `hold`,
        the torque of the final rest state (a step within 1 ns if it differs from the last sample:
        the regularised inversion's torque at the end of its window is not the holding torque)."""
        s, u = self.t - self.t[0], self.u
        if self.hold is not None and np.any(self.hold != u[-1]):
            s, u = np.append(s, s[-1] + 1e-9), np.vstack([u, self.hold])
        return [_core.Table(s, u[:, i]) for i in range(u.shape[1])]

    def simulate(self, arm, dt: float = 1e-3, method: str = "dopri5", rtol: float = 1e-12, atol: float = 1e-14,
                 t_extra: float = 0.0):
        """Re-simulate the torques open loop with :func:`flexarm.simulate` from x0 over
        [t_start, t_end + t_extra] (simulation time from 0; add t_start to compare with t)."""
        from ..simulation import simulate

        N = arm.dof
        return simulate(arm, self.torques, self.t_end - self.t_start + float(t_extra), dt, q0=self.x0[:N],
                        qd0=self.x0[N:], method=method, rtol=rtol, atol=atol)

    def path_at(self, t) -> np.ndarray:
        """The path's points at path times t (held before and after it)."""
        return np.column_stack([np.interp(t, self.t, self.path[:, j]) for j in range(2)])

    def tip_deviation(self, trajectory) -> float:
        """Largest |end effector − path| [m] of a re-simulation over the path's window [path_start, path_end]."""
        t = trajectory.t + self.t_start
        inside = (t >= self.path_start - 1e-12) & (t <= self.path_end + 1e-12)
        return float(np.max(np.linalg.norm(trajectory.end_effector[inside] - self._path_fn(t[inside]), axis=1)))

    _path_fn: object = field(default=None, repr=False)


class _Inversion:
    """The deflected arm's inverse kinematics and the zero dynamics ż = f(t, z), vectorised over
    time points by mapped CasADi functions of the library's tape."""

    def __init__(self, arm, path_fn, elbow):
        ca, fc = casadi_modules()
        self.ca, self.arm, self.path_fn, self.elbow = ca, arm, path_fn, elbow
        n, N = arm.n_links, arm.dof
        self.n, self.N, self.m = n, N, N - n
        self.lengths = [arm.links[i].length for i in range(n)]
        q, qd, acc = ca.SX.sym("q", N), ca.SX.sym("qd", N), ca.SX.sym("a", 2)
        u = ca.SX.sym("u", n)
        y = fc.kinematics(arm)(q)[0]
        J = ca.jacobian(y, q)
        self.kin = ca.Function("tip_kin", [q], [y, J])
        qdd = fc.dynamics(arm)(ca.vertcat(q, qd), u)[N:]
        free = ca.substitute(qdd, u, ca.DM.zeros(n))
        Bm = ca.jacobian(qdd, u)  # M⁻¹B (affine in u)
        bias = ca.mtimes(ca.jacobian(ca.mtimes(J, qd), q), qd)  # J̇ q̇
        S = ca.mtimes(J, Bm)
        self.decoupling = ca.Function("tip_decoupling", [q], [ca.substitute(S, qd, ca.DM.zeros(N))])
        uu = ca.solve(S, acc - bias - ca.mtimes(J, free))
        self.acc = ca.Function("tip_acc", [q, qd, acc], [free + ca.mtimes(Bm, uu), uu])
        self._maps = {}
        self.bump, self.c = None, np.zeros(0)

    def path(self, t, order=2):
        ders = self.path_fn(t, order)
        if self.bump is not None and self.c.size:
            ders = tuple(d + b for d, b in zip(ders, self.bump(t, self.c, order)))
        return ders

    def _mapped(self, name, P):
        key = (name, P)
        if key not in self._maps:
            self._maps[key] = getattr(self, name).map(P)
        return self._maps[key]

    def ik(self, delta, p, theta=None):
        """θ (n, P) with y(θ, δ) = p (Newton from the rigid arm's IK or `theta`)."""
        P = p.shape[1]
        if theta is None:
            th, _, _ = _core.two_link_ik_motion(self.lengths[0], self.lengths[1], p.T, np.zeros_like(p.T),
                                                np.zeros_like(p.T), self.elbow)
            theta = np.array(th, dtype=float).T
        kin = self._mapped("kin", P)
        for it in range(30):
            y, J = kin(np.vstack([theta, delta]))
            r = np.asarray(y) - p
            if np.max(np.abs(r)) < 1e-14 * (1 + np.max(np.abs(p))):
                break
            Jt = np.asarray(J).reshape(2, P, self.N)[:, :, :2]  # (2, P, 2)
            step = np.linalg.solve(np.transpose(Jt, (1, 0, 2)), r.T[:, :, None])[:, :, 0].T
            theta = theta - step
        else:
            raise PlanningError("the deflected arm's inverse kinematics did not converge (the path leaves the "
                                "workspace or passes a singular configuration)")
        return theta, np.asarray(J).reshape(2, P, self.N)

    def full(self, t, z, theta=None):
        """(q, qd, qdd, u, tip) at times t (P,) and zero-dynamics states z (2m, P), columns per time."""
        m, n = self.m, self.n
        p, v, a = self.path(t)
        delta, deltad = z[:m], z[m:]
        theta, J = self.ik(delta, p.T, theta)
        Jt = np.transpose(J, (1, 0, 2))  # (P, 2, N)
        rhs = v - np.einsum("pij,jp->pi", Jt[:, :, n:], deltad)
        thetad = np.linalg.solve(Jt[:, :, :n], rhs[:, :, None])[:, :, 0].T
        q, qd = np.vstack([theta, delta]), np.vstack([thetad, deltad])
        qdd, u = self._mapped("acc", len(t))(q, qd, a.T)
        return q, qd, np.asarray(qdd), np.asarray(u), p

    def rhs(self, t, z, c=None):
        if c is not None:
            self.c = np.asarray(c, dtype=float)
        _, qd, qdd, _, _ = self.full(np.atleast_1d(t), z)
        return np.vstack([qd[self.n:], qdd[self.n:]])

    def linearization(self, t, z):
        """A = ∂f/∂z at (t, z) by central differences (for the boundary conditions)."""
        k = 2 * self.m
        E = np.eye(k) * 1e-6 * (1 + np.max(np.abs(z)))
        cols = np.hstack([z[:, None] + E, z[:, None] - E])
        F = self.rhs(np.full(2 * k, t), cols)
        return (F[:, :k] - F[:, k:]) / (2 * E[0, 0])


def _conditions(A, keep, center_ratio):
    """Real rows (of the left eigenvectors of A) of the eigenvalues selected by `keep` ("stable":
    Re λ < −c|λ|, "unstable": Re λ > c|λ|, "center": |Re λ| ≤ c|λ|, c = center_ratio), and the
    eigenvalues."""
    lam, V = np.linalg.eig(A)
    W = np.linalg.inv(V)
    c = center_ratio * np.abs(lam)
    sel = {"stable": lam.real < -c, "unstable": lam.real > c, "center": np.abs(lam.real) <= c}[keep]
    rows = []
    for i in np.flatnonzero(sel):
        if abs(lam[i].imag) < 1e-12 * (1 + abs(lam[i])):
            rows.append(W[i].real)
        elif lam[i].imag > 0:
            rows += [W[i].real, W[i].imag]
    return np.array(rows).reshape(-1, A.shape[0]), lam


def tip_inverse_dynamics(arm, path, pre_actuation=None, post_actuation=None, elbow: str = "down", dt=None,
                         tol: float = 1e-8, decay: float = 1e-10, max_nodes: int = 200000, max_condition: float = 1e4,
                         verbose: bool = False, method: str = "auto", tip_scale: float = 5e-5,
                         torque_scale=None, compiled: bool = False) -> TipInverseResult:
    """Joint torques for which the deflected end effector of a two-joint arm follows `path` exactly.

    path: a :class:`flexarm.TaskPath` (e.g. :func:`flexarm.line`) or a table (times (K,), points (K, 2))
    interpolated by a quintic spline at rest at both ends (C⁴). The tip is held at the path's first
    point before it and at its last point after it. pre_actuation, post_actuation: the lengths [s] of
    the motion before and after the path (default ln(1/decay)/σ, σ the slowest decay rate of the
    zero dynamics at the start and at the goal). elbow: the branch of the inverse kinematics
    ("down" / "up"). dt: the spacing of the returned samples and torque tables [s] (default
    min(0.1 ms, 0.125/|λ|max): the tables are linear, and their O(dt²) error is what the re-simulated arm
    keeps ringing with after the path). tol: the
    collocation residual tolerance of the boundary-value solver. A rigid arm (no modes) needs no
    pre- or post-actuation: the result is the rigid inverse kinematics and inverse dynamics.

    max_condition: the largest condition number of the decoupling matrix J M⁻¹B at the path's ends
    for the exact inversion. method: "exact" (the zero dynamics' boundary-value problem; refused above
    max_condition), "regularised" (least-squares tip error plus a torque term over the whole window,
    docs/theory.md §20.1, with tip_scale σ_y [m] and torque_scale σ_u [N m], default the peak rigid
    torque), or "auto" (exact up to max_condition, regularised above). compiled: compile the
    regularised method's optimality system and its Jacobian to C (a C compiler, ~15 s once per arm,
    cached in $FLEXARM_CACHE_DIR or ~/.cache/flexarm; ~15× faster evaluations).

    Elastic joints (reduced rotor model, docs/theory.md §21.8): the path must be C⁴ (a TaskPath with
    time_scaling='nonic'; a table becomes a degree-9 spline at rest to the fourth derivative). The exact
    method inverts the links' side (the arm with its joints made rigid) and adds the motor side from
    the link torques' exact time derivatives; the regularised one optimises the whole arm's motor
    torques. u is then the motor torques, q and qd include the motor coordinates, and link_torques the
    torques the joints pass to the links.

    Raises ValueError for bad input, PlanningError when the inversion has no bounded solution
    (zero dynamics with eigenvalues on the imaginary axis: add modal damping) or the solver fails.
    """
    ca, _ = casadi_modules()
    check_arm(arm)
    if arm.n_links != 2:
        raise ValueError(f"arm has {arm.n_links} joints: tip_inverse_dynamics needs two joints for the two tip "
                         "coordinates of a planar path (a square inversion)")
    elastic = len(arm.elastic_joints) > 0
    if elastic:
        check_reduced(arm)
    if elbow not in ("up", "down"):
        raise ValueError(f"elbow = {elbow!r} is invalid: expected 'up' or 'down'")
    dt = None if dt is None else positive_float("dt", dt)
    tol = positive_float("tol", tol)
    decay = positive_float("decay", decay)
    if decay >= 1:
        raise ValueError(f"decay = {decay!r} is invalid: expected a small fraction in (0, 1)")
    max_nodes = positive_int("max_nodes", max_nodes, 10)
    if method not in ("auto", "exact", "regularised"):
        raise ValueError(f"method = {method!r} is invalid: expected 'auto', 'exact' or 'regularised'")
    tip_scale = positive_float("tip_scale", tip_scale)
    if not isinstance(compiled, bool):
        raise ValueError(f"compiled = {compiled!r} is invalid: expected True or False")
    torque_scale = positive_float("torque_scale", torque_scale, allow_none=True)
    t0, t1, fn = _path_function(path, 4 if elastic else 2)
    inv = _Inversion(rigid_joint_arm(arm) if elastic else arm, fn, elbow)  # the links' side (§21.8)
    m = inv.m
    started = time.perf_counter()
    if m == 0:
        pre = post = 0.0
        t = _grid(t0, t1, 1e-3 if dt is None else dt)
        q, qd, _, u, p = inv.full(t, np.zeros((0, t.size)))
        return _result(inv, t, q, qd, u, p, t0, t1, pre, post, np.zeros(0),
                       {"status": 0, "message": "rigid arm: inverse kinematics and inverse dynamics",
                        "nodes": t.size, "wall_time": time.perf_counter() - started}, arm)
    z_s, z_g = _static_modes(inv, t0), _static_modes(inv, t1)
    for tt, zz, where in ((t0, z_s, "start"), (t1, z_g, "end")):
        if method == "regularised":
            break
        theta, _ = inv.ik(zz[:m, None], fn(np.array([tt]))[0].T)
        cond = float(np.linalg.cond(np.asarray(inv.decoupling(np.r_[theta[:, 0], zz[:m]]))))
        if cond > max_condition and method == "exact":
            raise PlanningError(f"the decoupling matrix J M⁻¹B (tip acceleration per unit torque) has condition "
                                f"number {cond:.3g} at the path's {where} (limit max_condition = {max_condition:g}): "
                                "the torques barely move the tip in one direction, so the exact inversion is "
                                "ill-posed for this model (typical of very flexible links whose last mode "
                                "dominates the tip's instantaneous response); use method='regularised'")
        if cond > max_condition:
            method = "regularised"
    if method == "regularised":
        return _regularised(arm, inv, fn, t0, t1, elbow, tip_scale, torque_scale, pre_actuation, post_actuation,
                            decay, tol, max_nodes, dt, verbose, tuple(np.asarray(getattr(path, "times", (t0, t1)),
                                                                               dtype=float).tolist()), compiled)
    A_s, A_g = inv.linearization(t0 - 1.0, z_s), inv.linearization(t1 + 1.0, z_g)
    cr = 0.05  # |Re λ| ≤ 5 % of |λ|: oscillatory (lightly damped) zero dynamics, cancelled by the bump
    rows_s, lam_s = _conditions(A_s, "stable", cr)
    rows_u, lam_g = _conditions(A_g, "unstable", cr)
    cen_s, cen_g = _conditions(A_s, "center", cr)[0], _conditions(A_g, "center", cr)[0]
    if rows_s.shape[0] + cen_s.shape[0] + rows_u.shape[0] != 2 * m or cen_s.shape[0] != cen_g.shape[0]:
        raise PlanningError("the zero dynamics at the path's ends are not split into m decaying, m growing "
                            f"and oscillatory parts (eigenvalues {lam_s.tolist()}): no bounded inversion")
    hyper_s = lam_s.real[lam_s.real > cr * np.abs(lam_s)]
    hyper_g = -lam_g.real[lam_g.real < -cr * np.abs(lam_g)]
    log = math.log(1 / decay)
    pre = log / float(np.min(hyper_s)) if pre_actuation is None else positive_float("pre_actuation", pre_actuation)
    n_c = cen_s.shape[0]
    bump_T = 0.0
    if n_c:
        w_c = float(np.min(np.abs(lam_s[np.abs(lam_s.real) <= cr * np.abs(lam_s)])))
        bump_T = 4 * 2 * math.pi / w_c  # four periods of the slowest oscillatory zero
    post = bump_T + log / float(np.min(hyper_g)) if post_actuation is None else positive_float(
        "post_actuation", post_actuation)
    if n_c and post <= bump_T:
        raise ValueError(f"post_actuation = {post_actuation!r} is invalid: the oscillatory zero dynamics need "
                         f"more than {bump_T:.3g} s after the path")
    if n_c:
        p_a, p_b = fn(np.array([t0, t1]))[0]
        d = (p_b - p_a) / max(np.linalg.norm(p_b - p_a), 1e-300)
        inv.bump = _Bump(t1, bump_T, n_c, d if np.linalg.norm(p_b - p_a) > 0 else np.array([1.0, 0.0]))
    L_s, L_g = np.vstack([rows_s, cen_s]), np.vstack([rows_u, cen_g])
    ta, tb = t0 - pre, t1 + post
    breaks = tuple(np.asarray(getattr(path, "times", (t0, t1)), dtype=float).tolist())
    sol = _solve_bvp(inv, ta, tb, z_s, z_g, L_s, L_g, n_c, tol, max_nodes, verbose, float(np.max(np.abs(lam_s))),
                     breaks)
    inv.c = np.asarray(sol.p, dtype=float) if n_c else np.zeros(0)
    # the torque tables are linear between the samples: their error, O(dt²), is what the re-simulated arm
    # keeps ringing with after the path (steel arm: end hub rate 1.05e-6 rad/s at 0.5/|λ|, 8e-8 at 0.125/|λ|)
    t = _grid(ta, tb, min(1e-4, 0.125 / float(np.max(np.abs(lam_s)))) if dt is None else dt)
    z = sol.sol(t)
    q, qd, _, u, p = inv.full(t, z)
    stats = {"status": int(sol.status), "message": sol.message, "nodes": int(sol.x.size),
             "max_residual": float(np.max(sol.rms_residuals)), "wall_time": time.perf_counter() - started,
             "bump": inv.c.tolist(), "bump_duration": bump_T}
    p_path = fn(t)[0]
    return _result(inv, t, q, qd, u, p_path, t0, t1, pre, post, lam_s, stats, arm)


def _regularised(arm, inv, fn, t0, t1, elbow, sigma_y, sigma_u, pre, post, decay, tol, max_nodes, dt, verbose, breaks,
                 compiled):
    """The regularised inversion of the whole arm (with elastic joints: their motor torques are the controls)."""
    from ._tip_regularised import solve_regularised

    pre = None if pre is None else positive_float("pre_actuation", pre)
    post = None if post is None else positive_float("post_actuation", post)
    t, q, qd, u, tip, p, pre, post, lam, stats = solve_regularised(
        arm, fn, t0, t1, elbow, sigma_y, sigma_u, pre, post, decay, tol, max_nodes,
        dt, verbose, breaks, compiled)
    res = _result(inv, t, q, qd, u, p.T, t0, t1, pre, post, lam, stats, arm)
    res.hold = np.asarray(stats.pop("hold"), dtype=float)
    return res


def _grid(a, b, dt):
    K = max(2, int(math.ceil((b - a) / dt - 1e-9)) + 1)
    return np.linspace(a, b, K)


def _static_modes(inv, t):
    """z at rest with the tip held at the path point of time t (the static deflection; 0 without gravity)."""
    z = np.zeros((2 * inv.m, 1))
    for _ in range(20):
        F = inv.rhs(np.array([t]), z)[inv.m:, 0]
        if np.max(np.abs(F)) < 1e-12:
            break
        A = inv.linearization(t, z[:, 0])[inv.m:, :inv.m]
        z[:inv.m, 0] -= np.linalg.solve(A, F)
    return z[:, 0]


def _quasi_static(inv, x, z0):
    """The first guess: at every time the modal coordinates with no modal acceleration (δ̈ = 0 at
    δ̇ from the previous iterate's differences), by Newton pointwise — the slow manifold the fast
    zero dynamics stay near."""
    m = inv.m
    y = np.outer(z0, np.ones(x.size))
    for _ in range(30):
        y[m:] = np.gradient(y[:m], x, axis=1)
        F = inv.rhs(x, y)[m:]
        if np.max(np.abs(F)) < 1e-9 * (1 + np.max(np.abs(y))) * 1e3:
            break
        eps = 1e-7
        Jc = np.empty((x.size, m, m))
        for j in range(m):
            yp = y.copy()
            yp[j] += eps
            Jc[:, :, j] = ((inv.rhs(x, yp)[m:] - F) / eps).T
        y[:m] -= np.linalg.solve(Jc, F.T[:, :, None])[:, :, 0].T
    y[m:] = np.gradient(y[:m], x, axis=1)
    return y


def _solve_bvp(inv, ta, tb, z_s, z_g, L_s, L_g, n_c, tol, max_nodes, verbose, rate, breaks=()):
    from scipy.integrate import solve_bvp

    nodes = int(min(max_nodes // 4, max(400, min(4000, math.ceil((tb - ta) * rate * 2)))))
    # uniform, plus clusters of width ~ 8/rate at the window's ends and the path's breakpoints
    pts = [np.linspace(ta, tb, nodes)]
    for b in (ta, tb) + tuple(breaks):
        pts.append(np.clip(b + np.linspace(-8, 8, 81) / rate, ta, tb))
    x = np.unique(np.concatenate(pts))
    try:
        y = _quasi_static(inv, x, z_s)
    except (PlanningError, np.linalg.LinAlgError):
        y = np.outer(z_s, np.ones(x.size))

    def bc(za, zb, *c):
        return np.concatenate([L_s @ (za - z_s), L_g @ (zb - z_g)])

    m = L_s.shape[1] // 2
    n_s = 2 * m - L_g.shape[0] + n_c  # conditions at the start without the oscillatory end rows
    L_s0, L_g0 = L_s, L_g[: L_g.shape[0] - n_c]

    def bc0(za, zb):
        return np.concatenate([L_s0 @ (za - z_s), L_g0 @ (zb - z_g)])

    try:
        sol = solve_bvp(inv.rhs, bc0, x, y, tol=tol, max_nodes=max_nodes, verbose=2 if verbose else 0)
        if n_c and sol.success:  # then the bump that cancels the oscillation left at the end, from there
            sol = solve_bvp(lambda t, z, c: inv.rhs(t, z, c), bc, sol.x, sol.y, p=np.zeros(n_c), tol=tol,
                            max_nodes=max_nodes, verbose=2 if verbose else 0)
    except (PlanningError, np.linalg.LinAlgError) as exc:
        raise PlanningError("the boundary-value solver diverged (" + str(exc) + "): the zero dynamics along this "
                            "path are too far from the rest state's (a path too fast for the links' stiffness, or "
                            "a decoupling matrix J M⁻¹B close to singular); try a slower path") from exc
    if not sol.success:
        raise PlanningError(f"the boundary-value solver found no inversion: {sol.message} (status {sol.status}; "
                            "raise max_nodes or tol, or lengthen the path)", str(sol.status))
    return sol


def _result(inv, t, q, qd, u, p, t0, t1, pre, post, lam, stats, arm=None):
    """The result; `arm` with elastic joints: q, qd, u are the links' side's, and the motor side follows."""
    link_torques = None
    if arm is not None and len(arm.elastic_joints):
        if q.shape[0] == inv.N:  # the exact inversion of the links' side: the motors' follow
            q, qd, u, link_torques = motor_side(arm, inv, t, q, qd, u)
        else:  # the regularised inversion of the whole arm
            link_torques = link_side_torques(arm, q, qd, u)
    y = np.asarray(inv._mapped("kin", t.size)(q[:inv.N])[0])
    res = TipInverseResult(t=t, u=u.T.copy(), q=q.T.copy(), qd=qd.T.copy(), tip=y.T.copy(), path=p.copy(),
                           tip_error=np.linalg.norm(y.T - p, axis=1), path_start=t0, path_end=t1,
                           pre_actuation=pre, post_actuation=post, x0=np.concatenate([q[:, 0], qd[:, 0]]),
                           eigenvalues=lam, stats=stats, hold=u[:, -1].copy(),
                           link_torques=None if link_torques is None else link_torques.T.copy())
    res._path_fn = lambda tt: inv.path_fn(tt)[0]
    res.stats["plan_tip_error"] = float(np.max(np.linalg.norm(y.T - inv.path(t)[0], axis=1)))
    return res
