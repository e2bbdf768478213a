"""The exponential Rosenbrock method exprb32 (docs/theory.md §11.3).

Truth: the exact solution of the linearised arm (the matrix exponential of its state matrix
from Arm.linearize, an independent code path) for a motion small enough to be linear; DOPRI5 at
rtol 1e-12 for the order; the stored references of the tolerance-mode tests.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

import flexarm

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench"))
import accuracy_cases as ac  # noqa: E402

METHOD = "exponential_rosenbrock"


def test_it_is_exact_for_the_linearised_arm_far_above_rk4s_stability_limit():
    # Six modes per link, the linear model, a torque so small that the motion is linear
    # (quadratic terms ~1e-8 of the response). Its step is 40 x RK4's limit.
    arm = ac.arm_b(6, geometry="linear")
    dt = 40 * flexarm.stable_step(arm, "rk4")
    tau = np.array([1e-6, -5e-7])
    t_end = 50 * dt
    tr = flexarm.simulate(arm, [flexarm.Constant(tau[0]), flexarm.Constant(tau[1])], t_end, dt=dt, method=METHOD)
    A, B = arm.linearize()
    N = A.shape[0] // 2
    # x(t) = ∫₀ᵗ e^{A s} ds B τ, from the bordered exponential.
    big = np.zeros((2 * N + 1, 2 * N + 1))
    big[: 2 * N, : 2 * N] = A
    big[: 2 * N, 2 * N] = B @ tau
    exact = np.array([scipy.linalg.expm(big * t)[: 2 * N, 2 * N] for t in tr.t])
    scale = np.ptp(exact[:, :N], axis=0).max()
    assert np.max(np.abs(tr.q - exact[:, :N])) <= 1e-6 * scale
    with pytest.raises(ValueError, match="dt"):  # RK4 at that step is refused as unstable
        flexarm.simulate(arm, [flexarm.Constant(tau[0]), flexarm.Constant(tau[1])], t_end, dt=dt, method="rk4")


def test_its_global_error_falls_as_h_cubed():
    arm, torques, _ = ac.case("arm-b-2")
    t_end = 0.4
    ref = flexarm.simulate(arm, torques, t_end, dt=1e-3, method="dopri5", rtol=1e-12, atol=1e-14)
    errors = []
    for k in (1, 2, 4):
        tr = flexarm.simulate(arm, torques, t_end, dt=4e-3 / k, method=METHOD, record_every=k)
        np.testing.assert_allclose(tr.t, ref.t[::4], atol=1e-12)
        errors.append(np.max(np.abs(tr.q - ref.q[::4])))
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(5.0 < r < 12.0 for r in ratios), (errors, ratios)  # 2³ = 8


def test_the_tolerance_mode_on_it_meets_the_target_and_estimates_its_error():
    import test_accuracy as ta

    for stem in ("arm-b-2-1.5s", "arm-b-6-1s"):
        t_ref, ref, ref_err, meta = ta.load_reference(ta.DATA / f"{stem}.npz")
        arm, torques, t_end = ac.case(meta["name"], meta["t_end"])
        tr = flexarm.simulate(arm, torques, t_end, tolerance=1e-3, method=METHOD)
        assert tr.method == METHOD and tr.max_error_estimate <= 1e-3
        np.testing.assert_allclose(tr.t, t_ref, atol=1e-12)
        for name, e in ac.relative_errors(ac.signals(tr), ref).items():
            assert e <= 1e-3, (stem, name, e)
            assert tr.error_estimate[name] >= e / 3 - ref_err[name], (stem, name, e, tr.error_estimate[name])


def test_it_follows_feedback_and_an_elastic_joint():
    # A JointPD's gains enter its Jacobian; an elastic joint's motor coordinates too.
    model = flexarm.load_model("deluca-siciliano-elastic-joints")
    arm = model.arm
    torques = model.make_torques()
    ref = flexarm.simulate(arm, torques, 0.5, dt=1e-3, method="dopri5", rtol=1e-11, atol=1e-13)
    tr = flexarm.simulate(arm, torques, 0.5, dt=1e-3, method=METHOD)
    scale = np.ptp(ref.q, axis=0).max()
    assert np.max(np.abs(tr.q - ref.q)) <= 1e-4 * scale
    pd = [flexarm.JointPD(2.0, 0.3, target=flexarm.Step(0.2)), flexarm.JointPD(1.0, 0.1, target=flexarm.Step(-0.1))]
    arm_b = ac.arm_b(2)
    ref = flexarm.simulate(arm_b, pd, 0.5, dt=1e-3, method="dopri5", rtol=1e-11, atol=1e-13)
    tr = flexarm.simulate(arm_b, pd, 0.5, dt=1e-3, method=METHOD)
    assert np.max(np.abs(tr.q - ref.q)) <= 1e-4 * np.ptp(ref.q, axis=0).max()


def test_environments_and_tracking_refuse_it():
    arm, torques, _ = ac.case("arm-b-2")
    with pytest.raises(ValueError, match="method"):
        flexarm.track(arm, flexarm.JointTrajectory.rest_to_rest([0.0, 0.0], [0.1, 0.1], 0.2), dt=1e-4, method=METHOD)
    from flexarm.envs import FlexArmEnv

    with pytest.raises(ValueError, match="stepped environments"):
        FlexArmEnv("RestToRest", model="deluca-siciliano-1991", method=METHOD)


@pytest.mark.parametrize("geometry", ["linear", "stiffened", "exact"])
def test_every_geometric_level_converges_at_order_three(geometry):
    # The exact level adds the nonlinear curvature stiffness (its tangent enters the Jacobian).
    arm = ac.arm_b(2, geometry=geometry)
    torques = ac.arm_b_torques()
    ref = flexarm.simulate(arm, torques, 0.6, dt=1e-3, method="dopri5", rtol=1e-12, atol=1e-14)
    errors = []
    for k in (1, 2, 4):
        tr = flexarm.simulate(arm, torques, 0.6, dt=4e-3 / k, method=METHOD, record_every=k)
        errors.append(np.max(np.abs(tr.q - ref.q[::4])))
    assert errors[0] / errors[1] > 6.0 and errors[1] / errors[2] > 6.0, errors


def test_a_switch_that_the_grid_misses_by_rounding_is_on_one_side_of_every_step():
    # dt = 1 ms / 3: 1200 dt = 0.39999999999999997 misses the switch at 0.4 s by rounding.
    # The error must still fall with the step, for exprb32 and for RK4 (before the fix the
    # step after the switch saw the old torque at its start: k = 3 was 5,000x worse than k = 2).
    arm = ac.arm_b(2)
    torques = [flexarm.BangBang(0.1, 0.4, 0.8), flexarm.BangBang(0.05, 0.4, 0.8)]
    assert 1200 * (1e-3 / 3) < 0.4
    ref = flexarm.simulate(arm, torques, 0.9, dt=1e-3, method="dopri5", rtol=1e-12, atol=1e-14)
    for method in (METHOD, "rk4"):
        errors = {}
        for k in (2, 3, 4):
            tr = flexarm.simulate(arm, torques, 0.9, dt=1e-3 / k, method=method, record_every=k)
            errors[k] = np.max(np.abs(tr.q - ref.q))
        assert errors[2] > errors[3] > errors[4], (method, errors)
