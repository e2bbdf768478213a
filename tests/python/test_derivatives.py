"""Exact derivatives of the dynamics (docs/theory.md §14) from Python.

The derivatives are forward-mode automatic differentiation in C++ (checked
there against complex-step differentiation to 1e-10); here they are checked
end to end through the bindings against 4th-order central differences of
the public functions (loose tolerance: differences carry truncation and
round-off error), against closed forms (rigid pendulum, clamped-free beam),
and the rollout gradient against differences of whole rollouts.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import flexarm
import flexarm.analysis

SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True, max_examples=40)


def modal_scale(link):
    """Modal amplitude that deflects a link by about its length: l √(ρ l)."""
    return link.length * math.sqrt(link.mass_per_length * link.length)


@st.composite
def arm_and_state(draw):
    n = draw(st.integers(1, 3))
    links = [
        flexarm.Link(
            length=draw(st.floats(0.3, 1.0)),
            mass_per_length=draw(st.floats(0.2, 2.0)),
            flexural_rigidity=draw(st.floats(1.0, 20.0)),
            modes=draw(st.integers(0, 3)),
            damping_ratio=draw(st.sampled_from([0.0, 0.02])),
        )
        for _ in range(n)
    ]
    hubs = [flexarm.Hub(mass=0.0 if i == 0 else 0.5, inertia=0.01, friction=draw(st.sampled_from([0.0, 0.05])))
            for i in range(n)]
    arm = flexarm.Arm(links, hubs, flexarm.Payload(draw(st.sampled_from([0.0, 0.2])), 1e-3),
                      gravity=draw(st.sampled_from([(0.0, 0.0), (0.0, -9.81)])),
                      geometric_stiffening=draw(st.booleans()))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    N = arm.dof
    q, qd = np.zeros(N), np.zeros(N)
    q[:n] = rng.uniform(-np.pi, np.pi, n)
    qd[:n] = rng.normal(size=n)
    for i in range(n):
        k0, m = arm.mode_index(i), arm.mode_count(i)
        # Modes are mass-normalised (∫ρφ² + tip body = 1), so δ moves the link
        # by about δ / √(ρ l): deflections of a few % of the length.
        scale = modal_scale(links[i])
        q[k0:k0 + m] = 0.05 * scale / max(m, 1) * rng.normal(size=m)
        qd[k0:k0 + m] = 0.2 * scale / max(m, 1) * rng.normal(size=m)
    tau = rng.normal(size=n)
    return arm, q, qd, tau


def steps(arm, rel=1e-3):
    """Difference step per coordinate: rel rad, or a modal amplitude moving the link by about rel·l."""
    h = np.full(arm.dof, rel)
    for i in range(arm.n_links):
        k0, m = arm.mode_index(i), arm.mode_count(i)
        h[k0:k0 + m] = rel * modal_scale(arm.links[i])
    return h


def central4(f, x, h):
    """Jacobian of f at x by 4th-order central differences with per-coordinate steps h."""
    cols = []
    for k in range(x.size):
        e = np.zeros_like(x)
        e[k] = h[k]
        cols.append((-f(x + 2 * e) + 8 * f(x + e) - 8 * f(x - e) + f(x - 2 * e)) / (12 * h[k]))
    return np.array(cols).T


def assert_close(a, b, rtol, atol=1e-9):
    """max |a − b| ≤ rtol max |b| + atol (atol: a zero Jacobian, e.g. a rigid arm without gravity)."""
    err = np.abs(a - b).max()
    assert err <= rtol * np.abs(b).max() + atol, (err, np.abs(b).max())


@settings(**SETTINGS)
@given(arm_and_state())
def test_inverse_dynamics_derivatives_match_differences(case):
    arm, q, qd, tau = case
    qdd = arm.forward_dynamics(q, qd, tau)
    dq, dqd, M = arm.inverse_dynamics_derivatives(q, qd, qdd)
    h = steps(arm)
    assert_close(dq, central4(lambda x: arm.inverse_dynamics(x, qd, qdd), q, h), 1e-6)
    assert_close(dqd, central4(lambda x: arm.inverse_dynamics(q, x, qdd), qd, h), 1e-6)
    np.testing.assert_allclose(M, arm.mass_matrix(q), rtol=0, atol=1e-14 * np.abs(M).max())


@settings(**SETTINGS)
@given(arm_and_state())
def test_forward_dynamics_derivatives_match_differences(case):
    arm, q, qd, tau = case
    aq, av, au = arm.forward_dynamics_derivatives(q, qd, tau)
    assert aq.shape == (arm.dof, arm.dof) and av.shape == (arm.dof, arm.dof) and au.shape == (arm.dof, arm.n_links)
    h = steps(arm)
    assert_close(aq, central4(lambda x: arm.forward_dynamics(x, qd, tau), q, h), 1e-6)
    assert_close(av, central4(lambda x: arm.forward_dynamics(q, x, tau), qd, h), 1e-6)
    # q̈ is affine in τ: ∂q̈/∂τ = M⁻¹B exactly.
    B = np.zeros((arm.dof, arm.n_links))
    B[:arm.n_links] = np.eye(arm.n_links)
    np.testing.assert_allclose(au, np.linalg.solve(arm.mass_matrix(q), B), rtol=1e-10, atol=1e-12 * np.abs(au).max())


@settings(**{**SETTINGS, "max_examples": 15})
@given(arm_and_state(), st.sampled_from(["rk4", "semi_implicit_euler"]))
def test_step_derivatives_match_differences(case, method):
    arm, q, qd, tau = case
    x = np.concatenate([q, qd])
    dt = 0.3 * 2.0 / arm.max_angular_frequency if arm.max_angular_frequency > 0 else 1e-3
    A, B = arm.step_derivatives(x, tau, dt, method=method)
    h = np.concatenate([steps(arm), steps(arm)])
    assert_close(A, central4(lambda s: arm.step(s, tau, dt, method=method), x, h), 1e-6)
    assert_close(B, central4(lambda u: arm.step(x, u, dt, method=method), tau, np.full(tau.size, 1e-3)), 1e-6)


def deluca(stiff=True):
    arm = flexarm.Arm.from_toml("deluca-siciliano-1991")
    return arm.with_geometric_stiffening(stiff)


def test_rollout_states_are_repeated_steps_and_sensitivities_match_differences():
    arm = deluca()
    N, n, K = arm.dof, arm.n_links, 5
    rng = np.random.default_rng(3)
    U = 0.3 * rng.normal(size=(K, n))
    x0 = np.zeros(2 * N)
    x0[:n] = [0.3, -0.5]
    dt = 0.02
    states, dx0, dU = arm.rollout(x0, U, dt, substeps=2)
    assert states.shape == (K + 1, 2 * N) and dx0.shape == (2 * N, 2 * N) and dU.shape == (2 * N, K * n)
    x = x0.copy()
    for k in range(K):
        for _ in range(2):
            x = arm.step(x, U[k], dt / 2)
        np.testing.assert_array_equal(states[k + 1], x)
    final = lambda x0_, U_: arm.rollout(x0_, U_, dt, substeps=2, sensitivities=False)[-1]
    e = 1e-5
    fu = np.empty((2 * N, K * n))
    for k in range(K):
        for j in range(n):
            p, m = U.copy(), U.copy()
            p[k, j] += e
            m[k, j] -= e
            fu[:, k * n + j] = (final(x0, p) - final(x0, m)) / (2 * e)
    assert_close(dU, fu, 1e-7)
    fx = np.empty((2 * N, 2 * N))
    hx = np.concatenate([steps(arm, 1e-5), steps(arm, 1e-5)])
    for j in range(2 * N):
        p, m = x0.copy(), x0.copy()
        p[j] += hx[j]
        m[j] -= hx[j]
        fx[:, j] = (final(p, U) - final(m, U)) / (2 * hx[j])
    for j in range(2 * N):  # each column against its own scale
        assert_close(dx0[:, j], fx[:, j], 1e-5)
    # The gradient of g(x_K) = ½|x_K|² in U is dU.T @ x_K, reshaped (K, n).
    grad = (dU.T @ states[-1]).reshape(K, n)
    g = lambda U_: 0.5 * final(x0, U_) @ final(x0, U_)
    p = U.copy()
    p[2, 1] += e
    m = U.copy()
    m[2, 1] -= e
    assert grad[2, 1] == pytest.approx((g(p) - g(m)) / (2 * e), rel=1e-6)


def test_linearised_pendulum_is_the_closed_form():
    # Rigid link hanging along +x (gravity (g, 0)), θ from the x axis:
    # I θ̈ = τ − b θ̇ − (m g l/2 + m_p g l) sin θ.
    g, b, Jh, mp, Jp, l, rho = 9.81, 0.07, 0.02, 0.4, 0.003, 0.7, 1.3
    arm = flexarm.Arm([flexarm.Link(length=l, mass_per_length=rho, flexural_rigidity=10.0, modes=0)],
                      [flexarm.Hub(inertia=Jh, friction=b)], flexarm.Payload(mp, Jp), gravity=(g, 0.0))
    m = rho * l
    inertia = m * l**2 / 3 + Jh + mp * l**2 + Jp
    for theta in (0.0, 0.7, -2.4):
        A, B = arm.linearize(q=[theta], qd=[1.1], tau=[0.2])
        expected = np.array([[0.0, 1.0], [-(m * g * l / 2 + mp * g * l) * math.cos(theta) / inertia, -b / inertia]])
        np.testing.assert_allclose(A, expected, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(B, [[0.0], [1.0 / inertia]], rtol=1e-12)
        ss = flexarm.analysis.state_space(arm, q=[theta])
        np.testing.assert_allclose(ss["A"][1, 0], expected[1, 0], rtol=1e-12)


@pytest.mark.parametrize("stiff", [False, True])
def test_clamped_link_with_joint_locked_has_the_beam_frequencies(stiff):
    # Modes normalised with no tip body: M_δδ = I at rest, so the locked modal
    # block −M_δδ⁻¹ ∂f/∂δ is −diag(ω_j²), ω_j = (β_j l)² √(EI / ρ l⁴).
    link = flexarm.Link(length=0.9, mass_per_length=0.6, flexural_rigidity=4.0, modes=3)
    arm = flexarm.Arm([link], [flexarm.Hub(inertia=0.05)], geometric_stiffening=stiff)
    z = np.zeros(arm.dof)
    dq, _, M = arm.inverse_dynamics_derivatives(z, z, z)
    A_locked = -np.linalg.solve(M[1:, 1:], dq[1:, 1:])
    roots = np.array([1.8751040687119611, 4.6940911329741746, 7.8547574382376126])
    w2 = (roots**2 * math.sqrt(4.0 / (0.6 * 0.9**4))) ** 2
    np.testing.assert_allclose(A_locked, -np.diag(w2), rtol=0, atol=1e-9 * w2.max())


def test_bad_input_names_the_argument():
    arm = deluca()
    N, n = arm.dof, arm.n_links
    x, u = np.zeros(2 * N), np.zeros(n)
    with pytest.raises(ValueError, match="q has shape"):
        arm.forward_dynamics_derivatives(np.zeros(N + 1), np.zeros(N), u)
    with pytest.raises(ValueError, match=r"qd\[1\]"):
        arm.forward_dynamics_derivatives(np.zeros(N), [0, np.nan] + [0] * (N - 2), u)
    with pytest.raises(ValueError, match="qdd has shape"):
        arm.inverse_dynamics_derivatives(np.zeros(N), np.zeros(N), np.zeros(3))
    with pytest.raises(ValueError, match="dt"):
        arm.step(x, u, 0.0)
    with pytest.raises(ValueError, match="dt"):
        arm.step_derivatives(x, u, float("inf"))
    with pytest.raises(ValueError, match="unstable"):
        arm.step(x, u, 1.0)
    with pytest.raises(ValueError, match="method"):
        arm.step(x, u, 1e-4, method="dopri5")
    with pytest.raises(ValueError, match="method"):
        arm.step(x, u, 1e-4, method="leapfrog")
    with pytest.raises(ValueError, match=r"U has shape \(4,\)"):
        arm.rollout(x, np.zeros(4), 0.01)
    with pytest.raises(ValueError, match=r"U\[1, 0\]"):
        arm.rollout(x, [[0, 0], [np.nan, 0]], 0.01)
    with pytest.raises(ValueError, match="x0 has shape"):
        arm.rollout(np.zeros(3), np.zeros((2, n)), 0.01)
    with pytest.raises(ValueError, match="substeps"):
        arm.rollout(x, np.zeros((2, n)), 0.01, substeps=-1)


@pytest.mark.parametrize("rotor, geometry", [("reduced", "stiffened"), ("complete", "stiffened"),
                                             ("reduced", "exact"), ("complete", "exact")])
def test_forward_dynamics_derivatives_with_elastic_joints(rotor, geometry):
    """Elastic joints (docs/theory.md §21): the exact derivatives read the mass matrix's factor left by
    forward_dynamics (for reduced rotors, the links' block factored alone and the motor diagonal √(J_m r²));
    against 4th-order central differences of forward_dynamics."""
    links = [flexarm.Link(0.5, 0.2, 1.0, 2), flexarm.Link(0.5, 0.2, 1.0, 2)]
    joints = [flexarm.ElasticJoint(stiffness=k, rotor_inertia=0.01, gear_ratio=2.0, damping=0.03, motor_friction=0.02,
                                   rotor=rotor) for k in (4.0, 2.0)]
    arm = flexarm.Arm(links, [flexarm.Hub(mass=0.0, inertia=0.1, joint=joints[0]),
                              flexarm.Hub(mass=1.0, inertia=0.1, joint=joints[1])], flexarm.Payload(0.1, 5e-4),
                      geometry=geometry)
    rng = np.random.default_rng(7)
    N = arm.dof
    q, qd, tau = 0.3 * rng.normal(size=N), rng.normal(size=N), rng.normal(size=2)
    if geometry == "exact":
        q[2:6] *= 0.02  # tip slopes (about 0.2) well inside the exact level's |w'(l)| < 1, still far from linear
    aq, av, au = arm.forward_dynamics_derivatives(q, qd, tau)

    def diff(f, x, h=1e-4):
        cols = []
        for k in range(x.size):
            e = np.zeros(x.size)
            e[k] = h
            cols.append((-f(x + 2 * e) + 8 * f(x + e) - 8 * f(x - e) + f(x - 2 * e)) / (12 * h))
        return np.column_stack(cols)

    for exact, approx in ((aq, diff(lambda x: arm.forward_dynamics(x, qd, tau), q)),
                          (av, diff(lambda x: arm.forward_dynamics(q, x, tau), qd)),
                          (au, diff(lambda x: arm.forward_dynamics(q, qd, x), tau))):
        assert np.max(np.abs(exact - approx)) < 1e-7 * max(1.0, np.max(np.abs(approx)))
