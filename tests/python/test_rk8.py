"""The fixed-step order-8 Runge–Kutta method rk8 (docs/theory.md §11.4).

Truth: DOPRI5 at rtol 1e-13 (a different method, adaptive, order 5) for the order on every
geometric level and across input switches; the stored converged references of the
tolerance-mode tests (test_accuracy.py) for the tolerance mode, which picks rk8 on the fast arms.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import flexarm

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench"))
import accuracy_cases as ac  # noqa: E402


@pytest.mark.parametrize("geometry", ["linear", "stiffened", "exact"])
def test_every_geometric_level_converges_at_order_eight(geometry):
    # Arm B, two modes per link, bang-bang switching at 0.5 s (on every grid below).
    arm = ac.arm_b(2, geometry=geometry)
    torques = ac.arm_b_torques()
    # Steps of 12, 6 and 3 ms (RK8's stable step here is 30 ms), the switch split out of a step.
    ref = flexarm.simulate(arm, torques, 0.96, dt=0.024, method="dopri5", rtol=1e-13, atol=1e-15)
    errors = []
    for k in (2, 4, 8):
        tr = flexarm.simulate(arm, torques, 0.96, dt=0.024 / k, method="rk8", record_every=k)
        # 12 evaluations a step; the step split at the switch (0.5 s is on none of these grids) takes two
        assert tr.method == "rk8" and tr.metadata["evaluations"] == 12 * (tr.metadata["steps"] + 1)
        errors.append(np.max(np.abs(tr.q - ref.q)))
    # 2^8 = 256 per halving (measured 259-284); an order-7 method would give 128.
    assert errors[0] / errors[1] > 180.0 and errors[1] / errors[2] > 180.0, errors


def test_a_switch_that_the_grid_misses_by_rounding_is_on_one_side_of_every_step():
    # dt = 8 ms / 3: 150 dt = 0.39999999999999997 misses the switch at 0.4 s by rounding; the
    # step is split there and each part sees one smooth piece of the input, so the order survives.
    arm = ac.arm_b(2)
    torques = [flexarm.BangBang(0.1, 0.4, 0.8), flexarm.BangBang(0.05, 0.4, 0.8)]
    assert 150 * (8e-3 / 3) < 0.4
    ref = flexarm.simulate(arm, torques, 0.96, dt=8e-3, method="dopri5", rtol=1e-13, atol=1e-15)
    errors = {}
    for k in (2, 3, 6):
        tr = flexarm.simulate(arm, torques, 0.96, dt=8e-3 / k, method="rk8", record_every=k)
        errors[k] = np.max(np.abs(tr.q - ref.q))
    # (3/2)^8 = 26 and 2^8 = 256 (measured 27 and 275)
    assert errors[2] / errors[3] > 15.0 and errors[3] / errors[6] > 150.0, errors


def test_its_stable_step_and_the_refusal_above_it():
    arm, torques, _ = ac.case("arm-b-6")
    w = arm.max_angular_frequency
    assert flexarm.stable_step(arm, "rk8") == pytest.approx(5.86 / w, rel=1e-12)
    assert flexarm.stable_step(arm, "rk8") / flexarm.stable_step(arm, "rk4") == pytest.approx(5.86 / 2.78)
    with pytest.raises(ValueError, match=r"dt <= [0-9.e-]+ s, the largest stable step of rk8"):
        flexarm.simulate(arm, torques, 0.01, 1.05 * 5.86 / w, method="rk8")
    run = flexarm.simulate(arm, torques, 0.01, 0.98 * 5.86 / w, method="rk8")
    assert np.all(np.isfinite(run.q))


def test_the_tolerance_mode_on_rk8_meets_the_target_where_rk4_would_be_chosen():
    # An arm whose output grid resolves every mode defaults to rk4; rk8 asked for still meets
    # the target, checked against a DOPRI5 run at rtol 1e-12 on the same output times.
    arm, torques, _ = ac.case("arm-b-2")
    tr = flexarm.simulate(arm, torques, 0.8, tolerance=1e-4, method="rk8")
    assert tr.method == "rk8" and tr.max_error_estimate <= 1e-4
    ref = flexarm.simulate(arm, torques, 0.8, dt=tr.metadata["output_dt"], method="dopri5", rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(tr.t, ref.t, rtol=0, atol=1e-12)
    for i in range(2):
        e = np.max(np.abs(tr.q[:, i] - ref.q[:, i])) / np.ptp(ref.q[:, i])
        assert e <= 1e-4


def test_derivatives_environments_and_tracking_refuse_it():
    arm, _, _ = ac.case("arm-b-2")
    x, u = np.zeros(2 * arm.dof), np.zeros(2)
    with pytest.raises(ValueError, match="method"):
        arm.step(x, u, 1e-4, method="rk8")
    with pytest.raises(ValueError, match="method"):
        flexarm.track(arm, flexarm.JointTrajectory.rest_to_rest([0.0, 0.0], [0.1, 0.1], 0.2), dt=1e-4, method="rk8")
    from flexarm.envs import FlexArmEnv

    with pytest.raises(ValueError, match="stepped environments"):
        FlexArmEnv("RestToRest", model="deluca-siciliano-1991", method="rk8")
