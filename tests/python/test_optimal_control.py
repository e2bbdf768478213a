"""plan_move (and NMPC): every result re-simulated with flexarm.simulate (DOPRI5, tight tolerances),
not judged by the optimiser's own model; analytic truth where there is one (the bang-bang double
integrator, the rigid bound)."""

import math

import numpy as np
import pytest

ca = pytest.importorskip("casadi")

import flexarm as fa
from flexarm.optimal_control._common import rk4_stable_step


def one_link(modes=1):
    link = fa.Link(length=1.0, mass_per_length=0.5, flexural_rigidity=5.0, modes=modes)
    return fa.Arm([link], [fa.Hub(0.0, 0.1)], fa.Payload(0.1, 1e-3))


def rigid_inertia(arm):
    """J_tot about the joint of a one-link arm: hub + ρ l³/3 + payload (M l² + J)."""
    link, hub, p = arm.links[0], arm.hubs[0], arm.payload
    return hub.inertia + link.mass_per_length * link.length**3 / 3 + p.mass * link.length**2 + p.inertia


@pytest.fixture(scope="module")
def flexible_min_time():
    arm = one_link()
    r = fa.plan_move(arm, [1.0], torque_limit=1.0, intervals=20, max_step=0.025 * rk4_stable_step(arm))
    return arm, r


def test_rigid_link_minimum_time_is_the_bang_bang_double_integrator():
    arm = one_link(modes=0)
    J = rigid_inertia(arm)
    assert np.isclose(arm.mass_matrix(np.zeros(1))[0, 0], J)
    r = fa.plan_move(arm, [0.8], torque_limit=0.7, intervals=10)
    T_bb = 2.0 * math.sqrt(J * 0.8 / 0.7)
    assert abs(r.duration - T_bb) < 1e-3
    assert r.minimum_time and r.stats["status"] == "Solve_Succeeded"
    # the torque is +τ_max then −τ_max
    assert np.allclose(r.u[:5, 0], 0.7, atol=1e-4) and np.allclose(r.u[5:, 0], -0.7, atol=1e-4)


def test_flexible_minimum_time_rests_at_the_goal_when_re_simulated(flexible_min_time):
    arm, r = flexible_min_time
    J = rigid_inertia(arm)
    assert r.duration >= 2.0 * math.sqrt(J * 1.0 / 1.0)  # the rigid bound
    tr = r.simulate(arm, t_end=2 * r.duration, dt=1e-3)
    assert r.residual_vibration(tr) <= 1e-6
    after = tr.t >= r.duration
    assert np.max(np.abs(tr.hub_angles[after, 0] - 1.0)) < 1e-6
    assert np.max(np.abs(tr.qd[after])) < 1e-5
    # torque limits at the nodes and on a 1 ms grid of the returned torques (and of the run)
    assert np.max(np.abs(r.u)) <= 1.0 + 1e-6
    grid = np.arange(0.0, r.duration + 1e-3, 1e-3)
    assert np.max(np.abs(r.torque_at(grid))) <= 1.0 + 1e-6
    assert np.max(np.abs(tr.tau)) <= 1.0 + 1e-6
    # the torque tables are zero-order holds of the nodes
    assert np.allclose(np.array([r.torques[0](t) for t in r.times[:-1] + 0.5 * r.h]), r.u[:, 0])


def test_shorter_than_minimum_time_is_reported_infeasible(flexible_min_time):
    arm, r = flexible_min_time
    with pytest.raises(fa.PlanningError) as err:
        fa.plan_move(arm, [1.0], duration=0.99 * r.duration, torque_limit=1.0, intervals=20, max_iter=300)
    assert err.value.status is not None and err.value.status in str(err.value)


def test_fixed_duration_minimum_effort(flexible_min_time):
    arm, rmin = flexible_min_time
    T = 1.5 * rmin.duration
    r = fa.plan_move(arm, [1.0], duration=T, torque_limit=1.0, intervals=20, max_step=0.025 * rk4_stable_step(arm))
    assert r.duration == T and not r.minimum_time
    tr = r.simulate(arm, t_end=2 * T, dt=1e-3)
    assert r.residual_vibration(tr) <= 1e-6
    assert np.max(np.abs(r.u)) <= 1.0 + 1e-6
    # less effort than the minimum-time move scaled to the same grid
    assert r.stats["objective"] < T / 20 * np.sum(rmin.u**2)


def test_rate_and_deflection_limits(flexible_min_time):
    arm, rmin = flexible_min_time
    rate, defl = 10.0, 0.6 * np.max(np.abs(rmin.simulate(arm, dt=1e-3).tip_deflections))
    r = fa.plan_move(arm, [1.0], torque_limit=1.0, rate_limit=rate, deflection_limit=defl, intervals=20,
                     max_step=0.025 * rk4_stable_step(arm))
    assert r.duration > rmin.duration
    u = np.concatenate([r.u_start[None, :], r.u, r.u_goal[None, :]])
    assert np.max(np.abs(np.diff(u, axis=0))) <= rate * r.h + 1e-6
    tr = r.simulate(arm, dt=1e-3)
    assert r.residual_vibration(tr) <= 1e-6
    # the limit holds between the nodes too (checked at every RK4 substep inside the intervals), on the
    # 1 ms grid of the re-simulation (DOPRI5, not the planner's model)
    assert r.stats["deflection_checks"] == r.substeps
    assert np.max(np.abs(tr.tip_deflections)) <= defl + 1e-6
    # with the limit at the nodes only, the re-simulated tip goes over it between them
    r1 = fa.plan_move(arm, [1.0], torque_limit=1.0, rate_limit=rate, deflection_limit=defl, intervals=20,
                      max_step=0.025 * rk4_stable_step(arm), deflection_checks=1, deflection_refinements=0)
    assert np.max(np.abs(r1.simulate(arm, dt=1e-3).tip_deflections)) > defl + 1e-6


def test_gravity_static_states():
    arm = one_link().with_gravity((0.0, -9.81))
    r = fa.plan_move(arm, [0.5], q_start=[-0.5], duration=2.0, torque_limit=5.0, intervals=16,
                     max_step=0.025 * rk4_stable_step(arm))
    # holding torques are the static gravity torques; the static deflection is nonzero
    g = arm.inverse_dynamics(r.x_goal[:2], np.zeros(2), np.zeros(2))
    assert abs(g[1]) < 1e-9 and np.isclose(g[0], r.u_goal[0]) and abs(r.x_goal[1]) > 1e-4
    tr = r.simulate(arm, dt=1e-3)
    assert r.residual_vibration(tr) <= 1e-6


def test_bad_input():
    arm = one_link()
    with pytest.raises(ValueError, match="q_goal"):
        fa.plan_move(arm, [1.0, 2.0], torque_limit=1.0)
    with pytest.raises(ValueError, match="q_goal"):
        fa.plan_move(arm, [float("nan")], torque_limit=1.0)
    with pytest.raises(ValueError, match="torque_limit"):
        fa.plan_move(arm, [1.0])  # no limits on the arm: minimum time needs them
    with pytest.raises(ValueError, match="torque_limit"):
        fa.plan_move(arm, [1.0], torque_limit=-1.0)
    with pytest.raises(ValueError, match="duration"):
        fa.plan_move(arm, [1.0], duration=0.0, torque_limit=1.0)
    with pytest.raises(ValueError, match="intervals"):
        fa.plan_move(arm, [1.0], torque_limit=1.0, intervals=1)
    with pytest.raises(ValueError, match="max_step"):
        fa.plan_move(arm, [1.0], torque_limit=1.0, max_step=10.0)
    with pytest.raises(fa.PlanningError, match="cannot be held"):
        fa.plan_move(arm.with_gravity((0.0, -9.81)), [0.0], torque_limit=0.01, duration=1.0)
    with pytest.raises(ValueError, match="q_goal"):
        fa.plan_move(arm, ["a"], torque_limit=1.0)
    # IPOPT's own option errors (or, for NaN, a failed solve) used to stand for these
    for tol in (-1.0, float("nan"), "1e-6", 0.0):
        with pytest.raises(ValueError, match="tol"):
            fa.plan_move(arm, [0.5], torque_limit=1.0, intervals=4, tol=tol)
    with pytest.raises(ValueError, match="max_iter"):
        fa.plan_move(arm, [0.5], torque_limit=1.0, intervals=4, max_iter=0)
    for bad in (-1e-6, float("inf"), "1e-6"):
        with pytest.raises(ValueError, match="regularization"):
            fa.plan_move(arm, [0.5], torque_limit=1.0, intervals=4, regularization=bad)
    # a numpy scalar is a number: the check passes on to the next refusal
    with pytest.raises(ValueError, match="tol"):
        fa.plan_move(arm, [0.5], torque_limit=1.0, intervals=4, regularization=np.float32(1e-6), tol=-1.0)


def test_arm_torque_limits_are_the_default():
    arm = one_link().with_torque_limits([0.7])
    r = fa.plan_move(arm, [0.3], intervals=10)
    assert np.allclose(r.torque_limit, 0.7) and np.max(np.abs(r.u)) <= 0.7 + 1e-9


# --- NMPC -------------------------------------------------------------------------------------------

def test_nmpc_near_the_goal_is_the_discrete_lqr():
    """With the terminal weight the Riccati solution, the finite-horizon optimum of the linear
    problem is the infinite-horizon LQR: u = u_ref − K δx (limits inactive for a small δx)."""
    import scipy.linalg

    arm = one_link(modes=2)
    N = arm.dof
    Q, R = np.diag([10.0, 100.0, 100.0, 1.0, 1.0, 1.0]), np.array([[1.0]])
    ctl = fa.NMPC(arm, horizon=0.4, dt=0.05, Q=Q, R=R, goal=[0.3], torque_limit=100.0, mode="nlp")
    x_ref = np.zeros(2 * N)
    x_ref[0] = 0.3
    _, A, B = arm.rollout(x_ref, np.zeros((1, 1)), 0.05, "rk4", ctl.m, True, False)
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    dx = 1e-5 * np.array([1.0, 0.5, -0.3, 0.2, 0.1, -0.4])
    u = ctl.control(0.0, x_ref + dx)
    assert np.allclose(u, -K @ dx, rtol=1e-4, atol=1e-12)
    assert len(ctl.solve_times) == 1


def test_nmpc_closed_loop_on_a_heavier_plant():
    arm = one_link()
    plant = fa.Arm(arm.links, arm.hubs, fa.Payload(1.2 * arm.payload.mass, 1.2 * arm.payload.inertia))
    Q = np.diag([10.0, 1000.0, 1.0, 10.0])
    ctl = fa.NMPC(arm, horizon=0.6, dt=0.05, Q=Q, R=[1.0], goal=[0.5], torque_limit=0.5)
    cl = fa.closed_loop(ctl, plant, 6.0)
    assert np.max(np.abs(cl.u)) <= 0.5 + 1e-9  # the torque limits hold
    assert np.max(np.abs(cl.u)) > 0.45  # and are used
    late = cl.t >= 4.0
    assert np.max(np.abs(cl.hub_angles[late, 0] - 0.5)) < 0.01 * 0.5
    assert np.max(np.abs(cl.tip[late])) < 0.02 * np.max(np.abs(cl.tip))
    assert len(cl.solve_times) == len(cl.u) == 120 and np.all(cl.solve_times > 0)


def test_linearize_horizon_is_the_rollout_of_every_interval():
    """Arm.linearize_horizon (one C++ call for the horizon) against one rollout per interval, the
    per-interval Python loop it replaced: the same end states and sensitivities to round-off, for
    every thread count; and central differences of the end states."""
    arm = fa.Arm.from_toml("deluca-siciliano-1991")
    N, n, K = arm.dof, arm.n_links, 9
    rng = np.random.default_rng(5)
    X = np.hstack([rng.uniform(-1, 1, (K, n)), 1e-3 * rng.normal(size=(K, N - n)), rng.normal(size=(K, n)),
                   1e-2 * rng.normal(size=(K, N - n))])
    U = 0.1 * rng.normal(size=(K, n))
    for threads in (1, 2, 0):
        ends, A, B = arm.linearize_horizon(X, U, 0.02, "rk4", 3, True, threads)
        assert ends.shape == (K, 2 * N) and A.shape == (K, 2 * N, 2 * N) and B.shape == (K, 2 * N, n)
        for k in range(K):
            states, Ak, Bk = arm.rollout(X[k], U[k][None, :], 0.02, "rk4", 3, True, False)
            assert np.max(np.abs(ends[k] - states[-1])) <= 1e-15 * np.max(np.abs(states[-1]))
            assert np.max(np.abs(A[k] - Ak)) <= 1e-14 * np.max(np.abs(Ak))
            assert np.max(np.abs(B[k] - Bk)) <= 1e-14 * np.max(np.abs(Bk))
    e = 1e-6
    for j in (0, 3, 8):
        dX = np.zeros_like(X)
        dX[:, j] = e
        fd = (arm.linearize_horizon(X + dX, U, 0.02, "rk4", 3, False)
              - arm.linearize_horizon(X - dX, U, 0.02, "rk4", 3, False)) / (2 * e)
        assert np.max(np.abs(fd - A[:, :, j])) < 1e-6 * np.max(np.abs(A[:, :, j]))
    flags = [k % 3 == 0 for k in range(K)]
    ends_f, A_f, _ = arm.linearize_horizon(X, U, 0.02, "rk4", 3, flags)
    assert np.array_equal(ends_f, ends) and np.array_equal(A_f[0], A[0]) and np.all(np.isnan(A_f[1]))
    with pytest.raises(ValueError, match="X has shape"):
        arm.linearize_horizon(X[:, :3], U, 0.02)
    with pytest.raises(ValueError, match="U = "):
        arm.linearize_horizon(X, U[:-1], 0.02)
    with pytest.raises(ValueError, match="sensitivities"):
        arm.linearize_horizon(X, U, 0.02, "rk4", 3, [True, False])
    with pytest.raises(ValueError, match="dt = "):
        arm.linearize_horizon(X, U, 0.02, "rk4", 1)  # one step of 20 ms: above RK4's stable step


def test_condensing_is_the_eliminated_state_map():
    """condense_horizon (C++) against the state map built by brute force: δx_{k+1} simulated from
    every unit δu_j through the linear recursion, the cost's Hessian and gradient as dense products."""
    from flexarm._core import condense_horizon as condense

    rng = np.random.default_rng(2)
    K, nx, n = 12, 6, 2
    A = np.eye(nx) + 0.2 * rng.normal(size=(K, nx, nx))
    B, d = rng.normal(size=(K, nx, n)), 0.1 * rng.normal(size=(K, nx))
    dx0, e, r = rng.normal(size=nx), rng.normal(size=(K, nx)), rng.normal(size=(K, n))
    W = np.stack([np.diag(rng.uniform(0, 3, nx)) for _ in range(K)])
    M = rng.normal(size=(nx, nx))
    W[-1] = M @ M.T
    R = np.array([[2.0, 0.3], [0.3, 1.0]])

    def states(dU):  # δx_1..δx_K of the linear recursion
        x, out = dx0, []
        for k in range(K):
            x = A[k] @ x + B[k] @ dU[k] + d[k]
            out.append(x)
        return np.array(out)

    c_ref = states(np.zeros((K, n)))
    G_ref = np.stack([(states(np.eye(K * n)[j].reshape(K, n)) - c_ref) for j in range(K * n)], axis=-1)
    H_ref = np.kron(np.eye(K), R) + sum(G_ref[k].T @ W[k] @ G_ref[k] for k in range(K))
    g_ref = (r @ R.T).ravel() + sum(G_ref[k].T @ W[k] @ (e[k] + c_ref[k]) for k in range(K))
    H, g, G, c = condense(A, B, d, dx0, W, R, e, r)
    assert np.max(np.abs(c - c_ref)) < 1e-12 * np.max(np.abs(c_ref))
    assert np.max(np.abs(G - G_ref)) < 1e-12 * np.max(np.abs(G_ref))
    assert np.max(np.abs(H - H_ref)) < 1e-12 * np.max(np.abs(H_ref)) and np.array_equal(H, H.T)
    assert np.max(np.abs(g - g_ref)) < 1e-12 * np.max(np.abs(g_ref))
    with pytest.raises(ValueError, match="d = "):
        condense(A, B, d[:-1], dx0, W, R, e, r)
    with pytest.raises(ValueError, match="W must be a 3-D array"):
        condense(A, B, d, dx0, W[0], R, e, r)


class _PreviousNMPC(fa.NMPC):
    """The NMPC step as it was before the horizon call: one rollout per interval from Python and the
    dense condensing product — the reference the new code must reproduce to round-off."""

    def _sqp_step(self, x):
        from flexarm.optimal_control._nmpc import box_qp

        K, n, nx = self.K, self.n, 2 * self.N
        if self.X is None:
            self.X = np.vstack([x] + [self._step(x, self.U[0])[0]] * K)
        if self.refresh is not None and self._jac is None:
            self._jac = [None] * K
        fresh = self._fresh()
        G, c = np.zeros((K, nx, K * n)), np.zeros((K, nx))
        dx, P = x - self.X[0], np.zeros((nx, K * n))
        for k in range(K):
            if fresh is None or fresh[k]:
                xn, A, B = self._step(self.X[k], self.U[k])
                if fresh is not None:
                    self._jac[k] = (A, B)
            else:
                xn = self.arm.rollout(self.X[k], self.U[k][None, :], self.dt, "rk4", self.m, False, False)[-1]
                A, B = self._jac[k]
            dx = A @ dx + (xn - self.X[k + 1])
            P = A @ P
            P[:, k * n:(k + 1) * n] += B
            G[k], c[k] = P, dx
        W = np.stack([self.Q] * (K - 1) + [self.P])
        H = np.kron(np.eye(K), self.R)
        g = H @ (self.U - self.u_ref).ravel()
        WG = np.einsum("kij,kjl->kil", W, G)
        H += G.reshape(K * nx, -1).T @ WG.reshape(K * nx, -1)
        g += WG.reshape(K * nx, -1).T @ (self.X[1:] + c - self.x_ref).ravel()
        lb, ub = (-self.tau - self.U).ravel(), (self.tau - self.U).ravel()
        du, iters, self._active = box_qp(0.5 * (H + H.T), g, lb, ub, self._active)
        self.U = np.clip(self.U + du.reshape(K, n), -self.tau, self.tau)
        self.X = np.vstack([x] + [self.X[k + 1] + c[k] + G[k] @ du for k in range(K)])
        return float(np.max(np.abs(du)))


@pytest.mark.parametrize("refresh", [None, 2])
def test_nmpc_closed_loop_is_the_previous_code_to_round_off(refresh):
    arm = one_link(modes=2)
    plant = fa.Arm(arm.links, arm.hubs, fa.Payload(1.2 * arm.payload.mass, 1.2 * arm.payload.inertia))
    Q = np.diag([10.0, 1000.0, 1000.0, 1.0, 10.0, 10.0])
    kw = dict(horizon=0.5, dt=0.05, Q=Q, R=[1.0], goal=[0.5], torque_limit=0.5, refresh=refresh)
    new = fa.closed_loop(fa.NMPC(arm, threads=2, **kw), plant, 3.0)
    old = fa.closed_loop(_PreviousNMPC(arm, **kw), plant, 3.0)
    assert np.max(np.abs(new.u)) > 0.45  # the limits are active: the active-set logic is exercised
    assert np.max(np.abs(new.u - old.u)) < 1e-10
    assert np.max(np.abs(new.x - old.x)) < 1e-10


def test_nmpc_bad_input():
    arm = one_link()
    with pytest.raises(ValueError, match="Q"):
        fa.NMPC(arm, 0.5, 0.05, Q=np.ones(3), R=[1.0], goal=[0.5], torque_limit=1.0)
    with pytest.raises(ValueError, match="R"):
        fa.NMPC(arm, 0.5, 0.05, Q=np.ones(4), R=[-1.0], goal=[0.5], torque_limit=1.0)
    # R = 0 left each QP's Hessian singular and failed inside the QP solver at the first sample
    for R in ([0.0], np.zeros((1, 1))):
        with pytest.raises(ValueError, match="R is invalid.*positive definite"):
            fa.NMPC(arm, 0.5, 0.05, Q=np.zeros(4), R=R, goal=[0.5], torque_limit=1.0)
    with pytest.raises(ValueError, match="goal"):
        fa.NMPC(arm, 0.5, 0.05, Q=np.ones(4), R=[1.0], goal=[0.5, 1.0], torque_limit=1.0)
    with pytest.raises(ValueError, match="dt"):
        fa.NMPC(arm, 0.5, -0.05, Q=np.ones(4), R=[1.0], goal=[0.5], torque_limit=1.0)
    with pytest.raises(ValueError, match="mode"):
        fa.NMPC(arm, 0.5, 0.05, Q=np.ones(4), R=[1.0], goal=[0.5], torque_limit=1.0, mode="sqp")
    with pytest.raises(ValueError, match="threads"):
        fa.NMPC(arm, 0.5, 0.05, Q=np.ones(4), R=[1.0], goal=[0.5], torque_limit=1.0, threads=-1)
    ctl = fa.NMPC(arm, 0.5, 0.05, Q=np.ones(4), R=[1.0], goal=[0.5], torque_limit=1.0)
    with pytest.raises(ValueError, match="x has shape"):
        ctl.control(0.0, np.zeros(3))


# --- CLI --------------------------------------------------------------------------------------------

def test_cli_plan_writes_torques_figure_and_table(tmp_path):
    from click.testing import CliRunner

    from flexarm.cli import cli

    model = tmp_path / "one.toml"
    model.write_text('name = "one"\ngravity = [0.0, 0.0]\n[[links]]\nlength = 1.0\nmass_per_length = 0.5\n'
                     'flexural_rigidity = 2.0\nmodes = 1\n[[hubs]]\ninertia = 0.1\ntorque_limit = 1.0\n'
                     '[payload]\nmass = 0.5\ninertia = 0.001\n')
    out = tmp_path / "out"
    res = CliRunner().invoke(cli, ["plan", str(model), "--move", "1.0", "--intervals", "10", "--simulated", "4",
                                   "--out", str(out), "-q"])
    assert res.exit_code == 0, res.output
    import pandas as pd

    torques = pd.read_csv(out / "plan.csv")
    assert torques.shape == (11, 2) and np.max(np.abs(torques.iloc[:, 1])) <= 1.0 + 1e-9
    table = pd.read_csv(out / "plan_table.csv")
    assert "plan" in set(table["case"]) and (out / "plan.png").stat().st_size > 0
    bad = CliRunner().invoke(cli, ["plan", str(model), "--move", "1.0", "--torque-limit", "-1"])
    assert bad.exit_code != 0 and "--torque-limit" in bad.output



def test_box_qp_matches_qrqp_and_the_kkt_conditions():
    from flexarm.optimal_control._nmpc import box_qp

    rng = np.random.default_rng(3)
    qp = ca.conic("q", "qrqp", {"h": ca.Sparsity.dense(30, 30), "a": ca.Sparsity(0, 30)},
                  {"print_iter": False, "print_header": False, "print_info": False})
    for _ in range(5):
        L = rng.normal(size=(30, 30))
        H = L @ L.T + 0.1 * np.eye(30)
        g = 5 * rng.normal(size=30)
        lb, ub = -rng.uniform(0.1, 1, 30), rng.uniform(0.1, 1, 30)
        u, iters, sets = box_qp(H, g, lb, ub)
        ref = np.asarray(qp(h=H, g=g, lbx=lb, ubx=ub)["x"]).ravel()
        assert np.max(np.abs(u - ref)) < 1e-8
        mu = H @ u + g  # KKT: zero gradient on free variables, the right sign at the bounds
        assert np.all(u >= lb - 1e-12) and np.all(u <= ub + 1e-12)
        assert np.all(np.abs(mu[sets == 0]) < 1e-9) and np.all(mu[sets < 0] >= -1e-9) and np.all(mu[sets > 0] <= 1e-9)
        assert np.any(sets != 0)


@pytest.mark.parametrize("sensors", [["hub_angles"], ["hub_angles", "strain"]])
def test_ekf_from_hub_angle_and_strain_recovers_the_modal_state(sensors):
    arm = one_link()
    rows = {"hub_angles": fa.sensor_matrix(arm, "hub_angles"),
            "strain": fa.sensor_matrix(arm, "strain", link=0, x=0.0, depth=0.01)}
    C = np.vstack([rows[s] for s in sensors])
    Q = np.diag([10.0, 1000.0, 1.0, 10.0])
    ctl = fa.NMPC(arm, horizon=0.6, dt=0.05, Q=Q, R=[1.0], goal=[0.5], torque_limit=0.5)
    noise = {"hub_angles": 1e-5, "strain": 1e-6}
    ekf = fa.EKF(arm, 0.05, C, process_noise=1e-10, measurement_noise=[noise[s] ** 2 for s in sensors], P0=1e-2)
    x0 = np.array([0.0, 0.05, 0.0, 0.0])  # the link starts bent; the filter starts from the straight arm
    cl = fa.closed_loop(ctl, arm, 6.0, x0=x0, estimator=ekf, measurement_noise=[noise[s] for s in sensors], seed=1)
    err = np.abs(cl.x_estimate - cl.x[:-1])  # against the plant's true state
    if sensors == ["hub_angles"]:
        assert err[0, 1] > 0.04  # one hub-angle sample says nothing about the bending yet
    late = cl.t[:-1] >= 3.0
    assert np.max(err[late, 1]) < 0.02 * 0.05  # the modal coordinate recovered through the model
    assert np.max(np.abs(cl.hub_angles[cl.t >= 4.0, 0] - 0.5)) < 0.01 * 0.5
    with pytest.raises(ValueError, match="C has shape"):
        fa.EKF(arm, 0.05, np.ones((1, 3)), 1e-10, 1e-10)
    with pytest.raises(ValueError, match="measurement_noise"):
        fa.EKF(arm, 0.05, C, 1e-10, [-1.0, 1.0])


def test_ekf_inputs_are_checked_and_named():
    arm = one_link()
    C = fa.sensor_matrix(arm, "hub_angles")
    a = fa.EKF(arm, 0.05, C, 1e-8, 1e-6)
    b = fa.EKF(arm, 0.05, C, 1e-8, 1e-6)
    # one joint: a plain number is its torque (it used to fail with an IndexError)
    assert np.array_equal(a.update([0.01], 0.2), b.update([0.01], [0.2]))
    assert np.any(a.x != 0.0)
    for u in ([0.1, 0.2], [float("nan")], "a"):
        with pytest.raises(ValueError, match="u = .* is invalid"):
            a.update([0.0], u)
    with pytest.raises(ValueError, match="x0"):
        fa.EKF(arm, 0.05, C, 1e-8, 1e-6, x0=[0.0, float("nan"), 0.0, 0.0])
    # nothing uncertain and exact measurements: C P Cᵀ + V = 0 (it used to raise LinAlgError)
    ekf = fa.EKF(arm, 0.05, C, 0.0, 0.0, P0=np.zeros(4))
    with pytest.raises(ValueError, match="singular.*measurement_noise"):
        ekf.update([0.0])


def test_one_sample_delay_shifts_the_torques_and_nmpc_compensates():
    arm = one_link()

    class Recorder:
        dt = 0.05

        def __init__(self):
            self.out = []

        def control(self, t, x):
            self.out.append(np.array([0.1 * math.sin(t)]))
            return self.out[-1]

    rec = Recorder()
    cl = fa.closed_loop(rec, arm, 1.0, delay=True)
    assert cl.u[0, 0] == 0.0 and np.array_equal(cl.u[1:], np.array(rec.out[:-1]))
    plant = fa.Arm(arm.links, arm.hubs, fa.Payload(1.2 * arm.payload.mass, 1.2 * arm.payload.inertia))
    Q = np.diag([10.0, 1000.0, 1.0, 10.0])
    ctl = fa.NMPC(arm, horizon=0.6, dt=0.05, Q=Q, R=[1.0], goal=[0.5], torque_limit=0.5, delay=True)
    cl = fa.closed_loop(ctl, plant, 6.0, delay=True)
    late = cl.t >= 4.0
    assert np.max(np.abs(cl.hub_angles[late, 0] - 0.5)) < 0.01 * 0.5
    assert np.max(np.abs(cl.u)) <= 0.5 + 1e-9


def test_minimum_time_through_an_elastic_joint_rests_at_the_goal_when_re_simulated():
    """One flexible link on an elastic joint (docs/theory.md §21): the torque limit is on the motor
    torque, the move ends with motor, spring and link at rest at the goal (re-simulated), and the
    minimum time is at least the rigid bound of the motor and link turning together."""
    link = fa.Link(length=1.0, mass_per_length=0.5, flexural_rigidity=5.0, modes=1)
    joint = fa.ElasticJoint(20.0, 5e-6, 100.0)  # J_m r² = 0.05 kg m²
    arm = fa.Arm([link], [fa.Hub(0.0, 0.1, 0.0, float("inf"), joint)], fa.Payload(0.1, 1e-3))
    r = fa.plan_move(arm, [1.0], torque_limit=1.0, intervals=20, max_step=0.025 * rk4_stable_step(arm))
    assert r.duration >= 2.0 * math.sqrt((rigid_inertia(arm) + joint.reflected_inertia) * 1.0 / 1.0)
    tr = r.simulate(arm, t_end=2 * r.duration, dt=1e-3)
    assert r.residual_vibration(tr) <= 1e-6
    after = tr.t >= r.duration
    m = arm.motor_index(0)
    assert np.max(np.abs(tr.q[after][:, [0, m]] - 1.0)) < 1e-6  # link and motor at the goal: no torsion
    assert np.max(np.abs(tr.qd[after])) < 1e-5
    assert np.max(np.abs(r.u)) <= 1.0 + 1e-6 and np.max(np.abs(tr.tau)) <= 1.0 + 1e-6
