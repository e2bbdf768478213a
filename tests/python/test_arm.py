"""The arm model (docs/theory.md §2–§5) against independent references (reference.py):
the kinetic and potential energy of §4 by quadrature and complex-step
differentiation of the kinematics of §3, the textbook rigid 2R arm, and a
finite-element model of the straight arm. flexarm supplies only the mode
shapes to the reference (verified in test_modes.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexarm
import reference as ref

# (length, rho, EI, modes) per link; mixed mode counts including rigid links.
CASES = {
    "1link-3": [(0.8, 1.3, 9.0, 3)],
    "2link-2-0": [(0.6, 1.1, 7.0, 2), (0.5, 0.9, 4.0, 0)],
    "2link-1-3": [(0.6, 1.1, 7.0, 1), (0.5, 0.9, 4.0, 3)],
    "3link-2-1-2": [(0.5, 1.2, 6.0, 2), (0.4, 1.0, 5.0, 1), (0.35, 0.8, 3.0, 2)],
    # Many modes: the stiffened terms of links of 5 modes and more are factored (docs/theory.md §8.9).
    "2link-6-5": [(0.6, 1.1, 0.5, 6), (0.5, 0.9, 0.4, 5)],
}


def build(links, hubs, payload=(0.0, 0.0), gravity=(0.0, 0.0), damping=None, friction=None, points=64, stiffening=False):
    """The same arm as a flexarm.Arm and as an independent ArmReference, with
    geometric stiffening (docs/theory.md §8) on or off in both."""
    n = len(links)
    damping = damping or [0.0] * n
    friction = friction or [0.0] * n
    arm = flexarm.Arm(
        [flexarm.Link(l, r, e, modes=m, damping_ratio=z) for (l, r, e, m), z in zip(links, damping)],
        [flexarm.Hub(mh, jh, b) for (mh, jh), b in zip(hubs, friction)],
        flexarm.Payload(*payload),
        gravity,
        geometric_stiffening=stiffening,
    )
    spec = ref.ArmSpec(
        lengths=[x[0] for x in links],
        rhos=[x[1] for x in links],
        rigidities=[x[2] for x in links],
        modes=[x[3] for x in links],
        hub_masses=[h[0] for h in hubs],
        hub_inertias=[h[1] for h in hubs],
        payload_mass=payload[0],
        payload_inertia=payload[1],
        gravity=gravity,
        shapes=[arm.modes(i).shape if links[i][3] else None for i in range(n)],
        geometric_stiffening=stiffening,
    )
    return arm, ref.ArmReference(spec, points)


def random_arm(name, seed, gravity=True, stiffening=False):
    rng = np.random.default_rng(seed)
    links = CASES[name]
    n = len(links)
    hubs = [(rng.uniform(0.05, 1.0), rng.uniform(1e-3, 0.03)) for _ in range(n)]
    payload = (rng.uniform(0.05, 0.5), rng.uniform(1e-4, 5e-3))
    g = tuple(rng.normal(size=2) * 5.0) if gravity else (0.0, 0.0)
    return build(links, hubs, payload, g, stiffening=stiffening)


def random_state(arm, reference, rng):
    """θ anywhere; modal amplitudes with tip deflections ~0.1 l; rates O(1) rad/s
    and tip rates ~0.3 l/s."""
    N, n = arm.dof, arm.n_links
    q = np.empty(N)
    qd = np.empty(N)
    q[:n] = rng.uniform(-math.pi, math.pi, n)
    qd[:n] = rng.normal(size=n)
    for i in range(n):
        idx = reference.index[i]
        if len(idx):
            scale = reference.spec.lengths[i] / np.abs(reference.tip_phi[i]) / len(idx)
            q[idx] = 0.1 * scale * rng.normal(size=len(idx))
            qd[idx] = 0.3 * scale * rng.normal(size=len(idx))
    return q, qd


def rel_err(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b))


ALL = list(CASES)


@pytest.fixture(params=[(name, stiff) for name in ALL for stiff in (False, True)],
                ids=[f"{name}-{'stiff' if stiff else 'linear'}" for name in ALL for stiff in (False, True)])
def case(request):
    """Each arm in the linear model and with geometric stiffening."""
    name, stiff = request.param
    arm, reference = random_arm(name, seed=ALL.index(name), stiffening=stiff)
    return name, arm, reference


# ---------------------------------------------------------------------------
# Mass matrix, h, G, energies against the quadrature reference (docs/theory.md §4)
# ---------------------------------------------------------------------------


def test_mass_matrix_matches_reference(case):
    _, arm, reference = case
    rng = np.random.default_rng(11)
    for _ in range(3):
        q, _ = random_state(arm, reference, rng)
        M = arm.mass_matrix(q)
        assert M.shape == (arm.dof, arm.dof)
        assert rel_err(M, reference.mass_matrix(q)) < 1e-9  # measured ~4e-15


def test_mass_matrix_is_symmetric_positive_definite(case):
    _, arm, reference = case
    rng = np.random.default_rng(12)
    for _ in range(3):
        q, _ = random_state(arm, reference, rng)
        M = arm.mass_matrix(q)
        assert np.max(np.abs(M - M.T)) <= 1e-14 * np.max(np.abs(M))
        assert np.min(np.linalg.eigvalsh(M)) > 0


def test_coriolis_centrifugal_matches_reference(case):
    _, arm, reference = case
    rng = np.random.default_rng(13)
    for _ in range(2):
        q, qd = random_state(arm, reference, rng)
        h = arm.coriolis_centrifugal(q, qd)
        # reference: 4th-order central differences of the complex-step M (~1e-12)
        assert rel_err(h, reference.coriolis_centrifugal(q, qd)) < 1e-8  # measured ~1e-12
        # quadratic in q̇, zero at rest
        np.testing.assert_allclose(arm.coriolis_centrifugal(q, 2.5 * qd), 6.25 * h, rtol=1e-12, atol=1e-13 * np.abs(h).max())
        assert np.all(arm.coriolis_centrifugal(q, 0 * qd) == 0)


def test_gravity_forces_match_reference(case):
    _, arm, reference = case
    rng = np.random.default_rng(14)
    for _ in range(3):
        q, _ = random_state(arm, reference, rng)
        assert rel_err(arm.gravity_forces(q), reference.gravity_forces(q)) < 1e-10  # measured ~1e-15


def test_stiffness_and_damping_matrices(case):
    name, _, _ = case
    links = CASES[name]
    n = len(links)
    zeta = [0.01 * (i + 1) for i in range(n)]
    b = [0.1 * (i + 1) for i in range(n)]
    arm, reference = build(links, [(0.3, 0.01)] * n, (0.2, 0.002), damping=zeta, friction=b,
                           stiffening=case[1].geometric_stiffening)
    K = arm.stiffness_matrix()
    Kref = reference.stiffness_matrix()  # ∫EI φ'' φ'' by quadrature
    assert np.max(np.abs(K - Kref)) <= 1e-11 * np.max(np.abs(Kref)) + 1e-300
    # K = diag(0_n, ω²) with ω from an independent FE solve of each link with its tip body
    D = arm.damping_matrix()
    assert np.all(K[:n] == 0) and np.all(K[:, :n] == 0)
    np.testing.assert_array_equal(np.diag(D)[:n], b)
    for i in range(n):
        idx = reference.index[i]
        if len(idx):
            modes = arm.modes(i)
            omega = ref.fe_beam_frequencies_extrapolated(
                links[i][0], links[i][1], links[i][2], modes.tip_mass, modes.tip_inertia, 100, len(idx)
            )
            np.testing.assert_allclose(np.diag(K)[idx], omega**2, rtol=1e-9)
            np.testing.assert_allclose(np.diag(D)[idx], 2 * zeta[i] * omega, rtol=1e-9)
    assert np.count_nonzero(D - np.diag(np.diag(D))) == 0
    assert np.count_nonzero(K - np.diag(np.diag(K))) == 0


def test_energy_matches_reference(case):
    _, arm, reference = case
    rng = np.random.default_rng(15)
    for _ in range(3):
        q, qd = random_state(arm, reference, rng)
        T, U = arm.energy(q, qd)
        T_ref = reference.kinetic_energy(q, qd)  # ½∫ρ|ṗ|² directly, not through M
        U_ref = reference.potential_energy(q)
        assert abs(T - T_ref) <= 1e-10 * T_ref
        scale = reference.elastic_energy(q) + abs(reference.gravity_energy(q)) + 1e-300
        assert abs(U - U_ref) <= 1e-10 * scale


def test_default_tip_bodies_follow_theory():
    # docs/theory.md §5: everything beyond joint i+1 in the straight arm.
    links = CASES["3link-2-1-2"]
    hubs = [(0.7, 0.011), (0.4, 0.006), (0.3, 0.004)]
    mp, jp = 0.25, 0.003
    arm, _ = build(links, hubs, (mp, jp))
    n = len(links)
    for i in range(n):
        if i == n - 1:
            ML, JL = mp, jp
        else:
            ML = hubs[i + 1][0] + sum(links[k][1] * links[k][0] for k in range(i + 1, n))
            ML += sum(hubs[k][0] for k in range(i + 2, n)) + mp
            JL = hubs[i + 1][1]
            s = 0.0  # distance of link k's joint from joint i+1
            for k in range(i + 1, n):
                l, rho = links[k][0], links[k][1]
                if k >= i + 2:
                    JL += hubs[k][0] * s**2 + hubs[k][1]
                JL += rho * ((s + l) ** 3 - s**3) / 3.0
                s += l
            JL += mp * s**2 + jp
        modes = arm.modes(i)
        assert modes.tip_mass == pytest.approx(ML, rel=1e-14), i
        assert modes.tip_inertia == pytest.approx(JL, rel=1e-14), i


@pytest.mark.parametrize("stiff", [False, True])
def test_hub_0_mass_does_not_move(stiff):
    links = CASES["2link-1-3"]
    a1, reference = build(links, [(0.0, 0.01), (0.3, 0.002)], (0.1, 0.001), (0.0, -9.81), stiffening=stiff)
    a2 = flexarm.Arm(a1.links, [flexarm.Hub(50.0, 0.01), flexarm.Hub(0.3, 0.002)], flexarm.Payload(0.1, 0.001), (0.0, -9.81),
                     geometric_stiffening=stiff)
    q, qd = random_state(a1, reference, np.random.default_rng(3))
    np.testing.assert_allclose(a2.mass_matrix(q), a1.mass_matrix(q), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(a2.gravity_forces(q), a1.gravity_forces(q), rtol=1e-14, atol=1e-14)


# ---------------------------------------------------------------------------
# Identities of the Lagrangian structure, on flexarm's own M and h
# ---------------------------------------------------------------------------


def _dM_along(arm, q, v, eps=1e-3):
    """Σ_b ∂M/∂q_b v_b by 4th-order central differences of arm.mass_matrix."""
    f = arm.mass_matrix
    return (-f(q + 2 * eps * v) + 8 * f(q + eps * v) - 8 * f(q - eps * v) + f(q - 2 * eps * v)) / (12 * eps)


def test_h_is_mdot_qd_minus_half_gradient_of_qd_m_qd(case):
    _, arm, reference = case
    rng = np.random.default_rng(16)
    q, qd = random_state(arm, reference, rng)
    Mdot = _dM_along(arm, q, qd)
    eps = reference.coordinate_steps()
    grad = np.empty(arm.dof)
    for k in range(arm.dof):
        e = np.zeros(arm.dof)
        e[k] = eps[k]
        f = lambda x: qd @ arm.mass_matrix(x) @ qd  # noqa: E731
        grad[k] = (-f(q + 2 * e) + 8 * f(q + e) - 8 * f(q - e) + f(q - 2 * e)) / (12 * eps[k])
    h = arm.coriolis_centrifugal(q, qd)
    assert rel_err(h, Mdot @ qd - 0.5 * grad) < 1e-8
    # power identity q̇ᵀ h = ½ q̇ᵀ Ṁ q̇, i.e. q̇ᵀ(Ṁ − 2C)q̇ = 0
    assert abs(qd @ h - 0.5 * qd @ Mdot @ qd) <= 1e-8 * np.abs(qd) @ np.abs(h)


def test_mdot_minus_2c_is_skew_symmetric(case):
    _, arm, reference = case
    rng = np.random.default_rng(17)
    q, qd = random_state(arm, reference, rng)
    Mdot = _dM_along(arm, q, qd)  # from flexarm's M
    C = reference.coriolis_matrix(q, qd)  # Christoffel symbols of the reference M
    S = Mdot - 2 * C
    assert np.max(np.abs(S + S.T)) <= 1e-8 * np.max(np.abs(S))
    np.testing.assert_allclose(C @ qd, arm.coriolis_centrifugal(q, qd), rtol=0, atol=1e-8 * np.abs(C @ qd).max())


# ---------------------------------------------------------------------------
# Forward and inverse dynamics
# ---------------------------------------------------------------------------


def test_inverse_dynamics_is_the_equation_of_motion_with_reference_terms(case):
    name, _, _ = case
    links = CASES[name]
    n = len(links)
    arm, reference = build(
        links, [(0.3, 0.01)] * n, (0.2, 0.002), (1.0, -9.81), damping=[0.02] * n, friction=[0.05 * (i + 1) for i in range(n)],
        stiffening=case[1].geometric_stiffening,
    )
    rng = np.random.default_rng(18)
    q, qd = random_state(arm, reference, rng)
    qdd = rng.normal(size=arm.dof)
    D = arm.damping_matrix()  # checked against FE frequencies in test_stiffness_and_damping_matrices
    expected = (
        reference.mass_matrix(q) @ qdd
        + reference.coriolis_centrifugal(q, qd)
        + reference.stiffness_matrix() @ q
        + D @ qd
        + reference.gravity_forces(q)
    )
    got = arm.inverse_dynamics(q, qd, qdd)
    assert np.max(np.abs(got - expected)) <= 1e-8 * np.max(np.abs(expected))


def test_forward_inverse_round_trip(case):
    _, arm, reference = case
    rng = np.random.default_rng(19)
    n = arm.n_links
    for _ in range(3):
        q, qd = random_state(arm, reference, rng)
        tau = rng.normal(size=n)
        qdd = arm.forward_dynamics(q, qd, tau)
        force = arm.inverse_dynamics(q, qd, qdd)
        scale = np.max(np.abs(arm.mass_matrix(q) @ qdd)) + np.max(np.abs(tau))
        np.testing.assert_allclose(force[:n], tau, rtol=0, atol=1e-11 * scale)
        np.testing.assert_allclose(force[n:], 0.0, rtol=0, atol=1e-11 * scale)
        # and forward dynamics solves the reference equation M q̈ = Bτ − h − Kq − G
        rhs = -reference.coriolis_centrifugal(q, qd) - reference.stiffness_matrix() @ q - reference.gravity_forces(q)
        rhs[:n] += tau
        qdd_ref = np.linalg.solve(reference.mass_matrix(q), rhs)
        assert rel_err(qdd, qdd_ref) < 1e-7


def test_mass_matrix_columns_are_inverse_dynamics_differences(case):
    _, arm, reference = case
    q, qd = random_state(arm, reference, np.random.default_rng(20))
    M = arm.mass_matrix(q)
    base = arm.inverse_dynamics(q, qd, np.zeros(arm.dof))
    for k in range(arm.dof):
        e = np.zeros(arm.dof)
        e[k] = 1.0
        np.testing.assert_allclose(arm.inverse_dynamics(q, qd, e) - base, M[:, k], rtol=0, atol=1e-11 * np.abs(M).max())


# ---------------------------------------------------------------------------
# Rigid limit: the textbook 2R arm (docs/theory.md §7)
# ---------------------------------------------------------------------------

RIGID = dict(m1=1.7, l1=0.8, m2=0.9, l2=0.6)


@pytest.mark.parametrize(
    "extras",
    [
        dict(),
        dict(gravity=(0.0, -9.81)),
        dict(gravity=(3.0, -9.81), payload_mass=0.4, payload_inertia=0.02),
        dict(gravity=(0.0, -9.81), hub0_inertia=0.05, hub1_mass=0.6, hub1_inertia=0.03, payload_mass=0.4),
    ],
)
def test_rigid_two_link_arm_is_the_textbook_arm(extras):
    m1, l1, m2, l2 = RIGID["m1"], RIGID["l1"], RIGID["m2"], RIGID["l2"]
    hubs = [flexarm.Hub(0.9, extras.get("hub0_inertia", 0.0)), flexarm.Hub(extras.get("hub1_mass", 0.0), extras.get("hub1_inertia", 0.0))]
    arm = flexarm.Arm(
        [flexarm.Link(l1, m1 / l1, 1.0, modes=0), flexarm.Link(l2, m2 / l2, 1.0, modes=0)],
        hubs,
        flexarm.Payload(extras.get("payload_mass", 0.0), extras.get("payload_inertia", 0.0)),
        extras.get("gravity", (0.0, 0.0)),
    )
    assert arm.dof == 2
    rng = np.random.default_rng(21)
    for _ in range(5):
        q = rng.uniform(-math.pi, math.pi, 2)
        qd = rng.normal(size=2) * 2
        qdd = rng.normal(size=2)
        M, h, G = ref.rigid_two_link(q, qd, m1, l1, m2, l2, **extras)
        np.testing.assert_allclose(arm.mass_matrix(q), M, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(arm.coriolis_centrifugal(q, qd), h, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(arm.gravity_forces(q), G, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd), M @ qdd + h + G, rtol=1e-12, atol=1e-12)


def test_rigid_two_link_tau2_of_theory():
    # docs/theory.md §7: τ_2 = m2(l2²/3 + l1 l2 cos θ2/2) θ̈1 + m2 l2² θ̈2/3 + m2 l1 l2 sin θ2 θ̇1²/2 (no gravity)
    m1, l1, m2, l2 = RIGID["m1"], RIGID["l1"], RIGID["m2"], RIGID["l2"]
    arm = flexarm.Arm([flexarm.Link(l1, m1 / l1, 1.0, modes=0), flexarm.Link(l2, m2 / l2, 1.0, modes=0)], [flexarm.Hub(), flexarm.Hub()])
    q, qd, qdd = np.array([0.3, 1.1]), np.array([0.7, 0.0]), np.array([0.4, -0.9])
    tau2 = m2 * (l2**2 / 3 + l1 * l2 * math.cos(q[1]) / 2) * qdd[0] + m2 * l2**2 * qdd[1] / 3
    tau2 += m2 * l1 * l2 * math.sin(q[1]) * qd[0] ** 2 / 2
    assert arm.inverse_dynamics(q, qd, qdd)[1] == pytest.approx(tau2, rel=1e-13)


def test_textbook_formulas_agree_with_the_quadrature_reference():
    # the two independent references agree (no flexarm involved)
    spec = ref.ArmSpec([0.8, 0.6], [1.7 / 0.8, 0.9 / 0.6], [1.0, 1.0], [0, 0], [0.9, 0.6], [0.05, 0.03], 0.4, 0.02, (3.0, -9.81), [None, None])
    r = ref.ArmReference(spec, 8)
    q, qd = np.array([0.4, -1.3]), np.array([1.2, -0.6])
    M, h, G = ref.rigid_two_link(q, qd, 1.7, 0.8, 0.9, 0.6, 0.05, 0.6, 0.03, 0.4, 0.02, (3.0, -9.81))
    np.testing.assert_allclose(r.mass_matrix(q), M, rtol=1e-14)
    np.testing.assert_allclose(r.coriolis_centrifugal(q, qd), h, rtol=1e-10)
    np.testing.assert_allclose(r.gravity_forces(q), G, rtol=1e-14)


# ---------------------------------------------------------------------------
# Kinematics (docs/theory.md §3)
# ---------------------------------------------------------------------------


def test_kinematics_match_reference(case):
    _, arm, reference = case
    rng = np.random.default_rng(22)
    n = arm.n_links
    for _ in range(3):
        q, _ = random_state(arm, reference, rng)
        kin = reference.kinematics(q)
        # the arm's extent (a strongly bent, shortening link can reach back past its joint)
        size = max(sum(reference.spec.lengths), np.abs(kin["r"]).max())
        np.testing.assert_allclose(arm.link_angles(q), kin["alpha"], rtol=0, atol=1e-14 * (1 + np.abs(q).sum()))
        np.testing.assert_allclose(arm.joint_positions(q), kin["r"], rtol=0, atol=1e-14 * size)
        np.testing.assert_allclose(arm.end_effector(q), kin["r"][n], rtol=0, atol=1e-14 * size)
        for i in range(n):
            l = reference.spec.lengths[i]
            x = np.linspace(0.0, l, 9)
            np.testing.assert_allclose(arm.point_position(q, i, x), reference.point_position(q, i, x), rtol=0, atol=1e-14 * size)
            p = arm.point_position(q, i, 0.37 * l)
            assert p.shape == (2,)
            np.testing.assert_allclose(p, reference.point_position(q, i, [0.37 * l])[0], rtol=0, atol=1e-14 * size)
            np.testing.assert_allclose(arm.tip_deflection(q, i), kin["w_tip"][i], rtol=0, atol=1e-15 * l)
            # the link's frame: p(0) = r_i, and the deflection seen in the frame
            a = kin["alpha"][i]
            local = np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]]) @ (arm.point_position(q, i, l) - kin["r"][i])
            # the tip sits at l in the linear model, shortened by ½ δᵀH(l)δ with stiffening
            d = q[reference.index[i]]
            shortening = 0.5 * d @ arm.modes(i).tip_shortening @ d if arm.geometric_stiffening and len(d) else 0.0
            assert local[0] == pytest.approx(l - shortening, abs=1e-13 * size)
            assert local[1] == pytest.approx(kin["w_tip"][i], abs=1e-13 * size)
            # point Jacobian against complex-step differentiation of the reference kinematics
            xj = 0.61 * l
            h = ref.COMPLEX_STEP
            Jref = np.array(
                [np.imag(reference_point(reference, q + 1j * h * e, i, xj)) / h for e in np.eye(arm.dof)]
            ).T
            np.testing.assert_allclose(arm.point_jacobian(q, i, xj), Jref, rtol=0, atol=1e-13 * np.abs(Jref).max())
            shape = arm.link_shape(q, i, 17)
            assert shape.shape == (17, 2)
            np.testing.assert_allclose(shape, reference.point_position(q, i, np.linspace(0, l, 17)), rtol=0, atol=1e-14 * size)


def reference_point(reference, q, link, x):
    """p_link(x) for complex q (complex-step), from ArmReference's kinematics."""
    kin = reference.kinematics(q)
    a = kin["alpha"][link]
    m = reference.spec.modes[link]
    w = q[reference.index[link]] @ np.asarray(reference.spec.shapes[link](np.array([x]), 0)).reshape(m) if m else 0.0
    if reference.spec.geometric_stiffening and m:
        xg, wg = np.polynomial.legendre.leggauss(64)
        d = q[reference.index[link]]
        H = reference._shortening(reference.spec.shapes[link], m, [x], xg, wg)[0]
        x = x - 0.5 * d @ H @ d  # docs/theory.md §8
    return kin["r"][link] + np.array([np.cos(a) * x - np.sin(a) * w, np.sin(a) * x + np.cos(a) * w])


def _path_derivatives(f, q, qd, qdd, t=1e-3):
    """Value, first and second time derivatives of f along q(t) = q + t q̇ + ½t² q̈
    (4th-order central differences)."""
    g = lambda s: np.asarray(f(q + s * qd + 0.5 * s * s * qdd))  # noqa: E731
    f0, p1, m1, p2, m2 = g(0.0), g(t), g(-t), g(2 * t), g(-2 * t)
    d1 = (-p2 + 8 * p1 - 8 * m1 + m2) / (12 * t)
    d2 = (-p2 + 16 * p1 - 30 * f0 + 16 * m1 - m2) / (12 * t * t)
    return f0, d1, d2


def test_point_and_center_of_mass_motion(case):
    _, arm, reference = case
    rng = np.random.default_rng(23)
    q, qd = random_state(arm, reference, rng)
    qdd = rng.normal(size=arm.dof)
    for i in range(arm.n_links):
        l = reference.spec.lengths[i]
        x = 0.73 * l
        pos, vel, acc = arm.point_motion(q, qd, qdd, i, x)
        p0, v0, a0 = _path_derivatives(lambda s: reference.point_position(s, i, [x])[0], q, qd, qdd)
        np.testing.assert_allclose(pos, p0, atol=1e-14 * max(l, np.abs(p0).max()), rtol=0)
        np.testing.assert_allclose(vel, v0, atol=1e-9 * np.abs(v0).max(), rtol=0)
        np.testing.assert_allclose(acc, a0, atol=1e-6 * np.abs(a0).max(), rtol=0)

        def com(s, i=i):
            p = reference.kinematics(s)["points"][i]
            return np.einsum("pd,p->d", p, reference.wq[i]) / l

        pos, vel, acc = arm.link_center_of_mass_motion(q, qd, qdd, i)
        c0, cv, ca = _path_derivatives(com, q, qd, qdd)
        np.testing.assert_allclose(pos, c0, atol=1e-13 * max(l, np.abs(c0).max()), rtol=0)
        np.testing.assert_allclose(vel, cv, atol=1e-9 * np.abs(cv).max(), rtol=0)
        np.testing.assert_allclose(acc, ca, atol=1e-6 * np.abs(ca).max(), rtol=0)


# ---------------------------------------------------------------------------
# Natural frequencies: convergence to the finite-element arm (docs/theory.md §5 end)
# ---------------------------------------------------------------------------

FE_ARMS = {
    "2link": ([(0.6, 1.1, 7.0), (0.5, 0.9, 4.0)], [(0.5, 0.01), (0.4, 0.006)], (0.2, 0.002)),
    "3link": ([(0.5, 1.2, 6.0), (0.4, 1.0, 5.0), (0.35, 0.8, 3.0)], [(0.5, 0.01), (0.3, 0.004), (0.2, 0.002)], (0.15, 0.001)),
}


@pytest.mark.parametrize("joints", ["locked", "free"])
@pytest.mark.parametrize("name", list(FE_ARMS))
def test_natural_frequencies_converge_to_finite_elements(name, joints):
    links, hubs, payload = FE_ARMS[name]
    fe = ref.fe_arm_frequencies(links, hubs, payload, joints, elements_per_link=40, count=2)
    errors = []
    for m in (2, 4, 6, 8):
        arm = flexarm.Arm(
            [flexarm.Link(l, r, e, modes=m) for l, r, e in links], [flexarm.Hub(*h) for h in hubs], flexarm.Payload(*payload)
        )
        f = arm.natural_frequencies(joints=joints)
        assert f.shape == (len(links) * m,)
        assert np.all(np.diff(f) >= 0)
        # Rayleigh–Ritz: assumed modes bound the exact frequencies from above
        assert np.all(f[:2] >= fe * (1 - 1e-7)), (m, f[:2], fe)
        errors.append(f[:2] / fe - 1)
    errors = np.array(errors)
    assert np.all(np.diff(errors, axis=0) < 0), errors  # each added mode helps
    assert np.all(errors[-1] < 1e-5), errors  # measured ≤ 2e-7 with 8 modes a link


def test_natural_frequencies_at_a_bent_configuration_are_those_of_m_and_k():
    arm, reference = random_arm("3link-2-1-2", seed=5, gravity=False)
    q, _ = random_state(arm, reference, np.random.default_rng(24))
    M, K = reference.mass_matrix(q), reference.stiffness_matrix()
    n = arm.n_links
    import scipy.linalg

    locked = np.sqrt(scipy.linalg.eigh(K[n:, n:], M[n:, n:], eigvals_only=True)) / (2 * math.pi)
    np.testing.assert_allclose(arm.natural_frequencies(q, joints="locked"), locked, rtol=1e-10)
    w2 = scipy.linalg.eigh(K, M, eigvals_only=True)
    assert np.all(np.abs(w2[:n]) < 1e-9 * w2[n])
    np.testing.assert_allclose(arm.natural_frequencies(q, joints="free"), np.sqrt(w2[n:]) / (2 * math.pi), rtol=1e-10)


def test_single_link_locked_frequencies_are_the_clamped_beam_frequencies():
    arm = flexarm.Arm([flexarm.Link(0.9, 1.4, 6.0, modes=4)], [flexarm.Hub(0.2, 0.01)], flexarm.Payload(0.3, 0.004))
    fe = ref.fe_beam_frequencies_extrapolated(0.9, 1.4, 6.0, 0.3, 0.004, elements=100, count=4) / (2 * math.pi)
    np.testing.assert_allclose(arm.natural_frequencies(joints="locked"), fe, rtol=1e-9)


# ---------------------------------------------------------------------------
# Linearisation (docs/theory.md §5 end)
# ---------------------------------------------------------------------------


# Accuracy of A's stiffness block: linear_analysis.cpp takes ∂(Mq̈0 + G)/∂q by
# central differences with a step of 1e-6 (its comment says ~1e-12; measured
# up to 8e-11 relative, the round-off eps/1e-6 of that step).
LIN_RTOL = 1e-9


def test_linearized_hanging_rigid_pendulum_frequency():
    m, l, mp, jp, jh = 1.3, 0.9, 0.4, 0.01, 0.02
    g = 9.81
    arm = flexarm.Arm([flexarm.Link(l, m / l, 1.0, modes=0)], [flexarm.Hub(0.5, jh)], flexarm.Payload(mp, jp), (0.0, -g))
    A, B = arm.linearize(q=[-math.pi / 2])
    assert A.shape == (2, 2) and B.shape == (2, 1)
    # compound pendulum: ω² = (m l/2 + m_p l) g / (m l²/3 + m_p l² + J_h + J_p)
    inertia = m * l**2 / 3 + mp * l**2 + jh + jp
    omega2 = (m * l / 2 + mp * l) * g / inertia
    # flexarm differentiates G by central differences (step 1e-6): measured 8e-11
    np.testing.assert_allclose(A, [[0.0, 1.0], [-omega2, 0.0]], rtol=LIN_RTOL, atol=1e-13)
    np.testing.assert_allclose(B, [[0.0], [1.0 / inertia]], rtol=1e-13, atol=1e-15)
    ev = np.linalg.eigvals(A)
    np.testing.assert_allclose(np.sort(np.abs(ev.imag)), [math.sqrt(omega2)] * 2, rtol=LIN_RTOL)


def test_linearized_hanging_rigid_double_pendulum():
    m1, l1, m2, l2, g = 1.1, 0.7, 0.8, 0.5, 9.81
    friction = (0.03, 0.02)
    arm = flexarm.Arm(
        [flexarm.Link(l1, m1 / l1, 1.0, modes=0), flexarm.Link(l2, m2 / l2, 1.0, modes=0)],
        [flexarm.Hub(0.0, 0.0, friction[0]), flexarm.Hub(0.3, 0.01, friction[1])],
        flexarm.Payload(0.2, 0.0),
        (0.0, -g),
    )
    q0 = np.array([-math.pi / 2, 0.0])
    A, B = arm.linearize(q=q0)
    M, _, _ = ref.rigid_two_link(q0, [0, 0], m1, l1, m2, l2, hub1_mass=0.3, hub1_inertia=0.01, payload_mass=0.2)
    # ∂G/∂q of the textbook G (Spong §7.4.1) at the hanging configuration, by hand:
    # G1 = g[(m1 l1/2 + (m2 + m_h + m_p) l1) cos q1 + (m2 l2/2 + m_p l2) cos(q1+q2)], G2 = g (m2 l2/2 + m_p l2) cos(q1+q2);
    # at q1 = −π/2, q2 = 0: ∂cos(q1)/∂q1 = −sin(q1) = 1.
    a = (m1 * l1 / 2 + (m2 + 0.3 + 0.2) * l1) * g
    b = (m2 * l2 / 2 + 0.2 * l2) * g
    Kg = np.array([[a + b, b], [b, b]])
    Minv = np.linalg.inv(M)
    expected = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ Kg, -Minv @ np.diag(friction)]])
    np.testing.assert_allclose(A, expected, rtol=LIN_RTOL, atol=LIN_RTOL * np.abs(expected).max())
    np.testing.assert_allclose(B, np.vstack([np.zeros((2, 2)), Minv]), rtol=1e-12, atol=1e-13)


def test_linearized_flexible_arm_matches_reference_at_equilibrium():
    links = [(0.6, 1.1, 7.0, 2), (0.5, 0.9, 4.0, 2)]
    arm, reference = build(
        links, [(0.3, 0.01), (0.2, 0.005)], (0.1, 0.001), (0.0, -9.81), damping=[0.02, 0.03], friction=[0.05, 0.04]
    )
    q0 = np.zeros(arm.dof)
    q0[0] = -math.pi / 2  # hanging straight down: G(q0) = 0, an equilibrium with τ = 0
    assert np.max(np.abs(reference.gravity_forces(q0))) < 1e-12
    A, B = arm.linearize(q=q0)
    N, n = arm.dof, arm.n_links
    M = reference.mass_matrix(q0)
    Kt = reference.stiffness_matrix() + reference.gravity_jacobian(q0)
    Minv = np.linalg.inv(M)
    D = arm.damping_matrix()
    expected = np.block([[np.zeros((N, N)), np.eye(N)], [-Minv @ Kt, -Minv @ D]])
    Bexp = np.vstack([np.zeros((N, n)), Minv[:, :n]])
    assert np.max(np.abs(A - expected)) <= 1e-8 * np.max(np.abs(expected))
    assert np.max(np.abs(B - Bexp)) <= 1e-10 * np.max(np.abs(Bexp))


def test_linearize_away_from_equilibrium_uses_the_holding_torque():
    # The upright rigid pendulum held at θ = π/4 by τ0 = G(θ0): linearisation about it.
    m, l, g = 1.0, 1.0, 9.81
    arm = flexarm.Arm([flexarm.Link(l, m / l, 1.0, modes=0)], [flexarm.Hub()], flexarm.Payload(), (0.0, -g))
    th = math.pi / 4
    tau0 = m * g * l / 2 * math.cos(th)
    A, B = arm.linearize(q=[th], tau=[tau0])
    I = m * l**2 / 3
    # G' = −m g l/2 sin θ, so A21 = +m g l/2 sin θ / I
    np.testing.assert_allclose(A, [[0, 1], [m * g * l / 2 * math.sin(th) / I, 0]], rtol=LIN_RTOL, atol=1e-12)


# ---------------------------------------------------------------------------
# Bad input
# ---------------------------------------------------------------------------


@pytest.fixture
def small_arm():
    return flexarm.Arm([flexarm.Link(1.0, 1.0, 1.0, modes=2)], [flexarm.Hub(0.1, 0.01)])


BAD_CALLS = [
    (lambda a: a.mass_matrix(np.zeros(2)), "q"),
    (lambda a: a.mass_matrix(np.zeros(4)), "q"),
    (lambda a: a.mass_matrix([0.0, math.nan, 0.0]), "q"),
    (lambda a: a.mass_matrix([0.0, math.inf, 0.0]), "q"),
    (lambda a: a.coriolis_centrifugal(np.zeros(3), [0.0, math.inf, 0.0]), "qd"),
    (lambda a: a.coriolis_centrifugal(np.zeros(3), np.zeros(2)), "qd"),
    (lambda a: a.gravity_forces(np.zeros(5)), "q"),
    (lambda a: a.forward_dynamics(np.zeros(3), np.zeros(3), np.zeros(2)), "tau"),
    (lambda a: a.forward_dynamics(np.zeros(3), np.zeros(3), [math.nan]), "tau"),
    (lambda a: a.inverse_dynamics(np.zeros(3), np.zeros(3), np.zeros(4)), "qdd"),
    (lambda a: a.energy(np.zeros(3), np.zeros(1)), "qd"),
    (lambda a: a.point_position(np.zeros(3), 1, 0.5), "link"),
    (lambda a: a.point_position(np.zeros(3), 0, 1.5), "x"),
    (lambda a: a.tip_deflection(np.zeros(3), -1), "link"),
    (lambda a: a.end_effector(np.zeros(2)), "q"),
    (lambda a: a.natural_frequencies(joints="rigid"), "joints"),
    (lambda a: a.natural_frequencies(q=np.zeros(2)), "q"),
    (lambda a: a.linearize(tau=[1.0, 2.0]), "tau"),
    (lambda a: a.linearize(q=[math.nan, 0.0, 0.0]), "q"),
    (lambda a: a.with_gravity((0.0, math.nan)), "gravity"),
]


@pytest.mark.parametrize("call, name", BAD_CALLS)
def test_bad_arguments_raise_value_error_naming_them(small_arm, call, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        call(small_arm)


@pytest.mark.parametrize(
    "make, name",
    [
        (lambda: flexarm.Arm([], []), "links"),
        (lambda: flexarm.Arm([flexarm.Link(1, 1, 1)], []), "hubs"),
        (lambda: flexarm.Arm([flexarm.Link(1, 1, 1)], [flexarm.Hub(), flexarm.Hub()]), "hubs"),
        (lambda: flexarm.Hub(mass=-1.0), "mass"),
        (lambda: flexarm.Hub(inertia=math.nan), "inertia"),
        (lambda: flexarm.Hub(friction=-0.1), "friction"),
        (lambda: flexarm.Payload(mass=-1.0), "mass"),
        (lambda: flexarm.Payload(inertia=-1.0), "inertia"),
        (lambda: flexarm.Arm([flexarm.Link(1, 1, 1)], [flexarm.Hub()], gravity=(0.0, 1.0, 2.0)), "gravity"),
        (lambda: flexarm.Arm([flexarm.Link(1, 1, 1)], [flexarm.Hub()], gravity=(0.0, math.inf)), "gravity"),
    ],
)
def test_bad_construction_raises_value_error_naming_the_argument(make, name):
    with pytest.raises(ValueError, match=name):
        make()


@pytest.mark.parametrize("name", ALL)
def test_stiffened_model_matches_reference_to_1e_10_at_large_deflections(name):
    """docs/theory.md §8: M, h, G and the inverse dynamics of the shortened
    kinematics against the independent reference, with modal amplitudes three
    times those of random_state (tip deflections up to a third of a link)."""
    arm, reference = random_arm(name, seed=ALL.index(name), stiffening=True)
    rng = np.random.default_rng(31)
    for _ in range(2):
        q, qd = random_state(arm, reference, rng)
        q[arm.n_links:] *= 3.0
        qdd = rng.normal(size=arm.dof)
        M_ref, h_ref, G_ref = reference.mass_matrix(q), reference.coriolis_centrifugal(q, qd), reference.gravity_forces(q)
        assert rel_err(arm.mass_matrix(q), M_ref) < 1e-10  # measured ≤ 7e-15
        assert rel_err(arm.coriolis_centrifugal(q, qd), h_ref) < 1e-10  # ≤ 4e-12 (the reference's differences)
        assert rel_err(arm.gravity_forces(q), G_ref) < 1e-10  # ≤ 4e-15
        expected = M_ref @ qdd + h_ref + reference.stiffness_matrix() @ q + arm.damping_matrix() @ qd + G_ref
        assert rel_err(arm.inverse_dynamics(q, qd, qdd), expected) < 1e-10  # ≤ 3e-14


class _LabelledArm(flexarm.Arm):
    """A user's subclass (module level, so pickle finds it)."""


def test_a_subclass_pickles_and_copies_as_itself_with_its_attributes():
    import copy
    import pickle

    arm = _LabelledArm.from_toml("deluca-siciliano-1991")
    arm.label = "run-42"
    for back in (pickle.loads(pickle.dumps(arm)), copy.copy(arm), copy.deepcopy(arm)):
        assert type(back) is _LabelledArm and back.label == "run-42"
        np.testing.assert_array_equal(back.mass_matrix(np.full(arm.dof, 0.1)), arm.mass_matrix(np.full(arm.dof, 0.1)))
