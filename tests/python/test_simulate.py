"""flexarm.simulate and Trajectory against closed forms, measured convergence
orders, the power balance, conservation of angular momentum and the arm's
natural frequencies (docs/theory.md §6–§7)."""

from __future__ import annotations

import pickle
import signal

import numpy as np
import pytest
from scipy import integrate
from scipy import signal as sps

import flexarm as fa


def two_link_arm(damping_ratio=0.0, friction=0.0):
    """De Luca & Siciliano (1991): ρ = 0.2 kg/m, l = 0.5 m, EI = 1 N m², two modes a link."""
    link = fa.Link(0.5, 0.2, 1.0, modes=2, damping_ratio=damping_ratio)
    return fa.Arm([link, link], [fa.Hub(0.0, 0.1, friction), fa.Hub(1.0, 0.1, friction)], fa.Payload(0.1, 0.0005))


RHO, LENGTH, HUB, MP, JP = 2.0, 0.8, 0.05, 0.3, 0.01
J_RIGID = HUB + RHO * LENGTH**3 / 3 + MP * LENGTH**2 + JP  # about the joint


def rigid_link_arm():
    return fa.Arm([fa.Link(LENGTH, RHO, 1.0, modes=0)], [fa.Hub(0.0, HUB)], fa.Payload(MP, JP))


def final_state(tr):
    return np.concatenate([tr.q[-1], tr.qd[-1]])


def log_slope(x, y):
    return np.polyfit(np.log(x), np.log(y), 1)[0]


# ---------------------------------------------------------------------------
# Closed forms on the rigid single link


@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_constant_torque_on_a_rigid_link_is_the_parabola(method):
    tau = 0.7
    tr = fa.simulate(rigid_link_arm(), [fa.Constant(tau)], t_end=1.3, dt=0.01, method=method)
    assert tr.t.shape == (131,) and tr.q.shape == (131, 1) and tr.tau.shape == (131, 1)
    np.testing.assert_allclose(tr.hub_angles[:, 0], tau * tr.t**2 / (2 * J_RIGID), rtol=0, atol=1e-12)
    np.testing.assert_allclose(tr.hub_velocities[:, 0], tau * tr.t / J_RIGID, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tr.energy[:, 0], 0.5 * J_RIGID * (tau * tr.t / J_RIGID) ** 2, atol=1e-12)
    np.testing.assert_allclose(tr.end_effector[:, 0], LENGTH * np.cos(tr.q[:, 0]), atol=1e-12)
    np.testing.assert_array_equal(tr.tau, tau)


def test_semi_implicit_euler_matches_its_discrete_closed_form():
    # θ_k = a h² k(k+1)/2 for constant acceleration a: first order, exactly.
    h, a = 0.01, 0.7 / J_RIGID
    tr = fa.simulate(rigid_link_arm(), [0.7], t_end=1.0, dt=h, method="semi_implicit_euler")
    k = np.arange(len(tr))
    np.testing.assert_allclose(tr.q[:, 0], a * h * h * k * (k + 1) / 2, atol=1e-12)


@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_bang_bang_switching_off_the_grid_is_exact(method):
    bb = fa.BangBang(0.9, switch_time=0.4567, end_time=0.9011, start_time=0.0123)
    tr = fa.simulate(rigid_link_arm(), [bb], t_end=1.2, dt=0.01, method=method)

    def ramp(t, t0):
        return np.where(t > t0, 0.5 * (t - t0) ** 2, 0.0)

    exact = 0.9 / J_RIGID * (ramp(tr.t, 0.0123) - 2 * ramp(tr.t, 0.4567) + ramp(tr.t, 0.9011))
    np.testing.assert_allclose(tr.q[:, 0], exact, rtol=0, atol=1e-12)
    assert abs(tr.qd[-1, 0]) < 1e-12  # a symmetric pulse: rest to rest


def test_joint_pd_gives_the_damped_oscillator():
    kp, kd, target = 4.0, 0.3, 0.5
    tr = fa.simulate(rigid_link_arm(), [fa.JointPD(kp, kd, target)], t_end=3.0, dt=1e-3)
    wn, zeta = np.sqrt(kp / J_RIGID), kd / (2 * np.sqrt(kp * J_RIGID))
    wd = wn * np.sqrt(1 - zeta**2)
    t = tr.t
    exact = target - target * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    np.testing.assert_allclose(tr.q[:, 0], exact, rtol=0, atol=1e-11)
    np.testing.assert_allclose(tr.tau[:, 0], kp * (target - tr.q[:, 0]) - kd * tr.qd[:, 0], atol=1e-12)


# ---------------------------------------------------------------------------
# Flexible two-link arm: orders, agreement, energy


SMOOTH = [fa.Sine(0.3, 2.0), fa.Sine(0.1, 3.0, phase=0.5)]


def test_convergence_orders_on_the_flexible_arm():
    """Largest state error over the output times (every 0.01 s) against a tight
    dopri5 reference, fitted as log error against log dt."""
    arm = two_link_arm()
    ref = fa.simulate(arm, SMOOTH, 0.5, 0.01, method="dopri5", rtol=1e-13, atol=1e-15)

    def error(dt, method):
        tr = fa.simulate(arm, SMOOTH, 0.5, dt, method=method, record_every=round(0.01 / dt))
        return max(np.abs(tr.q - ref.q).max(), np.abs(tr.qd - ref.qd).max())

    rk4_dts = np.array([2e-3, 1e-3, 5e-4, 2.5e-4])
    euler_dts = np.array([1e-4, 5e-5, 2.5e-5])  # below ~1e-4 s its O(h) term dominates
    assert log_slope(rk4_dts, [error(dt, "rk4") for dt in rk4_dts]) == pytest.approx(4.0, abs=0.15)
    assert log_slope(euler_dts, [error(dt, "semi_implicit_euler") for dt in euler_dts]) == pytest.approx(1.0, abs=0.1)


def test_dopri5_agrees_with_small_step_rk4_on_the_output_times():
    arm = two_link_arm(damping_ratio=0.01)
    torques = [fa.BangBang(0.2, 0.1037, 0.2074), fa.Step(-0.05, 0.05)]
    rk4 = fa.simulate(arm, torques, t_end=0.4, dt=1e-4, record_every=100)
    dp = fa.simulate(arm, torques, t_end=0.4, dt=1e-2, method="dopri5", rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(dp.t, fa.output_times(0.4, 1e-2))
    np.testing.assert_allclose(dp.t, rk4.t, rtol=0, atol=1e-15)
    np.testing.assert_allclose(dp.q, rk4.q, rtol=0, atol=1e-9)
    assert dp.metadata["steps"] > 0 and dp.metadata["evaluations"] >= 6 * dp.metadata["steps"]


def test_energy_is_conserved_to_rk4_order_without_inputs():
    arm = two_link_arm()
    q0 = np.array([0.0, 0.4, 0.002, -0.0003, 0.003, 0.0002])
    qd0 = np.array([1.0, 0, 0, 0, 0, 0])

    def drift(dt):
        tr = fa.simulate(arm, [0.0, 0.0], t_end=1.0, dt=dt, q0=q0, qd0=qd0)
        e = tr.total_energy
        return np.abs(e - e[0]).max() / e[0]

    d1, d2 = drift(1e-3), drift(5e-4)
    assert d1 < 1e-6
    assert np.log2(d1 / d2) > 3.7  # at least fourth order


def test_power_balance_with_torques_and_damping():
    """d(T+U)/dt = θ̇ᵀτ − q̇ᵀDq̇: the recorded energy against the integrated power."""
    arm = two_link_arm(damping_ratio=0.05, friction=0.02)
    torques = [fa.JointPD(2.0, 0.1, 0.5, feedforward=fa.Sine(0.2, 1.5)), fa.Sine(0.1, 4.0, 0.3, 0.02)]
    tr = fa.simulate(arm, torques, t_end=1.0, dt=1e-4)
    d = np.diag(arm.damping_matrix())
    power = np.einsum("ki,ki->k", tr.hub_velocities, tr.tau) - np.einsum("ki,i,ki->k", tr.qd, d, tr.qd)
    work = integrate.cumulative_simpson(power, x=tr.t, initial=0.0)
    change = tr.total_energy - tr.total_energy[0]
    assert np.abs(change).max() > 1e-2  # not vacuous
    np.testing.assert_allclose(change, work, rtol=0, atol=1e-8)


# ---------------------------------------------------------------------------
# Bang-bang on the two-link arm: momentum and residual vibration


def angular_momentum_from_points(arm, q, qd, points=12):
    """Σ∫ρ p×ṗ dx + hubs (m r×ṙ + J α̇) + payload, Gauss–Legendre over each link."""
    xg, wg = np.polynomial.legendre.leggauss(points)
    zero = np.zeros(arm.dof)
    cross = lambda a, b: a[0] * b[1] - a[1] * b[0]  # noqa: E731
    total, alpha_dot = 0.0, 0.0
    for i, link in enumerate(arm.links):
        alpha_dot += qd[i]
        x = 0.5 * link.length * (xg + 1)
        for xk, wk in zip(x, wg):
            p, v, _ = arm.point_motion(q, qd, zero, i, xk)
            total += link.mass_per_length * 0.5 * link.length * wk * cross(p, v)
        r, rd, _ = arm.point_motion(q, qd, zero, i, 0.0)
        total += arm.hubs[i].mass * cross(r, rd) + arm.hubs[i].inertia * alpha_dot
        k0, m = arm.mode_index(i), arm.mode_count(i)
        slope_rate = arm.modes(i).tip_slope @ qd[k0:k0 + m] if m else 0.0
        if i == arm.n_links - 1:
            p, v, _ = arm.point_motion(q, qd, zero, i, link.length)
            total += arm.payload.mass * cross(p, v) + arm.payload.inertia * (alpha_dot + slope_rate)
        alpha_dot += slope_rate
    return total


def test_symmetric_bang_bang_returns_the_angular_momentum_to_zero():
    arm = two_link_arm(damping_ratio=0.02)  # modal damping is internal: L still conserved
    tr = fa.simulate(arm, [fa.BangBang(0.5, 0.25, 0.5), fa.BangBang(-0.1, 0.25, 0.5)], 1.0, 1e-4,
                     record_every=100)
    # Generalised momentum of θ_0 = angular momentum about the base; dL/dt = τ_0.
    L = np.array([(arm.mass_matrix(q) @ qd)[0] for q, qd in zip(tr.q, tr.qd)])
    expected = 0.5 * (np.minimum(tr.t, 0.25) - np.clip(tr.t - 0.25, 0.0, 0.25))
    np.testing.assert_allclose(L, expected, rtol=0, atol=1e-9)
    assert np.abs(L[tr.t >= 0.5]).max() < 1e-10
    for k in (12, 25, 60, len(tr) - 1):  # independently, from the material points
        assert angular_momentum_from_points(arm, tr.q[k], tr.qd[k]) == pytest.approx(L[k], abs=1e-10)
    assert np.linalg.norm(tr.qd[-1]) > 1e-3  # the arm still vibrates


def test_residual_vibration_is_at_the_free_joint_frequencies():
    arm = two_link_arm()
    free = arm.natural_frequencies(joints="free")
    locked = arm.natural_frequencies(joints="locked")
    dt, pulse = 1e-3, 0.3
    tr = fa.simulate(arm, [fa.BangBang(0.05, pulse / 2, pulse), fa.BangBang(-0.02, pulse / 2, pulse)], 20.0 + pulse, dt)
    after = tr.t >= pulse
    bin_width = None
    found = set()
    for sig in (tr.tip_deflections[after, 0], tr.tip_deflections[after, 1],
                tr.hub_velocities[after, 0], tr.hub_velocities[after, 1]):
        f, psd = sps.welch(sig - sig.mean(), fs=1 / dt, nperseg=8192)
        bin_width = f[1] - f[0]
        peaks, _ = sps.find_peaks(psd, height=1e-3 * psd.max())
        assert len(peaks) > 0
        for p in peaks:
            nearest = np.argmin(np.abs(free - f[p]))
            assert abs(f[p] - free[nearest]) <= bin_width, (f[p], free)
            found.add(int(nearest))
        top = peaks[np.argmax(psd[peaks])]
        assert np.abs(free - f[top]).min() <= bin_width
    # Peaks of the free arm that the locked-joint model does not have.
    distinctive = {k for k in found if np.abs(locked - free[k]).min() > 2 * bin_width}
    assert len(distinctive) >= 2, (found, free, locked)


# ---------------------------------------------------------------------------
# Input forms


def test_every_torque_form_drives_the_same_motion():
    arm = two_link_arm()
    t_end, dt = 0.3, 1e-3
    base = fa.simulate(arm, SMOOTH, t_end, dt)

    def f(t, q, qd):
        return [SMOOTH[0](t), SMOOTH[1](t)]

    slow = fa.simulate(arm, f, t_end, dt)
    np.testing.assert_array_equal(slow.q, base.q)
    times = fa.output_times(t_end, dt)
    samples = np.column_stack([SMOOTH[0](times), SMOOTH[1](times)])
    for torques in (samples, [samples[:, 0], SMOOTH[1]], [fa.Table(times, samples[:, 0]), samples[:, 1]]):
        tr = fa.simulate(arm, torques, t_end, dt)
        assert 0 < np.abs(tr.q - base.q).max() < 2e-6  # linear interpolation between samples
    const = fa.simulate(arm, [0.2, fa.Constant(-0.1)], t_end, dt)
    np.testing.assert_array_equal(const.tau, np.tile([0.2, -0.1], (len(const), 1)))


def test_python_exception_inside_the_callable_propagates():
    class Boom(Exception):
        pass

    def f(t, q, qd):
        if t > 0.01:
            raise Boom("from the controller")
        return np.zeros(2)

    with pytest.raises(Boom, match="from the controller"):
        fa.simulate(two_link_arm(), f, 0.1, 1e-3)
    with pytest.raises(ValueError, match="expected 2 torques"):
        fa.simulate(two_link_arm(), lambda t, q, qd: [1.0], 0.1, 1e-3)


@pytest.mark.skipif(not hasattr(signal, "setitimer"), reason="needs signal.setitimer")
def test_a_signal_interrupts_a_long_simulation():
    class Interrupted(Exception):
        pass

    def handler(signum, frame):
        raise Interrupted()

    old = signal.signal(signal.SIGALRM, handler)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.05)
        with pytest.raises(Interrupted):  # 10⁶ steps: far longer than the alarm
            fa.simulate(two_link_arm(), [fa.Sine(0.1, 1.0), 0.0], 100.0, 1e-4, record_every=10000)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def test_an_exception_while_converting_a_callables_result_reaches_the_caller():
    # A Ctrl-C that lands while numpy converts the returned list (its handler runs there) was
    # cleared by the binding and reported as "returned [0.01, 0.0] ... expected 2 torques". A
    # sequence whose items raise stands in for the signal, deterministically.
    class Interrupted(Exception):
        pass

    class Torques:
        def __len__(self):
            return 2

        def __getitem__(self, i):
            raise Interrupted()

    with pytest.raises(Interrupted):
        fa.simulate(two_link_arm(), lambda t, q, qd: Torques(), 0.1, 1e-3)
    with pytest.raises(ValueError, match="expected 2 torques"):  # a wrong value is still named
        fa.simulate(two_link_arm(), lambda t, q, qd: "two", 0.1, 1e-3)


def test_profiles_evaluate_pickle_and_list_breakpoints():
    bb = fa.BangBang(2.0, 0.5, 0.8, start_time=0.1)
    np.testing.assert_array_equal(bb(np.array([0.0, 0.1, 0.49, 0.5, 0.79, 0.8])), [0, 2, 2, -2, -2, 0])
    assert bb.breakpoints == [0.1, 0.5, 0.8]
    assert fa.Step(1.5, 0.3)(0.3) == 1.5 and fa.Step(1.5, 0.3)(0.2) == 0.0
    assert fa.Sine(2.0, 0.25, 0.1, 0.5)(1.0) == pytest.approx(0.5 + 2 * np.sin(np.pi / 2 + 0.1))
    table = fa.Table([0.0, 1.0, 3.0], [1.0, 3.0, -1.0])
    np.testing.assert_allclose(table([-1.0, 0.25, 2.0, 5.0]), [1.0, 1.5, 1.0, -1.0])
    pd = fa.JointPD(3.0, 0.5, 1.0, feedforward=fa.Step(0.25, 0.4), joint=1)
    assert pd(0.5, np.array([0.1, 0.2]), np.array([-1.0, 2.0])) == pytest.approx(3 * 0.8 - 1.0 + 0.25)
    for p in (bb, table, pd, fa.Constant(0.3), fa.Sine(1.0, 2.0)):
        assert repr(pickle.loads(pickle.dumps(p))) == repr(p)


# ---------------------------------------------------------------------------
# Errors


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(torques=[0.1]), "torques has 1 entries"),
        (dict(dt=0.0), "dt"),
        (dict(dt=-1e-4), "dt"),
        (dict(t_end=0.0), "t_end"),
        (dict(t_end=float("nan")), "t_end"),
        (dict(q0=[0, 0, 0, np.nan, 0, 0]), r"q0\[3\]"),
        (dict(qd0=[0, 0, 0]), "qd0"),
        (dict(method="rk5"), "method"),
        (dict(record_every=0), "record_every"),
        (dict(record_every=1.5), "record_every"),
        (dict(torques=[np.ones(7), 0.0]), r"torques\[0\] has 7 samples"),
        (dict(torques=np.ones((3, 2))), r"shape \(K, n_links\)"),
        (dict(torques=[lambda t, q, qd: 0.0, 0.0]), r"torques\[0\] is a callable"),
        (dict(torques=["a", 0.0]), r"torques\[0\]"),
        (dict(rtol=-1.0, method="dopri5"), "rtol"),
        # below round-off the run did not end (10 million steps for 0.01 s); atol 0 gave a NaN step at rest
        (dict(rtol=1e-20, atol=1e-30, method="dopri5"), "rtol = 1e-20 is invalid.*100 machine epsilons"),
        (dict(rtol=1e-6, atol=0.0, method="dopri5"), "atol = 0 is invalid"),
        # runs that cannot end or be recorded: refused before any memory is taken (std::bad_alloc before)
        (dict(dt=1e-13), "t_end = 0.1 is invalid.*samples would not fit in memory"),
        (dict(dt=1e-300), "dt = 1e-300 is invalid.*would never end"),
        (dict(t_end=1e300, dt=1.0, method="generalized_alpha"), "dt = 1 is invalid.*would never end"),
        (dict(record_every=10**12), "record_every = 1000000000000 is invalid"),
        (dict(monitor_interval=10**12), "monitor_interval"),
        (dict(t_end=None), "t_end = None is invalid"),
        (dict(dt="x"), "dt = 'x' is invalid"),
        (dict(dt=None, tolerance=1e-3, max_steps=0), "max_steps = 0 is invalid"),
    ],
)
def test_bad_input_raises_value_error_naming_the_argument(kwargs, match):
    args = dict(arm=two_link_arm(), torques=[0.1, 0.0], t_end=0.1, dt=1e-4)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        fa.simulate(**args)


def test_numpy_scalars_are_constant_torques_and_a_state_feedback_is_whole():
    arm = two_link_arm()
    ref = fa.simulate(arm, [0.1, 0.0], 0.05, 1e-4)
    for torques in ([np.float32(0.1), 0.0], [np.float64(0.1), np.int64(0)], [np.array(0.1), 0]):
        tr = fa.simulate(arm, torques, 0.05, 1e-4)  # numpy's float32 and int64 were refused as arrays
        # float32(0.1) is 0.1 to 1.5e-8
        np.testing.assert_allclose(tr.q, ref.q, rtol=0, atol=1e-7 * np.abs(ref.q).max())
    K = fa.lqr(arm, np.eye(2 * arm.dof), np.eye(2))
    with pytest.raises(ValueError, match=r"torques\[0\] is a StateFeedback.*the whole torques argument"):
        fa.simulate(arm, [fa.StateFeedback(K), 0.0], 0.05, 1e-4)


def test_bad_profile_parameters_raise_value_error():
    with pytest.raises(ValueError, match=r"Table.times\[2\].*strictly increasing"):
        fa.Table([0.0, 0.2, 0.1], [0, 0, 0])
    with pytest.raises(ValueError, match="Table.values"):
        fa.Table([0.0, 0.2], [0.0])
    with pytest.raises(ValueError, match="BangBang.switch_time"):
        fa.BangBang(1.0, 0.2, 0.5, start_time=0.3)
    with pytest.raises(ValueError, match="JointPD.kp"):
        fa.JointPD(-1.0, 0.0)
    with pytest.raises(ValueError, match=r"torques\[1\].joint"):
        fa.simulate(two_link_arm(), [0.0, fa.JointPD(1.0, 0.1, joint=4)], 0.1, 1e-4)


def test_unstable_step_is_refused_with_the_largest_stable_step():
    arm = two_link_arm()
    limit = fa.stable_step(arm)
    assert limit == pytest.approx(2.78 / arm.max_angular_frequency, rel=1e-15)
    with pytest.raises(ValueError, match="check_stability=False") as err:
        fa.simulate(arm, [0.1, 0.0], 1.0, 1.05 * limit)
    assert f"dt <= {limit!r}" in str(err.value) or f"{limit:.12g}"[:10] in str(err.value)
    fa.simulate(arm, [0.1, 0.0], 0.05, 0.98 * limit)
    with pytest.raises(ValueError, match=r"non-finite.*at t = .*smaller dt"):
        fa.simulate(arm, [0.1, 0.0], 20.0, 1.5 * limit, check_stability=False)


# ---------------------------------------------------------------------------
# Trajectory


def test_trajectory_views_and_save_load_round_trip(tmp_path):
    arm = two_link_arm(damping_ratio=0.01)
    tr = fa.simulate(arm, [fa.BangBang(0.2, 0.05, 0.1), fa.JointPD(1.0, 0.1)], 0.2, 1e-3, record_every=7)
    assert len(tr) == 30 and tr.t[-1] == 0.2
    assert tr.hub_angles.shape == (30, 2) and tr.hub_velocities.shape == (30, 2)
    assert tr.tip_deflections.shape == (30, 2) and tr.end_effector.shape == (30, 2) and tr.energy.shape == (30, 2)
    np.testing.assert_allclose(tr.end_effector[-1], arm.end_effector(tr.q[-1]), atol=1e-15)
    np.testing.assert_allclose(tr.tip_deflections[-1], [arm.tip_deflection(tr.q[-1], i) for i in range(2)], atol=1e-15)
    np.testing.assert_allclose(tr.energy[-1], arm.energy(tr.q[-1], tr.qd[-1]), atol=1e-15)
    for name in ("run.npz", "run.csv"):
        path = tr.save(tmp_path / name)
        back = fa.Trajectory.load(path)
        for field in ("t", "q", "qd", "tau", "energy", "end_effector", "tip_deflections"):
            np.testing.assert_array_equal(getattr(back, field), getattr(tr, field), err_msg=f"{name}: {field}")
        assert back.method == "rk4" and back.dt == 1e-3 and back.metadata["record_every"] == 7
        assert back.metadata["torques"][0].startswith("BangBang(")
        assert back.arm.dof == arm.dof
        assert back.arm.max_angular_frequency == pytest.approx(arm.max_angular_frequency, rel=1e-12)
    with pytest.raises(ValueError, match=".npz or .csv"):
        tr.save(tmp_path / "run.txt")
