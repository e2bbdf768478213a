"""tip_inverse_dynamics: the torques are re-simulated open loop with flexarm.simulate (DOPRI5, tight
tolerances) from the result's initial state, and the deflected end effector is compared with the
path; the rigid-link limit is checked against the library's rigid inverse kinematics and C++
inverse dynamics (a second method)."""

import os

import numpy as np
import pytest

ca = pytest.importorskip("casadi")

import flexarm as fa


def deluca():
    return fa.Arm.from_toml("deluca-siciliano-1991")


def check_rest_at_end(arm, res, tr):
    """The largest hub rate and tip speed [rad/s, m/s] of the re-simulation from the end of
    post-actuation on (`tr` simulated with t_extra > 0: the torques then hold `res.hold`): the arm
    reaches rest and stays there."""
    n = arm.n_links
    after = tr.t >= res.t_end - res.t_start - 1e-12
    assert np.count_nonzero(after) > 10  # simulated past t_end
    tip_v = np.diff(tr.end_effector[after], axis=0) / np.diff(tr.t[after])[:, None]
    return np.max(np.abs(tr.qd[after, :n])), np.max(np.abs(tip_v))


def test_rigid_links_are_rigid_inverse_kinematics_and_inverse_dynamics():
    links = [fa.Link(length=0.5, mass_per_length=0.2, flexural_rigidity=1.0, modes=0) for _ in range(2)]
    arm = fa.Arm(links, [fa.Hub(0.0, 0.1), fa.Hub(1.0, 0.1)], fa.Payload(0.1, 5e-4))
    path = fa.line([0.8, 0.1], [0.5, 0.5], 1.5)
    res = fa.tip_inverse_dynamics(arm, path, dt=1e-3)
    assert res.pre_actuation == 0.0 and res.post_actuation == 0.0
    th, thd, thdd = fa.two_link_ik_motion(0.5, 0.5, *path.evaluate(res.t), "down")
    tau = np.array([arm.inverse_dynamics(a, b, c) for a, b, c in zip(th, thd, thdd)])
    assert np.max(np.abs(res.q - th)) < 1e-10
    assert np.max(np.abs(res.u - tau)) < 1e-9 * np.max(np.abs(tau))
    assert np.max(res.tip_error) < 1e-12


def check_exact_inversion(arm, path, res, dt):
    """The checks every exact (stable) inversion meets, re-simulated open loop by DOPRI5 from x0 with
    the returned torque tables at output spacing dt: zero dynamics with eigenvalues in both half
    planes (the reason for the non-causal form), pre-actuation from the slowest zero and torques
    before the path starts, the tip within 1e-6 m of the path, at rest after the end. Returns the
    re-simulation and the tip's deviation."""
    assert res.stats["status"] == 0 and res.stats.get("method") is None
    assert np.any(res.eigenvalues.real > 0) and np.any(res.eigenvalues.real < 0)
    sigma = np.min(np.abs(res.eigenvalues.real))
    assert np.isclose(res.pre_actuation, np.log(1e10) / sigma) and res.post_actuation > 0
    before = res.t < path.start_time  # non-causal: the torques move before the path starts
    assert np.max(np.abs(res.u[before] - res.u[0])) > 1e-3
    tr = res.simulate(arm, dt=dt, t_extra=0.2)
    dev = res.tip_deviation(tr)
    assert dev < 1e-6, dev
    hub_rate, tip_speed = check_rest_at_end(arm, res, tr)
    assert hub_rate < 1e-6 and tip_speed < 1e-6, (hub_rate, tip_speed)
    return tr, dev


def soft_arm():
    """Two 0.5 m links of EI = 20 N m², one mode each: zero dynamics at ±150 1/s, a solve of seconds."""
    links = [fa.Link(length=0.5, mass_per_length=1.0, flexural_rigidity=20.0, modes=1) for _ in range(2)]
    return fa.Arm(links, [fa.Hub(0.0, 0.01), fa.Hub(0.5, 0.005)], fa.Payload(0.3, 1e-4))


@pytest.fixture(scope="module")
def soft_line():
    arm, path = soft_arm(), fa.line([0.75, 0.2], [0.65, 0.35], 1.0)
    return arm, path, fa.tip_inverse_dynamics(arm, path, tol=1e-6)


def test_soft_arm_line_re_simulated_tip_stays_on_the_path_and_the_arm_comes_to_rest(soft_line):
    """The fast check (seconds): exact inversion of a soft two-mode arm, re-simulated open loop by DOPRI5
    from x0 with the returned torque tables; the tip within 1e-6 m of the path, at rest afterwards."""
    arm, path, res = soft_line
    tr, dev = check_exact_inversion(arm, path, res, 1e-3)
    hub_rate = check_rest_at_end(arm, res, tr)[0]
    # the torque tables' linear interpolation is what is left: 4x coarser tables ring ~16x more
    s, N = res.t - res.t_start, arm.dof
    coarse = fa.simulate(arm, [fa.Table(s[::4], res.u[::4, i]) for i in range(2)], s[-1] + 0.2, 1e-3, q0=res.x0[:N],
                         qd0=res.x0[N:], method="dopri5", rtol=1e-12, atol=1e-14)
    assert check_rest_at_end(arm, res, coarse)[0] > 4 * hub_rate
    tk = fa.track(arm, fa.joint_trajectory_from_path(path, arm, 1e-3), 1e-3)
    assert np.max(tk.deviation_norm) > 1e4 * dev


def test_soft_arm_regularised_inversion_is_near_the_exact_one_and_rests_at_the_end(soft_line):
    """The fast check of the regularised method (docs/theory.md §20.1), on an arm where the exact
    inversion exists (a second method): re-simulated open loop, the tip within ~σ_y/100 of the path,
    the torques within a few per cent of the exact inversion's along the path, at rest afterwards."""
    arm, path, exact = soft_line
    res = fa.tip_inverse_dynamics(arm, path, tol=1e-6, method="regularised", tip_scale=1e-4)
    assert res.stats["method"] == "regularised" and res.stats["status"] == 0
    tr = res.simulate(arm, dt=1e-3, t_extra=0.2)
    dev = res.tip_deviation(tr)
    assert dev < 1.5e-6, dev  # measured 8.5e-7 m
    assert abs(dev - res.stats["plan_tip_error"]) < 0.2 * dev  # the plan's own bias, not a re-simulation drift
    hub_rate, tip_speed = check_rest_at_end(arm, res, tr)
    assert hub_rate < 1e-6 and tip_speed < 1e-6, (hub_rate, tip_speed)
    inside = (res.t >= path.start_time) & (res.t <= path.end_time)
    ue = np.column_stack([np.interp(res.t[inside], exact.t, exact.u[:, i]) for i in range(2)])
    assert np.max(np.abs(res.u[inside] - ue)) < 0.05 * np.max(np.abs(ue))  # measured 2.7 %
    tk = fa.track(arm, fa.joint_trajectory_from_path(path, arm, 1e-3), 1e-3)
    assert np.max(tk.deviation_norm) > 1e3 * dev


@pytest.fixture(scope="module")
def steel_line():
    """The line of docs/study.md: (0.5, 0) m to (0.699, 0) m and back in 2 s, quintic per leg."""
    arm = fa.Arm.from_toml("steel-two-link")
    path = fa.out_and_back([0.5, 0.0], [0.699, 0.0], 2.0)
    return arm, path, fa.tip_inverse_dynamics(arm, path, tol=1e-6)


def test_steel_line_re_simulated_tip_stays_on_the_path(steel_line):
    arm, path, res = steel_line
    tr, dev = check_exact_inversion(arm, path, res, 1e-4)
    # track() prescribes the rigid inverse kinematics: its deflected tip leaves the path by ~0.07 mm
    tk = fa.track(arm, fa.joint_trajectory_from_path(path, arm, 2e-4), 2e-4)
    assert np.max(tk.deviation_norm) > 5e-5 > 100 * dev


def has_compiler():
    import shutil

    return bool(os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc"))


def test_deluca_line_regularised_re_simulated_tip_stays_near_the_path(tmp_path, monkeypatch):
    """The De Luca arm (decoupling matrix condition ~5e5): the regularised inversion (docs/theory.md
    §20.1), re-simulated open loop by DOPRI5 from x0, on the 2.8 cm line (0.75, 0.2) − (0.73, 0.22) in
    2 s; measured 9.7e-7 m (the 1 s line needs σ_y = 2.5e-5 m for 9.8e-6 m, 33 000 nodes)."""
    monkeypatch.setenv("FLEXARM_CACHE_DIR", str(tmp_path))  # compiled here, not into the user's cache
    arm = deluca()
    path = fa.line([0.75, 0.2], [0.73, 0.22], 2.0)
    res = fa.tip_inverse_dynamics(arm, path, tol=1e-6, tip_scale=3.125e-6, pre_actuation=0.3, post_actuation=0.3,
                                  compiled=has_compiler())
    assert res.stats["method"] == "regularised" and res.stats["status"] == 0
    assert res.pre_actuation == 0.3 and res.post_actuation == 0.3
    before = res.t < path.start_time  # non-causal: the torques move before the path starts
    assert np.max(np.abs(res.u[before] - res.u[0])) > 1e-4
    tr = res.simulate(arm, dt=1e-4, t_extra=0.2)
    dev = res.tip_deviation(tr)
    assert dev < 1.5e-6, dev  # the bound 1e-5 m, its goal 1e-6 m
    hub_rate, tip_speed = check_rest_at_end(arm, res, tr)
    assert hub_rate < 1e-6 and tip_speed < 1e-6, (hub_rate, tip_speed)
    # the window's last torque is not the holding one (held instead, the arm drifts off: 1e-2 rad/s)
    assert np.max(np.abs(res.u[-1] - res.hold)) > 1e-4
    # track() with the rigid inverse kinematics leaves the path by far more on this arm
    tk = fa.track(arm, fa.joint_trajectory_from_path(path, arm, 2e-4), 2e-4)
    assert np.max(tk.deviation_norm) > 1000 * dev


def test_the_exact_inversion_of_an_ill_posed_case_is_an_error():
    arm = deluca()  # EI = 1 N m²: both torques accelerate the tip almost along one direction
    with pytest.raises(fa.PlanningError, match="decoupling matrix.*regularised"):
        fa.tip_inverse_dynamics(arm, fa.line([0.8, 0.1], [0.7, 0.3], 3.0), tol=1e-4, method="exact")
    # allowed past the check, the solver diverges and says so
    with pytest.raises(fa.PlanningError, match="diverged"):  # even on a 2.8 cm line
        fa.tip_inverse_dynamics(arm, fa.line([0.8, 0.1], [0.78, 0.12], 1.0), tol=1e-4, max_condition=1e8,
                                method="exact")


def test_bad_input():
    arm = deluca()
    with pytest.raises(ValueError, match="path"):
        fa.tip_inverse_dynamics(arm, "line")
    with pytest.raises(ValueError, match="dt"):
        fa.tip_inverse_dynamics(arm, fa.line([0.8, 0.1], [0.6, 0.45], 2.0), dt=0.0)
    three = fa.Arm.from_toml("three-link-aluminium")
    with pytest.raises(ValueError, match="two joints"):
        fa.tip_inverse_dynamics(three, fa.line([0.3, 0.1], [0.3, 0.3], 1.0))
    with pytest.raises(ValueError, match="nonic"):  # through elastic joints the path must be C⁴
        fa.tip_inverse_dynamics(fa.Arm.from_toml("deluca-siciliano-elastic-joints"), fa.line([0.8, 0.1], [0.7, 0.3], 1.0))
    with pytest.raises(ValueError, match="method"):
        fa.tip_inverse_dynamics(arm, fa.line([0.8, 0.1], [0.6, 0.45], 2.0), method="magic")
    with pytest.raises(ValueError, match="compiled"):
        fa.tip_inverse_dynamics(arm, fa.line([0.8, 0.1], [0.6, 0.45], 2.0), compiled="yes")
    with pytest.raises(ValueError, match="reach"):
        fa.tip_inverse_dynamics(arm, fa.line([0.8, 0.1], [1.2, 0.1], 1.0))


def test_a_table_path_is_a_quintic_spline_at_rest_at_both_ends():
    from scipy.interpolate import make_interp_spline

    links = [fa.Link(length=0.5, mass_per_length=0.2, flexural_rigidity=1.0, modes=0) for _ in range(2)]
    arm = fa.Arm(links, [fa.Hub(0.0, 0.1), fa.Hub(1.0, 0.1)], fa.Payload(0.1, 5e-4))
    times = np.linspace(0.0, 2.0, 9)
    points = np.column_stack([0.8 - 0.1 * np.sin(np.pi * times / 2) ** 2, 0.1 + 0.2 * times / 2])
    res = fa.tip_inverse_dynamics(arm, (times, points), dt=1e-3)
    rest = [(1, np.zeros(2)), (2, np.zeros(2))]
    spl = make_interp_spline(times, points, k=5, bc_type=(rest, rest))
    th, thd, thdd = fa.two_link_ik_motion(0.5, 0.5, spl(res.t), spl(res.t, 1), spl(res.t, 2), "down")
    tau = np.array([arm.inverse_dynamics(a, b, c) for a, b, c in zip(th, thd, thdd)])
    assert np.max(np.abs(res.u - tau)) < 1e-9 * np.max(np.abs(tau))
    assert np.allclose(res.qd[[0, -1]], 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="6 points"):
        fa.tip_inverse_dynamics(arm, (times[:4], points[:4]))


@pytest.mark.skipif(not has_compiler(), reason="needs a C compiler (cc, gcc or $CC)")
def test_compiled_optimality_system_is_the_virtual_machines(tmp_path, monkeypatch):
    """compiled=True: the regularised method's right-hand side and Jacobian from C equal CasADi's own
    evaluation of the same graph, and a second build reuses the cached library."""
    import shutil

    from flexarm.optimal_control._tip_inverse import _path_function
    from flexarm.optimal_control._tip_regularised import _Hamiltonian

    if not (os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")):
        pytest.skip("no C compiler")
    monkeypatch.setenv("FLEXARM_CACHE_DIR", str(tmp_path))
    arm = soft_arm()
    fn = _path_function(fa.line([0.75, 0.2], [0.65, 0.35], 1.0))[2]
    hams = []
    for compiled in (False, True, True):
        ham = _Hamiltonian(arm, fn, "down")
        ham.build(compiled)
        ham.scales(5e-5, 0.3)
        hams.append(ham)
    assert len(list((tmp_path / "casadi").glob("*.so"))) == 3  # rhs, Jacobian, controls; built once
    rng = np.random.default_rng(1)
    t, z = np.linspace(0.0, 1.0, 50), 0.1 * rng.standard_normal((4 * arm.dof, 50))
    for ham in hams[1:]:
        assert np.allclose(ham.jac(t, z), hams[0].jac(t, z), rtol=1e-12, atol=0)
        assert np.allclose(ham.rhs(t, z), hams[0].rhs(t, z), rtol=1e-12, atol=0)
