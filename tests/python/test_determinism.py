"""Determinism: the same inputs give bit-identical results, run after run,
after a pickle round trip of the arm, and in a batch versus one by one."""

from __future__ import annotations

import pickle

import numpy as np

import flexarm


def _arm():
    link = flexarm.Link(0.5, 0.2, 1.0, modes=3, damping_ratio=0.01)
    return flexarm.Arm([link, link], [flexarm.Hub(0.0, 0.1), flexarm.Hub(1.0, 0.1)], flexarm.Payload(0.1, 5e-4),
                       gravity=(0.0, -1.0))


TORQUES = [flexarm.BangBang(0.1, 0.3, 0.6), flexarm.Sine(0.02, 3.0)]


def test_repeated_simulations_are_bit_identical():
    runs = [flexarm.simulate(_arm(), TORQUES, 1.0, 1e-4, record_every=10) for _ in range(3)]
    for other in runs[1:]:
        for name in ("t", "q", "qd", "tau", "energy", "end_effector", "tip_deflections"):
            np.testing.assert_array_equal(getattr(runs[0], name), getattr(other, name), err_msg=name)


def test_adaptive_runs_are_bit_identical():
    a = flexarm.simulate(_arm(), TORQUES, 1.0, 1e-2, method="dopri5")
    b = flexarm.simulate(_arm(), TORQUES, 1.0, 1e-2, method="dopri5")
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.qd, b.qd)


def test_pickled_arm_gives_identical_dynamics_and_trajectories():
    arm = _arm()
    copy = pickle.loads(pickle.dumps(arm))
    rng = np.random.default_rng(3)
    q, qd = rng.normal(size=arm.dof) * 0.1, rng.normal(size=arm.dof)
    np.testing.assert_array_equal(arm.mass_matrix(q), copy.mass_matrix(q))
    np.testing.assert_array_equal(arm.forward_dynamics(q, qd, [0.1, 0.2]), copy.forward_dynamics(q, qd, [0.1, 0.2]))
    a = flexarm.simulate(arm, TORQUES, 0.5, 1e-4, record_every=50)
    b = flexarm.simulate(copy, TORQUES, 0.5, 1e-4, record_every=50)
    np.testing.assert_array_equal(a.q, b.q)


def test_batch_equals_one_by_one_bit_for_bit():
    arms = [_arm() for _ in range(5)]
    torque_sets = [[flexarm.BangBang(0.05 * (k + 1), 0.3, 0.6), flexarm.Constant(0.0)] for k in range(5)]
    batch = flexarm.simulate_batch(arms, torque_sets, 0.5, 1e-4, record_every=50, threads=2)
    for arm, torques, run in zip(arms, torque_sets, batch):
        single = flexarm.simulate(arm, torques, 0.5, 1e-4, record_every=50)
        np.testing.assert_array_equal(run.q, single.q)
        np.testing.assert_array_equal(run.qd, single.qd)
