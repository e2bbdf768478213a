"""The exact geometric level (docs/theory.md §19): exact tip rotation asin(w'(l))
and exact curvature w''/√(1 − w'²), against the independent reference of
reference.py (its own kinematics with asin, its own quadrature of the exact
bending energy, complex-step derivatives), energy and power balances in
simulation, the limits where nothing may change (δ = 0, the rotating beam),
bad input and the selection through the library."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

import flexarm
import reference as ref

CASES = {
    "1link-3": [(0.8, 1.3, 9.0, 3)],
    "2link-2-0": [(0.6, 1.1, 7.0, 2), (0.5, 0.9, 4.0, 0)],
    "2link-1-3": [(0.6, 1.1, 7.0, 1), (0.5, 0.9, 4.0, 3)],
    "3link-2-1-2": [(0.5, 1.2, 6.0, 2), (0.4, 1.0, 5.0, 1), (0.35, 0.8, 3.0, 2)],
}


def build(name, seed, geometry="exact", gravity=True):
    rng = np.random.default_rng(seed)
    links = CASES[name]
    n = len(links)
    hubs = [(rng.uniform(0.05, 1.0), rng.uniform(1e-3, 0.03)) for _ in range(n)]
    payload = (rng.uniform(0.05, 0.5), rng.uniform(1e-4, 5e-3))
    g = tuple(rng.normal(size=2) * 5.0) if gravity else (0.0, 0.0)
    arm = flexarm.Arm([flexarm.Link(l, r, e, modes=m, damping_ratio=0.01) for (l, r, e, m) in links],
                      [flexarm.Hub(mh, jh, 0.02) for mh, jh in hubs], flexarm.Payload(*payload), g, geometry=geometry)
    spec = ref.ArmSpec(
        lengths=[x[0] for x in links], rhos=[x[1] for x in links], rigidities=[x[2] for x in links],
        modes=[x[3] for x in links], hub_masses=[h[0] for h in hubs], hub_inertias=[h[1] for h in hubs],
        payload_mass=payload[0], payload_inertia=payload[1], gravity=g,
        shapes=[arm.modes(i).shape if links[i][3] else None for i in range(n)],
        geometric_stiffening=geometry != "linear", exact_geometry=geometry == "exact",
    )
    return arm, ref.ArmReference(spec)


def max_slope(arm, q, link):
    m = arm.mode_count(link)
    if not m:
        return 0.0
    x = np.linspace(0.0, arm.links[link].length, 401)
    return np.abs(q[arm.mode_index(link) + np.arange(m)] @ arm.modes(link).shape(x, 1)).max()


def state(arm, rng, slope=0.3):
    """θ anywhere; every flexible link bent to max |w'| = slope; rates O(1)."""
    N, n = arm.dof, arm.n_links
    q = np.r_[rng.uniform(-math.pi, math.pi, n), rng.normal(size=N - n)]
    qd = np.r_[rng.normal(size=n), np.zeros(N - n)]
    for i in range(n):
        m = arm.mode_count(i)
        if m:
            idx = arm.mode_index(i) + np.arange(m)
            q[idx] /= (1 + np.arange(m)) ** 1.5
            q[idx] *= slope / max_slope(arm, q, i)
            qd[idx] = 3.0 * q[idx] * rng.normal(size=m)
    return q, qd


def rel(a, b):
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b)


@pytest.fixture(params=list(CASES))
def case(request):
    return build(request.param, seed=list(CASES).index(request.param))


def test_dynamics_match_the_reference_at_tip_slopes_up_to_0_3(case):
    """M, h, G, the stiffness force, inverse dynamics and energy to 1e-10 (norm-wise)."""
    arm, r = case
    rng = np.random.default_rng(41)
    for slope in (0.1, 0.3):
        q, qd = state(arm, rng, slope)
        qdd = rng.normal(size=arm.dof)
        M, h, G = r.mass_matrix(q), r.coriolis_centrifugal(q, qd, rel=2e-3), r.gravity_forces(q)
        assert rel(arm.mass_matrix(q), M) < 1e-10  # measured ≤ 1e-14
        assert rel(arm.coriolis_centrifugal(q, qd), h) < 1e-10  # measured ≤ 4e-11 (the reference's differences)
        assert rel(arm.gravity_forces(q), G) < 1e-10
        f = r.stiffness_force(q)
        assert rel(arm.stiffness_force(q), f) < 1e-10  # measured ≤ 1e-14
        expected = M @ qdd + h + f + arm.damping_matrix() @ qd + G
        assert rel(arm.inverse_dynamics(q, qd, qdd), expected) < 1e-10
        T, U = arm.energy(q, qd)
        assert abs(T - r.kinetic_energy(q, qd)) <= 1e-10 * T
        U_ref = r.potential_energy(q)
        assert abs(U - U_ref) <= 1e-10 * (r.elastic_energy(q) + abs(r.gravity_energy(q)))
        # the curvature term is not negligible here: the test can tell the levels apart
        assert rel(arm.with_geometry("stiffened").stiffness_force(q), f) > 1e-4


def test_kinematics_match_the_reference(case):
    arm, r = case
    rng = np.random.default_rng(42)
    q, _ = state(arm, rng, 0.3)
    kin = r.kinematics(q)
    np.testing.assert_allclose(arm.link_angles(q), kin["alpha"], rtol=0, atol=1e-14)
    np.testing.assert_allclose(arm.joint_positions(q), kin["r"], rtol=0, atol=1e-14)
    for i in range(arm.n_links):
        x = np.linspace(0.0, arm.links[i].length, 7)
        np.testing.assert_allclose(arm.point_position(q, i, x), r.point_position(q, i, x), rtol=0, atol=1e-14)
    # the next frame turns by asin(w'(l)), not w'(l): differs from the stiffened level
    if arm.n_links > 1 and arm.mode_count(0):
        s = arm.modes(0).tip_slope @ q[arm.mode_index(0):arm.mode_index(0) + arm.mode_count(0)]
        a = arm.link_angles(q)
        assert a[1] - a[0] - q[1] == pytest.approx(math.asin(s), abs=1e-14)


def test_tangent_stiffness_and_linearisation(case):
    arm, r = case
    rng = np.random.default_rng(43)
    q, qd = state(arm, rng, 0.3)
    Kt = arm.tangent_stiffness(q)
    assert rel(Kt, r.tangent_stiffness(q, rel=2e-3)) < 1e-10  # measured ≤ 6e-14
    np.testing.assert_allclose(Kt, Kt.T, rtol=0, atol=1e-13 * np.abs(Kt).max())
    # the exact derivatives (dual numbers) carry the same stiffness: A against differences
    tau = rng.normal(size=arm.n_links) * 0.1
    A, _ = arm.linearize(q=q, qd=qd, tau=tau)
    N = arm.dof
    x0 = np.r_[q, qd]
    f = lambda x: np.r_[x[N:], arm.forward_dynamics(x[:N], x[N:], tau)]  # noqa: E731
    eps = 1e-6
    A_fd = np.array([(f(x0 + eps * e) - f(x0 - eps * e)) / (2 * eps) for e in np.eye(2 * N)]).T
    assert rel(A, A_fd) < 1e-6


def test_straight_arm_changes_nothing():
    """At δ = 0: M, the link and arm frequencies are those of the other levels."""
    exact = flexarm.Arm.from_toml("deluca-siciliano-1991").with_geometry("exact")
    stiff = exact.with_geometry("stiffened")
    q = np.zeros(exact.dof)
    q[:exact.n_links] = [0.3, -1.2]
    np.testing.assert_array_equal(exact.mass_matrix(q), stiff.mass_matrix(q))
    np.testing.assert_array_equal(exact.tangent_stiffness(q), stiff.stiffness_matrix())
    for joints in ("locked", "free"):
        np.testing.assert_allclose(exact.natural_frequencies(joints=joints), stiff.natural_frequencies(joints=joints),
                                   rtol=1e-14)
    # De Luca & Siciliano (1991): link frequencies 0.48, 1.80 and 2.18, 15.91 Hz
    for i, published in enumerate([(0.48, 1.80), (2.18, 15.91)]):
        np.testing.assert_allclose(exact.modes(i).frequency_hz, published, atol=0.006)


@pytest.mark.parametrize("gamma, published", [(2, 3.6218), (6, 4.2631), (10, 5.0489)])
def test_rotating_beam_table_holds_at_the_exact_level(gamma, published):
    # Hamza-Cherif & Houmat (2004), Table 2: first in-plane ω̄ of a spinning cantilever
    arm = flexarm.Arm([flexarm.Link(1.0, 1.0, 1.0, modes=8)], [flexarm.Hub()], geometry="exact")
    w = 2 * math.pi * arm.natural_frequencies(joints="locked", spin=gamma)[0]
    assert abs(w / published - 1) < 3e-4


def light_arm(modes=2, geometry="exact", **kw):
    return flexarm.Arm([flexarm.Link(0.5, 0.2, 1.0, modes=modes, **kw)] * 2,
                       [flexarm.Hub(0.0, 0.01), flexarm.Hub(0.1, 0.01)], flexarm.Payload(0.05, 1e-5),
                       geometry=geometry)


def test_energy_is_conserved_without_inputs():
    arm = light_arm(3)
    q0 = np.zeros(arm.dof)
    q0[2:] = [0.04, -0.004, 0.001, 0.03, 0.002, -0.001]  # tip slopes ~0.15
    qd0 = np.zeros(arm.dof)
    qd0[:2] = [3.0, -2.0]
    for rtol in (1e-8, 1e-10):
        run = flexarm.simulate(arm, [flexarm.Constant(0.0)] * 2, t_end=0.5, dt=1e-3, q0=q0, qd0=qd0,
                               method="dopri5", rtol=rtol, atol=rtol * 1e-2)
        E = run.energy.sum(axis=1)
        assert np.abs(E - E[0]).max() < 30 * rtol * E[0], rtol  # DOPRI5 to its tolerance


def test_power_balance_with_torques_damping_and_gravity():
    arm = light_arm(2, damping_ratio=0.02).with_gravity((0.0, -9.81))
    run = flexarm.simulate(arm, [flexarm.Sine(0.2, 1.5), flexarm.Sine(0.05, 2.5, 0.3)], t_end=1.0, dt=2e-3,
                           method="dopri5", rtol=1e-10, atol=1e-12)
    E = run.energy.sum(axis=1)
    D = arm.damping_matrix()
    n = arm.n_links
    # the power at the output times; the dense output is fine enough for Simpson's rule
    power = np.einsum("ki,ki->k", run.qd[:, :n], run.tau) - np.einsum("ki,ij,kj->k", run.qd, D, run.qd)
    from scipy.integrate import cumulative_simpson

    work = np.r_[0.0, cumulative_simpson(power, x=run.t)]
    assert np.abs((E - E[0]) - work).max() < 1e-7 * np.abs(run.energy).max()


def test_slope_of_one_is_refused_naming_the_link_and_the_time():
    arm = light_arm(2)
    q = np.zeros(arm.dof)
    q[4] = 1.2 / arm.modes(1).tip_slope[0]  # link 1 tip slope 1.2
    for call in (lambda: arm.forward_dynamics(q, 0 * q, [0, 0]), lambda: arm.energy(q, 0 * q),
                 lambda: arm.stiffness_force(q), lambda: arm.mass_matrix(q), lambda: arm.tangent_stiffness(q)):
        with pytest.raises(ValueError, match=r"link 1: the slope w'\(x\) = [\d.]+"):
            call()
    # during a run: a torque that folds the links over
    with pytest.raises(ValueError, match=r"at t = [\d.e-]+ s: link \d: the slope") as err:
        flexarm.simulate(arm, [flexarm.Constant(5.0), flexarm.Constant(-5.0)], t_end=3.0, dt=1e-4)
    assert "nan" not in str(err.value).lower()


def test_geometry_through_the_library(tmp_path):
    for g in ("linear", "stiffened", "exact"):
        arm = light_arm(2, g)
        assert arm.geometry == g and arm.geometric_stiffening is (g != "linear")
        assert pickle.loads(pickle.dumps(arm)).geometry == g
        assert flexarm.Arm.from_dict(arm.to_dict()).geometry == g
        text = arm.to_toml(tmp_path / f"{g}.toml")
        assert f'geometry = "{g}"' in text
        assert flexarm.Arm.from_toml(tmp_path / f"{g}.toml").geometry == g
        assert arm.with_gravity((0.0, -9.81)).geometry == g
        assert repr(arm).endswith(f"geometry={g!r})")
    assert light_arm(2, "exact").curvature_points == [32, 48]  # panels of 16 points from each link's highest λ
    # the earlier spelling
    assert flexarm.Arm([flexarm.Link(1, 1, 1)], [flexarm.Hub()], geometric_stiffening=False).geometry == "linear"
    assert flexarm.Arm([flexarm.Link(1, 1, 1)], [flexarm.Hub()], geometric_stiffening=True).geometry == "stiffened"
    with pytest.raises(ValueError, match="geometry"):
        flexarm.Arm([flexarm.Link(1, 1, 1)], [flexarm.Hub()], geometry="curved")
    with pytest.raises(ValueError, match="contradicts"):
        flexarm.Arm([flexarm.Link(1, 1, 1)], [flexarm.Hub()], geometric_stiffening=False, geometry="exact")
    bad = tmp_path / "bad.toml"
    body = '[[links]]\nlength = 1.0\nmass_per_length = 1.0\nflexural_rigidity = 1.0\n'
    bad.write_text('geometry = "curved"\n' + body)
    with pytest.raises(flexarm.ModelFileError, match="geometry"):
        flexarm.load_model(bad)
    bad.write_text('geometry = "exact"\ngeometric_stiffening = false\n' + body)
    with pytest.raises(flexarm.ModelFileError, match="geometric_stiffening"):
        flexarm.load_model(bad)
    old = tmp_path / "old.toml"
    old.write_text("geometric_stiffening = false\n" + body)
    assert flexarm.load_model(old).arm.geometry == "linear"


def test_geometry_is_a_sweepable_key_and_a_cli_option():
    table = flexarm.sweep("deluca-siciliano-1991", {"geometry": ["linear", "stiffened", "exact"]},
                          metrics=["peak_tip_deflection[0]"], t_end=0.3, progress=False)
    assert list(table["geometry"]) == ["linear", "stiffened", "exact"]
    assert table["error"].isna().all() if "error" in table else True
    from click.testing import CliRunner

    from flexarm.cli import cli

    runner = CliRunner()
    out = runner.invoke(cli, ["--geometry", "exact", "frequencies", "deluca-siciliano-1991"])
    assert out.exit_code == 0, out.output
    assert "exact geometry" in out.output
    bad = runner.invoke(cli, ["--geometry", "exact", "--linear", "frequencies", "deluca-siciliano-1991"])
    assert bad.exit_code != 0 and "contradicts" in bad.output


def test_curvature_quadrature_error_is_below_1e_12_of_the_bending_energy():
    """The run-time rule against a rule with 8 times the points (docs/theory.md §19)."""
    rng = np.random.default_rng(44)
    for m in (1, 2, 4, 8, 12):
        arm = flexarm.Arm([flexarm.Link(0.5, 0.2, 1.0, modes=m)], [flexarm.Hub()], flexarm.Payload(0.05, 1e-5),
                          geometry="exact")
        lm = arm.modes(0)
        P = 8 * max(2, math.ceil(lm.lam[-1] / 2))
        xg, wg = np.polynomial.legendre.leggauss(40)
        x = np.concatenate([0.5 / P * (p + 0.5 * (xg + 1)) for p in range(P)])
        w = np.concatenate([0.25 / P * wg] * P)
        p1, p2 = lm.shape(x, 1), lm.shape(x, 2)
        for slope in (0.3, 0.5):
            q = np.r_[0.0, rng.normal(size=m) / (1 + np.arange(m)) ** 1.5]
            q[1:] *= slope / max_slope(arm, q, 0)
            b, a = q[1:] @ p1, q[1:] @ p2
            U_ref = 0.5 * np.sum(w * a * a / (1 - b * b))
            assert abs(arm.energy(q, 0 * q)[1] - U_ref) <= 1e-12 * U_ref, (m, slope)


def test_a_slope_of_one_between_the_quadrature_nodes_is_refused():
    # One link, two modes: this δ has |w'| up to 1.002 around x = 0.2 m but below 1 at every
    # quadrature node (1 − w'² >= 2e-3 there), so it was accepted with an energy that is no converged
    # number (the integrand 1/(1 − w'²) is singular inside the link). Independent check of the
    # slope: the mode shapes' derivatives on a fine grid.
    arm = flexarm.Arm([flexarm.Link(0.6, 1.1, 7.0, modes=2)], [flexarm.Hub(0.0, 0.01)], flexarm.Payload(0.15, 2e-3),
                      geometry="exact")
    delta = np.array([-0.18890127, 0.09087348])
    x = np.linspace(0.0, 0.6, 20001)
    slope = delta @ arm.modes(0).shape(x, 1)
    assert 1.0 < np.abs(slope).max() < 1.003
    q, qd = np.r_[0.0, delta], np.zeros(3)
    for call in (lambda: arm.energy(q, qd), lambda: arm.stiffness_force(q),
                 lambda: arm.forward_dynamics(q, qd, [0.0]), lambda: arm.inverse_dynamics(q, qd, np.zeros(3)),
                 lambda: arm.linearize(q, qd)):
        with pytest.raises(ValueError, match=r"link 0: the slope w'\(x\) = -1\.00\d+ at x = 0\.1\d+ m"):
            call()
    inside = 0.99 / np.abs(slope).max()  # the same shape scaled below |w'| = 1 everywhere: accepted
    T, U = arm.energy(np.r_[0.0, inside * delta], qd)
    assert np.isfinite(U) and U > 0
