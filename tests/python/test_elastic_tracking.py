"""flexarm.track through elastic joints (docs/theory.md §21.7): motor angles and torques."""

import numpy as np
import pytest

import flexarm

RHO, L, EI = 0.2, 0.5, 1.0
JH, MH2, MP, JP = 0.1, 1.0, 0.1, 0.0005


def elastic_arm(modes=2, stiffness=(4.0, 2.0), damping=(0.0, 0.0), friction=(0.0, 0.0), rotor="reduced"):
    """The De Luca–Siciliano arm with both joints elastic (J_m r² = 0.05 and 0.02 kg m²)."""
    links = [flexarm.Link(L, RHO, EI, modes), flexarm.Link(L, RHO, EI, modes)]
    joints = [flexarm.ElasticJoint(stiffness=k, rotor_inertia=R / 4.0, gear_ratio=2.0, damping=d, motor_friction=b,
                                   rotor=rotor)
              for k, R, d, b in zip(stiffness, (0.05, 0.02), damping, friction)]
    hubs = [flexarm.Hub(mass=0.0, inertia=JH, joint=joints[0]), flexarm.Hub(mass=MH2, inertia=JH, joint=joints[1])]
    return flexarm.Arm(links, hubs, flexarm.Payload(MP, JP))


def nonic(t, start, delta, T):
    """θ, θ̇, θ̈ of the degree-9 rest-to-rest profile, written out (s = t/T)."""
    p = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
    s = np.clip(t / T, 0.0, 1.0)
    return [(start if k == 0 else 0.0) + delta * p.deriv(k)(s) / T**k for k in range(3)]


def spong_link_torques(t, start, delta, T):
    """Rigid two-link inverse dynamics (uniform rods, hub 2 and payload), written out: τ_link(t) (len(t), 2)."""
    th, thd, thdd = (np.array([nonic(tk, start, delta, T)[k] for tk in np.atleast_1d(t)]) for k in range(3))
    m2 = RHO * L
    a = JH + RHO * L**3 / 3 + (MH2 + m2 + MP) * L**2
    b = JH + RHO * L**3 / 3 + MP * L**2 + JP
    c = (m2 * L / 2 + MP * L) * L
    c2, s2 = np.cos(th[:, 1]), np.sin(th[:, 1])
    M11, M12, M22 = a + b + 2 * c * c2, b + c * c2, b
    t1 = M11 * thdd[:, 0] + M12 * thdd[:, 1] - c * s2 * (2 * thd[:, 0] * thd[:, 1] + thd[:, 1] ** 2)
    t2 = M12 * thdd[:, 0] + M22 * thdd[:, 1] + c * s2 * thd[:, 0] ** 2
    return np.column_stack([t1, t2])


def time_derivatives(f, t, h=2e-3):
    """f′, f″ by central differences with one Richardson step (error ~h⁴ f⁽⁶⁾), an independent second method."""
    def d(hh):
        fp, fm, f0 = f(t + hh), f(t - hh), f(t)
        return (fp - fm) / (2 * hh), (fp - 2 * f0 + fm) / hh**2
    (a1, a2), (b1, b2) = d(h), d(h / 2)
    return (4 * b1 - a1) / 3, (4 * b2 - a2) / 3


START, DELTA, T = np.array([0.2, -0.3]), np.array([1.0, 0.8]), 2.0


def test_nonic_profile_is_the_degree_nine_polynomial_and_c4():
    traj = flexarm.JointTrajectory.rest_to_rest(START, START + DELTA, T, profile="nonic")
    assert traj.continuity == 4 and traj.interpolation == "nonic"
    assert flexarm.JointTrajectory.rest_to_rest(START, START, T).continuity == 2
    t = np.linspace(0, T, 41)
    got = traj.evaluate(t)
    for k in range(3):
        np.testing.assert_allclose(got[k], np.array([nonic(tk, START, DELTA, T)[k] for tk in t]), atol=1e-12)
    # Via points with velocities and accelerations: jerk and snap vanish on both sides of a knot.
    knots = flexarm.JointTrajectory([0.0, 1.0, 2.5], [[0.0], [1.0], [0.5]], [[0.0], [0.7], [0.0]],
                                    [[0.0], [-2.0], [0.0]], "nonic")
    # θ̈(1 ± h) − θ̈(1) = θ⃛ h + θ⁗ h²/2 + θ⁽⁵⁾ h³/6: cubic in h (ratio 8 on doubling h) only if
    # jerk and snap vanish at the knot, from both sides.
    for side in (-1, 1):
        _, _, acc = knots.evaluate(1.0 + side * np.array([1e-3, 2e-3]))
        ratio = (acc[1, 0] + 2.0) / (acc[0, 0] + 2.0)
        assert abs(ratio - 8.0) < 0.05


@pytest.mark.parametrize("friction", [0.0, 0.03])
def test_rigid_links_equal_spong_closed_form(friction):
    arm = elastic_arm(modes=0, friction=(friction, friction))
    traj = flexarm.JointTrajectory.rest_to_rest(START, START + DELTA, T, profile="nonic")
    res = flexarm.track(arm, traj, 2e-3, record_every=5)
    k = np.array([4.0, 2.0])
    R = np.array([0.05, 0.02])
    tau_l = spong_link_torques(res.t, START, DELTA, T)
    np.testing.assert_allclose(res.link_torques, tau_l, atol=1e-12)
    f = lambda tt: spong_link_torques(np.clip(tt, 0, T), START, DELTA, T)
    inner = (res.t > 0.01) & (res.t < T - 0.01)  # the Richardson stencil stays inside the move
    d1, d2 = time_derivatives(f, res.t[inner])
    _, thd, thdd = traj.evaluate(res.t[inner])
    # Spong's reduced model: q_m = θ + τ_l/k, τ_m = J_m r² (θ̈ + τ̈_l/k) + b_m (θ̇ + τ̇_l/k) + τ_l.
    spong = R * (thdd + d2 / k) + friction * (thd + d1 / k) + tau_l[inner]
    scale = np.max(np.abs(spong))
    assert np.max(np.abs(res.tau[inner] - spong)) < 1e-7 * scale
    np.testing.assert_allclose(res.motor_angles[inner], res.theta[inner] + tau_l[inner] / k, atol=1e-12)
    assert res.motor_joints == (0, 1) and res.q.shape[1] == 4
    assert 0 < res.motor_torque_error < 1e-6 * scale
    # At the ends (at rest, one-sided stencils) the motor torque is the link torque plus R θ̈ = 0.
    np.testing.assert_allclose(res.tau[[0, -1]], 0.0, atol=1e-8 * scale)


def test_elastic_result_files_and_tables(tmp_path):
    arm = elastic_arm(modes=1)
    traj = flexarm.JointTrajectory.rest_to_rest(START, START + DELTA, T, profile="nonic")
    res = flexarm.track(arm, traj, 1e-3, record_every=10)
    res.to_npz(tmp_path / "r.npz")
    back = flexarm.TrackingResult.from_npz(tmp_path / "r.npz")
    assert back.motor_joints == (0, 1)
    np.testing.assert_array_equal(back.motor_angles, res.motor_angles)
    np.testing.assert_array_equal(back.link_torques, res.link_torques)
    cols = res.columns()
    np.testing.assert_array_equal(cols["motor_1"], res.q[:, arm.motor_index(1)])
    np.testing.assert_array_equal(cols["delta_1"], res.q[:, 3])
    df = res.to_pandas()
    np.testing.assert_array_equal(df["motor_angle[1]"].to_numpy(), res.motor_angles[:, 1])
    np.testing.assert_array_equal(df["link_torque[0]"].to_numpy(), res.link_torques[:, 0])


@pytest.mark.parametrize("damping,friction", [((0.0, 0.0), (0.0, 0.0)), ((0.05, 0.02), (0.01, 0.02))])
def test_motor_torques_drive_the_elastic_arm_along_the_trajectory(damping, friction):
    arm = elastic_arm(modes=2, damping=damping, friction=friction)
    traj = flexarm.JointTrajectory.rest_to_rest(START, START + DELTA, T, profile="nonic")
    errors = []
    for dt in (1e-3, 5e-4):
        assert dt < 0.5 * flexarm.stable_step(arm, "rk4")
        inv = flexarm.track(arm, traj, dt)
        assert inv.q.shape[1] == arm.dof == 2 + 4 + 2
        # The model's own equations at the tracked state: B τ on every row (link and modal rows zero).
        for r in (0, 400, inv.t.size // 2, inv.t.size - 1):
            f = arm.inverse_dynamics(inv.q[r], inv.qd[r], inv.qdd[r])
            bt = np.zeros(arm.dof)
            bt[[arm.input_index(i) for i in range(2)]] = inv.tau[r]
            assert np.max(np.abs(f - bt)) < 1e-6 * np.max(np.abs(inv.tau))
        # Forward simulation of the elastic arm under the motor torques (linear between the
        # samples), from the tracking's initial state.
        sim = flexarm.simulate(arm, inv.tau, T, dt, q0=inv.q[0], qd0=inv.qd[0], method="rk4")
        np.testing.assert_allclose(sim.t, inv.t, atol=1e-12)
        errors.append([np.max(np.abs(sim.q[:, :2] - inv.theta)), np.max(np.abs(sim.q[:, 6:] - inv.motor_angles)),
                       np.max(np.abs(sim.q[:, 2:6] - inv.modal_coordinates))])
    errors = np.array(errors)
    # dt = 1 ms: θ within 1e-6 rad (a 1 rad move), q_m within 2e-6 rad; the difference is the
    # O(dt²) of the torques' linear interpolation: it falls 4× when dt halves (so the limit is the path).
    assert errors[0, 0] < 1e-6 and errors[0, 1] < 2e-6
    assert np.all((3.5 < errors[0] / errors[1]) & (errors[0] / errors[1] < 4.5))
    # The spring torque is what the links need.
    k, d = np.array([4.0, 2.0]), np.array(damping)
    spring = k * (inv.motor_angles - inv.theta) + d * (inv.qd[:, 6:] - inv.qd[:, :2])
    np.testing.assert_allclose(spring, inv.link_torques, atol=1e-6 * np.max(np.abs(inv.link_torques)))


def test_refusals_name_the_joint_and_the_fix():
    arm = elastic_arm(modes=1)
    quintic = flexarm.JointTrajectory.rest_to_rest(START, START + DELTA, T)
    with pytest.raises(ValueError, match=r"C2 \('quintic'\) trajectory through the elastic joint 0.*nonic"):
        flexarm.track(arm, quintic, 1e-3)
    septic_like = flexarm.JointTrajectory.rest_to_rest(START, START + DELTA, T, profile="cubic")
    with pytest.raises(ValueError, match="C⁴"):
        flexarm.track(arm, septic_like, 1e-3)
    nonic_traj = flexarm.JointTrajectory.rest_to_rest(START, START + DELTA, T, profile="nonic")
    with pytest.raises(ValueError, match=r"hubs\[0\]\.joint\.rotor.*reduced"):
        flexarm.track(elastic_arm(modes=1, rotor="complete"), nonic_traj, 1e-3)
    from flexarm import trajectories as tj
    with pytest.raises(ValueError, match="elastic joints"):
        flexarm.track(arm, tj.line((0.6, 0.1), (0.7, 0.2), 1.0), 1e-3)
