"""Task-space paths, time scalings, joint trajectories and inverse kinematics."""

import numpy as np
import pytest

import flexarm
from flexarm import trajectories as tj

L0, L1 = 0.3, 0.4


@pytest.mark.parametrize("kind", ["cubic", "quintic", "nonic", "trapezoidal"])
def test_time_scaling_rest_to_rest_and_derivatives(kind):
    tau = np.linspace(0.0, 1.0, 2001)
    s, sd, sdd = tj.time_scaling(kind, tau, blend=0.2)
    assert s[0] == pytest.approx(0.0, abs=1e-15) and s[-1] == pytest.approx(1.0, abs=1e-14)
    assert sd[0] == pytest.approx(0.0, abs=1e-14) and sd[-1] == pytest.approx(0.0, abs=1e-12)
    # Derivatives agree with central differences of s (to h·a/2 at the trapezoid's acceleration jumps).
    h = tau[1] - tau[0]
    np.testing.assert_allclose(np.gradient(s, h)[5:-5], sd[5:-5], atol=1e-3 if kind == "trapezoidal" else 2e-5)
    np.testing.assert_allclose(np.trapezoid(sdd, tau), sd[-1] - sd[0], atol=1e-2 if kind == "trapezoidal" else 1e-3)
    assert np.all(np.diff(s) >= -1e-15)


def test_nonic_scaling_is_c4_with_exact_derivatives():
    """The nonic scaling's first four derivatives vanish at both ends (a C⁴ path where it is held) and
    are the derivatives of s: the joint trajectory's rest-to-rest nonic profile (C++) at the same τ, and
    central differences."""
    tau = np.linspace(0.0, 1.0, 1001)
    ders = tj.time_scaling_derivatives("nonic", tau, 5)
    near = tj.time_scaling_derivatives("nonic", np.array([1e-7, 1 - 1e-7]), 4)
    for k in range(1, 5):  # |dᵏs/dτᵏ| ≤ C ε^(5−k) within ε of the ends
        assert np.max(np.abs(near[k])) < 2e-3 * 1e-7 ** (4 - k), (k, near[k])
    assert abs(ders[5][1]) > 1.0  # the fifth derivative does not vanish: exactly C⁴
    h = tau[1] - tau[0]
    for k in range(1, 5):
        np.testing.assert_allclose(np.gradient(ders[k - 1], h)[3:-3], ders[k][3:-3], rtol=0, atol=2e-3 * 10**k)
    jt = tj.joint_rest_to_rest([0.0], [1.0], 1.0, profile="nonic")
    for k in range(3):
        np.testing.assert_allclose(np.ravel(jt.evaluate(0.37)[k]), ders[k][370], atol=1e-11)
    path = tj.line((0.5, 0.0), (0.6, 0.1), 2.0, time_scaling="nonic")
    assert path.continuity == 4 and tj.line((0, 0), (1, 0), 1.0).continuity == 2
    p, v, a, j, s = path.derivatives(np.linspace(0, 2, 5), 4)
    np.testing.assert_allclose(p, path.evaluate(np.linspace(0, 2, 5))[0], atol=1e-15)
    np.testing.assert_allclose(j[2], np.array([0.1, 0.1]) * ders[3][500] / 8, atol=1e-12)
    with pytest.raises(ValueError, match="nonic"):
        tj.time_scaling_derivatives("trapezoidal", tau, 3)


def test_time_scaling_bad_input():
    with pytest.raises(ValueError, match="time_scaling"):
        tj.line((0, 0), (1, 0), 1.0, time_scaling="septic")
    with pytest.raises(ValueError, match="blend"):
        tj.time_scaling("trapezoidal", 0.5, blend=0.7)


def test_line_path_positions_velocities_accelerations():
    path = tj.line((0.5, 0.0), (0.6, 0.1), 2.0, time_scaling="quintic")
    t = np.linspace(0, 2, 401)
    p, v, a = path.evaluate(t)
    np.testing.assert_allclose(p[0], [0.5, 0.0], atol=1e-15)
    np.testing.assert_allclose(p[-1], [0.6, 0.1], atol=1e-15)
    # On the straight line: p − start is parallel to the direction.
    d = np.array([0.1, 0.1]) / np.sqrt(0.02)
    np.testing.assert_allclose((p - [0.5, 0.0]) @ np.array([-d[1], d[0]]), 0.0, atol=1e-15)
    np.testing.assert_allclose(np.gradient(p[:, 0], t)[2:-2], v[2:-2, 0], atol=1e-5)
    np.testing.assert_allclose(np.gradient(v[:, 1], t)[2:-2], a[2:-2, 1], atol=1e-4)


def test_piecewise_linear_via_points_stop_at_each_point():
    pts = [(0.5, 0.0), (0.55, 0.1), (0.4, 0.2), (0.5, 0.0)]
    path = tj.piecewise_linear(pts, durations=[0.5, 1.0, 0.5], time_scaling="trapezoidal", blend=0.3)
    np.testing.assert_allclose(path.times, [0.0, 0.5, 1.5, 2.0])
    p, v, _ = path.evaluate(path.times)
    np.testing.assert_allclose(p, pts, atol=1e-15)
    np.testing.assert_allclose(v, 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="durations"):
        tj.piecewise_linear(pts, durations=[0.5, -1.0, 0.5])
    with pytest.raises(ValueError, match="times"):
        tj.piecewise_linear(pts, times=[0.0, 1.0, 0.5, 2.0])
    with pytest.raises(ValueError, match="points"):
        tj.piecewise_linear([(0, 0, 0), (1, 1, 1)], durations=1.0)


@pytest.mark.parametrize("elbow", ["up", "down"])
def test_two_link_ik_round_trip(elbow):
    rng = np.random.default_rng(3)
    r = rng.uniform(0.12, 0.69, 50)
    phi = rng.uniform(-np.pi, np.pi, 50)
    targets = np.column_stack([r * np.cos(phi), r * np.sin(phi)])
    th = flexarm.two_link_ik(L0, L1, targets, elbow)
    assert th.shape == (50, 2)
    assert np.all(th[:, 1] >= 0) if elbow == "down" else np.all(th[:, 1] <= 0)
    for k in range(50):
        np.testing.assert_allclose(flexarm.rigid_end_effector([L0, L1], th[k]), targets[k], atol=1e-14)


def test_two_link_ik_out_of_reach_names_target():
    with pytest.raises(ValueError, match=r"target = \(0\.8"):
        flexarm.two_link_ik(L0, L1, [0.8, 0.0])
    with pytest.raises(ValueError, match=r"target\[1\]"):
        flexarm.two_link_ik(L0, L1, [[0.5, 0.0], [0.05, 0.0]])
    with pytest.raises(ValueError, match="elbow"):
        flexarm.two_link_ik(L0, L1, [0.5, 0.0], "sideways")
    with pytest.raises(ValueError, match="target"):
        flexarm.two_link_ik(L0, L1, [np.nan, 0.0])


def test_dls_ik_three_links_round_trip_and_errors():
    lengths = [0.3, 0.25, 0.2]
    res = flexarm.dls_ik(lengths, [0.1, 0.5])
    assert res.residual <= 1e-12
    np.testing.assert_allclose(flexarm.rigid_end_effector(lengths, res.theta), [0.1, 0.5], atol=1e-12)
    with pytest.raises(ValueError, match="target"):
        flexarm.dls_ik(lengths, [1.0, 0.0])
    with pytest.raises(RuntimeError, match="did not converge"):
        flexarm.dls_ik(lengths, [0.1, 0.5], max_iterations=1)


def test_joint_trajectory_from_path_is_exact_at_samples():
    path = tj.out_and_back((0.5, 0.0), (0.65, 0.05), 2.0)
    dt = 1e-3
    traj = tj.joint_trajectory_from_path(path, [L0, L1], dt, elbow="down")
    assert traj.interpolation == "quintic"
    np.testing.assert_allclose(np.diff(traj.times), dt / 2, rtol=1e-9)
    # At every RK4 stage time of track(dt): θ is the IK of the path.
    t = np.arange(0, 2000) * dt + dt / 2
    th, thd, thdd = traj.evaluate(t)
    p, v, a = path.evaluate(t)
    ref = flexarm.two_link_ik_motion(L0, L1, p, v, a, "down")
    np.testing.assert_allclose(th, ref[0], atol=1e-13)
    np.testing.assert_allclose(thd, ref[1], atol=1e-12)
    np.testing.assert_allclose(thdd, ref[2], atol=1e-10)
    # Between samples the quintic interpolant stays close to the IK of the path.
    tm = t[:-1] + dt / 4
    p, v, a = path.evaluate(tm)
    np.testing.assert_allclose(traj.evaluate(tm)[0], flexarm.two_link_ik(L0, L1, p, "down"), atol=1e-12)


def test_joint_trajectory_from_path_rejects_singular_and_unreachable():
    with pytest.raises(ValueError, match="stretched"):
        tj.joint_trajectory_from_path(tj.line((0.5, 0.0), (0.7, 0.0), 1.0), [L0, L1], 1e-2)
    with pytest.raises(ValueError, match="target|reach"):
        tj.joint_trajectory_from_path(tj.line((0.5, 0.0), (0.75, 0.0), 1.0), [L0, L1], 1e-2)
    with pytest.raises(ValueError, match="dt"):
        tj.joint_trajectory_from_path(tj.line((0.5, 0.0), (0.6, 0.0), 1.0), [L0, L1], 0.0)


def test_three_link_path_by_dls():
    lengths = [0.3, 0.25, 0.2]
    path = tj.line((0.4, 0.2), (0.3, 0.4), 1.0)
    traj = tj.joint_trajectory_from_path(path, lengths, 1e-2)
    t = np.linspace(0, 1, 11)
    th = traj.evaluate(t)[0]
    p = path.evaluate(t)[0]
    for k in range(t.size):
        np.testing.assert_allclose(flexarm.rigid_end_effector(lengths, th[k]), p[k], atol=1e-10)


def test_a_three_link_path_s_rates_converge_as_dt_falls():
    # θ̇, θ̈ of an n-link path come from a quintic spline through the IK solutions. Their
    # task-space image, J θ̇ and J θ̈ + J̇ θ̇ (closed form below), must approach the path's
    # velocity and acceleration as dt falls. With the solutions converged only to the IK's
    # tolerance (1e-12 m, a residual anywhere below it) the spline's second derivative
    # amplified that noise by 1/dt²: the acceleration error grew from 2.9e-6 to 2.4e-5 m/s²
    # from dt = 4 to 1 ms. Polished to round-off it falls: 1.4e-6, 8.7e-8, 5.1e-8.
    lengths = np.array([0.4, 0.3, 0.2])
    path = tj.line((0.6, 0.1), (0.2, 0.5), 0.7)
    errors = []
    for dt in (4e-3, 2e-3, 1e-3):
        traj = tj.joint_trajectory_from_path(path, lengths, dt)
        t = tj.sample_times(path.start_time, path.end_time, dt)
        th, thd, thdd = traj.evaluate(t)
        _, v, a = path.evaluate(t)
        ang, rate, acc = (np.cumsum(x, axis=1) for x in (th, thd, thdd))
        vel = np.column_stack([(-lengths * np.sin(ang) * rate).sum(1), (lengths * np.cos(ang) * rate).sum(1)])
        accel = np.column_stack([(lengths * (-np.sin(ang) * acc - np.cos(ang) * rate**2)).sum(1),
                                 (lengths * (np.cos(ang) * acc - np.sin(ang) * rate**2)).sum(1)])
        assert np.max(np.abs(vel - v)) < 1e-8
        errors.append(np.max(np.abs(accel - a)))
        # every sample's IK residual is at round-off, not at the tolerance
        for k in range(0, t.size, 37):
            assert flexarm.dls_ik(lengths, path.evaluate(t[k])[0], th[k]).residual < 1e-15
    assert errors[0] < 5e-6 and errors[1] < errors[0] / 4 and errors[2] < 2e-7, errors


def test_a_three_link_path_to_full_reach_is_refused_by_value_and_time():
    # the last point is the fully stretched arm, a singularity where the damped least squares
    # stall at 1e-8 m: a RuntimeError of dls_ik before, now a ValueError naming the path's time
    with pytest.raises(ValueError, match=r"path is invalid at t = 0\.7 s: dls_ik did not converge to target \(0\.9, 0\)"):
        tj.joint_trajectory_from_path(tj.line((0.6, 0.0), (0.9, 0.0), 0.7), [0.4, 0.3, 0.2], 0.01)


def test_joint_profiles_and_bad_input():
    tr = tj.joint_rest_to_rest([0.0, 1.0], [1.0, 0.0], 2.0, profile="cubic")
    th, thd, thdd = tr.evaluate(1.0)
    np.testing.assert_allclose(th, [0.5, 0.5])
    np.testing.assert_allclose(thd, [0.75, -0.75])
    via = tj.joint_via_points([[0, 0], [1, 2], [0, 1]], durations=[1.0, 2.0])
    np.testing.assert_allclose(via.evaluate(1.0)[0], [1, 2])
    np.testing.assert_allclose(via.evaluate(1.0)[1], [0, 0], atol=1e-15)
    with pytest.raises(ValueError, match="duration"):
        tj.joint_rest_to_rest([0.0], [1.0], -1.0)
    with pytest.raises(ValueError, match="times"):
        flexarm.JointTrajectory([0.0, 0.0], [[0.0], [1.0]], [[0.0], [0.0]], [[0.0], [0.0]])
    with pytest.raises(ValueError, match="positions"):
        flexarm.JointTrajectory([0.0, 1.0], [0.0, 1.0], [[0.0], [0.0]], [[0.0], [0.0]])
    with pytest.raises(ValueError, match="profile"):
        tj.joint_rest_to_rest([0.0], [1.0], 1.0, profile="septic")
    with pytest.raises(ValueError, match="t = "):
        tr.evaluate(3.0)


def test_a_repeated_knot_is_a_jump_with_its_left_and_right_limits():
    # θ̈ jumps from 2 to -1 at t = 1: the knot is given twice, left then right limit.
    times = [0.0, 1.0, 1.0, 2.0]
    pos = [[0.0], [1.0], [1.0], [1.5]]
    vel = [[0.0], [1.0], [1.0], [0.0]]
    acc = [[2.0], [2.0], [-1.0], [-1.0]]
    tr = flexarm.JointTrajectory(times, pos, vel, acc, "quintic")
    assert list(tr.breakpoints) == [1.0]
    th, thd, thdd = tr.evaluate(1.0)
    np.testing.assert_allclose([th[0], thd[0], thdd[0]], [1.0, 1.0, -1.0])  # the right limit at the knot
    _, _, before = tr.evaluate(1.0 - 1e-9)
    np.testing.assert_allclose(before, [2.0], atol=1e-6)  # the left piece ends at its own value
    for bad in ([0.0, 0.0, 1.0, 2.0], [0.0, 1.0, 2.0, 2.0], [0.0, 1.0, 1.0, 1.0]):
        with pytest.raises(ValueError, match=r"times\[\d\].*repeated once, for a jump"):
            flexarm.JointTrajectory(bad, pos, vel, acc, "quintic")


def test_path_acceleration_jumps_and_their_left_limits():
    path = tj.piecewise_linear([(0.6, 0.1), (0.2, 0.5), (-0.3, 0.4)], durations=[0.4, 0.8],
                               time_scaling="trapezoidal", blend=0.25)
    np.testing.assert_allclose(path.acceleration_jumps, [0.1, 0.3, 0.4, 0.6, 1.0])
    for t in path.acceleration_jumps:
        _, _, right = path.evaluate(t)
        _, _, left = path.evaluate_left(t)
        _, _, just_before = path.evaluate(t - 1e-9)
        np.testing.assert_allclose(left, just_before, rtol=1e-12)
        assert np.max(np.abs(left - right)) > 0.1
    assert tj.line((0.6, 0.1), (0.2, 0.5), 1.0, "quintic").acceleration_jumps.size == 0
    cubic = tj.piecewise_linear([(0.6, 0.1), (0.2, 0.5), (-0.3, 0.4)], durations=[0.4, 0.8], time_scaling="cubic")
    np.testing.assert_allclose(cubic.acceleration_jumps, [0.4])


def test_track_along_a_trapezoidal_path_converges_at_order_four():
    # The blend corners of a trapezoidal line are jumps of θ̈; stepped across, track's error fell
    # as O(h) (7.8e-3 to 2.0e-4 from 4 to 100 steps per ms on the steel preset) and the tolerance
    # mode took 15 runs and 66 s for 1e-4. With the corners as repeated knots the steps end there.
    arm = flexarm.load_model("steel-two-link").arm
    path = tj.line((0.5, 0.1), (0.6, 0.3), 0.5, "trapezoidal")
    jt = tj.joint_trajectory_from_path(path, arm, 1e-3)
    assert list(jt.breakpoints) == pytest.approx([0.125, 0.375])
    ref = flexarm.track(arm, path, 1e-3 / 256, record_every=256)

    def error(k):
        r = flexarm.track(arm, path, 1e-3 / k, record_every=k)
        return max(np.max(np.abs(r.tau[:, i] - ref.tau[:, i])) / np.ptp(ref.tau[:, i]) for i in range(2))

    e32, e64 = error(32), error(64)
    assert e32 / e64 > 10.0, (e32, e64)  # order 4: 16 (measured 15.8)
    res = flexarm.track(arm, path, tolerance=1e-4)
    assert len(res.metadata["run_steps"]) <= 6
    tau = res.tau
    r = flexarm.track(arm, path, 1e-3 / 256, record_every=256)
    for i in range(2):
        true = np.max(np.abs(tau[:, i] - r.tau[:, i])) / np.ptp(r.tau[:, i])
        assert true <= 1e-4 and res.metadata["error_estimate"][f"tau[{i}]"] >= true / 3
