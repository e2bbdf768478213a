"""flexarm.simulate_batch: bit-identical to flexarm.simulate case by case, for 1
and 2 threads, several arms and torque sets; failed cases reported per case;
bad input refused with ValueError naming the argument."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import flexarm
from flexarm import BangBang, Constant, JointPD, Sine, SimulationError, Step, Table

ARRAYS = ("t", "q", "qd", "tau", "energy", "end_effector", "tip_deflections")


def arm(n=2, modes=2, payload=0.1, damping=0.0):
    links = [flexarm.Link(0.5, 0.2, 1.0, modes=modes, damping_ratio=damping) for _ in range(n)]
    hubs = [flexarm.Hub(0.0 if i == 0 else 1.0, 0.1, 0.01 * i) for i in range(n)]
    return flexarm.Arm(links, hubs, flexarm.Payload(payload, 0.0005))


def assert_identical(a, b):
    for name in ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        assert np.array_equal(x, y), name  # bit for bit, not approximately
    assert a.metadata == b.metadata


ARMS = [arm(), arm(2, 3, payload=0.3, damping=0.02), arm(3, 1), arm(1, 0)]


def torque_sets(n, K):
    ramp = np.linspace(0.0, 0.2, K)
    return [
        [BangBang(1.0 / (i + 1), 0.05, 0.1) for i in range(n)],
        [Sine(0.3, 2.0 + i, 0.1 * i, 0.05) if i % 2 == 0 else 0.1 for i in range(n)],
        [JointPD(5.0, 0.5, 0.2 * (i + 1), feedforward=Step(0.1, 0.02)) for i in range(n)],
        [ramp * (i + 1) for i in range(n)],  # sampled at the output times
    ]


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("method", ["rk4", "dopri5", "semi_implicit_euler"])
def test_identical_to_one_by_one(threads, method):
    t_end, dt, every = 0.12, 1e-4, 3
    K = len(flexarm.output_times(t_end, dt, every))
    arms, torques, q0s = [], [], []
    for a in ARMS:
        for s in torque_sets(a.n_links, K):
            arms.append(a)
            torques.append(s)
            q0s.append(np.full(a.dof, 0.01) if len(arms) % 2 else None)
    got = flexarm.simulate_batch(arms, torques, t_end, dt, q0=q0s, method=method, record_every=every,
                                 threads=threads)
    assert len(got) == len(arms)
    for a, s, q0, tr in zip(arms, torques, q0s, got):
        assert isinstance(tr, flexarm.Trajectory)
        assert tr.arm is a
        assert_identical(tr, flexarm.simulate(a, s, t_end, dt, q0=q0, method=method, record_every=every))


def test_broadcasting_arm_and_torques():
    a = arm()
    set0 = [BangBang(1.0, 0.05, 0.1), Constant(0.2)]
    one = flexarm.simulate(a, set0, 0.1, 1e-4)
    # one arm, one torque set: one case
    (tr,) = flexarm.simulate_batch(a, set0, 0.1, 1e-4)
    assert_identical(tr, one)
    # several arms, one set for all
    arms = [arm(payload=p) for p in (0.05, 0.1, 0.2)]
    got = flexarm.simulate_batch(arms, set0, 0.1, 1e-4, threads=2)
    for x, tr in zip(arms, got):
        assert_identical(tr, flexarm.simulate(x, set0, 0.1, 1e-4))
    assert not np.array_equal(got[0].q, got[2].q)
    # one arm, a set per case; a (K, n) array as one of the sets; one qd0 for all
    K = len(flexarm.output_times(0.1, 1e-4))
    table = np.column_stack([np.linspace(0, 1, K), np.linspace(0.5, 0, K)])
    sets = [set0, [Sine(0.2, 3.0), 0.0], table]
    qd0 = np.full(a.dof, 0.05)
    got = flexarm.simulate_batch(a, sets, 0.1, 1e-4, qd0=qd0)
    for s, tr in zip(sets, got):
        assert_identical(tr, flexarm.simulate(a, s, 0.1, 1e-4, qd0=qd0))


def test_threads_do_not_change_results():
    arms = [arm(payload=0.02 * k) for k in range(1, 8)]
    torques = [BangBang(1.0, 0.05, 0.1), Sine(0.1, 5.0)]
    runs = [flexarm.simulate_batch(arms, torques, 0.1, 1e-4, threads=t) for t in (1, 2, None, 16)]
    for other in runs[1:]:
        for a, b in zip(runs[0], other):
            assert_identical(a, b)


def test_failed_cases_raise_or_return():
    a = arm()
    good = [BangBang(1.0, 0.05, 0.1), 0.0]
    cases = [good, [0.1, 0.0], [JointPD(1e9, 0.0, 0.1), 0.0], good]
    # case 2: a stiff JointPD diverges at this step (the stability check, which
    # sees the gains, would refuse it: tested below)
    got = flexarm.simulate_batch(a, cases, 0.1, 1e-4, threads=2, errors="return", check_stability=False)
    assert isinstance(got[0], flexarm.Trajectory) and isinstance(got[1], flexarm.Trajectory)
    assert isinstance(got[3], flexarm.Trajectory)
    err = got[2]
    assert isinstance(err, SimulationError) and isinstance(err, ValueError)
    assert err.case == 2
    with pytest.raises(ValueError) as alone:
        flexarm.simulate(a, cases[2], 0.1, 1e-4, check_stability=False)
    assert err.message == str(alone.value)
    assert str(err).startswith("case 2: ")
    assert pickle.loads(pickle.dumps(err)).case == 2
    with pytest.raises(SimulationError, match="case 2: .*non-finite"):
        flexarm.simulate_batch(a, cases, 0.1, 1e-4, threads=2, check_stability=False)
    with pytest.raises(SimulationError, match="case 2: dt .*JointPD gains"):
        flexarm.simulate_batch(a, cases, 0.1, 1e-4, threads=2)


def test_per_case_validation_is_that_of_simulate():
    arms = [arm(), arm(2, 5)]
    dt = 1.5 * flexarm.stable_step(arms[0])  # too large for both
    got = flexarm.simulate_batch(arms, [0.1, 0.0], 0.5, dt, errors="return")
    for a, r in zip(arms, got):
        assert isinstance(r, SimulationError)
        with pytest.raises(ValueError) as alone:
            flexarm.simulate(a, [0.1, 0.0], 0.5, dt)
        assert r.message == str(alone.value)
        assert "dt" in r.message
    # q0 of the wrong length fails that case only
    got = flexarm.simulate_batch(arms, [0.1, 0.0], 0.01, 1e-4, q0=[np.zeros(6), np.zeros(6)], errors="return")
    assert isinstance(got[0], flexarm.Trajectory)
    assert isinstance(got[1], SimulationError) and "q0" in got[1].message
    # check_stability=False is passed through
    got = flexarm.simulate_batch(arms[0], [0.1, 0.0], 0.1, 1.2 * flexarm.stable_step(arms[0]),
                                 check_stability=False)
    assert isinstance(got[0], flexarm.Trajectory)


@pytest.mark.parametrize("kwargs, name", [
    (dict(torques=lambda t, q, qd: [0.0, 0.0]), "torques"),
    (dict(torques=[lambda t: 0.0, 0.0]), r"torques\[1\]|torques\[0\]"),
    (dict(torques=[[0.0, 0.0], [np.sin, 0.0]]), r"torques\[1\]\[0\]"),
    (dict(torques=[0.0]), "torques"),
    (dict(torques=[0.0, np.zeros(3)]), r"torques\[1\]"),
    (dict(torques=[0.0, "x"]), r"torques\[1\]"),
    (dict(arms=[]), "arms"),
    (dict(arms=["arm"]), r"arms\[0\]"),
    (dict(arms=42), "arms"),
    (dict(arms=[arm(), arm()], torques=[[0.0, 0.0]] * 3), "arms"),
    (dict(threads=-1), "threads"),
    (dict(threads=1.5), "threads"),
    (dict(errors="ignore"), "errors"),
    (dict(method=3), "method"),
    (dict(method="euler4"), "method"),
    (dict(record_every=0), "record_every"),
    (dict(record_every=1.5), "record_every"),
    (dict(t_end=-1.0), "t_end"),
    (dict(dt="small"), "dt"),
    (dict(q0=[np.zeros(6)] * 3), "q0"),
    (dict(qd0=[["a"] * 6]), r"qd0"),
])
def test_bad_input(kwargs, name):
    args = dict(arms=arm(), torques=[0.0, 0.0], t_end=0.01, dt=1e-4)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        flexarm.simulate_batch(**args)


def test_sampled_list_must_be_an_array_per_joint():
    # A list of lists is read as one torque set per case (documented): here two
    # cases with two constant torques each.
    a = arm()
    got = flexarm.simulate_batch(a, [[0.1, 0.2], [0.3, 0.4]], 0.01, 1e-4)
    assert len(got) == 2
    assert_identical(got[1], flexarm.simulate(a, [0.3, 0.4], 0.01, 1e-4))
    K = len(flexarm.output_times(0.01, 1e-4))
    column = np.linspace(0.0, 1.0, K)
    (tr,) = flexarm.simulate_batch(a, [column, Table([0.0, 1.0], [0.0, 1.0])], 0.01, 1e-4)
    assert_identical(tr, flexarm.simulate(a, [column, Table([0.0, 1.0], [0.0, 1.0])], 0.01, 1e-4))


def test_the_tolerance_mode_settings_of_simulate_are_taken_too():
    # angle_floor, length_floor, torque_floor, monitor_interval and max_steps were simulate's only
    # (a TypeError here): the batch of one case must equal simulate with the same settings
    a = arm()
    torques = [BangBang(0.1, 0.05, 0.1), BangBang(0.05, 0.05, 0.1)]
    kw = dict(tolerance=1e-4, angle_floor=1e-3, length_floor=1e-4, torque_floor=1e-3, monitor_interval=7)
    one = flexarm.simulate(a, torques, 0.2, **kw)
    (batch,) = flexarm.simulate_batch([a], torques, 0.2, **kw)
    assert_identical(batch, one)
    assert batch.error_estimate == one.error_estimate
    default = flexarm.simulate(a, torques, 0.2, tolerance=1e-4)
    assert default.error_estimate != one.error_estimate  # the floors act
    with pytest.raises(SimulationError, match="max_steps"):
        flexarm.simulate_batch([a], torques, 0.2, tolerance=1e-7, max_steps=100, method="rk4")
    with pytest.raises(ValueError, match="angle_floor"):
        flexarm.simulate_batch([a], torques, 0.2, tolerance=1e-4, angle_floor=-1.0)
