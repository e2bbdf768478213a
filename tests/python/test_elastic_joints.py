"""Elastic joints (docs/theory.md §21) against independent truth.

- one rigid link on an elastic joint: the two-inertia spring formula;
- one flexible link: the stiff-joint limits (today's rigid-joint arm, O(1/k)) and,
  at finite k with the motor held or free, a Hermite finite-element beam on a
  rotational root spring (reference.py §6), approached from above with modes;
- a rigid two-link arm against Spong's reduced equations written out here
  (with the textbook rigid 2R arm of reference.py), with gravity, and the
  complete rotor model against its kinetic energy derived by hand;
- energy conservation and the instantaneous power balance of §21;
- bad input naming the field.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexarm
import reference as ref

TWO_PI = 2.0 * math.pi


def _one_link(k, modes, J_m=2e-5, r=50.0, J_h=0.1, payload=(0.1, 0.0005), l=0.5, rho=0.2, EI=1.0, rotor="reduced",
              **joint):
    j = None if k is None else flexarm.ElasticJoint(stiffness=k, rotor_inertia=J_m, gear_ratio=r, rotor=rotor, **joint)
    return flexarm.Arm([flexarm.Link(l, rho, EI, modes=modes)], [flexarm.Hub(mass=0.3, inertia=J_h, joint=j)],
                       flexarm.Payload(*payload))


# ---------------------------------------------------------------------------
# One rigid link on an elastic joint: ω² = k (1/(r² J_m) + 1/J_l)
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("k, J_m, r, J_h, l, rho, m_p, J_p", [
    (5.3, 2e-5, 50.0, 0.1, 0.5, 0.2, 0.1, 0.0005),
    (1200.0, 3e-4, 1.0, 0.02, 0.9, 1.4, 0.3, 0.004),
    (0.7, 1e-6, 160.0, 0.0, 0.3, 0.05, 0.0, 0.0),
])
@pytest.mark.parametrize("rotor", ["reduced", "complete"])  # joint 0's carrier is the base: the same
def test_one_rigid_link_two_inertia_frequency(k, J_m, r, J_h, l, rho, m_p, J_p, rotor):
    arm = _one_link(k, 0, J_m, r, J_h, (m_p, J_p), l, rho, rotor=rotor)
    assert arm.dof == 2 and arm.n_elastic == 1 and arm.motor_index(0) == 1 and arm.input_index(0) == 1
    J_l = J_h + rho * l**3 / 3.0 + m_p * l**2 + J_p
    free = np.asarray(arm.natural_frequencies(joints="free"))
    locked = np.asarray(arm.natural_frequencies(joints="locked"))
    expected_free = math.sqrt(k * (1.0 / (r * r * J_m) + 1.0 / J_l)) / TWO_PI
    expected_locked = math.sqrt(k / J_l) / TWO_PI
    assert free.shape == (1,) and locked.shape == (1,)
    assert abs(free[0] / expected_free - 1.0) < 1e-9, (free, expected_free)
    assert abs(locked[0] / expected_locked - 1.0) < 1e-9, (locked, expected_locked)


# ---------------------------------------------------------------------------
# One flexible link: the stiff-joint limits
# ---------------------------------------------------------------------------

MODES = 4
J_M, GEAR, J_H = 2e-5, 50.0, 0.1  # J_m r² = 0.05 kg m²


def _stiff_errors(k, joints):
    """Relative errors of the lowest MODES frequencies of the elastic-joint link
    (stiffness k) against today's rigid-joint arm: motors free against hub
    inertia J_h + r² J_m, motors held against the joints-locked (clamped) arm."""
    rigid = _one_link(None, MODES, J_h=J_H + J_M * GEAR**2)
    expected = np.asarray(rigid.natural_frequencies(joints=joints))
    got = np.asarray(_one_link(k, MODES, J_M, GEAR, J_H).natural_frequencies(joints=joints))
    assert got.shape == (MODES + 1,)
    # the joint's own mode has gone above the link's: the lowest MODES are the link's
    return got[:MODES] / expected - 1.0


@pytest.mark.parametrize("joints", ["free", "locked"])
def test_stiff_joint_converges_to_the_rigid_joint_arm_as_one_over_k(joints):
    e6, e7 = _stiff_errors(1e6, joints), _stiff_errors(1e7, joints)
    # a softer joint lowers every frequency (Rayleigh: less stiffness, same inertia)
    assert np.all(e6 < 0.0) and np.all(e7 < 0.0), (e6, e7)
    # O(1/k): ten times the stiffness, a tenth of the error (measured ratios 9.99-10.10
    # motors free, 9.99-10.32 held; O(1/k²) would give 100)
    ratio = e6 / e7
    assert np.all((ratio > 9.5) & (ratio < 10.5)), ratio
    # within 1e-6 at k = 1e7 N m/rad (measured max |e| 4.3e-8 motors free, 3.8e-7 held;
    # k e = 0.25..0.42 N m/rad free, 2.2..3.8 held)
    assert np.max(np.abs(e7)) < 1e-6, e7


# ---------------------------------------------------------------------------
# One flexible link at finite k: a beam on a rotational root spring (FE)
# ---------------------------------------------------------------------------

SPRING_CASES = [5.3, 60.0]  # N m/rad: joint mode near the first link mode, and between modes


def _fe_root_spring(k, motor_free, count):
    return ref.fe_spring_root_beam_frequencies_extrapolated(
        0.5, 0.2, 1.0, k, root_inertia=J_H, tip_mass=0.1, tip_inertia=0.0005,
        motor_inertia=J_M * GEAR**2 if motor_free else None, elements=100, count=count) / TWO_PI


@pytest.mark.parametrize("k", SPRING_CASES)
@pytest.mark.parametrize("joints", ["locked", "free"])
def test_finite_k_link_frequencies_approach_the_root_spring_beam_from_above(k, joints):
    count = 3
    truth = _fe_root_spring(k, joints == "free", count)
    table = np.array([np.asarray(_one_link(k, m, J_M, GEAR, J_H).natural_frequencies(joints=joints))[:count]
                      for m in range(3, 11)])
    err = table / truth - 1.0
    # Ritz: every frequency above the truth, decreasing with every added mode
    assert np.all(err > -1e-9), err
    assert np.all(np.diff(table, axis=0) <= 1e-12 * table[1:]), table
    # closeness and rate (measured: 3 modes within 2.4e-7, 10 modes within 1.2e-11, which is the
    # FE reference's own accuracy; from 3 to 7 modes the error falls as about m^-8.4, ratios
    # 1170-1270): the clamped modes plus the rigid rotation θ x converge fast to the root-spring
    # beam, algebraically
    assert np.max(np.abs(err[0])) < 1e-6, err[0]
    assert np.max(np.abs(err[-1])) < 1e-10, err[-1]
    assert np.all(err[0] / np.abs(err[4]) > (7 / 3) ** 7), err[0] / err[4]


# ---------------------------------------------------------------------------
# Rigid two-link arm with two elastic joints: Spong's reduced model
# ---------------------------------------------------------------------------

L1, L2, RHO1, RHO2 = 0.5, 0.4, 0.2, 0.3
HUB0_J, HUB1_M, HUB1_J, PAY_M, PAY_J = 0.1, 1.0, 0.05, 0.1, 0.0005
JOINTS = [dict(stiffness=40.0, rotor_inertia=3e-5, gear_ratio=30.0),
          dict(stiffness=5.3, rotor_inertia=2e-5, gear_ratio=50.0)]


def _rigid_two_link_arm(gravity=(0.0, 0.0), rotor="reduced"):
    links = [flexarm.Link(L1, RHO1, 1.0, modes=0), flexarm.Link(L2, RHO2, 1.0, modes=0)]
    hubs = [flexarm.Hub(0.0, HUB0_J, joint=flexarm.ElasticJoint(**JOINTS[0], rotor=rotor)),
            flexarm.Hub(HUB1_M, HUB1_J, joint=flexarm.ElasticJoint(**JOINTS[1], rotor=rotor))]
    return flexarm.Arm(links, hubs, flexarm.Payload(PAY_M, PAY_J), gravity=gravity, geometry="linear")


def _spong(q, qd, gravity=(0.0, 0.0), rotor="reduced"):
    """Spong (1987), 'Modeling and control of elastic joint robots', the reduced
    model for q = (θ_0, θ_1, q_m0, q_m1):
        M_l(θ) θ̈ + c(θ, θ̇) + g(θ) = K (q_m − θ),   J_m r² q̈_m + K (q_m − θ) = τ,
    M_l, c, g of the textbook rigid 2R arm. rotor="complete": the rotor of joint 1
    rides on link 0 and spins at θ̇_0 + r q̇_m1, T_r = ½ J_m (θ̇_0 + r q̇_m1)², i.e.
    ½ J_m θ̇_0² + J_m r θ̇_0 q̇_m1 + ½ J_m r² q̇_m1² (joint 0's rotor on the base: no
    change); constant coefficients, so no velocity products.
    Returns (M (4, 4), h (4,), the rest f(q) (4,): gravity + spring)."""
    Ml, hl, Gl = ref.rigid_two_link(q[:2], qd[:2], RHO1 * L1, L1, RHO2 * L2, L2, hub0_inertia=HUB0_J,
                                    hub1_mass=HUB1_M, hub1_inertia=HUB1_J, payload_mass=PAY_M,
                                    payload_inertia=PAY_J, gravity=gravity)
    M = np.zeros((4, 4))
    M[:2, :2] = Ml
    for i, j in enumerate(JOINTS):
        M[2 + i, 2 + i] = j["rotor_inertia"] * j["gear_ratio"] ** 2
    if rotor == "complete":
        Jm, r = JOINTS[1]["rotor_inertia"], JOINTS[1]["gear_ratio"]
        M[0, 0] += Jm
        M[0, 3] += Jm * r
        M[3, 0] += Jm * r
    h = np.concatenate([hl, np.zeros(2)])
    twist = np.array([JOINTS[i]["stiffness"] * (q[2 + i] - q[i]) for i in range(2)])
    f = np.concatenate([Gl - twist, twist])
    return M, h, f


def _spong_forward(q, qd, tau, **kw):
    M, h, f = _spong(q, qd, **kw)
    return np.linalg.solve(M, np.concatenate([np.zeros(2), tau]) - h - f)


def test_complete_rotor_inverse_dynamics_as_the_first_call_of_a_new_arm():
    # The rotor's coupling to its carrier used to be read from twists that only the
    # mass matrix's pass fills: a new arm's (or workspace's) first inverse dynamics left it out.
    rng = np.random.default_rng(5)
    q = rng.uniform(-2.0, 2.0, 4)
    qd, qdd = rng.uniform(-3.0, 3.0, 4), rng.uniform(-3.0, 3.0, 4)
    M, h, f = _spong(q, qd, rotor="complete")
    arm = _rigid_two_link_arm((0.0, 0.0), "complete")
    got = np.asarray(arm.inverse_dynamics(q, qd, qdd))
    np.testing.assert_allclose(got, M @ qdd + h + f, rtol=0, atol=1e-12 * np.abs(M @ qdd).max())


@pytest.mark.parametrize("tangent", ["exact", "modified"])
def test_complete_rotor_generalized_alpha_converges_with_either_tangent(tangent):
    # A flexible carrier (two modes on link 0) under joint 1's complete rotor: the exact
    # tangent's Newton iterations stalled at every step while the residual missed the coupling.
    joint = flexarm.ElasticJoint(stiffness=3.0, rotor_inertia=1e-4, gear_ratio=20.0, rotor="complete")
    arm = flexarm.Arm([flexarm.Link(0.5, 0.2, 1.0, modes=2), flexarm.Link(0.5, 0.2, 1.0, modes=0)],
                      [flexarm.Hub(0.0, 0.1), flexarm.Hub(1.0, 0.1, joint=joint)], flexarm.Payload(0.1, 0.0005))
    ref = flexarm.simulate(arm, [0.1, 0.02], 0.1, 1e-5, method="rk4")
    tr = flexarm.simulate(arm, [0.1, 0.02], 0.1, 1e-4, method="generalized_alpha", tangent=tangent, rho_inf=1.0)
    scale = np.max(np.abs(ref.q), axis=0)
    assert np.max(np.abs(tr.q[-1] - ref.q[-1]) / scale) < 1e-4


@pytest.mark.parametrize("gravity", [(0.0, 0.0), (0.0, -9.81), (3.0, -7.0)])
@pytest.mark.parametrize("rotor", ["reduced", "complete"])
def test_rigid_two_link_against_spong_reduced_equations(gravity, rotor):
    arm = _rigid_two_link_arm(gravity, rotor)
    assert arm.dof == 4 and [arm.motor_index(i) for i in range(2)] == [2, 3]
    assert [arm.input_index(i) for i in range(2)] == [2, 3]
    rng = np.random.default_rng(23)
    for _ in range(6):
        q = rng.uniform(-2.0, 2.0, 4)
        q[2:] = q[:2] + rng.uniform(-0.3, 0.3, 2)  # twisted springs
        qd = rng.uniform(-3.0, 3.0, 4)
        tau = rng.uniform(-1.0, 1.0, 2)
        M, h, f = _spong(q, qd, gravity, rotor)
        Mf = np.asarray(arm.mass_matrix(q))
        np.testing.assert_allclose(Mf, M, rtol=0, atol=1e-12 * np.abs(M).max())
        hf = np.asarray(arm.coriolis_centrifugal(q, qd))
        np.testing.assert_allclose(hf, h, rtol=0, atol=1e-12 * max(1.0, np.abs(h).max()))
        np.testing.assert_allclose(np.asarray(arm.gravity_forces(q))[:2], f[:2] + f[2:], rtol=0,
                                   atol=1e-12 * max(1.0, np.abs(f).max()))
        qdd = _spong_forward(q, qd, tau, gravity=gravity, rotor=rotor)
        got = np.asarray(arm.forward_dynamics(q, qd, tau))
        assert np.max(np.abs(got - qdd)) <= 1e-10 * np.abs(qdd).max(), (got, qdd)
        # and inverse dynamics returns B τ for that acceleration
        Btau = np.concatenate([np.zeros(2), tau])
        np.testing.assert_allclose(np.asarray(arm.inverse_dynamics(q, qd, qdd)), Btau, rtol=0,
                                   atol=1e-11 * max(1.0, np.abs(M @ qdd).max()))


# ---------------------------------------------------------------------------
# Energy and power (docs/theory.md §21)
# ---------------------------------------------------------------------------

FLEX_JOINTS = [dict(stiffness=30.0, rotor_inertia=3e-5, gear_ratio=30.0),
               dict(stiffness=5.3, rotor_inertia=2e-5, gear_ratio=50.0)]


def _flex_arm(elastic=(True, True), damped=False, gravity=(0.0, 0.0), rotor="reduced", geometry="stiffened"):
    """Two flexible links (two modes each), elastic joints where `elastic` says."""
    zeta = 0.03 if damped else 0.0
    links = [flexarm.Link(0.5, 0.2, 1.0, modes=2, damping_ratio=zeta) for _ in range(2)]
    hubs = []
    for i, (mass, inertia) in enumerate([(0.0, 0.1), (1.0, 0.1)]):
        joint = None
        if elastic[i]:
            extra = dict(damping=0.02 * (i + 1), motor_friction=0.01 * (i + 2)) if damped else {}
            joint = flexarm.ElasticJoint(**FLEX_JOINTS[i], **extra, rotor=rotor)
        hubs.append(flexarm.Hub(mass, inertia, friction=0.015 * (i + 1) if damped else 0.0, joint=joint))
    return flexarm.Arm(links, hubs, flexarm.Payload(0.1, 0.0005), gravity=gravity, geometry=geometry)


def _dissipation_matrix(arm):
    """D of q̇ᵀ D q̇ from the parameters: hub friction b θ̇², modal 2 ζ ω δ̇² (ω from
    the frequency equation of reference.py with the link's default tip body), joint
    dampers d (q̇_m − θ̇)², motor friction b_m q̇_m²."""
    D = np.zeros((arm.dof, arm.dof))
    for i, (link, hub) in enumerate(zip(arm.links, arm.hubs)):
        D[i, i] += hub.friction
        m = link.modes
        if m:
            M_L, J_L = arm.default_tip_body(i)
            lam = ref.frequency_roots_scan(m, M_L / (link.mass_per_length * link.length),
                                           J_L / (link.mass_per_length * link.length**3))
            omega = lam**2 * math.sqrt(link.flexural_rigidity / (link.mass_per_length * link.length**4))
            zeta = np.broadcast_to(np.asarray(link.damping_ratio, float), (m,))
            idx = np.arange(arm.mode_index(i), arm.mode_index(i) + m)
            D[idx, idx] += 2.0 * zeta * omega
        if hub.joint is not None:
            c = arm.motor_index(i)
            d = hub.joint.damping
            D[np.ix_([i, c], [i, c])] += d * np.array([[1.0, -1.0], [-1.0, 1.0]])
            D[c, c] += hub.joint.motor_friction
    return D


def _dissipation(arm, qd, D=None):
    D = _dissipation_matrix(arm) if D is None else D
    return float(qd @ D @ qd)


def _input_power(arm, qd, tau):
    """Σ_elastic q̇_m τ + Σ_rigid θ̇ τ."""
    return sum(tau[i] * (qd[arm.motor_index(i)] if arm.hubs[i].joint is not None else qd[i])
               for i in range(arm.n_links))


@pytest.mark.parametrize("elastic", [(True, True), (True, False), (False, True)])
@pytest.mark.parametrize("gravity", [(0.0, 0.0), (0.0, -9.81)])
@pytest.mark.parametrize("rotor, geometry", [("reduced", "stiffened"), ("complete", "stiffened"),
                                             ("reduced", "exact"), ("complete", "exact")])
def test_instantaneous_power_balance_with_inputs_damping_and_motor_friction(elastic, gravity, rotor, geometry):
    arm = _flex_arm(elastic, damped=True, gravity=gravity, rotor=rotor, geometry=geometry)
    assert arm.dof == 6 + sum(elastic)
    rng = np.random.default_rng(7)
    for _ in range(4):
        q = np.concatenate([rng.uniform(-1.0, 1.0, 2), rng.uniform(-0.02, 0.02, 4), np.zeros(arm.n_elastic)])
        for i in arm.elastic_joints:
            q[arm.motor_index(i)] = q[i] + rng.uniform(-0.2, 0.2)
        qd = rng.uniform(-2.0, 2.0, arm.dof)
        qd[2:6] *= 0.05
        tau = rng.uniform(-0.5, 0.5, 2)
        qdd = np.asarray(arm.forward_dynamics(q, qd, tau))
        # d(T+U)/dt along the motion: fourth-order central difference of arm.energy
        # along (q̇, q̈) (measured agreement 1e-12 absolute at this step)
        s = 1e-4

        def energy(a):
            return sum(arm.energy(q + a * qd, qd + a * qdd))

        rate = (-energy(2 * s) + 8 * energy(s) - 8 * energy(-s) + energy(-2 * s)) / (12 * s)
        power = _input_power(arm, qd, tau) - _dissipation(arm, qd)
        T, U = arm.energy(q, qd)
        scale = abs(power) + _dissipation(arm, qd) + abs(T) + abs(U)
        assert abs(rate - power) <= 1e-9 * scale, (rate, power, scale)
        assert abs(power) > 1e-3 * scale  # not vacuous


def test_energy_is_conserved_without_input_or_damping():
    """Flexible links and both joints elastic, stiffened geometry: RK4's drift
    shrinks at least at fourth order (measured 4.0e-9 at dt = 2e-4, 1.3e-10 at 1e-4:
    ratio 2^5.0)."""
    arm = _flex_arm((True, True))
    q0 = np.array([0.0, 0.4, 0.002, -0.0003, 0.003, 0.0002, 0.1, 0.35])
    qd0 = np.array([1.0, 0.0, 0, 0, 0, 0, 1.5, -0.5])
    T0, U0 = arm.energy(q0, qd0)
    assert U0 > 0.1 * T0  # the springs are loaded

    def drift(dt):
        tr = flexarm.simulate(arm, [0.0, 0.0], t_end=1.0, dt=dt, q0=q0, qd0=qd0, method="rk4")
        e = tr.total_energy
        return np.abs(e - e[0]).max() / e[0]

    d1, d2 = drift(2e-4), drift(1e-4)
    assert d2 < 1e-9, d2
    assert np.log2(d1 / d2) > 3.7, (d1, d2)


def test_recorded_energy_change_equals_the_work_of_the_inputs():
    from scipy import integrate

    arm = _flex_arm((True, False), damped=True)
    torques = [flexarm.JointPD(2.0, 0.1, 0.5, feedforward=flexarm.Sine(0.2, 1.5)), flexarm.Sine(0.1, 4.0, 0.3, 0.02)]
    tr = flexarm.simulate(arm, torques, t_end=1.0, dt=1e-4)
    D = _dissipation_matrix(arm)
    power = np.array([_input_power(arm, qd, tau) - _dissipation(arm, qd, D) for qd, tau in zip(tr.qd, tr.tau)])
    work = integrate.cumulative_simpson(power, x=tr.t, initial=0.0)
    change = tr.total_energy - tr.total_energy[0]
    assert np.abs(change).max() > 1e-2
    np.testing.assert_allclose(change, work, rtol=0, atol=1e-8)
    # the joint PD measured the motor angle: its torque is kp (0.5 − q_m) − kd q̇_m + feed-forward
    m = arm.motor_index(0)
    expected = 2.0 * (0.5 - tr.q[:, m]) - 0.1 * tr.qd[:, m] + 0.2 * np.sin(2 * np.pi * 1.5 * tr.t)
    np.testing.assert_allclose(tr.tau[:, 0], expected, rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------
# Bad input: clear errors naming the joint's field
# ---------------------------------------------------------------------------

GOOD_JOINT = dict(stiffness=5.3, rotor_inertia=2e-5, gear_ratio=50.0)


@pytest.mark.parametrize("field, value", [
    ("stiffness", 0.0), ("stiffness", -1.0), ("stiffness", math.inf),
    ("rotor_inertia", 0.0), ("rotor_inertia", -1e-5),
    ("gear_ratio", 0.0), ("gear_ratio", -50.0),
    ("damping", -0.1), ("motor_friction", -0.1),
])
def test_bad_joint_parameters_name_the_field(field, value):
    with pytest.raises(ValueError, match=rf"joint\.{field}") as err:
        flexarm.ElasticJoint(**{**GOOD_JOINT, field: value})
    text = str(err.value)
    assert float(text.split(" = ")[1].split(" ")[0]) == value, text  # the offending value
    assert "is invalid: expected" in text, text  # and what is expected


def test_bad_rotor_model_names_the_choices():
    with pytest.raises(ValueError, match=r"joint\.rotor.*'reduced'.*'complete'"):
        flexarm.ElasticJoint(**GOOD_JOINT, rotor="full")


def _exact_complete_pair(J_m=2e-4, r=20.0):
    """The exact level, joint 1 elastic on a flexible carrier (three modes on link 0):
    the complete and the reduced rotor model of the same arm."""
    def arm(rotor):
        joint = flexarm.ElasticJoint(stiffness=3.0, rotor_inertia=J_m, gear_ratio=r, rotor=rotor)
        links = [flexarm.Link(0.5, 0.2, 1.0, modes=3), flexarm.Link(0.4, 0.3, 1.0, modes=2)]
        return flexarm.Arm(links, [flexarm.Hub(0.0, 0.1), flexarm.Hub(1.0, 0.1, joint=joint)],
                           flexarm.Payload(0.1, 0.0005), geometry="exact")
    return arm("complete"), arm("reduced")


def test_complete_rotor_at_the_exact_level_against_its_kinetic_energy():
    # T_r = ½ J_m (ω_c + r q̇_m)², ω_c = ψ̇_c with ψ_c(q) the carrier's angle (link 0's tip frame),
    # at the exact level θ_0 + asin w'(l), not linear in δ. With a = ∇ψ_c and H its Hessian,
    # taken here by finite differences of the position kinematics (link_angles) alone:
    #   M_complete − M_reduced = J_m (a aᵀ + r (a e_mᵀ + e_m aᵀ)),
    #   ID_complete − ID_reduced = J_m ṡ (a + r e_m) − J_m r² q̈_m e_m,  ṡ = aᵀq̈ + q̇ᵀHq̇ + r q̈_m
    # (the terms J_m s ȧ and J_m s H q̇ of the Lagrange equations cancel).
    J_m, r = 2e-4, 20.0
    complete, reduced = _exact_complete_pair(J_m, r)
    N, m = complete.dof, complete.motor_index(1)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = np.concatenate([rng.uniform(-1, 1, 2), [0.08, -0.01, 0.002], rng.uniform(-0.02, 0.02, 2), [0.0]])
        q[m] = q[1] + 0.1
        qd = rng.uniform(-2, 2, N)
        qd[2:5] *= 3.0  # fast carrier modes: the velocity products of asin matter
        qdd = rng.uniform(-5, 5, N)

        def psi(x):
            return complete.link_angles(x)[1] - x[1]

        h = 1e-5
        E = np.eye(N)
        a = np.array([(psi(q + h * E[k]) - psi(q - h * E[k])) / (2 * h) for k in range(N)])
        g = 1e-4
        H = np.array([[(psi(q + g * (E[j] + E[k])) - psi(q + g * (E[j] - E[k])) - psi(q - g * (E[j] - E[k]))
                        + psi(q - g * (E[j] + E[k]))) / (4 * g * g) for k in range(N)] for j in range(N)])
        assert abs(a[2]) > 1.0 and abs(H[2, 2]) > 0.05  # the slope's asin is not linear here
        e_m = E[m]
        dM = np.asarray(complete.mass_matrix(q)) - np.asarray(reduced.mass_matrix(q))
        expected = J_m * (np.outer(a, a) + r * (np.outer(a, e_m) + np.outer(e_m, a)))
        np.testing.assert_allclose(dM, expected, atol=1e-8 * np.max(np.abs(expected)))
        s_dot = a @ qdd + qd @ H @ qd + r * qdd[m]
        d_id = np.asarray(complete.inverse_dynamics(q, qd, qdd)) - np.asarray(reduced.inverse_dynamics(q, qd, qdd))
        expected_id = J_m * s_dot * (a + r * e_m) - J_m * r * r * qdd[m] * e_m
        np.testing.assert_allclose(d_id, expected_id, atol=2e-6 * np.max(np.abs(expected_id)))
        # the velocity products alone (q̈ = 0): what the constant twists of the lower levels lack
        d_h = np.asarray(complete.inverse_dynamics(q, qd, 0 * qdd)) - np.asarray(reduced.inverse_dynamics(q, qd, 0 * qdd))
        expected_h = J_m * (qd @ H @ qd) * (a + r * e_m)
        np.testing.assert_allclose(d_h, expected_h, atol=2e-6 * np.max(np.abs(expected_h)))
        assert np.max(np.abs(expected_h)) > 1e-3 * np.max(np.abs(expected_id))  # not vacuous
        # identification's regressor (docs/theory.md §17) holds the same equations: Y π = ID, t·π = T
        Y, _ = complete.regressor(q, qd, qdd)
        pi = np.asarray(complete.parameters())
        full = np.asarray(complete.inverse_dynamics(q, qd, qdd))
        np.testing.assert_allclose(Y @ pi, full, atol=1e-12 * np.max(np.abs(full)))
        t, _ = complete.energy_regressor(q, qd)
        assert abs(t @ pi - complete.energy(q, qd)[0]) <= 1e-12 * abs(complete.energy(q, qd)[0])


def _model_dict(joint1):
    return {"links": [{"length": 0.5, "mass_per_length": 0.2, "flexural_rigidity": 1.0, "modes": 2}] * 2,
            "hubs": [{"inertia": 0.1}, {"mass": 1.0, "inertia": 0.1, "joint": joint1}]}


@pytest.mark.parametrize("field, value, expected", [
    ("stiffness", 0.0, "positive"), ("stiffness", -5.0, "positive"),
    ("rotor_inertia", 0.0, "positive"), ("rotor_inertia", -2e-5, "positive"),
    ("gear_ratio", 0.0, "positive"), ("gear_ratio", -1.0, "positive"),
    ("damping", -0.1, ">= 0"), ("stiffness", "stiff", "positive"),
])
def test_model_file_bad_joint_names_the_hub(field, value, expected):
    with pytest.raises(flexarm.ModelFileError) as err:
        flexarm.Arm.from_dict(_model_dict({**GOOD_JOINT, field: value}))
    assert err.value.key == f"hubs[1].joint.{field}", str(err.value)
    assert expected in str(err.value)


def test_model_file_joint_missing_fields_and_unknown_keys():
    with pytest.raises(flexarm.ModelFileError, match=r"hubs\[1\]\.joint\.stiffness: missing"):
        flexarm.Arm.from_dict(_model_dict({"rotor_inertia": 2e-5}))
    with pytest.raises(flexarm.ModelFileError, match=r"hubs\[1\]\.joint\.spring: unknown key"):
        flexarm.Arm.from_dict(_model_dict({**GOOD_JOINT, "spring": 1.0}))
    with pytest.raises(flexarm.ModelFileError, match=r"hubs\[1\]\.joint\.rotor"):
        flexarm.Arm.from_dict(_model_dict({**GOOD_JOINT, "rotor": "full"}))
    with pytest.raises(flexarm.ModelFileError, match=r"hubs\[1\]\.joint: got"):
        flexarm.Arm.from_dict(_model_dict(5.3))


def test_model_file_elastic_parameters_for_a_joint_that_does_not_exist():
    # the arm has two joints; a third hub with a joint table is refused, naming the hubs
    d = _model_dict(GOOD_JOINT)
    d["hubs"].append({"joint": GOOD_JOINT})
    with pytest.raises(flexarm.ModelFileError, match=r"hubs: got 3 hubs for 2 links"):
        flexarm.Arm.from_dict(d)


def test_model_file_joint_round_trip(tmp_path):
    arm = flexarm.Arm.from_dict(_model_dict({**GOOD_JOINT, "damping": 0.01, "motor_friction": 0.002}))
    assert arm.elastic_joints == [1] and arm.motor_index(1) == 6 and arm.motor_index(0) == -1
    j = arm.hubs[1].joint
    assert (j.stiffness, j.rotor_inertia, j.gear_ratio, j.damping, j.motor_friction, j.rotor) == (
        5.3, 2e-5, 50.0, 0.01, 0.002, "reduced")
    path = tmp_path / "arm.toml"
    arm.to_toml(path)
    back = flexarm.Arm.from_toml(path)
    assert back.hubs[1].joint.stiffness == 5.3 and back.hubs[0].joint is None
    np.testing.assert_array_equal(back.natural_frequencies(joints="free"), arm.natural_frequencies(joints="free"))
