"""tip_inverse_dynamics through elastic joints (docs/theory.md §21.8). Every result is re-simulated
open loop with flexarm.simulate (DOPRI5, tight tolerances) on the *elastic* arm from the result's
initial state, with its motor torque tables: the C++ forward dynamics of motors, springs and links is
the independent check of the motor side (q_m = θ + e, k e + d ė = τ, τ_m = J_m r² q̈_m + b_m q̇_m + τ)
and of the exact time derivatives of the link torques it needs."""

import numpy as np
import pytest

ca = pytest.importorskip("casadi")

import flexarm as fa
from flexarm.optimal_control._tip_elastic import _joint_offset, rigid_joint_arm

from test_tip_inverse import check_rest_at_end, has_compiler


def soft_elastic_arm(damping=0.0, motor_friction=0.0, rotor="reduced"):
    """The soft two-link arm of test_tip_inverse (one mode per link, zero dynamics at ±150 1/s) on
    two elastic joints (joint modes near 5 and 20 Hz with the motors held)."""
    links = [fa.Link(length=0.5, mass_per_length=1.0, flexural_rigidity=20.0, modes=1) for _ in range(2)]
    joints = [fa.ElasticJoint(50.0, 1e-6, 100.0, damping, motor_friction, rotor),
              fa.ElasticJoint(30.0, 1e-6, 70.0, damping, motor_friction, rotor)]
    hubs = [fa.Hub(0.0, 0.01, 0.0, float("inf"), joints[0]), fa.Hub(0.5, 0.005, 0.0, float("inf"), joints[1])]
    return fa.Arm(links, hubs, fa.Payload(0.3, 1e-4))


def nonic_line(duration=1.0):
    return fa.line([0.75, 0.2], [0.65, 0.35], duration, time_scaling="nonic")


def check_re_simulation(arm, res, dt=1e-3, bound=1e-6):
    tr = res.simulate(arm, dt=dt, t_extra=0.2)
    dev = res.tip_deviation(tr)
    assert dev < bound, dev
    hub_rate, tip_speed = check_rest_at_end(arm, res, tr)
    after = tr.t >= res.t_end - res.t_start - 1e-12
    motor_rate = np.max(np.abs(tr.qd[after][:, [arm.motor_index(i) for i in arm.elastic_joints]]))
    assert hub_rate < 1e-6 and tip_speed < 1e-6 and motor_rate < 1e-6, (hub_rate, tip_speed, motor_rate)
    return tr, dev


@pytest.mark.parametrize("damping, motor_friction", [(0.0, 0.0), (0.05, 0.01)])
def test_exact_inversion_through_elastic_joints_re_simulated(damping, motor_friction):
    """The exact inversion of the links' side and the motor side on top: re-simulated, the tip stays
    within 1e-6 m of the path (measured 1.5e-9 m) and motors, links and tip come to rest."""
    arm = soft_elastic_arm(damping, motor_friction)
    path = nonic_line()
    res = fa.tip_inverse_dynamics(arm, path, tol=1e-6)
    assert res.stats["status"] == 0 and res.pre_actuation > 0 and res.post_actuation > 0
    assert res.q.shape[1] == arm.dof and res.x0.shape == (2 * arm.dof,)
    before = res.t < path.start_time  # non-causal, as with rigid joints
    assert np.max(np.abs(res.u[before] - res.u[0])) > 1e-3
    tr, dev = check_re_simulation(arm, res)
    # the re-simulated motor angles are those of the plan (the motor side is the elastic arm's)
    motors = [arm.motor_index(i) for i in arm.elastic_joints]
    qm_plan = np.column_stack([np.interp(tr.t + res.t_start, res.t, res.q[:, m]) for m in motors])
    assert np.max(np.abs(tr.q[:, motors] - qm_plan)) < 1e-6
    # the links' side is the rigid-joint arm's inversion: the link torques are its torques
    rigid = fa.tip_inverse_dynamics(rigid_joint_arm(arm), path, tol=1e-6)
    assert np.max(np.abs(res.link_torques - rigid.u)) < 1e-9 * np.max(np.abs(rigid.u))
    # the joint torsion carries the link torque: k (q_m − θ) + d (q̇_m − θ̇) = τ
    for i, m in zip(arm.elastic_joints, motors):
        j = arm.hubs[i].joint
        tors = j.stiffness * (res.q[:, m] - res.q[:, i]) + j.damping * (res.qd[:, m] - res.qd[:, i])
        assert np.max(np.abs(tors - res.link_torques[:, i])) < 1e-9 * np.max(np.abs(res.link_torques[:, i]))
    # the motors supply more than the link torque where they accelerate their rotors
    assert np.max(np.abs(res.u - res.link_torques)) > 1e-3 * np.max(np.abs(res.u))


def test_rigid_links_on_elastic_joints_follow_the_path():
    """Rigid links (0 modes): no zero dynamics, no pre- or post-actuation; Spong's motor torques from
    the exact derivatives of the rigid inverse dynamics, re-simulated on the elastic arm."""
    links = [fa.Link(length=0.5, mass_per_length=0.2, flexural_rigidity=1.0, modes=0) for _ in range(2)]
    joints = [fa.ElasticJoint(24.4, 1e-5, 100.0), fa.ElasticJoint(47.5, 2e-5, 50.0)]
    hubs = [fa.Hub(0.0, 0.1, 0.0, float("inf"), joints[0]), fa.Hub(1.0, 0.1, 0.0, float("inf"), joints[1])]
    arm = fa.Arm(links, hubs, fa.Payload(0.1, 5e-4))
    path = fa.line([0.8, 0.1], [0.5, 0.5], 1.5, time_scaling="nonic")
    res = fa.tip_inverse_dynamics(arm, path, dt=1e-4)
    assert res.pre_actuation == 0.0 and res.post_actuation == 0.0
    tr = res.simulate(arm, dt=1e-3)
    assert res.tip_deviation(tr) < 1e-6


def test_a_table_path_through_elastic_joints_is_a_degree_9_spline_at_rest_to_the_fourth_derivative():
    from flexarm.optimal_control._tip_inverse import _path_function

    times = np.linspace(0.0, 1.0, 8)
    points = np.column_stack([0.75 - 0.1 * times**2, 0.2 + 0.15 * np.sin(times)])
    t0, t1, f = _path_function((times, points), 4)
    ders = f(np.array([t0, 0.37, t1]), 4)
    assert np.allclose(f(times)[0], points, atol=1e-14)
    for d in ders[1:]:  # at rest at both ends up to the fourth derivative (C⁴ where the tip is held)
        assert np.max(np.abs(d[[0, 2]])) < 1e-9
    assert np.max(np.abs(ders[1][1])) > 0.01
    # the degree-9 spline's derivatives are its own: compare with central differences
    h = 1e-4
    p = [f(np.array([0.37 + k * h]))[0][0] for k in (-2, -1, 0, 1, 2)]
    assert np.allclose(ders[3][1], (p[4] - 2 * p[3] + 2 * p[1] - p[0]) / (2 * h**3), rtol=1e-4, atol=1e-6)


def test_the_joint_filter_is_exact_for_a_known_solution():
    """k e + d ė = τ with τ = sin(ωt), e(0) = 0: e = (k sin ωt − dω cos ωt + dω e^{−kt/d}) / (k² + d²ω²)."""
    k, d, w = 30.0, 0.05, 7.0
    t = np.linspace(0.0, 2.0, 4001)
    e = _joint_offset(t, np.sin(w * t), w * np.cos(w * t), k, d)
    exact = (k * np.sin(w * t) - d * w * np.cos(w * t) + d * w * np.exp(-k * t / d)) / (k**2 + d**2 * w**2)
    assert np.max(np.abs(e - exact)) < 1e-12


def test_deluca_elastic_joints_preset_regularised_re_simulated(tmp_path, monkeypatch):
    """The deluca-siciliano-elastic-joints preset (its decoupling matrix as ill-conditioned as the
    rigid-joint arm's): the regularised inversion of the whole arm with the motor torques as controls,
    re-simulated; the tip within 1e-6 m of the path (the issue's goal; measured 6.4e-8 m), at rest after the end."""
    monkeypatch.setenv("FLEXARM_CACHE_DIR", str(tmp_path))
    arm = fa.Arm.from_toml("deluca-siciliano-elastic-joints")
    path = fa.line([0.75, 0.2], [0.73, 0.22], 2.0, time_scaling="nonic")
    res = fa.tip_inverse_dynamics(arm, path, tol=1e-6, tip_scale=6.25e-6, pre_actuation=0.3, post_actuation=0.3,
                                  compiled=has_compiler())
    assert res.stats["method"] == "regularised" and res.stats["status"] == 0
    assert res.pre_actuation == 0.3 and res.post_actuation == 0.3 and res.q.shape[1] == arm.dof
    tr, dev = check_re_simulation(arm, res, dt=1e-4, bound=1e-6)  # measured 6.4e-8 m
    # the re-simulated joint torsions are the plan's link torques
    motors = [arm.motor_index(i) for i in arm.elastic_joints]
    k = np.array([arm.hubs[i].joint.stiffness for i in arm.elastic_joints])
    plan = np.column_stack([np.interp(tr.t + res.t_start, res.t, res.link_torques[:, i]) for i in range(2)])
    assert np.max(np.abs(k * (tr.q[:, motors] - tr.q[:, :2]) - plan)) < 1e-4 * np.max(np.abs(plan))


def test_bad_input_through_elastic_joints():
    arm = soft_elastic_arm()
    with pytest.raises(ValueError, match="nonic"):
        fa.tip_inverse_dynamics(arm, fa.line([0.75, 0.2], [0.65, 0.35], 1.0))  # quintic: C² only
    with pytest.raises(ValueError, match="rotor"):
        fa.tip_inverse_dynamics(soft_elastic_arm(rotor="complete"), nonic_line())
