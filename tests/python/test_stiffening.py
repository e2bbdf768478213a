"""Geometric stiffening (docs/theory.md §8): inextensible links.

Checks against independent truth: the published frequencies of a rotating
cantilever (Hamza-Cherif & Houmat 2004, Table 2, hub radius 0), the closed
forms of the rigid pendulum, the linear model at δ = 0, energy conservation
and the power balance in simulation, the classic spin-up manoeuvre (bounded and
converging with the mode count where the linear model diverges), and
differences of the forward dynamics for the linearisation about a moving
state. The M, h, G, energies, inverse dynamics and kinematics of the stiffened
model are checked against the quadrature/complex-step reference in
test_arm.py (parametrised over both models).
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

import flexarm

# γ = Ω √(ρl⁴/EI) → the first in-plane ω̄ = √(ω̄_s² − γ²), ω̄ = ω √(ρl⁴/EI)
# (ω̄_s from the published table: 4.1373, 5.5850, 7.3603, 9.2568, 11.2023).
PUBLISHED = {2: 3.6218, 4: 3.8977, 6: 4.2631, 8: 4.6571, 10: 5.0489}


def unit_link_arm(modes, stiffening=True, **link):
    # ρ = EI = l = 1: frequencies in rad/s are the dimensionless ω̄, the spin is γ.
    return flexarm.Arm([flexarm.Link(1.0, 1.0, 1.0, modes=modes, **link)], [flexarm.Hub()],
                       geometric_stiffening=stiffening)


@pytest.mark.parametrize("gamma", sorted(PUBLISHED))
def test_rotating_link_matches_published_frequencies(gamma):
    w8 = 2 * math.pi * unit_link_arm(8).natural_frequencies(joints="locked", spin=gamma)[0]
    w4 = 2 * math.pi * unit_link_arm(4).natural_frequencies(joints="locked", spin=gamma)[0]
    exact = PUBLISHED[gamma]
    assert abs(w8 / exact - 1) < 3e-4  # measured 1.8e-4 at γ = 10
    # Rayleigh–Ritz: more modes, lower and closer (from above, up to the table's 5 digits)
    assert w8 <= w4 and w8 >= exact * (1 - 1e-4)
    if gamma == 10:
        assert abs(w4 / exact - 1) < 3.5e-3  # docs/theory.md §8.5 quotes 3e-3 (measured 2.96e-3)


def test_spin_zero_gives_the_frequencies_at_rest_and_the_linear_ones():
    stiff = flexarm.Arm.from_toml("deluca-siciliano-1991")
    assert stiff.geometric_stiffening
    linear = stiff.with_geometric_stiffening(False)
    for joints in ("locked", "free"):
        f = stiff.natural_frequencies(joints=joints)
        np.testing.assert_array_equal(stiff.natural_frequencies(joints=joints, spin=0.0), f)
        np.testing.assert_allclose(f, linear.natural_frequencies(joints=joints), rtol=1e-14)
    # the published link frequencies (joints locked, one link at a time) do not change
    for i, published in enumerate([(0.48, 1.80), (2.18, 15.91)]):
        np.testing.assert_allclose(stiff.modes(i).frequency_hz, linear.modes(i).frequency_hz, rtol=0)


def test_linear_model_spun_past_its_first_frequency_has_a_divergent_mode():
    linear = unit_link_arm(4, stiffening=False)
    w1 = linear.modes(0).omega[0]  # 3.516
    below = 2 * math.pi * linear.natural_frequencies(joints="locked", spin=0.5 * w1)[0]
    above = 2 * math.pi * linear.natural_frequencies(joints="locked", spin=1.2 * w1)[0]
    # the linear model: ω² = ω_1² − Ω² (no stiffening), negative past ω_1
    assert below == pytest.approx(math.sqrt(w1**2 - (0.5 * w1) ** 2), rel=2e-3)
    assert above < 0
    assert 2 * math.pi * unit_link_arm(4).natural_frequencies(joints="locked", spin=1.2 * w1)[0] > 0


def test_straight_arm_is_unchanged_by_stiffening():
    rng = np.random.default_rng(3)
    links = [flexarm.Link(0.6, 1.1, 7.0, modes=3), flexarm.Link(0.5, 0.9, 4.0, modes=2)]
    hubs = [flexarm.Hub(0.5, 0.01), flexarm.Hub(0.3, 0.004)]
    kw = dict(payload=flexarm.Payload(0.2, 0.002), gravity=(0.0, -9.81))
    stiff = flexarm.Arm(links, hubs, **kw)
    linear = flexarm.Arm(links, hubs, **kw, geometric_stiffening=False)
    q = np.zeros(stiff.dof)
    q[:2] = rng.uniform(-3, 3, 2)
    np.testing.assert_allclose(stiff.mass_matrix(q), linear.mass_matrix(q), rtol=0, atol=1e-15)
    np.testing.assert_allclose(stiff.gravity_forces(q), linear.gravity_forces(q), rtol=0, atol=1e-14)
    np.testing.assert_allclose(stiff.end_effector(q), linear.end_effector(q), rtol=0, atol=1e-15)
    # the stiffening is in the rates and the bending: h differs once the links bend
    qd = rng.normal(size=stiff.dof)
    q[2:] = 0.01 * rng.normal(size=stiff.dof - 2)
    assert np.abs(stiff.coriolis_centrifugal(q, qd) - linear.coriolis_centrifugal(q, qd)).max() > 1e-6


def test_end_effector_moves_inward_as_the_link_bends():
    arm = unit_link_arm(3)
    q = np.array([0.0, 0.05, 0.0, 0.0])
    w = arm.tip_deflection(q, 0)
    H = arm.modes(0).tip_shortening
    x, y = arm.end_effector(q)
    assert y == pytest.approx(w, abs=1e-15)
    assert x == pytest.approx(1.0 - 0.5 * q[1:] @ H @ q[1:], abs=1e-15)
    assert x < 1.0
    # an inextensible beam bent into its first mode shortens by ½∫w'² dx (to second order)
    xs, ws = np.polynomial.legendre.leggauss(40)
    s = 0.5 * (xs + 1)
    slope = q[1] * arm.modes(0).shape(s, 1)[0]
    assert 1.0 - x == pytest.approx(0.5 * np.sum(0.5 * ws * slope**2), rel=1e-12)


def test_shortening_integrals_against_quadrature():
    modes = flexarm.LinkModes(flexarm.Link(0.7, 1.3, 5.0, modes=3), 0.2, 0.003, with_shortening=True)
    xs, ws = np.polynomial.legendre.leggauss(60)
    x = 0.35 * (xs + 1)
    w = 0.35 * ws
    H = np.array([modes.shortening(v) for v in x])  # H(x) at the nodes
    phi = modes.shape(x, 0)
    rho = 1.3
    # H(x) itself: ∫_0^x φ'φ'ᵀ by a separate rule on [0, x]
    for v in (0.0, 0.2, 0.7):
        s = 0.5 * v * (xs + 1)
        d1 = modes.shape(s, 1)
        np.testing.assert_allclose(modes.shortening(v), 0.5 * v * (d1 * ws) @ d1.T, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(modes.tip_shortening, modes.shortening(0.7), rtol=1e-13)
    np.testing.assert_allclose(modes.shortening_mass, rho * np.einsum("p,pjk->jk", w, H), rtol=1e-11)
    np.testing.assert_allclose(modes.shortening_first_moment, rho * np.einsum("p,p,pjk->jk", w, x, H), rtol=1e-11)
    np.testing.assert_allclose(modes.shortening_coupling, rho * np.einsum("p,lp,pjk->ljk", w, phi, H), rtol=1e-10,
                               atol=1e-12 * np.abs(modes.shortening_coupling).max())
    np.testing.assert_allclose(modes.shortening_inertia, rho * np.einsum("p,pjk,prs->jkrs", w, H, H), rtol=1e-10)
    with pytest.raises(ValueError, match="x"):
        modes.shortening(0.71)


# ---------------------------------------------------------------------------
# Simulation: energy and power
# ---------------------------------------------------------------------------


def light_two_link(modes=2, stiffening=True, gravity=(0.0, 0.0)):
    return flexarm.Arm(
        [flexarm.Link(0.5, 0.2, 1.0, modes=modes), flexarm.Link(0.5, 0.2, 1.0, modes=modes)],
        [flexarm.Hub(0.0, 0.01), flexarm.Hub(0.1, 0.01)],
        flexarm.Payload(0.05, 1e-5),
        gravity,
        geometric_stiffening=stiffening,
    )


def test_energy_is_conserved_without_inputs():
    arm = light_two_link()
    q0 = np.zeros(arm.dof)
    q0[2:] = [0.01, -0.002, 0.008, 0.001]  # bent links, tips ~2 cm
    qd0 = np.zeros(arm.dof)
    qd0[:2] = [3.0, -2.0]  # fast enough for the axial forces to matter
    drifts = []
    for dt in (2e-4, 1e-4):
        run = flexarm.simulate(arm, [flexarm.Constant(0.0), flexarm.Constant(0.0)], t_end=0.5, dt=dt, q0=q0, qd0=qd0)
        E = run.energy.sum(axis=1)
        drifts.append(np.abs(E - E[0]).max() / E[0])
    assert drifts[1] < 1e-8
    assert drifts[0] / drifts[1] > 20  # RK4: energy error of order 4-5 in dt


def test_power_balance_with_torques_damping_and_gravity():
    arm = flexarm.Arm(
        [flexarm.Link(0.5, 0.2, 1.0, modes=2, damping_ratio=0.02), flexarm.Link(0.5, 0.2, 1.0, modes=2)],
        [flexarm.Hub(0.0, 0.01, 0.02), flexarm.Hub(0.1, 0.01, 0.01)],
        flexarm.Payload(0.05, 1e-5),
        (0.0, -9.81),
    )
    assert arm.geometric_stiffening
    run = flexarm.simulate(arm, [flexarm.Sine(0.2, 1.5), flexarm.Sine(0.05, 2.5, 0.3)], t_end=1.0, dt=5e-5)
    E = run.energy.sum(axis=1)
    D = arm.damping_matrix()
    n = arm.n_links
    power = np.einsum("ki,ki->k", run.qd[:, :n], run.tau) - np.einsum("ki,ij,kj->k", run.qd, D, run.qd)
    # trapezoidal ∫ power dt against the energy change
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(run.t))])
    scale = np.abs(run.energy).max()
    assert np.abs((E - E[0]) - work).max() < 1e-6 * scale


# ---------------------------------------------------------------------------
# The spin-up benchmark (Kane, Ryan & Banerjee 1987)
# ---------------------------------------------------------------------------


def spin_up_run(modes, stiffening):
    arm = flexarm.Arm([flexarm.Link(10.0, 1.2, 1.4e4, modes=modes)], [flexarm.Hub()], geometric_stiffening=stiffening)
    motion = flexarm.spin_up(6.0, 15.0, 30.0)
    return flexarm.track(arm, motion, 0.01, initial_modes="zero")


def test_spin_up_stays_bounded_and_converges_with_the_mode_count():
    peaks, late = [], []
    for m in (1, 2, 3, 4):
        run = spin_up_run(m, True)
        w = run.tip_deflections[:, 0]
        peaks.append(np.abs(w).max())
        late.append(np.abs(w[run.t > 20.0]).max())
    peaks = np.array(peaks)
    # about half a metre at the worst moment (measured 0.576 m), millimetres at constant speed
    assert np.all((peaks > 0.4) & (peaks < 0.8)), peaks
    assert np.all(np.array(late) < 0.01), late
    changes = np.abs(np.diff(peaks))
    assert changes[-1] < 1e-3 * peaks[-1] and changes[-1] < changes[0]  # 4 modes: converged to 1e-4


def test_linear_model_diverges_on_the_spin_up():
    run = spin_up_run(2, False)
    w = run.tip_deflections[:, 0]
    assert abs(w[np.argmin(abs(run.t - 10.0))]) > 10.0  # the issue measured −72 m at 10 s
    assert abs(w[np.argmin(abs(run.t - 20.0))]) > 1e10


def test_spin_up_profile_is_the_published_one():
    motion = flexarm.spin_up(6.0, 15.0, 30.0)
    t = np.array([0.0, 3.3, 7.5, 15.0, 22.0])
    om = np.array([np.asarray(motion.evaluate(v)[1]).reshape(-1)[0] for v in t])
    Ts, Ws = 15.0, 6.0
    expected = np.where(t < Ts, (Ws / Ts) * (t - (Ts / (2 * math.pi)) * np.sin(2 * math.pi * t / Ts)), Ws)
    np.testing.assert_allclose(om, expected, rtol=1e-6, atol=1e-9)
    with pytest.raises(ValueError, match="spin_up_time"):
        flexarm.spin_up(6.0, 0.0, 10.0)
    with pytest.raises(ValueError, match="other_angles"):
        flexarm.spin_up(6.0, 15.0, 10.0, joints=2, other_angles=[0.1, 0.2])


# ---------------------------------------------------------------------------
# Linearisation about any state
# ---------------------------------------------------------------------------


def test_pendulum_linearisation_is_the_closed_form():
    m, l, J, b = 1.3, 0.8, 0.02, 0.05
    arm = flexarm.Arm([flexarm.Link(l, m / l, 1.0, modes=0)], [flexarm.Hub(0.0, J, b)], gravity=(0.0, -9.81))
    I = m * l**2 / 3 + J
    for theta, rate in [(-0.4, 0.0), (1.1, 2.0)]:
        A, B = arm.linearize(q=[theta], qd=[rate])
        # U = m g (l/2) sin θ (gravity along −y, θ from the x axis): ∂G/∂θ = −m g (l/2) sin θ
        expected = np.array([[0.0, 1.0], [(m * 9.81 * l / 2) * math.sin(theta) / I, -b / I]])
        np.testing.assert_allclose(A, expected, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(B, [[0.0], [1.0 / I]], rtol=1e-14)


@pytest.mark.parametrize("stiffening", [False, True])
def test_linearisation_about_a_moving_state_matches_differences(stiffening):
    arm = light_two_link(2, stiffening, gravity=(0.3, -9.81))
    rng = np.random.default_rng(8)
    q = np.r_[rng.uniform(-2, 2, 2), 0.01 * rng.normal(size=4)]
    qd = np.r_[rng.normal(size=2) * 2, 0.1 * rng.normal(size=4)]
    tau = rng.normal(size=2) * 0.05
    A, B = arm.linearize(q=q, qd=qd, tau=tau)
    N = arm.dof

    def f(x, u):
        return np.r_[x[N:], arm.forward_dynamics(x[:N], x[N:], u)]

    x0 = np.r_[q, qd]
    h = 1e-5
    A_fd = np.array([(f(x0 + h * e, tau) - f(x0 - h * e, tau)) / (2 * h) for e in np.eye(2 * N)]).T
    B_fd = np.array([(f(x0, tau + h * e) - f(x0, tau - h * e)) / (2 * h) for e in np.eye(2)]).T
    np.testing.assert_allclose(A, A_fd, rtol=0, atol=1e-6 * np.abs(A).max())
    np.testing.assert_allclose(B, B_fd, rtol=0, atol=1e-6 * np.abs(B).max())


# ---------------------------------------------------------------------------
# The flag through the library
# ---------------------------------------------------------------------------


def test_flag_round_trips_through_files_dicts_and_pickles(tmp_path):
    for on in (True, False):
        arm = light_two_link(2, on)
        assert arm.geometric_stiffening is on
        assert pickle.loads(pickle.dumps(arm)).geometric_stiffening is on
        assert flexarm.Arm.from_dict(arm.to_dict()).geometric_stiffening is on
        path = tmp_path / f"arm_{on}.toml"
        text = arm.to_toml(path)
        # written as the one three-valued setting (docs/theory.md §19); the file reads back the same
        assert f"geometry = \"{'stiffened' if on else 'linear'}\"" in text
        assert flexarm.Arm.from_toml(path).geometric_stiffening is on
        assert arm.with_gravity((0.0, -9.81)).geometric_stiffening is on
    with pytest.raises(ValueError, match="geometric_stiffening"):
        flexarm.Arm([flexarm.Link(1, 1, 1)], [flexarm.Hub()], geometric_stiffening="yes")
    bad = tmp_path / "bad.toml"
    bad.write_text('geometric_stiffening = "no"\n[[links]]\nlength = 1.0\nmass_per_length = 1.0\nflexural_rigidity = 1.0\n')
    with pytest.raises(flexarm.ModelFileError, match="geometric_stiffening"):
        flexarm.load_model(bad)


def test_stiffening_is_a_sweepable_key():
    table = flexarm.sweep("deluca-siciliano-1991", {"geometric_stiffening": [False, True]},
                          metrics=["peak_tip_deflection[0]"], t_end=0.3, progress=False)
    assert list(table["geometric_stiffening"]) == [False, True]
    assert table["peak_tip_deflection[0]"].iloc[0] != table["peak_tip_deflection[0]"].iloc[1]


def test_cli_reports_the_model_and_linear_overrides_the_file():
    from click.testing import CliRunner

    from flexarm.cli import cli

    runner = CliRunner()
    default = runner.invoke(cli, ["frequencies", "deluca-siciliano-1991", "--spin", "3"])
    linear = runner.invoke(cli, ["--linear", "frequencies", "deluca-siciliano-1991", "--spin", "3"])
    assert default.exit_code == 0 and linear.exit_code == 0, (default.output, linear.output)
    assert "geometric stiffening" in default.output.splitlines()[0]
    assert "linear model" in linear.output.splitlines()[0]
    # the spinning frequencies differ between the two models, and match the API
    arm = flexarm.Arm.from_toml("deluca-siciliano-1991")
    for out, model in ((default.output, arm), (linear.output, arm.with_geometric_stiffening(False))):
        first_locked = float(out.splitlines()[2].split()[1])
        assert first_locked == pytest.approx(model.natural_frequencies(joints="locked", spin=3.0)[0], rel=1e-4)
    bad = runner.invoke(cli, ["frequencies", "deluca-siciliano-1991", "--spin", "nan"])
    assert bad.exit_code == 2 and "spin" in bad.output
