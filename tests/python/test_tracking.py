"""flexarm.track: flexible inverse dynamics along a commanded motion."""

import numpy as np
import pytest

import flexarm
from flexarm import trajectories as tj


def steel_arm(modes=(2, 2), payload=1.0, g=0.0, ei_scale=1.0):
    links = []
    for length, m in zip((0.3, 0.4), modes):
        k = flexarm.Link.rectangular(length, 0.04, 0.02, 200e9, 7800.0, modes=m)
        links.append(flexarm.Link(k.length, k.mass_per_length, k.flexural_rigidity * ei_scale, m))
    return flexarm.Arm(links, [flexarm.Hub(), flexarm.Hub()], flexarm.Payload(payload), (0.0, -g))


def textbook_2r(m1, m2, mp, l1, l2, g, th, thd, thdd):
    """Rigid 2R arm of uniform rods with a tip payload, gravity −g ŷ (written out independently)."""
    c2, s2 = np.cos(th[:, 1]), np.sin(th[:, 1])
    c1, c12 = np.cos(th[:, 0]), np.cos(th[:, 0] + th[:, 1])
    M11 = m1 * l1**2 / 3 + m2 * (l1**2 + l2**2 / 3 + l1 * l2 * c2) + mp * (l1**2 + l2**2 + 2 * l1 * l2 * c2)
    M12 = m2 * (l2**2 / 3 + l1 * l2 * c2 / 2) + mp * (l2**2 + l1 * l2 * c2)
    M22 = m2 * l2**2 / 3 + mp * l2**2
    k = (m2 / 2 + mp) * l1 * l2 * s2
    tau1 = M11 * thdd[:, 0] + M12 * thdd[:, 1] - k * (2 * thd[:, 0] * thd[:, 1] + thd[:, 1] ** 2) \
        + g * ((m1 / 2 + m2 + mp) * l1 * c1 + (m2 / 2 + mp) * l2 * c12)
    tau2 = M12 * thdd[:, 0] + M22 * thdd[:, 1] + k * thd[:, 0] ** 2 + g * (m2 / 2 + mp) * l2 * c12
    return np.column_stack([tau1, tau2])


PATH = tj.out_and_back((0.5, 0.0), (0.65, 0.05), 1.0)


@pytest.mark.parametrize("payload,g", [(0.0, 0.0), (1.0, 0.0), (5.0, 9.81)])
def test_rigid_links_equal_textbook_inverse_dynamics(payload, g):
    arm = steel_arm((0, 0), payload, g)
    res = flexarm.track(arm, PATH, 1e-2)
    m1, m2 = arm.links[0].mass, arm.links[1].mass
    ref = textbook_2r(m1, m2, payload, 0.3, 0.4, g, res.theta, res.qd, res.qdd)
    assert np.max(np.abs(res.tau - ref)) < 1e-10 * max(1.0, np.max(np.abs(ref)))
    np.testing.assert_allclose(res.end_effector, PATH.evaluate(res.t)[0], atol=1e-14)
    assert np.all(res.tip_deflections == 0)


def test_stiff_links_converge_to_rigid():
    rigid = flexarm.track(steel_arm((0, 0), 1.0, 9.81), PATH, 1e-4)
    diffs = []
    for scale in (1.0, 100.0):
        arm = steel_arm((2, 2), 1.0, 9.81, scale)
        dt = 1e-4 / np.ceil(1e-4 / (0.9 * flexarm.tracking_step_limit(arm, None)))
        res = flexarm.track(arm, PATH, dt, record_every=int(round(1e-4 / dt)))
        np.testing.assert_allclose(res.t, rigid.t, atol=1e-12)
        diffs.append(np.max(np.abs(res.tau - rigid.tau)))
    # Residual vibration after the quintic's jerk steps: ~1/ω ∝ EI^-1/2.
    assert diffs[1] < 0.15 * diffs[0]
    assert diffs[1] < 0.05 * np.max(np.abs(rigid.tau))


def test_inverse_then_forward_dynamics_reproduces_joint_motion():
    arm = steel_arm((2, 1), 1.0, 9.81)
    traj = flexarm.JointTrajectory.rest_to_rest([-0.3, 1.2], [0.9, 0.2], 0.4)
    dt = 0.5 * flexarm.stable_step(arm, "rk4")  # forward dynamics: joints free
    dt = 0.4 / np.ceil(0.4 / dt)
    inv = flexarm.track(arm, traj, dt)
    sim = flexarm.simulate(arm, inv.tau, 0.4, dt, q0=inv.q[0], qd0=inv.qd[0])
    np.testing.assert_allclose(sim.t, inv.t, atol=1e-12)
    # Torques are linear between samples in simulate: O(dt²) differences.
    assert np.max(np.abs(sim.q[:, :2] - inv.theta)) < 1e-5
    assert np.max(np.abs(sim.q[:, 2:] - inv.modal_coordinates)) < 1e-2 * np.max(np.abs(inv.modal_coordinates))


def test_outputs_shapes_deviation_and_files(tmp_path):
    arm = steel_arm((2, 2), 5.0, 9.81)
    res = flexarm.track(arm, PATH, 2e-4, record_every=50)
    K = res.t.size
    assert K == 101
    assert res.q.shape == (K, 6) and res.tau.shape == (K, 2)
    assert res.reaction_forces.shape == (K, 2, 2) and res.com_position.shape == (K, 2, 2)
    # Static start in the vertical plane: deflected downwards, deviation below the path.
    assert res.tip_deflections[0, 0] < 0 and res.deviation[0, 1] < 0
    assert 1e-5 < np.max(res.deviation_norm) < 1e-2
    # Reaction force at joint 0 at rest = weight of everything beyond it.
    weight = (arm.links[0].mass + arm.links[1].mass + 5.0) * 9.81
    np.testing.assert_allclose(res.reaction_forces[0, 0], [0.0, weight], rtol=1e-9, atol=1e-9)
    # Each reported point motion equals the arm's own kinematics.
    for k in (0, 37, K - 1):
        pos, vel, acc = arm.link_center_of_mass_motion(res.q[k], res.qd[k], res.qdd[k], 1)
        np.testing.assert_allclose(res.com_position[k, 1], pos, atol=1e-13)
        np.testing.assert_allclose(res.com_velocity[k, 1], vel, atol=1e-12)
        np.testing.assert_allclose(res.com_acceleration[k, 1], acc, atol=1e-10)
        np.testing.assert_allclose(res.end_effector[k], arm.end_effector(res.q[k]), atol=1e-14)
        np.testing.assert_allclose(res.reaction_forces[k], arm.joint_reaction_forces(res.q[k], res.qd[k], res.qdd[k]), atol=1e-9)
        f = arm.inverse_dynamics(res.q[k], res.qd[k], res.qdd[k])
        np.testing.assert_allclose(f[:2], res.tau[k], atol=1e-9)
        np.testing.assert_allclose(f[2:], 0.0, atol=1e-8 * np.max(np.abs(f)))
    res.to_npz(tmp_path / "r.npz")
    back = flexarm.TrackingResult.from_npz(tmp_path / "r.npz")
    np.testing.assert_array_equal(back.tau, res.tau)
    res.to_csv(tmp_path / "r.csv")
    data = np.genfromtxt(tmp_path / "r.csv", delimiter=",", names=True)
    np.testing.assert_allclose(data["tau_1"], res.tau[:, 1])
    assert res.to_dataframe().shape[0] == K


def test_bad_input():
    arm = steel_arm((2, 2))
    limit = flexarm.tracking_step_limit(arm, None)
    with pytest.raises(ValueError, match=r"dt = .*use dt <="):
        flexarm.track(arm, PATH, 1.5 * limit)
    for dt in (0.0, -1e-3, np.nan, "x"):
        with pytest.raises(ValueError, match="dt"):
            flexarm.track(arm, PATH, dt)
    with pytest.raises(ValueError, match="record_every"):
        flexarm.track(arm, PATH, 1e-4, record_every=0)
    with pytest.raises(ValueError, match="initial_modes"):
        flexarm.track(arm, PATH, 1e-4, initial_modes="dynamic")
    with pytest.raises(ValueError, match="joint_trajectory"):
        flexarm.track(arm, flexarm.JointTrajectory.rest_to_rest([0, 0, 0], [1, 1, 1], 1.0), 1e-4)
    with pytest.raises(ValueError, match="joint_trajectory"):
        flexarm.track(arm, np.zeros((3, 2)), 1e-4)
    with pytest.raises(ValueError, match="t_end"):
        flexarm.track(arm, PATH, 1e-4, t_end=5.0)
    # NaN ran silently to the trajectory's end; a string surfaced pybind11's cast error
    for t_end in (float("nan"), "0.2", [0.2], True):
        with pytest.raises(ValueError, match="t_end = .* is invalid"):
            flexarm.track(arm, PATH, 1e-4, t_end=t_end)


# ---------------------------------------------------------------------------
# The tolerance mode of track: simulate's climb (triples, observed order)
# ---------------------------------------------------------------------------


def _track_signals(r, n):
    out = {f"tau[{i}]": r.tau[:, i] for i in range(n)}
    out.update({f"tip_deflection[{i}]": r.tip_deflections[:, i] for i in range(n)})
    out.update({"end_effector_x": r.end_effector[:, 0], "end_effector_y": r.end_effector[:, 1]})
    return out


def _check_track_estimate(arm, motion, tol, reference_motion=None, factor=8, below=0.0):
    """The tolerance call against two fixed-step runs `factor` and 2·factor times finer than its
    finest: every signal within tol, the estimate never below a third of the true error (less
    the reference's own, and `below`), and within 3x where the true error is at least 0.1 tol."""
    res = flexarm.track(arm, motion, tolerance=tol)
    H = res.metadata["output_dt"]
    k = round(H / res.dt)
    ref_motion = motion if reference_motion is None else reference_motion
    refs = [flexarm.track(arm, ref_motion, H / (k * m), record_every=k * m) for m in (factor, 2 * factor)]
    n = arm.n_links
    got, r1, r2 = (_track_signals(x, n) for x in (res, *refs))
    for name, s in got.items():
        scale = max(float(np.ptp(r2[name])), 1e-6)
        true = float(np.max(np.abs(s - r2[name]))) / scale
        own = float(np.max(np.abs(r1[name] - r2[name]))) / scale
        est = res.metadata["error_estimate"][name]
        assert true <= tol, (name, true, est)
        assert est >= true / 3 - own - below, (name, true, est, own)
        if true >= max(10 * own, 0.1 * tol):
            assert est <= 3 * true, (name, true, est)
    return res


def test_track_tolerance_mode_does_not_accept_a_pre_asymptotic_pair():
    # The steel preset along a quintic line at 1e-6: the pair driver track used to have (two
    # runs, order 4 assumed, no observed order) stopped at runs 4, 6, 9, 18 steps per ms with
    # tip_deflection[1] 3.5e-6 off (estimate 6.5e-7); a link with six modes at 1e-4 had an
    # estimate 0.24x its true error. Now track climbs as simulate does.
    steel = flexarm.load_model("steel-two-link").arm
    res = _check_track_estimate(steel, tj.line((0.5, 0.1), (0.6, 0.3), 0.5, "quintic"), 1e-6)
    assert len(res.metadata["run_steps"]) >= 3
    link = flexarm.Arm([flexarm.Link(0.6, 0.3, 2.0, modes=6)], [flexarm.Hub(0.1, 0.01)])
    _check_track_estimate(link, tj.joint_rest_to_rest([0.0], [1.2], 0.5, "quintic"), 1e-4)


def test_track_tolerance_mode_on_a_three_link_path_tracks_one_joint_motion():
    # n ≠ 2 links: the joint motion of a task path comes from damped least squares warm-started
    # sample by sample, so it depends on the sample spacing; each run used to sample its own
    # (estimates 50-2000x below the differences between runs). One motion, sampled every
    # output_dt/16, now serves every run, and the estimate is checked against finer runs of it.
    arm = flexarm.load_model("three-link-aluminium").arm
    lengths = [link.length for link in arm.links]
    ee = arm.end_effector(np.concatenate([[0.3, 0.3, 0.3], np.zeros(arm.dof - 3)]))
    path = tj.line(ee, ee + np.array([-0.05, 0.05]) * sum(lengths), 0.6, "quintic")
    # (The joint motion's quintic Hermite pieces are C² at its knots, which fall inside the steps
    # of some runs: errors of about 1e-8 of a range that no estimate follows, 1e-3 of the target.)
    motion = tj.joint_trajectory_from_path(path, arm, 1e-3 / 8)
    res = _check_track_estimate(arm, path, 1e-5, reference_motion=motion, below=1e-3 * 1e-5)
    assert res.metadata["path"] is path


def test_track_tolerance_mode_output_spacing_of_a_late_path_and_a_bad_output_dt():
    # A 50 ms path starting at 1 s: t_end/100 of its own span (0.5 ms), as for the same motion
    # given as a JointTrajectory (it used to get 1 ms: the span was counted from t = 0).
    arm = flexarm.Arm([flexarm.Link(0.5, 0.2, 1.0, modes=1)] * 2, [flexarm.Hub(0.0, 0.01), flexarm.Hub(0.1, 0.01)])
    path = tj.line((0.6, 0.1), (0.62, 0.12), 0.05, "quintic", start_time=1.0)
    res = flexarm.track(arm, path, tolerance=1e-3)
    joint = flexarm.track(arm, tj.joint_trajectory_from_path(path, arm, 1e-4), tolerance=1e-3)
    assert res.metadata["output_dt"] == pytest.approx(5e-4) == joint.metadata["output_dt"]
    assert res.t[0] == pytest.approx(1.0) and res.t[-1] == pytest.approx(1.05)
    with pytest.raises(ValueError, match=r"output_dt = 'x' is invalid"):
        flexarm.track(arm, path, tolerance=1e-3, output_dt="x")
