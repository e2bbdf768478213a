"""The exact Newton matrix of generalized_alpha (``tangent="exact"``, the default; docs/theory.md §10).

Truth: the stored DOPRI5 reference of arm B with 6 modes (rtol 1e-12, tests/python/data/accuracy/,
written by bench/accuracy_references.py) for the accuracy and the order; flexarm.simulate with a
zero-order-hold table for the environment (the env test of test_envs.py, now over whole episodes
of random full-range torques); the modified matrix for "same solution". The cases here failed
with the modified matrix (Newton did not converge): arm B at ρ∞ = 1, dt = 0.5 ms, and the
stiffened De Luca arm under random full-range torques.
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

REFERENCE = Path(__file__).resolve().parent / "data" / "accuracy" / "arm-b-6-1s.npz"
SIGNALS = ("theta[0]", "theta[1]", "tip_deflection[0]", "tip_deflection[1]")


def reference():
    with np.load(REFERENCE, allow_pickle=False) as f:
        return f["t"], {k: f["signal:" + k] for k in SIGNALS}


def errors(dt, tangent="exact"):
    arm, torques, _ = ac.case("arm-b-6")
    tr = flexarm.simulate(arm, torques, 1.0, dt, method="generalized_alpha", rho_inf=1.0,
                          record_every=int(round(1e-3 / dt)), tangent=tangent)
    t_ref, ref = reference()
    assert np.allclose(tr.t, t_ref, atol=1e-12)
    return tr, ac.relative_errors({k: v for k, v in ac.signals(tr).items() if k in SIGNALS}, ref)


def test_settings_default_and_bad_name():
    assert flexarm.SimulationOptions().tangent == "exact"
    assert "tangent" in flexarm.SimulationOptions.fields()
    o = flexarm.SimulationOptions()
    o.tangent = "modified"
    assert o.tangent == "modified"
    with pytest.raises(ValueError, match="tangent"):
        o.tangent = "full"
    arm, torques, _ = ac.case("arm-b-2")
    with pytest.raises(ValueError, match="tangent"):
        flexarm.simulate(arm, torques, 0.01, 1e-3, method="generalized_alpha", tangent="newton")


def test_arm_b_at_half_a_millisecond_runs_and_converges_at_second_order():
    # The modified matrix stops at t = 0.7465 s (Newton does not converge); the exact one runs.
    arm, torques, _ = ac.case("arm-b-6")
    with pytest.raises(ValueError, match="Newton iterations did not converge"):
        flexarm.simulate(arm, torques, 1.0, 5e-4, method="generalized_alpha", rho_inf=1.0, tangent="modified")
    runs = {dt: errors(dt) for dt in (5e-4, 2.5e-4, 1.25e-4)}
    for dt, (tr, e) in runs.items():
        assert tr.metadata["newton_iterations"] / tr.metadata["steps"] < 3.0, dt  # few iterations per step
    e1, e2, e3 = (runs[dt][1] for dt in (5e-4, 2.5e-4, 1.25e-4))
    # Order 2 on the hub angle and the tip deflections: the error falls by about 4 per halving
    # (measured 2.8–3.6: the highest resolved modes are not yet in the asymptotic range, ωh ≈ 1).
    for k in ("theta[0]", "tip_deflection[0]", "tip_deflection[1]"):
        for a, b in ((e1, e2), (e2, e3)):
            assert 2.5 < a[k] / b[k] < 5.0, (k, a[k], b[k])
    # Second order at the finest step: small errors against the DOPRI5 reference.
    assert max(e3[k] for k in ("theta[0]", "tip_deflection[0]", "tip_deflection[1]")) < 2e-3


def test_same_solution_as_the_modified_matrix_where_both_converge():
    arm, torques, _ = ac.case("arm-b-6")
    a = flexarm.simulate(arm, torques, 0.5, 1e-3, method="generalized_alpha", rho_inf=0.8)
    b = flexarm.simulate(arm, torques, 0.5, 1e-3, method="generalized_alpha", rho_inf=0.8, tangent="modified")
    scale = np.ptp(a.q, axis=0) + 1e-9
    assert np.max(np.abs(a.q - b.q) / scale) < 1e-6
    assert a.metadata["newton_iterations"] < b.metadata["newton_iterations"]


gym = pytest.importorskip("gymnasium")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_env_episode_of_random_full_range_torques_equals_simulate(seed):
    from flexarm.envs import FlexArmEnv

    env = FlexArmEnv("RestToRest", model="deluca-siciliano-1991", method="generalized_alpha", max_episode_steps=150)
    assert env.arm.geometry == "stiffened"
    env.reset(seed=seed)
    q0, qd0 = env.state
    arm = env.arm
    rng = np.random.default_rng(seed)
    lim = env.action_space.high
    taus, states = [], []
    for k in range(150):
        _, _, term, trunc, info = env.step(rng.uniform(-lim, lim).astype(np.float32))
        taus.append(env.torque)
        states.append(np.concatenate(env.state))
        if term or trunc:
            break
    # The modified matrix failed at 0.37, 0.8 and 1.0 s for these seeds (truncated, "diverged").
    assert not term and info.get("truncation_reason") == "time_limit", info
    assert len(taus) == 150
    taus, states = np.array(taus), np.array(states)
    m, dt = env.engine.core.substeps(0), env.substep
    times = np.arange(len(taus)) * m * dt
    traj = flexarm.simulate(arm, [flexarm.Table(times, taus[:, j], hold=True) for j in range(arm.n_links)],
                            t_end=len(taus) * m * dt, dt=dt, q0=q0, qd0=qd0, method="generalized_alpha",
                            record_every=m)
    sim = np.hstack([traj.q, traj.qd])[1:]
    scale = np.abs(states).max(axis=0) + 1e-3
    assert np.max(np.abs(sim - states) / scale) < 1e-11
    assert np.abs(taus).max() > 0.9 * lim.max()  # full-range torques
