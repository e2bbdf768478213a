"""method="generalized_alpha": the implicit Chung–Hulbert integrator (docs/theory.md §10).

Truth: dense references computed by the library's explicit integrators on
the same arm (dopri5 at tight tolerances, RK4 well below its limit), and the
closed form of a linear oscillator.
"""

import math

import numpy as np
import pytest

import flexarm
from flexarm import BangBang, JointPD, Sine


def light_arm(modes):
    """The light two-link arm of issue 14 (links 0.5 m, 0.2 kg/m, EI = 1 N m²)."""
    link = flexarm.Link(0.5, 0.2, 1.0, modes=modes)
    return flexarm.Arm([link, link], [flexarm.Hub(0.0, 0.01), flexarm.Hub(0.1, 0.01)], flexarm.Payload(0.05, 1e-5))


def relative_errors(tr, ref):
    """max |x − x_ref| / range(x_ref) for every joint angle and tip deflection, at tr's times."""
    idx = np.searchsorted(ref.t, tr.t - 1e-9)
    assert np.allclose(ref.t[idx], tr.t, atol=1e-9)
    out = []
    for a, b in ((tr.hub_angles, ref.hub_angles), (tr.tip_deflections, ref.tip_deflections)):
        for j in range(a.shape[1]):
            out.append(np.max(np.abs(a[:, j] - b[idx, j])) / np.ptp(b[:, j]))
    return np.array(out)


SMOOTH = [Sine(0.1, 1.0), Sine(0.05, 1.0)]
BANG = [BangBang(0.1, 0.5, 1.0), BangBang(0.05, 0.5, 1.0)]


@pytest.mark.parametrize("torques, t_end, steps", [(SMOOTH, 1.0, (1e-3, 5e-4, 2.5e-4)),
                                                   (BANG, 1.5, (1e-3, 5e-4, 2.5e-4))])
def test_second_order_convergence_on_the_flexible_arm(torques, t_end, steps):
    arm = light_arm(2)
    ref = flexarm.simulate(arm, torques, t_end, 1e-3, method="dopri5", rtol=1e-11, atol=1e-13)
    errors = [relative_errors(flexarm.simulate(arm, torques, t_end, dt, method="generalized_alpha",
                                               record_every=round(1e-3 / dt) if dt < 1e-3 else 1), ref).max()
              for dt in steps]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.7) and np.all(orders < 2.4), (errors, orders)


def test_second_order_holds_down_to_small_steps_on_a_stiff_heavy_arm():
    # The steel arm (modes to ~1,400 Hz) under gravity and smooth torques, hub angles of a radian:
    # the Newton stop used to take the remaining increment against ‖q‖∞, so the acceleration it
    # left wrong grew as 1/h² and the hub angle's error rose as the step fell (9.3e-7, 1.8e-6,
    # 2.1e-5, 1.8e-5 rad at 250, 125, 62.5, 31 µs). Against the step's own motion h²‖q̈‖∞ the
    # error falls 4x per halving down to the smallest step.
    link = lambda length: flexarm.Link.rectangular(length, 0.04, 0.02, 200e9, 7800.0, modes=2,  # noqa: E731
                                                   damping_ratio=0.05)
    arm = flexarm.Arm([link(0.3), link(0.4)], [flexarm.Hub(0.0, 0.01), flexarm.Hub(0.5, 0.005)],
                      flexarm.Payload(1.0, 0.0), (0.0, -9.81))
    torques = [Sine(30.0, 1.0, -math.pi / 2, 30.0), Sine(10.0, 1.5, -math.pi / 2, 10.0)]
    ref = flexarm.simulate(arm, torques, 0.5, 1e-3, method="dopri5", rtol=1e-12, atol=1e-15)
    errors = []
    for dt in (2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5):
        tr = flexarm.simulate(arm, torques, 0.5, dt, method="generalized_alpha", record_every=round(1e-3 / dt))
        errors.append(np.abs(tr.hub_angles - ref.hub_angles).max())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.7), (errors, orders)


def test_aliases_and_metadata():
    arm = light_arm(1)
    a = flexarm.simulate(arm, SMOOTH, 0.05, 1e-3, method="genalpha", rho_inf=0.6)
    b = flexarm.simulate(arm, SMOOTH, 0.05, 1e-3, method="generalized-alpha", rho_inf=0.6)
    assert a.method == b.method == "generalized_alpha"
    np.testing.assert_array_equal(a.q, b.q)
    assert a.metadata["rho_inf"] == 0.6
    assert a.metadata["newton_iterations"] >= a.metadata["steps"] > 0
    assert a.metadata["factorizations"] >= 1


def test_parameters_of_chung_hulbert():
    p = flexarm.generalized_alpha_parameters(1.0)  # the trapezoidal rule
    assert p == pytest.approx({"alpha_m": 0.5, "alpha_f": 0.5, "gamma": 0.5, "beta": 0.25})
    p = flexarm.generalized_alpha_parameters(0.0)
    assert p == pytest.approx({"alpha_m": -1.0, "alpha_f": 0.0, "gamma": 1.5, "beta": 1.0})


@pytest.mark.parametrize("rho", [-0.1, 1.5, math.nan])
def test_rho_inf_outside_0_1_is_refused(rho):
    arm = light_arm(1)
    with pytest.raises(ValueError, match="rho_inf"):
        flexarm.simulate(arm, SMOOTH, 0.1, 1e-3, method="generalized_alpha", rho_inf=rho)
    with pytest.raises(ValueError, match="rho_inf"):
        flexarm.simulate_batch(arm, SMOOTH, 0.1, 1e-3, method="generalized_alpha", rho_inf=rho)
    with pytest.raises(ValueError, match="rho_inf"):
        flexarm.generalized_alpha_parameters(rho)


def rigid_pd_oscillator(kp):
    """One rigid link at a JointPD: the linear oscillator J θ̈ + kp θ = 0 (J from the mass matrix)."""
    arm = flexarm.Arm([flexarm.Link(0.5, 0.2, 1.0, modes=0)], [flexarm.Hub(0.0, 0.01)], flexarm.Payload(0.05, 1e-5))
    J = float(arm.mass_matrix(np.zeros(1))[0, 0])
    return arm, J, [JointPD(kp, 0.0)]


@pytest.mark.parametrize("rho", [0.0, 0.5, 0.8, 1.0])
def test_spectral_radius_at_high_frequency_is_rho_inf(rho):
    # ω h = 1e4: the decay of the state over many steps tends to ρ∞ per step.
    kp = 1.0
    arm, J, torques = rigid_pd_oscillator(kp)
    omega = math.sqrt(kp / J)
    dt = 1e4 / omega
    tr = flexarm.simulate(arm, torques, 400 * dt, dt, q0=[1.0], method="generalized_alpha", rho_inf=rho)
    size = np.hypot(tr.q[:, 0], tr.qd[:, 0] / omega)
    if rho == 0.0:
        # Asymptotic annihilation: the roots are O(1/(ω h)) = O(1e-4) here (after
        # the known first-step velocity overshoot of order ω h).
        assert size[5] < 1e-8 * size[0] and size[9] < 1e-16 * size[0]
        return
    # (|x_400| / |x_200|)^(1/200): the double root gives a factor (400/200)^(1/200) ≈ 1.0035.
    measured = (size[400] / size[200]) ** (1.0 / 200)
    assert measured == pytest.approx(rho, rel=6e-3)


def test_linear_oscillator_matches_the_closed_form_to_second_order():
    kp = 4.0
    arm, J, torques = rigid_pd_oscillator(kp)
    omega = math.sqrt(kp / J)
    errors = []
    for dt in (2e-3, 1e-3):
        tr = flexarm.simulate(arm, torques, 1.0, dt, q0=[0.1], method="generalized_alpha", rho_inf=0.8)
        errors.append(np.max(np.abs(tr.q[:, 0] - 0.1 * np.cos(omega * tr.t))))
    assert math.log2(errors[0] / errors[1]) == pytest.approx(2.0, abs=0.15)


def test_unconditionally_stable_at_ten_times_the_rk4_limit_on_the_12_mode_arm():
    arm = light_arm(12)
    limit = flexarm.stable_step(arm, "rk4")
    with pytest.raises(ValueError, match="dt <= "):
        flexarm.simulate(arm, BANG, 3.0, 10 * limit)
    assert math.isinf(flexarm.stable_step(arm, "generalized_alpha"))
    tr = flexarm.simulate(arm, BANG, 3.0, 10 * limit, method="generalized_alpha")
    assert np.all(np.isfinite(tr.q))
    E = tr.total_energy
    work_done = np.max(E[tr.t <= 1.0 + 1e-12])
    after = E[tr.t >= 1.0]  # no input: no growth (ρ∞ = 0.8 only damps)
    assert np.max(after) <= after[0] * (1 + 1e-3) and after[-1] < after[0]
    assert after[-1] > 0.5 * after[0]  # damped, not destroyed: the resolved motion keeps its energy
    assert work_done < 1.0
    assert np.max(np.abs(tr.hub_angles)) < 1.0


def free_vibration(rho, dt, t_end=1.0):
    arm = light_arm(2)
    q0 = np.zeros(arm.dof)
    q0[2], q0[4] = 0.02, -0.01  # first modes of both links deflected
    return flexarm.simulate(arm, [0.0, 0.0], t_end, dt, q0=q0, method="generalized_alpha", rho_inf=rho)


def test_energy_does_not_grow_without_inputs_for_rho_below_one():
    # The sampled physical energy of a dissipative generalized-α run need not
    # fall at every single step (the amplification matrix is not normal), but
    # it never rises above its start and falls the more the lower ρ∞.
    final = []
    for rho in (0.0, 0.5, 0.9):
        E = free_vibration(rho, 2e-3).total_energy
        assert np.max(E) <= E[0] * (1 + 1e-5), rho
        assert E[-1] < E[0]
        final.append(E[-1])
    assert final[0] < final[1] < final[2]


def test_energy_is_conserved_to_second_order_for_rho_one():
    drift = []
    for dt in (2e-3, 1e-3):
        E = free_vibration(1.0, dt).total_energy
        drift.append(np.max(np.abs(E - E[0])) / E[0])
    assert drift[0] < 1e-3
    assert math.log2(drift[0] / drift[1]) == pytest.approx(2.0, abs=0.4)


def test_matches_rk4_within_1e_3_of_range_at_dt_1e_3_for_a_smooth_input():
    arm = light_arm(2)
    lim = flexarm.stable_step(arm, "rk4")
    k = math.ceil(1e-3 / (lim / 4))
    ref = flexarm.simulate(arm, SMOOTH, 1.0, 1e-3 / k, record_every=k)
    tr = flexarm.simulate(arm, SMOOTH, 1.0, 1e-3, method="generalized_alpha")
    assert relative_errors(tr, ref).max() < 1e-3


def test_joint_pd_gains_are_in_the_newton_matrix_and_a_callable_still_works():
    arm = light_arm(2)
    pd = [JointPD(50.0, 0.2, 0.3), JointPD(5.0, 0.05, -0.2)]

    def callable_pd(t, q, qd):
        return [50.0 * (0.3 - q[0]) - 0.2 * qd[0], 5.0 * (-0.2 - q[1]) - 0.05 * qd[1]]

    a = flexarm.simulate(arm, pd, 0.5, 1e-3, method="generalized_alpha")
    b = flexarm.simulate(arm, callable_pd, 0.5, 1e-3, method="generalized_alpha")
    np.testing.assert_allclose(b.q, a.q, atol=1e-8)
    # Without the gains' derivatives the modified Newton needs more iterations.
    assert b.metadata["newton_iterations"] > a.metadata["newton_iterations"]


def test_newton_failure_names_the_time_and_the_fix():
    arm = light_arm(2)

    def damper(t, q, qd):  # a joint damper that the Newton matrix cannot see (a callable)
        return [15.0 - 100.0 * qd[0], -4.0 - 50.0 * qd[1]]

    # (A hundredth of that damper now runs: the failed step is redone in up to 8 parts.)
    with pytest.raises(ValueError, match=r"t = 0 s to t = 0.001 s.*split in up to 8 parts.*residual.*smaller dt "
                                         r"or a lower rho_inf"):
        flexarm.simulate(arm, damper, 0.01, 1e-3, method="generalized_alpha")
    # The same damper as JointPD sources: its kd is in the Newton matrix.
    pd = [JointPD(0.0, 100.0, feedforward=15.0), JointPD(0.0, 50.0, feedforward=-4.0)]
    tr = flexarm.simulate(arm, pd, 0.01, 1e-3, method="generalized_alpha")
    assert np.all(np.isfinite(tr.q))


def test_stable_step_sees_joint_pd_gains():
    kp = 1e4
    arm, J, torques = rigid_pd_oscillator(kp)
    assert math.isinf(flexarm.stable_step(arm, "rk4"))  # a rigid free link has no frequency
    assert flexarm.stable_step(arm, "rk4", torques) == pytest.approx(2.78 / math.sqrt(kp / J), rel=1e-9)
    assert flexarm.stable_step(arm, "semi_implicit_euler", torques) == pytest.approx(2.0 / math.sqrt(kp / J),
                                                                                      rel=1e-9)
    # An overdamped joint: the rate kd/J sets the limit.
    kd = 100.0
    lam = kd / J  # the fast root of J λ² + kd λ + kp ≈ kd/J for kd² ≫ 4 J kp
    fast = (kd + math.sqrt(kd * kd - 4 * J * kp)) / (2 * J)
    # RK4's real-axis limit: the negative root of z + z²/2 + z³/6 + z⁴/24 = 0, with the 2.78/2√2 margin.
    real_axis = -min(r.real for r in np.roots([1 / 24, 1 / 6, 1 / 2, 1]) if abs(r.imag) < 1e-12)
    assert real_axis == pytest.approx(2.785, abs=1e-3)
    expected = 2.78 / (2 * math.sqrt(2)) * real_axis / fast
    assert flexarm.stable_step(arm, "rk4", [JointPD(kp, kd)]) == pytest.approx(expected, rel=1e-9)
    assert fast == pytest.approx(lam, rel=0.1)
    with pytest.raises(ValueError, match=r"dt .*JointPD gains"):
        flexarm.simulate(arm, torques, 0.1, 3.0 / math.sqrt(kp / J))
    flexarm.simulate(arm, torques, 0.1, 3.0 / math.sqrt(kp / J), method="generalized_alpha")


def test_damped_arm_is_stable_at_the_limit_rk4_is_given():
    # Modal damping makes the fastest mode of this arm overdamped (a real
    # eigenvalue far above the undamped ω_max): the limit must see it.
    link = flexarm.Link(0.5, 0.2, 1.0, modes=6, damping_ratio=0.05)
    arm = flexarm.Arm([link, link], [flexarm.Hub(0.0, 0.01), flexarm.Hub(0.1, 0.01)], flexarm.Payload(0.05, 1e-5))
    undamped = 2.78 / arm.max_angular_frequency
    limit = flexarm.stable_step(arm, "rk4")
    assert limit < undamped
    tr = flexarm.simulate(arm, BANG, 0.2, limit)
    assert np.all(np.isfinite(tr.q)) and np.max(np.abs(tr.q)) < 1.0
    with pytest.raises(ValueError):  # the old limit diverges
        flexarm.simulate(arm, BANG, 0.2, undamped, check_stability=False)


def test_batch_is_identical_to_simulate():
    arm = light_arm(2)
    one = flexarm.simulate(arm, BANG, 0.3, 2e-3, method="generalized_alpha", rho_inf=0.7)
    many = flexarm.simulate_batch([arm, arm], BANG, 0.3, 2e-3, method="generalized_alpha", rho_inf=0.7, threads=2)
    for tr in many:
        np.testing.assert_array_equal(tr.q, one.q)
        assert tr.metadata["rho_inf"] == 0.7


def test_track_with_generalized_alpha_matches_rk4():
    arm = light_arm(3)
    jt = flexarm.JointTrajectory.rest_to_rest([0.0, 0.0], [1.0, 0.5], 0.5)
    limit = flexarm.tracking_step_limit(arm, jt)
    ref = flexarm.track(arm, jt, limit / 4)
    big = 5 * limit
    with pytest.raises(ValueError, match="generalized_alpha"):
        flexarm.track(arm, jt, big)
    tr = flexarm.track(arm, jt, 5e-4, method="generalized_alpha")
    assert tr.metadata["method"] == "generalized_alpha"
    ref_at = np.array([np.interp(tr.t, ref.t, ref.tau[:, i]) for i in range(2)]).T
    assert np.max(np.abs(tr.tau - ref_at)) < 1e-2 * np.ptp(ref.tau)
    tr = flexarm.track(arm, jt, big, method="genalpha", rho_inf=0.5)
    assert np.all(np.isfinite(tr.tau))


def test_sweep_runs_generalized_alpha_with_rho_inf():
    arm = light_arm(2)
    df = flexarm.sweep(arm, {"payload.mass": [0.05, 0.1]}, torques=BANG, t_end=0.5, dt=1e-3,
                       metrics=["peak_tip_deflection"], method="generalized_alpha", rho_inf=0.6, progress=False)
    assert df["error"].isna().all()
    d = arm.to_dict()
    d["payload"]["mass"] = 0.1
    direct = flexarm.simulate(flexarm.Arm.from_dict(d), BANG, 0.5, 1e-3, method="generalized_alpha", rho_inf=0.6)
    assert df["peak_tip_deflection"].iloc[1] == pytest.approx(np.max(np.abs(direct.tip_deflections)), rel=1e-12)
    other = flexarm.simulate(flexarm.Arm.from_dict(d), BANG, 0.5, 1e-3, method="generalized_alpha", rho_inf=0.8)
    assert abs(np.max(np.abs(other.tip_deflections)) - df["peak_tip_deflection"].iloc[1]) > 1e-9  # rho_inf was used


def test_sweep_rho_inf_is_a_run_setting_of_each_case(tmp_path):
    """rho_inf reaches each case's [simulation] table like every other setting: it is part of the
    case's identity (a checkpoint of another rho_inf is not reused) and of the run."""
    arm = light_arm(2)
    ck = tmp_path / "ga.parquet"
    common = dict(torques=BANG, t_end=0.5, dt=1e-3, metrics=["peak_tip_deflection"], method="generalized_alpha",
                  checkpoint=ck, progress=False)
    first = flexarm.sweep(arm, {"payload.mass": [0.1]}, rho_inf=0.6, **common)
    second = flexarm.sweep(arm, {"payload.mass": [0.1]}, rho_inf=0.9, **common)
    assert first["case_id"].iloc[0] != second["case_id"].iloc[0]
    assert list(second.columns) == list(first.columns)  # no column or metric name carries rho_inf
    d = arm.to_dict()
    d["payload"]["mass"] = 0.1
    for table, rho in ((first, 0.6), (second, 0.9)):
        direct = flexarm.simulate(flexarm.Arm.from_dict(d), BANG, 0.5, 1e-3, method="generalized_alpha", rho_inf=rho)
        assert table["peak_tip_deflection"].iloc[0] == pytest.approx(np.max(np.abs(direct.tip_deflections)),
                                                                     rel=1e-12)
    with pytest.raises(ValueError, match="rho_inf"):  # the settings object's range check, before any run
        flexarm.sweep(arm, {"payload.mass": [0.1]}, rho_inf=1.5, **{**common, "checkpoint": None})


def test_rho_inf_in_a_model_file(tmp_path):
    text = flexarm.preset_path("deluca-siciliano-1991").read_text()
    good = tmp_path / "ga.toml"
    good.write_text(text.replace('method = "rk4"', 'method = "generalized_alpha"\nrho_inf = 0.5', 1))
    model = flexarm.load_model(good)
    assert model.simulation["rho_inf"] == 0.5
    run = flexarm.simulate(model.arm, model.make_torques(), **{**model.simulation, "t_end": 0.2})
    assert run.metadata["rho_inf"] == 0.5
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("[simulation]", "[simulation]\nrho_inf = -1.0", 1))
    with pytest.raises(flexarm.ModelFileError, match="rho_inf"):
        flexarm.load_model(bad)
